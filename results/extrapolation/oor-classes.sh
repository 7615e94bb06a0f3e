#!/usr/bin/env bash
# Where the out-of-range law evaluations lie in s, by class (results/extrapolation/README.md):
# one packing seed (the lowest) per setup and Z0 of results/extrapolation.work, both variants,
# the default treatment, until density 0.90, with a sinter built from main plus oor-classes.patch
# (a counter printed per assembly; not in the tree). One line per run: the run's final shares.
#   bash results/extrapolation/oor-classes.sh PATCHED_SINTER results/extrapolation.work/packings > OUT.txt
set -euo pipefail
bin=$1; pk=$2
python3 - "$pk" <<'PY' | while read -r label file; do
import glob, json, os, sys
best = {}
for f in glob.glob(os.path.join(sys.argv[1], "*.json")):
    d = json.load(open(f)); p = d.get("params", d)
    key = (p["distribution"], p["density"], p["target_z"] if "target_z" in p else p.get("z0"))
    if key not in best or p["seed"] < best[key][0]:
        best[key] = (p["seed"], f[:-5] + ".sinp")
for (dist, rho, z0), (seed, f) in sorted(best.items()):
    print(f"{dist}_{rho}_z{z0}", f)
PY
  for v in variable_z constant_z8; do
    echo "{\"model\": {\"variant\": \"$v\"}, \"stop\": {\"density\": 0.90}}" > /tmp/oor-classes-$$.json
    line=$(SINTER_OORHIST=1 "$bin" simulate --packing "$file" --params /tmp/oor-classes-$$.json --out /dev/null --threads 1 2>&1 | grep '^OOR' | tail -n 1)
    echo "$label $v $line"
  done
done
rm -f /tmp/oor-classes-$$.json
