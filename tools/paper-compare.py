#!/usr/bin/env python3
"""Every run of a study in two campaign databases, matched by its axes: cost and results side by side.

    python3 tools/paper-compare.py OLD.db NEW.db [--study paper] [--out FILE.md]

Per run (setup, Z0, variant): wall s, steps, CG iterations (and solves, rejected steps where the
store has them) in both, and the differences of the times to density 0.75 / 0.80 / 0.85
(relative), of Z at densities 0.80 and 0.85 and of the final Z. The databases are opened read-only.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from studydb import curve, interpolate, open_db  # noqa: E402  (tools/studydb.py)


def runs(path, study):
    con = open_db(path)
    cols = {r[1] for r in con.execute("PRAGMA table_info(run_summary)")}
    extra = ", s.solves, s.rejected_steps" if "solves" in cols else ", NULL AS solves, NULL AS rejected_steps"
    rows = con.execute(
        f"""SELECT r.run_id, r.axes, r.wall_s, s.steps, s.cg_iterations_total, s.time_to_075_s,
                   s.time_to_080_s, s.time_to_085_s, s.final_mean_z{extra}
              FROM runs r JOIN summaries s USING (run_id) WHERE r.study = ? AND r.status = 'done'""",
        (study,)).fetchall()
    out = {}
    for row in rows:
        d = dict(row)
        zr = curve(con, d["run_id"], "density, mean_z")
        d["z_at_080"] = interpolate(zr, 0.80)
        d["z_at_085"] = interpolate(zr, 0.85)
        out[d["axes"]] = d
    return out


def rel(a, b):
    return (b - a) / a if a and b is not None else None


def fmt(x, f="{:.3g}"):
    return "—" if x is None else f.format(x)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--study", default="paper")
    ap.add_argument("--out")
    a = ap.parse_args()
    old, new = runs(a.old, a.study), runs(a.new, a.study)
    lines = ["| run | wall s old / new | steps old / new | CG iterations old / new | solves, rejected (new) | "
             "Δt_0.75 / Δt_0.80 / Δt_0.85 (rel.) | ΔZ(0.80) | ΔZ(0.85) | Δ final Z |", "|---|---|---|---|---|---|---|---|---|"]
    tot_old = tot_new = 0
    for axes in sorted(set(old) & set(new)):
        o, n = old[axes], new[axes]
        tot_old += o["wall_s"] or 0
        tot_new += n["wall_s"] or 0
        dt = " / ".join(fmt(rel(o[k], n[k]), "{:+.1e}") for k in ("time_to_075_s", "time_to_080_s", "time_to_085_s"))
        dz, dz85 = (None if o[k] is None or n[k] is None else n[k] - o[k] for k in ("z_at_080", "z_at_085"))
        lines.append(f"| {axes} | {o['wall_s']:.0f} / {n['wall_s']:.0f} | {o['steps']} / {n['steps']} | "
                     f"{o['cg_iterations_total']:,} / {n['cg_iterations_total']:,} | {fmt(n['solves'], '{}')}, "
                     f"{fmt(n['rejected_steps'], '{}')} | {dt} | {fmt(dz, '{:+.3f}')} | {fmt(dz85, '{:+.3f}')} | "
                     f"{n['final_mean_z'] - o['final_mean_z']:+.3f} |")
    lines.append(f"\nRun wall time in all: {tot_old:,.0f} s old, {tot_new:,.0f} s new "
                 f"({len(set(old) & set(new))} runs matched; only in old {len(set(old) - set(new))}, "
                 f"only in new {len(set(new) - set(old))}).")
    text = "\n".join(lines) + "\n"
    if a.out:
        open(a.out, "w").write(text)
    print(text, end="")


if __name__ == "__main__":
    main()
