#!/usr/bin/env python3
"""Runs a cell of the floc–LAMMPS comparison (docs/lammps.md) for either code, several seeds
and a number of shear strains, and measures ⟨n⟩ of every saved frame with `floc analyse`.

    python3 scripts/lammps/compare.py run --cell re15-ad6e-3 --code lammps --seeds 4821,4822,4823 --strains 200
    python3 scripts/lammps/compare.py run --cell re15-ad6e-3 --code floc --variant ref --seeds 1001 --strains 100
    python3 scripts/lammps/compare.py list            # the cells and the floc variants

Runs go to runs/lammps/<cell>/<code>-<variant>-s<seed>/ (gitignored) and are resumable: a
finished run that reached the strains asked for is skipped; a floc run with a checkpoint is
continued (`floc resume --until`, bit for bit as one run); a LAMMPS run that is not finished,
or shorter than asked, is rerun from its start (it has no checkpoint here; 100 strains at Re 15
take a few minutes). Each finished run's ⟨n⟩(strain) goes to docs/lammps/<cell>/<run>.csv
(small; committed), with the clusters counted at 1.05 d (LAMMPS's `cluster/atom` cutoff) and,
for floc, its own contact graph from timeseries.csv too.

Python 3.11 stdlib only. Runs one simulation at a time, under `nice -n 15`, floc on one
thread. FLOC (default target/release/floc) is the floc binary; LAMMPS comes from setup.sh.
"""

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
RUNS = REPO / "runs" / "lammps"
RECORDS = REPO / "docs" / "lammps"
VENV = HERE / ".lmp"
FLOC = os.environ.get("FLOC", str(REPO / "target" / "release" / "floc"))

H = 2e-4  # gap, m
MU, RHO, D = 1e-3, 1000.0, 6e-6
LAMMPS_DT = 2.85e-6  # s, in.couette_fixed's default
FRAME_STRAINS = 2.5  # strains between saved frames
CHECKPOINT_STRAINS = 25.0

# The cells: Re, Ad (γ = Ad μ²/(d ρp)).
CELLS = {
    "re15-ad6e-3": (15.0, 6e-3),
    "re50-ad6e-3": (50.0, 6e-3),
    "re150-ad6e-3": (150.0, 6e-3),
    "re5-ad6e-5": (5.0, 6e-5),
    "re1.5-ad6e-5": (1.5, 6e-5),
    # the control: where the study (n* 0.022) and floc's reference map (0.023) agree
    "re5-ad2e-4": (5.0, 2e-4),
}

# floc's variants: each the reference scene (`--settings reference`, the study's coupling)
# with one change toward the LAMMPS input, or several (named with +). `ref-as-floc` is the same
# scene labelled `settings: Floc` with every value of the reference bundle written out, which
# a change of a bundle key (the top wall) needs; it must give what `ref` gives. Its E is the
# reference settings' at the cell's Re (REFERENCE_E).
AS_FLOC = [
    "settings=Floc",
    "coupling.hydrodynamics=Some(BoundaryParticles)",
    "sph.sound_speed=Fixed(1.0)",
    "sph.top_wall_particles=Frozen",
    "sph.wall_velocity=Prescribed",
]
CHANGES = {
    "translating": ["sph.top_wall_particles=Translating"],
    "norot": ["dem.rotation=false"],
    "nowall": ["solids.wall_contact.enabled=false"],
    "novisccorr": ["sph.viscosity_correction=false"],
    "dt": ["time.dt=Fixed(2.85e-6)", "time.dem_substeps=Fixed(1)", "time.check_bounds=false"],
    "dtsub": ["time.dt=Fixed(2.85e-6)"],
    # the solids' E of the LAMMPS input, 1e3 Pa, where the reference settings stiffen them; the
    # wall contact (floc's only; LAMMPS holds primaries off its walls by their SPH pairs with
    # the wall particles) at 1e5 Pa, and the impact speed its check assumes at 0.4 m/s instead
    # of U (a softer solid cannot stop a primary striking the wall at U within its radius)
    "esoft": ["solids.young_modulus=1e3", "solids.wall_contact.young_modulus=Some(1e5)",
              "dem.impact_velocity=Some(0.4)"],
    # the primaries' SPH density integrated by continuity, as LAMMPS's `fix sph` does (the
    # records of re15-ad6e-3 were made with a patched build before the key existed)
    "solidcont": ["sph.solid_density=Continuity"],
}
BUNDLE_CHANGES = {"translating", "esoft"}  # changes of a key the reference bundle fixes

