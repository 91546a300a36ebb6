#!/usr/bin/env bash
# The long aggregating runs of docs/stability.md §5 (about 35 and 15 minutes on one core each,
# run side by side), then their ⟨n⟩(t), mean fluid density and largest Mach as one picture:
#   bash scripts/stability-long-runs.sh [OUT_DIR]      (default runs/stability)
# An interrupted run continues from its checkpoint when the script is run again.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/stability}
cargo build --release --bin floc
mkdir -p "$out"
run() {
    local scene=$1 dir=$2
    if [ -f "$dir/checkpoint.json" ] && ! grep -q '"status": "ok"' "$dir/summary.json" 2>/dev/null; then
        target/release/floc resume "$dir" --threads 1
    elif ! grep -q '"status": "ok"' "$dir/summary.json" 2>/dev/null; then
        target/release/floc run "$scene" --out "$dir" --threads 1 --force
    fi
}
run scenes/stability/long-default-re15-ad6e-3.ron "$out/default" &
run scenes/stability/long-reference-like-re15-ad6e-3.ron "$out/reference-like" &
wait
python3 scripts/plot_timeseries.py docs/stability/long-runs.svg n_mean,rho_fluid_mean_rel,max_mach \
    "defaults (c0 = 10 U, E = 1e5 Pa)=$out/default" \
    "reference-like (frozen top wall, c0 = 1 m/s, E = 1e3 Pa)=$out/reference-like"
if command -v rsvg-convert >/dev/null; then
    rsvg-convert docs/stability/long-runs.svg -o docs/stability/long-runs.png
fi
