#!/usr/bin/env python3
"""Equilibrium pore surfaces of equal grains by Surface Evolver: X(s), F_hat(s) for the sc (Z = 6)
and bcc (Z = 8) open- and closed-pore branches at a half dihedral angle psi.

    python3 tools/surfaces/surfaces.py table --psi 60 --out solver/data/psi60.csv [--refine 4] [--jobs 2]
    python3 tools/surfaces/surfaces.py point --lattice bcc --s 1.9 --psi 60 [--refine 3]
    python3 tools/surfaces/surfaces.py refinement --psi 60 --out FILE.csv   (levels L-1, L, L+1)
    python3 tools/surfaces/surfaces.py compare NEW.csv REF.csv              (max deviation on trusted rows)

Method and limits: docs/surfaces.md (after ../shared/docs/SURFACES-METHOD.md). Python standard
library and the Debian package evolver-nox only.
"""
import argparse
import concurrent.futures
import contextlib
import csv
import datetime
import math
import multiprocessing
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evolver_models as em  # noqa: E402

EVOLVER = os.environ.get("SINTER_EVOLVER", "evolver-nox-d")
DELTA = 0.002        # energy derivative step in s
AGREE = 0.01         # the two force estimates agree within 1 %: trusted, and F_hat is their mean
VOL_STEP = 1e-3     # relative volume step of the bcc pressure
CONVERGED = 1e-6     # re-minimising after the +-delta excursions changes E by less than this

COLUMNS = ["lattice", "Z", "psi_deg", "s", "branch", "X", "Fhat", "Fhat_force_balance",
           "Fhat_energy", "rel_disagreement", "trusted", "f_lattice", "f_bcc",
           "refine", "vertices", "energy_grain", "energy_rechange", "topology_ok", "schedule",
           "evolver", "generated", "X_second", "Fhat_first", "Fhat_second"]
# energy_grain: the interfacial energy of one grain (its free surface and its half of each GB) in
# units of gamma_s R^2. Where both sc branches exist at one s, the lower energy is the equilibrium:
# the crossing of the two is the pinch-off (SURFACES-METHOD.md: s = 1.715 at psi = 60).
# bcc/closed_pores only: X_second = radius of a square (second-neighbour) GB, and the force
# balance of each GB apart (Fhat_first on the (111) GB, Fhat_second on a square GB); Fhat is then
# the force per first-neighbour contact that the energy derivative measures, Fhat_first +
# (sqrt(3)/2) Fhat_second (docs/surfaces.md).


def minimise(steps):
    # Gradient steps, then Newton line searches (hessian_seek never raises the energy) until the
    # energy changes by less than 1e-10 per round (at most 40 rounds).
    return (f"g {steps}; ee := total_energy; kk := 0; do {{ g 5; hessian_seek; de := ee - total_energy; "
            f"ee := total_energy; kk += 1 }} while (abs(de) > 1e-10 and kk < 40);")


def newton(steps):
    return f"g {steps}; hessian; hessian; hessian; hessian;"


def relax(rounds):
    # Gradient steps with equiangulation and vertex averaging between them: on the bcc wedge the
    # contact line travels far from the start (X 0.35 -> 0.48 at s = 1.9) and, without the mesh
    # repairs, squeezes the triangles next to it until the steps stall (X stuck at 0.41).
    return f"kk := 0; do {{ g 10; u; V; kk += 1 }} while kk < {rounds};"


RESPACE = """procedure respace_line(integer qa, integer ja, integer ca, integer cb) {
  local nn, da, db, cnt, tt;
  nn := 0;
  foreach vertex va where va.on_constraint ca and va.on_constraint cb and va.id != qa and va.id != ja do nn += 1;
  foreach vertex va where va.on_constraint ca and va.on_constraint cb and va.id != qa and va.id != ja do {
    da := (va.x - vertex[qa].x)^2 + (va.y - vertex[qa].y)^2 + (va.z - vertex[qa].z)^2;
    cnt := 1;
    foreach vertex vb where vb.on_constraint ca and vb.on_constraint cb and vb.id != qa and vb.id != ja do {
      db := (vb.x - vertex[qa].x)^2 + (vb.y - vertex[qa].y)^2 + (vb.z - vertex[qa].z)^2;
      if db < da or (db == da and vb.id < va.id) then cnt += 1 };  // coincident vertices: by id
    tt := cnt / (nn + 1);
    va.x := vertex[qa].x + tt * (vertex[ja].x - vertex[qa].x);
    va.y := vertex[qa].y + tt * (vertex[ja].y - vertex[qa].y);
    va.z := vertex[qa].z + tt * (vertex[ja].z - vertex[qa].z);
  }
}"""


