#!/usr/bin/env python3
"""Runs in.clusters with the top wall's particles frozen in place while carrying U (the
`frozentop 1` branch of in.couette_fixed: fix sph/stationary), which floc's reference settings
assume the LAMMPS cell does (it does not: fix sph moves them; docs/lammps.md). fix
sph/stationary never sets the SPH velocity `vest` the pair styles read, so this driver sets it
to U once before the run (nothing changes it after). Arguments as lmp's: -var NAME VALUE ...
-log FILE; run from a folder holding in.couette_fixed and in.clusters_post.
Needs LD_LIBRARY_PATH=.lmp/lib (the venv's MPI), as lmp does."""
import sys

from lammps import lammps

args = sys.argv[1:]
if "-screen" not in args:
    args += ["-screen", "none"]
args += ["-var", "frozentop", "1"]
lmp = lammps(cmdargs=args)
lmp.file("in.couette_fixed")
u = lmp.extract_variable("U")
vest = lmp.numpy.extract_atom("vest")
kind = lmp.numpy.extract_atom("type")
n = lmp.extract_global("nlocal")
top = kind[:n] == 3
vest[:n][top, 0] = u
vest[:n][top, 1] = 0.0
vest[:n][top, 2] = 0.0
lmp.command(f'print "run_frozen: vest of {int(top.sum())} top-wall particles set to U = {u}"')
lmp.file("in.clusters_post")
v = lmp.numpy.extract_atom("vest")
kind = lmp.numpy.extract_atom("type")
n = lmp.extract_global("nlocal")
x = lmp.numpy.extract_atom("x")
top = kind[:n] == 3
lmp.command(f'print "run_frozen: after the run the top wall vest_x spans {v[:n][top, 0].min()} .. {v[:n][top, 0].max()}"')
lmp.close()
