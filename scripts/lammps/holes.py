#!/usr/bin/env python3
"""Do the primaries sit in holes of the liquid? (docs/lammps.md) For each saved frame with
every particle in it (floc's snapshots; LAMMPS's probe.*.dump of in.probe), the fluid-and-wall
kernel sum Σ(x) = Σ_j m_j W(|x − x_j|) (Lucy, h = 26 µm) at the interior primaries
(0.2 H < y < 0.8 H) against its mean at 2 000 random interior points, in per cent; and the
same for the primaries with a neighbour within 1.05 d (in an aggregate) and for the lone ones.
Needs numpy (the venv's Python).

    scripts/lammps/.lmp/bin/python scripts/lammps/holes.py 5 100 runs/lammps/re15-ad6e-3/floc-ref-s1001/snapshots ...
"""
import glob
import sys
from pathlib import Path

import numpy as np

H, L, h = 2e-4, 7.5e-5, 2.6e-5
M = 1000 * (7.5e-5 / 7) ** 2 * (2e-4 / 18)


def frame(path):
    lines = Path(path).read_text().split("\n")
    step = int(lines[lines.index("ITEM: TIMESTEP") + 1])
    time = float(lines[lines.index("ITEM: TIME") + 1]) if "ITEM: TIME" in lines else None
    at = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[at].split()[2:]
    a = np.array([l.split() for l in lines[at + 1:] if l.strip()], dtype=float)
    t = a[:, cols.index("type")].astype(int)
    x = a[:, [cols.index("x"), cols.index("y"), cols.index("z")]]
    solid = 4 if time is None else 3
    strain = time * 375 if time is not None else step * 2.85e-6 * 375
    return strain, x[t != solid], x[t == solid]


def kernel_sum(points, sph):
    d = points[:, None, :] - sph[None, :, :]
    d[..., 0] -= L * np.round(d[..., 0] / L)
    d[..., 2] -= L * np.round(d[..., 2] / L)
    q = np.sqrt((d**2).sum(-1)) / h
    w = np.where(q < 1, (1 + 3 * q) * (1 - q) ** 3, 0.0) * 105 / (16 * np.pi * h**3)
    return M * w.sum(1)


def main():
    s0, s1 = float(sys.argv[1]), float(sys.argv[2])
    rng = np.random.default_rng(1)
    print("frames | Σ at primaries vs random points | in aggregates | lone")
    for d in sys.argv[3:]:
        files = glob.glob(f"{d}/probe.*.dump") or glob.glob(f"{d}/dump.*.lammpstrj")
        alls, aggs, lones = [], [], []
        for p in files:
            strain, sph, sol = frame(p)
            if not s0 <= strain <= s1:
                continue
            inner = sol[(sol[:, 1] > 0.2 * H) & (sol[:, 1] < 0.8 * H)]
            rand = np.column_stack([rng.uniform(0, L, 2000), rng.uniform(0.2 * H, 0.8 * H, 2000), rng.uniform(0, L, 2000)])
            ref = kernel_sum(rand, sph).mean()
            s = kernel_sum(inner, sph) / ref - 1
            dd = inner[:, None, :] - sol[None, :, :]
            dd[..., 0] -= L * np.round(dd[..., 0] / L)
            dd[..., 2] -= L * np.round(dd[..., 2] / L)
            r = np.sqrt((dd**2).sum(-1))
            bonded = ((r > 0) & (r <= 1.05 * 6e-6)).any(1)
            alls += list(s)
            aggs += list(s[bonded])
            lones += list(s[~bonded])
        f = lambda v: f"{100 * np.mean(v):+.2f} % ({len(v)})" if v else "–"
        print(f"{d} | {f(alls)} | {f(aggs)} | {f(lones)}")


if __name__ == "__main__":
    main()
