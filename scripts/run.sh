#!/usr/bin/env bash
# The README's run command: install what is missing, build, start `ttvision serve`.
#   scripts/run.sh [serve options, e.g. --config FILE]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh build ttvision web
exec build/bin/ttvision serve "$@"
