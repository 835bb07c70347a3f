"""`sinkdem snapshot`: slices through the axis, and the opt-in snapshot at the end of the sink.

The option (output.snapshot_at_rest, output.contact_forces) must leave every existing run id, bed
key and deck as it was; a slice must draw the intruder where the run left it: on a real ci run the
drawn centre is checked against result.json (release height minus the sink depth).
"""

import gzip
import json
import struct

import numpy as np
import pytest

from helpers import sinkdem
from orchestrator import scene as S
from orchestrator.core.errors import RenderError, SpecError
from orchestrator.decks.render import render_scene, shipped_dir
from orchestrator.run.snapshot import campaign_rest_slices, load_run, rest_frame, snapshot

OPT = ["output.snapshot_at_rest=true"]
CONTACTS = ["output.contact_forces=true"]


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


# ------------------------------------------------------------------ the option and hash stability


def test_option_off_keeps_every_hash_and_deck():
    for name in S.preset_names():
        plain = S.load_scene(name)
        off = S.load_scene(
            name, sets=["output.snapshot_at_rest=false", "output.contact_forces=false"]
        )
        on = S.load_scene(name, sets=CONTACTS)
        assert "snapshot_at_rest" not in S.scene_dict(plain)["output"]
        assert "contact_forces" not in S.scene_dict(plain)["output"]
        for backend in ("lammps", "liggghts"):
            assert S.spec_hash(off, backend) == S.spec_hash(plain, backend)
            assert S.bed_key(on, backend) == S.bed_key(plain, backend)  # the same bed
        assert S.spec_hash(on) != S.spec_hash(plain)
        assert S.spec_hash(S.load_scene(name, sets=OPT)) not in (
            S.spec_hash(on),
            S.spec_hash(plain),
        )
        assert render_scene(off, "sink").text == render_scene(plain, "sink").text
        assert "write_dump" not in render_scene(plain, "sink").text


def test_opt_in_template_counts_only_for_scenes_that_use_it(tmp_path):
    """An edited sink_rest.in.j2 gives new ids to scenes with the option, none to the others."""
    (tmp_path / "lammps").mkdir()
    src = shipped_dir() / "lammps" / "sink_rest.in.j2"
    (tmp_path / "lammps" / "sink_rest.in.j2").write_text(src.read_text() + "# edited\n")
    plain, on = S.load_scene("ci"), S.load_scene("ci", sets=OPT)
    assert S.spec_hash(plain, "lammps", tmp_path) == S.spec_hash(plain, "lammps")
    assert S.spec_hash(on, "lammps", tmp_path) != S.spec_hash(on, "lammps")


def test_deck_with_the_option_is_the_sink_deck_then_the_snapshot():
    plain = render_scene(S.load_scene("ci"), "sink").text
    deck = render_scene(S.load_scene("ci", sets=CONTACTS), "sink").text
    body = lambda t: t.split("\n", 1)[1]  # noqa: E731  (line 1 names the spec hash)
    head, tail = body(deck).split('print           "SINKDEM_END', 1)
    assert body(plain).startswith(head)
    assert "write_dump      all custom dump.rest.gz id type radius x y z vx vy vz" in tail
    assert "pair/local dist force cutoff radius" in tail and "dump.contacts.gz" in tail
    only_rest = render_scene(S.load_scene("ci", sets=OPT), "sink").text
    assert "dump.rest.gz" in only_rest and "dump.contacts.gz" not in only_rest
    with pytest.raises(RenderError) as exc:
        render_scene(S.load_scene("ci", sets=OPT), "sink", "liggghts")
    assert "lammps backend only" in str(exc.value)


# ------------------------------------------------------------------ drawing, on a made-up run
# folder


def _write_dump(path, step, rows):
    lines = [
        f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(rows)}\nITEM: BOX BOUNDS ff ff ff\n"
        "-0.04 0.04\n-0.04 0.04\n-0.01 0.1\nITEM: ATOMS id type radius x y z vx vy vz fx fy fz\n"
    ]
    lines += [
        " ".join(repr(float(v)) if k > 1 else str(int(v)) for k, v in enumerate(r)) + "\n"
        for r in rows
    ]
    with gzip.open(path, "wt") as fh:
        fh.write("".join(lines))


