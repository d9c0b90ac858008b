ttv_add_library(NAME sim
  SRCS ball_physics.cc
  DEPS ttv_core)

ttv_add_test(NAME sim_tests SRCS ball_physics_test.cc DEPS ttv_sim)