def respace(mesh):
    # A junction line's interior vertices sit between flat facets, so no energy places them:
    # its moving end (the pore's corner) pushes them together until edges of zero length and
    # facets of zero area appear, and with them a singular Hessian (bcc closed pores: hessian_seek
    # stalled and Newton diverged). Spacing them evenly, in their order, changes no energy.
    calls = " ".join(f"respace_line({a + 1}, {b + 1}, {ca}, {cb});" for a, b, ca, cb in mesh.lines)
    return f"respace := {{ {calls} }}"


def script(mesh, refine, use_newton=None):
    closed_bcc = mesh.lattice == "bcc" and mesh.branch == "closed_pores"
    if closed_bcc:
        # Plain gradient steps and equiangulation: the start is near the state, and vertex
        # averaging (V) drags the junction-line vertices off the hexagon edges' ends; the
        # junction lines are respaced after every gradient stage instead.
        out = [RESPACE, respace(mesh), "g 100; respace;"]
        for _ in range(refine):
            out += ["r;", "g 500; respace;", "u;", "g 500; respace;"]
        out += ["u;", "g 2000; respace;", "u;", "g 2000; respace;"]
    elif mesh.lattice == "bcc":
        out = [relax(60)]
        for _ in range(refine):
            out += ["r;", relax(15)]
    else:
        out = ["g 30;"]
        for _ in range(refine):
            out += ["r;", "g 20;", "u;", "V;", "g 20;", "u;"]
    # bcc and sc open pores: the state is a true minimum of the cell, so Newton steps (`hessian`)
    # converge in 2-3 steps where the hessian_seek rounds crawl (bcc: minutes of CPU per point; sc
    # open at refinement 2: E after the +-delta excursions 7-9e-6 off, 1.2e-6 with Newton; at
    # refinement 3 Newton takes 5 s of CPU per point, docs/surfaces.md).
    # bcc closed pores: Newton as well, once the junction lines are respaced (before, their
    # degenerate facets made it diverge, and gradient steps crawled).
    if use_newton is None:
        use_newton = mesh.lattice == "bcc" or mesh.branch == "open_pores"
    settle = newton if use_newton else minimise
    if mesh.lines and use_newton:
        settle = lambda steps: f"g {steps}; respace; hessian; hessian; hessian; hessian;"  # noqa: E731
    out += [settle(50), settle(20)]
    if closed_bcc and not use_newton:  # each excursion of the line searches needs gradient steps too
        settle = lambda steps: minimise(25 * steps)  # noqa: E731
    body_p = " ".join(f'printf "P{b} %.15g\\n", body[{b}].pressure;' for b in sorted(mesh.bodies))
    out += ['printf "E0 %.15g\\n", total_energy;', body_p,
            'printf "NV %d\\n", vertex_count;',
            'foreach vertex vv do printf "V %d %.15g %.15g %.15g\\n", vv.id, vv.x, vv.y, vv.z;',
            'foreach facet ff do printf "F %d %d %d %d\\n", ff.color, ff.vertex[1].id, '
            'ff.vertex[2].id, ff.vertex[3].id;']
    s0 = repr(mesh.s)
    # Newton: each excursion starts from the minimum at s (Newton from s + delta straight to
    # s - delta can diverge).
    for tag, val in (("EP", f"{s0} + {DELTA}"), ("EM", f"{s0} - {DELTA}"), ("EB", s0)):
        back = [f"ss := {s0};", settle(20)] if tag == "EP" and use_newton else []
        out += [f"ss := {val};", settle(20), f'printf "{tag} %.15g\\n", total_energy;'] + back
    if mesh.lattice == "bcc":
        # The pressure as dE/dV with both volumes changed by +-VOL_STEP (relative): independent
        # of Evolver's multipliers, which scattered by ~10 % on the earlier whole-cube cell.
        for tag, f in (("VP", 1 + VOL_STEP), ("VB", 1.0), ("VM", 1 - VOL_STEP)):
            out += [" ".join(f"body[{b}].target := {v!r}*{f!r};" for b, (v, _) in mesh.bodies.items()),
                    settle(20), f'printf "{tag} %.15g\\n", total_energy;']
    out.append("q")
    return "\n".join(out) + "\n"


