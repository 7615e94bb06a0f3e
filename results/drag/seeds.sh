#!/usr/bin/env bash
# The drag's bias, paired: eight 3,000-particle packings of each kind (seeds 2-9; log-normal at
# 0.565 and mono at 0.556, Z0 = 4), each run at every setting; python3 results/drag/paired.py
# compares each setting with the version-6 drag (rot1e-6) on the same packing.
#   bash results/drag/seeds.sh BUILD/app/sinter OUT_DIR
#   python3 results/drag/paired.py OUT_DIR ln,mono rot1e-6 > results/drag/paired.txt
set -euo pipefail
bin=$(realpath "$1"); out=$2
mkdir -p "$out" && cd "$out"
export OMP_NUM_THREADS=1
for seed in 2 3 4 5 6 7 8 9; do
  [ -s ln_$seed.sinp ] || "$bin" pack --n 3000 --density 0.565 --z0 4 --distribution lognormal --seed $seed --out ln_$seed.sinp > /dev/null
  [ -s mono_$seed.sinp ] || "$bin" pack --n 3000 --density 0.556 --z0 4 --distribution mono --seed $seed --out mono_$seed.sinp > /dev/null
done
settings=(  # label, quasi_static options
  'rot1e-6 "rotational_drag": 1e-6'
  'cg9e-4 "rotational_drag": 1e-6, "cg_tolerance": 9e-4'
  'rot1e-4 "rotational_drag": 1e-4'
  'rot2e-4 "rotational_drag": 2e-4'
  'rot3e-4 "rotational_drag": 3e-4'
  'rot1e-3 "rotational_drag": 1e-3'
  'trans1e-5 "background_drag": 1e-5, "rotational_drag": 1e-5'
  'trans1e-5rot1e-4 "background_drag": 1e-5, "rotational_drag": 1e-4'
  'trans2e-5rot1e-4 "background_drag": 2e-5, "rotational_drag": 1e-4'
)
for pk in ln_{2..9} mono_{2..9}; do
  for s in "${settings[@]}"; do
    label=${s%% *}; opts=${s#* }
    [ -s "${label}__$pk.csv" ] && continue
    echo "{\"quasi_static\": {$opts}, \"stop\": {\"density\": 0.90}}" > "${label}__$pk.json"
    "$bin" simulate --packing $pk.sinp --params "${label}__$pk.json" --out "${label}__$pk.csv" --threads 1 \
      > "${label}__$pk.log" 2>&1 &
    [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
  done
done
wait
