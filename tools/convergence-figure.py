#!/usr/bin/env python3
"""Accuracy against cost of the time-stepping schemes, from a campaign database only.

    python3 tools/convergence-figure.py [--db results/convergence.db]
                                        [--study convergence] [--out results/convergence]

Reference: the finished quasi-static run with the smallest error_tolerance (error-controlled
steps; ties: the smallest cg_tolerance), or, without such runs, the smallest max_step_strain (ties:
the smallest cg_tolerance, then Heun). Its check: the next-tightest finished run of the reference's
line (same scheme settings but the step): its max abs drho is at least the reference's own error
when the error halves or more from the check to the reference (with one sign). For every other
run of the study:
  - drho_max: max |rho(t) - rho_ref(t)| over the samples of the run and of the reference within
    their common time range (each curve interpolated in time at the other's samples, cubic through
    four neighbouring samples; linear until issue 11);
  - t80 error: |t_0.80 - t_0.80,ref| / t_0.80,ref (relative; time_to_080_s of the summaries);
  - cost: wall and user CPU time (provenance), force evaluations (assemblies of the contact law
    and the system) and matrix products (applications of the damping operator K):
      quasi-static: assemblies = solves (the summaries' count: two per accepted Heun step, one
      more per rejected step), or, where the store has no count, steps x (1 for Euler, 2 for
      Heun) + 1 (the evaluation at which the stop criterion is met, whose step is not taken);
      products = cg_iterations_total + solves (Eigen's CG: one product for the initial residual of
      the warm start, one per iteration);
      explicit: assemblies = steps + 1, products = steps (one b - K q per step).
Equal accuracy: each point of a step line of one scheme (quasi-static: max_step_strain or
error_tolerance swept; explicit: max_step_strain swept) against every step line of the other,
log-log interpolated; quasi-static points beyond an explicit line's most accurate point give lower
bounds of the speed-up. Cost split: user_s = c + a x assemblies + b x matrix products, least squares
in relative residuals over the finished runs, as an estimate of where each scheme's time goes.
Writes OUT/convergence.csv, OUT/convergence.md and OUT/accuracy-cost.png (gnuplot, three panels:
drho_max against wall time, user CPU time and matrix products; a line per step line (the step or
the error tolerance swept), other points single; failed runs marked at the top of each panel with
their failure class).
"""
import csv
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import studydb  # noqa: E402

SWEPT = {"quasi_static": ["max_step_strain", "error_tolerance", "cg_tolerance"],
         "explicit": ["max_step_strain", "mass_scale"]}
STEP = ("max_step_strain", "error_tolerance")


def scheme_params(run):
    p = run["params"]
    s = p["scheme"]
    o = p[s]
    if s == "quasi_static":
        sp = {"cg_tolerance": o["cg_tolerance"], "integrator": o["integrator"],
              "step_control": o.get("step_control", "strain")}
        if sp["step_control"] == "error":
            sp["error_tolerance"] = o["error_tolerance"]
        else:
            sp["max_step_strain"] = o["max_step_strain"]
        return s, sp
    return s, {"max_step_strain": o["max_step_strain"], "mass_scale": o["mass_scale"],
               "mass_scaling": o["mass_scaling"], "fixed_dt_s": o["fixed_dt_s"]}


def label(scheme, sp):
    if scheme == "quasi_static" and "error_tolerance" in sp:
        return f"QS error {sp['error_tolerance']:g} CG {sp['cg_tolerance']:g}"
    if scheme == "quasi_static":
        return f"QS {sp['integrator']} step {sp['max_step_strain']:g} tol {sp['cg_tolerance']:g}"
    return f"explicit {sp['mass_scaling']} m {sp['mass_scale']:g} step {sp['max_step_strain']:g}"


def costs(run, scheme, sp):
    steps = run["steps"]
    if steps is None:
        return None, None
    if scheme == "quasi_static":
        solves = run.get("solves") or steps * (2 if sp["integrator"] == "heun" else 1) + 1
        return solves, (run["cg_iterations_total"] or 0) + solves
    return steps + 1, steps


