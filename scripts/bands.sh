#!/usr/bin/env bash
# Do the high regime's aggregates follow the box? (docs/maps.md, the bands): the map's reference
# DMT Re 5, Ad 6e-3 cell (scenes/bands/z1.ron, 157 primaries) and the same cell twice as long
# along z with twice the primaries (z2.ron), each with the map's seed (1001) and with 1002, to
# its steady state or 1 000 strains, one core a run, two at a time; then per seed the number of
# aggregates, the largest and ⟨n⟩ of each box every 50 strains, and each run's summary:
#   bash scripts/bands.sh [OUT_DIR]      (default runs/bands; about 70 min on two cores)
# Resumable: a finished run is kept, an interrupted one continues from its checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/bands}
cargo build --release -p floc
floc=${FLOC_BIN:-target/release/floc}
one() { # box seed
    local dir="$out/s$2/$1"
    if grep -qs '"status": "ok"' "$dir/summary.json"; then
        return
    elif [ -f "$dir/checkpoint.json" ]; then
        "$floc" resume "$dir" --threads 1 2>/dev/null
    else
        "$floc" run "scenes/bands/$1.ron" --set "seed=$2" --out "$dir" --threads 1 --force 2>/dev/null
    fi
}
for seed in 1001 1002; do
    one z1 $seed &
    one z2 $seed &
    wait
done
# Re 5 in the 200 µm channel: U = 2.5 cm/s, so a shear strain every H / U = 8 ms.
every50() {
    awk -F, 'NR > 1 { s = int($1 / 8e-3 + 0.5)
        if (s % 50 == 0 && !(s in seen)) { seen[s]; printf "%05d %s,%s,%.1f\n", s, $6, $7, $3 } }' "$1"
}
for seed in 1001 1002; do
    echo "seed $seed: strains | z1: aggregates, largest, <n> | z2: aggregates, largest, <n>"
    join -a 1 -a 2 -e - -o 0,1.2,2.2 <(every50 "$out/s$seed/z1/timeseries.csv") \
        <(every50 "$out/s$seed/z2/timeseries.csv") | awk '{ printf "%7d | %s | %s\n", $1, $2, $3 }'
    for z in z1 z2; do
        grep -E '"(n_star|n_mean|aggregates|largest|regime|steady|sim_time_s)"' \
            "$out/s$seed/$z/summary.json" | tr -d ' \n' | sed "s/^/  $z: /"
        echo
    done
done
