#!/usr/bin/env python3
"""Deterministic initial state for the LAMMPS gran/hooke/history reference run.

Writes traj_initial.data (atom_style sphere; Atoms columns: id type diameter
density x y z; Velocities: id vx vy vz wx wy wz) next to this script.

Box: x in [0, 0.01) periodic, y and z in [0, 0.0072] bounded by walls
(fix wall/gran yplane/zplane 0 0.0072 in in.traj).

  * type 1: mobile spheres, diameter uniform in [0.8, 1.2] mm, density 2650,
    placed by random sequential addition (non-overlapping, >= GAP apart and
    >= GAP from the walls) inside a dense slab |x - 0| < SLAB/2 that wraps
    across the periodic x boundary, so there are periodic-image contacts;
    velocity: random direction, speed uniform in [0.2, 0.5] m/s, plus a
    converging vx -= CONV * xw/(SLAB/2) (xw = x wrapped to [-LX/2, LX/2)) so
    the slab compacts and many distinct contacts form (optional +-SHEAR in x);
    angular velocity: random direction, magnitude uniform in [50, 150] rad/s.
  * type 2: 4 frozen spheres (fix freeze in in.traj), d = 1 mm, zero
    velocity, placed inside the slab so mobile spheres hit them.

Pure Python, seeded: re-running reproduces the file byte for byte.
Defaults (the committed file): SLAB 5.0e-3, N 116, CONV 0.8, SHEAR 0, seed
20240917; JF_SLAB / JF_N / JF_CONV / JF_SHEAR env vars override (for tuning).
Usage: python3 make_initial.py  [--seed S]
"""
import argparse
import math
import os
import random

LX, LY, LZ = 0.01, 0.0072, 0.0072
RHO = 2650.0
DMIN, DMAX = 0.8e-3, 1.2e-3
SLAB = float(os.environ.get("JF_SLAB", "5.0e-3"))  # slab width in x, centred on x = 0 (wraps)
GAP = 1.0e-6           # minimum initial surface gap (particle-particle and wall)
N_MOBILE = int(os.environ.get("JF_N", "116"))
SHEAR = float(os.environ.get("JF_SHEAR", "0.0"))  # +-SHEAR m/s in x for y above/below centre
CONV = float(os.environ.get("JF_CONV", "0.8"))    # converging vx = -CONV * x/(SLAB/2)
FROZEN = [             # (x, y, z), d = 1 mm; > 2 mm apart from each other
    (0.0000, 0.0036, 0.0036),   # exactly on the periodic boundary x = 0
    (0.0012, 0.0017, 0.0055),
    (0.0088, 0.0055, 0.0017),
    (0.0012, 0.0055, 0.0020),
]
D_FROZEN = 1.0e-3


def pdx(a, b):
    d = a - b
    return d - LX * round(d / LX)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=20240917)
    args = ap.parse_args()
    rng = random.Random(args.seed)

    parts = []  # (type, d, x, y, z)
    for (x, y, z) in FROZEN:
        parts.append((2, D_FROZEN, x, y, z))

    tries = 0
    while sum(1 for p in parts if p[0] == 1) < N_MOBILE:
        tries += 1
        if tries > 5_000_000:
            raise SystemExit("RSA failed")
        d = DMIN + (DMAX - DMIN) * rng.random()
        r = 0.5 * d
        x = (rng.random() - 0.5) * SLAB
        x %= LX
        y = r + GAP + rng.random() * (LY - 2 * (r + GAP))
        z = r + GAP + rng.random() * (LZ - 2 * (r + GAP))
        ok = True
        for (_, dj, xj, yj, zj) in parts:
            dd = 0.5 * (d + dj) + GAP
            if pdx(x, xj) ** 2 + (y - yj) ** 2 + (z - zj) ** 2 < dd * dd:
                ok = False
                break
        if ok:
            parts.append((1, d, x, y, z))

    vel = []
    for (t, d, x, y, z) in parts:
        if t == 2:
            vel.append((0.0,) * 6)
            continue
        # random unit vectors (Marsaglia) for v and omega directions
        def unit():
            while True:
                a, b = 2 * rng.random() - 1, 2 * rng.random() - 1
                s = a * a + b * b
                if s < 1:
                    f = 2 * math.sqrt(1 - s)
                    return (a * f, b * f, 1 - 2 * s)
        sp = 0.2 + 0.3 * rng.random()
        vs = SHEAR if y > 0.5 * LY else -SHEAR
        xw = x - LX if x > 0.5 * LX else x
        vs -= CONV * xw / (0.5 * SLAB)
        wm = 50.0 + 100.0 * rng.random()
        u, w = unit(), unit()
        vel.append((vs + sp * u[0], sp * u[1], sp * u[2], wm * w[0], wm * w[1], wm * w[2]))

    n = len(parts)
    vol = sum(math.pi / 6 * p[1] ** 3 for p in parts)
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "traj_initial.data")
    with open(out, "w") as fh:
        fh.write(f"jamflow LAMMPS reference: {N_MOBILE} mobile (type 1) + {len(FROZEN)} frozen (type 2) "
                 f"spheres, seed={args.seed}, slab phi={vol / (SLAB * LY * LZ):.3f}, RSA tries={tries}\n\n")
        fh.write(f"{n} atoms\n2 atom types\n\n")
        fh.write(f"0.0 {LX!r} xlo xhi\n0.0 {LY!r} ylo yhi\n0.0 {LZ!r} zlo zhi\n\n")
        fh.write("Atoms # sphere\n\n")
        for i, (t, d, x, y, z) in enumerate(parts, 1):
            fh.write(f"{i} {t} {d:.17g} {RHO:.17g} {x:.17g} {y:.17g} {z:.17g}\n")
        fh.write("\nVelocities\n\n")
        for i, v in enumerate(vel, 1):
            fh.write(f"{i} " + " ".join(f"{c:.17g}" for c in v) + "\n")
    print(f"wrote {out}: {n} atoms, tries={tries}, slab phi={vol / (SLAB * LY * LZ):.3f}")


if __name__ == "__main__":
    main()
