# End-to-end tests: the real binary, the published schema.
ttv_add_test(NAME cli_tests SRCS cli_test.cc DEPS yaml-cpp LABELS e2e)
target_compile_definitions(cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>"
                          TTV_FIXTURE_ROOT="${CMAKE_CURRENT_BINARY_DIR}/fixtures")
add_dependencies(cli_tests ttvision)

ttv_add_test(NAME predict_cli_tests SRCS predict_cli_test.cc LABELS e2e)
target_compile_definitions(predict_cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>"
                          TTV_FIXTURE_ROOT="${CMAKE_CURRENT_BINARY_DIR}/fixtures")
add_dependencies(predict_cli_tests ttvision)

ttv_add_test(NAME proto_compat_tests SRCS proto_compat_test.cc DEPS ttv_proto LABELS unit)

ttv_add_test(NAME packages_tests SRCS packages_test.cc LABELS unit)

ttv_add_test(NAME process_cli_tests SRCS process_cli_test.cc DEPS yaml-cpp ttv_sim ttv_calib opencv_imgcodecs opencv_imgproc LABELS e2e)
target_compile_definitions(process_cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>"
                          TTV_FIXTURE_ROOT="${CMAKE_CURRENT_BINARY_DIR}/fixtures")
add_dependencies(process_cli_tests ttvision)

