#!/usr/bin/env bash
# ThreadSanitizer build (TSAN_ENABLED) of the threaded parts: the net, pipeline, capture and
# record unit tests and the liveness end-to-end test (the server under a REST storm), run with
# halt_on_error so that any report fails.
#   scripts/tsan.sh            builds build-tsan/ and runs them
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
TTV_CMAKE_ARGS="-DTSAN_ENABLED=ON -DWEB_ENABLED=OFF -DCMAKE_BUILD_TYPE=Sanitize" \
  scripts/build.sh build-tsan net_tests pipeline_tests capture_sync_tests replay_source_tests record_tests \
  ttvision ttv_proto_python
# Debian 12's kernel may randomise mmap more than TSan (gcc 12) expects: run without ASLR.
runner=()
if command -v setarch >/dev/null 2>&1; then runner=(setarch "$(uname -m)" -R); fi
# scripts/tsan.supp: reports inside Debian's libraries. OpenCV's parallel loops run in the calling
# thread in this build (server/core/logging.cc: TSan cannot see the joins of Debian's TBB).
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/scripts/tsan.supp" "${runner[@]}" \
  ctest --test-dir build-tsan --output-on-failure -j 1 \
  -R '^(Hub|WebSocket|Router|Http|Net|LivePipeline|Pipeline|FrameSetAssembler|ClockMapper|ReplaySource|Recorder|Mcap|serve_liveness_e2e)' "$@"
