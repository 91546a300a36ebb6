#!/usr/bin/env bash
# Lone primaries drifting across the channel (docs/steady.md): the four scenes of
# scenes/migration/ (Re 5, 15, 50, 150; four non-adhesive primaries at y = 0.2, 0.35, 0.65,
# 0.8 H; 1 000 shear strains) at floc's settings (the Stokes coupling), Re 50 and 150 also with
# the reference study's coupling (boundary particles), Re 150 also with that coupling and the
# prescribed wall velocity or frozen top-wall particles, then each primary's y / H every 100
# strains from the snapshots:
#   bash scripts/migration.sh [OUT_DIR]      (default runs/migration; a few minutes a scene)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/migration}
cargo build --release -p floc
floc=${FLOC_BIN:-target/release/floc}
# name, scene, the --set overrides of the variant (-: floc's settings)
runs=(
    "re5 re5 -" "re15 re15 -" "re50 re50 -" "re150 re150 -"
    "re50-boundary-particles re50 coupling.hydrodynamics=Some(BoundaryParticles)"
    "re150-boundary-particles re150 coupling.hydrodynamics=Some(BoundaryParticles)"
    "re150-boundary-particles-prescribed re150 coupling.hydrodynamics=Some(BoundaryParticles) sph.wall_velocity=Prescribed"
    "re150-boundary-particles-frozen re150 coupling.hydrodynamics=Some(BoundaryParticles) sph.top_wall_particles=Frozen"
)
for r in "${runs[@]}"; do
    read -r name scene sets <<<"$r"
    re=${scene#re}
    dir="$out/$name"
    if ! grep -qs '"status": "ok"' "$dir/summary.json"; then
        args=()
        if [ "$sets" != - ]; then for s in $sets; do args+=(--set "$s"); done; fi
        "$floc" run "scenes/migration/$scene.ron" --out "$dir" --threads 1 --force "${args[@]}" 2>/dev/null
    fi
    echo "$name ($([ "$sets" = - ] && echo "floc's settings" || echo "$sets")): y / H of each primary every 100 strains (on a wall: 0.015)"
    # Snapshots every 10 strains: every tenth file, from the first (strain 0).
    ls "$dir"/snapshots/dump.*.lammpstrj | awk 'NR % 10 == 1' | while read -r f; do
        awk -v re="$re" '
            $0 == "ITEM: TIME" { getline; t = $1 }
            /^ITEM: ATOMS/ { for (i = 3; i <= NF; i++) col[$i] = i - 2; atoms = 1; next }
            atoms && $col["type"] == 3 { ys = ys sprintf(" %.3f", $col["y"] / 2e-4) }
            END { printf "  %5.0f strains:%s\n", t * 25 * re, ys }' "$f"
    done
done
