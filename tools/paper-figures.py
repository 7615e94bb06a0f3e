#!/usr/bin/env python3
"""The seed paper's figures from a campaign database (and, for Figure 2, from `sinter law`).

    python3 tools/paper-figures.py DB OUTDIR [--study NAME] [--sinter PATH]
    python3 tools/paper-figures.py --fig2-only OUTDIR [--sinter PATH]   (no database: Figure 2 only)

Reads only the database's documented views (docs/store.md) with Python's sqlite3 and draws
with gnuplot (pngcairo). Writes into OUTDIR:
  fig1b_initial_density_z.png   initial density against initial mean Z, every sample
  fig1c_initial_z_hist.png      histograms of the initial coordination, setups 1 and 2
  fig2_law.png                  X and the paper's Y against porosity for Z = 4, 6, 8, 10 (psi = 60 table)
  fig2_law_psi<angle>.png       the same for each other shipped half dihedral angle
  fig3a_density_setups12.png    density against time, setups 1 and 2 (variable Z)
  fig3b_density_setups34.png    the same, setups 3 and 4
  fig3c_density_setup2_models.png  setup 2: variable-Z against constant-Z = 8
  fig4a_z_density_setups12.png  mean Z against density, setups 1 and 2 (variable Z)
  fig4b_z_density_setups34.png  the same, setups 3 and 4
  figures.csv                   the numbers behind Figures 1b and 3 (one row per run)
A figure whose runs are missing from the database is skipped with a message, not faked.
With replicates (packing seeds) every seed is drawn (Figures 3 and 4: seed 0 thick and in the
key, the others thin in the same style) and Figure 1c averages the histograms over the seeds.
"""
import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import studydb  # noqa: E402  (tools/studydb.py)

COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]


def die(msg):
    print(f"paper-figures: error: {msg}", file=sys.stderr)
    sys.exit(2)


def load_runs(db, study):
    cols = [r[1] for r in db.execute("PRAGMA table_info(runs)")]
    for need in ("setup", "z0", "variant"):
        if need not in cols:
            die(f"the runs view has no '{need}' axis; this script draws the paper's study")
    where, args = ("WHERE r.study = ?", [study]) if study else ("", [])
    replicate = "r.replicate" if "replicate" in cols else "0"
    q = f"""SELECT r.run_id, r.study, r.setup, r.z0, r.variant, {replicate}, r.status, r.wall_s,
                   s.time_to_075_s, s.time_to_080_s, s.final_density, s.out_of_range_fraction
            FROM runs r LEFT JOIN summaries s USING (run_id) {where}
            ORDER BY r.setup, r.z0, r.variant{", r.replicate" if "replicate" in cols else ""}"""
    runs = []
    for row in db.execute(q, args):
        rid, st, setup, z0, variant, rep, status, wall, t75, t80, fd, oor = row
        runs.append(dict(run_id=rid, study=st, setup=str(setup), z0=float(z0), variant=variant,
                         rep=int(rep or 0), status=status, wall_s=wall, t75=t75, t80=t80,
                         final_density=fd, oor=oor))
    if not runs:
        die(f"no runs{' of study ' + study if study else ''} in the database")
    return runs


def curve(db, run_id):
    return studydb.curve(db, run_id, "t_s, density, mean_z, z_histogram")


def gnuplot(script, out_png):
    tmp = out_png + ".tmp.png"
    full = f'set terminal pngcairo size 900,650 font "DejaVu Sans,11"\nset output "{tmp}"\n' + script
    r = subprocess.run(["gnuplot"], input=full, text=True, capture_output=True)
    if r.returncode != 0:
        die(f"gnuplot failed for {out_png}:\n{r.stderr}")
    os.replace(tmp, out_png)
    print(out_png)


def write_data(tmpdir, name, rows):
    path = os.path.join(tmpdir, name)
    with open(path, "w") as f:
        for r in rows:
            f.write(" ".join(repr(float(v)) for v in r) + "\n")
    return path


def z0_label(z0):
    return f"Z0 = {z0:g}"


