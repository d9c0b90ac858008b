# The libFuzzer harnesses (tests/fuzz/README.md). Each source holds the harnesses of one kind of
# input; each harness has a corpus folder corpus/NAME.
#   FUZZ_ENABLED (clang): one executable fuzz_NAME per harness (target `fuzzers` builds all).
#   otherwise: fuzz_replay with every harness, and one ctest per harness that replays its corpus.
set(TTV_FUZZ_HARNESSES
  "fuzz_config.cc:app_config,rig_yaml,kalibr_camchain,tracker_options"
  "fuzz_datasets.cc:dataset,truth_jsonl,results_jsonl,flight_set,stereo_calib"
  "fuzz_files.cc:predict_csv,pose_csv,stroke_model,mcap"
  "fuzz_network.cc:http_server,ws_subscribe,request_names")
set(TTV_FUZZ_DEPS ttv_app ttv_capture ttv_eval ttv_ball ttv_record ttv_stroke ttv_net ttv_core ttv_proto opencv_core)

set(sources "")
set(names "")
foreach(entry ${TTV_FUZZ_HARNESSES})
  string(REPLACE ":" ";" parts "${entry}")
  list(GET parts 0 source)
  list(GET parts 1 harnesses)
  string(REPLACE "," ";" harnesses "${harnesses}")
  list(APPEND sources ${source})
  foreach(name ${harnesses})
    list(APPEND names ${name})
    set(source_of_${name} ${source})
  endforeach()
endforeach()

if(FUZZ_ENABLED)
  add_custom_target(fuzzers)
  foreach(name ${names})
    add_executable(fuzz_${name} ${source_of_${name}} fuzz_support.cc)
    target_compile_definitions(fuzz_${name} PRIVATE TTV_LIBFUZZER TTV_FUZZ_NAME="${name}")
    target_compile_options(fuzz_${name} PRIVATE ${TTV_WARNING_FLAGS})
    target_link_libraries(fuzz_${name} PRIVATE ${TTV_FUZZ_DEPS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers fuzz_${name})
  endforeach()
elseif(TESTS_ENABLED)
  add_executable(fuzz_replay replay_main.cc fuzz_support.cc ${sources})
  target_compile_options(fuzz_replay PRIVATE ${TTV_WARNING_FLAGS})
  target_link_libraries(fuzz_replay PRIVATE ${TTV_FUZZ_DEPS})
  add_dependencies(unit_tests fuzz_replay)
  foreach(name ${names})
    add_test(NAME fuzz.${name}
             COMMAND fuzz_replay ${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS "unit;fuzz")
  endforeach()
endif()
