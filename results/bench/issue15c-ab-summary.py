#!/usr/bin/env python3
"""Summary of issue15c-ab.sh: per benchmark the CPU time per iteration, per invocation the
minimum over its repetitions, then the median over the 3 invocations, old and new; the ratio
new / old of the medians, the per-invocation ratios and the minimum over all repetitions.
The pack rows: wall and user seconds of `sinter pack`, median of the 3 runs.
Usage: issue15c-ab-summary.py DIR"""
import json, re, statistics, sys
from collections import defaultdict

d = sys.argv[1]
best = defaultdict(dict)   # name -> (bin, run) -> min cpu ms
allmin = defaultdict(dict)  # name -> bin -> min over all
for kind in ("law", "step"):
    for b in ("old", "new"):
        for r in (1, 2, 3):
            try:
                js = json.load(open(f"{d}/{kind}_{b}_{r}.json"))
            except FileNotFoundError:
                continue
            for x in js["benchmarks"]:
                if x.get("run_type") != "iteration":
                    continue
                name = x["run_name"]
                unit = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[x["time_unit"]]
                t = x["cpu_time"] * unit
                k = (b, r)
                best[name][k] = min(best[name].get(k, float("inf")), t)
                allmin[name][b] = min(allmin[name].get(b, float("inf")), t)
print("| benchmark | old ms | new ms | new / old (medians) | per-invocation ratios | min old -> new |")
print("|---|---|---|---|---|---|")
for name in best:
    o = [best[name].get(("old", r)) for r in (1, 2, 3)]
    n = [best[name].get(("new", r)) for r in (1, 2, 3)]
    if None in o or None in n:
        continue
    mo, mn = statistics.median(o), statistics.median(n)
    ratios = " ".join(f"{b / a:.2f}" for a, b in zip(o, n))
    print(f"| {name} | {mo:.4g} | {mn:.4g} | {mn / mo:.3f} | {ratios} | "
          f"{allmin[name]['old']:.4g} -> {allmin[name]['new']:.4g} ({allmin[name]['new'] / allmin[name]['old']:.3f}) |")
runs = defaultdict(list)
for line in open(f"{d}/pack.log"):
    m = re.match(r"pack (old|new) run (\d): wall ([\d.]+) s user ([\d.]+) s sys ([\d.]+) s", line)
    if m:
        runs[m.group(1)].append((float(m.group(3)), float(m.group(4))))
if runs["old"] and runs["new"]:
    for i, what in ((0, "wall"), (1, "user")):
        o = [x[i] for x in runs["old"]]
        n = [x[i] for x in runs["new"]]
        print(f"| sinter pack 12k log-normal 0.631 Z0 = 6, {what} s | {statistics.median(o):.2f} | "
              f"{statistics.median(n):.2f} | {statistics.median(n) / statistics.median(o):.3f} | "
              f"{' '.join(f'{b / a:.2f}' for a, b in zip(o, n))} | {min(o):.2f} -> {min(n):.2f} ({min(n) / min(o):.3f}) |")