def density_figure(db, runs, setups, variants, out_png, tmpdir, title, ykey):
    """ykey 'density': density against time (h); 'z': mean Z against density."""
    sel = [r for r in runs if r["setup"] in setups and r["variant"] in variants and r["status"] == "done"]
    if not sel:
        print(f"skipped {os.path.basename(out_png)}: no finished runs of setups {setups}")
        return
    plots = []
    for k, r in enumerate(sel):
        pts = curve(db, r["run_id"])
        rows = [(t / 3600, d) if ykey == "density" else (d, z) for t, d, z, _ in pts]
        path = write_data(tmpdir, f"c_{os.path.basename(out_png)}_{k}.dat", rows)
        color = COLORS[(setups.index(r["setup"]) * 3 + int(r["z0"]) - 4) % len(COLORS)] \
            if len(variants) == 1 else COLORS[int(r["z0"]) - 4]
        dash = setups.index(r["setup"]) + 1 if len(variants) == 1 else variants.index(r["variant"]) + 1
        label = f"setup {r['setup']}, {z0_label(r['z0'])}" + ("" if len(variants) == 1 else ", " + r["variant"].replace("_", " "))
        key = f'title "{label}"' if r["rep"] == 0 else "notitle"
        plots.append(f'"{path}" using 1:2 with lines lw {2 if r["rep"] == 0 else 1} dt {dash} lc rgb "{color}" {key}')
    axes = ('set xlabel "time (h)"\nset ylabel "relative density"\nset key right bottom\n'
            if ykey == "density" else
            'set xlabel "relative density"\nset ylabel "mean coordination number Z"\nset key left top\n')
    gnuplot(f'set title "{title}"\nset grid\n{axes}plot ' + ", \\\n  ".join(plots) + "\n", out_png)


def fig1b(db, runs, out_png, tmpdir):
    seen, plots = {}, []
    for r in runs:
        pts = curve(db, r["run_id"])
        if not pts or r["variant"] != runs[0]["variant"]:
            continue  # one point per packing: both variants start from the same one
        seen.setdefault(r["setup"], []).append((pts[0][2], pts[0][1]))
    if not seen:
        print("skipped fig1b: no curves")
        return
    for k, (setup, rows) in enumerate(sorted(seen.items())):
        path = write_data(tmpdir, f"f1b_{setup}.dat", rows)
        plots.append(f'"{path}" using 1:2 with points pt {5 + 2 * k} ps 2 lc rgb "{COLORS[k]}" '
                     f'title "setup {setup}"')
    gnuplot('set title "Initial density and coordination of every sample (Fig. 1b)"\nset grid\n'
            'set xlabel "initial mean coordination number Z0"\nset ylabel "initial relative density"\n'
            'set key outside right\nplot ' + ", ".join(plots) + "\n", out_png)


def fig1c(db, runs, out_png, tmpdir):
    panels = []
    for setup in ("1", "2"):
        by_z0 = {}  # Z0 -> the seeds' histograms (fractions)
        for r in runs:
            if r["setup"] != setup or r["variant"] != runs[0]["variant"]:
                continue
            pts = curve(db, r["run_id"])
            if pts and pts[0][3]:
                h = json.loads(pts[0][3])
                total = sum(h) or 1
                by_z0.setdefault(r["z0"], []).append([v / total for v in h])
        # the mean over the seeds, bin by bin
        hist = [(z0, [sum(h[z] if z < len(h) else 0 for h in hs) / len(hs) for z in range(max(map(len, hs)))])
                for z0, hs in by_z0.items()]
        if hist:
            panels.append((setup, sorted(hist)))
    if not panels:
        print("skipped fig1c: no runs of setups 1 and 2 with a Z histogram")
        return
    script = f'set multiplot layout 1,{len(panels)}\nset style data histograms\nset style fill solid 0.7\n' \
             'set boxwidth 0.9\nset grid y\nset xlabel "coordination number Z"\nset ylabel "fraction of particles"\n'
    for setup, hist in panels:
        rows = [[z] + [h[1][z] if z < len(h[1]) else 0 for h in hist] for z in range(0, 13)]
        path = write_data(tmpdir, f"f1c_{setup}.dat", rows)
        cols = ", ".join(f'"{path}" using {k + 2}:xtic(sprintf("%d", $1)) lc rgb "{COLORS[k]}" title "{z0_label(h[0])}"'
                         for k, h in enumerate(hist))
        script += f'set title "setup {setup}: initial Z histogram (Fig. 1c)"\nplot {cols}\n'
    gnuplot(script + "unset multiplot\n", out_png)


def shipped_angles():
    """Half dihedral angles with a shipped table (solver/data/psi<angle>.csv), ascending."""
    data = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "solver", "data")
    return sorted(float(m.group(1)) for m in (re.fullmatch(r"psi([0-9.]+)\.csv", f) for f in os.listdir(data)) if m)