_children = set()  # the pids of the Evolver processes this process is waiting for
_scratch = set()   # and their directories
_STOP_SIGNALS = {signal.SIGTERM, signal.SIGINT}


@contextlib.contextmanager
def signals_held():
    """SIGTERM and SIGINT wait while a scratch directory or an Evolver exists but is not yet
    recorded (or is being forgotten), so the handler always finds what it must remove. A child
    started here inherits the mask; Evolver ignores both signals anyway and is stopped by SIGKILL."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def run_evolver(mesh, refine, use_newton=None):
    with signals_held():
        tmp = tempfile.mkdtemp(prefix="sinter-se-")
        _scratch.add(tmp)
    try:
        fe, cmd = os.path.join(tmp, "cell.fe"), os.path.join(tmp, "run.cmd")
        with open(fe, "w") as f:
            f.write(mesh.datafile())
        with open(cmd, "w") as f:
            f.write(script(mesh, refine, use_newton))
        # Evolver ignores SIGTERM and SIGINT: it runs in its own session and is killed with
        # SIGKILL when this process stops for any reason (a signal, a timeout, an error).
        with signals_held():
            p = subprocess.Popen([EVOLVER, "-x", "-f", cmd, fe], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 stdin=subprocess.DEVNULL, text=True, start_new_session=True)
            _children.add(p.pid)
        try:
            stdout, stderr = p.communicate(timeout=3600)
        except BaseException:
            p.kill()
            p.wait()
            raise
        finally:
            with signals_held():
                _children.discard(p.pid)
    finally:
        with signals_held():
            shutil.rmtree(tmp, ignore_errors=True)
            _scratch.discard(tmp)
    if p.returncode != 0 and "E0 " not in stdout:
        raise RuntimeError(f"{EVOLVER} failed on {mesh.lattice}/{mesh.branch} s = {mesh.s}:\n"
                           + stdout[-2000:] + stderr[-2000:])
    return stdout


def stop_on_sigterm():
    """On SIGTERM or SIGINT: kill this process's Evolver, remove its scratch directory, terminate
    the workers of a pool (each does the same) and exit at once. Not through an exception: a pool
    worker would take the next point, and a pool whose workers die can hang in its shutdown. A
    table's CSV is rewritten after each point, so what it holds stays whole. Set before a pool
    forks, so its workers inherit it.
    The handler runs once (a second signal is ignored: the pool's manager sends one to the
    workers left when another exits) and takes no lock: it may interrupt Popen.wait, which holds
    one, so it kills and reaps by pid."""
    def handler(signum, frame):
        for sig in _STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        for pid in list(_children):
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass  # already gone, or reaped by the code this handler interrupted
        for d in list(_scratch):
            shutil.rmtree(d, ignore_errors=True)
        workers = multiprocessing.active_children()
        for c in workers:
            c.terminate()
        for c in workers:
            c.join(10)
        os._exit(128 + signum)
    for sig in _STOP_SIGNALS:
        signal.signal(sig, handler)


def evolver_version():
    p = subprocess.run([EVOLVER, "-V"], capture_output=True, text=True, stdin=subprocess.DEVNULL)
    m = re.search(r"Version ([^,]+)", p.stdout + p.stderr)
    return m.group(1).strip() if m else "unknown"


def number(text):
    try:
        return float(text)
    except ValueError:  # Evolver prints "(NaN)" for a lost state
        return math.nan


def parse(text):
    vals, verts, faces = {}, {}, []
    for line in text.splitlines():
        line = line.replace("Enter command: ", "")
        tok = line.split()
        if not tok:
            continue
        if tok[0] == "V" and len(tok) == 5:
            verts[int(tok[1])] = tuple(map(number, tok[2:]))
        elif tok[0] == "F" and len(tok) == 5:
            faces.append(tuple(map(int, tok[1:])))
        elif tok[0] in ("E0", "EP", "EM", "EB", "P1", "P2", "NV", "VP", "VM") and len(tok) == 2:
            vals[tok[0]] = number(tok[1])
    return vals, verts, faces


def norm(a):
    return math.sqrt(em.dot(a, a))


def geometry(mesh, verts, faces):
    """GB area, contact-line data and junction lengths per contact, from the final mesh."""
    gb_area, edge_faces = {}, {}
    for colour, a, b, c in faces:
        pa, pb, pc = verts[a], verts[b], verts[c]
        n = em.cross(em.sub(pb, pa), em.sub(pc, pa))
        if colour in GB_COLOURS:
            key = wall_of(mesh, n, colour)
            gb_area[key] = gb_area.get(key, 0.0) + 0.5 * norm(n)
        for e, third in (((a, b), c), ((b, c), a), ((c, a), b)):
            edge_faces.setdefault(tuple(sorted(e)), []).append((colour, third, key_or_none(mesh, colour, n)))
    line = {}      # per contact: list of (length, edge, [(colour, third vertex)])
    junction = {}  # per contact: junction-line length (sc closed pores)
    for e, fl in edge_faces.items():
        gbs = [f for f in fl if f[0] in GB_COLOURS]
        free = [f for f in fl if f[0] in (em.FREE1, em.FREE2)]
        length = norm(em.sub(verts[e[0]], verts[e[1]]))
        if gbs and free:
            line.setdefault(gbs[0][2], []).append((length, e, free))
        elif len(gbs) == 2 and gbs[0][2] != gbs[1][2]:
            for g in gbs:
                junction[g[2]] = junction.get(g[2], 0.0) + length
    return gb_area, line, junction


GB_COLOURS = (em.GB, em.GB2)


def wall_of(mesh, n, colour=em.GB):
    if mesh.lattice == "bcc":
        return "sq" if colour == em.GB2 else "gb"
    return "xyz"[max(range(3), key=lambda k: abs(n[k]))]


def key_or_none(mesh, colour, n):
    return wall_of(mesh, n, colour) if colour in GB_COLOURS else None


def force_balance(mesh, vals, verts, gb_area, line, junction):
    """F_hat from -P A + line force (+ junction tension), per contact of the full grain."""
    psi = math.radians(mesh.psi)
    if mesh.lattice == "sc":
        # The octant holds a quarter of each of the three contacts on its walls.
        out = []
        for w in "xyz":
            A = 4 * gb_area.get(w, 0.0)
            L = 4 * sum(l for l, _, _ in line.get(w, []))
            J = 4 * junction.get(w, 0.0)
            out.append(-vals["P1"] * A + L * math.sin(psi) + math.cos(psi) * J)
        return sum(out) / 3, 4 * sum(gb_area.values()) / 3, {}
    # bcc: the flat GB is shared by two grains that meet it at psi1 != psi2; cos psi1 + cos psi2 =
    # 2 cos psi holds exactly, so only their measured difference enters (the mesh bias cancels).
    A = mesh.copies * gb_area["gb"]
    g = [1 / math.sqrt(3)] * 3
    c_mid = [mesh.s / (2 * math.sqrt(3))] * 3
    F = 0.0
    for length, (i, j), free in line["gb"]:
        p, q = verts[i], verts[j]
        e = em.sub(q, p)
        e = [x / norm(e) for x in e]
        u = em.cross(g, e)
        mid = [(p[k] + q[k]) / 2 for k in range(3)]
        if em.dot(u, em.sub(mid, c_mid)) < 0:
            u = [-x for x in u]
        ang = {}
        for colour, third, _ in free:
            t = em.sub(verts[third], p)
            t = em.sub(t, [em.dot(t, e) * x for x in e])
            t = [x / norm(t) for x in t]
            ang[colour] = math.acos(max(-1.0, min(1.0, em.dot(t, u))))
        half = 0.5 * (ang[em.FREE1] - ang[em.FREE2])
        m = math.acos(min(1.0, math.cos(psi) / math.cos(half)))
        F += length * math.sin(m) * math.cos(half)
    P = (vals["VP"] - vals["VM"]) / (2 * VOL_STEP * sum(v for v, _ in mesh.bodies.values()))
    # Closed pores: the (111) GB ends on junction lines with the square GBs (the hexagon edges;
    # the planes meet at theta = acos(1/sqrt(3))). By virtual work, moving one GB plane by d with
    # the other fixed moves the junction line by d/sin(theta) in the other plane (that facet
    # grows) and by d cot(theta) in its own (it shrinks), each at its tension in the cell: the
    # square facet cos psi (the grain's half), the (111) facet 2 cos psi (the whole GB). With
    # perpendicular planes this is the sc closed-pore term cos psi * J.
    J = junction.get("gb", 0.0)
    grow, shrink = math.sqrt(3 / 2), math.sqrt(1 / 2)  # 1/sin(theta), cot(theta)
    F1 = mesh.copies * (F + (grow - 2 * shrink) * math.cos(psi) * J) - P * A
    if mesh.branch == "open_pores":
        return F1, A, {}
    # The square GBs: each grain meets its mirror image, so at the angle psi (as sc open). The
    # wedge holds a 45-degree sector (1/8) of two of them, grain 1's and grain 2's (average).
    A2 = 4 * gb_area.get("sq", 0.0)
    L2 = 4 * sum(length for length, _, _ in line.get("sq", []))
    J2 = 4 * junction.get("sq", 0.0)
    F2 = -P * A2 + L2 * math.sin(psi) + (2 * grow - shrink) * math.cos(psi) * J2
    # Per (111) GB of the cube: one (111) GB and 3/4 of a square GB, whose distance 2s/sqrt(3)
    # changes by 2/sqrt(3) per unit s: dE/ds = F1 + (sqrt(3)/2) F2.
    return (F1 + math.sqrt(3) / 2 * F2, A,
            {"X_second": f"{math.sqrt(A2 / math.pi):.5f}", "Fhat_first": f"{F1:.5f}",
             "Fhat_second": f"{F2:.5f}"})


def topology_ok(mesh, verts, faces):
    """The branch's topology still holds: checked on the GB vertices."""
    h = mesh.s / 2 if mesh.lattice == "sc" else mesh.s / math.sqrt(3)
    tol = 1e-6
    gb_v = {v for colour, *vs in faces if colour == em.GB for v in vs}
    if mesh.lattice == "bcc" and mesh.branch == "closed_pores":
        # The pore exists and stays in its corner of the wedge: both junction lines have length
        # (J1 off Q, J2 off R: the pore does not reach the planes y = z, x = y), the pore surfaces
        # stay off those planes and on their grains' sides of x = h (grain 1) and z = 0 (grain 2).
        free1 = {v for colour, *vs in faces if colour == em.FREE1 for v in vs}
        free2 = {v for colour, *vs in faces if colour == em.FREE2 for v in vs}
        _, line, junction = geometry(mesh, verts, faces)
        lo = 1e-4 * h
        return (junction.get("gb", 0.0) > 0.05 * h and line.get("gb") and line.get("sq") and
                all(verts[v][1] - verts[v][2] > lo and verts[v][0] - verts[v][1] > lo for v in free1 | free2) and
                all(verts[v][0] < h + lo for v in free1) and all(verts[v][2] > -lo for v in free2))
    if mesh.lattice == "bcc":
        # Open pores: the contact stays inside the hexagon (off the wedge's faces z = 0, x = h),
        # and neither grain reaches the face where its second neighbour's mirror image begins
        # (grain 1 at x = h, grain 2 at z = 0: nothing holds the free surfaces inside).
        free1 = {v for colour, *vs in faces if colour == em.FREE1 for v in vs}
        free2 = {v for colour, *vs in faces if colour == em.FREE2 for v in vs}
        return (all(verts[v][2] > tol and verts[v][0] < h - tol for v in gb_v) and
                all(verts[v][0] < h - tol for v in free1) and all(verts[v][2] > tol for v in free2))
    if not all(-tol <= c <= h + tol for p in verts.values() for c in p):
        return False  # the grain left its cell (a lost state)
    on_two_walls = [v for v in gb_v if sum(abs(verts[v][k] - h) < tol for k in range(3)) >= 2]
    if mesh.branch == "open_pores":
        return not on_two_walls  # GB discs do not touch
    # Closed pores: each junction line is longer than a few mesh edges, and no GB vertex reaches
    # the cube corner (the pore exists).
    return bool(on_two_walls) and all(
        sum(abs(verts[v][k] - h) < tol for k in range(3)) < 3 for v in gb_v)


