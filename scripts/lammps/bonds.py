#!/usr/bin/env python3
"""Bonds made and lost between saved frames (docs/lammps.md): a bond is a pair of primaries
whose centres are at most 1.05 d apart (periodic in x and z); for each run the mean number
of bonds, and of bonds formed and broken from one frame to the next (2.5 strains), over a
range of strains. Either code's frames (LAMMPS clusters_run.*.dump, floc snapshots).

    python3 scripts/lammps/bonds.py 10 100 runs/lammps/re15-ad6e-3/lammps-base-s4821 runs/lammps/re15-ad6e-3/floc-ref-s1001 ...
"""
import glob
import sys
from pathlib import Path

D, L, CUT = 6e-6, 7.5e-5, 1.05 * 6e-6


def frame(path):
    lines = Path(path).read_text().split("\n")
    step = int(lines[lines.index("ITEM: TIMESTEP") + 1])
    time = float(lines[lines.index("ITEM: TIME") + 1]) if "ITEM: TIME" in lines else None
    at = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[at].split()[2:]
    it = cols.index("type") if "type" in cols else None
    ii, ix, iy, iz = (cols.index(c) for c in ("id", "x", "y", "z"))
    pos = {}
    for l in lines[at + 1:]:
        f = l.split()
        if f and (it is None or f[it] == "3"):
            pos[int(f[ii])] = (float(f[ix]), float(f[iy]), float(f[iz]))
    strain = time * 375 if time is not None else step * 2.85e-6 * 375
    return strain, pos


def bonds(pos):
    ids = sorted(pos)
    out = set()
    for a in range(len(ids)):
        xa, ya, za = pos[ids[a]]
        for b in range(a + 1, len(ids)):
            xb, yb, zb = pos[ids[b]]
            dy = ya - yb
            if abs(dy) > CUT:
                continue
            dx = (xa - xb + L / 2) % L - L / 2
            dz = (za - zb + L / 2) % L - L / 2
            if dx * dx + dy * dy + dz * dz <= CUT * CUT:
                out.add((ids[a], ids[b]))
    return out


def main():
    s0, s1 = float(sys.argv[1]), float(sys.argv[2])
    print("run | bonds (mean) | formed per frame | broken per frame | broken / formed")
    for d in sys.argv[3:]:
        files = glob.glob(f"{d}/clusters_run.*.dump") or glob.glob(f"{d}/snapshots/dump.*.lammpstrj")
        frames = sorted(frame(p) for p in files)
        frames = [f for f in frames if s0 <= f[0] <= s1]
        sets = [bonds(p) for _, p in frames]
        made = [len(b - a) for a, b in zip(sets, sets[1:])]
        lost = [len(a - b) for a, b in zip(sets, sets[1:])]
        n = len(made)
        print(f"{Path(d).name} | {sum(map(len, sets)) / len(sets):.1f} | {sum(made) / n:.2f} | {sum(lost) / n:.2f} | "
              f"{sum(lost) / max(1, sum(made)):.2f}")


if __name__ == "__main__":
    main()
