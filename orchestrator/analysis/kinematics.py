"""Trajectory -> sink kinematics: t_sink, z_sink, v_max, a extremes, a/g_eff against z.

A trajectory is a table (pandas DataFrame or CSV path) with columns, SI units, positive DOWN:

    t_s      time since release [s]
    z_m      penetration of the intruder's lowest point below the free surface [m], 0 at release
    v_m_s    velocity [m/s]
    a_m_s2   acceleration [m/s^2], from the contact force: noisy (DEM force fluctuations)

Every threshold is scaled with g_eff so that one rule works from 0.01 g to 10 g: with a length L
(default: the deepest z reached), speeds scale as sqrt(g_eff L) and times as sqrt(L/g_eff) - the
scales of Eq. 2, whose trajectories at different g_eff collapse in (z/L, v/sqrt(gL), t sqrt(g/L)).
The rules are documented here and in docs/physics.md.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, Union

import numpy as np
import pandas as pd

from orchestrator.core.errors import FitError, SpecError
from orchestrator.core.io import clean_json as jsonable  # noqa: F401 (used by fit and stats)
from orchestrator.scene.derived import REST_HOLD_FRAC, REST_V_FRAC

COLUMNS = ("t_s", "z_m", "v_m_s", "a_m_s2")
V_FRAC = REST_V_FRAC  # rest: |v| <= V_FRAC * sqrt(g L) ... (the sink deck's stop rule uses
HOLD_FRAC = REST_HOLD_FRAC  # ... for HOLD_FRAC * sqrt(L / g)      the same two: scene/derived.py)
DEPTH_FRAC = 0.02  # t_sink: first stop of v within DEPTH_FRAC * L of the resting depth
SMOOTH_FRAC = 0.05  # a is smoothed over SMOOTH_FRAC * sqrt(L / g) for its extremes
ON_FRAC = 0.1  # penetration phase: from v >= ON_FRAC * v_max ...
OFF_FRAC = 0.1  # ... to the last sample before v < OFF_FRAC * v_max after the peak

Trajectory = Union[pd.DataFrame, str, "os.PathLike[str]"]


def positive(name: str, value: Any) -> float:
    """value as float, SpecError (naming it) unless finite and > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise SpecError(
            f"{name} = {value!r} must be finite and > 0", path=name, value=value, valid="> 0"
        )
    return x


def load_trajectory(source: Trajectory) -> pd.DataFrame:
    """Validated copy of a trajectory (DataFrame or CSV path): the four columns as float,
    at least 3 rows, all finite, t strictly increasing. SpecError names the column or row."""
    if isinstance(source, pd.DataFrame):
        df, where = source, "trajectory"
    else:
        where = os.fspath(source)
        try:
            df = pd.read_csv(where)
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
            raise SpecError(f"cannot read trajectory {where}: {exc}", path=where) from exc
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise SpecError(
            f"{where}: missing column(s) {', '.join(missing)}; need {', '.join(COLUMNS)}",
            path=missing[0],
            valid=", ".join(COLUMNS),
        )
    try:
        out = df.loc[:, list(COLUMNS)].astype(float).reset_index(drop=True)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"{where}: non-numeric values ({exc})", path=where) from exc
    if len(out) < 3:
        raise SpecError(f"{where}: {len(out)} rows, need at least 3", path=where, value=len(out))
    bad = ~np.isfinite(out.to_numpy())
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise SpecError(
            f"{where}: non-finite {COLUMNS[col]} at row {row}",
            path=COLUMNS[col],
            value=out.iat[row, col],
            valid="finite",
        )
    dt = np.diff(out["t_s"].to_numpy())
    if np.any(dt <= 0):
        row = int(np.argmax(dt <= 0)) + 1
        raise SpecError(
            f"{where}: t_s not strictly increasing at row {row}",
            path="t_s",
            value=float(out["t_s"].iat[row]),
            valid="strictly increasing",
        )
    return out


def _scales(df: pd.DataFrame, g: float, length_scale_m: float | None) -> tuple[float, float, float]:
    """(L [m], v_threshold [m/s], t_hold [s]) of the stop rule."""
    if length_scale_m is None:
        L = float(df["z_m"].max())
        if not L > 0:
            raise FitError("trajectory never penetrates (max z_m <= 0): no length scale")
    else:
        L = positive("length_scale_m", length_scale_m)
    return L, V_FRAC * math.sqrt(g * L), HOLD_FRAC * math.sqrt(L / g)


def _find_stop(t: np.ndarray, v: np.ndarray, v_thr: float, t_hold: float) -> tuple[int | None, int]:
    """(index of the first sample of the rest window or None, index of the peak speed).

    Only the first sample of each run of slow samples (|v| <= v_thr) after the peak can start a
    rest window: a later start in the same run sees the same end, t_hold later."""
    i_pk = int(np.argmax(v))
    if not v[i_pk] > v_thr:
        raise FitError(
            f"peak speed {v[i_pk]:.3g} m/s never exceeds the rest threshold "
            f"{v_thr:.3g} m/s: the intruder did not sink"
        )
    fast = np.abs(v) > v_thr
    fast_idx = np.flatnonzero(fast)
    slow = ~fast
    starts = np.flatnonzero(slow[1:] & fast[:-1]) + 1
    for s in starts[starts > i_pk]:
        k = int(np.searchsorted(fast_idx, s))
        if k < fast_idx.size:
            if t[fast_idx[k]] > t[s] + t_hold:
                return int(s), i_pk
        else:
            return (int(s) if t[-1] >= t[s] + t_hold else None), i_pk
    return None, i_pk


def came_to_rest(
    traj: Trajectory, g_eff_m_s2: float, *, length_scale_m: float | None = None
) -> bool:
    """True if the trajectory comes to rest by the stop rule of sink_kinematics (same thresholds);
    False for runs that end still moving or end before the hold time could be verified."""
    df = load_trajectory(traj)
    g = positive("g_eff_m_s2", g_eff_m_s2)
    _, v_thr, t_hold = _scales(df, g, length_scale_m)
    i_rest, _ = _find_stop(df["t_s"].to_numpy(), df["v_m_s"].to_numpy(), v_thr, t_hold)
    return i_rest is not None


@dataclass(frozen=True)
class SinkKinematics:
    """Sink kinematics of one trajectory; t_sink_s, z_sink_m are None if it never came to rest."""

    at_rest: bool
    t_sink_s: float | None
    z_sink_m: float | None
    z_rest_m: float | None  # median z over the hold window (the resting depth)
    v_max_m_s: float
    t_v_max_s: float
    a_peak_m_s2: float  # largest smoothed a (downward), release to stop
    a_min_m_s2: float  # smallest smoothed a (peak deceleration, < 0), release to stop
    z_max_m: float
    z_final_m: float
    g_eff_m_s2: float
    length_scale_m: float
    v_threshold_m_s: float
    t_hold_s: float
    n_samples: int

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def _crossing(t0: float, t1: float, y0: float, y1: float, level: float) -> float:
    """Linear-interpolation time where y crosses level between (t0, y0) and (t1, y1)."""
    return t1 if y0 == y1 else t0 + (y0 - level) / (y0 - y1) * (t1 - t0)


def _arrival(t: np.ndarray, z: np.ndarray, v: np.ndarray, k: int, i_pk: int) -> tuple[float, float]:
    """(t, z) where v reaches 0 between samples k-1 (v > 0) and k (v <= 0)."""
    tc = _crossing(t[k - 1], t[k], v[k - 1], v[k], 0.0)
    if k - 2 >= i_pk and v[k - 2] > v[k - 1]:  # extend the approach (arrest/rebound after)
        t_ext = _crossing(t[k - 2], t[k - 1], v[k - 2], v[k - 1], 0.0)
        tc = t_ext if t_ext <= t[k] else tc
    return tc, float(z[k - 1] + 0.5 * v[k - 1] * (tc - t[k - 1]))  # v linear to 0: trapezoid


def _smoothed_acceleration(t: np.ndarray, a: np.ndarray, width_s: float) -> np.ndarray:
    """a [m/s^2] after a centred moving average over width_s [s] (unchanged if too short)."""
    w = max(1, int(round(width_s / float(np.median(np.diff(t))))))
    if a.size < w:
        return a
    cs = np.concatenate(([0.0], np.cumsum(a)))
    return (cs[w:] - cs[:-w]) / w


