"""The wheel ships the templates, presets and data, and an installed copy works outside the
checkout."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile

from helpers import ROOT


def test_installed_wheel_renders_every_preset_outside_the_checkout(tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path / "dist"),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    wheel = next((tmp_path / "dist").glob("sinkdem-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {
        f"orchestrator/templates/{p.relative_to(ROOT / 'templates')}"
        for p in (ROOT / "templates").rglob("*.j2")
    }
    data = {
        f"orchestrator/{p.relative_to(ROOT / 'orchestrator')}"
        for p in (ROOT / "orchestrator" / "data").rglob("*")
        if p.is_file()
    }
    assert shipped and shipped <= names, sorted(shipped - names)
    assert data <= names, sorted(data - names)
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    away = tmp_path / "elsewhere"
    away.mkdir()
    code = (
        "import orchestrator, sys; from orchestrator import scene as spec; from "
        "orchestrator.decks import render;"
        "assert 'site' in orchestrator.__file__, orchestrator.__file__;"
        "[render.render_scene(spec.load_scene(n), k, b) for n in spec.preset_names() "
        "for k in ('bed', 'sink') for b in ('lammps', 'liggghts')]; print('ok')"
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    p = subprocess.run(
        [sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(target)!r}); " + code],
        cwd=away,
        env=env,
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr
