ttv_add_library(NAME capture
  SRCS aravis_options.cc dataset.cc frame_source.cc replay_source.cc
  DEPS ttv_core ttv_sim ttv_record opencv_core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_compile_definitions(ttv_capture PRIVATE TTV_HAVE_REPLAY_SOURCE)

# The Aravis camera source: its clock mapping and frame-set assembly are pure and always built;
# aravis_source.cc holds the cameras (an error stub when ARAVIS_ENABLED is off).
target_sources(ttv_capture PRIVATE aravis_source.cc clock_mapper.cc frame_set_assembler.cc)
if(ARAVIS_ENABLED)
  target_link_libraries(ttv_capture PRIVATE PkgConfig::ARAVIS)
  target_compile_definitions(ttv_capture PUBLIC TTV_ARAVIS_ENABLED)
endif()
ttv_add_test(NAME capture_sync_tests SRCS clock_mapper_test.cc frame_set_assembler_test.cc
  DEPS ttv_capture opencv_core)

ttv_add_test(NAME replay_source_tests SRCS replay_source_test.cc dataset_test.cc DEPS ttv_capture opencv_core opencv_imgcodecs)