def _sink_point(
    t: np.ndarray,
    z: np.ndarray,
    v: np.ndarray,
    i_rest: int,
    i_pk: int,
    v_thr: float,
    t_hold: float,
    L: float,
) -> tuple[float, float, float]:
    """(t_sink [s], z_sink [m], z_rest [m]) of a run at rest: steps 2 and 3 of sink_kinematics."""
    i_hold = int(np.searchsorted(t, t[i_rest] + t_hold, side="right"))
    z_rest = float(np.median(z[i_rest:i_hold]))
    ks = np.flatnonzero((v[i_pk : i_hold - 1] > 0) & (v[i_pk + 1 : i_hold] <= 0)) + i_pk + 1
    for k in ks:
        tc, zc = _arrival(t, z, v, int(k), i_pk)
        if zc >= z_rest - DEPTH_FRAC * L:
            return tc, zc, z_rest
    j = int(np.flatnonzero(v[:i_rest] > v_thr)[-1])  # exists: v[i_pk] > v_thr
    t_sink = _crossing(t[j], t[j + 1], v[j], v[j + 1], v_thr)
    return t_sink, float(np.interp(t_sink, t, z)), z_rest


def sink_kinematics(
    traj: Trajectory, g_eff_m_s2: float, *, length_scale_m: float | None = None
) -> SinkKinematics:
    """t_sink, z_sink, v_max, a extremes of a trajectory at effective gravity g_eff [m/s^2].

    Stop rule (L [m] = length_scale_m, default max z; g = g_eff):
      v_thr = 0.02 sqrt(g L) [m/s], t_hold = 0.25 sqrt(L/g) [s], delta = 0.02 L [m].
      1. rest: the first sample after the peak speed from which |v| <= v_thr for t_hold; the record
         must extend t_hold past it, else the run has not (verifiably) come to rest. A pause
         shorter than t_hold (stick-slip) is no rest. z_rest = median z over that window.
      2. t_sink: the first downward zero crossing of v (v > 0 then v <= 0) after the peak at which
         the intruder is within delta of z_rest - its arrival; a stall higher up is not the stop,
         and a rebound oscillation after the arrival does not move t_sink. The crossing time is
         the straight line through the two samples before it (the approach) extended to v = 0 if
         that falls before the next sample (so neither a sudden arrest nor a rebound after it
         biases it), else linear interpolation across the crossing. If v never reaches 0 (creep
         below v_thr), t_sink is the last downward crossing of v_thr before the rest.
      3. z_sink = z at t_sink: z of the last sample before the crossing plus the trapezoid of v
         (falling linearly to 0). z_final_m is the last z of the record.
    a_peak / a_min: extremes of a (noisy) after a centred moving average over 0.05 sqrt(L/g),
    over [0, t_sink] (whole record if not at rest).
    """
    df = load_trajectory(traj)
    g = positive("g_eff_m_s2", g_eff_m_s2)
    L, v_thr, t_hold = _scales(df, g, length_scale_m)
    t, z, v, a = (df[c].to_numpy() for c in COLUMNS)
    i_rest, i_pk = _find_stop(t, v, v_thr, t_hold)
    t_sink = z_sink = z_rest = None
    i_end = t.size
    if i_rest is not None:
        t_sink, z_sink, z_rest = _sink_point(t, z, v, i_rest, i_pk, v_thr, t_hold, L)
        i_end = int(np.searchsorted(t, t_sink, side="right"))
    seg = _smoothed_acceleration(t, a[: max(i_end, 1)], SMOOTH_FRAC * math.sqrt(L / g))
    return SinkKinematics(
        i_rest is not None,
        t_sink,
        z_sink,
        z_rest,
        float(v[i_pk]),
        float(t[i_pk]),
        float(seg.max()),
        float(seg.min()),
        float(z.max()),
        float(z[-1]),
        g,
        L,
        v_thr,
        t_hold,
        int(t.size),
    )


@dataclass(frozen=True)
class PenetrationWindow:
    """Samples [i_start, i_end) of the penetration phase (where Eq. 2 is fitted)."""

    i_start: int
    i_end: int
    t_start_s: float
    t_end_s: float
    z_start_m: float
    z_end_m: float
    v_max_m_s: float

    @property
    def n_points(self) -> int:
        return self.i_end - self.i_start

    def to_dict(self) -> dict[str, Any]:
        d = {k: jsonable(v) for k, v in self.__dict__.items()}
        d["n_points"] = self.n_points
        return d


