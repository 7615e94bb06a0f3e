#!/usr/bin/env bash
# Builds everything and runs the whole test suite (CTest over GoogleTest), twice: the second
# pass in a shuffled order, so that a test that depends on another's files or on the order
# fails here rather than now and then. Then, once those pass, the race check of the OpenMP paths
# under ThreadSanitizer (tools/tsan.sh) and the suite without its long physics checks under
# AddressSanitizer + UBSan (tools/asan.sh; docs/reliability.md, "Sanitizers"). Each step prints
# its wall and CPU time, to keep the whole within the 30-minute CI budget.
set -euo pipefail
cd "$(dirname "$0")/.."
tick=$(getconf CLK_TCK)
cpu_s() {  # CPU seconds (user + sys) of this shell's finished children, and theirs
  awk -v t="$tick" '{sub(/^.*\) /, ""); printf "%d", ($14 + $15) / t}' /proc/$$/stat
}
step() {
  local start=$SECONDS cpu0
  cpu0=$(cpu_s)
  "$@"
  echo "test.sh: '$*' took $((SECONDS - start)) s wall, $(($(cpu_s) - cpu0)) s CPU"
}
step bash tools/build.sh
step ctest --preset release -j2 "$@"
step ctest --preset release -j2 --schedule-random "$@"
step bash tools/tsan.sh
step bash tools/asan.sh