# LAMMPS's variants: the reference input as it is (base), or with one change toward floc
# (-var of the two switches added to the copies here, see docs/lammps.md).
LAMMPS_VARIANTS = {
    "base": [],
    "frozentop": ["frozentop=1"],  # top-wall particles frozen carrying U (run_frozen.py)
    "solidrho1": ["solidrho=1"],  # the solids' SPH density reset to 1000 every step
    "estiff": [],  # the solids' E of floc's reference settings at this Re (REFERENCE_E)
    # The study's cell reconstructed (docs/lammps.md, part 2): its step 5.7e-6 s and 576 fluid
    # particles (its table: 526–601) on a 12.5 µm lattice, with a kernel support of 5.2e-5 m
    # (twice its smoothing length 2.6e-5 m) and walls five layers deep to cover it …
    "study": ["nx=6", "ny=16", "nwall=5", "h=5.2e-5", "dt=5.7e-6"],
    # … or the support of the reference input, 2.6e-5 m, on that lattice
    "study-h2.6": ["nx=6", "ny=16", "nwall=3", "h=2.6e-5", "dt=5.7e-6"],
    # the reference input at the study's step
    "dt5.7": ["dt=5.7e-6"],
}
# A run of these may blow up: that is a result, recorded up to its last frame.
MAY_FAIL = {"study", "study-h2.6", "dt5.7", "estiff"}
# floc's reference settings stiffen the solids at high Re (docs/model.md §9); the input's
# default Esolid is 1e3 Pa.
REFERENCE_E = {50.0: "1e4", 150.0: "1e5"}


def as_floc(re):
    """AS_FLOC with the reference settings' E at Re `re`."""
    return AS_FLOC + [f"solids.young_modulus={REFERENCE_E.get(re, '1e3')}"]


def variant_sets(variant, re):
    """(uses --settings reference, the --set overrides) of a floc variant at Re `re`."""
    if variant == "ref":
        return True, []
    if variant == "ref-as-floc":
        return False, as_floc(re)
    parts = [p for p in variant.split("+") if p != "lmpplace"]
    for p in parts:
        if p not in CHANGES:
            sys.exit(f"compare: unknown floc variant part {p!r} (known: {', '.join(CHANGES)})")
    sets = [s for p in parts for s in CHANGES[p]]
    if any(p in BUNDLE_CHANGES for p in parts):
        base = [s for s in as_floc(re) if not s.startswith("sph.top_wall_particles=")]
        return False, base + sets
    return True, sets


def shear_rate(re):
    return re * MU / (RHO * H) / H


def gamma_of(ad):
    return ad * MU**2 / (D * RHO)


def nice(cmd):
    return ["nice", "-n", "15"] + cmd


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def run_dir(cell, code, variant, seed):
    return RUNS / cell / f"{code}-{variant}-s{seed}"


def record_path(cell, code, variant, seed):
    return RECORDS / cell / f"{code}-{variant}-s{seed}.csv"


# ---------------------------------------------------------------- LAMMPS


def lammps_steps(re, strains, dt=LAMMPS_DT):
    per_step = shear_rate(re) * dt
    dump_n = max(1, int(FRAME_STRAINS / per_step))
    frames = int(round(strains / (dump_n * per_step)))
    return dump_n * frames, dump_n


