#!/usr/bin/env bash
# The libFuzzer harnesses of tests/fuzz (tests/fuzz/README.md), built with clang-16 in build-fuzz/.
#   scripts/fuzz.sh build                      configure (once) and build every fuzz_NAME
#   scripts/fuzz.sh run NAME [SECONDS] [ARGS]  fuzz one harness (default 60 s); libFuzzer ARGS
#   scripts/fuzz.sh all SECONDS                each harness in turn for SECONDS
#   scripts/fuzz.sh list                       the harnesses
# New inputs go to build-fuzz/corpus/NAME (the committed seeds in tests/fuzz/corpus/NAME are read
# too); a crash, leak, timeout or broken property leaves its input in build-fuzz/findings/ and
# exits non-zero. A fixed finding's input belongs in tests/fuzz/corpus/NAME/finding-* (replayed
# by ctest from then on).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${TTV_FUZZ_BUILD_DIR:-build-fuzz}
jobs=${TTV_JOBS:-2}

harnesses() { sed -n 's/^ *"fuzz_[a-z_]*\.cc:\([a-z_,]*\)".*/\1/p' tests/fuzz/CMakeLists.txt | tr ',' '\n'; }

build() {
  if [ ! -f "$build_dir/build.ninja" ]; then
    CC=clang-16 CXX=clang++-16 cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Sanitize \
      -DFUZZ_ENABLED=ON -DTESTS_ENABLED=OFF -DWEB_ENABLED=OFF >/dev/null
  fi
  ninja -C "$build_dir" -j "$jobs" fuzzers
}

run() {
  local name=$1 seconds=${2:-60}
  shift 2 || shift $#
  mkdir -p "$build_dir/corpus/$name" "$build_dir/findings"
  local dict=()
  [ -f "tests/fuzz/dict/$name.dict" ] && dict=(-dict="tests/fuzz/dict/$name.dict")
  # http_server's server renders and processes on threads of its own while an input runs, and
  # libFuzzer's per-input leak check takes their allocations in flight for leaks (a renderer's
  # local vector); its memory over time is the soak's to check (tests/serve/soak_test.py).
  [ "$name" = http_server ] && dict+=(-detect_leaks=0)
  echo "== fuzz_$name for ${seconds} s"
  [ -x /usr/lib/llvm-16/bin/llvm-symbolizer ] && export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-16/bin/llvm-symbolizer
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1} \
  UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
    "$build_dir/tests/fuzz/fuzz_$name" -max_total_time="$seconds" -timeout=90 -rss_limit_mb=4096 \
      -print_final_stats=1 -artifact_prefix="$build_dir/findings/$name-" "${dict[@]}" "$@" \
      "$build_dir/corpus/$name" "tests/fuzz/corpus/$name"
}

case "${1:-}" in
  build) build ;;
  list) harnesses ;;
  run) shift; run "$@" ;;
  all)
    seconds=${2:?seconds per harness}
    for name in $(harnesses); do run "$name" "$seconds"; done ;;
  *) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 2 ;;
esac
