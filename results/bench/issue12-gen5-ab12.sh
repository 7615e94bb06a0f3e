#!/bin/bash
# usage: ab12.sh OLD NEW OUTDIR -- the 12 paper samples (setup parameters of studies/paper.json, seed 1, one thread):
# for each sample the old and the new generator run at the same time, one core each.
O=$1; N=$2; T=$3; mkdir -p $T
run() { local b=$1 tag=$2; shift 2; /usr/bin/time -f "$tag $1 %U user %e wall %M kB" $b pack --n $2 --density $3 --z0 $4 --distribution $5 --seed 1 --threads 1 --quiet --out $T/$1.$tag.sinp > $T/$1.$tag.log 2>&1; }
jobs=("s1z4 49000 0.556 4 mono" "s1z5 49000 0.556 5 mono" "s1z6 49000 0.556 6 mono" "s2z4 33000 0.565 4 lognormal" "s2z5 33000 0.565 5 lognormal" "s2z6 33000 0.565 6 lognormal" "s3z4 56000 0.63 4 mono" "s3z5 56000 0.63 5 mono" "s3z6 56000 0.63 6 mono" "s4z4 38000 0.631 4 lognormal" "s4z5 38000 0.631 5 lognormal" "s4z6 38000 0.631 6 lognormal")
for j in "${jobs[@]}"; do run $O old $j & run $N new $j & wait; done
for f in $T/*.log; do tail -1 $f; done
