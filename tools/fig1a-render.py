#!/usr/bin/env python3
"""The seed paper's Figure 1a: a green packing rendered with every particle coloured by its initial
coordination number, and the same particles in a later state (e.g. at density 0.80) beside it.

    python3 tools/fig1a-render.py GREEN.sinp LATER.sinp --out results/paper/fig1a_setup2_z0.png
                                  [--slab 0.08] [--pixels 900] [--title-later TEXT]

GREEN is the packing (docs/formats.md, .sinp), LATER the same particles later in the run, e.g.
written by `sinter simulate ... --final-configuration LATER.sinp` with a stop density of 0.80. The
picture shows a slab (a slice of the box: the particles whose green centre lies within SLAB x L / 2
of the box's mid-plane z = L/2), seen from +z (x to the right, y up), orthographic, with the same
particles in both panels and both drawn at the scale of the green box, so the shrinkage is visible. Colours: the particle's Z
in the green packing (eta criterion of the file's metadata, minimum image; recounted here by
tools/packing-recount.py). Rendering by POV-Ray (Debian package `povray`), one work thread at
nice 19; the two renders and the key are put together by gnuplot (pngcairo).
"""
import argparse
import importlib.util
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("packing_recount", os.path.join(HERE, "packing-recount.py"))
recount = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(recount)

# Initial Z -> colour: Z = 0 ... 9, and 10 or more (a qualitative ramp from blue to red).
Z_COLORS = ["#303030", "#5e3c99", "#3b4cc0", "#4f8fd6", "#55b5a6", "#7fc97f", "#c2d665",
            "#f1c75b", "#f08a4b", "#d7301f", "#8f0d2a"]


def die(msg):
    print(f"fig1a-render: error: {msg}", file=sys.stderr)
    sys.exit(2)


def rgb(hex_color):
    return tuple(int(hex_color[k:k + 2], 16) / 255 for k in (1, 3, 5))


def color_of(z):
    return Z_COLORS[min(z, len(Z_COLORS) - 1)]


def density(box, r):
    return sum(4 / 3 * math.pi * ri ** 3 for ri in r) / box ** 3


def scene(box_view, box, x, r, members, z0):
    """A POV-Ray scene of the member spheres of a box of edge `box`, centred, in a frame of edge
    `box_view` (the green box: both panels at one scale), in µm."""
    um = 1e6
    s, c = box_view * um, box * um / 2
    # POV-Ray is left-handed: seen from +z, "right" must point to -x for x to grow to the right.
    lines = ["#version 3.7;", "global_settings { assumed_gamma 1.0 }",
             "background { color rgb <1, 1, 1> }",
             f"camera {{ orthographic location <{c}, {c}, {3 * s}> look_at <{c}, {c}, 0> "
             f"right <{-s}, 0, 0> up <0, {s}, 0> sky <0, 1, 0> }}",
             f"light_source {{ <{c - s}, {c + s}, {6 * s}> color rgb <1, 1, 1> parallel point_at <{c}, {c}, 0> }}",
             "#declare F = finish { ambient 0.25 diffuse 0.75 specular 0.15 roughness 0.05 };"]
    for i in members:
        cx, cy, cz = (c % box for c in x[i])
        cr, cg, cb = rgb(color_of(z0[i]))
        lines.append(f"sphere {{ <{cx * um:.5f}, {cy * um:.5f}, {cz * um:.5f}>, {r[i] * um:.5f} "
                     f"pigment {{ color srgb <{cr:.3f}, {cg:.3f}, {cb:.3f}> }} finish {{ F }} }}")
    return "\n".join(lines) + "\n"


