#!/usr/bin/env python3
"""The measured schedule of a campaign: every attempt of a study's tasks as a bar on its job slot.

    python3 tools/campaign-gantt.py DB --study NAME --out FILE.png [--since ISO-TIME]

Reads the `attempts`, `runs` and `packings` views (docs/store.md), read-only. Attempts are put on
slots greedily by start time (an attempt takes the first slot free when it starts), so the
slot count is what the engine really overlapped. Prints the makespan, the busy time and the
utilisation of the slots, and draws packings and runs in two colours (gnuplot, pngcairo).
"""
import argparse
import datetime
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from studydb import open_db  # noqa: E402  (tools/studydb.py)


def when(text):
    return datetime.datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db")
    ap.add_argument("--study", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--since", help="only attempts started at or after this time (ISO 8601, UTC)")
    a = ap.parse_args()
    con = open_db(a.db)
    rows = con.execute(
        """SELECT a.id, a.attempt, a.started_at, a.ended_at, 'run' AS kind, r.axes FROM attempts a
             JOIN runs r ON r.run_id = a.id WHERE r.study = ?1 AND a.ended_at IS NOT NULL
           UNION ALL
           SELECT a.id, a.attempt, a.started_at, a.ended_at, 'packing', p.n_particles FROM attempts a
             JOIN packings p ON p.packing_id = a.id
            WHERE a.ended_at IS NOT NULL AND p.packing_id IN (SELECT packing_id FROM runs WHERE study = ?1)
           ORDER BY 3""", (a.study,)).fetchall()
    since = when(a.since) if a.since else None
    bars = [(when(r[2]), when(r[3]), r[4], r[5]) for r in rows if since is None or when(r[2]) >= since]
    if not bars:
        sys.exit(f"no finished attempts of study {a.study} in {a.db}")
    t0 = min(b[0] for b in bars)
    slots_end, placed = [], []
    for s, e, kind, label in bars:
        k = next((i for i, end in enumerate(slots_end) if end <= s + 1e-3), None)
        if k is None:
            slots_end.append(e)
            k = len(slots_end) - 1
        slots_end[k] = e
        placed.append((s - t0, e - t0, k, kind, label))
    makespan = max(p[1] for p in placed)
    busy = sum(p[1] - p[0] for p in placed)
    print(f"{len(placed)} attempts on {len(slots_end)} slots: makespan {makespan:.0f} s, busy {busy:.0f} s, "
          f"utilisation {busy / (makespan * len(slots_end)):.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("packing", "run"):
            with open(os.path.join(tmp, kind), "w") as f:
                for s, e, k, kd, _ in placed:
                    if kd == kind:
                        f.write(f"{(s + e) / 2 / 60} {k} {(e - s) / 2 / 60} 0.35\n")
        script = (f'set terminal pngcairo size 1000,{200 + 60 * len(slots_end)} font "DejaVu Sans,11"\n'
                  f'set output "{a.out}"\nset title "{a.study}: measured schedule"\nset xlabel "minutes"\n'
                  f'set ylabel "job slot"\nset ytics 1\nset yrange [-0.6:{len(slots_end) - 0.4}]\n'
                  f'set style fill solid 0.6 border -1\nset key outside top center horizontal\n'
                  f'plot "{tmp}/packing" with boxxyerror lc rgb "#c08030" title "packing", '
                  f'"{tmp}/run" with boxxyerror lc rgb "#3070b0" title "run"\n')
        r = subprocess.run(["gnuplot"], input=script, text=True, capture_output=True)
        if r.returncode != 0:
            sys.exit(f"gnuplot failed:\n{r.stderr}")
    print(a.out)


if __name__ == "__main__":
    main()
