#!/usr/bin/env python3
"""Probe of the primaries' surroundings in saved frames of either code (docs/lammps.md):
for each frame, the primaries' SPH density less ρ0 (LAMMPS: c_rho, their own continuity
density; floc's dumps carry none) and the distance from each interior primary (0.1 H < y <
0.9 H) to its nearest fluid particle. Frames: LAMMPS probe.*.dump (in.probe) with types
1 fluid, 4 primary; floc's snapshots/dump.*.lammpstrj with types 1 fluid, 3 primary.

    python3 scripts/lammps/probe.py lammps 'runs/lammps/probe/base/probe.*.dump'
    python3 scripts/lammps/probe.py floc 'runs/lammps/re15-ad6e-3/floc-ref-s1001/snapshots/dump.*.lammpstrj'
"""
import glob
import math
import statistics
import sys

H, L = 2e-4, 7.5e-5
STRAIN_PER_STEP = {"lammps": 375 * 2.85e-6}


def frame(path):
    lines = open(path).read().split("\n")
    step = int(lines[lines.index("ITEM: TIMESTEP") + 1])
    time = float(lines[lines.index("ITEM: TIME") + 1]) if "ITEM: TIME" in lines else None
    at = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[at].split()[2:]
    rows = [l.split() for l in lines[at + 1:] if l.strip()]
    return step, time, cols, rows


def main():
    code, pattern = sys.argv[1], sys.argv[2]
    solid, fluid = ("4", "1") if code == "lammps" else ("3", "1")
    print("strain  n_interior  nearest-fluid distance (µm): min / median / mean   primaries' ρ−ρ0 (kg/m³): min / mean / max")
    for path in sorted(glob.glob(pattern), key=lambda p: frame(p)[0]):
        step, time, cols, rows = frame(path)
        strain = time * 375 if time is not None else step * STRAIN_PER_STEP["lammps"]
        it, ix, iy, iz = (cols.index(c) for c in ("type", "x", "y", "z"))
        fl = [tuple(float(r[i]) for i in (ix, iy, iz)) for r in rows if r[it] == fluid]
        so = [r for r in rows if r[it] == solid]
        dists = []
        for r in so:
            x, y, z = (float(r[i]) for i in (ix, iy, iz))
            if not 0.1 * H < y < 0.9 * H:
                continue
            best = 1.0
            for fx, fy, fz in fl:
                dx = (x - fx + L / 2) % L - L / 2
                dz = (z - fz + L / 2) % L - L / 2
                best = min(best, math.sqrt(dx * dx + (y - fy) ** 2 + dz * dz))
            dists.append(best * 1e6)
        rho = ""
        if "c_rho" in cols:
            d = [float(r[cols.index("c_rho")]) - 1000.0 for r in so]
            rho = f"{min(d):8.2f} / {statistics.mean(d):7.2f} / {max(d):7.2f}"
        print(f"{strain:6.1f}  {len(dists):4d}  {min(dists):5.2f} / {statistics.median(dists):5.2f} / {statistics.mean(dists):5.2f}   {rho}")


if __name__ == "__main__":
    main()