def fig2(sinter, out_png, tmpdir, psi=60.0):
    r = subprocess.run([sinter, "law", "--z", "4,6,8,10", "--s-min", "1.60", "--s-max", "2.06",
                        "--points", "231", "--psi", f"{psi:g}"], capture_output=True, text=True)
    if r.returncode != 0:
        die(f"{sinter} law failed: {r.stderr}")
    by_z = {}
    for row in csv.DictReader(r.stdout.splitlines()):
        p = float(row["porosity_bcc"])
        if 0 <= p <= 0.40:
            # The paper's Y from our Fhat (MODEL.md section 4): Y = Fhat (1 - f)^(2/3) 3^(1/6) / pi^(2/3).
            y = float(row["Fhat"]) * (1 - p) ** (2 / 3) * 3 ** (1 / 6) / math.pi ** (2 / 3)
            by_z.setdefault(float(row["z"]), []).append((p, float(row["X"]), y, int(row["out_of_range"])))
    script = 'set multiplot layout 1,2\nset grid\nset xlabel "porosity (bcc relation 1 - pi sqrt(3) / s^3)"\n' \
             'set key left top\n'
    for col, name, ylabel in ((2, "neck radius", "X = c / R"), (3, "sintering force", "Y = F_a (1-f)^{2/3} 3^{1/6} / ({/Symbol p}^{2/3} {/Symbol g}_s R*)")):
        plots = []
        for k, (z, rows) in enumerate(sorted(by_z.items())):
            path = write_data(tmpdir, f"f2_{z:g}.dat", rows)
            plots.append(f'"{path}" using 1:{col} with lines lw 2 lc rgb "{COLORS[k]}" title "Z = {z:g}"')
            plots.append(f'"{path}" using 1:($4 > 0 ? ${col} : 1/0) with points pt 7 ps 0.4 '
                         f'lc rgb "{COLORS[k]}" notitle')
        script += f'set title "Fig. 2, psi = {psi:g} deg: {name}\\n(dots: outside the trusted table range)" font ",10"\n' \
                  f'set ylabel "{ylabel}"\nplot ' + ", ".join(plots) + "\n"
    gnuplot(script + "unset multiplot\n", out_png)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db", nargs="?")
    ap.add_argument("outdir")
    ap.add_argument("--fig2-only", action="store_true",
                    help="only Figure 2 (the law of every shipped angle), without a database")
    ap.add_argument("--study", default=None, help="only this study (default: every run in the db)")
    ap.add_argument("--sinter", default=os.path.join(os.path.dirname(__file__), "..", "build", "release",
                                                       "app", "sinter"))
    a = ap.parse_args()
    if a.fig2_only != (a.db is None):
        die("give either DB OUTDIR or --fig2-only OUTDIR")
    if a.fig2_only:
        os.makedirs(a.outdir, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            for psi in shipped_angles():
                fig2(a.sinter, os.path.join(a.outdir, f"fig2_law_psi{psi:g}.png"), tmp, psi)
        return
    db = studydb.open_db(a.db, "paper-figures")
    runs = load_runs(db, a.study)
    os.makedirs(a.outdir, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        o = lambda n: os.path.join(a.outdir, n)
        fig1b(db, runs, o("fig1b_initial_density_z.png"), tmp)
        fig1c(db, runs, o("fig1c_initial_z_hist.png"), tmp)
        for psi in shipped_angles():  # fig2_law.png is psi = 60 degrees
            fig2(a.sinter, o("fig2_law.png" if psi == 60 else f"fig2_law_psi{psi:g}.png"), tmp, psi)
        density_figure(db, runs, ["1", "2"], ["variable_z"], o("fig3a_density_setups12.png"), tmp,
                       "Densification, setups 1 (solid) and 2 (dashed), variable Z (Fig. 3a)", "density")
        density_figure(db, runs, ["3", "4"], ["variable_z"], o("fig3b_density_setups34.png"), tmp,
                       "Densification, setups 3 (solid) and 4 (dashed), variable Z (Fig. 3b)", "density")
        density_figure(db, runs, ["2"], ["variable_z", "constant_z8"], o("fig3c_density_setup2_models.png"),
                       tmp, "Setup 2: variable Z (solid) against constant Z = 8 (dashed) (Fig. 3c)", "density")
        density_figure(db, runs, ["1", "2"], ["variable_z"], o("fig4a_z_density_setups12.png"), tmp,
                       "Mean Z against density, setups 1 (solid) and 2 (dashed) (Fig. 4a)", "z")
        density_figure(db, runs, ["3", "4"], ["variable_z"], o("fig4b_z_density_setups34.png"), tmp,
                       "Mean Z against density, setups 3 (solid) and 4 (dashed) (Fig. 4b)", "z")
    with open(o("figures.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["setup", "z0", "variant", "replicate", "status", "initial_density", "initial_mean_z", "time_to_075_s",
                    "time_to_080_s", "final_density", "out_of_range_fraction", "wall_s"])
        for r in runs:
            pts = curve(db, r["run_id"])
            d0, z0 = (pts[0][1], pts[0][2]) if pts else ("", "")
            w.writerow([r["setup"], f"{r['z0']:g}", r["variant"], r["rep"], r["status"], d0, z0, r["t75"], r["t80"],
                        r["final_density"], r["oor"], r["wall_s"]])
    print(o("figures.csv"))


if __name__ == "__main__":
    main()
