ttv_add_library(NAME app
  SRCS app_config.cc calibrate_command.cc calibration_checks.cc calibration_service.cc calibration_slots.cc config_service.cc recording_service.cc rest_body.cc status_publisher.cc classify_command.cc cli.cc commands.cc eval_command.cc fit_bounce_command.cc fit_flight_command.cc pose_csv.cc predict_command.cc
       openapi.cc process_command.cc recording_command.cc rig_command.cc server_app.cc simulate_command.cc strokes_command.cc
  DEPS ttv_core ttv_msg ttv_eval ttv_sim ttv_ball ttv_capture ttv_calib ttv_pipeline ttv_stroke ttv_record ttv_net ttv_proto
  PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json)
target_compile_definitions(ttv_app PRIVATE TTV_VERSION="${PROJECT_VERSION}")

add_executable(ttvision main.cc)
target_compile_options(ttvision PRIVATE ${TTV_WARNING_FLAGS})
target_link_libraries(ttvision PRIVATE ttv_app)
set_target_properties(ttvision PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

ttv_add_test(NAME app_tests SRCS app_config_test.cc calibration_checks_test.cc calibration_slots_test.cc recording_service_test.cc
  DEPS ttv_app ttv_sim ttv_proto nlohmann_json::nlohmann_json)
ttv_add_benchmark(NAME serve_benchmark SRCS serve_benchmark.cc DEPS ttv_app ttv_sim ttv_proto Boost::headers)
