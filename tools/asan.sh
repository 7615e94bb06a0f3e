#!/usr/bin/env bash
# Memory errors and undefined behaviour (docs/reliability.md, "Sanitizers"): the libraries, the
# `sinter` binary and the tests built by g++ with AddressSanitizer + UBSan at -O1 -g1 (the asan
# preset), then the tests of the asan-ci test preset (every reader, the store, the scheduler and
# engine, the solver; the long physics checks the release passes already run are left out).
# Every report, also one from a `sinter` child whose exit a test only checks to be non-zero, is
# written to a file in a fresh directory: any file there fails this step.
# Extra arguments go to ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset asan >/dev/null
cmake --build --preset asan
reports=$(mktemp -d /tmp/sinter-asan-reports-XXXXXX)
trap 'rm -rf "$reports"' EXIT
export ASAN_OPTIONS="log_path=$reports/asan:detect_leaks=1"
export UBSAN_OPTIONS="log_path=$reports/ubsan:print_stacktrace=1:halt_on_error=1"
status=0
ctest --preset asan-ci -j2 "$@" || status=$?
if compgen -G "$reports/*" >/dev/null; then
  for f in "$reports"/*; do echo "== $f"; cat "$f"; done
  echo "asan: the sanitizer reports above"
  exit 1
fi
exit "$status"
