#!/usr/bin/env python3
"""Where a study's law evaluations leave the trusted tables: the summaries' out-of-range classes
(docs/store.md, schema version 5) as shares of all law evaluations, per setup, variant and Z0
(range over the replicates), as a Markdown table.

    python3 tools/oor-classes-table.py --db results/paper.db --study paper [--out FILE.md]

"Could have data" (below_sc + below_bcc) is the part a longer table would turn into data; held and
no_lattice lie where no equal-grain lattice has a state (docs/surfaces.md, "Limits").
"""
import argparse
import os
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from studydb import OOR_CLASSES, open_db, study_runs  # noqa: E402  (tools/studydb.py)

GROUPS = [("all out of range", None), ("held", ["oor_held"]), ("no lattice", ["oor_no_lattice"]),
          ("could have data", ["oor_below_sc", "oor_below_bcc"]), ("of which bcc", ["oor_below_bcc"]),
          ("above", ["oor_above"]), ("other", ["oor_other"])]


def shares(run):
    n = run["law_evaluations"]
    total = sum(run[c] for c in OOR_CLASSES)
    return [total / n if cols is None else sum(run[c] for c in cols) / n for _, cols in GROUPS]


def span(values):
    lo, hi = min(values), max(values)
    return f"{lo:.3f}" if f"{lo:.3f}" == f"{hi:.3f}" else f"{lo:.3f}–{hi:.3f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", required=True)
    ap.add_argument("--study", required=True)
    ap.add_argument("--out")
    a = ap.parse_args()
    con = open_db(a.db, "oor-classes-table")
    runs = [r for r in study_runs(con, a.study) if r["status"] == "done"]
    missing = [r["run_id"] for r in runs if any(r[c] is None for c in OOR_CLASSES)]
    if missing:
        sys.exit(f"oor-classes-table: error: {len(missing)} done runs of {a.study} have no out-of-range "
                 f"classes (recorded before schema version 5), e.g. {missing[0]}")
    if not runs:
        sys.exit(f"oor-classes-table: error: no done runs of study {a.study} in {a.db}")
    by = defaultdict(list)
    for r in runs:
        ax = r["axes"]
        key = tuple(str(ax.get(k, "")) for k in ("setup", "variant", "z0"))
        by[key].append(shares(r))
    lines = ["| setup | variant | Z0 | runs | " + " | ".join(g for g, _ in GROUPS) + " |",
             "|---" * (4 + len(GROUPS)) + "|"]
    for key in sorted(by):
        cols = list(zip(*by[key]))
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {len(by[key])} | " +
                     " | ".join(span(c) for c in cols) + " |")
    worst = max(runs, key=lambda r: shares(r)[3])
    lines.append(f"\nShares of all law evaluations of a run; ranges over the replicates. Largest "
                 f"\"could have data\": {shares(worst)[3]:.3f} ({worst['axes']}). {len(runs)} runs.")
    text = "\n".join(lines) + "\n"
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    print(text, end="")


if __name__ == "__main__":
    main()
