#!/usr/bin/env python3
"""Count distinct contacts in a LAMMPS per-step dump (in.traj with -var every 1).

Criteria are exactly LAMMPS's:
  pair  : rsq <  (ri + rj)^2   (pair_gran_hooke_history: rsq >= radsum^2 -> no contact)
  wall  : fix wall/gran yplane/zplane lo hi picks the NEARER plane
          (del1 = y - lo, del2 = hi - y; del1 < del2 -> lo wall else hi wall)
          and touches when del^2 <= r^2 (rsq > r^2 -> no contact)
Minimum image in x (periodic). Usage: count_contacts.py DUMP
"""
import sys
from lammps_dump import read_dump

LX, LY, LZ = 0.01, 0.0072, 0.0072


def main(path):
    pp, pf, wall = set(), set(), set()
    pp_steps = pf_steps = wall_steps = 0
    nsnap = 0
    for step, box, cols, rows in read_dump(path):
        nsnap += 1
        c = {k: i for i, k in enumerate(cols)}
        n = len(rows)
        for a in range(n):
            ra = rows[a]
            ia, ta, rada = int(ra[c["id"]]), int(ra[c["type"]]), ra[c["radius"]]
            xa, ya, za = ra[c["x"]], ra[c["y"]], ra[c["z"]]
            for b in range(a + 1, n):
                rb = rows[b]
                tb = int(rb[c["type"]])
                if ta == 2 and tb == 2:
                    continue
                dx = xa - rb[c["x"]]
                dx -= LX * round(dx / LX)
                dy = ya - rb[c["y"]]
                dz = za - rb[c["z"]]
                rs = rada + rb[c["radius"]]
                if dx * dx + dy * dy + dz * dz < rs * rs:
                    key = (ia, int(rb[c["id"]]))
                    if ta == 2 or tb == 2:
                        pf.add(key)
                        pf_steps += 1
                    else:
                        pp.add(key)
                        pp_steps += 1
            for ax, hi, name in ((ya, LY, "y"), (za, LZ, "z")):
                d1, d2 = ax - 0.0, hi - ax
                side, d = (name + "lo", d1) if d1 < d2 else (name + "hi", d2)
                if d * d <= rada * rada:
                    wall.add((ia, side))
                    wall_steps += 1
    by_side = {}
    for (_, s) in wall:
        by_side[s] = by_side.get(s, 0) + 1
    print(f"snapshots read: {nsnap}")
    print(f"distinct mobile-mobile contacts : {len(pp)}  (contact-steps {pp_steps})")
    print(f"distinct mobile-frozen contacts : {len(pf)}  (contact-steps {pf_steps})")
    print(f"distinct particle-wall contacts : {len(wall)}  (contact-steps {wall_steps}) by wall {dict(sorted(by_side.items()))}")
    print(f"particles touching a wall at some step: {len({i for i, _ in wall})}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/jamflow_every.dump")
