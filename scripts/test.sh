#!/usr/bin/env bash
# The README's test command: install what is missing, build everything, run every test.
#   scripts/test.sh [ctest options, e.g. -L unit or -R Triangulate]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh build
ctest --test-dir build --output-on-failure -j "${TTV_JOBS:-2}" "$@"