def _fake_run(tmp_path, with_dump=True):
    """A run folder: 3 x 3 beads in the plane y = 0, one bead off it, the intruder on top."""
    r, R, _lam, dt = 0.0025, 0.0075, 0.025, 1e-5
    run = tmp_path / "run"
    run.mkdir()
    scene = S.scene_dict(S.load_scene("ci", sets=CONTACTS))
    (run / "spec.json").write_text(json.dumps({"scene": scene, "derived": {"timestep_s": dt}}))
    zc = 0.0123
    (run / "result.json").write_text(
        json.dumps(
            {
                "status": "ok",
                "release_height_m": 0.0303,
                "z_rest_m": 0.018,
                "z_sink_m": 0.018,
                "g_eff_m_s2": 9.80665,
                "seed": 1,
            }
        )
    )
    rows = [
        (1 + i + 3 * j, 1, r, (i - 1) * 2 * r, 0.0, r + 2 * r * j, 0.01 * i, 0, 0, 0, 0, 0)
        for i in range(3)
        for j in range(3)
    ]
    rows.append((10, 1, r, 0.01, 0.004, r, 0, 0, 0, 0, 0, 0))  # behind the plane: not cut
    rows.append((11, 2, R, 0.0004, 0.0, zc, 0, 0, -1e-6, 0, 0, 0))  # the intruder
    if with_dump:
        _write_dump(run / "dump.rest.gz", 27000, rows)
        contacts = [
            (1, 5, 8, 2 * r, 1e-3),
            (2, 8, 11, R + r, 3e-3),
            (3, 2, 5, 2 * r, 2e-3),
            (4, 1, 10, 0.0105, 1e-3),
            (5, 4, 7, 2 * r, -1e-6),
        ]  # 10 is 4 mm off: inside 4 r
        with gzip.open(run / "dump.contacts.gz", "wt") as fh:
            fh.write(
                f"ITEM: TIMESTEP\n27000\nITEM: NUMBER OF ENTRIES\n{len(contacts)}\n"
                "ITEM: BOX BOUNDS ff ff ff\n-0.04 0.04\n-0.04 0.04\n-0.01 0.1\n"
                "ITEM: ENTRIES index c_rest_pairs[1] c_rest_pairs[2] c_rest_force[1] "
                "c_rest_force[2]\n"
            )
            fh.write("".join(" ".join(str(v) for v in c) + "\n" for c in contacts))
    return run, zc


def test_slice_draws_the_intruder_and_chains_of_the_dump(tmp_path):
    run, zc = _fake_run(tmp_path)
    (s,) = snapshot(run)
    assert s.path == run / "snapshot-rest.png" and _png_size(s.path)[0] > 200
    assert s.source == "dump.rest.gz" and s.label == "at rest" and s.color == "force"
    assert s.time_s == pytest.approx(27000 * 1e-5)
    assert (s.intruder_x_m, s.intruder_z_m, s.intruder_radius_m) == pytest.approx(
        (0.0004, zc, 0.0075), abs=1e-12
    )
    assert s.beads_drawn == 9  # the bead 4 mm behind the plane is not cut
    assert s.contacts_drawn == 4  # the attractive (damping) one is no chain
    (narrow,) = snapshot(run, chain_slab_m=0.005, out_dir=tmp_path / "narrow")
    assert narrow.contacts_drawn == 3
    (speed,) = snapshot(run, color="speed", out_dir=tmp_path / "o")
    assert speed.path.parent == tmp_path / "o" and speed.color == "speed"
    (run / "dump.contacts.gz").unlink()
    with pytest.raises(SpecError, match="contact_forces"):
        snapshot(run, color="force")


def test_slice_without_a_dump_places_the_intruder_from_the_trajectory(tmp_path):
    run, _ = _fake_run(tmp_path, with_dump=False)
    (run / "bed.data").write_text(
        "x\n\n2 atoms\n1 atom types\n\nAtoms # sphere\n\n"
        "1 1 0.005 14 0 0 0.0025 0 0 0\n2 1 0.005 14 0.005 0.001 0.0025 0 0 0\n"
    )
    (run / "trajectory.csv").write_text(
        "t_s,z_m,v_m_s,a_m_s2\n0,0,0,9.8\n0.1,0.015,0.01,-1\n0.2,0.0175,0,0\n"
    )
    (s,) = snapshot(run)
    assert s.source == "bed.data + trajectory.csv" and "before the sink" in s.note
    assert s.intruder_z_m == pytest.approx(0.0303 - 0.0175) and s.beads_drawn == 2
    (t,) = snapshot(run, [0.09])
    assert t.intruder_z_m == pytest.approx(0.0303 - 0.015) and t.time_s == pytest.approx(0.1)
    (g,) = campaign_rest_slices_of(tmp_path, run)
    assert g.path.name == "slice_g9.807.png"


