ttv_add_library(NAME net
  SRCS auth.cc flow_control.cc http_session.cc hub.cc listener.cc router.cc websocket_session.cc
  DEPS ttv_pipeline ttv_foxglove ttv_core Threads::Threads
  PRIVATE_DEPS ttv_proto nlohmann_json::nlohmann_json)
ttv_add_test(NAME net_tests SRCS flow_control_test.cc net_test.cc websocket_test.cc DEPS ttv_net ttv_proto nlohmann_json::nlohmann_json)
