#!/usr/bin/env bash
# Configures (once) and builds ttvision with Ninja.
#   scripts/build.sh [BUILD_DIR] [TARGET...]    BUILD_DIR defaults to build/
# Extra CMake options: TTV_CMAKE_ARGS="-DBENCHMARKS_ENABLED=ON" scripts/build.sh build-bench
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build}
shift || true
jobs=${TTV_JOBS:-2}
if [ ! -f "$build_dir/build.ninja" ]; then
  # shellcheck disable=SC2086
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo ${TTV_CMAKE_ARGS:-}
fi
ninja -C "$build_dir" -j "$jobs" "$@"
