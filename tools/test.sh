#!/usr/bin/env bash
# Builds everything and runs the whole test suite (CTest over GoogleTest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/build.sh
ctest --preset release -j2 "$@"