def compute_point(lattice, branch, s, psi, refine):
    mesh = em.BUILDERS[(lattice, branch)](s, psi)
    if branch == "open_pores" or mesh.lines:
        # Newton steps first (cheap); where they fail the trust rules (psi = 45 sc: some states
        # blow up or stall; bcc near its branch end at 1.80-1.81, refinements 3 and 4: the +-delta
        # excursions diverge), the line-search schedule, which never raises the energy (2-20x the
        # cost). The row records the schedule it comes from.
        try:
            row = measure(mesh, parse(run_evolver(mesh, refine, use_newton=True)), refine, "newton")
            if row["trusted"]:
                return row
        except RuntimeError:  # Newton blew the surface up until Evolver gave up (bcc closed, refinement 3)
            pass
        return measure(mesh, parse(run_evolver(mesh, refine, use_newton=False)), refine, "seek")
    return measure(mesh, parse(run_evolver(mesh, refine)), refine, "seek")


def measure(mesh, parsed, refine, schedule):
    """One table row from the final state of one Evolver run."""
    vals, verts, faces = parsed
    lattice, branch, s, psi = mesh.lattice, mesh.branch, mesh.s, mesh.psi
    row = {"lattice": lattice, "Z": 6 if lattice == "sc" else 8, "psi_deg": f"{psi:.1f}",
           "s": f"{s:.4f}", "branch": branch, "refine": refine, "vertices": len(verts),
           "schedule": schedule}
    f_sc, f_bcc = 1 - (4 * math.pi / 3) / s ** 3, 1 - math.pi * math.sqrt(3) / s ** 3
    row["f_lattice"] = f"{f_sc if lattice == 'sc' else f_bcc:.5f}"
    row["f_bcc"] = f"{f_bcc:.5f}"
    needed = ["E0", "EP", "EM", "EB", "P1"] + (["P2", "VP", "VM"] if lattice == "bcc" else [])
    finite = (all(k in vals and math.isfinite(vals[k]) for k in needed) and faces and
              all(math.isfinite(c) for p in verts.values() for c in p))
    if not finite:
        row.update(X="", Fhat="", Fhat_force_balance="", Fhat_energy="", rel_disagreement="",
                   trusted=0, energy_rechange="", topology_ok=0)
        return row
    gb_area, line, junction = geometry(mesh, verts, faces)
    F_fb, A, extra = force_balance(mesh, vals, verts, gb_area, line, junction)
    # Energy per contact: sc E_grain = 8 E_octant over 6 half contacts; bcc one GB per cube of
    # mesh.copies wedges.
    per = 8 / 3 if lattice == "sc" else mesh.copies
    F_E = per * (vals["EP"] - vals["EM"]) / (2 * DELTA)
    dis = abs(F_fb - F_E) / abs(F_E)
    rechange = abs(vals["EB"] - vals["E0"])
    # The cell holds 1/8 of the grain (sc octant) or 1/24 of a grain's share (bcc wedge: 1/48 of
    # two grains and 1/6 of a GB, of which each grain has four halves).
    row["energy_grain"] = f"{(8 if lattice == 'sc' else 24) * vals['E0']:.7f}"
    topo = topology_ok(mesh, verts, faces)
    trusted = topo and rechange < CONVERGED and dis < AGREE
    row.update(X=f"{math.sqrt(A / math.pi):.5f}",
               Fhat=f"{(0.5 * (F_fb + F_E) if dis < AGREE else F_E):.5f}",
               Fhat_force_balance=f"{F_fb:.5f}", Fhat_energy=f"{F_E:.5f}",
               rel_disagreement=f"{dis:.5f}", trusted=int(trusted),
               energy_rechange=f"{rechange:.2e}",
               topology_ok=int(topo), **extra)
    return row


