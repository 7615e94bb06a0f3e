"""Reading a campaign database (docs/store.md views only) for the study scripts under tools/.

Python standard library only. The database is opened read-only; nothing is written to it.
"""
import argparse
import json
import math
import os
import sqlite3
import sys


def open_db(path, tool=None):
    """Opens a campaign store read-only (rows as sqlite3.Row). A missing file or one that is not a
    readable store exits (status 2) with an error naming it (and the tool, when given)."""
    def fail(why):
        print(f"{tool + ': ' if tool else ''}error: {path}: {why}", file=sys.stderr)
        sys.exit(2)
    if not os.path.isfile(path):
        fail("no such database file")
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        con.execute("SELECT count(*) FROM runs").fetchone()
    except sqlite3.Error as e:
        fail(f"not a readable sinter campaign store ({e})")
    con.row_factory = sqlite3.Row
    return con


def load_study(doc, study, extra_args=()):
    """Parses --db, --study, --out (defaults results/STUDY.db, STUDY, results/STUDY) and the extra
    (flag, default) options; returns (args, connection, runs of the study)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--db", default=f"results/{study}.db")
    ap.add_argument("--study", default=study)
    ap.add_argument("--out", default=f"results/{study}")
    for flag, default in extra_args:
        ap.add_argument(flag, default=default)
    a = ap.parse_args()
    con = open_db(a.db)
    runs = study_runs(con, a.study)
    if not runs:
        sys.exit(f"study {a.study} has no runs in {a.db}")
    return a, con, runs


OOR_CLASSES = ["oor_held", "oor_no_lattice", "oor_below_sc", "oor_below_bcc", "oor_above", "oor_other"]


def study_runs(con, study):
    """The runs of a study with their summary and provenance (None where the run has none; the
    out-of-range classes None in a store older than schema version 5, docs/store.md)."""
    have = {r[1] for r in con.execute("PRAGMA table_info(summaries)")}
    oor = ", ".join(f"s.{c}" if c in have else f"NULL AS {c}" for c in OOR_CLASSES)
    rows = con.execute(
        f"""SELECT r.run_id, r.ordinal, r.status, r.failure_class AS run_failure_class,
                  r.failure_message AS run_failure_message, r.params, r.axes, r.wall_s AS run_wall_s,
                  s.status AS summary_status, s.time_to_070_s, s.time_to_080_s, s.final_density, s.final_time_s,
                  s.steps, s.failure_class, s.failure_message, s.stop_reason,
                  s.law_evaluations, s.cg_iterations_total, s.solves, s.rejected_steps, {oor},
                  p.wall_s, p.user_s, p.sys_s
             FROM runs r LEFT JOIN summaries s USING (run_id) LEFT JOIN provenance p USING (run_id)
            WHERE r.study = ? ORDER BY r.ordinal""", (study,)).fetchall()
    out = []
    for row in rows:
        d = dict(row)
        d["params"] = json.loads(d["params"])
        d["axes"] = json.loads(d["axes"]) if d["axes"] else {}
        d["summary_failure_class"] = d["failure_class"]
        d["failure_class"] = d["failure_class"] or d["run_failure_class"]
        d["failure_message"] = d["failure_message"] or d["run_failure_message"]
        out.append(d)
    return out


def curve(con, run_id, columns="t_s, density"):
    return [tuple(r) for r in con.execute(f"SELECT {columns} FROM curves WHERE run_id = ? ORDER BY seq", (run_id,))]


def non_finite_counts(con, study):
    """Stored values of the study's curves and summaries that are NaN or infinite (SQLite stores
    NaN as NULL, so a NULL where the solver always writes a number counts as well)."""
    cols = ["t_s", "temperature_K", "density", "mean_z", "box_m", "strain_rate_1_s", "neck_ratio_mean",
            "neck_ratio_sd", "solver_residual", "inertia_ratio", "out_of_range_fraction", "wall_s"]
    bad = " OR ".join(f"c.{c} IS NULL OR abs(c.{c}) > 1e308" for c in cols)
    n_curve = con.execute(
        f"SELECT count(*) FROM curves c JOIN runs r USING (run_id) WHERE r.study = ? AND ({bad})",
        (study,)).fetchone()[0]
    n_samples = con.execute("SELECT count(*) FROM curves c JOIN runs r USING (run_id) WHERE r.study = ?",
                            (study,)).fetchone()[0]
    scols = ["final_density", "final_time_s", "out_of_range_fraction"]
    sbad = " OR ".join(f"s.{c} IS NULL OR abs(s.{c}) > 1e308" for c in scols)
    n_summary = con.execute(
        f"SELECT count(*) FROM summaries s JOIN runs r USING (run_id) WHERE r.study = ? AND ({sbad})",
        (study,)).fetchone()[0]
    return n_samples, n_curve, n_summary


def curve_errors(t, d, z, tr, dr, zr):
    """Of a curve (t, density, Z) against a reference curve: max |rho(t) - rho_ref(t)| over the
    common time range (reference interpolated linearly in time) and the largest
    |Z(rho) - Z_ref(rho)| over the common density range (interpolated in density; densification
    is monotone)."""
    lo, hi = max(t[0], tr[0]), min(t[-1], tr[-1])
    ref_by_t = list(zip(tr, dr))
    drho = max((abs(di - interpolate(ref_by_t, ti)) for ti, di in zip(t, d) if lo <= ti <= hi), default=0.0)
    dlo, dhi = max(min(d), min(dr)), min(max(d), max(dr))
    ref_by_rho = sorted(zip(dr, zr))
    dz = max((abs(zi - interpolate(ref_by_rho, di)) for di, zi in zip(d, z) if dlo <= di <= dhi), default=0.0)
    return drho, dz


def interpolate(points, t):
    """Linear interpolation of [(t, y)] (ascending t) at t; None outside the range."""
    if not points or t < points[0][0] or t > points[-1][0]:
        return None
    lo = bracket(points, t)
    hi = min(lo + 1, len(points) - 1)
    (t0, y0), (t1, y1) = points[lo], points[hi]
    if t1 == t0:
        return y1
    return y0 + (y1 - y0) * (t - t0) / (t1 - t0)


def bracket(points, t):
    """The index lo of [(t, y)] (ascending t) with points[lo][0] <= t < points[lo + 1][0] (clipped to
    the first and the second-to-last)."""
    lo, hi = 0, len(points) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if points[mid][0] <= t:
            lo = mid
        else:
            hi = mid
    return lo


def stat(values):
    """(mean, sample SD, n) of the finite values; SD is None for n < 2."""
    v = [x for x in values if finite(x)]
    if not v:
        return None, None, 0
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else None
    return m, sd, len(v)


def fmt_stat(values, spec, nrep):
    """'mean ± SD' of the finite values in format spec, '(n=k)' when fewer than nrep, '–' if none."""
    m, sd, n = stat(values)
    if n == 0:
        return "–"
    t = format(m, spec) + (f" ± {format(sd, spec.lstrip('+'))}" if sd is not None else "")
    return t + (f" (n={n})" if n < nrep else "")


def mean_sd(v, sd_of_one=0.0):
    """Mean and sample SD (n - 1) of v; the SD of a single value is sd_of_one."""
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else sd_of_one
    return m, sd


def finite(x):
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def write_markdown(out_dir, name, lines):
    """Writes the lines to OUT_DIR/NAME (making the directory) and says so."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, name)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {path}")