def run_lammps(cell, variant, seed, strains, extra):
    re, ad = CELLS[cell]
    d = run_dir(cell, "lammps", variant, seed)
    parts = variant.split("+")
    dt = LAMMPS_DT
    for kv in [v for p in parts for v in LAMMPS_VARIANTS.get(p, [])] + list(extra):
        if kv.startswith("dt="):
            dt = float(kv[3:])
    nsteps, dump_n = lammps_steps(re, strains, dt)
    done = d / "done.json"
    if done.exists():
        info = json.loads(done.read_text())
        if info["nsteps"] >= nsteps or info.get("failed_at_step") is not None and info.get("asked", 0) >= nsteps:
            log(f"{d.name}: done ({info['nsteps']} steps), skipped")
            return d
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    for f in ("in.couette_fixed", "in.clusters", "in.clusters_post"):
        shutil.copy(HERE / f, d / f)
    lmp = VENV / "bin" / "lmp"
    if not lmp.exists():
        sys.exit("compare: no LAMMPS; run scripts/lammps/setup.sh first")
    if any(p not in LAMMPS_VARIANTS for p in parts) and not extra:
        sys.exit(f"compare: unknown LAMMPS variant {variant!r} (known, joined by +: {', '.join(LAMMPS_VARIANTS)}; or give --var)")
    extra = [v for p in parts for v in LAMMPS_VARIANTS.get(p, [])] + list(extra)
    if "estiff" in parts:
        extra.append(f"Esolid={REFERENCE_E.get(re, '1e3')}")
    frozen = "frozentop=1" in extra
    if frozen:
        extra.remove("frozentop=1")
        shutil.copy(HERE / "run_frozen.py", d / "run_frozen.py")
        head = [str(VENV / "bin" / "python"), "run_frozen.py"]
    else:
        head = [str(lmp), "-in", "in.clusters"]
    args = head + ["-var", "Re", repr(re), "-var", "gamma", repr(gamma_of(ad)),
            "-var", "nsteps", str(nsteps), "-var", "dumpN", str(dump_n), "-var", "profile", "0",
            "-var", "tag", "run", "-var", "seed", str(seed)]
    for kv in extra:
        k, v = kv.split("=", 1)
        args += ["-var", k, v]
    args += ["-log", "log.lammps", "-screen", "none"]
    env = dict(os.environ, LD_LIBRARY_PATH=str(VENV / "lib"))
    log(f"{d.name}: LAMMPS {nsteps} steps ({nsteps * dt * shear_rate(re):.1f} strains)")
    (d / "command.txt").write_text(" ".join(args) + "\n")
    t0 = time.time()
    with open(d / "stdout.txt", "w") as out:
        rc = subprocess.call(nice(args), cwd=d, stdout=out, stderr=subprocess.STDOUT, env=env)
    info = {"nsteps": nsteps, "dumpN": dump_n, "dt_s": dt, "wall_s": time.time() - t0}
    if rc != 0 or "Total wall time" not in (d / "log.lammps").read_text():
        if not any(p in MAY_FAIL for p in parts):
            sys.exit(f"compare: LAMMPS failed in {d} (exit {rc}); see log.lammps")
        # the last thermo step it reached, and the frames it wrote before
        steps = [int(l.split()[0]) for l in (d / "log.lammps").read_text().splitlines()
                 if len(l.split()) >= 6 and l.split()[0].isdigit() and all(is_number(t) for t in l.split())]
        last = max(steps) if steps else 0
        err = [l for l in (d / "log.lammps").read_text().splitlines() if l.startswith("ERROR")]
        info.update(asked=nsteps, nsteps=last, failed_at_step=last, error=err[0] if err else f"exit {rc}")
        log(f"{d.name}: LAMMPS stopped at step {last} ({info['error']})")
    done.write_text(json.dumps(info) + "\n")
    return d


def is_number(t):
    try:
        float(t)
        return True
    except ValueError:
        return False


def lammps_frames(d):
    """[(strain, dump path)] of a LAMMPS run, in order."""
    info = json.loads((d / "done.json").read_text())
    cell_re = CELLS[d.parent.name][0]
    dt = info.get("dt_s", LAMMPS_DT)
    out = []
    for p in d.glob("clusters_run.*.dump"):
        step = int(p.name.split(".")[1])
        if step <= info["nsteps"]:
            out.append((step * dt * shear_rate(cell_re), p))
    return sorted(out)


# ---------------------------------------------------------------- floc


def floc_done_time(d):
    s = d / "summary.json"
    if not s.exists():
        return None, None
    j = json.loads(s.read_text())
    return j.get("status"), j.get("sim_time_s")


