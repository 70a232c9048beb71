#!/usr/bin/env python3
"""Independent re-implementation of the LAMMPS algorithm documented in README.md
(pair gran/hooke/history + fix wall/gran hooke/history y/z planes + fix
nve/sphere on type 1 + fix freeze on type 2), started from step 0 of
traj_final.dump and compared with its step 2000. Also counts how often the
Coulomb cap acted. Pure Python (no numpy); ~10 s.  Usage: python3 replay.py
"""
import math
import os
from lammps_dump import read_dump

HERE = os.path.dirname(os.path.abspath(__file__))
KN, KT, GN, GT, XMU = 5000.0, 1428.0, 99200.0, 49600.0, 0.4
DT, NSTEPS = 2.0e-6, 2000
LX, WLO, WHI = 0.01, 0.0, 0.0072


def main():
    snaps = {s: (c, r) for s, b, c, r in read_dump(os.path.join(HERE, "traj_final.dump"))}
    cols, rows = snaps[0]
    c = {k: i for i, k in enumerate(cols)}
    n = len(rows)
    tid = [int(r[c["id"]]) for r in rows]
    typ = [int(r[c["type"]]) for r in rows]
    rad = [r[c["radius"]] for r in rows]
    m = [r[c["mass"]] for r in rows]
    x = [[r[c["x"]], r[c["y"]], r[c["z"]]] for r in rows]
    v = [[r[c["vx"]], r[c["vy"]], r[c["vz"]]] for r in rows]
    w = [[r[c["omegax"]], r[c["omegay"]], r[c["omegaz"]]] for r in rows]
    frozen = [t == 2 for t in typ]
    shear = {}                      # (i, j) i<j -> [3], sign convention of i
    wallh = [[[0.0] * 3 for _ in range(n)] for _ in range(2)]  # per wall fix, per atom
    stats = {"pp_cap": 0, "wall_cap": 0, "pp_contact_steps": 0, "wall_contact_steps": 0}

    def forces(update):
        f = [[0.0] * 3 for _ in range(n)]
        t = [[0.0] * 3 for _ in range(n)]
        live = set()
        for i in range(n):
            xi = x[i]
            for j in range(i + 1, n):
                if frozen[i] and frozen[j]:
                    continue
                dx = xi[0] - x[j][0]
                dx -= LX * round(dx / LX)           # LAMMPS uses a ghost image; same to ~1 ulp
                dy = xi[1] - x[j][1]
                dz = xi[2] - x[j][2]
                rsq = dx * dx + dy * dy + dz * dz
                radsum = rad[i] + rad[j]
                if rsq >= radsum * radsum:
                    continue
                live.add((i, j))
                stats["pp_contact_steps"] += update
                r = math.sqrt(rsq); rinv = 1.0 / r; rsqinv = 1.0 / rsq
                vr = [v[i][k] - v[j][k] for k in range(3)]
                vnnr = vr[0] * dx + vr[1] * dy + vr[2] * dz
                vt = [vr[0] - dx * vnnr * rsqinv, vr[1] - dy * vnnr * rsqinv, vr[2] - dz * vnnr * rsqinv]
                wr = [(rad[i] * w[i][k] + rad[j] * w[j][k]) * rinv for k in range(3)]
                meff = m[i] * m[j] / (m[i] + m[j])
                if frozen[i]: meff = m[j]
                if frozen[j]: meff = m[i]
                damp = meff * GN * vnnr * rsqinv
                ccel = KN * (radsum - r) * rinv - damp
                vtr = [vt[0] - (dz * wr[1] - dy * wr[2]),
                       vt[1] - (dx * wr[2] - dz * wr[0]),
                       vt[2] - (dy * wr[0] - dx * wr[1])]
                s = shear.setdefault((i, j), [0.0, 0.0, 0.0])
                fs_, capped = tangential(s, vtr, dx, dy, dz, rsqinv, meff, ccel, r, update)
                stats["pp_cap"] += capped and update
                fx, fy, fz = dx * ccel + fs_[0], dy * ccel + fs_[1], dz * ccel + fs_[2]
                tor = [rinv * (dy * fs_[2] - dz * fs_[1]), rinv * (dz * fs_[0] - dx * fs_[2]),
                       rinv * (dx * fs_[1] - dy * fs_[0])]
                for k, fk in enumerate((fx, fy, fz)):
                    f[i][k] += fk; f[j][k] -= fk
                    t[i][k] -= rad[i] * tor[k]; t[j][k] -= rad[j] * tor[k]
        for key in list(shear):
            if key not in live:
                del shear[key]
        for fix, ax in enumerate((1, 2)):          # fix wy then fix wz (input order)
            for i in range(n):
                d1, d2 = x[i][ax] - WLO, WHI - x[i][ax]
                dd = [0.0, 0.0, 0.0]
                dd[ax] = d1 if d1 < d2 else -d2
                rsq = dd[ax] * dd[ax]
                h = wallh[fix][i]
                if rsq > rad[i] * rad[i]:
                    h[0] = h[1] = h[2] = 0.0
                    continue
                stats["wall_contact_steps"] += update
                dx, dy, dz = dd
                r = math.sqrt(rsq); rinv = 1.0 / r; rsqinv = 1.0 / rsq
                vr = v[i]
                vnnr = vr[0] * dx + vr[1] * dy + vr[2] * dz
                vt = [vr[0] - dx * vnnr * rsqinv, vr[1] - dy * vnnr * rsqinv, vr[2] - dz * vnnr * rsqinv]
                wr = [rad[i] * w[i][k] * rinv for k in range(3)]
                meff = m[i]
                ccel = KN * (rad[i] - r) * rinv - meff * GN * vnnr * rsqinv
                vtr = [vt[0] - (dz * wr[1] - dy * wr[2]),
                       vt[1] - (dx * wr[2] - dz * wr[0]),
                       vt[2] - (dy * wr[0] - dx * wr[1])]
                fs_, capped = tangential(h, vtr, dx, dy, dz, rsqinv, meff, ccel, r, update)
                stats["wall_cap"] += capped and update
                for k, fk in enumerate((dx * ccel + fs_[0], dy * ccel + fs_[1], dz * ccel + fs_[2])):
                    f[i][k] += fk
                tor = [rinv * (dy * fs_[2] - dz * fs_[1]), rinv * (dz * fs_[0] - dx * fs_[2]),
                       rinv * (dx * fs_[1] - dy * fs_[0])]
                for k in range(3):
                    t[i][k] -= rad[i] * tor[k]
        for i in range(n):                          # fix freeze (defined last)
            if frozen[i]:
                f[i] = [0.0] * 3; t[i] = [0.0] * 3
        return f, t

    def tangential(s, vtr, dx, dy, dz, rsqinv, meff, ccel, r, update):
        if update:
            for k in range(3):
                s[k] += vtr[k] * DT
        shrmag = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        rsht = (s[0] * dx + s[1] * dy + s[2] * dz) * rsqinv
        if update:
            s[0] -= rsht * dx; s[1] -= rsht * dy; s[2] -= rsht * dz
        fs_ = [-(KT * s[k] + meff * GT * vtr[k]) for k in range(3)]
        fs = math.sqrt(fs_[0] ** 2 + fs_[1] ** 2 + fs_[2] ** 2)
        fn = XMU * abs(ccel * r)
        capped = False
        if fs > fn:
            capped = True
            if shrmag != 0.0:
                for k in range(3):                   # NOT guarded by update (setup too)
                    s[k] = (fn / fs) * (s[k] + meff * GT * vtr[k] / KT) - meff * GT * vtr[k] / KT
                    fs_[k] *= fn / fs
            else:
                fs_ = [0.0, 0.0, 0.0]
        return fs_, capped

    dtf = 0.5 * DT
    dtfrot = dtf / 0.4
    f, t = forces(0)                                # Verlet::setup, setupflag = 1
    for step in range(1, NSTEPS + 1):
        for i in range(n):
            if frozen[i]:
                continue
            dtfm = dtf / m[i]
            dtir = dtfrot / (rad[i] * rad[i] * m[i])
            for k in range(3):
                v[i][k] += dtfm * f[i][k]
                x[i][k] += DT * v[i][k]
                w[i][k] += dtir * t[i][k]
        f, t = forces(1)
        for i in range(n):
            if frozen[i]:
                continue
            dtfm = dtf / m[i]
            dtir = dtfrot / (rad[i] * rad[i] * m[i])
            for k in range(3):
                v[i][k] += dtfm * f[i][k]
                w[i][k] += dtir * t[i][k]

    cols, rows = snaps[NSTEPS]
    c = {k: i for i, k in enumerate(cols)}
    ref = {int(r[c["id"]]): r for r in rows}
    dmax = {"x": 0.0, "v": 0.0, "omega": 0.0, "f": 0.0}
    for i in range(n):
        r = ref[tid[i]]
        for k, name in enumerate("xyz"):
            dxk = x[i][k] - r[c[name]]
            if k == 0:
                dxk -= LX * round(dxk / LX)
            dmax["x"] = max(dmax["x"], abs(dxk))
            dmax["v"] = max(dmax["v"], abs(v[i][k] - r[c["v" + name]]))
            dmax["omega"] = max(dmax["omega"], abs(w[i][k] - r[c["omega" + name]]))
            dmax["f"] = max(dmax["f"], abs(f[i][k] - r[c["f" + name]]))
    print("step 2000 max |replay - LAMMPS|: x %.3e m (= %.3e d), v %.3e m/s, omega %.3e rad/s, f %.3e N"
          % (dmax["x"], dmax["x"] / 1e-3, dmax["v"], dmax["omega"], dmax["f"]))
    print("contact-steps: pp(+frozen) %d, wall %d; Coulomb cap acted: pp %d, wall %d contact-steps"
          % (stats["pp_contact_steps"], stats["wall_contact_steps"], stats["pp_cap"], stats["wall_cap"]))


if __name__ == "__main__":
    main()
