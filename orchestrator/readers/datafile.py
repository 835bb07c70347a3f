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
        raise ParseError(
            f"{path}: Atoms rows have {ncol} columns; expected id type diameter density x y z"
        )
    arr = np.array([r[:7] for r in rows], dtype=float)
    return Atoms(
        arr[:, 0].astype(np.int64), arr[:, 1].astype(np.int64), arr[:, 2], arr[:, 3], arr[:, 4:7]
    )


ATOM_SECTIONS = ("Atoms", "Velocities")


def complete_atoms(path: Path | str) -> int:
    """The atom count of a data file written whole: its header's `N atoms`, with N rows in its Atoms
    and its Velocities section and a newline at its end (write_data writes both sections for
    atom_style sphere / granular). ParseError naming the file and what is missing when it was cut
    short (a full disk, a truncation)."""
    path = Path(path)
    try:
        text = path.read_text(errors="replace")
    except OSError as exc:
        raise ParseError(f"{path}: cannot read data file: {exc.strerror or exc}") from None
    natoms, section, counts = None, None, {}
    for line in text.splitlines():
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        words = s.split()
        if len(words) == 1 and words[0] in ATOM_SECTIONS + SECTION_HEADERS:
            section = words[0]
            counts[section] = 0
        elif section is not None:
            counts[section] += 1
        elif natoms is None and len(words) == 2 and words[1] == "atoms" and words[0].isdigit():
            natoms = int(words[0])
    if natoms is None:
        raise ParseError(f"{path}: no 'N atoms' header ({len(text)} bytes)")
    short = [
        f"{name} has {counts.get(name, 0)} of {natoms} rows"
        for name in ATOM_SECTIONS
        if counts.get(name, 0) != natoms
    ]
    if not text.endswith("\n"):
        short.append("its last line is cut")
    if short:
        raise ParseError(f"{path}: cut short ({len(text)} bytes): {'; '.join(short)}")
    return natoms
