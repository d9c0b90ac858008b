ttv_add_library(NAME calib
  SRCS board.cc bundle.cc compare.cc intrinsics.cc session.cc session_solve.cc table_corners.cc
  DEPS ttv_core ttv_capture opencv_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv_imgproc opencv_calib3d opencv_aruco Ceres::ceres)

ttv_add_test(NAME calib_tests
  SRCS board_test.cc intrinsics_test.cc bundle_test.cc session_test.cc table_corners_test.cc
  DEPS ttv_calib ttv_sim opencv_imgproc opencv_imgcodecs opencv_calib3d nlohmann_json::nlohmann_json)

ttv_add_benchmark(NAME calib_benchmark SRCS calib_benchmark.cc DEPS ttv_calib ttv_sim opencv_core)
