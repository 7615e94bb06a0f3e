#!/bin/bash
# usage: packs.sh SINTER OUTDIR: 14 sinter pack configurations (the last 8 those of tests/test_packing.cpp)
S=$1; O=$2; mkdir -p $O
while read name args; do
  [ -z "$name" ] && continue
  nice -n 19 $S pack $args --quiet --out $O/$name.sinp 2> $O/$name.log || echo "FAIL $name" >> $O/$name.log
done <<'LIST'
m3k-556-z4 --n 3000 --density 0.556 --z0 4 --seed 3 --threads 1
m3k-630-z6 --n 3000 --density 0.630 --z0 6 --seed 3 --threads 2
l3k-556-z6 --n 3000 --density 0.556 --z0 6 --distribution lognormal --seed 4 --threads 2
l3k-631-z4 --n 3000 --density 0.631 --z0 4 --distribution lognormal --seed 4 --threads 1
m2k-631-z4 --n 2000 --density 0.631 --z0 4 --seed 5 --threads 2
l2k-631-z6 --n 2000 --density 0.631 --z0 6 --distribution lognormal --seed 5 --threads 2
t800-556-z4 --n 800 --density 0.556 --z0 4 --seed 7 --threads 1
t800-556-z6 --n 800 --density 0.556 --z0 6 --seed 7 --threads 1
t800-565-z5l --n 800 --density 0.565 --z0 5 --distribution lognormal --seed 7 --threads 1
t600-631-z4l --n 600 --density 0.631 --z0 4 --distribution lognormal --seed 7 --threads 1
t700-565-z5l --n 700 --density 0.565 --z0 5 --distribution lognormal --seed 7 --threads 1
t500-556-z5 --n 500 --density 0.556 --z0 5 --seed 7 --threads 1
t600-630-z4 --n 600 --density 0.630 --z0 4 --seed 7 --threads 1
t300-630-z6 --n 300 --density 0.630 --z0 6 --seed 7 --threads 1
LIST