def grid(lo, hi, step):
    n = int(round((hi - lo) / step))
    return [round(lo + k * step, 4) for k in range(n + 1)]


# Default grid per branch: the ranges where psi = 60 found each topology, widened by a few
# points so that other angles find their own ends (rows outside a branch's topology are kept,
# untrusted, as in psi60.csv).
DEFAULT_GRID = {("sc", "closed_pores"): (1.65, 1.75), ("sc", "open_pores"): (1.70, 2.05),
                ("bcc", "closed_pores"): (1.76, 1.82), ("bcc", "open_pores"): (1.79, 2.06)}
BRANCH_ORDER = {k: i for i, k in enumerate(DEFAULT_GRID)}


def table(psi, refine, jobs, points=None, step=0.01, out=None):
    tasks = []
    for key, (lo, hi) in DEFAULT_GRID.items():
        ss = points.get(key, []) if points is not None else grid(lo, hi, step)
        tasks += [(key[0], key[1], s, psi, refine) for s in ss]
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%MZ")
    version = evolver_version()
    order = BRANCH_ORDER
    rows = []
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as ex:
        for r in ex.map(compute_point_args, tasks):
            r["evolver"], r["generated"] = version, stamp
            rows.append(r)
            rows.sort(key=lambda r: (order[(r["lattice"], r["branch"])], float(r["s"])))
            if out:  # rewritten after every point: a long run keeps what it has computed
                write_csv(rows, out)
    return rows


