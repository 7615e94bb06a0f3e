#!/bin/bash
# First solves of four paper packings (benchmarks 26): block-Jacobi under the drags, and block-
# Jacobi over low-Z clusters; one thread.
#   BIN=build/release/bench/precond_probe PK=PAPER_PACKINGS bash first-solves-drag.sh
BIN=${BIN:-build/release/bench/precond_probe}
PK=${PK:-/tmp/camp5/work/packings}
export OMP_NUM_THREADS=1
for id in 1c68d1574e39 2198d19067af 85967a4bbe11 354d2fb5ebca; do
  f=$(ls $PK/$id*.sinp)
  echo "== $id"
  for d in "1e-6 1e-6" "1e-5 1e-5" "1e-4 1e-4" "1e-3 1e-3" "1e-6 1e-4" "1e-6 3e-4" "1e-6 1e-3" "1e-6 3e-3"; do
    set -- $d
    echo "background_drag $1 rotational_drag $2: $(PROBE_DRAG=$1 PROBE_ROT=$2 $BIN $f 1e-3 1 bj | grep block_jacobi)"
  done
  for zc in "2 8" "3 8" "3 16" "4 64"; do
    set -- $zc
    echo "rotational_drag 1e-6, $(PROBE_ROT=1e-6 CBJ_Z=$1 CBJ_CAP=$2 $BIN $f 1e-3 1 cbj | grep cluster_jacobi)"
  done
done
