#!/usr/bin/env python3
"""The numbers behind the seed paper's claims (a)-(f), from a campaign database of studies/paper.json.

    python3 tools/paper-claims.py [--db results/paper.db] [--study paper] [--out results/paper]

Writes OUT/claims.md (tables, one per claim) from the database's documented views only (via
tools/studydb.py). A run that is not done is listed as missing; nothing is filled in. With
replicates (packing seeds) every number is the mean ± the standard deviation over the seeds
(n < the replicates when runs are missing); ratios are taken per replicate first (the two
variants of a replicate share its packing, so their ratio is paired).
  (a) times to density 0.75 and 0.80 for Z0 = 4, 5, 6, per setup and variant;
  (b) mono-sized against log-normal (setup 1 vs 2, 3 vs 4) at the same Z0;
  (c) mean Z at densities 0.60 ... 0.90 for Z0 = 4, 5, 6, and its spread over Z0;
  (d) the early change of Z in log-normal samples: min Z while the density is within 0.01 of the
      start, minus the initial Z;
  (e) the jump of Z before densification: Z when the density has risen by 0.005, minus the
      initial Z (mono Z0 = 4 against Z0 = 6);
  (f) variable-Z against constant-Z = 8: times and their ratio;
  plus, per claim, the share of the contact-law evaluations of the runs it rests on that read a
  table outside its trusted range (up to the density the claim reads, and over the whole runs),
  and every run's out-of-range fraction, steps, CG iterations and wall time.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import studydb  # noqa: E402

SETUP_KIND = {"1": "mono 0.556", "2": "log-normal 0.565", "3": "mono 0.630", "4": "log-normal 0.631"}
Z0S = (4, 5, 6)
VARIANTS = ("variable_z", "constant_z8")


def fmt(x, spec=".1f"):
    return format(x, spec) if studydb.finite(x) else "–"


stat = studydb.stat


def fmt_stat(values, spec=".1f", expected=None):
    """'mean ± SD' over the seeds ('mean' for one seed; '(n=k)' when seeds are missing)."""
    m, sd, n = stat(values)
    if n == 0:
        return "–"
    t = fmt(m, spec) + (f" ± {fmt(sd, spec.replace('+', ''))}" if sd is not None else "")
    return t + (f" (n={n})" if expected and n < expected else "")


def paired(a_runs, b_runs, f):
    """f(a, b) for the runs of the same replicate in both lists."""
    b_by = {r["rep"]: r for r in b_runs}
    return [f(a, b_by[a["rep"]]) for a in a_runs if a["rep"] in b_by]


def ratio_of(key):
    def f(a, b):
        return a[key] / b[key] if studydb.finite(a[key]) and studydb.finite(b[key]) else None
    return f


def z_at_density(points, rho):
    """Mean Z at density rho from [(density, Z)] (density increases along a run)."""
    return studydb.interpolate(points, rho)


def per_z0_rows(setups, run, cell, spec, nrep):
    """One table row per setup: cell(density-Z curve) of its variable-Z runs at Z0 = 4, 5, 6,
    over the seeds."""
    rows = []
    for s in setups:
        cells = [fmt_stat([cell(r["dz"]) for r in run(s, z0, "variable_z") if r["dz"]], spec, nrep) for z0 in Z0S]
        rows.append(f"| {s} | " + " | ".join(cells) + " |")
    return rows


def oor_up_to(r, rho):
    """A run's cumulative share of out-of-range law evaluations when its density reached rho (the
    curves store the cumulative fraction per sample; linear between samples; the whole run's if
    it stopped below rho)."""
    pts = r["door"]
    if not pts:
        return None
    if rho >= pts[-1][0]:
        return r["oor"]
    return studydb.interpolate(pts, max(rho, pts[0][0]))


# Claim -> (the runs it rests on, the density up to which it reads them: a number, or an offset
# from the run's green density as ("+", d)).
CLAIM_BASIS = [
    ("(a) lower Z0 retards densification", "variable Z, setups 1–4, Z0 = 4, 5, 6", ("1", "2", "3", "4"),
     ("variable_z",), 0.80),
    ("(b) mono faster than log-normal", "variable Z, setups 1–4, Z0 = 4, 5, 6", ("1", "2", "3", "4"),
     ("variable_z",), 0.80),
    ("(c) Z curves converge near 0.85", "variable Z, setups 1–4, Z0 = 4, 5, 6", ("1", "2", "3", "4"),
     ("variable_z",), 0.90),
    ("(d) early decrease of Z, log-normal", "variable Z, setups 2 and 4", ("2", "4"), ("variable_z",),
     ("+", 0.01)),
    ("(e) jump of Z before densification", "variable Z, setups 1–4", ("1", "2", "3", "4"), ("variable_z",),
     ("+", 0.005)),
    ("(f) variable Z against constant Z = 8, setup 2", "both variants, setup 2", ("2",),
     ("variable_z", "constant_z8"), 0.80),
]


def extrapolated_law_table(run, setups):
    """Per claim: the share of law evaluations outside the trusted table range in the runs it rests on."""
    out = ["", "## Extrapolated law: the share of each claim's contact-law evaluations outside the trusted table range", "",
           "Per run the solver counts the law evaluations that read a table outside its trusted range "
           "(summaries: `out_of_range_fraction` of `law_evaluations`; curves: the same fraction, cumulative, "
           "per sample). 'Up to the density read': each run's cumulative share when it reached the density "
           "the claim reads (interpolated between samples), mean [min–max] over the runs. 'Whole runs': "
           "all evaluations of those runs pooled (Σ out-of-range / Σ evaluations, to density 0.90).", "",
           "| claim | runs it rests on | density read | share up to the density read: mean [min–max] | "
           "the same, mean per setup | whole runs, pooled | runs |",
           "|---|---|---|---|---|---|---|"]
    for claim, basis, cs, variants, upto in CLAIM_BASIS:
        rs = [r for s in cs if s in setups for z0 in Z0S for v in variants for r in run(s, z0, v)]
        def share(r):
            if isinstance(upto, tuple):
                return oor_up_to(r, r["door"][0][0] + upto[1]) if r["door"] else None
            return oor_up_to(r, upto)

        read = f"green + {upto[1]}" if isinstance(upto, tuple) else f"{upto:.2f}"
        per_setup = []
        for s in cs:
            m_s, _, n_s = stat([share(r) for r in rs if str(r["axes"].get("setup")) == s])
            per_setup.append(f"{s}: {fmt(m_s, '.3f')}" if n_s else f"{s}: –")
        shares = [x for x in map(share, rs) if studydb.finite(x)]
        counted = [r for r in rs if studydb.finite(r["oor"]) and r["law_evals"]]
        evals = sum(r["law_evals"] for r in counted)
        pooled = sum(r["oor"] * r["law_evals"] for r in counted) / evals if evals else None
        m, _, n = stat(shares)
        cell = f"{fmt(m, '.3f')} [{fmt(min(shares), '.3f')}–{fmt(max(shares), '.3f')}]" if n else "–"
        out.append(f"| {claim} | {basis} | {read} | {cell} | {'; '.join(per_setup)} | {fmt(pooled, '.3f')} | "
                   f"{len(rs)} |")
    return out


def main():
    a, con, runs = studydb.load_study(__doc__, "paper")
    by = {}
    for r in runs:
        ax = r["axes"]
        key = (str(ax.get("setup")), int(ax.get("z0")), ax.get("variant"))
        r["rep"] = int(ax.get("replicate", 0))
        s = con.execute("SELECT time_to_075_s, time_to_080_s, time_to_085_s, out_of_range_fraction, steps, "
                        "cg_iterations_total, law_evaluations FROM summaries WHERE run_id = ?",
                        (r["run_id"],)).fetchone()
        r["t075"], r["t080"], r["t085"], r["oor"], r["steps"], r["cg"], r["law_evals"] = (
            tuple(s) if s else (None,) * 7)
        done = r["status"] == "done"
        r["dz"] = studydb.curve(con, r["run_id"], "density, mean_z") if done else []
        r["door"] = studydb.curve(con, r["run_id"], "density, out_of_range_fraction") if done else []
        by.setdefault(key, []).append(r)
    setups = sorted({k[0] for k in by})
    nrep = max(len(v) for v in by.values()) if by else 0
    out = [f"# Claims of the seed paper, measured (study `{a.study}`)", "",
           f"Generated by `python3 tools/paper-claims.py --db {a.db} --study {a.study} --out {a.out}` "
           "from the database only. Times in simulated seconds from the start of the 1150 C ramp; "
           "'–': the run is not done (or did not reach that density)."
           + (f" Every number: mean ± SD over {nrep} packing seeds." if nrep > 1 else ""), ""]

    def run(setup, z0, variant):
        """The done runs of a sample, one per seed."""
        return [r for r in by.get((setup, z0, variant), []) if r["status"] == "done"]

    out += ["## (a) Z0 and the times to density 0.75 / 0.80", "",
            "| setup | variant | Z0 = 4 | Z0 = 5 | Z0 = 6 | t_0.80(Z0=4) / t_0.80(Z0=6) |", "|---|---|---|---|---|---|"]
    for s in setups:
        for v in VARIANTS:
            cells = []
            for z0 in Z0S:
                rs = run(s, z0, v)
                cells.append(f"{fmt_stat([r['t075'] for r in rs], '.1f', nrep)} / "
                             f"{fmt_stat([r['t080'] for r in rs], '.1f', nrep)}" if rs else "–")
            ratios = paired(run(s, 4, v), run(s, 6, v), ratio_of("t080"))
            out.append(f"| {s} ({SETUP_KIND.get(s, '?')}) | {v} | " + " | ".join(cells) +
                       f" | {fmt_stat(ratios, '.4f', nrep)} |")
    out += ["", "## (b) Mono-sized against log-normal: t_0.80 (variable Z)", "",
            "| pair | Z0 | mono | log-normal | log-normal / mono |", "|---|---|---|---|---|"]
    for m, l in (("1", "2"), ("3", "4")):
        for z0 in Z0S:
            rm, rl = run(m, z0, "variable_z"), run(l, z0, "variable_z")
            q = paired(rl, rm, ratio_of("t080"))
            out.append(f"| {m} vs {l} | {z0} | {fmt_stat([r['t080'] for r in rm], '.1f', nrep)} | "
                       f"{fmt_stat([r['t080'] for r in rl], '.1f', nrep)} | {fmt_stat(q, '.3f', nrep)} |")
    levels = (0.60, 0.70, 0.80, 0.85, 0.90)
    out += ["", "## (c) Mean Z against density, and its spread over Z0 (variable Z)", "",
            "| setup | Z0 | " + " | ".join(f"Z at {x:.2f}" for x in levels) + " |",
            "|---|---|" + "---|" * len(levels)]
    for s in setups:
        means = {x: [] for x in levels}
        for z0 in Z0S:
            rs = run(s, z0, "variable_z")
            cells = []
            for x in levels:
                vals = [z_at_density(r["dz"], x) for r in rs]
                m, _, _ = stat(vals)
                if studydb.finite(m):
                    means[x].append(m)
                cells.append(fmt_stat(vals, ".2f", nrep))
            out.append(f"| {s} | {z0} | " + " | ".join(cells) + " |")
        out.append(f"| {s} | spread of the means (max − min) | " +
                   " | ".join(fmt(max(means[x]) - min(means[x]), ".2f") if len(means[x]) == 3 else "–"
                              for x in levels) + " |")
    out += ["", "## (d) Early change of Z: min Z while density < initial + 0.01, minus initial Z (variable Z)", "",
            "| setup | Z0 = 4 | Z0 = 5 | Z0 = 6 |", "|---|---|---|---|"]
    def early_min(dz):
        rho0, z_init = dz[0]
        return min(z for rho, z in dz if rho < rho0 + 0.01) - z_init

    out += per_z0_rows(setups, run, early_min, "+.3f", nrep)
    out += ["", "## (e) Jump of Z before densification: Z at initial density + 0.005, minus initial Z (variable Z)", "",
            "| setup | Z0 = 4 | Z0 = 5 | Z0 = 6 |", "|---|---|---|---|"]
    def jump(dz):
        z1 = z_at_density(dz, dz[0][0] + 0.005)
        return z1 - dz[0][1] if studydb.finite(z1) else None

    out += per_z0_rows(setups, run, jump, "+.3f", nrep)
    out += ["", "## (f) Variable Z against constant Z = 8", "",
            "| setup | Z0 | t_0.75 variable / constant | t_0.80 variable / constant | ratio of t_0.80 |",
            "|---|---|---|---|---|"]
    for s in setups:
        for z0 in Z0S:
            rv, rc = run(s, z0, "variable_z"), run(s, z0, "constant_z8")
            q = paired(rv, rc, ratio_of("t080"))
            out.append(f"| {s} | {z0} | {fmt_stat([r['t075'] for r in rv], '.1f', nrep)} / "
                       f"{fmt_stat([r['t075'] for r in rc], '.1f', nrep)} | "
                       f"{fmt_stat([r['t080'] for r in rv], '.1f', nrep)} / "
                       f"{fmt_stat([r['t080'] for r in rc], '.1f', nrep)} | {fmt_stat(q, '.4f', nrep)} |")
    out += extrapolated_law_table(run, setups)
    out += ["", "## Every run", "",
            "| setup | Z0 | variant | seed | status | final density | out-of-range fraction | steps | CG iterations | wall s |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(runs, key=lambda r: (str(r["axes"].get("setup")), int(r["axes"].get("z0")),
                                         str(r["axes"].get("variant")), r["rep"])):
        ax = r["axes"]
        fail = f" ({r['failure_class']})" if r["failure_class"] else ""
        out.append(f"| {ax.get('setup')} | {ax.get('z0')} | {ax.get('variant')} | {r['rep']} | {r['status']}{fail} | "
                   f"{fmt(r['final_density'], '.4f')} | {fmt(r['oor'], '.3f')} | {r['steps'] or '–'} | "
                   f"{r['cg'] or '–'} | {fmt(r['run_wall_s'], '.0f')} |")
    studydb.write_markdown(a.out, "claims.md", out)


if __name__ == "__main__":
    main()
