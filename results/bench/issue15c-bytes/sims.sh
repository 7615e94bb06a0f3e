#!/bin/bash
# usage: PACKINGS=DIR sims.sh SINTER OUTDIR: 9 simulate runs (3 packings x quasi-static error, strain, explicit)
S=$1; O=$2; mkdir -p $O; P=${PACKINGS:?set PACKINGS to the dir of packs.sh outputs}; D=$(dirname "$0")
for pk in t800-556-z4 l3k-631-z4 t800-565-z5l; do
  for prm in qs-error qs-strain explicit; do
    th=1; [ $pk = l3k-631-z4 ] && th=2
    nice -n 19 $S simulate --packing $P/$pk.sinp --params $D/$prm.json --out $O/$pk-$prm.csv --threads $th \
      --final-configuration $O/$pk-$prm-final.sinp > $O/$pk-$prm.log 2>&1 || echo "FAIL rc=$?" >> $O/$pk-$prm.log
  done
done
