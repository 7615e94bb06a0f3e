"""The drag's bias, paired (results/drag/seeds.sh): per setting, Z(rho) - Z_base(rho) at fixed
densities and the relative change of the time to density 0.80, each the mean +- standard error
over the seeds (the same packing in both runs), and the summed cost counters.
    python3 results/drag/paired.py DIR KINDS BASE   (KINDS: ln,mono; BASE: the baseline label)"""
import csv, glob, os, re, statistics as st, sys
def rd(f):
    r = list(csv.DictReader(open(f)))
    return [float(x['t_s']) for x in r], [float(x['density']) for x in r], [float(x['mean_z']) for x in r]
def at(xs, ys, x):
    for k in range(1, len(xs)):
        if xs[k-1] <= x <= xs[k]:
            return ys[k-1] + (ys[k]-ys[k-1])*(x-xs[k-1])/(xs[k]-xs[k-1])
def time_to(t, d, lv):
    return at(d, t, lv)
def counters(log):
    m = re.search(r'(\d+) steps;.*?(\d+) solves, (\d+) CG iterations, (\d+) rejected', open(log).read())
    return tuple(map(int, m.groups())) if m else None
os.chdir(sys.argv[1])
kinds = sys.argv[2].split(',')
base = sys.argv[3]
refs = ("ref", "ref7")  # seeds-refs.sh: version 6's and version 7's drag
labels = sorted({f.split("__")[0] for f in glob.glob("*__*.csv")} - set(refs), key=lambda l: (l != base, l))
rhos = [0.57, 0.58, 0.6, 0.65, 0.7, 0.8, 0.85]
for kind in kinds:
    seeds = sorted({re.search(kind + r'_(\d+)', f).group(1) for f in glob.glob(f'{base}__{kind}_*.csv')})
    print(f'## {kind}: {len(seeds)} seeds; Z(rho) - Z_{base}(rho) at rho = {rhos}; t_0.80 rel; cost')
    for lab in labels:
        dz = {r: [] for r in rhos}; dt80 = []; cost = []
        for s in seeds:
            t0, d0, z0 = rd(f'{base}__{kind}_{s}.csv'); t1, d1, z1 = rd(f'{lab}__{kind}_{s}.csv')
            for r in rhos:
                a, b = at(d1, z1, r), at(d0, z0, r)
                if a is not None and b is not None: dz[r].append(a - b)
            dt80.append(time_to(t1, d1, 0.8) / time_to(t0, d0, 0.8) - 1)
            cost.append(counters(f'{lab}__{kind}_{s}.log'))
        fmt = lambda v: f'{st.mean(v):+.4f}±{st.stdev(v)/len(v)**0.5:.4f}'
        c = [sum(x[k] for x in cost) for k in range(4)]
        print(f'{lab:17s} ' + ' '.join(fmt(dz[r]) for r in rhos) + f' | t80 {fmt(dt80)} | steps {c[0]} solves {c[1]} CG {c[2]} ({c[2]/c[1]:.1f}/solve) rejected {c[3]}')

# Against the references of seeds-refs.sh, where they exist: each setting's accuracy per packing
# (max |drho(t)|, the largest relative error of t_0.75/0.80/0.85, max |dZ(rho)|), as the median
# and the largest over the seeds.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'tools'))
from studydb import curve_errors  # noqa: E402
for kind, ref in [(k, r) for k in kinds for r in refs]:
    seeds = sorted({re.search(kind + r'_(\d+)', f).group(1) for f in glob.glob(f'{ref}__{kind}_*.csv')})
    if not seeds:
        continue
    print(f'## {kind} against {ref} ({len(seeds)} seeds): median / largest over the seeds')
    for lab in labels:
        rows = []
        for s in seeds:
            tr, dr, zr = rd(f'{ref}__{kind}_{s}.csv'); t, d, z = rd(f'{lab}__{kind}_{s}.csv')
            drho, dz = curve_errors(t, d, z, tr, dr, zr)
            dt = max(abs(time_to(t, d, lv) / time_to(tr, dr, lv) - 1) for lv in (0.75, 0.80, 0.85))
            rows.append((drho, dt, dz))
        cols = list(zip(*rows))
        print(f'{lab:17s} ' + ' | '.join(f'{st.median(c):.1e} / {max(c):.1e}' if k < 2 else f'{st.median(c):.3f} / {max(c):.3f}'
                                         for k, c in enumerate(cols)) + '   (drho | t rel | dZ)')
