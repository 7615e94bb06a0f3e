#!/bin/bash
# BoomerAMG against block-Jacobi, first solve from zero, one thread (benchmarks 26).
#   BIN=build/release/bench/boomer_probe PK=/tmp/camp5/work/packings bash run.sh
BIN=${BIN:-build/release/bench/boomer_probe}
PK=${PK:-/tmp/camp5/work/packings}
export OMP_NUM_THREADS=1
for id in 1c68d1574e39 2198d19067af 85967a4bbe11 354d2fb5ebca; do
  f=$(ls $PK/$id*.sinp)
  for theta in 0.25 0.5 0.7; do
    BAMG_THETA=$theta $BIN $f 1e-3 plain,nodal 2>&1 | grep -E "^packing|^block|^boomer|operator =|grid ="
  done
done
