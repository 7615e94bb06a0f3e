#!/usr/bin/env bash
# Old (tree before the change) against new neighbour-list build, side by side, one thread each,
# alternating which binary starts first; the paper parameters (variable Z) on full-size packings.
#   OLD=... NEW=... PK=... bash ab.sh OUT_DIR
set -euo pipefail
out=$1; mkdir -p "$out"; cd "$out"
export OMP_NUM_THREADS=1
echo '{"model": {"variant": "variable_z"}, "scheme": "quasi_static", "temperature": {"start_C": 1150, "segments": [{"ramp_K_per_min": 25, "to_C": 1350}, {"hold_s": 0}]}, "stop": {"density": 0.90, "time_s": 36000}}' > run.json
for pk in 1c68d1574e394624c97a3694f265f475460e2199459ccf9a88a307c295d0469d 354d2fb5ebcab6672c6d474f63cc56055bfcb3484880f29cbdff799613d0d76a 2198d19067af05538081ff7be3398b82ff6f93b8afd7dab9b9fa8a4798702bd5; do
  for rep in 1 2 3; do
    for b in old new; do
      bin=$OLD; [ $b = new ] && bin=$NEW
      /usr/bin/time -f "%e %U" -o ${pk:0:8}_${b}_$rep.time $bin simulate --packing $PK/$pk.sinp --params run.json \
        --out ${pk:0:8}_${b}_$rep.csv --threads 1 > ${pk:0:8}_${b}_$rep.log 2>&1 &
    done
    wait
  done
done
