# acc.sh BIN DIR VARIANT LABEL TOL [EXTRA]: the four 3,000-particle packings of results/step-control/
# (in $PK, default /work/pk) until density 0.90 at error tolerance TOL; VARIANT var or c8; EXTRA is
# spliced into "quasi_static" (e.g. '"error_contacts":"lasting",' with issue11-error-contacts.patch);
# the environment is passed through (SINTER_THETA=1 with issue11-birth-timing.patch).
bin=$1; d=$2; v=$3; lab=$4; tol=$5; extra=${6:-}
cd $d
for p in s3k_z4_lognormal s3k_z4_mono s3k_z6_lognormal s3k_z6_mono; do
  if [ "$v" = c8 ]; then m='"model":{"variant":"constant_z8"},'; else m=''; fi
  echo "{$m\"quasi_static\":{$extra\"error_tolerance\":$tol},\"stop\":{\"density\":0.90}}" > ${lab}__$p.json
  /usr/bin/time -f "%e %U" -o ${lab}__$p.time $bin simulate --packing ${PK:-/work/pk}/$p.sinp --params ${lab}__$p.json --out ${lab}__$p.csv --threads 1 > ${lab}__$p.log 2>&1
done
