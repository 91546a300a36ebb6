#!/usr/bin/env bash
# The reference study's α = 4.2 % maps (docs/maps.md): the `--preset paper` rows (each case to
# its steady state, at most 1 000 shear strains), JKR and DMT, at floc's settings and at the
# study's (`reference`), one sweep each, then their merge and the page:
#   bash scripts/paper-maps.sh [OUT_DIR] [JOBS]     (default runs/paper, 2 cases at a time)
# Every sweep is resumable: run the script again and finished cases are kept, interrupted ones
# continue from their checkpoints. SETTINGS=floc (or reference) runs only that half.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/paper}
jobs=${2:-2}
settings=${SETTINGS:-floc reference}
cargo build --release -p floc -p xtask
parts=()
for s in $settings; do
    for m in jkr dmt; do
        # A failed case makes its sweep exit non-zero; the others still run, the merge says which.
        target/release/xtask sweep --preset paper --alpha 4.2 --model "$m" --settings "$s" \
            --jobs "$jobs" --out "$out-$s-$m" || true
        parts+=("$out-$s-$m")
    done
done
list=$(echo "$settings" | tr ' ' ',')
status=0
target/release/xtask sweep merge --preset paper --alpha 4.2 --model jkr,dmt --settings "$list" \
    --out "$out" "${parts[@]}" || status=$?
target/release/xtask maps-page "$out" --out docs/maps.md
exit "$status"
