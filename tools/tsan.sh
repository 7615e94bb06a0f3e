#!/usr/bin/env bash
# Race check of the OpenMP paths (docs/reliability.md, "Sanitizers"): the tests that run the
# solver, its assembly, the neighbour list and the packing generator with 2 threads, built by
# clang with ThreadSanitizer and LLVM's libomp, run with the Archer tool, which tells TSan about
# OpenMP's barriers and other synchronisation (without it TSan reports races on them).
# Extra arguments go to ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
archer=/usr/lib/llvm-14/lib/libarcher.so
# A clang build compiles all of law_pass.cpp with AVX-512 (CMakeLists.txt). The preset also
# turns off floating-point contraction: clang would fuse the baseline kernel's law (compiled
# there with FMA) but not ContactLaw::evaluate in the tests, and LawPass.ZWeightTableEqualsEvaluate
# asks for bitwise equality (g++ keeps the baseline kernel baseline).
if ! grep -qw avx512f /proc/cpuinfo; then
  echo "tsan: SKIPPED: this CPU has no AVX-512, which a clang build of the law pass needs"
  exit 0
fi
[ -e "$archer" ] || { echo "tsan: $archer is missing (tools/install-deps.sh installs libomp-14-dev)"; exit 1; }
cmake --preset tsan >/dev/null
cmake --build --preset tsan
# Archer must really be loaded (the preset's environment names it): one short 2-thread test,
# and its announcement.
log=$(mktemp)
trap 'rm -f "$log"' EXIT
ctest --preset tsan -V -R '^NeighborList\.EqualsBruteForce' >"$log" 2>&1 || { cat "$log"; exit 1; }
grep -q "Archer detected OpenMP application with TSan" "$log" || { cat "$log"; echo "tsan: Archer did not load"; exit 1; }
ctest --preset tsan -j2 "$@"
