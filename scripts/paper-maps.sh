#!/usr/bin/env bash
# The reference study's α = 4.2 % maps (docs/maps.md): the `--preset paper` rows (each case to
# its steady state, at most 1 000 shear strains), JKR and DMT, at floc's settings and at the
# study's (`reference`), one sweep each, then their merge and the page:
#   bash scripts/paper-maps.sh [OUT_DIR] [JOBS]     (default runs/paper, 2 cases at a time)
# Every sweep is resumable: run the script again and finished cases are kept, interrupted ones
# continue from their checkpoints. SETTINGS=floc (or reference) runs only that half.
# The published cases' records (docs/maps/cases/, written by maps-page) seed the sweeps' folders
# first, so a fresh clone runs only the cells without a record; a record of another scene (the
# preset changed) is rerun.
# JOBS workers each go through the four sweeps one case at a time: two sweeps into one folder
# share its cases, so a worker that finds no case left in one sweep starts on the next while
# the others finish theirs, and no core waits for a sweep's last case.
set -euo pipefail
cd "$(dirname "$0")/.."
# The published cells ran with the AVX2 pair loops; on an AVX-512 CPU the default loops add
# in another order, and a long aggregating run then diverges from the published one (the same
# spread as another seed: docs/maps.md). FLOC_SIMD=avx2 reproduces them bit for bit.
export FLOC_SIMD=${FLOC_SIMD:-avx2}
out=${1:-runs/paper}
jobs=${2:-2}
settings=${SETTINGS:-floc reference}
cargo build --release -p floc -p xtask
parts=()
for s in $settings; do
    for m in jkr dmt; do
        parts+=("$out-$s-$m")
    done
done
# Seed each sweep's folder with the published records of its settings and model, where it has
# no folder of that case yet.
for record in docs/maps/cases/*/; do
    [ -d "$record" ] || continue
    name=$(basename "$record")
    case $name in
        ref-*) s=reference rest=${name#ref-} ;;
        *) s=floc rest=$name ;;
    esac
    m=${rest%%-*}
    case " $settings " in *" $s "*) ;; *) continue ;; esac
    dest="$out-$s-$m/cases/$name"
    if [ ! -e "$dest" ]; then
        mkdir -p "$(dirname "$dest")"
        cp -r "$record" "$dest"
    fi
done
worker() {
    for s in $settings; do
        for m in jkr dmt; do
            # A failed case makes its sweep exit non-zero; the others still run, the merge says which.
            target/release/xtask sweep --preset paper --alpha 4.2 --model "$m" --settings "$s" \
                --jobs 1 --out "$out-$s-$m" || true
        done
    done
}
for ((w = 1; w <= jobs; w++)); do
    worker 2>&1 | sed -u "s/^/[worker $w] /" &
done
wait
list=$(echo "$settings" | tr ' ' ',')
status=0
target/release/xtask sweep merge --preset paper --alpha 4.2 --model jkr,dmt --settings "$list" \
    --out "$out" "${parts[@]}" || status=$?
target/release/xtask maps-page "$out" --out docs/maps.md
exit "$status"
