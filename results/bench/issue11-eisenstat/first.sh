#!/usr/bin/env bash
# SINTER_IC_SOLVES=k (the first k solves by the block incomplete factorisation) and SINTER_TRACE_CG
# (one line per solve) exist only with eisenstat-packed.patch applied.
bin=${BIN:-build/release/app/sinter}; pk=${PK:?paper packings dir}
export OMP_NUM_THREADS=1 SINTER_TRACE_CG=1
P=${P:-1c68d1574e394624c97a3694f265f475460e2199459ccf9a88a307c295d0469d}; V=${V:-variable_z}
one() { # LABEL ICSOLVES
  f=$1
  echo "{\"model\": {\"variant\": \"$V\"}, \"scheme\": \"quasi_static\", \"temperature\": {\"start_C\": 1150, \"segments\": [{\"ramp_K_per_min\": 25, \"to_C\": 1350}, {\"hold_s\": 0}]}, \"stop\": {\"density\": 0.90, \"time_s\": 36000}}" > $f.json
  SINTER_IC_SOLVES=$2 /usr/bin/time -f "%e %U" -o $f.time $bin simulate --packing $pk/$P.sinp --params $f.json --out $f.csv --threads 1 > $f.log 2> $f.err
}
one first_${V}_ic0_$TAG 0 &
one first_${V}_ic1_$TAG 1 &
wait
one first_${V}_ic2_$TAG 2 &
one first_${V}_ic4_$TAG 4 &
wait
