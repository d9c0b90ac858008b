ttv_add_library(NAME sim
  SRCS ball_physics.cc rig_presets.cc scene.cc stroke.cc
  DEPS ttv_core)

ttv_add_test(NAME sim_tests SRCS ball_physics_test.cc scene_test.cc DEPS ttv_sim)
