#!/usr/bin/env bash
# CG tolerance against accuracy (issue 11): the four 3,000-particle packings of results/step-control
# (mono and log-normal, Z0 = 4 and 6), default step control (error 3e-4), CG tolerance 1e-2 .. 1e-4,
# against a reference at error 3e-5 and CG 1e-8; until density 0.90. One thread each.
#   bash results/cg-tolerance/run.sh BUILD/app/sinter PACKING_DIR OUT_DIR
#   python3 tools/step-control-check.py OUT_DIR --out results/cg-tolerance/table.md
set -euo pipefail
bin=$(realpath "$1"); pk=$(realpath "$2"); out=$3
mkdir -p "$out" && cd "$out"
one() {  # LABEL PACKING PARAMS
  echo "$3" > "$1__$2.json"
  /usr/bin/time -f "%e %U" -o "$1__$2.time" "$bin" simulate --packing "$pk/$2.sinp" --params "$1__$2.json" \
    --out "$1__$2.csv" > "$1__$2.log" 2>&1
}
for p in s3k_z4_lognormal s3k_z6_lognormal s3k_z4_mono s3k_z6_mono; do
  for cg in 1e-3 3e-3 1e-2 3e-4 1e-4; do
    one "error_3e-4_cg$cg" $p "{\"quasi_static\": {\"cg_tolerance\": $cg}, \"stop\": {\"density\": 0.90}}"
  done
  one ref $p '{"quasi_static": {"error_tolerance": 3e-5, "cg_tolerance": 1e-8}, "stop": {"density": 0.90}}'
done