def campaign_rest_slices_of(tmp_path, run):
    cdir = tmp_path / "campaign"
    (cdir / "runs").mkdir(parents=True)
    run.rename(cdir / "runs" / "abc")
    return campaign_rest_slices(cdir)


def test_snapshot_of_a_folder_that_is_no_run_exits_2(tmp_path):
    proc = sinkdem("snapshot", tmp_path)
    assert proc.returncode == 2 and "spec.json" in proc.stderr


# ------------------------------------------------------------------ the real thing: a ci run


@pytest.mark.engine
def test_ci_snapshot_shows_the_intruder_at_its_rest_depth(tmp_path):
    proc = sinkdem(
        "run",
        "ci",
        "--set",
        CONTACTS[0],
        "--set",
        "output.bed_dump_interval_s=0.05",
        "--json",
        "--no-progress",
        "-o",
        tmp_path / "run",
    )
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["status"] == "ok"
    snap = sinkdem(
        "snapshot", tmp_path / "run", "--rest", "--time", "0.05", "--json", "-o", tmp_path / "png"
    )
    assert snap.returncode == 0, snap.stderr
    rest, mid = json.loads(snap.stdout)
    assert _png_size(tmp_path / "png" / "snapshot-rest.png")[0] > 300
    assert rest["source"] == "dump.rest.gz" and rest["label"] == "at rest"
    # the drawn intruder against result.json: its centre is the release height less the sink depth
    r, R = 0.0025, S.load_scene("ci").intruder.radius_m
    zc0 = res["release_height_m"]
    assert rest["intruder_z_m"] == pytest.approx(zc0 - res["z_final_m"], abs=0.01 * r)
    assert rest["intruder_z_m"] == pytest.approx(zc0 - res["z_rest_m"], abs=0.05 * R)
    assert rest["intruder_z_m"] == pytest.approx(zc0 - res["z_sink_m"], abs=0.05 * R)
    assert abs(rest["intruder_x_m"]) < R and rest["intruder_radius_m"] == pytest.approx(R, rel=1e-3)
    assert rest["beads_drawn"] > 30 and rest["contacts_drawn"] > 30 and rest["color"] == "force"
    # force chains under the intruder: it rests on beads below its centre
    run = load_run(tmp_path / "run")
    fr = rest_frame(run)
    intr = int(fr.atoms.loc[fr.atoms["type"] == 2, "id"].iloc[0])
    c = fr.contacts[
        ((fr.contacts.id1 == intr) | (fr.contacts.id2 == intr)) & (fr.contacts.force > 0)
    ]
    atoms = fr.atoms.set_index("id")
    other = np.where(c.id1 == intr, c.id2, c.id1)
    assert (atoms.loc[other, "z"] < rest["intruder_z_m"]).sum() >= 3
    # and they carry its weight: the vertical parts of the normal forces (friction carries the rest)
    d = atoms.loc[intr, ["x", "y", "z"]].to_numpy() - atoms.loc[other, ["x", "y", "z"]].to_numpy()
    lift = float((c.force.to_numpy() * d[:, 2] / np.linalg.norm(d, axis=1)).sum())
    assert lift == pytest.approx(S.intruder_mass_kg(S.load_scene("ci")) * 9.80665, rel=0.2)
    # a frame during the sink: the intruder where the trajectory had it at that time
    traj = np.loadtxt(tmp_path / "run" / "trajectory.csv", delimiter=",", skiprows=1)
    i = int(np.argmin(np.abs(traj[:, 0] - mid["time_s"])))
    assert mid["source"] == "dump.bed.gz" and mid["time_s"] == pytest.approx(0.05, abs=0.01)
    assert mid["intruder_z_m"] == pytest.approx(zc0 - traj[i, 1], abs=0.01 * r)
