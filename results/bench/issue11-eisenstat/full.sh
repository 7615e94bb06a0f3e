#!/usr/bin/env bash
# v7 full size, one thread each, side by side: block-Jacobi against incomplete_cholesky
bin=${BIN:-build/release/app/sinter}; pk=${PK:?paper packings dir}
export OMP_NUM_THREADS=1
one() { # LABEL PACKINGID VARIANT PC
  f=$1
  echo "{\"model\": {\"variant\": \"$3\"}, \"quasi_static\": {\"preconditioner\": \"$4\"}, \"scheme\": \"quasi_static\", \"temperature\": {\"start_C\": 1150, \"segments\": [{\"ramp_K_per_min\": 25, \"to_C\": 1350}, {\"hold_s\": 0}]}, \"stop\": {\"density\": 0.90, \"time_s\": 36000}}" > $f.json
  /usr/bin/time -f "%e %U" -o $f.time $bin simulate --packing $pk/$2.sinp --params $f.json --out $f.csv --threads 1 > $f.log 2>&1
}
P=${P:-1c68d1574e394624c97a3694f265f475460e2199459ccf9a88a307c295d0469d}
V=${V:-variable_z}
one full_${V}_bj_$TAG $P $V block_jacobi &
one full_${V}_ic_$TAG $P $V incomplete_cholesky &
wait
