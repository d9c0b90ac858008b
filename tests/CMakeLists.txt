# End-to-end tests: the real binary, the published schema.
ttv_add_test(NAME cli_tests SRCS cli_test.cc DEPS yaml-cpp LABELS e2e)
target_compile_definitions(cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>")
add_dependencies(cli_tests ttvision)

ttv_add_test(NAME predict_cli_tests SRCS predict_cli_test.cc LABELS e2e)
target_compile_definitions(predict_cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>")
add_dependencies(predict_cli_tests ttvision)

ttv_add_test(NAME proto_compat_tests SRCS proto_compat_test.cc DEPS ttv_proto LABELS unit)

ttv_add_test(NAME packages_tests SRCS packages_test.cc LABELS unit)

ttv_add_test(NAME process_cli_tests SRCS process_cli_test.cc DEPS yaml-cpp LABELS e2e)
target_compile_definitions(process_cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>")
add_dependencies(process_cli_tests ttvision)

ttv_add_test(NAME strokes_cli_tests SRCS strokes_cli_test.cc LABELS e2e)
target_compile_definitions(strokes_cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>")
add_dependencies(strokes_cli_tests ttvision)

# The live server through its real interfaces, driven from Python (Debian's python3-websockets
# and python3-protobuf, code generated from proto/ into <build>/python).
find_program(TTV_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
add_test(NAME serve_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/serve_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_e2e PROPERTIES LABELS e2e TIMEOUT 300)

if(ARAVIS_ENABLED)
  # A simulated GigE Vision camera: Aravis' GV fake camera serving one camera of the simulated
  # rig (also for trying `ttvision serve` with source type aravis without cameras).
  add_executable(fake_gige_camera fake_gige_camera.cc)
  target_compile_options(fake_gige_camera PRIVATE ${TTV_WARNING_FLAGS})
  target_link_libraries(fake_gige_camera PRIVATE ttv_sim ttv_core opencv_core opencv_imgproc
    PkgConfig::ARAVIS ${CMAKE_DL_LIBS})

  ttv_add_test(NAME aravis_source_tests SRCS aravis_source_test.cc
    DEPS ttv_capture ttv_sim opencv_core opencv_imgproc LABELS e2e)
  target_compile_definitions(aravis_source_tests
    PRIVATE TTV_FAKE_GIGE_CAMERA="$<TARGET_FILE:fake_gige_camera>")
  add_dependencies(aravis_source_tests fake_gige_camera)
endif()

# Recordings read by the MCAP project's own readers (node, tests/mcap installed by scripts/setup.sh).
ttv_add_test(NAME record_cli_tests SRCS record_cli_test.cc
  DEPS ttv_record nlohmann_json::nlohmann_json LABELS e2e)
add_test(NAME serve_record_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/record_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_record_e2e PROPERTIES LABELS e2e TIMEOUT 600)
# 50 readers and a stalled client against the live server; the figures go to the log.
add_test(NAME serve_load_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/load_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_load_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
if(ARAVIS_ENABLED)
  # `ttvision serve` on four of Aravis' virtual GigE Vision cameras; one is killed and restarted.
  add_test(NAME serve_aravis_e2e
    COMMAND ${TTV_PYTHON3} -W ignore ${CMAKE_CURRENT_SOURCE_DIR}/serve/aravis_serve_test.py
            --binary $<TARGET_FILE:ttvision> --fake-camera $<TARGET_FILE:fake_gige_camera>
            --proto-python ${PROJECT_BINARY_DIR}/python)
  set_tests_properties(serve_aravis_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
endif()
