"""Readers: the only code that reads engine output (logs, markers, dumps, data files, traj.raw);
every regular expression over them; no physics.
"""
