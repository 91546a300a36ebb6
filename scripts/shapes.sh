#!/usr/bin/env bash
# The JKR-against-DMT shape comparison (docs/shapes.md): the high-regime cell Re 5, Ad 6e-3 of
# the α = 4.2 % map (the sweep's `--preset paper` scene at floc's settings), JKR and DMT, three
# seeds each, 1 000 shear strains with a snapshot every 50, then the page:
#   bash scripts/shapes.sh [OUT_DIR] [JOBS]     (default runs/shapes, 2 runs at a time)
# Resumable: a finished run (summary.json "ok") is kept, an interrupted one continues from its
# checkpoint. SEEDS="1 2" runs fewer seeds. About 20 min a run on one core of this machine.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/shapes}
jobs=${2:-2}
seeds=${SEEDS:-1 2 3}
cargo build --release -p floc -p xtask
# FLOC_BIN names a prebuilt floc to run the cells with (as for cargo xtask sweep).
floc=${FLOC_BIN:-target/release/floc}

# The sweep's scene of case MODEL-a4.2-re5-ad6e-3-sSEED (`cargo xtask sweep --preset paper
# --alpha 4.2 --re 5 --ad 6e-3` writes it as scene-in.ron) with the page's coupling and DEM
# sub-steps: the boundary-particle coupling (floc's settings' up to b4ef44f) and t_c/50.
scene() {
    local m=$1 s=$2 law
    law=$([ "$m" = jkr ] && echo Jkr || echo Dmt)
    cat <<RON
// Sweep case $m-a4.2-re5-ad6e-3-s$s: written by \`cargo xtask sweep\`; rerun with \`floc run\` on this file.
(
    name: "$m-a4.2-re5-ad6e-3-s$s",
    seed: $((1000 + s)),
    walls: Some((top: Reynolds(5.0))),
    solids: Some((amount: Count(157), adhesion: $law, surface_energy: AdhesionNumber(6e-3))),
    // c0 = 10 U_max keeps Ma = 0.1 at every Re (the reference c0 = 1 m/s gives Ma 0.75 at Re 150).
    sph: (sound_speed: MachFactor(10.0)),
    coupling: (hydrodynamics: Some(BoundaryParticles)),
    dem: (contact_step_fraction: 0.02),
    time: (end: Time(8.000000000000002), until_steady: true),
    output: (sample_interval: 8.000000000000002e-3, checkpoint_interval: Some(8.000000000000002e-1)),
)
RON
}

one() {
    local m=$1 s=$2 dir="$out/$1-a4.2-re5-ad6e-3-s$2"
    if grep -qs '"status": "ok"' "$dir/summary.json"; then
        return 0
    fi
    mkdir -p "$dir"
    if [ -f "$dir/checkpoint.json" ]; then
        "$floc" resume "$dir" --threads 1 >"$dir/stdout.txt" 2>>"$dir/stderr.txt"
    else
        scene "$m" "$s" >"$dir/scene-in.ron"
        # A snapshot every 50 strains (0.4 s at Re 5, where a strain is 8 ms).
        "$floc" run "$dir/scene-in.ron" --out "$dir" --threads 1 --force \
            --set 'output.snapshot_interval=Some(0.4)' >"$dir/stdout.txt" 2>"$dir/stderr.txt"
    fi
}

pids=()
for s in $seeds; do
    for m in jkr dmt; do
        one "$m" "$s" &
        pids+=($!)
        while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 5; done
    done
done
status=0
for p in "${pids[@]}"; do wait "$p" || status=1; done
dirs=()
for s in $seeds; do for m in jkr dmt; do dirs+=("$out/$m-a4.2-re5-ad6e-3-s$s"); done; done
target/release/xtask shapes "${dirs[@]}" --out docs/shapes.md
exit "$status"
