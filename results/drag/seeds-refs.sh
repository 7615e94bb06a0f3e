#!/usr/bin/env bash
# References for the log-normal packings of seeds.sh (step error 3e-5, CG 1e-8), so that every
# setting's accuracy can be read per packing and as a median over eight (results/drag/paired.py):
# `ref` with version 6's drag (1e-6 on the rotations), `ref7` with version 7's (1e-4).
#   bash results/drag/seeds-refs.sh BUILD/app/sinter OUT_DIR      (OUT_DIR of seeds.sh)
set -euo pipefail
bin=$(realpath "$1"); cd "$2"
export OMP_NUM_THREADS=1
for ref in "ref 1e-6" "ref7 1e-4"; do
  set -- $ref
  for seed in 2 3 4 5 6 7 8 9; do
    pk=ln_$seed
    [ -s $1__$pk.csv ] && continue
    echo "{\"quasi_static\": {\"error_tolerance\": 3e-5, \"cg_tolerance\": 1e-8, \"rotational_drag\": $2}, \"stop\": {\"density\": 0.90}}" > $1__$pk.json
    /usr/bin/time -f "%e %U" -o $1__$pk.time "$bin" simulate --packing $pk.sinp --params $1__$pk.json --out $1__$pk.csv \
      --threads 1 > $1__$pk.log 2>&1 &
    [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
  done
done
wait
