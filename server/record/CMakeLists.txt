ttv_add_library(NAME record
  SRCS crc32.cc mcap_reader.cc mcap_writer.cc recorder.cc recording_info.cc
  DEPS ttv_core ttv_msg ttv_foxglove opencv_core
  PRIVATE_DEPS PkgConfig::ZSTD ZLIB::ZLIB)
target_compile_definitions(ttv_record PRIVATE TTV_VERSION="${PROJECT_VERSION}")

ttv_add_test(NAME record_tests SRCS mcap_test.cc recorder_test.cc
  DEPS ttv_record PkgConfig::ZSTD)

ttv_add_benchmark(NAME record_benchmark SRCS record_benchmark.cc DEPS ttv_record opencv_core)
