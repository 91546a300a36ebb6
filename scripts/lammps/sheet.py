#!/usr/bin/env python3
"""Where the primaries are at the end of each run of docs/lammps.md: the wall-normal histogram of
the primaries (ten bins over the gap H), the share in the fullest bin, the share in the fullest
quarter of forty slabs of H/40 (5 µm, less than a diameter: sheets of primaries at a few y show as
a share near 1; 157 primaries spread uniformly give 0.42, above 0.48 in 1 % of draws), their order across the fluid's layers (⟨cos 2πy/Δy⟩, Δy the layer
spacing: +1 all on the planes between two layers of fluid particles, −1 all on the layers, 0
unordered), and the largest aggregate with whether it joins its own periodic image
(`wraps` of `floc analyse --json`, clusters at 1.05 d). One record per run,
docs/lammps/<cell>/<code>-<variant>-s<seed>.sheet.json, from the run's last saved frame:

    python3 scripts/lammps/sheet.py            # every run under runs/lammps/ with frames

Python 3.11 stdlib only; FLOC (default target/release/floc) measures the aggregates.
"""

import json
import math
import os
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
RUNS = REPO / "runs" / "lammps"
RECORDS = REPO / "docs" / "lammps"
FLOC = os.environ.get("FLOC", str(REPO / "target" / "release" / "floc"))
H = 2e-4  # gap, m
BINS = 10


def last_frame(run):
    """(path, primary type or None) of the run's last saved frame."""
    if run.name.startswith("lammps-"):
        # a run that blew up: its last frame before the last step it reported
        done = run / "done.json"
        last = json.loads(done.read_text())["nsteps"] if done.exists() else None
        dumps = sorted((p for p in run.glob("clusters_run.*.dump") if last is None or int(p.name.split(".")[1]) <= last),
                       key=lambda p: int(p.name.split(".")[1]))
        return (dumps[-1], None) if dumps else (None, None)
    snaps = sorted((run / "snapshots").glob("dump.*.lammpstrj"))
    return (snaps[-1], "3") if snaps else (None, None)


def primaries_y(path, ptype):
    lines = path.read_text().split("\n")
    at = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[at].split()[2:]
    iy = cols.index("y")
    it = cols.index("type") if "type" in cols else None
    ys = []
    for l in lines[at + 1:]:
        f = l.split()
        if not f:
            continue
        if ptype is not None and it is not None and f[it] != ptype:
            continue
        ys.append(float(f[iy]))
    return ys


def layer_spacing(run):
    """Δy of the run's fluid lattice, m: H/ny, ny from the LAMMPS command (18 by default, as
    floc's reference lattice)."""
    cmd = (run / "command.txt").read_text().split() if (run / "command.txt").exists() else []
    ny = next((int(cmd[k + 2]) for k in range(len(cmd) - 2) if cmd[k] == "-var" and cmd[k + 1] == "ny"), 18)
    return H / ny


def largest(path, ptype):
    args = [FLOC, "analyse", "--json", "--tolerance", "0.05"]
    if ptype:
        args += ["--type", ptype]
    j = json.loads(subprocess.run(args + [str(path)], check=True, capture_output=True, text=True).stdout)
    aggs = j["aggregate_list"]
    big = max(aggs, key=lambda a: a["size"])
    return big["size"], big["wraps"], sum(1 for a in aggs if a["wraps"])


def main():
    for cell in sorted(p for p in RUNS.iterdir() if p.is_dir() and p.name != "logs"):
        for run in sorted(p for p in cell.iterdir() if p.is_dir()):
            path, ptype = last_frame(run)
            if path is None:
                continue
            ys = primaries_y(path, ptype)
            hist = [0] * BINS
            for y in ys:
                hist[min(BINS - 1, max(0, int(y / H * BINS)))] += 1
            size, wraps, wrapping = largest(path, ptype)
            slabs = [0] * 40
            for y in ys:
                slabs[min(39, max(0, int(y / H * 40)))] += 1
            sheet_share = sum(sorted(slabs)[-10:]) / max(1, len(ys))
            dy = layer_spacing(run)
            order = sum(math.cos(2 * math.pi * y / dy) for y in ys) / max(1, len(ys))
            rec = {"frame": path.name, "primaries": len(ys), "y_histogram": hist,
                   "fullest_bin_share": round(max(hist) / max(1, len(ys)), 4),
                   "slab_histogram": slabs, "sheet_share": round(sheet_share, 4),
                   "layer_spacing_m": dy, "layer_order": round(order, 4),
                   "largest": size, "largest_wraps": wraps, "wrapping_aggregates": wrapping}
            out = RECORDS / cell.name / f"{run.name}.sheet.json"
            if (RECORDS / cell.name / f"{run.name}.csv").exists():
                out.write_text(json.dumps(rec) + "\n")
                print(f"{out.relative_to(REPO)}: {hist}, largest {size}{' (wraps)' if wraps else ''}")


if __name__ == "__main__":
    main()
