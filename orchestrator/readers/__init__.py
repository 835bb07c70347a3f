"""Readers: the only code that reads engine output: logs (thermo, markers, errors, loop and
neighbour lines), dumps, LAMMPS data files and traj.raw; every regular expression over them; no
physics.
"""
