#!/usr/bin/env python3
"""Recounts a packing's statistics from the written file alone (.sinp, docs/formats.md), in
plain Python, independently of the C++ code: density, mean Z and its histogram by the eta
criterion, largest overlap / smaller radius, mean and SD of ln r; checks them against the
acceptance targets recorded in the file (density +- 0.002, Z0 +- 0.05, overlap < 0.5 %).

    python3 tools/packing-recount.py P.sinp [Q.sinp ...]

Prints one line per file and exits 1 when any file misses a target."""
import hashlib
import math
import struct
import sys


def read_sinp(path):
    b = open(path, "rb").read()
    if b[:8] != b"SINTERPK":
        sys.exit(f"{path}: not a .sinp file")
    if hashlib.sha256(b[:-32]).digest() != b[-32:]:
        sys.exit(f"{path}: SHA-256 trailer does not match")
    o = 16
    n, box = struct.unpack_from("<Qd", b, o)
    o += 16
    xyz = struct.unpack_from(f"<{3 * n}d", b, o)
    o += 24 * n
    r = struct.unpack_from(f"<{n}d", b, o)
    o += 8 * n

    def string():
        nonlocal o
        (k,) = struct.unpack_from("<I", b, o)
        o += 4
        s = b[o:o + k].decode()
        o += k
        return s

    (ns,) = struct.unpack_from("<Q", b, o)
    o += 8
    for _ in range(ns):
        string()
    (nm,) = struct.unpack_from("<Q", b, o)
    o += 8
    meta = {}
    for _ in range(nm):
        k = string()
        meta[k] = string()
    return box, [xyz[3 * i:3 * i + 3] for i in range(n)], r, meta


def coordination(box, x, r, eta):
    """Per-particle Z by the eta criterion (minimum image) and the largest overlap / smaller radius."""
    n = len(r)
    cut = eta * 2 * max(r)
    nc = max(1, int(box // cut))
    h = box / nc
    cells = {}
    for i, p in enumerate(x):
        cells.setdefault(tuple(min(nc - 1, int(c // h)) for c in p), []).append(i)
    z = [0] * n
    maxov = 0.0
    for (cx, cy, cz), members in cells.items():
        near = set()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    near.add(((cx + dx) % nc, (cy + dy) % nc, (cz + dz) % nc))
        others = [j for c in near for j in cells.get(c, ())]
        for i in members:
            xi, yi, zi = x[i]
            for j in others:
                if j <= i:
                    continue
                d = [x[j][0] - xi, x[j][1] - yi, x[j][2] - zi]
                d = [c - box * round(c / box) for c in d]
                dist = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
                rs = r[i] + r[j]
                if dist < eta * rs:
                    z[i] += 1
                    z[j] += 1
                if dist < rs:
                    maxov = max(maxov, (rs - dist) / min(r[i], r[j]))
    return z, maxov


def recount(box, x, r, eta):
    z, maxov = coordination(box, x, r, eta)
    n = len(r)
    hist = [0] * (max(z) + 1)
    for v in z:
        hist[v] += 1
    return sum(z) / n, hist, maxov


def main():
    bad = False
    for path in sys.argv[1:]:
        box, x, r, meta = read_sinp(path)
        eta = float(meta.get("param.contact_eta", "1.008"))
        rho = sum(4 / 3 * math.pi * ri ** 3 for ri in r) / box ** 3
        mean_z, hist, maxov = recount(box, x, r, eta)
        ln = [math.log(ri) for ri in r]
        m = sum(ln) / len(ln)
        sd = math.sqrt(max(0.0, sum(v * v for v in ln) / len(ln) - m * m))
        ok = True
        if "param.density" in meta:
            ok &= abs(rho - float(meta["param.density"])) <= 0.002
        if "param.target_z" in meta:
            ok &= abs(mean_z - float(meta["param.target_z"])) <= 0.05
        ok &= maxov < 0.005
        bad |= not ok
        print(f"{path}: N {len(r)} density {rho:.5f} mean Z {mean_z:.4f} (target "
              f"{meta.get('param.target_z', '?')}) largest overlap {100 * maxov:.3f} % "
              f"mean ln r {m:.5f} SD ln r {sd:.5f} Z histogram {','.join(map(str, hist))} "
              f"{'OK' if ok else 'MISSES A TARGET'}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
