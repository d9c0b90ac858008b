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
  ttvision/v1/envelope.proto
  ttvision/v1/rest.proto)

add_library(ttv_proto STATIC ${TTV_PROTO_FILES})
target_link_libraries(ttv_proto PUBLIC protobuf::libprotobuf)
target_include_directories(ttv_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET ttv_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

# Python code for the clients and the end-to-end tests (Debian's python3-protobuf reads it):
# <build>/python/ttvision/v1/*_pb2.py. clients/python puts that folder on its path.
set(TTV_PYTHON_OUT ${PROJECT_BINARY_DIR}/python)
set(TTV_PYTHON_FILES)
foreach(proto ${TTV_PROTO_FILES})
  string(REPLACE ".proto" "_pb2.py" py ${proto})
  list(APPEND TTV_PYTHON_FILES ${TTV_PYTHON_OUT}/${py})
endforeach()
add_custom_command(
  OUTPUT ${TTV_PYTHON_FILES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TTV_PYTHON_OUT}
  COMMAND protobuf::protoc --python_out=${TTV_PYTHON_OUT} -I ${CMAKE_CURRENT_SOURCE_DIR} ${TTV_PROTO_FILES}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  DEPENDS ${TTV_PROTO_FILES}
  COMMENT "Python code from proto/")
add_custom_target(ttv_proto_python ALL DEPENDS ${TTV_PYTHON_FILES})
