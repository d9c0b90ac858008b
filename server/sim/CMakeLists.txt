ttv_add_library(NAME sim
  SRCS ball_world.cc live_simulator.cc racket_look.cc renderer.cc rig_presets.cc scene.cc scene_board.cc simulator.cc
       stroke.cc
  DEPS ttv_core ttv_stroke opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs opencv_videoio opencv_aruco)

ttv_add_test(NAME sim_tests SRCS ball_world_test.cc live_simulator_test.cc renderer_test.cc
       scene_test.cc
  DEPS ttv_sim opencv_imgproc opencv_calib3d)

ttv_add_benchmark(NAME sim_benchmark SRCS sim_benchmark.cc DEPS ttv_sim opencv_core)
# The per-pixel loops of the renderer want the vectoriser.
set_source_files_properties(renderer.cc PROPERTIES COMPILE_OPTIONS "-O3")
