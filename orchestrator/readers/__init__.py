"""Readers: the only code that reads engine output files: logs (thermo, markers, errors),
dumps and LAMMPS data files; pure I/O, no physics.
"""
