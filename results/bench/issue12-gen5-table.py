#!/usr/bin/env python3
"""The old/new generator A/B of the 12 paper samples (results/bench/issue12-gen5-ab12.sh) as a
markdown table: one row per sample and generator, from the files alone (tools/packing-recount.py
recounts Z, the overlap and the size statistics) and the logs' user seconds.

    python3 results/bench/issue12-gen5-table.py AB_DIR > TABLE.md"""
import importlib.util
import math
import os
import re
import sys

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("recount", os.path.join(here, "..", "..", "tools", "packing-recount.py"))
rc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(rc)

SETUP = {"s1": "1 (mono 0.556, 49k)", "s2": "2 (log-normal 0.565, 33k)", "s3": "3 (mono 0.630, 56k)",
         "s4": "4 (log-normal 0.631, 38k)"}


def row(d, sample, tag):
    box, x, r, meta = rc.read_sinp(os.path.join(d, f"{sample}.{tag}.sinp"))
    log = open(os.path.join(d, f"{sample}.{tag}.log")).read()
    user = float(re.search(r"([0-9.]+) user", log).group(1))
    eta = float(meta.get("param.contact_eta", "1.008"))
    mean_z, hist, maxov = rc.recount(box, x, r, eta)
    n = len(r)
    sd_z = math.sqrt(sum(c * (k - mean_z) ** 2 for k, c in enumerate(hist)) / n)
    low = sum(hist[:3]) / n
    rho = sum(4 / 3 * math.pi * ri ** 3 for ri in r) / box ** 3
    lists = meta.get("neighbour_list.builds", "—") + " / " + meta.get("neighbour_list.refreshes", "—")
    return (f"| {SETUP[sample[:2]]} | {sample[3]} | {meta.get('param.step3_dt', '?')} | "
            f"{'new' if tag == 'new' else 'old'} | {user:.1f} | {rho:.5f} | {mean_z:.4f} | {sd_z:.3f} | "
            f"{100 * low:.2f} % | {100 * maxov:.3f} % | {meta['iterations.growth']} ({meta['iterations.inflation']}) / "
            f"{meta['iterations.attraction']}, {meta['attraction.extended_at']} | {lists} | {','.join(map(str, hist))} |")


def main():
    d = sys.argv[1]
    samples = sorted({f.split(".")[0] for f in os.listdir(d) if f.endswith(".sinp")})
    print("| setup | Z0 | step-3 dt | generator | user s (one core) | density | mean Z | SD of Z | Z <= 2 | "
          "largest overlap | iterations growth (2b) / attraction, extended at | list builds / refreshes | "
          "Z histogram (Z = 0, 1, 2, ...) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s in samples:
        for tag in ("old", "new"):
            print(row(d, s, tag))


if __name__ == "__main__":
    main()
