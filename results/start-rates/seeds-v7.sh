#!/usr/bin/env bash
# Predicted start rates at model version 7 on the eight 3,000-particle log-normal Z0 = 4 packings of
# results/drag/seeds.sh, against their version-7 references (results/drag/seeds-refs.sh, `ref7`,
# linked here as `ref`), until density 0.90, one thread each.
#   BIN=... SEEDS=DIR_OF_seeds.sh bash results/start-rates/seeds-v7.sh OUT_DIR
#   python3 tools/step-control-check.py OUT_DIR --out results/start-rates/table-v7-seeds.md
set -euo pipefail
bin=$(realpath "${BIN:?}"); seeds=$(realpath "${SEEDS:?}"); out=$1
mkdir -p "$out" && cd "$out"
export OMP_NUM_THREADS=1
for s in 2 3 4 5 6 7 8 9; do
  for e in csv time log; do ln -sf "$seeds/ref7__ln_$s.$e" "ref__ln_$s.$e"; done
  for set in "default {}" "predicted3e-4 {\"start_rates\": \"predicted\"}" \
             "predicted2.5e-4 {\"start_rates\": \"predicted\", \"error_tolerance\": 2.5e-4}" \
             "predicted2e-4 {\"start_rates\": \"predicted\", \"error_tolerance\": 2e-4}"; do
    label=${set%% *}; qs=${set#* }; f=${label}__ln_$s
    echo "{\"quasi_static\": $qs, \"stop\": {\"density\": 0.90}}" > $f.json
    /usr/bin/time -f "%e %U" -o $f.time "$bin" simulate --packing "$seeds/ln_$s.sinp" --params $f.json --out $f.csv \
      --threads 1 > $f.log 2>&1
  done
done
