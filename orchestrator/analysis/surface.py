"""The bed's surface: the mean height of the beads' top envelope over a disk about the axis.

The envelope of the beads at a point (x, y) is the height of the highest bead surface above it,

    h(x, y) = max_i [z_i + sqrt(r^2 - s_i^2)]  over the beads with s_i < r,

s_i the horizontal distance from (x, y) to bead i's centre. The local mean surface under the
intruder is the mean of h over the points of a square grid of spacing r (points (i r, j r) strictly
inside the disk of radius R about the axis; a point that no bead covers is left out):

    h_s = (1 / N) sum_k h(x_k, y_k).

Only the beads that can form the envelope take part: centres within R + r of the axis and above
the highest of them by no more than 6 r. The deck's surface release (release_surface.j2) computes
the same points and the same maximum in LAMMPS, so both agree on the same beads (tests).

The envelope does not depend on a choice of columns: the mean of the highest bead top in square
columns of side 2 r falls up to 2 r below it on a loose bed, where a column's highest bead is often
covered by a neighbour's cap. run/beds.py's bed_depth_m (the median over cells of side 4 r of the
highest bead top) lies above it (median_cell_top_m, for comparison).
"""

from __future__ import annotations

import math

import numpy as np

ENVELOPE_DEPTH_RADII = 6.0  # beads more than 6 r below the highest one cannot form the envelope
POINT_BLOCK = 200  # grid points per dense distance block


def envelope_points(disk_radius_m: float, spacing_m: float) -> np.ndarray:
    """The grid points (i s, j s) with (i^2 + j^2) s^2 < a^2, as an (n, 2) array, row by row."""
    n = int(math.floor(disk_radius_m / spacing_m))
    pts = [
        (i * spacing_m, j * spacing_m)
        for j in range(-n, n + 1)
        for i in range(-n, n + 1)
        if (i * i + j * j) * spacing_m**2 < disk_radius_m**2
    ]
    return np.array(pts, dtype=float).reshape(-1, 2)


def envelope_mean_m(
    xyz_m: np.ndarray, bead_radius_m: float, disk_radius_m: float, spacing_m: float | None = None
) -> tuple[float, int]:
    """(h_s [m], points covered) of the beads at `xyz_m` (n, 3) over the disk (module docstring);
    grid spacing r unless given; (nan, 0) when no bead lies near the disk."""
    r = float(bead_radius_m)
    x, y, z = np.asarray(xyz_m, dtype=float).reshape(-1, 3).T
    near = x * x + y * y < (disk_radius_m + r) ** 2
    if not np.any(near):
        return math.nan, 0
    keep = near & (z > z[near].max() - ENVELOPE_DEPTH_RADII * r)
    bx, by, bz = x[keep], y[keep], z[keep]
    pts = envelope_points(disk_radius_m, spacing_m if spacing_m is not None else r)
    tops = []
    for k in range(0, len(pts), POINT_BLOCK):
        p = pts[k : k + POINT_BLOCK]
        s2 = (p[:, :1] - bx[None, :]) ** 2 + (p[:, 1:] - by[None, :]) ** 2
        h = np.where(s2 < r * r, bz[None, :] + np.sqrt(np.abs(r * r - s2)), -np.inf).max(axis=1)
        tops.append(h[np.isfinite(h)])
    h = np.concatenate(tops) if tops else np.array([])
    return (float(h.mean()), int(h.size)) if h.size else (math.nan, 0)


def median_cell_top_m(xyz_m: np.ndarray, bead_radius_m: float, inside_radius_m: float) -> float:
    """The bed's surface as run/beds.py gives it (bed_depth_m): the median over square cells of side
    4 r, centres within inside_radius_m of the axis, of the highest bead top (nan without beads)."""
    r = float(bead_radius_m)
    x, y, z = np.asarray(xyz_m, dtype=float).reshape(-1, 3).T
    inside = np.hypot(x, y) < inside_radius_m
    if not np.any(inside):
        return math.nan
    cells = np.stack([np.floor(x[inside] / (4 * r)), np.floor(y[inside] / (4 * r))], axis=1)
    _, col = np.unique(cells.astype(np.int64), axis=0, return_inverse=True)
    tops = np.full(col.max() + 1, -np.inf)
    np.maximum.at(tops, col.ravel(), z[inside] + r)
    return float(np.median(tops))
