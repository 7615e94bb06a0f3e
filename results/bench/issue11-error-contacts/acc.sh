# acc.sh BIN DIR VARIANT LABEL ERRCONTACTS TOL
# PK: the directory of the 3,000-particle packings of results/step-control/ (sinter pack, seed 1)
bin=$1; d=$2; v=$3; lab=$4; ec=$5; tol=$6
cd $d
for p in s3k_z4_lognormal s3k_z4_mono s3k_z6_lognormal s3k_z6_mono; do
  if [ "$v" = c8 ]; then m='"model":{"variant":"constant_z8"},'; else m=''; fi
  echo "{$m\"quasi_static\":{\"error_contacts\":\"$ec\",\"error_tolerance\":$tol},\"stop\":{\"density\":0.90}}" > ${lab}__$p.json
  /usr/bin/time -f "%e %U" -o ${lab}__$p.time $bin simulate --packing ${PK:-/work/pk}/$p.sinp --params ${lab}__$p.json --out ${lab}__$p.csv --threads 1 > ${lab}__$p.log 2>&1
done
