"""A run section's thermo output -> one pandas table (log.py reads the sections): float64 columns,
counting keywords (Step, Atoms, ...) as int64."""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

_SMALL_TABLE = 200  # rows; larger tables go to pandas' C reader
# thermo keywords that count things; every other column is float64 even if all its values print as
# integers (an all-zero E_mol, a KinEng of "-0" once every atom is lost)
_INT_KEYWORDS = {
    "Step",
    "Elapsed",
    "Elaplong",
    "Atoms",
    "Nbuild",
    "Ndanger",
    "Bonds",
    "Angles",
    "Dihedrals",
    "Impropers",
}


def thermo_table(r) -> pd.DataFrame:
    """The thermo table of run section `r` (its style, columns and either its row lines or, for
    `multi`, its records): float64 columns, counting keywords as int64 when every value is whole;
    a repeated column name gets its position as suffix (`Step.1`)."""
    import pandas as pd  # on first use: `sinkdem run` follows the log without loading pandas

    cols = list(r.columns)
    for i, c in enumerate(cols):  # `thermo_style custom step step` is legal
        if cols.index(c) != i:
            cols[i] = f"{c}.{i}"
    if r.style == "multi":
        df = pd.DataFrame.from_records(r.records, columns=cols or None)
        for c in df.columns:
            if c in _INT_KEYWORDS and len(df) and df[c].notna().all() and (df[c] % 1 == 0).all():
                df[c] = df[c].astype("int64")
    elif not r.rows:
        df = pd.DataFrame({c: pd.Series(dtype="float64") for c in cols})
    else:
        import numpy as np

        if len(r.rows) <= _SMALL_TABLE:
            # a few rows (most run sections): float() per cell is quicker than a read_csv call,
            # whose fixed cost dominates logs of many short runs
            arr = np.array([row.split() for row in r.rows], dtype="float64")
        else:
            arr = pd.read_csv(
                io.StringIO("\n".join(r.rows)), sep=r"\s+", header=None, engine="c", dtype="float64"
            ).to_numpy()
        data = {}
        for i, c in enumerate(cols):
            v = arr[:, i]
            if c in _INT_KEYWORDS and np.isfinite(v).all() and (v % 1 == 0).all():
                v = v.astype("int64")
            data[c] = v
        df = pd.DataFrame(data, copy=False)
    return df
