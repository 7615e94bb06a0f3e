# ab.sh: BIN=sinter OUT=DIR PK=PACKINGS bash ab.sh -- model version 5: branch_switch ramp (default) and jump,
# variable Z and constant Z = 8, the four 3,000-particle packings of results/step-control/, defaults, one thread
cd ${OUT:-.}
for v in var c8; do for sw in ramp jump; do for p in s3k_z4_lognormal s3k_z4_mono s3k_z6_lognormal s3k_z6_mono; do
  if [ "$v" = c8 ]; then m='"variant":"constant_z8",'; else m=''; fi
  echo "{\"model\":{$m\"branch_switch\":\"$sw\"},\"stop\":{\"density\":0.90}}" > ${v}_${sw}__$p.json
  /usr/bin/time -f "%e %U" -o ${v}_${sw}__$p.time ${BIN:-sinter} simulate --packing ${PK:-/work/pk}/$p.sinp --params ${v}_${sw}__$p.json --out ${v}_${sw}__$p.csv --threads 1 > ${v}_${sw}__$p.log 2>&1
done; done; done
