# Run from the repository root: python3 results/surfaces/assemble-psi60-2026-12-24.py (solver/data/psi60-README.md, "Changes").
# psi60.csv of 2026-12-24: the shipped rows but bcc's closed-pore rows and its open row at 1.81,
# then the respaced closed rows up to 1.81 and the open rows 1.80, 1.805, 1.81 with their energies.
import csv, sys
sys.path.insert(0, "tools/surfaces")
import surfaces as S
R = "results/surfaces/"
keep = [r for r in S.read_csv("solver/data/psi60.csv")
        if not (r["lattice"] == "bcc" and (r["branch"] == "closed_pores" or r["s"] in ("1.8000", "1.8050", "1.8100")))]
closed = [r for r in S.read_csv(R + "psi60-bcc-closed-r3-respaced.csv") if float(r["s"]) <= 1.81 + 1e-9]
open_ = [r for r in S.read_csv(R + "psi60-bcc-end-r3.csv") if r["s"] in ("1.8000", "1.8100")]
open_ += [r for r in S.read_csv(R + "psi60-gap-rows.csv") if r["lattice"] == "bcc" and r["branch"] == "open_pores" and r["s"] == "1.8050"]
assert len(open_) == 3 and all(r["trusted"] == "1" for r in open_)
rows = keep + closed + open_
rows.sort(key=lambda r: (S.BRANCH_ORDER[(r["lattice"], r["branch"])], float(r["s"])))
S.write_csv(rows, "solver/data/psi60.csv")
print(len(rows), "rows")