def run_floc(cell, variant, seed, strains, extra):
    re, ad = CELLS[cell]
    g = shear_rate(re)
    t_end = strains / g
    d = run_dir(cell, "floc", variant, seed)
    status, t_done = floc_done_time(d)
    if status == "ok" and t_done is not None and t_done >= t_end * (1 - 1e-9):
        log(f"{d.name}: done ({t_done * g:.1f} strains), skipped")
        return d
    reference, sets = variant_sets(variant, re)
    if "lmpplace" in variant.split("+"):
        sets.append(lammps_placement(cell, seed))
    sets = [f"seed={seed}", f"walls.top=Reynolds({re!r})",
            f"solids.surface_energy=AdhesionNumber({ad!r})",
            f"output.snapshot_interval=Some({FRAME_STRAINS / g!r})",
            f"output.checkpoint_interval=Some({CHECKPOINT_STRAINS / g!r})"] + sets + list(extra)
    log_path = d / "stderr.txt"
    floc = FLOC
    if (d / "checkpoint.json").exists():
        args = [floc, "resume", str(d), "--until", repr(t_end), "--threads", "1"]
        log(f"{d.name}: floc resume to {strains} strains")
    else:
        d.mkdir(parents=True, exist_ok=True)
        args = [floc, "run", "--out", str(d), "--until", repr(t_end), "--threads", "1", "--force"]
        if reference:
            args += ["--settings", "reference"]
        for s in sets:
            args += ["--set", s]
        shown = [a if not a.startswith("solids.placement=") else "solids.placement=Explicit([...LAMMPS frame 0...])" for a in args]
        (d / "command.txt").write_text(" ".join(f"'{a}'" if "(" in a else a for a in shown) + "\n")
        log(f"{d.name}: floc run to {strains} strains")
    with open(log_path, "a") as err:
        rc = subprocess.call(nice(args), stdout=err, stderr=subprocess.STDOUT)
    if rc != 0:
        sys.exit(f"compare: floc failed in {d} (exit {rc}); see {log_path}")
    return d


def lammps_placement(cell, seed):
    """floc's `solids.placement` of the primaries of LAMMPS's frame 0 for this seed (variant
    `lmpplace`: floc run from the very positions LAMMPS starts from; the seed names the LAMMPS run)."""
    frame0 = run_dir(cell, "lammps", "base", seed) / "clusters_run.0.dump"
    if not frame0.exists():
        sys.exit(f"compare: lmpplace needs {frame0} (run the LAMMPS seed {seed} first)")
    lines = frame0.read_text().split("\n")
    at = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[at].split()[2:]
    ix, iy, iz = cols.index("x"), cols.index("y"), cols.index("z")
    entries = []
    for l in lines[at + 1:]:
        f = l.split()
        if f:
            entries.append(f"(position: ({f[ix]}, {f[iy]}, {f[iz]}), velocity: (0.0, 0.0, 0.0), "
                           "force: (0.0, 0.0, 0.0), held: false)")
    return "solids.placement=Explicit([" + ", ".join(entries) + "])"


def floc_frames(d):
    g = shear_rate(CELLS[d.parent.name][0])
    out = []
    for p in (d / "snapshots").glob("dump.*.lammpstrj"):
        out.append((p, None))
    # floc's dumps carry ITEM: TIME; the strain comes from floc analyse's time column.
    return sorted(p for p, _ in out), g


# ---------------------------------------------------------------- records


def analyse(paths, tolerance, types=None):
    """[(time-or-step, n_mean, largest)] of dumps by `floc analyse --csv`."""
    args = [FLOC, "analyse", "--csv", "--tolerance", repr(tolerance)]
    if types:
        args += ["--type", types]
    out = subprocess.run(nice(args + [str(p) for p in paths]), check=True, capture_output=True, text=True).stdout
    rows = list(csv.reader(out.splitlines()))
    head = rows[0]
    n, big = head.index("n_mean"), head.index("largest")
    # the first column is the frame's time (s) or, without ITEM: TIME, its timestep
    return [(float(r[0]), float(r[n]), int(r[big])) for r in rows[1:]]


