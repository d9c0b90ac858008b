ttv_add_library(NAME msg
  SRCS json.cc proto_schema.cc
  DEPS ttv_core ttv_proto)

ttv_add_test(NAME msg_tests SRCS json_test.cc DEPS ttv_msg)
