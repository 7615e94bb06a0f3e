#!/usr/bin/env python3
"""The sample-size study's figure, table and recommendation, from its database only.

    python3 tools/sample-size-figure.py [--db results/sample-size.db] [--study sample-size] \
        [--out results/sample-size]

Setups are named FAMILY-N (e.g. 1-4000: setup 1 at 4,000 particles). Per family and N, over the
seeds: mean and sample SD of the time to density 0.80 (summaries) and of the mean Z at density
0.80 (the curve interpolated in density). Recommendation per family: the smallest N from which on
every larger N too the mean of both quantities lies inside the range [min, max] of the full-size
seeds (the largest N of the family). Writes sample-size.png, sample-size.md and sample-size.csv.
"""
import argparse
import bisect
import csv
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import studydb  # noqa: E402  (tools/studydb.py)


def die(msg):
    print(f"sample-size-figure: error: {msg}", file=sys.stderr)
    sys.exit(2)


def z_at_density(db, run_id, level=0.80):
    # Not studydb.interpolate: its other order of operations moves z80 by an ulp (sample-size.csv).
    rows = studydb.curve(db, run_id, "density, mean_z")
    d = [r[0] for r in rows]
    k = bisect.bisect_left(d, level)
    if not rows or k >= len(d):
        return None
    if k == 0:
        return rows[0][1]
    f = (level - d[k - 1]) / (d[k] - d[k - 1])
    return rows[k - 1][1] + f * (rows[k][1] - rows[k - 1][1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", default="results/sample-size.db")
    ap.add_argument("--study", default="sample-size")
    ap.add_argument("--out", default="results/sample-size")
    a = ap.parse_args()
    db = studydb.open_db(a.db, "sample-size-figure")
    rows = db.execute("""SELECT r.run_id, r.setup, r.status, s.time_to_080_s, p.user_s
                         FROM runs r LEFT JOIN summaries s USING (run_id) LEFT JOIN provenance p USING (run_id)
                         WHERE r.study = ?""", [a.study]).fetchall()
    if not rows:
        die(f"no runs of study {a.study} in {a.db}")
    data = {}  # family -> N -> list of (t80, z80, cpu)
    full_n, seeds_of = {}, {}  # the largest N of each family in the study, finished or not
    missing = 0
    for run_id, setup, status, t80, cpu in rows:
        fam, n = setup.rsplit("-", 1)
        full_n[fam] = max(full_n.get(fam, 0), int(n))
        seeds_of[(fam, int(n))] = seeds_of.get((fam, int(n)), 0) + 1
        z80 = z_at_density(db, run_id) if status == "done" else None
        if status != "done" or t80 is None or z80 is None:
            missing += 1
            continue
        data.setdefault(fam, {}).setdefault(int(n), []).append((t80, z80, cpu or 0.0))
    os.makedirs(a.out, exist_ok=True)
    table = ["| setup | N | seeds | t_0.80 mean (s) | t_0.80 SD (s) | Z at 0.80 mean | Z at 0.80 SD | CPU s per run |",
             "|---|---|---|---|---|---|---|---|"]
    recommend = {}
    with open(os.path.join(a.out, "sample-size.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["setup", "n_particles", "seeds", "t80_mean_s", "t80_sd_s", "z80_mean", "z80_sd", "cpu_s_mean"])
        for fam in sorted(data):
            ns = sorted(data[fam])
            if ns[-1] != full_n[fam] or len(data[fam][ns[-1]]) < seeds_of[(fam, ns[-1])]:
                # The full size is not finished for every seed: no recommendation yet.
                for n in ns:
                    v = data[fam][n]
                    (tm, ts), (zm, zs), (cm, _) = studydb.mean_sd([x[0] for x in v]), studydb.mean_sd([x[1] for x in v]), studydb.mean_sd([x[2] for x in v])
                    w.writerow([fam, n, len(v), tm, ts, zm, zs, cm])
                    table.append(f"| {fam} | {n} | {len(v)} | {tm:.1f} | {ts:.2f} | {zm:.3f} | {zs:.3f} | {cm:.1f} |")
                recommend[fam] = (None, full_n[fam], 0, None, None)
                continue
            full = data[fam][ns[-1]]
            lo_t, hi_t = min(x[0] for x in full), max(x[0] for x in full)
            lo_z, hi_z = min(x[1] for x in full), max(x[1] for x in full)
            inside = {}
            for n in ns:
                v = data[fam][n]
                (tm, ts), (zm, zs), (cm, _) = studydb.mean_sd([x[0] for x in v]), studydb.mean_sd([x[1] for x in v]), studydb.mean_sd([x[2] for x in v])
                w.writerow([fam, n, len(v), tm, ts, zm, zs, cm])
                table.append(f"| {fam} | {n} | {len(v)} | {tm:.1f} | {ts:.2f} | {zm:.3f} | {zs:.3f} | {cm:.1f} |")
                inside[n] = lo_t <= tm <= hi_t and lo_z <= zm <= hi_z and len(v) >= 2
            rec = None
            for k, n in enumerate(ns[:-1]):
                if all(inside[m] for m in ns[k:-1]):
                    rec = n
                    break
            recommend[fam] = (rec, ns[-1], len(full), (lo_t, hi_t), (lo_z, hi_z))
    lines = [f"# Sample size (study `{a.study}`)", "",
             f"Generated by `python3 tools/sample-size-figure.py --db {a.db} --study {a.study} --out {a.out}` "
             "from the database only.", ""] + table + [""]
    if missing:
        lines.append(f"{missing} run(s) not finished or without a time to 0.80: left out.\n")
    for fam, (rec, nfull, seeds, rt, rz) in sorted(recommend.items()):
        if rec:
            where = (f"**N = {rec}**: from it on, the mean over the seeds of both t_0.80 and Z(0.80) lies inside "
                     f"the range of the {seeds} full-size seeds (N = {nfull}: t_0.80 {rt[0]:.1f}–{rt[1]:.1f} s, "
                     f"Z {rz[0]:.3f}–{rz[1]:.3f})")
        elif seeds == 0:
            where = f"no recommendation: the full size (N = {nfull}) has not finished for every seed"
        else:
            where = f"no smaller N lies inside the full-size range (N = {nfull}, {seeds} seeds)"
        lines.append(f"- setup {fam}: {where}.")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(a.out, "sample-size.md"), "w") as f:
        f.write(text)
    print(text)

    with tempfile.TemporaryDirectory() as tmp:
        plots_t, plots_z = [], []
        for k, fam in enumerate(sorted(data)):
            path = os.path.join(tmp, f"{fam}.dat")
            with open(path, "w") as f:
                for n in sorted(data[fam]):
                    v = data[fam][n]
                    (tm, ts), (zm, zs) = studydb.mean_sd([x[0] for x in v]), studydb.mean_sd([x[1] for x in v])
                    f.write(f"{n} {tm} {ts} {zm} {zs}\n")
            color = ["#1f77b4", "#d62728"][k % 2]
            plots_t.append(f'"{path}" using 1:2:3 with yerrorlines lw 2 pt 7 lc rgb "{color}" title "setup {fam}"')
            plots_z.append(f'"{path}" using 1:4:5 with yerrorlines lw 2 pt 7 lc rgb "{color}" title "setup {fam}"')
        png = os.path.join(a.out, "sample-size.png")
        script = (f'set terminal pngcairo size 1000,450 font "DejaVu Sans,11"\nset output "{png}.tmp.png"\n'
                  'set multiplot layout 1,2\nset logscale x\nset grid\nset xlabel "particles N"\nset key top right\n'
                  'set title "time to density 0.80 (mean +- SD over 3 seeds)"\nset ylabel "t_{0.80} (s)"\n'
                  f'plot {", ".join(plots_t)}\n'
                  'set title "mean Z at density 0.80 (mean +- SD)"\nset ylabel "Z"\n'
                  f'plot {", ".join(plots_z)}\nunset multiplot\n')
        r = subprocess.run(["gnuplot"], input=script, text=True, capture_output=True)
        if r.returncode != 0:
            die(f"gnuplot: {r.stderr}")
        os.replace(png + ".tmp.png", png)
        print(png)


if __name__ == "__main__":
    main()