def render(pov_text, png, pixels, tmpdir):
    pov = os.path.join(tmpdir, os.path.basename(png) + ".pov")
    with open(pov, "w") as f:
        f.write(pov_text)
    cmd = ["nice", "-n", "19", "povray", f"+I{pov}", f"+O{png}", f"+W{pixels}", f"+H{pixels}",
           "+A0.1", "+WT1", "-D", "+FN", "-V", "-GA"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0 or not os.path.isfile(png):
        die(f"povray failed ({' '.join(cmd)}):\n{p.stderr[-2000:]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("green")
    ap.add_argument("later")
    ap.add_argument("--out", required=True)
    ap.add_argument("--slab", type=float, default=0.08, help="slab thickness as a fraction of the green box")
    ap.add_argument("--pixels", type=int, default=900)
    ap.add_argument("--title-green", default="green packing")
    ap.add_argument("--title-later", default="later state")
    a = ap.parse_args()
    if not 0 < a.slab <= 1:
        die(f"--slab {a.slab}: a fraction of the box in (0, 1]")
    for path in (a.green, a.later):
        if not os.path.isfile(path):
            die(f"{path}: no such file")
    box0, x0, r0, meta = recount.read_sinp(a.green)
    box1, x1, r1, _ = recount.read_sinp(a.later)
    if list(r0) != list(r1):
        die(f"{a.later}: not the particles of {a.green} in the same order (radii differ)")
    eta = float(meta.get("param.contact_eta", "1.008"))
    z0, _ = recount.coordination(box0, x0, r0, eta)
    lo, hi = box0 * (0.5 - a.slab / 2), box0 * (0.5 + a.slab / 2)
    members = [i for i, p in enumerate(x0) if lo <= p[2] % box0 < hi]
    if not members:
        die(f"--slab {a.slab}: no particle centre in the slab")
    rho0, rho1 = density(box0, r0), density(box1, r1)
    mean_z0 = sum(z0) / len(z0)
    with tempfile.TemporaryDirectory() as tmp:
        png0, png1 = os.path.join(tmp, "green.png"), os.path.join(tmp, "later.png")
        render(scene(box0, box0, x0, r0, members, z0), png0, a.pixels, tmp)
        render(scene(box0, box1, x1, r1, members, z0), png1, a.pixels, tmp)
        hist = [0] * len(Z_COLORS)
        for v in z0:
            hist[min(v, len(Z_COLORS) - 1)] += 1
        key = []
        for k, c in enumerate(Z_COLORS):
            x = 0.14 + 0.072 * k
            label = f"{k}" if k < len(Z_COLORS) - 1 else f"≥{k}"
            key.append(f'set object {k + 1} rectangle from screen {x}, 0.055 to screen {x + 0.03}, 0.1 '
                       f'fillcolor rgb "{c}" fillstyle solid 1.0 border lc rgb "black"')
            key.append(f'set label {k + 1} "{label}\\n{100 * hist[k] / len(z0):.1f} %" at screen {x + 0.015}, 0.035 '
                       'center font ",10"')
        script = [
            "set terminal pngcairo size 1600,900 font 'DejaVu Sans,12'",
            f"set output '{a.out}'",
            *key,
            'set label 20 "initial Z of the particle\\n(share of all particles)" at screen 0.01, 0.08 left font ",10"',
            "set multiplot layout 1,2 margins 0.01, 0.99, 0.17, 0.93 spacing 0.02 "
            f"title \"{len(r0)} particles; a slab of {len(members)} (green centres in a layer {a.slab:.2f} L thick at mid-height, seen along z), "
            f"coloured by the initial coordination number\"",
            "unset xtics; unset ytics; unset border; unset key; set size ratio -1",
            f"set title \"{a.title_green}: density {rho0:.3f}, mean Z {mean_z0:.2f}, box {box0 * 1e6:.2f} µm\"",
            f"plot '{png0}' binary filetype=png with rgbimage",
            f"set title \"{a.title_later}: density {rho1:.3f}, box {box1 * 1e6:.2f} µm, same particles and scale\"",
            f"plot '{png1}' binary filetype=png with rgbimage",
            "unset multiplot",
        ]
        out_dir = os.path.dirname(os.path.abspath(a.out))
        os.makedirs(out_dir, exist_ok=True)
        p = subprocess.run(["gnuplot"], input="\n".join(script) + "\n", text=True, capture_output=True)
        if p.returncode != 0:
            die(f"gnuplot failed for {a.out}:\n{p.stderr}")
    print(f"wrote {a.out}: {len(members)} of {len(r0)} particles; densities {rho0:.4f} and {rho1:.4f}; "
          f"mean initial Z {mean_z0:.3f}")


if __name__ == "__main__":
    main()
