#!/usr/bin/env bash
# The rotational drag on the slowest paper runs (setup 2, Z0 = 4, packing 1c68d157..., both
# variants, their paper parameters from results/paper.db), one thread each, two at a time.
#   bash results/drag/fullsize.sh BUILD/app/sinter PACKING_DIR OUT_DIR
set -euo pipefail
bin=$(realpath "$1"); pk=$(realpath "$2"); out=$3; db=$(realpath results/paper.db)
mkdir -p "$out" && cd "$out"
export OMP_NUM_THREADS=1
packing=1c68d1574e394624c97a3694f265f475460e2199459ccf9a88a307c295d0469d
for v in variable_z constant_z8; do
  sqlite3 "$db" "select params from runs where setup='2' and z0=4 and variant='$v' and packing_id='$packing'" > paper_$v.json
done
for r in 1e-6 1e-4 3e-4 1e-3 3e-3; do
  for v in variable_z constant_z8; do
    python3 -c "import json,sys; p=json.load(open('paper_$v.json')); p['quasi_static']['rotational_drag']=$r; json.dump(p, open('rot${r}_$v.json','w'))"
    /usr/bin/time -f "%e %U" -o rot${r}_$v.time "$bin" simulate --packing "$pk/$packing.sinp" --params rot${r}_$v.json \
      --out rot${r}_$v.csv --threads 1 > rot${r}_$v.log 2>&1 &
    [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
  done
done
wait
for f in rot*.log; do echo "${f%.log} $(cat ${f%.log}.time) $(grep stopped $f | sed 's/.*steps;//')"; done
