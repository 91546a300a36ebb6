#!/usr/bin/env bash
# Creates scripts/lammps/.lmp (a Python venv, gitignored) holding LAMMPS 2025 from PyPI
# (SPH + GRANULAR packages, with its MPI library), numpy and matplotlib. Idempotent: a venv
# whose lmp binary runs is kept as it is.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.lmp"
py="${PYTHON:-python3}"
if [ -x "$venv/bin/lmp" ] && LD_LIBRARY_PATH="$venv/lib" "$venv/bin/lmp" -h >/dev/null 2>&1; then
    echo "setup: $venv already holds a working lmp"
else
    [ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
    "$venv/bin/pip" install --quiet --upgrade pip
    "$venv/bin/pip" install --quiet lammps mpich numpy
fi
"$venv/bin/python" -c 'import matplotlib' 2>/dev/null || "$venv/bin/pip" install --quiet matplotlib
LD_LIBRARY_PATH="$venv/lib" "$venv/bin/lmp" -h | sed -n '/^Large-scale/,/^$/p;/Installed packages/,/^$/p' | head -n 20
