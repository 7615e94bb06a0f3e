# ab.sh: BIN=sinter OUT=DIR PK=PACKINGS bash ab.sh -- model version 6: z_extrapolation_branch open_pores
# (default) against switched (version 5), variable Z (constant Z = 8 reads no negative weight), the
# four 3,000-particle packings of results/step-control/, defaults otherwise, one thread, two at a time
cd ${OUT:-.}
for p in s3k_z4_lognormal s3k_z6_lognormal s3k_z4_mono s3k_z6_mono; do
  for m in open_pores switched; do
    echo "{\"model\":{\"z_extrapolation_branch\":\"$m\"},\"stop\":{\"density\":0.90}}" > ${m}__$p.json
    /usr/bin/time -f "%e %U" -o ${m}__$p.time ${BIN:-sinter} simulate --packing ${PK:-/work/pk}/$p.sinp \
      --params ${m}__$p.json --out ${m}__$p.csv --threads 1 > ${m}__$p.log 2>&1 &
  done
  wait
done
