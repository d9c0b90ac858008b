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