def cubic(points, t):
    """Cubic Lagrange interpolation of [(t, y)] (ascending t) at t through the two samples on each
    side (fewer at the ends). Linear interpolation between samples 10 s apart is off by ~1e-5 in
    density from the curve's curvature alone, more than the reference's own error."""
    n = len(points)
    lo = studydb.bracket(points, t)
    nodes = points[max(0, lo - 1):min(n, lo + 3)]
    y = 0.0
    for i, (ti, yi) in enumerate(nodes):
        w = 1.0
        for j, (tj, _) in enumerate(nodes):
            if j != i:
                if tj == ti:
                    return yi
                w *= (t - tj) / (ti - tj)
        y += w * yi
    return y


def max_deviation(a, b):
    """max |a(t) - b(t)| over the samples of both within the common time range (the other curve
    interpolated by cubic())."""
    lo, hi = max(a[0][0], b[0][0]), min(a[-1][0], b[-1][0])
    worst = 0.0
    for x, y in ((a, b), (b, a)):
        for t, rho in x:
            if lo <= t <= hi:
                worst = max(worst, abs(rho - cubic(y, t)))
    return worst


def step_of(r):
    return r["sp"].get("error_tolerance", r["sp"].get("max_step_strain"))


def pick_reference(runs):
    done = [r for r in runs if r["status"] == "done" and r["failure_class"] is None and r["scheme"] == "quasi_static"]
    if not done:
        sys.exit("no finished quasi-static run to serve as the reference")
    err = [r for r in done if "error_tolerance" in r["sp"]]
    return min(err or done, key=lambda r: (step_of(r), r["sp"]["cg_tolerance"], r["sp"]["integrator"] != "heun"))


def reference_check(runs, ref):
    """The next-tightest finished run that differs from the reference in its step only."""
    same = {k: v for k, v in ref["sp"].items() if k not in STEP}
    cands = [r for r in runs if r is not ref and r["ok"] and r["scheme"] == ref["scheme"] and
             {k: v for k, v in r["sp"].items() if k not in STEP} == same and
             set(r["sp"]) == set(ref["sp"]) and step_of(r) > step_of(ref)]
    return min(cands, key=step_of) if cands else None


def lines(rows):
    """Groups of >= 2 finished points of one scheme that differ in exactly one swept parameter (the
    reference left out)."""
    out = []
    for scheme, names in SWEPT.items():
        pts = [r for r in rows if r["scheme"] == scheme and not r["reference"] and r["ok"]]
        for name in names:
            groups = {}
            for r in (r for r in pts if name in r["sp"]):
                key = tuple(sorted((k, v) for k, v in r["sp"].items() if k != name))
                groups.setdefault(key, []).append(r)
            for key, g in groups.items():
                if len({r["sp"][name] for r in g}) < 2:
                    continue
                fixed = dict(key)
                if scheme == "quasi_static" and fixed.get("step_control") == "error":
                    other = "cg_tolerance" if name == "error_tolerance" else "error_tolerance"
                    title = f"quasi-static, error-controlled, {name} swept ({other} {fixed[other]:g})"
                elif scheme == "quasi_static":
                    other = "cg_tolerance" if name == "max_step_strain" else "max_step_strain"
                    title = f"quasi-static {fixed['integrator']}, {name} swept ({other} {fixed[other]:g})"
                else:
                    other = "mass_scale" if name == "max_step_strain" else "max_step_strain"
                    title = f"explicit ({fixed['mass_scaling']}), {name} swept ({other} {fixed[other]:g})"
                out.append((title, name, sorted(g, key=lambda r: r["sp"][name])))
    return out


def loglog_interp(points, y):
    """Cost at accuracy y along a line of (cost, accuracy) points (log-log linear between the two
    bracketing points); None when y lies outside the line."""
    pts = sorted(points, key=lambda p: p[1])
    for (c0, a0), (c1, a1) in zip(pts, pts[1:]):
        if a0 <= y <= a1 and a0 > 0 and a1 > a0:
            f = (math.log(y) - math.log(a0)) / (math.log(a1) - math.log(a0))
            return math.exp(math.log(c0) + f * (math.log(c1) - math.log(c0)))
    return None


