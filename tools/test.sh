#!/usr/bin/env bash
# Builds everything and runs the whole test suite (CTest over GoogleTest), twice: the second
# pass in a shuffled order, so that a test that depends on another's files or on the order
# fails here rather than now and then. Then, once those pass, the race check of the OpenMP
# paths under ThreadSanitizer (tools/tsan.sh; docs/reliability.md, "Sanitizers").
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/build.sh
ctest --preset release -j2 "$@"
ctest --preset release -j2 --schedule-random "$@"
bash tools/tsan.sh
