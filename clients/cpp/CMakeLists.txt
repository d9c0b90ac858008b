# The C++ client library (Beast and the generated protobuf code; Beast stays out of its header)
# and its example, latency_logger.
add_library(ttvision_client STATIC ttvision_client/client.cc)
target_include_directories(ttvision_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# -Wnull-dereference: a false positive inside asio's scheduler at -O2.
target_compile_options(ttvision_client PRIVATE ${TTV_WARNING_FLAGS} -Wno-null-dereference)
target_link_libraries(ttvision_client PUBLIC ttv_proto PRIVATE Boost::headers Threads::Threads)

add_executable(latency_logger latency_logger.cc)
target_compile_options(latency_logger PRIVATE ${TTV_WARNING_FLAGS})
target_link_libraries(latency_logger PRIVATE ttvision_client ttv_proto)
set_target_properties(latency_logger PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
