#!/usr/bin/env bash
# The runs of docs/lammps.md for the cell re15-ad6e-3 (Re 15, Ad 6e-3), one at a time, each
# skipped once finished (compare.py is resumable), then the page. Needs setup.sh first and a
# floc binary in FLOC (default /tmp/floc39/floc). Logs: runs/lammps/logs/.
set -euo pipefail
cd "$(dirname "$0")/../.."
c="python3 scripts/lammps/compare.py run --cell re15-ad6e-3"
strains=${STRAINS:-200}     # the baselines
vstrains=${VSTRAINS:-100}   # the one-change variants
# baselines: LAMMPS as the reference input has it, floc's --settings reference
$c --code lammps --seeds 4821,4822,4823 --strains "$strains"
$c --code floc --variant ref --seeds 1001,1002,1003 --strains "$strains"
# floc: the reference scene labelled settings: Floc with the bundle written out (must equal ref)
$c --code floc --variant ref-as-floc --seeds 1001 --strains 25
# floc, one change at a time toward the LAMMPS input
for v in ${VARIANTS:-translating norot nowall novisccorr dt}; do
    $c --code floc --variant "$v" --seeds ${VSEEDS:-1001,1002} --strains "$vstrains"
done
python3 scripts/lammps/report.py
