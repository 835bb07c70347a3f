"""The packing fraction of a bed's core, two ways: counted bead centres and solid volume.

The core is the cylinder of radius lambda - 3 r about the axis, from 3 r above the floor to 3 r
below the surface. Two estimators of its packing fraction:

- centres: phi_c = N_core V_b / V_core, with N_core the beads whose centre lies in the core and
  V_b = 4/3 pi r^3. Next to an ordered wall it is biased: the wall's second layer sits just outside
  the core's boundary, so beads half inside it are not counted (docs/scenes.md).
- volume: phi_v = sum_i V(B_i intersect core) / V_core, the solid volume inside the core. Each
  bead's share is integrated over height, a slice at height z being the lens where the bead's disc
  (radius a(z) = sqrt(r^2 - (z - z_i)^2), centre at distance rho_i from the axis) meets the core's
  disc (radius R_c):

      V_i = integral_{max(lo, z_i - r)}^{min(hi, z_i + r)} A_lens(a(z), R_c, rho_i) dz

  by Gauss-Legendre quadrature in z - z_i = r sin(theta) (smooth at the poles). Beads wholly inside
  count V_b, beads wholly outside nothing; only the ones cut by the core's boundary are integrated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

QUADRATURE_NODES = 48
"""Gauss-Legendre nodes per cut bead: at most 3e-5 of a bead's volume off the converged value
(measured over cuts by the core's side and end together, tests/test_bed_core.py)."""


@dataclass(frozen=True)
class CorePacking:
    """Packing of the core by both estimators, with the core's size."""

    centres: float
    volume: float
    core_radius_m: float
    core_height_m: float


def lens_area_m2(a: np.ndarray, core_radius_m: float, d: np.ndarray) -> np.ndarray:
    """Area of the intersection of a disc of radius a and a disc of radius R_c, centres d apart:

        A = a^2 acos((d^2 + a^2 - R_c^2) / (2 d a)) + R_c^2 acos((d^2 + R_c^2 - a^2) / (2 d R_c))
            - 1/2 sqrt((-d + a + R_c)(d + a - R_c)(d - a + R_c)(d + a + R_c))

    (pi min(a, R_c)^2 when one disc holds the other, 0 when they are apart)."""
    R = core_radius_m
    a = np.asarray(a, dtype=float)
    d = np.broadcast_to(np.asarray(d, dtype=float), a.shape)
    out = np.zeros_like(a)
    inside = d <= np.abs(R - a)
    out[inside] = math.pi * np.minimum(a[inside], R) ** 2
    cut = ~inside & (d < R + a) & (a > 0)
    ac, dc = a[cut], d[cut]
    c1 = np.clip((dc**2 + ac**2 - R**2) / (2 * dc * ac), -1.0, 1.0)
    c2 = np.clip((dc**2 + R**2 - ac**2) / (2 * dc * R), -1.0, 1.0)
    k = (-dc + ac + R) * (dc + ac - R) * (dc - ac + R) * (dc + ac + R)
    out[cut] = ac**2 * np.arccos(c1) + R**2 * np.arccos(c2) - 0.5 * np.sqrt(np.clip(k, 0.0, None))
    return out


def sphere_in_core_m3(
    rho_m: np.ndarray,
    z_m: np.ndarray,
    radius_m: float,
    core_radius_m: float,
    lo_m: float,
    hi_m: float,
    nodes: int = QUADRATURE_NODES,
) -> np.ndarray:
    """V(B_i intersect core) for spheres of radius r centred at (rho_i, z_i): the integral above,
    with z = z_i + r sin(theta), dz = r cos(theta) dtheta, theta over the part of [-pi/2, pi/2]
    inside [lo, hi]."""
    r = radius_m
    rho = np.atleast_1d(np.asarray(rho_m, dtype=float))
    z = np.atleast_1d(np.asarray(z_m, dtype=float))
    t_lo = np.arcsin(np.clip((lo_m - z) / r, -1.0, 1.0))
    t_hi = np.arcsin(np.clip((hi_m - z) / r, -1.0, 1.0))
    x, w = np.polynomial.legendre.leggauss(nodes)
    half = 0.5 * (t_hi - t_lo)
    theta = (0.5 * (t_hi + t_lo))[:, None] + half[:, None] * x[None, :]
    a = r * np.cos(theta)
    area = lens_area_m2(a, core_radius_m, np.repeat(rho[:, None], nodes, axis=1))
    return (area * r * np.cos(theta) * w[None, :]).sum(axis=1) * half


def core_packing(
    xyz_m: np.ndarray, radius_m: float, core_radius_m: float, lo_m: float, hi_m: float
) -> CorePacking:
    """Packing fraction of the core (radius R_c about the axis, heights lo to hi) by bead centres
    and by solid volume (module docstring), for equal beads of radius r at `xyz_m` (n, 3)."""
    r = radius_m
    x, y, z = np.asarray(xyz_m, dtype=float).T
    rho = np.hypot(x, y)
    v_core = math.pi * core_radius_m**2 * (hi_m - lo_m)
    v_bead = 4.0 / 3.0 * math.pi * r**3
    n_centres = np.count_nonzero((rho < core_radius_m) & (z > lo_m) & (z < hi_m))
    whole = (rho + r <= core_radius_m) & (z - r >= lo_m) & (z + r <= hi_m)
    near = ~whole & (rho - r < core_radius_m) & (z + r > lo_m) & (z - r < hi_m)
    v_solid = np.count_nonzero(whole) * v_bead
    if np.any(near):
        v_solid += float(sphere_in_core_m3(rho[near], z[near], r, core_radius_m, lo_m, hi_m).sum())
    return CorePacking(n_centres * v_bead / v_core, v_solid / v_core, core_radius_m, hi_m - lo_m)