def main():
    a, con, runs = studydb.load_study(__doc__, "convergence", [("--gnuplot", "gnuplot")])
    for r in runs:
        r["scheme"], r["sp"] = scheme_params(r)
        r["label"] = label(r["scheme"], r["sp"])
        r["reference"] = False
        r["ok"] = r["status"] == "done" and r["failure_class"] is None
    ref = pick_reference(runs)
    ref["reference"] = True
    ref_curve = studydb.curve(con, ref["run_id"])
    rows = []
    for r in runs:
        r["assemblies"], r["products"] = costs(r, r["scheme"], r["sp"])
        ok = r["ok"]
        r["drho_max"] = r["t80_rel_error"] = None
        if ok:
            c = studydb.curve(con, r["run_id"])
            r["drho_max"] = max_deviation(c, ref_curve)
            if studydb.finite(r["time_to_080_s"]) and studydb.finite(ref["time_to_080_s"]):
                r["t80_rel_error"] = abs(r["time_to_080_s"] - ref["time_to_080_s"]) / ref["time_to_080_s"]
        rows.append(r)
    os.makedirs(a.out, exist_ok=True)

    fields = ["label", "scheme", "integrator", "step_control", "max_step_strain", "error_tolerance", "cg_tolerance",
              "mass_scaling", "mass_scale",
              "status", "failure_class", "reference", "drho_max", "t80_s", "t80_rel_error", "steps",
              "assemblies", "matrix_products", "cg_iterations_total", "rejected_steps", "wall_s", "user_s", "run_id"]
    with open(os.path.join(a.out, "convergence.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in rows:
            sp = r["sp"]
            w.writerow([r["label"], r["scheme"], sp.get("integrator", ""), sp.get("step_control", ""),
                        sp.get("max_step_strain", ""), sp.get("error_tolerance", ""),
                        sp.get("cg_tolerance", ""), sp.get("mass_scaling", ""), sp.get("mass_scale", ""),
                        r["status"], r["failure_class"] or "", int(r["reference"]), fmt(r["drho_max"]),
                        fmt(r["time_to_080_s"]), fmt(r["t80_rel_error"]), r["steps"], r["assemblies"],
                        r["products"], r["cg_iterations_total"], fmt(r.get("rejected_steps")), fmt(r["wall_s"]),
                        fmt(r["user_s"]), r["run_id"]])

    groups = lines(rows)
    speedups = equal_accuracy(groups)
    check = reference_check(rows, ref)
    write_markdown(a, rows, ref, speedups, check, cost_split(rows), groups)
    draw(a, rows, [g for g in groups if g[1] in STEP], ref["label"])
    print(open(os.path.join(a.out, "convergence.md")).read())


def fmt(x, digits=4):
    if x is None:
        return ""
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def equal_accuracy(groups):
    """For each finished point of a step line of one scheme: the cost of each step line of the other
    scheme at the same max abs drho (log-log interpolation between its two bracketing points; None
    outside its range), in user CPU time and in matrix products."""
    step_lines = [g for g in groups if g[1] in STEP]
    out = []
    for title_a, _, pts_a in step_lines:
        for r in pts_a:
            r["line"] = title_a
    for title_a, _, pts_a in step_lines:
        for title_b, _, pts_b in step_lines:
            if pts_a[0]["scheme"] == pts_b[0]["scheme"]:
                continue
            good = [p for p in pts_b if p["ok"] and p["drho_max"]]
            for r in pts_a:
                if not (r["ok"] and r["drho_max"]):
                    continue
                cu = loglog_interp([(p["user_s"], p["drho_max"]) for p in good], r["drho_max"])
                cp = loglog_interp([(p["products"], p["drho_max"]) for p in good], r["drho_max"])
                if cu or cp:
                    out.append((r, title_b, cu, cp))
    return out


def lower_bounds(groups):
    """(quasi-static point, explicit point) for each quasi-static step-line point more accurate than
    every point of an explicit step line, with that line's most accurate point."""
    step_lines = [g for g in groups if g[1] in STEP]
    out = []
    for _, _, ex in (g for g in step_lines if g[2][0]["scheme"] == "explicit"):
        e = min((p for p in ex if p["drho_max"]), key=lambda p: p["drho_max"], default=None)
        for _, _, qs in (g for g in step_lines if g[2][0]["scheme"] == "quasi_static"):
            out += [(q, e) for q in qs if e and q["drho_max"] and q["drho_max"] < e["drho_max"]]
    return out


def cost_split(rows):
    """Least-squares (c, a, b) of user_s = c + a x assemblies + b x matrix products over the finished
    runs, in relative residuals (c: per run; None with fewer than 4 runs)."""
    pts = [(1.0 / r["user_s"], r["assemblies"] / r["user_s"], r["products"] / r["user_s"], 1.0) for r in rows
           if r["ok"] and r["assemblies"] and r["products"] and r["user_s"]]
    if len(pts) < 4:
        return None
    m = [[sum(p[i] * p[j] for p in pts) for j in range(3)] + [sum(p[i] * p[3] for p in pts)] for i in range(3)]
    for i in range(3):  # Gauss-Jordan on the normal equations
        k = max(range(i, 3), key=lambda k: abs(m[k][i]))
        m[i], m[k] = m[k], m[i]
        if m[i][i] == 0:
            return None
        for k in range(3):
            if k != i:
                f = m[k][i] / m[i][i]
                m[k] = [x - f * y for x, y in zip(m[k], m[i])]
    return tuple(m[i][3] / m[i][i] for i in range(3))


def speedup(r, cu, cp):
    qs = r["scheme"] == "quasi_static"
    su = (cu / r["user_s"] if qs else r["user_s"] / cu) if cu else None
    sp = (cp / r["products"] if qs else r["products"] / cp) if cp else None
    return su, sp


def line_of(r):
    return r.get("line", r["label"])


def write_markdown(a, rows, ref, speedups, check=None, split=None, groups=()):
    with open(os.path.join(a.out, "convergence.md"), "w") as f:
        f.write(f"# Accuracy against cost (study `{a.study}`)\n\n")
        f.write(f"Generated by `python3 tools/convergence-figure.py --db {a.db} --study {a.study} --out {a.out}` "
                "from the database only. Reference: " + ref["label"] + f" (t_0.80 = {ref['time_to_080_s']:.6g} s, "
                f"{ref['steps']} steps, wall {ref['wall_s']:.4g} s, user {ref['user_s']:.4g} s).")
        if check:
            best = min((r["drho_max"] for r, _, _, _ in speedups), default=None)
            f.write(f" Reference check: {check['label']} differs from it by {fmt(check['drho_max'], 3)} in density "
                    f"(t_0.80 by {fmt(check['t80_rel_error'], 3)} relative)")
            if best:
                f.write(f"; the most accurate point of the equal-accuracy table is off by {fmt(best, 3)}, "
                        f"{best / check['drho_max']:.3g}x that")
            f.write(".")
        f.write("\n\n")
        f.write("| run | status | max abs drho | t_0.80 rel. error | steps | assemblies | matrix products | wall s | user s |\n")
        f.write("|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            status = "reference" if r["reference"] else (r["failure_class"] or r["status"])
            f.write(f"| {r['label']} | {status} | {fmt(r['drho_max'], 3)} | {fmt(r['t80_rel_error'], 3)} | "
                    f"{fmt(r['steps'])} | {fmt(r['assemblies'])} | {fmt(r['products'])} | "
                    f"{fmt(r['wall_s'], 3)} | {fmt(r['user_s'], 3)} |\n")
        if speedups:
            f.write("\nEqual accuracy: for a point of one scheme's step line, the cost of the other scheme's "
                    "step line at the same max abs drho (log-log interpolation between its two bracketing "
                    "points; only points inside the other line's range are listed), and the ratio explicit / "
                    "quasi-static: the speed-up of the quasi-static scheme.\n\n")
            f.write("| point | max abs drho | other line | its user CPU s | its matrix products | "
                    "speed-up (CPU) | speed-up (products) |\n|---|---|---|---|---|---|---|\n")
            ranges = {}
            for r, title, cu, cp in speedups:
                su, sp = speedup(r, cu, cp)
                f.write(f"| {r['label']} | {fmt(r['drho_max'], 3)} | {title} | {fmt(cu, 3)} | {fmt(cp, 3)} | "
                        f"{fmt(su, 3)} | {fmt(sp, 3)} |\n")
                qs_line = title if r["scheme"] != "quasi_static" else line_of(r)
                ex_line = line_of(r) if r["scheme"] != "quasi_static" else title
                ranges.setdefault((qs_line, ex_line), []).append((r["drho_max"], su, sp))
            f.write("\nSpeed-up ranges, per pair of lines (both directions of the table above):\n\n"
                    "| quasi-static line | explicit line | max abs drho | speed-up (CPU) | speed-up (products) |\n"
                    "|---|---|---|---|---|\n")
            for (ql, el), v in ranges.items():
                d = [x for x, _, _ in v]
                u = [x for _, x, _ in v if x]
                m = [x for _, _, x in v if x]
                f.write(f"| {ql} | {el} | {fmt(min(d), 3)}–{fmt(max(d), 3)} | "
                        f"{fmt(min(u), 3) if u else ''}–{fmt(max(u), 3) if u else ''} | "
                        f"{fmt(min(m), 3) if m else ''}–{fmt(max(m), 3) if m else ''} |\n")
        bounds = lower_bounds(groups)
        if bounds:
            f.write("\nBeyond the other line: a quasi-static point more accurate than the explicit line's most "
                    "accurate point, whose cost over the quasi-static point's is a lower bound of the speed-up "
                    "at that accuracy (the explicit scheme would need more to get there; measured, not "
                    "extrapolated).\n\n| point | max abs drho | explicit point | its max abs drho | "
                    "speed-up (CPU) at least | speed-up (products) at least |\n|---|---|---|---|---|---|\n")
            for q, e in bounds:
                f.write(f"| {q['label']} | {fmt(q['drho_max'], 3)} | {e['label']} | {fmt(e['drho_max'], 3)} | "
                        f"{fmt(e['user_s'] / q['user_s'], 3)} | {fmt(e['products'] / q['products'], 3)} |\n")
        if split:
            c0, ca, cb = split
            f.write(f"\nCost split (least squares in relative residuals over the finished runs, user_s = c + a x assemblies + b x matrix "
                    f"products): c = {c0:.3g} s per run, a = {ca * 1e3:.3g} ms per assembly, b = {cb * 1e3:.3g} ms "
                    "per product.\n\n"
                    "| run | user s | fitted s | of which assemblies | of which products |\n|---|---|---|---|---|\n")
            for r in rows:
                if r["ok"] and r["assemblies"] and r["products"] and r["user_s"]:
                    sa, sb = ca * r["assemblies"], cb * r["products"]
                    f.write(f"| {r['label']} | {fmt(r['user_s'], 3)} | {fmt(c0 + sa + sb, 3)} | {fmt(sa, 3)} | "
                            f"{fmt(sb, 3)} |\n")


def draw(a, rows, groups, ref_label):
    with tempfile.TemporaryDirectory() as tmp:
        plots_w, plots_u, plots_p = [], [], []
        for k, (title, name, pts) in enumerate(groups):
            path = os.path.join(tmp, f"line{k}.dat")
            with open(path, "w") as f:
                for p in pts:
                    if p["ok"] and p["drho_max"]:
                        f.write(f"{p['wall_s']} {p['products']} {p['drho_max']} {p['sp'][name]:g} {p['user_s']}\n")
            style = f"with linespoints lw 2 pt {5 + 2 * (k % 4)} lc {k + 1}"
            t = title.replace("_", "\\\\_")
            plots_w.append(f"'{path}' using 1:3 {style} title \"{t}\", "
                           f"'{path}' using 1:3:4 with labels offset 0.6,0.6 font ',8' notitle")
            plots_u.append(f"'{path}' using 5:3 {style} notitle, "
                           f"'{path}' using 5:3:4 with labels offset 0.6,0.6 font ',8' notitle")
            plots_p.append(f"'{path}' using 2:3 {style} notitle, "
                           f"'{path}' using 2:3:4 with labels offset 0.6,0.6 font ',8' notitle")
        on_lines = {id(p) for _, _, pts in groups for p in pts}
        lone = [r for r in rows if r["ok"] and r["drho_max"] and id(r) not in on_lines]
        if lone:  # finished points that no swept line contains
            path = os.path.join(tmp, "lone.dat")
            with open(path, "w") as f:
                for r in lone:
                    f.write(f"{r['wall_s']} {r['products']} {r['drho_max']} \"{r['label']}\" {r['user_s']}\n")
            for plots, col in ((plots_w, 1), (plots_u, 5), (plots_p, 2)):
                title = "title 'single points'" if col == 1 else "notitle"
                plots.append(f"'{path}' using {col}:3 with points pt 6 ps 2 lw 2 lc rgb 'black' {title}, "
                             f"'{path}' using {col}:3:4 with labels left offset 0.8,0 font ',8' notitle")
        failed = [r for r in rows if r["status"] == "failed" or (r["status"] == "done" and not r["ok"])]
        ok_err = [r["drho_max"] for r in rows if r["ok"] and r["drho_max"]]
        top = max(ok_err) * 3 if ok_err else 1
        if failed:
            path = os.path.join(tmp, "failed.dat")
            with open(path, "w") as f:
                for r in failed:
                    f.write(f"{r['wall_s'] or 1} {r['products'] or 1} {top} \"{r['failure_class'] or r['status']}: {r['label']}\" "
                            f"{r['user_s'] or 1}\n")
            plots_w.append(f"'{path}' using 1:3 with points pt 2 ps 2.5 lw 3 lc rgb 'red' title 'failed (class)', "
                           f"'{path}' using 1:3:4 with labels left offset 0.5,-1 font ',8' tc rgb 'red' notitle")
            plots_u.append(f"'{path}' using 5:3 with points pt 2 ps 2.5 lw 3 lc rgb 'red' notitle, "
                           f"'{path}' using 5:3:4 with labels left offset 0.5,-1 font ',8' tc rgb 'red' notitle")
            plots_p.append(f"'{path}' using 2:3 with points pt 2 ps 2.5 lw 3 lc rgb 'red' notitle, "
                           f"'{path}' using 2:3:4 with labels left offset 0.5,-1 font ',8' tc rgb 'red' notitle")
        png = os.path.join(a.out, "accuracy-cost.png")
        script = f"""set terminal pngcairo size 2100,800 font ',11'
set output '{png}.tmp'
set multiplot layout 1,3 title "Accuracy against cost: max |rho(t) - rho_{{ref}}(t)| (study {a.study}; reference {ref_label}, not plotted; point labels: the swept value)"
set logscale xy
set grid
set format y '10^{{%T}}'
set ylabel 'max |rho - rho_{{ref}}|'
set key bottom left font ',9'
set yrange [1e-7:*]
set offsets graph 0.02, graph 0.2, 0, 0
set xlabel 'wall time per run (s, provenance)'
plot {', '.join(plots_w)}
set xlabel 'user CPU time per run (s, provenance)'
unset key
plot {', '.join(plots_u)}
set xlabel 'matrix products (applications of K)'
plot {', '.join(plots_p)}
unset multiplot
"""
        gp = os.path.join(tmp, "plot.gp")
        with open(gp, "w") as f:
            f.write(script)
        subprocess.run([a.gnuplot, gp], check=True)
        os.replace(png + ".tmp", png)


if __name__ == "__main__":
    main()