def penetration_window(
    traj: Trajectory, *, on_frac: float = ON_FRAC, off_frac: float = OFF_FRAC
) -> PenetrationWindow:
    """Penetration phase: from the first sample with v >= on_frac v_max to the last sample before
    v first falls below off_frac v_max after the peak (to the end of the record if it never does).

    This cuts the release transient (small v) and the final arrest (the jump of a to ~0 and the
    jamming oscillation). v_max scales as sqrt(g L) (Eq. 4), so the cut is the same depth window
    z/L at every g_eff. FitError if the window holds fewer than 5 samples.
    """
    df = load_trajectory(traj)
    if not (0 < on_frac < 1 and 0 < off_frac < 1):
        raise SpecError(
            f"on_frac = {on_frac}, off_frac = {off_frac} must lie in (0, 1)",
            path="on_frac" if not 0 < on_frac < 1 else "off_frac",
            valid="(0, 1)",
        )
    t, z, v = (df[c].to_numpy() for c in COLUMNS[:3])
    i_pk = int(np.argmax(v))
    v_max = float(v[i_pk])
    if not v_max > 0:
        raise FitError("no penetration phase: v_m_s is never positive")
    i0 = int(np.argmax(v >= on_frac * v_max))
    slow = np.flatnonzero(v[i_pk:] < off_frac * v_max)
    i1 = i_pk + int(slow[0]) if slow.size else t.size
    if i1 - i0 < 5:
        raise FitError(
            f"penetration phase has {i1 - i0} samples (need >= 5): the sampling is too "
            f"coarse for this run (dt = {np.median(np.diff(t)):.3g} s)"
        )
    return PenetrationWindow(
        i0, i1, float(t[i0]), float(t[i1 - 1]), float(z[i0]), float(z[i1 - 1]), v_max
    )


def a_over_g_vs_z(
    traj: Trajectory, g_eff_m_s2: float, *, on_frac: float = ON_FRAC, off_frac: float = OFF_FRAC
) -> pd.DataFrame:
    """Table t_s, z_m, a_over_g (= a/g_eff [1], the collapse of Fig. 2D / Eq. 2: a/g =
    1 - c (1 - exp(-z/lambda))) and in_window (True inside the penetration phase; all False
    when there is no usable window)."""
    df = load_trajectory(traj)
    g = positive("g_eff_m_s2", g_eff_m_s2)
    inside = np.zeros(len(df), dtype=bool)
    try:
        w = penetration_window(df, on_frac=on_frac, off_frac=off_frac)
        inside[w.i_start : w.i_end] = True
    except FitError:
        pass  # no usable window: all False
    return pd.DataFrame(
        {"t_s": df["t_s"], "z_m": df["z_m"], "a_over_g": df["a_m_s2"] / g, "in_window": inside}
    )


ACCEL_MODES = ("sampled", "interval_mean")


def interval_mean_acceleration(traj: Trajectory) -> pd.DataFrame:
    """The acceleration averaged over each output interval, without aliasing.

    a_mean_i = (v_{i+1} - v_i) / (t_{i+1} - t_i) [m/s^2] is exactly the time average of the
    force / m over [t_i, t_{i+1}] (velocity Verlet: the trapezoid sum of the force over every
    engine step in the interval), whereas the `a_m_s2` column samples the force at one step per
    interval and so aliases contact noise above the Nyquist frequency into a(z). The table has one
    row per interval at its midpoint: t_s, z_m, v_m_s (means of the two ends, O(dt^2) accurate)
    and a_m_s2 = a_mean. Same columns as a trajectory, one row fewer.
    """
    df = load_trajectory(traj)
    t, z, v = (df[c].to_numpy() for c in COLUMNS[:3])
    return pd.DataFrame(
        {
            "t_s": 0.5 * (t[1:] + t[:-1]),
            "z_m": 0.5 * (z[1:] + z[:-1]),
            "v_m_s": 0.5 * (v[1:] + v[:-1]),
            "a_m_s2": np.diff(v) / np.diff(t),
        }
    )


def acceleration_table(traj: Trajectory, accel: str = "sampled") -> pd.DataFrame:
    """The trajectory with a_m_s2 as sampled ('sampled') or averaged over each output interval
    ('interval_mean', see interval_mean_acceleration). SpecError for another mode."""
    if accel == "sampled":
        return load_trajectory(traj)
    if accel == "interval_mean":
        return interval_mean_acceleration(traj)
    raise SpecError(
        f"accel = {accel!r} is not a known acceleration mode",
        path="accel",
        value=accel,
        valid=" | ".join(ACCEL_MODES),
    )
