#!/usr/bin/env bash
# Background drag against accuracy and CG work (issue 11): the four 3,000-particle packings
# (mono and log-normal, Z0 = 4 and 6), default settings but the drag, against the reference of
# results/cg-tolerance (step error 3e-5, CG 1e-8) with the drag of model version 6 (1e-6 on every
# degree of freedom); until density 0.90. One thread each, two at a time.
#   transD: background_drag = rotational_drag = D (every degree of freedom, as before version 7)
#   rotR:   background_drag 1e-6, rotational_drag R (R = 1e-4 is version 7's default)
#   bash results/drag/run.sh BUILD/app/sinter PACKING_DIR OUT_DIR
#   python3 tools/step-control-check.py OUT_DIR --out results/drag/table.md
set -euo pipefail
bin=$(realpath "$1"); pk=$(realpath "$2"); out=$3
mkdir -p "$out" && cd "$out"
export OMP_NUM_THREADS=1
one() {  # LABEL PACKING PARAMS
  [ -s "$1__$2.time" ] && return 0
  echo "$3" > "$1__$2.json"
  /usr/bin/time -f "%e %U" -o "$1__$2.time" "$bin" simulate --packing "$pk/$2.sinp" --params "$1__$2.json" \
    --out "$1__$2.csv" --threads 1 > "$1__$2.log" 2>&1
}
run_packing() {  # PACKING: every setting and its reference, in turn
  for d in 1e-6 1e-5 2e-5 3e-5 5e-5 1e-4 1e-3 1e-2; do
    one "trans$d" $1 "{\"quasi_static\": {\"background_drag\": $d, \"rotational_drag\": $d}, \"stop\": {\"density\": 0.90}}"
  done
  for r in 1e-5 1e-4 1e-3 1e-2; do
    one "rot$r" $1 "{\"quasi_static\": {\"rotational_drag\": $r}, \"stop\": {\"density\": 0.90}}"
  done
  one ref $1 '{"quasi_static": {"error_tolerance": 3e-5, "cg_tolerance": 1e-8, "rotational_drag": 1e-6}, "stop": {"density": 0.90}}'
}
for p in s3k_z4_lognormal s3k_z4_mono s3k_z6_lognormal s3k_z6_mono; do
  run_packing $p &
  [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
done
wait
