#!/bin/bash
# Issue 15 (neighbour search written once, generate_packing in steps): old (main 4c3ce46) and new
# binaries alternated in one sitting. Usage: issue15c-ab.sh DIR, DIR holding sinter_old,
# sinter_new, bench_old, bench_new. Logs: DIR/*.json (Google Benchmark), DIR/pack.log.
set -e
D=$1; cd "$D"
for r in 1 2 3; do
  for b in old new; do
    /usr/bin/time -f "pack $b run $r: wall %e s user %U s sys %S s" nice -n 19 ./sinter_$b pack --n 12000 \
      --density 0.631 --z0 6 --distribution lognormal --seed 1 --threads 1 --quiet --out pack_${b}_$r.sinp \
      2>> pack.log
    OMP_WAIT_POLICY=PASSIVE nice -n 19 ./bench_$b \
      --benchmark_filter='BM_LawKernel/cells:(14|23)/Z:(6|10)/kernel:[012]/gen:0$|BM_Stage/cells:23/Z:(6|10)/thr:1/shuf:0/stage:1/gen:0$' \
      --benchmark_repetitions=5 --benchmark_min_time=0.1 --benchmark_format=json --benchmark_out=law_${b}_$r.json > /dev/null
    OMP_WAIT_POLICY=PASSIVE nice -n 19 ./bench_$b --benchmark_filter='BM_Step/cells:(14/Z:(6|10)|23/Z:6)/thr:1/gen:0/' \
      --benchmark_repetitions=2 --benchmark_format=json --benchmark_out=step_${b}_$r.json > /dev/null
  done
done
