# Compiler launcher, warnings and sanitizers for every ttvision target.

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# LLVM's linker where it is installed (scripts/packages.txt has it): links the 340 MB ttvision
# binary in 2 s where GNU ld takes 10.
find_program(TTV_LLD ld.lld)
if(TTV_LLD AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_link_options(-fuse-ld=lld)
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
  # The checks that cost no compile time: the whole of -fsanitize=undefined (null, alignment and
  # vptr checks on every access) doubles it. TTV_UBSAN_CHECKS=undefined for all of them.
  set(TTV_UBSAN_CHECKS "signed-integer-overflow,shift,integer-divide-by-zero,float-cast-overflow,bounds,return,unreachable,bool,enum,vla-bound,builtin"
      CACHE STRING "The UndefinedBehaviorSanitizer checks of UBSAN_ENABLED")
  list(APPEND TTV_SANITIZER_FLAGS -fsanitize=${TTV_UBSAN_CHECKS} -fno-sanitize-recover=${TTV_UBSAN_CHECKS})
endif()
if(TSAN_ENABLED)
  list(APPEND TTV_SANITIZER_FLAGS -fsanitize=thread)
endif()
if(FUZZ_ENABLED)
  # libFuzzer's coverage on every ttvision target, with ASan and UBSan (all of -fsanitize=undefined
  # but vptr, which needs RTTI everywhere); the harness executables add -fsanitize=fuzzer.
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FUZZ_ENABLED needs clang (CC=clang-16 CXX=clang++-16; scripts/fuzz.sh)")
  endif()
  if(TSAN_ENABLED)
    message(FATAL_ERROR "FUZZ_ENABLED cannot be combined with TSAN_ENABLED")
  endif()
  list(APPEND TTV_SANITIZER_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize=vptr
       -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
endif()
if(TTV_SANITIZER_FLAGS)
  add_compile_options(${TTV_SANITIZER_FLAGS})
  add_link_options(${TTV_SANITIZER_FLAGS})
endif()

# RelWithDebInfo (scripts/build.sh's default) with line tables only: a third less compile time
# than full debug information; stack traces and profiles still name files and lines. CMake's own
# default (-O2 -g -DNDEBUG) is replaced; flags a user set are left alone.
foreach(lang C CXX)
  if(CMAKE_${lang}_FLAGS_RELWITHDEBINFO MATCHES "-O2 -g -DNDEBUG")
    set(CMAKE_${lang}_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG" CACHE STRING "${lang} flags of the RelWithDebInfo build type" FORCE)
  endif()
endforeach()

# CMAKE_BUILD_TYPE=Sanitize: the sanitizer builds of .ci/run and scripts/tsan.sh, -O1 with line
# tables only (reports still give files and lines; the tests run several times faster than -O0).
# project() has already made empty cache entries for them: set unless the user gave some.
foreach(lang C CXX)
  if(NOT CMAKE_${lang}_FLAGS_SANITIZE)
    set(CMAKE_${lang}_FLAGS_SANITIZE "-O1 -g1" CACHE STRING "${lang} flags of the Sanitize build type" FORCE)
  endif()
endforeach()
