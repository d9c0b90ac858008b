# ttv_add_library(NAME <module> SRCS ... [DEPS ...] [PRIVATE_DEPS ...])
#   Creates the library target ttv_<module>; sources are relative to the module folder and
#   headers are included by full path from server/ ("core/camera.h").
function(ttv_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target ttv_${ARG_NAME})
  add_library(${target} STATIC ${ARG_SRCS})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/server)
  target_compile_options(${target} PRIVATE ${TTV_WARNING_FLAGS})
  target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# ttv_add_test(NAME <name> SRCS ... [DEPS ...] [LABELS ...] [RESOURCE_LOCK name])
#   A GoogleTest executable whose cases are registered with CTest one by one. The label "unit"
#   marks tests that the sanitizer build of .ci/run runs as well.
function(ttv_add_test)
  if(NOT TESTS_ENABLED)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME;RESOURCE_LOCK" "SRCS;DEPS;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_compile_options(${ARG_NAME} PRIVATE ${TTV_WARNING_FLAGS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  if("unit" IN_LIST ARG_LABELS)
    add_dependencies(unit_tests ${ARG_NAME})
  endif()
  set(properties LABELS "${ARG_LABELS}")
  if(ARG_RESOURCE_LOCK)
    list(APPEND properties RESOURCE_LOCK ${ARG_RESOURCE_LOCK})
  endif()
  gtest_discover_tests(${ARG_NAME}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES ${properties}
    DISCOVERY_TIMEOUT 60)
endfunction()

# ttv_add_benchmark(NAME <name> SRCS ... [DEPS ...])
function(ttv_add_benchmark)
  if(NOT BENCHMARKS_ENABLED)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_compile_options(${ARG_NAME} PRIVATE ${TTV_WARNING_FLAGS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main)
endfunction()
