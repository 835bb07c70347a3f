"""Read the Atoms section of a LAMMPS / LIGGGHTS data file (write_data) into numpy arrays.

Pure I/O, no physics. atom_style sphere / granular rows are
``id type diameter density x y z [ix iy iz]``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.core.errors import ParseError


@dataclass
class Atoms:
    id: np.ndarray
    type: np.ndarray
    diameter_m: np.ndarray
    density_kg_m3: np.ndarray
    xyz_m: np.ndarray  # (n, 3)


SECTION_HEADERS = ("Velocities", "Bonds", "Angles", "Ellipsoids", "Lines", "Triangles", "Bodies")


def read_atoms(path: Path | str) -> Atoms:
    path = Path(path)
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError as exc:
        raise ParseError(f"{path}: cannot read data file: {exc}") from None
    start = None
    natoms = None
    for i, line in enumerate(lines):
        s = line.strip()
        if s.endswith(" atoms") and natoms is None:
            try:
                natoms = int(s.split()[0])
            except ValueError:
                pass
        if s.startswith("Atoms"):
            start = i + 1
            break
    if start is None or natoms is None:
        raise ParseError(f"{path}: no 'N atoms' header or 'Atoms' section")
    rows = []
    for line in lines[start:]:
        s = line.split("#", 1)[0].strip()
        if not s:
            if rows:
                break
            continue
        if s.split()[0] in SECTION_HEADERS:
            break
        rows.append(s.split())
    if len(rows) != natoms:
        raise ParseError(f"{path}: header says {natoms} atoms, Atoms section has {len(rows)} rows")
    ncol = len(rows[0])
    if ncol < 7:
        raise ParseError(f"{path}: Atoms rows have {ncol} columns; expected id type diameter density x y z")
    arr = np.array([r[:7] for r in rows], dtype=float)
    return Atoms(arr[:, 0].astype(np.int64), arr[:, 1].astype(np.int64), arr[:, 2], arr[:, 3], arr[:, 4:7])
