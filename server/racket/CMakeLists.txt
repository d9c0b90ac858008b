ttv_add_library(NAME racket
  SRCS detector.cc detector_options.cc messages.cc pose.cc tracker.cc
  DEPS ttv_core opencv_core
  PRIVATE_DEPS ttv_proto opencv_imgproc opencv_calib3d)

ttv_add_test(NAME racket_tests
  SRCS detector_test.cc pose_test.cc tracker_test.cc
  DEPS ttv_racket ttv_sim opencv_imgproc)

ttv_add_benchmark(NAME racket_benchmark SRCS racket_benchmark.cc DEPS ttv_racket ttv_sim opencv_core)
