#!/usr/bin/env bash
# The other cells of docs/lammps.md (issue 39, parts 1 and 2): the disputed Ad 6e-3 cells at
# Re 150, 50 and 15, the low-Ad cells at Re 5 and 1.5 and a control (Re 5, Ad 2e-4, where the
# study and floc's reference map agree), in both codes, and the study's own cell reconstructed
# (`study`: its step 5.7e-6 s and 576 fluid particles with a support of 5.2e-5 m; `study-h2.6`
# with the reference input's support), three seeds each, one run at a time, each skipped once
# finished (compare.py is resumable), then the page's tables (report.py). Needs setup.sh first
# and a floc binary in FLOC (default target/release/floc). Stage `lammps` or `floc` (first
# argument; the two can run side by side on two cores) or both (no argument). The disputed
# cells come first; the low-Re cells are dear (100 strains of Re 1.5 are 45 min of LAMMPS on
# a quiet core). Logs: runs/lammps/logs/cells-STAGE.log.
set -uo pipefail
cd "$(dirname "$0")/../.."
mkdir -p runs/lammps/logs
stage="${1:-all}"
c="python3 scripts/lammps/compare.py run"
lammps() { $c --cell "$1" --code lammps --variant "$2" --seeds "$3" --strains "$4" || echo "cells: lammps $1 $2 failed"; }
floc() { $c --cell "$1" --code floc --variant "$2" --seeds "$3" --strains "$4" || echo "cells: floc $1 $2 failed"; }
S=4821,4822,4823
F=1001,1002,1003
{
if [ "$stage" != floc ]; then
    # one seed of every disputed cell first, then the others
    lammps re150-ad6e-3 base 4821 1000
    # (the reconstruction's support of 5.2e-5 m holds eight times the neighbours: dear)
    lammps re150-ad6e-3 study 4821 300
    lammps re150-ad6e-3 study-h2.6 4821 100
    lammps re50-ad6e-3 base 4821 300
    lammps re50-ad6e-3 study 4821 300
    lammps re15-ad6e-3 study 4821 200
    lammps re150-ad6e-3 base $S 1000
    lammps re50-ad6e-3 base $S 300
    lammps re150-ad6e-3 study $S 300
    lammps re50-ad6e-3 study $S 300
    lammps re15-ad6e-3 study $S 200
    # LAMMPS with the stiffer solids floc's reference settings use at Re 50 and 150
    lammps re150-ad6e-3 estiff 4821 300
    lammps re50-ad6e-3 estiff 4821 300
    lammps re5-ad6e-5 base $S 200
    lammps re5-ad2e-4 base $S 200
    lammps re1.5-ad6e-5 base $S 100
fi
if [ "$stage" != lammps ]; then
    for cs in "re150-ad6e-3 1000" "re50-ad6e-3 500" "re5-ad6e-5 200" "re5-ad2e-4 200" "re1.5-ad6e-5 100"; do
        set -- $cs
        floc "$1" ref $F "$2"
        # floc with the LAMMPS cell's primary density and top wall (docs/lammps.md, diagnosis)
        floc "$1" solidcont+translating $F "$2"
    done
    # … and with the LAMMPS input's soft solids (1e3 Pa) where the reference settings stiffen them
    floc re150-ad6e-3 solidcont+translating+esoft 1001,1002 500
    floc re50-ad6e-3 solidcont+translating+esoft 1001,1002 500
    # … and every key toward the LAMMPS cell, one more at a time, at Re 150
    for v in norot norot+dt; do floc re150-ad6e-3 "solidcont+translating+esoft+$v" 1001 300; done
    # every key toward LAMMPS, three seeds
    all=solidcont+translating+esoft+norot+novisccorr+dt
    floc re150-ad6e-3 $all $F 1000
    floc re50-ad6e-3 $all $F 500
fi
} 2>&1 | tee -a "runs/lammps/logs/cells-$stage.log"
python3 scripts/lammps/sheet.py
[ -x scripts/lammps/.lmp/bin/python ] && scripts/lammps/.lmp/bin/python scripts/lammps/report.py
