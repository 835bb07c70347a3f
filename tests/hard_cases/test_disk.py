"""A full disk or an unwritable output folder: a clear error, and completed results intact."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from helpers import sinkdem

pytestmark = pytest.mark.engine


def _mount_tmpfs(path: Path, size: str, ro: bool = False) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if ro else "")
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True
    )
    return r.returncode == 0


@pytest.fixture
def small_disk(tmp_path):
    mnt = tmp_path / "disk"
    if not _mount_tmpfs(mnt, "4m"):
        if os.environ.get("CI"):
            pytest.fail("CI runs as root and must be able to mount a small tmpfs")
        pytest.skip("needs root to mount a small tmpfs (runs in CI)")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=False)


def test_full_disk_gives_a_clear_error_and_keeps_completed_results(small_disk, tmp_path):
    camp = tmp_path / "c.toml"
    camp.write_text('name = "d"\nscene = "ci"\n[sweep]\ng_eff = ["jupiter"]\nseed = [1]\n')
    out = small_disk / "camp"
    first = sinkdem("campaign", camp, "-o", out, "--no-progress", "--no-report", timeout=600)
    assert first.returncode == 0, first.stderr
    done = {p: p.read_bytes() for p in out.rglob("*.json")} | {
        out / "results.csv": (out / "results.csv").read_bytes()
    }
    fd = os.open(small_disk / "filler", os.O_WRONLY | os.O_CREAT)  # fill the disk to the last byte
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError:
        pass
    finally:
        os.close(fd)
    camp.write_text('name = "d"\nscene = "ci"\n[sweep]\ng_eff = ["jupiter", "2g"]\nseed = [1]\n')
    second = sinkdem("campaign", camp, "-o", out, "--no-progress", "--no-report", timeout=600)
    assert second.returncode == 1
    assert "No space left on device" in second.stderr and "Traceback" not in second.stderr
    for path, data in done.items():  # nothing completed was lost or truncated
        assert path.read_bytes() == data, path
    r = json.loads(next(out.glob("runs/*/result.json")).read_text())
    assert r["status"] == "ok"


def test_unwritable_output_folder_gives_a_clear_error(tmp_path):
    ro = tmp_path / "ro"
    if not _mount_tmpfs(ro, "1m", ro=True):
        if os.environ.get("CI"):
            pytest.fail("CI runs as root and must be able to mount a read-only tmpfs")
        pytest.skip("needs root to mount a read-only tmpfs (runs in CI)")
    try:
        p = sinkdem("run", "ci", "-o", ro / "run", "--no-progress", timeout=120)
        assert p.returncode == 1
        assert "cannot write" in p.stderr and "Read-only file system" in p.stderr
        assert "Traceback" not in p.stderr
    finally:
        subprocess.run(["umount", str(ro)], check=False)
