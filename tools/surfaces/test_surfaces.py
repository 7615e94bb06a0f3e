#!/usr/bin/env python3
"""Coarse, fast check of the generator (CTest: surfaces.coarse_psi60): two sc cells at refinement 2
and the bcc wedge at refinement 1 against the shipped psi60.csv (refinement 4), and two bcc
closed-pore cells at refinement 1 against refinement 3; and SIGTERM stopping the generator's Evolver
processes (with a stand-in for Evolver). About 30 s of CPU."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import surfaces  # noqa: E402

SHIPPED = os.path.join(HERE, "..", "..", "solver", "data", "psi60.csv")
RESULTS = os.path.join(HERE, "..", "..", "results", "surfaces")
CLOSED_R3 = os.path.join(RESULTS, "psi60-bcc-closed-r3-respaced.csv")
OPEN_END_R3 = os.path.join(RESULTS, "psi60-bcc-end-r3.csv")
# The acceptance bound for a regenerated table; sc refinement 2 is within 0.06 % (1.90) and
# 0.02 % (1.69) of the shipped values, bcc refinement 1 at 1.82 within 0.04 % (docs/surfaces.md).
TOL = 0.003


class CoarsePsi60(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if shutil.which(surfaces.EVOLVER) is None:
            raise RuntimeError(f"{surfaces.EVOLVER} not found: install the Debian package evolver-nox "
                               "(tools/install-deps.sh does)")
        cls.ref = {(r["lattice"], r["branch"], r["s"]): r for r in surfaces.read_csv(SHIPPED)}

    def check(self, lattice, branch, s, refine=2):
        row = surfaces.compute_point(lattice, branch, s, 60.0, refine)
        ref = self.ref[(lattice, branch, f"{s:.4f}")]
        self.assertEqual(ref["trusted"], "1")
        self.assertEqual(row["topology_ok"], 1, row)
        # The two force estimates are independent: they must agree as on trusted rows.
        self.assertLess(float(row["rel_disagreement"]), surfaces.AGREE, row)
        for col in ("X", "Fhat"):
            dev = abs(float(row[col]) / float(ref[col]) - 1)
            self.assertLess(dev, TOL, f"{lattice}/{branch} s = {s}: {col} {row[col]} vs shipped {ref[col]}")

    def test_sc_open_pores(self):
        self.check("sc", "open_pores", 1.90)

    def test_sc_closed_pores(self):
        self.check("sc", "closed_pores", 1.69)

    def test_bcc_end_of_branch(self):
        # s = 1.82: the last trusted bcc row, where F_hat is steepest (the hardest point).
        self.check("bcc", "open_pores", 1.82, refine=1)

    def test_bcc_closed_pores(self):
        # Past the open branch: the (111) GB fills its hexagon and meets the square GBs on its
        # edges, the pore sits at the cell vertex. Refinement 1 against refinement 3
        # (results/surfaces/psi60-bcc-closed-r3-respaced.csv, docs/surfaces.md): X converges fast, the force
        # balance (with the junction terms) must agree with the energy derivative as on trusted
        # rows, and the pressures of the two grains (symmetric by construction) must agree.
        row = surfaces.compute_point("bcc", "closed_pores", 1.79, 60.0, 1)
        ref = {r["s"]: r for r in surfaces.read_csv(CLOSED_R3)}["1.7900"]
        self.assertEqual(row["topology_ok"], 1, row)
        self.assertLess(float(row["rel_disagreement"]), surfaces.AGREE, row)
        self.assertLess(abs(float(row["X"]) / float(ref["X"]) - 1), TOL, (row["X"], ref["X"]))
        self.assertLess(abs(float(row["Fhat_energy"]) / float(ref["Fhat_energy"]) - 1), 0.01,
                        (row["Fhat_energy"], ref["Fhat_energy"]))

    def test_bcc_closed_pores_are_the_equilibrium_at_1_80(self):
        # The closed-pore state's energy lies below the open branch's (refinement 3, 9.2255 per
        # grain) at s = 1.80: by 0.16 at refinement 3, against 0.005 between refinements 1 and 3.
        row = surfaces.compute_point("bcc", "closed_pores", 1.80, 60.0, 1)
        open_r3 = {r["s"]: r for r in surfaces.read_csv(OPEN_END_R3)}["1.8000"]
        self.assertLess(float(row["energy_grain"]), float(open_r3["energy_grain"]) - 0.1)

    def test_bcc_closed_pores_converge_at_1_80(self):
        # With the junction lines respaced, refinement 2 meets the trust rules at 1.80 in seconds
        # (before: the lines' vertices collapsed onto the pore's corners, the energy moved 4.4e-5
        # on return after a minute of line searches, and the state lay 2e-3 higher).
        row = surfaces.compute_point("bcc", "closed_pores", 1.80, 60.0, 2)
        self.assertEqual(row["trusted"], 1, row)
        self.assertLess(float(row["energy_rechange"]), surfaces.CONVERGED, row)

    def test_compare_matches_rows_by_s(self):
        rows = [dict(r) for r in surfaces.read_csv(SHIPPED)]
        rows[5]["Fhat"] = f"{float(rows[5]['Fhat']) * 1.01:.5f}"
        worst = max(d["Fhat"] for _, d, _ in surfaces.compare(rows, surfaces.read_csv(SHIPPED)))
        self.assertAlmostEqual(worst, 0.01, delta=2e-5)

    def test_merge_joins_parts_and_refuses_a_row_twice(self):
        rows = surfaces.read_csv(SHIPPED)
        with tempfile.TemporaryDirectory() as d:
            a, b, out = (os.path.join(d, n) for n in ("a.csv", "b.csv", "out.csv"))
            surfaces.write_csv([r for r in rows if r["lattice"] == "bcc"], a)
            surfaces.write_csv([r for r in rows if r["lattice"] == "sc"], b)
            surfaces.main(["merge", a, b, "--out", out])
            self.assertEqual([(r["lattice"], r["branch"], r["s"]) for r in surfaces.read_csv(out)],
                             [(r["lattice"], r["branch"], r["s"]) for r in rows])
            os.remove(out)
            with self.assertRaises(SystemExit) as e:
                surfaces.main(["merge", a, SHIPPED, "--out", out])
            self.assertIn("bcc/closed_pores/1.7700 is in both", str(e.exception))
            self.assertFalse(os.path.exists(out))


# A stand-in for Evolver that, like Evolver, ignores SIGTERM and SIGINT: it records its pid and
# its working files' directory, then sleeps.
FAKE_EVOLVER = """#!/usr/bin/env python3
import os, signal, sys, time
if "-V" in sys.argv:
    print("Surface Evolver, Version fake, test"); sys.exit(0)
