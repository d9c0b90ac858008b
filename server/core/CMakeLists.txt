ttv_add_library(NAME core
  SRCS ball_physics.cc camera.cc config_reader.cc file_util.cc image_window.cc kalibr.cc logging.cc plane_fit.cc rig.cc
       status.cc thread_priority.cc time.cc triangulation.cc worker_pool.cc
  DEPS Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_calib3d yaml-cpp)
target_compile_definitions(ttv_core PRIVATE TTV_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")

ttv_add_test(NAME core_tests
  SRCS ball_physics_test.cc camera_test.cc config_reader_test.cc file_util_test.cc kalibr_test.cc plane_fit_test.cc ransac_test.cc
       rig_test.cc status_test.cc triangulation_test.cc worker_pool_test.cc
  DEPS ttv_core opencv_core opencv_calib3d yaml-cpp)

ttv_add_benchmark(NAME core_benchmark SRCS core_benchmark.cc DEPS ttv_core)
