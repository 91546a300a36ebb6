#!/usr/bin/env bash
# Whether a change that moves round-off moves a cell's result beyond its seed spread: runs one
# map cell (its recorded scene) with two floc binaries over the same seeds, in turn, and prints
# ⟨n⟩ at the end and its mean over the second half of each run, per seed, with the mean and
# standard deviation over the seeds of each binary.
#
#   scripts/seed-spread.sh BASE_FLOC NEW_FLOC CASE_DIR UNTIL_S SEED...
#   scripts/seed-spread.sh /tmp/floc-base target/release/floc \
#       docs/maps/cases/ref-jkr-a4.2-re15-ad6e-3-s1 0.26667 1001 1002 1003 1004 1005 1006
#
# Runs go to runs/seed-spread/<case>/<base|new>-<seed>/ (one thread each, one at a time);
# finished runs are kept and not run again.
set -euo pipefail
if [ $# -lt 5 ]; then
    sed -n '2,12p' "$0"
    exit 2
fi
base=$1 new=$2 case_dir=$3 until=$4
shift 4
scene="$case_dir/scene-in.ron"
[ -f "$scene" ] || { echo "seed-spread: no scene-in.ron in $case_dir" >&2; exit 2; }
out="runs/seed-spread/$(basename "$case_dir")"
mkdir -p "$out"
for seed in "$@"; do
    for which in base new; do
        bin=$base
        [ $which = new ] && bin=$new
        dir="$out/$which-$seed"
        [ -f "$dir/summary.json" ] && continue
        "$bin" run "$scene" --out "$dir" --threads 1 --force --until "$until" --set "seed=$seed" \
            >"$dir.log" 2>&1 || { echo "seed-spread: $dir failed (see $dir.log)" >&2; exit 1; }
    done
done
python3 - "$out" "$@" <<'PY'
import csv, json, statistics, sys
out, seeds = sys.argv[1], sys.argv[2:]
print("| floc | " + " | ".join(f"seed {s}" for s in seeds) + " | mean ± sd (end) | mean ± sd (second half) |")
print("|---|" + "---|" * (len(seeds) + 2))
for which in ("base", "new"):
    end, half = [], []
    for s in seeds:
        d = f"{out}/{which}-{s}"
        summary = json.load(open(f"{d}/summary.json"))
        rows = list(csv.DictReader(open(f"{d}/timeseries.csv")))
        t_end = summary["sim_time_s"]
        window = [float(r["n_mean"]) for r in rows if float(r["time_s"]) >= t_end / 2]
        end.append(summary["n_mean"])
        half.append(sum(window) / len(window))
    sd = lambda v: statistics.stdev(v) if len(v) > 1 else 0.0
    print(f"| {which} | " + " | ".join(f"{e:.2f}" for e in end)
          + f" | {statistics.mean(end):.2f} ± {sd(end):.2f} | {statistics.mean(half):.2f} ± {sd(half):.2f} |")
PY
