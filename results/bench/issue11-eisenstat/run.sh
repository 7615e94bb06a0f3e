#!/usr/bin/env bash
# v7: block-Jacobi against incomplete_cholesky on the 3k packings, one thread each.
bin=${BIN:-build/release/app/sinter}; pk=${PK:?3k packings dir}
export OMP_NUM_THREADS=1
one() { # LABEL PACKING JSON
  echo "$3" > "$1__$2.json"
  /usr/bin/time -f "%e %U" -o "$1__$2.time" $bin simulate --packing $pk/$2.sinp --params "$1__$2.json" --out "$1__$2.csv" --threads 1 > "$1__$2.log" 2>&1
}
for p in s3k_z4_lognormal s3k_z4_mono; do
 for v in variable_z constant_z8; do
  for pc in block_jacobi incomplete_cholesky; do
   one "${v}_$pc" $p "{\"model\": {\"variant\": \"$v\"}, \"quasi_static\": {\"preconditioner\": \"$pc\"}, \"stop\": {\"density\": 0.90}}" &
   [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
  done
 done
done
wait