def write_record(cell, code, variant, seed, d):
    """docs/lammps/<cell>/<run>.csv: strain, ⟨n⟩ at 1.05 d, largest at 1.05 d, ⟨n⟩ at 1.005 d
    (about the JKR contact: a bond breaks 0.02 µm apart), and for floc its own ⟨n⟩."""
    re = CELLS[cell][0]
    g = shear_rate(re)
    rows = []
    if code == "lammps":
        frames = lammps_frames(d)
        paths = [p for _, p in frames]
        wide = analyse(paths, 0.05)
        tight = analyse(paths, 0.005)
        for (s, _), w, t in zip(frames, wide, tight):
            rows.append((s, w[1], w[2], t[1], ""))
    else:
        paths, g = floc_frames(d)
        wide = analyse(paths, 0.05, "3")
        tight = analyse(paths, 0.005, "3")
        own = list(csv.DictReader(open(d / "timeseries.csv")))
        for w, t in zip(wide, tight):
            s = w[0] * g
            near = min(own, key=lambda r: abs(float(r["time_s"]) - w[0]))
            rows.append((s, w[1], w[2], t[1], float(near["n_mean"])))
    out = record_path(cell, code, variant, seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["strain", "n_mean_1.05d", "largest_1.05d", "n_mean_1.005d", "n_mean_contacts"])
        for s, a, b, c, e in rows:
            w.writerow([f"{s:.3f}", f"{a:.4f}", b, f"{c:.4f}", e if e == "" else f"{e:.4f}"])
    meta = {"cell": cell, "code": code, "variant": variant, "seed": seed}
    if code == "lammps":
        info = json.loads((d / "done.json").read_text())
        meta.update(wall_s=round(info["wall_s"], 1), steps=info["nsteps"], dt_s=info.get("dt_s", LAMMPS_DT),
                    command=(d / "command.txt").read_text().strip())
        if info.get("failed_at_step") is not None:
            meta.update(failed_at_step=info["failed_at_step"], error=info["error"])
    else:
        j = json.loads((d / "summary.json").read_text())
        meta.update(wall_s=round(j["wall_time_s"], 1), steps=j["steps"], dt_s=j["dt_s"],
                    dem_substeps=j["dem_substeps"], floc_commit=j.get("floc_commit"),
                    command=(d / "command.txt").read_text().strip())
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1) + "\n")
    log(f"{out.relative_to(REPO)}: {len(rows)} frames")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run (or resume) and record")
    r.add_argument("--cell", required=True, choices=sorted(CELLS))
    r.add_argument("--code", required=True, choices=["floc", "lammps"])
    r.add_argument("--variant", default=None, help="floc: ref, ref-as-floc, or changes joined by + (see list); lammps: base or a name for --var")
    r.add_argument("--seeds", required=True)
    r.add_argument("--strains", type=float, required=True)
    r.add_argument("--var", action="append", default=[], help="lammps: NAME=VALUE passed as -var (name the variant too)")
    r.add_argument("--set", action="append", default=[], help="floc: an extra --set (name the variant too)")
    r.add_argument("--record-only", action="store_true", help="only (re)write the records of finished runs")
    sub.add_parser("list", help="the cells and floc variants")
    a = ap.parse_args()
    if a.cmd == "list":
        for c, (re, ad) in CELLS.items():
            print(f"cell {c}: Re {re}, Ad {ad}, γ = {gamma_of(ad):.3g} J/m², γ̇ = {shear_rate(re):.4g} 1/s")
        print("floc variants: ref, ref-as-floc, and + joins of:", ", ".join(CHANGES))
        for k, v in CHANGES.items():
            print(f"  {k}: {' '.join(v)}")
        return
    variant = a.variant or ("base" if a.code == "lammps" else "ref")
    for seed in [int(s) for s in a.seeds.split(",")]:
        if a.code == "lammps":
            d = run_dir(a.cell, "lammps", variant, seed) if a.record_only else run_lammps(a.cell, variant, seed, a.strains, a.var)
        else:
            d = run_dir(a.cell, "floc", variant, seed) if a.record_only else run_floc(a.cell, variant, seed, a.strains, a.set)
        write_record(a.cell, a.code, variant, seed, d)


if __name__ == "__main__":
    main()
