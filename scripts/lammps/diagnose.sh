#!/usr/bin/env bash
# Every run of docs/lammps.md for the cell re15-ad6e-3 (Re 15, Ad 6e-3), one at a time, each
# skipped once finished (compare.py is resumable), then the page. Needs setup.sh first and a
# floc binary in FLOC (default /tmp/floc39/floc). About 1 h 30 min on one core of this project's machine. Logs: runs/lammps/logs/.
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
lammps solidrho1+frozentop 4821,4822,4823 100
# floc with LAMMPS's continuity density of the primaries (sph.solid_density: Continuity)
floc solidcont 1001,1002,1003 200
floc solidcont+translating 1001,1002,1003 200
} 2>&1 | tee -a runs/lammps/logs/diagnose.log
# the probe runs of the diagnosis (every particle every 2.5 strains, 25 strains, seed 4821)
L=$PWD/scripts/lammps/.lmp
for v in base:0 solidrho1:1; do
    name=${v%%:*}; d=runs/lammps/probe/$name
    [ -f "$d/probe.23390.dump" ] && continue
    mkdir -p "$d" && cp scripts/lammps/in.couette_fixed scripts/lammps/in.probe scripts/lammps/in.probe_post "$d/"
    (cd "$d" && LD_LIBRARY_PATH=$L/lib nice -n 15 $L/bin/lmp -in in.probe -var Re 15.0 -var gamma 1e-06 \
        -var nsteps 23390 -var dumpN 2339 -var profile 0 -var seed 4821 -var solidrho "${v##*:}" -log log.lammps -screen none)
done
R=runs/lammps/re15-ad6e-3
python3 scripts/lammps/bonds.py 5 100 $R/lammps-base-s482{1,2,3} $R/lammps-solidrho1-s4821 $R/lammps-frozentop-s4821 \
    $R/floc-ref-s100{1,2} $R/floc-solidcont-s100{1,2} $R/floc-translating-s1001 $R/floc-solidcont+translating-s1001
$L/bin/python scripts/lammps/holes.py 5 50 $R/floc-{ref,solidcont}-s100{1,2}/snapshots
$L/bin/python scripts/lammps/holes.py 5 25 runs/lammps/probe/base runs/lammps/probe/solidrho1 $R/floc-{ref,solidcont}-s1001/snapshots
python3 scripts/lammps/probe.py lammps 'runs/lammps/probe/base/probe.*.dump'
$L/bin/python scripts/lammps/report.py
