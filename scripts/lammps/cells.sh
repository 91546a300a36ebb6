#!/usr/bin/env bash
# The other cells of docs/lammps.md (issue 39 part 1): the disputed Ad 6e-3 cells at Re 150 and
# 50, the low-Ad cells at Re 5 and 1.5, and a control (Re 5, Ad 2e-4, where the study and
# floc's reference map agree), in both codes, three seeds each, one run at a time, each skipped
# once finished (compare.py is resumable), then the page's tables (report.py). Needs setup.sh
# first and a floc binary in FLOC (default /tmp/floc39/floc). Stage LAMMPS (first argument
# `lammps`), floc (`floc`) or both (no argument). About 3 h of LAMMPS and 1 h of floc on one
# core of this project's machine. Logs: runs/lammps/logs/cells.log.
set -uo pipefail
cd "$(dirname "$0")/../.."
mkdir -p runs/lammps/logs
stage="${1:-all}"
c="python3 scripts/lammps/compare.py run"
lammps() { $c --cell "$1" --code lammps --variant "$2" --seeds "$3" --strains "$4" || echo "cells: lammps $1 $2 failed"; }
floc() { $c --cell "$1" --code floc --variant "$2" --seeds "$3" --strains "$4" || echo "cells: floc $1 $2 failed"; }
# cell, strains (the steady state at Re 150 and 50 comes late; the low-Re cells are dear)
cells=("re150-ad6e-3 1000" "re50-ad6e-3 1000" "re5-ad6e-5 200" "re5-ad2e-4 200" "re1.5-ad6e-5 100")
{
if [ "$stage" != floc ]; then
    for cs in "${cells[@]}"; do
        set -- $cs
        lammps "$1" base 4821,4822,4823 "$2"
        # LAMMPS with the stiffer solids floc's reference settings use at Re 50 and 150
        case "$1" in re150-*|re50-*) lammps "$1" estiff 4821 300 ;; esac
    done
fi
if [ "$stage" != lammps ]; then
    for cs in "${cells[@]}"; do
        set -- $cs
        floc "$1" ref 1001,1002,1003 "$2"
        # floc with the LAMMPS cell's primary density and top wall (docs/lammps.md, diagnosis)
        floc "$1" solidcont+translating 1001,1002,1003 "$2"
    done
fi
} 2>&1 | tee -a runs/lammps/logs/cells.log
[ -x scripts/lammps/.lmp/bin/python ] && scripts/lammps/.lmp/bin/python scripts/lammps/report.py
