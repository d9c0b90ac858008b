# Compiler launcher, warnings and sanitizers for every ttvision target.

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(TTV_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
if(WERROR_ENABLED)
  list(APPEND TTV_WARNING_FLAGS -Werror)
endif()

if(TSAN_ENABLED AND (ASAN_ENABLED OR UBSAN_ENABLED))
  message(FATAL_ERROR "TSAN_ENABLED cannot be combined with ASAN_ENABLED or UBSAN_ENABLED")
endif()

set(TTV_SANITIZER_FLAGS "")
if(ASAN_ENABLED)
  list(APPEND TTV_SANITIZER_FLAGS -fsanitize=address -fno-omit-frame-pointer)
endif()
if(UBSAN_ENABLED)
  list(APPEND TTV_SANITIZER_FLAGS -fsanitize=undefined -fno-sanitize-recover=undefined)
endif()
if(TSAN_ENABLED)
  list(APPEND TTV_SANITIZER_FLAGS -fsanitize=thread)
endif()
if(TTV_SANITIZER_FLAGS)
  add_compile_options(${TTV_SANITIZER_FLAGS})
  add_link_options(${TTV_SANITIZER_FLAGS})
endif()

# CMAKE_BUILD_TYPE=Sanitize: the sanitizer builds of .ci/run and scripts/tsan.sh, -O1 with line
# tables only (about half the compile time of RelWithDebInfo; reports still give files and lines).
set(CMAKE_C_FLAGS_SANITIZE "-O1 -g1" CACHE STRING "C flags of the Sanitize build type")
set(CMAKE_CXX_FLAGS_SANITIZE "-O1 -g1" CACHE STRING "C++ flags of the Sanitize build type")
foreach(kind EXE SHARED MODULE)
  set(CMAKE_${kind}_LINKER_FLAGS_SANITIZE "" CACHE STRING "Linker flags of the Sanitize build type")
endforeach()
