#!/bin/bash
# Issue 11: block-Jacobi against the block incomplete factorisation on the four slowest-per-solve
# paper runs (setups 2 and 4, Z0 = 4, both variants, replicate 0), side by side, one thread each.
# usage: issue11-ic-ab.sh SINTER PAPER_WORK_DIR OUT_DIR
set -euo pipefail
S=$1; W=$2; O=$3
mkdir -p "$O"
for run in 186c6b85e2e716aaa52da0411c0d06642c932e2a0dac7ef729557e9bdd8d298d:e8d039ed70e4e67e1b50f608673863c0693ad51db4d7cd5fa87d0563300d1552 \
           874d692bc430ef20ac51c3922ab5eafcf144c0c785676c2277acf7c8a216c75a:67c04b751d7af54c3a851fc6f233fcc9f243c9eb5afb961e9d5b474f66827cdd \
           f0e29375c1608c868d40067da5b31252d6f48cdefd22bcb060b86878c46f8c14:e8d039ed70e4e67e1b50f608673863c0693ad51db4d7cd5fa87d0563300d1552 \
           2260aa07a6fd539a8ceca7fd5168a10338424763d48e2bf54e2bd621bb0e4f2a:67c04b751d7af54c3a851fc6f233fcc9f243c9eb5afb961e9d5b474f66827cdd; do
  id=${run%%:*}; pk=${run##*:}; s=${id:0:8}
  cp "$W/runs/$id/params.json" "$O/$s-bj.json"
  python3 -c "import json,sys; p=json.load(open(sys.argv[1])); p['quasi_static']['preconditioner']='incomplete_cholesky'; json.dump(p,open(sys.argv[2],'w'))" "$O/$s-bj.json" "$O/$s-ic.json"
  for pc in bj ic; do
    /usr/bin/time -f "$s $pc user_s %U wall_s %e maxrss_kB %M" "$S" simulate --packing "$W/packings/$pk.sinp" \
      --params "$O/$s-$pc.json" --out "$O/$s-$pc.csv" > /dev/null 2> "$O/$s-$pc.err" &
  done
  wait
  for pc in bj ic; do echo "$(tail -n 1 "$O/$s-$pc.err") | $(grep '^stopped' "$O/$s-$pc.err")"; done
done
