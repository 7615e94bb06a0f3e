#!/usr/bin/env bash
# Predicted start rates at model version 7 (issue 11, session 18): the four 3,000-particle packings, variable Z,
# against a reference of the same model (error 3e-5, CG 1e-8), until density 0.90, one thread each.
#   BIN=... PK=... bash run.sh OUT_DIR
set -euo pipefail
bin=$(realpath "${BIN:?}"); pk=$(realpath "${PK:?}"); out=$1
mkdir -p "$out" && cd "$out"
export OMP_NUM_THREADS=1
one() {  # LABEL PACKING PARAMS
  [ -s "$1__$2.time" ] && return 0
  echo "$3" > "$1__$2.json"
  /usr/bin/time -f "%e %U" -o "$1__$2.time" "$bin" simulate --packing "$pk/$2.sinp" --params "$1__$2.json" \
    --out "$1__$2.csv" --threads 1 > "$1__$2.log" 2>&1
}
for p in s3k_z4_lognormal s3k_z6_lognormal s3k_z4_mono s3k_z6_mono; do
  one ref $p '{"quasi_static": {"error_tolerance": 3e-5, "cg_tolerance": 1e-8}, "stop": {"density": 0.90}}' &
  one default $p '{"stop": {"density": 0.90}}' &
  wait
  one predicted3e-4 $p '{"quasi_static": {"start_rates": "predicted"}, "stop": {"density": 0.90}}' &
  one predicted2.5e-4 $p '{"quasi_static": {"start_rates": "predicted", "error_tolerance": 2.5e-4}, "stop": {"density": 0.90}}' &
  wait
  one predicted2e-4 $p '{"quasi_static": {"start_rates": "predicted", "error_tolerance": 2e-4}, "stop": {"density": 0.90}}'
done
