#!/usr/bin/env bash
# The sensitivity study of docs/sensitivity.md: how far the inputs the reference study left open
# move n* and R_g*, against the noise of the seed. Each cell (the sweep's scene at floc's
# settings, JKR, α = 4.2 %) is run at its base, two more seeds, and one change at a time, each
# until steady or a cap of shear strains; then the page is regenerated:
#   bash scripts/sensitivity.sh [OUT_DIR] [JOBS]      (default runs/sensitivity, 2)
# Resumable: a finished run is kept, an interrupted one continues from its checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/sensitivity}
jobs=${2:-2}
cargo build --release -p floc -p xtask
mkdir -p "$out"

# cell: name Re Ad strain-cap
cells=(
    "re15-ad6e-4 15.0 6e-4 150"
    "re15-ad6e-3 15.0 6e-3 200"
    "re1.5-ad6e-3 1.5 6e-3 150"
)
# variant: name, then its --set / --settings arguments ("" = the base)
variants=(
    "base|"
    "seed-2|--set seed=1002"
    "seed-3|--set seed=1003"
    "E-1e3|--set solids.young_modulus=1e3"
    "E-1e4|--set solids.young_modulus=1e4"
    "damping-1e10|--set solids.normal_damping=1e10"
    "damping-1e12|--set solids.normal_damping=1e12"
    "friction-0.1|--set solids.friction=0.1"
    "friction-1.0|--set solids.friction=1.0"
    "top-wall-frozen|--set sph.top_wall_particles=Frozen"
    "wall-velocity-prescribed|--set sph.wall_velocity=Prescribed"
    "c0-1m/s|--set sph.sound_speed=Fixed(1.0)"
    "c0-5U|--set sph.sound_speed=MachFactor(5.0)"
    "spacing-1.25e-5|--set fluid.spacing=1.25e-5"
    "reference|--settings reference"
    "dem-step-0.05|--set dem.contact_step_fraction=0.05"
    "acoustic-cfl-0.25|--set time.acoustic_cfl=0.25"
)

one() {
    local cell=$1 re=$2 ad=$3 cap=$4 variant=$5 args=$6
    local dir="$out/$cell/${variant//\//-}"
    if grep -q '"status": "ok"' "$dir/summary.json" 2>/dev/null; then return 0; fi
    mkdir -p "$dir"
    if [ -f "$dir/checkpoint.json" ]; then
        target/release/floc resume "$dir" --threads 1 >/dev/null 2>"$dir/stderr.txt" ||
            echo "sensitivity: $cell $variant FAILED (see $dir/stderr.txt)"
        return 0
    fi
    local rate c0=()
    rate=$(python3 -c "print($re * 25.0)") # γ̇ = U/H = Re μ/(ρ H²) in the reference cell, 1/s
    # The sweep's c0 = 10 U and the page's coupling (boundary particles, floc's settings' up to
    # b4ef44f), unless the variant's settings fix them; the page's DEM sub-steps of t_c/50.
    [[ $args == *--settings* ]] || c0=(--set "sph.sound_speed=MachFactor(10.0)" --set "coupling.hydrodynamics=Some(BoundaryParticles)")
    c0+=(--set "dem.contact_step_fraction=0.02")
    # shellcheck disable=SC2086
    target/release/floc run --out "$dir" --threads 1 --force --until-steady \
        --set "walls.top=Reynolds($re)" \
        --set "solids.surface_energy=AdhesionNumber($ad)" \
        "${c0[@]}" \
        --set "seed=1001" \
        --set "time.end=Time($(python3 -c "print($cap / $rate)"))" \
        --set "output.sample_interval=$(python3 -c "print(0.25 / $rate)")" \
        --set "output.checkpoint_interval=Some($(python3 -c "print(10.0 / $rate)"))" \
        $args >/dev/null 2>"$dir/stderr.txt" ||
        echo "sensitivity: $cell $variant FAILED (see $dir/stderr.txt)"
}

# The cheap cell first, the variants in order within each; $jobs runs at a time.
for c in "${cells[@]}"; do
    for v in "${variants[@]}"; do
        while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
        # shellcheck disable=SC2086
        one $c "${v%%|*}" "${v#*|}" &
    done
done
wait
target/release/xtask sensitivity-report "$out" --out docs/sensitivity.md
