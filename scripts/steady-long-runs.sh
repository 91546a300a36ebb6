#!/usr/bin/env bash
# The long runs of the steady-state study (docs/steady.md): 1 000 shear strains of three cells
# at floc's defaults (Re 1.5 Ad 6e-3 about 1.5 h on one core, Re 15 Ad 6e-4 and Re 50 Ad 6e-5
# about 20 min each) beside docs/stability.md's Re 15 Ad 6e-3 run, then the study itself:
#   bash scripts/steady-long-runs.sh [OUT_DIR]      (default runs/steady)
# An interrupted run continues from its checkpoint when the script is run again.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/steady}
cargo build --release -p floc -p xtask
mkdir -p "$out"
run() {
    local scene=$1 dir=$out/$(basename "$1" .ron)
    if grep -q '"status": "ok"' "$dir/summary.json" 2>/dev/null; then
        return
    elif [ -f "$dir/checkpoint.json" ]; then
        target/release/floc resume "$dir" --threads 1
    else
        target/release/floc run "$scene" --out "$dir" --threads 1 --force
    fi
}
run scenes/steady/long-re1.5-ad6e-3.ron &
{
    run scenes/steady/long-re15-ad6e-4.ron
    run scenes/steady/long-re50-ad6e-5.ron
    run scenes/stability/long-default-re15-ad6e-3.ron
} &
wait
target/release/xtask steady-study "$out"/long-re1.5-ad6e-3 "$out"/long-re15-ad6e-4 \
    "$out"/long-re50-ad6e-5 "$out"/long-default-re15-ad6e-3 --out docs/steady.md
