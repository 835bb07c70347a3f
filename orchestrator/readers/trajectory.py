"""The intruder's output of a sink run (traj.raw) read into the trajectory table
(trajectory.csv)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from orchestrator.core.errors import EngineError

if TYPE_CHECKING:
    import pandas as pd

TRAJ_COLUMNS = ["t_s", "z_m", "v_m_s", "a_m_s2"]


def raw_to_trajectory(raw_path: Path, mass_kg: float) -> tuple["pd.DataFrame", float]:
    """traj.raw (step t_rel zc vz fz) -> trajectory (t_s, z_m, v_m_s, a_m_s2), down positive.

    z = zc(0) - zc(t): the intruder's lowest point below its release height, which is the free
    surface under it; v = -vz; a = -fz / m from the total force on the intruder (contacts +
    gravity), not from differencing positions.
    """
    import pandas as pd

    raw = np.loadtxt(raw_path, comments="#", ndmin=2)
    if raw.size == 0:
        raise EngineError(f"{raw_path}: no intruder output")
    _, idx = np.unique(raw[:, 0], return_index=True)  # a resumed run may repeat a step
    raw = raw[np.sort(idx)]
    zc0 = raw[0, 2]
    df = pd.DataFrame(
        {
            "t_s": raw[:, 1],
            "z_m": zc0 - raw[:, 2],
            "v_m_s": -raw[:, 3],
            "a_m_s2": -raw[:, 4] / mass_kg,
        }
    )
    return df, float(zc0)
