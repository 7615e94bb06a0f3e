#!/usr/bin/env bash
# Predicted start rates (quasi_static.start_rates, issue 11): the four 3,000-particle packings of
# results/step-control (mono and log-normal, Z0 = 4 and 6), against the reference of
# results/cg-tolerance (error 3e-5, CG 1e-8), until density 0.90, one thread each.
#   bash results/start-rates/run.sh BUILD/app/sinter PACKING_DIR OUT_DIR   (OUT_DIR holds ref__*.csv)
#   python3 tools/step-control-check.py OUT_DIR --out results/start-rates/table.md
set -euo pipefail
bin=$(realpath "$1"); pk=$(realpath "$2"); out=$3
mkdir -p "$out" && cd "$out"
one() {  # LABEL PACKING PARAMS
  echo "$3" > "$1__$2.json"
  /usr/bin/time -f "%e %U" -o "$1__$2.time" "$bin" simulate --packing "$pk/$2.sinp" --params "$1__$2.json" \
    --out "$1__$2.csv" > "$1__$2.log" 2>&1
}
for p in s3k_z4_lognormal s3k_z6_lognormal s3k_z4_mono s3k_z6_mono; do
  one error_3e-4_cg1e-3 $p '{"quasi_static": {"cg_tolerance": 1e-3}, "stop": {"density": 0.90}}'
  one error_3e-4_cg1e-3_predicted $p '{"quasi_static": {"cg_tolerance": 1e-3, "start_rates": "predicted"}, "stop": {"density": 0.90}}'
  one error_2e-4_cg1e-3_predicted $p '{"quasi_static": {"cg_tolerance": 1e-3, "error_tolerance": 2e-4, "start_rates": "predicted"}, "stop": {"density": 0.90}}'
done
