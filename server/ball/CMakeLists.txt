ttv_add_library(NAME ball
  SRCS bounce_fit.cc flight_fit.cc flight_model.cc forecast.cc flight_set.cc flight_scoring.cc frame_clock.cc messages.cc tracker.cc
       tracker_config.cc
       detector.cc detector_options.cc ellipse_fit.cc fusion.cc image_tracker.cc
       monocular.cc motion_detector.cc
  DEPS ttv_core opencv_core
  PRIVATE_DEPS ttv_proto opencv_imgproc nlohmann_json::nlohmann_json)

ttv_add_test(NAME ball_tests
  SRCS bounce_fit_test.cc flight_model_test.cc tracker_test.cc frame_clock_test.cc flight_scoring_test.cc
       detector_test.cc fusion_test.cc monocular_test.cc motion_detector_test.cc
  DEPS ttv_ball ttv_proto opencv_imgproc)

ttv_add_benchmark(NAME ball_benchmark SRCS ball_benchmark.cc DEPS ttv_ball)