def compute_point_args(t):
    """compute_point for a pool; a point whose measurement fails (lost state, degenerate mesh)
    becomes an untrusted row with the error, not the end of the table."""
    try:
        return compute_point(*t)
    except (ArithmeticError, ValueError, KeyError, RuntimeError, subprocess.TimeoutExpired) as e:
        lattice, branch, s, psi, refine = t
        print(f"{lattice}/{branch} s = {s}: {type(e).__name__}: {e}", file=sys.stderr)
        return {"lattice": lattice, "Z": 6 if lattice == "sc" else 8, "psi_deg": f"{psi:.1f}",
                "s": f"{s:.4f}", "branch": branch, "refine": refine, "trusted": 0, "topology_ok": 0}


@contextlib.contextmanager
def whole_file(path):
    """Open path for writing beside it and rename over it when done: a file rewritten after every
    point is whole on disk even when a signal stops the generator mid-write."""
    tmp = f"{path}.part"
    with open(tmp, "w", newline="") as f:
        yield f
    os.replace(tmp, path)


def write_csv(rows, path):
    with whole_file(path) as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(r)


def write_refinement(rows, levels, path):
    """One line per (point, level); err_* is the change to the next finer level (the
    discretisation error of that level), empty for the finest."""
    by = {}
    for r in rows:
        by.setdefault((r["lattice"], r["branch"], r["s"]), {})[r["refine"]] = r
    cols = ["lattice", "branch", "s", "refine", "vertices", "X", "Fhat_energy",
            "Fhat_force_balance", "rel_disagreement", "trusted", "err_X", "err_Fhat_energy"]
    with whole_file(path) as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for key, lv in by.items():
            for L in levels:
                if L not in lv:
                    continue
                r, nxt = lv[L], lv.get(L + 1)
                err = ["", ""]
                if nxt and r.get("X") and nxt.get("X"):
                    err = [f"{abs(float(r[c]) / float(nxt[c]) - 1):.2e}" for c in ("X", "Fhat_energy")]
                w.writerow([*key, L] + [r.get(c, "") for c in cols[4:10]] + err)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def compare(new_rows, ref_rows, cols=("X", "Fhat")):
    """Relative deviation of new from ref on the rows trusted in ref (matched by lattice, branch, s)."""
    ref = {(r["lattice"], r["branch"], f"{float(r['s']):.4f}"): r for r in ref_rows}
    out = []
    for r in new_rows:
        k = (r["lattice"], r["branch"], f"{float(r['s']):.4f}")
        if k not in ref or ref[k]["trusted"] != "1":
            continue
        dev = {}
        for c in cols:
            try:
                dev[c] = abs(float(r[c]) - float(ref[k][c])) / abs(float(ref[k][c]))
            except ValueError:
                dev[c] = math.inf
        out.append((k, dev, r["trusted"]))
    return out


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("table")
    t.add_argument("--psi", type=float, required=True)
    t.add_argument("--refine", type=int, default=4)
    t.add_argument("--jobs", type=int, default=2)
    t.add_argument("--step", type=float, default=0.01)
    t.add_argument("--like", help="take the s values of this CSV (e.g. the shipped psi60.csv)")
    t.add_argument("--grid", help="lattice/branch=lo:hi[:step][+lo:hi[:step]],... s values per branch (step default --step) "
                   "(default: the psi = 60 ranges of DEFAULT_GRID; each angle moves the branch ends)")
    t.add_argument("--only", help="lattice/branch,... to compute (default all three)")
    t.add_argument("--out", required=True)
    p = sub.add_parser("point")
    p.add_argument("--lattice", choices=["sc", "bcc"], required=True)
    p.add_argument("--branch", default="open_pores", choices=["open_pores", "closed_pores"])
    p.add_argument("--s", type=float, required=True)
    p.add_argument("--psi", type=float, default=60)
    p.add_argument("--refine", type=int, default=3)
    f = sub.add_parser("refinement")
    f.add_argument("--psi", type=float, default=60)
    f.add_argument("--levels", default="2,3,4")
    f.add_argument("--points", required=True,
                   help="lattice/branch/s,... e.g. sc/open_pores/1.9,sc/closed_pores/1.69")
    f.add_argument("--jobs", type=int, default=2)
    f.add_argument("--out", required=True)
    m = sub.add_parser("merge", help="join tables (e.g. branches computed at different refinements)")
    m.add_argument("inputs", nargs="+")
    m.add_argument("--out", required=True)
    c = sub.add_parser("compare")
    c.add_argument("new")
    c.add_argument("ref")
    a = ap.parse_args(argv)
    stop_on_sigterm()  # set before any pool forks, so its workers inherit it
    if a.cmd == "point":
        row = compute_point(a.lattice, a.branch, a.s, a.psi, a.refine)
        cols = [c for c in COLUMNS if c not in ("evolver", "generated")]
        print(",".join(cols))
        print(",".join(str(row.get(k, "")) for k in cols))
        return 0
    if a.cmd == "table":
        if not (0 < a.psi < 90):
            raise SystemExit(f"--psi {a.psi}: the half dihedral angle must lie in (0, 90) degrees")
        points = None
        if a.like:
            points = {}
            for r in read_csv(a.like):
                points.setdefault((r["lattice"], r["branch"]), []).append(float(r["s"]))
        if a.grid:
            if a.like:
                raise SystemExit("--grid and --like both give the s values: use one")
            points = {}
            for item in a.grid.split(","):
                key, _, rng = item.partition("=")
                key = tuple(key.split("/"))
                if key not in DEFAULT_GRID or any(seg.count(":") not in (1, 2) for seg in rng.split("+")):
                    raise SystemExit(f"--grid {item!r}: expected lattice/branch=lo:hi[:step][+lo:hi[:step]...] "
                                     f"with lattice/branch one of {', '.join('/'.join(k) for k in DEFAULT_GRID)}")
                ss = set()
                for seg in rng.split("+"):
                    lo, hi, *step = (float(x) for x in seg.split(":"))
                    ss.update(grid(lo, hi, step[0] if step else a.step))
                points[key] = sorted(ss)
        if a.only:
            keep = {tuple(k.split("/")) for k in a.only.split(",")}
            points = {k: v for k, v in (points or {k: grid(*r, a.step) for k, r in DEFAULT_GRID.items()}).items()
                      if k in keep}
        rows = table(a.psi, a.refine, a.jobs, points, a.step, a.out)
        print(f"wrote {len(rows)} rows to {a.out}")
        return 0
    if a.cmd == "refinement":
        levels = [int(x) for x in a.levels.split(",")]
        pts = [p.split("/") for p in a.points.split(",")]
        tasks = [(lat, br, float(sv), a.psi, L) for lat, br, sv in pts for L in levels]
        rows = []
        with concurrent.futures.ProcessPoolExecutor(max_workers=a.jobs) as ex:
            for r in ex.map(compute_point_args, tasks):
                rows.append(r)
                write_refinement(rows, levels, a.out)
        print(open(a.out).read())
        return 0
    if a.cmd == "merge":
        rows, seen = [], {}
        for path in a.inputs:
            for r in read_csv(path):
                k = (r["lattice"], r["branch"], f"{float(r['s']):.4f}")
                if k in seen:
                    raise SystemExit(f"merge: {'/'.join(k)} is in both {seen[k]} and {path}")
                seen[k] = path
                rows.append(r)
        if len({r["psi_deg"] for r in rows}) > 1:
            raise SystemExit("merge: the inputs are for different angles: " +
                             ", ".join(sorted({r["psi_deg"] for r in rows})))
        order = BRANCH_ORDER
        rows.sort(key=lambda r: (order[(r["lattice"], r["branch"])], float(r["s"])))
        write_csv(rows, a.out)
        print(f"wrote {len(rows)} rows to {a.out}")
        return 0
    if a.cmd == "compare":
        res = compare(read_csv(a.new), read_csv(a.ref))
        worst = {c: max((d[c] for _, d, _ in res), default=0.0) for c in ("X", "Fhat")}
        for k, d, tr in res:
            print(f"{k[0]:4s} {k[1]:13s} s={k[2]}  dX={d['X']:.2e}  dF={d['Fhat']:.2e}  trusted_new={tr}")
        print(f"rows {len(res)}  max dX {worst['X']:.3e}  max dFhat {worst['Fhat']:.3e}")
        return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
