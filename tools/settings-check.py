#!/usr/bin/env python3
"""Accuracy and cost of cheaper quasi-static settings against a reference, packing by packing.

    python3 tools/settings-check.py DB [--study paper-settings] [--out results/paper-settings/settings.md]

For every packing of the study, the run with the smallest max_step_strain and CG tolerance is the
reference; every other run of that packing is compared with it: max |rho(t) - rho_ref(t)| over the
common time range (reference interpolated linearly in time), the relative error of the times to
density 0.75, 0.80 and 0.85, the largest |Z(rho) - Z_ref(rho)| (interpolated in density), and the
cost (CPU seconds from provenance, CG iterations, steps). Reads only the database's views.
"""
import argparse
import json
import os
import sqlite3
import sys

from studydb import interpolate  # tools/studydb.py, shared by the study scripts


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db")
    ap.add_argument("--study", default="paper-settings")
    ap.add_argument("--out", default=None, help="also write the table (markdown) here")
    a = ap.parse_args()
    if not os.path.isfile(a.db):
        sys.exit(f"settings-check: error: {a.db}: no such database file")
    db = sqlite3.connect(f"file:{a.db}?mode=ro", uri=True)
    q = """SELECT r.run_id, r.packing_id, r.setup, r.z0, r.params, r.status, s.time_to_075_s, s.time_to_080_s,
                  s.time_to_085_s, s.steps, s.cg_iterations_total, s.final_density, s.failure_class,
                  p.user_s, p.wall_s
           FROM runs r LEFT JOIN summaries s USING (run_id) LEFT JOIN provenance p USING (run_id)
           WHERE r.study = ? ORDER BY r.setup, r.z0"""
    groups = {}
    for row in db.execute(q, [a.study]):
        params = json.loads(row[4])
        qs = params.get("quasi_static", {})
        run = dict(id=row[0], setup=row[2], z0=row[3], status=row[5], t=row[6:9], steps=row[9], its=row[10],
                   final=row[11], failure=row[12], user_s=row[13], wall_s=row[14],
                   step=qs.get("max_step_strain"), tol=qs.get("cg_tolerance"), integ=qs.get("integrator"))
        groups.setdefault(row[1], []).append(run)
    if not groups:
        sys.exit(f"settings-check: error: no runs of study {a.study} in {a.db}")

    def curve(run_id):
        rows = db.execute("SELECT t_s, density, mean_z FROM curves WHERE run_id = ? ORDER BY seq", [run_id]).fetchall()
        return [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows]

    lines = ["| setup | Z0 | integrator, step, tolerance | status | max abs drho | t_0.75 / t_0.80 / t_0.85 rel. error "
             "| max abs dZ(rho) | steps | CG iterations | CPU s | CPU vs reference |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    worst = {}
    for pid, runs in groups.items():
        done = [r for r in runs if r["status"] == "done"]
        if not done:
            continue
        ref = min(done, key=lambda r: (r["step"], r["tol"]))
        tr, dr, zr = curve(ref["id"])
        for r in sorted(runs, key=lambda r: (-(r["step"] or 0), -(r["tol"] or 0))):
            label = f"{r['integ']}, {r['step']:g}, {r['tol']:g}" + (" (reference)" if r is ref else "")
            if r["status"] != "done":
                lines.append(f"| {r['setup']} | {r['z0']} | {label} | {r['status']} {r['failure'] or ''} | | | | | | | |")
                continue
            t, d, z = curve(r["id"])
            lo, hi = max(t[0], tr[0]), min(t[-1], tr[-1])
            ref_by_t = list(zip(tr, dr))
            drho = max((abs(di - interpolate(ref_by_t, ti)) for ti, di in zip(t, d) if lo <= ti <= hi), default=0.0)
            dlo, dhi = max(min(d), min(dr)), min(max(d), max(dr))
            # Z against density: reference curve sorted by density (densification is monotone).
            ref_by_rho = sorted(zip(dr, zr))
            dz = max((abs(zi - interpolate(ref_by_rho, di))
                      for di, zi in zip(d, z) if dlo <= di <= dhi), default=0.0)
            terr = []
            for k in range(3):
                if r["t"][k] is None or ref["t"][k] is None:
                    terr.append("n/a")
                else:
                    terr.append(f"{abs(r['t'][k] / ref['t'][k] - 1):.1e}")
            ratio = r["user_s"] / ref["user_s"] if r["user_s"] and ref["user_s"] else float("nan")
            lines.append(f"| {r['setup']} | {r['z0']} | {label} | done | {drho:.1e} | {' / '.join(terr)} | {dz:.3f} "
                         f"| {r['steps']} | {r['its']} | {r['user_s']:.1f} | {ratio:.3f} |")
            if r is not ref:
                key = label
                w = worst.setdefault(key, [0.0, 0.0, 0.0])
                w[0] = max(w[0], drho)
                w[1] = max([w[1]] + [float(e) for e in terr if e != "n/a"])
                w[2] = max(w[2], dz)
    lines.append("")
    lines.append("Worst case over the packings:")
    lines.append("")
    lines.append("| setting | max abs drho | max rel. error of t_0.75/0.80/0.85 | max abs dZ(rho) |")
    lines.append("|---|---|---|---|")
    for k, w in sorted(worst.items()):
        lines.append(f"| {k} | {w[0]:.1e} | {w[1]:.1e} | {w[2]:.3f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
        with open(a.out + ".tmp", "w") as f:
            f.write(f"# Settings check (study `{a.study}`)\n\nGenerated by `python3 tools/settings-check.py {a.db} "
                    f"--study {a.study} --out {a.out}` from the database only.\n\n" + text)
        os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
