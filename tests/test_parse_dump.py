"""orchestrator.parse dumps against real LAMMPS 2025 and LIGGGHTS 3.8.0 dumps
(tests/reference/fixtures/, written by tests/reference/make_parser_fixtures.py)."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.core.errors import ParseError
from orchestrator.readers.parse import atom_history, iter_dump, read_dump

D = Path(__file__).parent / "reference/fixtures/lammps-2025/dumps"
SORTED, UNSORTED_GZ, ATOM = D / "dump.lj.sorted", D / "dump.lj.unsorted.gz", D / "dump.lj.atom"
UNITS, TRI_ATOM, TRI_CUSTOM = (
    D / "dump.lj.units-time",
    D / "dump.lj.tri.atom",
    D / "dump.lj.tri.custom",
)
LIG = Path(__file__).parent / "reference/fixtures/liggghts-3.8.0/dump.liggghts.insert-two-runs.np2"
L = 6.7183847655300291  # the LJ box edge, as the dumps print it
XYZ_TOL = 5e-5  # "%g" keeps 6 digits: |x| <= 8.2 -> 5e-6, xs*L -> 3e-5


def by_id(df):
    return df.sort_values("id").reset_index(drop=True)


def test_sorted_custom_dump_by_hand():
    snaps = list(iter_dump(SORTED))
    assert [s.timestep for s in snaps] == [0, 20, 40, 60, 80, 100]
    assert {s.natoms for s in snaps} == {256}
    ts, n, box, atoms = snaps[0]  # unpacks like a tuple
    assert (ts, n, box.lo, box.hi, box.tilt) == (0, 256, (0, 0, 0), (L, L, L), None)
    assert box.boundary == ("pp", "pp", "pp")
    assert list(atoms.columns) == "id type x y z vx vy vz fx fy fz".split()
    assert atoms.iloc[1].tolist() == [
        2,
        1,
        0.839798,
        0.839798,
        0,
        -1.97306,
        2.18332,
        2.46567,
        2.88658e-15,
        3.64986e-15,
        -1.32394e-14,
    ]
    assert atoms["id"].dtype == np.int64 and atoms["x"].dtype == np.float64
    last = snaps[-1].atoms
    assert last.iloc[-1].tolist() == [
        256,
        1,
        4.846,
        5.60728,
        5.90516,
        1.01322,
        -0.133937,
        1.13856,
        28.0983,
        31.4372,
        26.1879,
    ]


def test_unsorted_gz_matches_sorted():
    a, b = list(iter_dump(SORTED)), list(iter_dump(UNSORTED_GZ))
    assert [s.timestep for s in a] == [s.timestep for s in b]
    assert not b[1].atoms["id"].is_monotonic_increasing  # 2 ranks, no sort: really unsorted
    for s, u in zip(a, b):
        pd.testing.assert_frame_equal(s.atoms[list(u.columns)], by_id(u.atoms))


def test_atom_style_scaled_coordinates_are_unscaled():
    custom, atom = list(iter_dump(SORTED)), list(iter_dump(ATOM))
    assert atom[0].columns == ("id", "type", "x", "y", "z")
    for c, a in zip(custom, atom):
        got = by_id(a.atoms)[["x", "y", "z"]].to_numpy()
        assert np.abs(got - c.atoms[["x", "y", "z"]].to_numpy()).max() < XYZ_TOL
    raw = next(iter_dump(ATOM, unscale=False))
    assert raw.columns == ("id", "type", "xs", "ys", "zs")


def test_triclinic_unscale():
    snaps = list(iter_dump(TRI_CUSTOM, unscale=False))
    box = snaps[0].box
    assert box.tilt == (1.5, 0.0, -0.7) and box.lo == (0, 0, 0)
    assert box.hi == pytest.approx((L, L, L))  # xhi_bound 8.218... minus max(0, xy, xz, xy+xz)
    for s in snaps:
        xyz = s.box.unscale(s.atoms[["xs", "ys", "zs"]].to_numpy())
        assert np.abs(xyz - s.atoms[["x", "y", "z"]].to_numpy()).max() < XYZ_TOL
    for a, c in zip(iter_dump(TRI_ATOM), snaps):
        assert (
            np.abs(
                by_id(a.atoms)[["x", "y", "z"]].to_numpy() - c.atoms[["x", "y", "z"]].to_numpy()
            ).max()
            < XYZ_TOL
        )


def test_units_and_time_items():
    snaps = list(iter_dump(UNITS))
    assert [s.time for s in snaps] == [0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert {s.units for s in snaps} == {"lj"}
    h = atom_history(UNITS, 7)
    assert list(h.columns) == ["timestep", "time", "id", "x", "y", "z"]
    assert h.iloc[-1].tolist() == [100, 0.5, 7, 2.37363, 0.153133, 0.986235]


def test_liggghts_dump_trailing_spaces_and_empty_snapshot():
    snaps = list(iter_dump(LIG))
    assert [s.natoms for s in snaps] == [0, 40, 72, 75, 75, 75]
    assert snaps[0].atoms.shape == (0, 12) and snaps[0].columns[-1] == "radius"
    assert snaps[-1].box.lo == (-0.02, -0.02, 0.0) and snaps[-1].box.hi == (0.02, 0.02, 0.06)
    assert (snaps[-1].atoms["radius"] == 0.0025).all()
    h = atom_history(LIG, 7, ["x", "y", "z", "vz"])
    assert h["timestep"].tolist() == [1000, 2000, 3000, 4000, 5000]  # absent at step 0
    assert h.iloc[-1].tolist() == [5000, -0.0105568, 0.00426944, 0.0333226, -0.59809]


@pytest.mark.parametrize("path", [SORTED, UNSORTED_GZ, ATOM, TRI_ATOM, LIG], ids=lambda p: p.name)
@pytest.mark.parametrize("atom_id", [1, 7, 128, 255, 256])
def test_atom_history_equals_full_parse(path, atom_id):
    full = read_dump(path)
    expect = full[full["id"] == atom_id].reset_index(drop=True)
    got = atom_history(path, atom_id)
    pd.testing.assert_frame_equal(got, expect, check_dtype=True)


def test_atom_history_by_hand_and_absent_atom():
    h = atom_history(SORTED, 7, ["x", "vz", "fz"])
    assert h.iloc[-1].tolist() == [100, 2.37363, -2.66767, -18.4741]
    assert len(atom_history(SORTED, 999)) == 0
    with pytest.raises(ParseError, match="no column"):
        atom_history(SORTED, 7, ["nope"])


def test_columns_as_array_and_threads():
    a = list(iter_dump(ATOM, ["id", "x"], as_array=True))
    assert a[0].columns == ("id", "x") and a[0].atoms.shape == (256, 2)
    assert a[0].atoms.dtype == np.float64
    one = [s.atoms for s in iter_dump(SORTED)]
    two = [s.atoms for s in iter_dump(SORTED, workers=2)]
    for x, y in zip(one, two, strict=True):
        pd.testing.assert_frame_equal(x, y)


@pytest.mark.parametrize("chunk", [64, 1000, 4099])
def test_tiny_read_chunks_change_nothing(chunk):
    ref = list(iter_dump(UNITS))
    got = list(iter_dump(UNITS, chunk_bytes=chunk))
    assert [s.timestep for s in got] == [s.timestep for s in ref]
    for s, r in zip(got, ref):
        pd.testing.assert_frame_equal(s.atoms, r.atoms)
    pd.testing.assert_frame_equal(
        atom_history(UNITS, 200, chunk_bytes=chunk), atom_history(UNITS, 200)
    )


def test_dump_cut_mid_line_drops_last_snapshot(tmp_path):
    text = SORTED.read_bytes()
    cut = tmp_path / "dump.cut"
    cut.write_bytes(text[: text.rindex(b"\n128 1 ") + 20])  # killed while writing step 100
    assert [s.timestep for s in iter_dump(cut)] == [0, 20, 40, 60, 80]
    assert atom_history(cut, 7)["timestep"].iloc[-1] == 80
    with pytest.raises(ParseError, match="incomplete"):
        list(iter_dump(cut, strict=True))
    gz = tmp_path / "dump.cut.gz"
    gz.write_bytes(gzip.compress(cut.read_bytes()))
    assert len(list(iter_dump(gz))) == 5


def test_gzip_stream_cut_mid_way(tmp_path):
    data = UNSORTED_GZ.read_bytes()
    cut = tmp_path / "dump.cut.gz"
    cut.write_bytes(data[: len(data) // 2])  # gzip writer killed: no end of stream
    snaps = list(iter_dump(cut))
    assert 1 <= len(snaps) < 6 and all(len(s.atoms) == 256 for s in snaps)


def test_corrupt_middle_snapshot_names_the_line(tmp_path):
    lines = SORTED.read_text().splitlines(keepends=True)
    del lines[300]  # one atom line of the step-20 snapshot
    bad = tmp_path / "dump.bad"
    bad.write_text("".join(lines))
    with pytest.raises(ParseError, match=r"line 266: timestep 20: 255 atom lines"):
        list(iter_dump(bad))


def test_missing_dump():
    with pytest.raises(ParseError, match="cannot open"):
        next(iter_dump(D / "dump.none"))
