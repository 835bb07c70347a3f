"""LAMMPS (the PyPI wheel): `pair_style granular` with every parameter of the paper's model.
backend.py is its entry in the registry; process.py and worker.py run its decks."""
