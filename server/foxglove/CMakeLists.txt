ttv_add_library(NAME foxglove
  SRCS foxglove.cc
  DEPS ttv_core ttv_msg
  PRIVATE_DEPS ttv_proto ttv_foxglove_proto)

ttv_add_test(NAME foxglove_tests SRCS foxglove_test.cc DEPS ttv_foxglove ttv_proto ttv_foxglove_proto)
