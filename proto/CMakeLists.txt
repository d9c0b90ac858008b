# C++ code generated from proto/ttvision/v1/*.proto into the ttv_proto library.
# Include as "ttvision/v1/envelope.pb.h"; keep these headers out of widely included headers.
set(TTV_PROTO_FILES
  ttvision/v1/geometry.proto
  ttvision/v1/ball.proto
  ttvision/v1/racket.proto
  ttvision/v1/stroke.proto
  ttvision/v1/status.proto
  ttvision/v1/camera.proto
  ttvision/v1/server_info.proto
  ttvision/v1/envelope.proto)

add_library(ttv_proto STATIC ${TTV_PROTO_FILES})
target_link_libraries(ttv_proto PUBLIC protobuf::libprotobuf)
target_include_directories(ttv_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET ttv_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