signal.signal(signal.SIGTERM, signal.SIG_IGN); signal.signal(signal.SIGINT, signal.SIG_IGN)
with open(os.environ["FAKE_EVOLVER_LOG"], "a") as f:
    f.write(f"{os.getpid()} {os.path.dirname(sys.argv[-1])}\\n")
time.sleep(120)
"""


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie is dead but not yet reaped
        return f.read().split(")")[-1].split()[0] != "Z"


class StopsItsEvolver(unittest.TestCase):
    """SIGTERM to the generator, one point or a pool of two, leaves no Evolver running and no
    scratch directory behind (Evolver itself ignores SIGTERM)."""

    def run_and_stop(self, args, evolvers):
        with tempfile.TemporaryDirectory() as d:
            fake, log = os.path.join(d, "evolver"), os.path.join(d, "started")
            with open(fake, "w") as f:
                f.write(FAKE_EVOLVER)
            os.chmod(fake, 0o755)
            env = dict(os.environ, SINTER_EVOLVER=fake, FAKE_EVOLVER_LOG=log)
            p = subprocess.Popen([sys.executable, os.path.join(HERE, "surfaces.py")] + [a.format(dir=d) for a in args],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            started = []
            for _ in range(300):  # up to 30 s for the stand-ins to start
                if os.path.exists(log):
                    with open(log) as f:
                        started = [line.split() for line in f.read().splitlines()]
                if len(started) >= evolvers:
                    break
                time.sleep(0.1)
            self.assertEqual(len(started), evolvers)
            p.send_signal(signal.SIGTERM)
            self.assertEqual(p.wait(timeout=30), 128 + signal.SIGTERM)
            for pid, scratch in started:
                for _ in range(50):
                    if not alive(int(pid)):
                        break
                    time.sleep(0.1)
                self.assertFalse(alive(int(pid)), f"Evolver {pid} still running")
                self.assertFalse(os.path.exists(scratch), scratch)

    def test_one_point(self):
        self.run_and_stop(["point", "--lattice", "sc", "--s", "1.9", "--psi", "60"], 1)

    def test_a_pool_of_two(self):
        self.run_and_stop(["table", "--psi", "60", "--refine", "1", "--jobs", "2",
                           "--grid", "sc/open_pores=1.90:1.95", "--out", "{dir}/table.csv"], 2)


if __name__ == "__main__":
    unittest.main(verbosity=2)
