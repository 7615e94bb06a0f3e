# extrapolated-ab.sh: BIN=sinter PK=DIR bash extrapolated-ab.sh VARIANTS PACKINGS -- warm start of the predictor solve: the start
# rates (old) against their linear extrapolation in time (SINTER_EXTRAP=1), side by side, one thread
for p in $2; do
  for v in $1; do
    echo "{\"model\":{\"variant\":\"$v\"},\"stop\":{\"density\":0.90}}" > $v.json
    for m in old new; do
      env $( [ $m = new ] && echo SINTER_EXTRAP=1 ) /usr/bin/time -f "%e %U" -o ${m}__${v}__$p.time ${BIN:-sinter} simulate --packing ${PK:-/work/pk}/$p.sinp \
        --params $v.json --out ${m}__${v}__$p.csv --threads 1 > ${m}__${v}__$p.log 2>&1 &
    done
    wait
  done
done
