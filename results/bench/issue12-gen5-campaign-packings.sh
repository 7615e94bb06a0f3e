#!/bin/bash
# usage: issue12-gen5-campaign-packings.sh SINTER DB STUDY OUTDIR
# Remakes the packings of STUDY's runs in DB one at a time on one core (the other core idle), with
# the campaign's parameters (the derived seeds; every other parameter at its default, as in
# studies/paper.json), and prints user s per packing.
S=$1; DB=$2; STUDY=$3; T=$4; mkdir -p $T
sqlite3 -separator ' ' "$DB" "SELECT DISTINCT p.packing_id, json_extract(p.params,'$.n_particles'), json_extract(p.params,'$.density'),
  json_extract(p.params,'$.target_z'), json_extract(p.params,'$.distribution'), json_extract(p.params,'$.seed'), json_extract(r.axes,'$.setup')
  FROM runs r JOIN packings p USING (packing_id) WHERE r.study = '$STUDY' ORDER BY 7, 4" |
while read id n rho z dist seed setup; do
  /usr/bin/time -f "setup $setup z0 $z seed $seed ${id:0:12}: %U user %e wall %M kB" $S pack --n $n --density $rho --z0 $z \
    --distribution $dist --seed $seed --threads 1 --quiet --out $T/${id:0:12}.sinp 2>&1 | tail -1
done