ttv_add_test(NAME strokes_cli_tests SRCS strokes_cli_test.cc LABELS e2e)
target_compile_definitions(strokes_cli_tests PRIVATE TTV_BINARY="$<TARGET_FILE:ttvision>"
                          TTV_FIXTURE_ROOT="${CMAKE_CURRENT_BINARY_DIR}/fixtures")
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

  # One test with simulated GigE Vision cameras on loopback at a time: two at once were seen to
  # interfere (a software-triggered camera that delivered 1 image in 2 s while another test ran).
  ttv_add_test(NAME aravis_source_tests SRCS aravis_source_test.cc
    DEPS ttv_capture ttv_sim opencv_core opencv_imgproc LABELS e2e RESOURCE_LOCK gige_loopback)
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
# A calibration over REST on the simulated rig: collect, solve, apply live, roll back; errors.
add_test(NAME serve_calibration_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/calibration_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_calibration_e2e PROPERTIES LABELS e2e TIMEOUT 600 RUN_SERIAL TRUE)
# 50 readers and a stalled client against the live server; the figures go to the log.
add_test(NAME serve_load_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/load_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_load_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
# A robot client's ball stream while another client storms the REST API (calibration, recordings,
# PATCH, every read endpoint): the largest gap in play and every REST answer's time are asserted
# with wide margins, alone on the machine.
# In a ThreadSanitizer build (several times slower) it checks behaviour only, not time.
set(liveness_timing "")
if(TSAN_ENABLED)
  set(liveness_timing --no-timing)
endif()
add_test(NAME serve_liveness_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/liveness_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python ${liveness_timing})
set_tests_properties(serve_liveness_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
# Bad input on every route: only 4xx with a JSON error naming the problem; the server serves on.
add_test(NAME serve_rest_fuzz_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/rest_fuzz_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_rest_fuzz_e2e PROPERTIES LABELS e2e TIMEOUT 300)
# Network faults (a WebSocket storm and flood, slowloris, oversized and malformed requests) while a
# robot streams: the stream goes on, /healthz answers, status network.* says what happened.
add_test(NAME serve_faults_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/fault_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_faults_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
# The host's realtime clock stepped by +2 s and -2 s (libfaketime, realtime only): the stream goes
# on, timestamps follow the clock, no track spans the step back, status hostClock counts them.
add_test(NAME serve_clock_step_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/clock_step_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_clock_step_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
# Foxglove: the /foxglove endpoint with Foxglove's own client (every channel decoded with its
# advertised schema by protobufjs, the scene's entities checked) and a recording's Foxglove
# channels read by @mcap/core.
add_test(NAME serve_foxglove_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/foxglove_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(serve_foxglove_e2e PROPERTIES LABELS e2e TIMEOUT 300)
# A reader at a sixth of the stream's rate: it stays connected, its lag stays bounded (the
# server's per-client flow control, server.client_max_lag_s), the seq numbers show what it missed.
add_test(NAME serve_slow_reader_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/slow_reader_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python --seconds 30)
set_tests_properties(serve_slow_reader_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
# The soak (tests/serve/soak_test.py): the default rig with 20 readers, recordings, calibration
# sessions and camera outages. Two minutes at short intervals here (RSS not checked); the hour,
# label long, with LONG_TESTS_ENABLED.
add_test(NAME serve_soak_short_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/soak_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python
          --out ${PROJECT_BINARY_DIR}/test-artifacts/soak-short --minutes 2 --record-every-s 20
          --calibrate-every-s 30 --outage-every-s 30 --outage-s 5 --rss-tolerance 0)
set_tests_properties(serve_soak_short_e2e PROPERTIES LABELS e2e TIMEOUT 900 RUN_SERIAL TRUE)
if(LONG_TESTS_ENABLED)
  add_test(NAME serve_soak
    COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/serve/soak_test.py
            --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python
            --out ${PROJECT_BINARY_DIR}/test-artifacts/soak --minutes 60)
  set_tests_properties(serve_soak PROPERTIES LABELS long TIMEOUT 4500 RUN_SERIAL TRUE)
endif()
if(ARAVIS_ENABLED)
  # `ttvision serve` on four of Aravis' virtual GigE Vision cameras; one is killed and restarted.
  add_test(NAME serve_aravis_e2e
    COMMAND ${TTV_PYTHON3} -W ignore ${CMAKE_CURRENT_SOURCE_DIR}/serve/aravis_serve_test.py
            --binary $<TARGET_FILE:ttvision> --fake-camera $<TARGET_FILE:fake_gige_camera>
            --proto-python ${PROJECT_BINARY_DIR}/python)
  set_tests_properties(serve_aravis_e2e PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# OpenCV's own stereo_calib sample (Debian's opencv-doc: samples/cpp/stereo_calib.cpp and its 13
# image pairs, 9x6 inner corners), built unmodified, against `ttvision calibrate` on the same
# pairs: ours must have no larger stereo RMS and epipolar error; both are printed side by side.
# Skips (exit 77) where opencv-doc is not installed.
set(TTV_OPENCV_EXAMPLES_DIR /usr/share/doc/opencv-doc/examples
    CACHE PATH "OpenCV's examples (Debian's opencv-doc): cpp/stereo_calib.cpp and data/")
set(_stereo_calib_src ${TTV_OPENCV_EXAMPLES_DIR}/cpp/stereo_calib.cpp)
if(NOT EXISTS ${_stereo_calib_src} AND EXISTS ${_stereo_calib_src}.gz)
  # Debian may ship the example gzipped: decompress it into the build tree.
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/stereo_calib.cpp
    COMMAND sh -c "gzip -dc '${_stereo_calib_src}.gz' > '${CMAKE_CURRENT_BINARY_DIR}/stereo_calib.cpp'"
    DEPENDS ${_stereo_calib_src}.gz
    COMMENT "Decompressing OpenCV's stereo_calib.cpp" VERBATIM)
  set(_stereo_calib_src ${CMAKE_CURRENT_BINARY_DIR}/stereo_calib.cpp)
elseif(NOT EXISTS ${_stereo_calib_src})
  set(_stereo_calib_src "")
endif()
set(_stereo_calib_args "")
if(_stereo_calib_src AND TARGET opencv_highgui)
  add_executable(opencv_stereo_calib ${_stereo_calib_src})
  target_link_libraries(opencv_stereo_calib PRIVATE opencv_core opencv_imgproc opencv_imgcodecs
    opencv_calib3d opencv_highgui)
  set(_stereo_calib_args --sample $<TARGET_FILE:opencv_stereo_calib>)
elseif(_stereo_calib_src)
  message(STATUS "opencv_highgui not found: calib_stereo_sample_e2e will skip")
endif()
add_test(NAME calib_stereo_sample_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/calib/stereo_sample_test.py
          --binary $<TARGET_FILE:ttvision> --data ${TTV_OPENCV_EXAMPLES_DIR}/data ${_stereo_calib_args})
set_tests_properties(calib_stereo_sample_e2e PROPERTIES LABELS "e2e;calib" TIMEOUT 300
  SKIP_RETURN_CODE 77)

# The Python client (clients/python) against live servers: every topic decoded, sync and
# asyncio, a server restart survived; the example robot controller; the calibration script.
add_test(NAME clients_python_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/clients/python_client_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python StreamTest)
set_tests_properties(clients_python_e2e PROPERTIES LABELS "e2e;clients" TIMEOUT 600)
add_test(NAME clients_calibrate_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/clients/python_client_test.py
          --binary $<TARGET_FILE:ttvision> --proto-python ${PROJECT_BINARY_DIR}/python --calibration
          CalibrationScriptTest)
set_tests_properties(clients_calibrate_e2e PROPERTIES LABELS "e2e;clients;calib" TIMEOUT 900 RUN_SERIAL TRUE)
# The C++ client (clients/cpp) through its example latency_logger: every topic, a restart.
add_test(NAME clients_cpp_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/clients/cpp_client_test.py
          --binary $<TARGET_FILE:ttvision> --logger $<TARGET_FILE:latency_logger>
          --proto-python ${PROJECT_BINARY_DIR}/python)
set_tests_properties(clients_cpp_e2e PROPERTIES LABELS "e2e;clients" TIMEOUT 600)

# The Docker image against the set-up script's list and the binary's libraries (no engine here).
add_test(NAME docker_packages_e2e
  COMMAND ${TTV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/docker/docker_test.py --binary $<TARGET_FILE:ttvision>)
set_tests_properties(docker_packages_e2e PROPERTIES LABELS "e2e;docker" TIMEOUT 120)

# clients/API.md is generated from the OpenAPI document and proto/: stale is a failure.
add_test(NAME docs_api_reference
  COMMAND ${TTV_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/api_reference.py --binary $<TARGET_FILE:ttvision> --check)
set_tests_properties(docs_api_reference PROPERTIES LABELS "e2e;docs" TIMEOUT 60)

# The dashboard in Debian's chromium (headless, SwiftShader WebGL) driven by playwright-core,
# against `ttvision serve` on the simulated rig; screenshots in <build>/test-artifacts/web.
find_program(TTV_NODE node)
find_program(TTV_CHROMIUM NAMES chromium PATHS /usr/bin NO_DEFAULT_PATH)
if(TTV_WEB_BUILT AND TTV_NODE AND TTV_CHROMIUM)
  add_test(NAME web_dashboard_e2e
    COMMAND ${TTV_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/dashboard_test.mjs
            --binary $<TARGET_FILE:ttvision> --web-root ${PROJECT_SOURCE_DIR}/web/dist
            --chromium ${TTV_CHROMIUM} --artifacts ${PROJECT_BINARY_DIR}/test-artifacts/web)
  set_tests_properties(web_dashboard_e2e PROPERTIES LABELS "e2e;web" TIMEOUT 600 RUN_SERIAL TRUE)
  if(LONG_TESTS_ENABLED)
    add_test(NAME web_dashboard_memory
      COMMAND ${TTV_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/dashboard_test.mjs
              --binary $<TARGET_FILE:ttvision> --web-root ${PROJECT_SOURCE_DIR}/web/dist
              --chromium ${TTV_CHROMIUM} --artifacts ${PROJECT_BINARY_DIR}/test-artifacts/web-memory
              --memory-seconds 300)
    set_tests_properties(web_dashboard_memory PROPERTIES LABELS "long;web" TIMEOUT 900 RUN_SERIAL TRUE)
  endif()
elseif(WEB_ENABLED)
  message(STATUS "tests: web_dashboard_e2e needs the built dashboard, node and /usr/bin/chromium (scripts/setup.sh)")
endif()
