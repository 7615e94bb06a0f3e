#!/usr/bin/env bash
# Memory errors and undefined behaviour (docs/reliability.md, "Sanitizers"): the libraries, the
# `sinter` binary and the tests built by g++ with AddressSanitizer + UBSan at -O1 -g1 (the asan
# preset), then the tests of the asan-ci test preset (every reader, the store, the scheduler and
# engine, the solver; the long physics checks the release passes already run are left out).
# No report may pass unseen, also not from a `sinter` child whose exit a test only checks to be
# non-zero: ASan's (and LeakSanitizer's) reports go to files in a fresh directory, and any file
# there fails this step; UBSan ignores log_path in a binary that also has ASan (g++ 12), so a
# UBSan report aborts the process (SIGABRT, an exit no test expects), and a report in a test
# process's own output fails the step too.
# Extra arguments go to ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset asan >/dev/null
cmake --build --preset asan
reports=$(mktemp -d /tmp/sinter-asan-reports-XXXXXX)
trap 'rm -rf "$reports"' EXIT
export ASAN_OPTIONS="log_path=$reports/asan:detect_leaks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:abort_on_error=1"
status=0
ctest --preset asan-ci -j2 "$@" || status=$?
if compgen -G "$reports/asan*" >/dev/null; then
  for f in "$reports"/asan*; do echo "== $f"; cat "$f"; done
  echo "asan: the sanitizer reports above"
  exit 1
fi
if grep -E "runtime error:|ERROR: (Address|Leak)Sanitizer" build/asan/Testing/Temporary/LastTest.log; then
  echo "asan: sanitizer reports in the tests' output (above; all of it: build/asan/Testing/Temporary/LastTest.log)"
  exit 1
fi
exit "$status"
