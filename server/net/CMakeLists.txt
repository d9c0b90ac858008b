ttv_add_library(NAME net
  SRCS auth.cc http_session.cc hub.cc listener.cc router.cc websocket_session.cc
  DEPS ttv_pipeline ttv_core Threads::Threads
  PRIVATE_DEPS ttv_proto nlohmann_json::nlohmann_json)
ttv_add_test(NAME net_tests SRCS net_test.cc websocket_test.cc DEPS ttv_net ttv_proto)
