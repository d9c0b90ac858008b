ttv_add_library(NAME pipeline
  SRCS live_pipeline.cc pipeline.cc pipeline_config.cc messages.cc
  DEPS ttv_capture ttv_ball ttv_racket ttv_stroke ttv_core opencv_core
  PRIVATE_DEPS ttv_proto opencv_imgproc opencv_imgcodecs)

ttv_add_benchmark(NAME pipeline_benchmark SRCS pipeline_benchmark.cc DEPS ttv_pipeline ttv_sim)
ttv_add_test(NAME pipeline_tests SRCS live_pipeline_test.cc pipeline_test.cc DEPS ttv_pipeline ttv_sim ttv_proto)
