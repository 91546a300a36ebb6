#!/usr/bin/env bash
# Every run of docs/lammps.md for the cell re15-ad6e-3 (Re 15, Ad 6e-3), one at a time, each
# skipped once finished (compare.py is resumable), then the page. Needs setup.sh first, a floc
# binary in FLOC (default /tmp/floc39/floc) and, for the `solidcont` runs, floc built with
# diag-solid-continuity.patch in FLOC_DIAG (default /tmp/floc39/floc-diag; skipped without
# it). About 1 h 15 min on one core of this project's machine. Logs: runs/lammps/logs/.
set -uo pipefail
cd "$(dirname "$0")/../.."
mkdir -p runs/lammps/logs
c="python3 scripts/lammps/compare.py run --cell re15-ad6e-3"
lammps() { $c --code lammps --variant "$1" --seeds "$2" --strains "$3" || echo "diagnose: lammps $1 failed"; }
floc() { $c --code floc --variant "$1" --seeds "$2" --strains "$3" || echo "diagnose: floc $1 failed"; }
{
# the baselines: LAMMPS as the reference input has it, floc's --settings reference
lammps base 4821,4822,4823 200
floc ref 1001,1002,1003 200
# floc: the reference scene labelled settings: Floc with the bundle written out (equals ref)
floc ref-as-floc 1001 25
# floc, one change at a time toward the LAMMPS input (nowall stops: a primary leaves the channel)
floc translating 1001,1002,1003 100
for v in norot nowall novisccorr dt; do floc "$v" 1001 100; done
floc lmpplace 4821,4822 100                        # floc from LAMMPS's own initial positions
floc translating+norot+novisccorr+dt 1001,1002 100 # every key toward LAMMPS at once
# LAMMPS, one change at a time toward floc
lammps solidrho1 4821,4822,4823 100
lammps frozentop 4821,4822 100
lammps solidrho1+frozentop 4821,4822 100
# floc with LAMMPS's continuity density of the primaries (patched build, a diagnostic)
if [ -x "${FLOC_DIAG:-/tmp/floc39/floc-diag}" ]; then
    floc solidcont 1001,1002,1003 100
    floc solidcont+translating 1001,1002,1003 100
else
    echo "diagnose: no FLOC_DIAG binary; the solidcont runs are skipped"
fi
} 2>&1 | tee -a runs/lammps/logs/diagnose.log
scripts/lammps/.lmp/bin/python scripts/lammps/report.py
