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

# Foxglove's schemas (foxglove.SceneUpdate, FrameTransforms, CompressedImage, CameraCalibration
# and what they use), written at build time from the npm package @foxglove/schemas by
# foxglove/generate.cjs (its own protobuf generator), into the ttv_foxglove_proto library.
# Include as "foxglove/SceneUpdate.pb.h". Needs node and proto/foxglove/node_modules
# (scripts/setup.sh runs npm ci there).
find_program(TTV_NODE node)
if(NOT TTV_NODE OR NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/node_modules/.package-lock.json)
  message(FATAL_ERROR "proto/foxglove: node or proto/foxglove/node_modules is missing: run scripts/setup.sh")
endif()
set(TTV_FOXGLOVE_SCHEMAS
  SceneUpdate SceneEntityDeletion SceneEntity KeyValuePair ArrowPrimitive Pose Vector3 Quaternion
  Color CubePrimitive SpherePrimitive CylinderPrimitive LinePrimitive Point3 TriangleListPrimitive
  TextPrimitive ModelPrimitive FrameTransforms FrameTransform CompressedImage CameraCalibration)
set(TTV_FOXGLOVE_PROTO_DIR ${CMAKE_CURRENT_BINARY_DIR}/foxglove_proto)
set(TTV_FOXGLOVE_PROTO_FILES)
foreach(name ${TTV_FOXGLOVE_SCHEMAS})
  list(APPEND TTV_FOXGLOVE_PROTO_FILES ${TTV_FOXGLOVE_PROTO_DIR}/foxglove/${name}.proto)
endforeach()
add_custom_command(
  OUTPUT ${TTV_FOXGLOVE_PROTO_FILES}
  COMMAND ${TTV_NODE} generate.cjs ${TTV_FOXGLOVE_PROTO_DIR} ${TTV_FOXGLOVE_SCHEMAS}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/foxglove
  DEPENDS foxglove/generate.cjs foxglove/package-lock.json
  COMMENT "Foxglove's .proto files from @foxglove/schemas")
# protoc by hand: protobuf_generate (CMake 3.25) misplaces the sources of .proto files that lie
# in the build tree.
set(TTV_FOXGLOVE_CPP_DIR ${CMAKE_CURRENT_BINARY_DIR}/foxglove_cpp)
set(TTV_FOXGLOVE_CPP_FILES)
foreach(name ${TTV_FOXGLOVE_SCHEMAS})
  list(APPEND TTV_FOXGLOVE_CPP_FILES ${TTV_FOXGLOVE_CPP_DIR}/foxglove/${name}.pb.cc
       ${TTV_FOXGLOVE_CPP_DIR}/foxglove/${name}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${TTV_FOXGLOVE_CPP_FILES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TTV_FOXGLOVE_CPP_DIR}
  COMMAND protobuf::protoc --cpp_out=${TTV_FOXGLOVE_CPP_DIR} -I ${TTV_FOXGLOVE_PROTO_DIR} ${TTV_FOXGLOVE_PROTO_FILES}
  DEPENDS ${TTV_FOXGLOVE_PROTO_FILES}
  COMMENT "C++ code from Foxglove's .proto files")
add_library(ttv_foxglove_proto STATIC ${TTV_FOXGLOVE_CPP_FILES})
target_link_libraries(ttv_foxglove_proto PUBLIC protobuf::libprotobuf)
target_include_directories(ttv_foxglove_proto PUBLIC ${TTV_FOXGLOVE_CPP_DIR})
