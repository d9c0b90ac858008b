ttv_add_library(NAME eval
  SRCS plots.cc results.cc scoring.cc scoring_2d.cc truth.cc
  DEPS ttv_core ttv_msg
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs opencv_videoio)

ttv_add_test(NAME eval_tests SRCS eval_test.cc DEPS ttv_eval nlohmann_json::nlohmann_json)
