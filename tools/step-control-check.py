#!/usr/bin/env python3
"""Accuracy and cost of time-step settings against a reference, from `sinter simulate` outputs.

    python3 tools/step-control-check.py DIR [--out FILE.md]

DIR holds LABEL__PACKING.csv (samples), LABEL__PACKING.time (`/usr/bin/time -f "%e %U"`: wall
and user seconds) and LABEL__PACKING.log (stderr, whose `stopped:` line has the counters); the
label `ref` is the reference of each packing. For every other run: max |rho(t) - rho_ref(t)| over
the common time range, the relative error of the times to density 0.75, 0.80 and 0.85 (linear
between samples, in both curves), the largest |Z(rho) - Z_ref(rho)|, and the cost.
"""
import argparse
import csv
import glob
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from studydb import curve_errors  # noqa: E402  (tools/studydb.py)


def read(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return ([float(r["t_s"]) for r in rows], [float(r["density"]) for r in rows],
            [float(r["mean_z"]) for r in rows], int(rows[-1]["step"]))


def time_to(t, d, level):
    for k in range(1, len(d)):
        if d[k - 1] < level <= d[k]:
            return t[k - 1] + (t[k] - t[k - 1]) * (level - d[k - 1]) / (d[k] - d[k - 1])
    return None


def counters(log):
    try:
        text = open(log).read()
    except OSError:
        return {}
    m = re.search(r"(\d+) solves, (\d+) CG iterations, (\d+) rejected steps, (\d+) factorisations", text)
    return dict(zip(("solves", "cg", "rejected", "factorizations"), map(int, m.groups()))) if m else {}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--out")
    a = ap.parse_args()
    runs = {}
    for path in sorted(glob.glob(os.path.join(a.dir, "*__*.csv"))):
        label, pk = os.path.basename(path)[:-4].split("__", 1)
        runs.setdefault(pk, {})[label] = path
    lines = ["| packing | setting | max abs drho | t_0.75 / t_0.80 / t_0.85 rel. error | max abs dZ(rho) | steps "
             "| solves | CG iterations | rejected | wall s | user s | user vs reference |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    worst = {}
    for pk, by_label in sorted(runs.items()):
        if "ref" not in by_label:
            continue
        tr, dr, zr, _ = read(by_label["ref"])
        ref_t = [time_to(tr, dr, lv) for lv in (0.75, 0.80, 0.85)]
        ref_user = float(open(by_label["ref"][:-4] + ".time").read().split()[1])
        for label in sorted(by_label, key=lambda s: (s != "ref", s)):
            base = by_label[label][:-4]
            t, d, z, steps = read(by_label[label])
            wall, user = map(float, open(base + ".time").read().split()[:2])
            c = counters(base + ".log")
            drho, dz = curve_errors(t, d, z, tr, dr, zr)
            terr = [abs(x / y - 1) if x and y else float("nan")
                    for x, y in zip((time_to(t, d, lv) for lv in (0.75, 0.80, 0.85)), ref_t)]
            get = lambda k: str(c[k]) if k in c else "n/a"
            lines.append(f"| {pk} | {label} | {drho:.1e} | {' / '.join(f'{e:.1e}' for e in terr)} | {dz:.3f} | {steps} "
                         f"| {get('solves')} | {get('cg')} | {get('rejected')} | {wall:.1f} | {user:.1f} "
                         f"| {user / ref_user:.3f} |")
            if label != "ref":
                w = worst.setdefault(label, [0.0, 0.0, 0.0, []])
                w[0], w[1], w[2] = max(w[0], drho), max([w[1]] + terr), max(w[2], dz)
                w[3].append((pk, steps))
    lines += ["", "Worst case over the packings:", "",
              "| setting | max abs drho | max rel. error of t_0.75/0.80/0.85 | max abs dZ(rho) | steps per packing |",
              "|---|---|---|---|---|"]
    for k, w in sorted(worst.items()):
        lines.append(f"| {k} | {w[0]:.1e} | {w[1]:.1e} | {w[2]:.3f} | {', '.join(f'{p}: {s}' for p, s in w[3])} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out + ".tmp", "w") as f:
            f.write(text)
        os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
