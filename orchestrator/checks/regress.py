"""Regression against reference runs: this engine install against tests/reference/regression/.

The references are the ci scene (g = earth, seed 1, one rank: bed log, sink log, trajectory,
result) and the binary-collision check at 0.1 and 1 m/s, as produced by the pinned engine
builds. The same build and rank count reproduce them bit for bit; the comparison tolerance is
1e-9 of each column's largest magnitude (room for printing, nothing else). Each quantity that
drifts is named with its largest deviation.

    sinkdem regress [--backend B]                  run ci + collide now, compare
    sinkdem regress --candidate RUN_DIR            compare an existing ci run folder
    sinkdem regress --update                       regenerate the references (records the engine
    version)
"""

from __future__ import annotations

import json
import math
import platform
import shutil
import tempfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator import __version__
from orchestrator import scene as S
from orchestrator.core.errors import SpecError
from orchestrator.readers.parse import parse_log
from orchestrator.run.result import RunStatus, read_result

RTOL = 1e-9
COLLIDE_SPEEDS = (0.1, 1.0)
RESULT_KEYS = (
    "z_sink_m",
    "t_sink_s",
    "v_max_m_s",
    "kappa_N_m",
    "kappa_energy_N_m",
    "particles",
    "steps",
    "release_height_m",
    "bed_depth_m",
)
SKIP_COLUMNS = {"cpu", "CPU", "Cpu", "CPULeft", "TimeoutLeft"}


def default_reference_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "tests" / "reference" / "regression"


@dataclass
class Drift:
    quantity: str
    max_abs_dev: float
    scale: float
    tolerance: float
    ok: bool
    note: str = ""

    @property
    def rel(self) -> float:
        return (
            self.max_abs_dev / self.scale
            if self.scale
            else (0.0 if self.max_abs_dev == 0 else math.inf)
        )


def _cmp(name: str, ref: np.ndarray, cand: np.ndarray) -> Drift:
    ref = np.asarray(ref, dtype=float)
    cand = np.asarray(cand, dtype=float)
    if ref.shape != cand.shape:
        return Drift(
            name, math.inf, 0.0, 0.0, False, f"{len(ref)} reference rows, {len(cand)} here"
        )
    scale = float(np.nanmax(np.abs(ref))) if ref.size else 0.0
    dev = float(np.nanmax(np.abs(ref - cand))) if ref.size else 0.0
    if np.isnan(ref).sum() != np.isnan(cand).sum():
        dev = math.inf
    tol = RTOL * scale if scale > 0 else 1e-300
    return Drift(name, dev, scale, tol, dev <= tol)


def _log_columns(prefix: str, ref_log: Path, cand_log: Path) -> list[Drift]:
    ref, cand = parse_log(ref_log), parse_log(cand_log)
    out = []
    if len(ref.runs) != len(cand.runs):
        return [
            Drift(
                f"{prefix} run sections",
                abs(len(ref.runs) - len(cand.runs)),
                len(ref.runs),
                0,
                False,
                f"{len(ref.runs)} in the reference, {len(cand.runs)} here",
            )
        ]
    for i, (a, b) in enumerate(zip(ref.runs, cand.runs), 1):
        for col in a.columns:
            if col in SKIP_COLUMNS:
                continue
            if col not in b.table:
                out.append(
                    Drift(f"{prefix} run {i} {col}", math.inf, 0, 0, False, "column missing here")
                )
                continue
            out.append(
                _cmp(f"{prefix} run {i} {col}", a.table[col].to_numpy(), b.table[col].to_numpy())
            )
    return out


def compare(
    reference: Path, candidate_run: Path, candidate_collide: dict[float, Path] | None = None
) -> list[Drift]:
    """Every compared quantity with its deviation; `ok` says whether it is within tolerance."""
    reference = Path(reference)
    drifts: list[Drift] = []
    run = reference / "ci"
    for log in ("log.bed", "log.sink"):
        drifts += _log_columns(log, run / log, Path(candidate_run) / log)
    ta, tb = (
        pd.read_csv(run / "trajectory.csv"),
        pd.read_csv(Path(candidate_run) / "trajectory.csv"),
    )
    for col in ta.columns:
        drifts.append(
            _cmp(
                f"trajectory {col}",
                ta[col].to_numpy(),
                tb[col].to_numpy() if col in tb else np.array([]),
            )
        )
    ra, rb = (_result_doc(d) for d in (run, Path(candidate_run)))
    for key in RESULT_KEYS:
        if ra.get(key) is None and rb.get(key) is None:
            continue
        if ra.get(key) is None or rb.get(key) is None:
            drifts.append(
                Drift(f"result {key}", math.inf, 0, 0, False, f"{ra.get(key)} vs {rb.get(key)}")
            )
            continue
        drifts.append(_cmp(f"result {key}", np.array([ra[key]]), np.array([rb[key]])))
    for v, cdir in (candidate_collide or {}).items():
        ref_vals = json.loads((reference / f"collide-v{v:g}" / "collision.json").read_text())
        cand_vals = json.loads((Path(cdir) / "collision.json").read_text())
        for key in ("restitution_pair", "restitution_wall"):
            drifts.append(
                _cmp(
                    f"collide {v:g} m/s {key}",
                    np.array([ref_vals[key]]),
                    np.array([cand_vals[key]]),
                )
            )
    return drifts


def _result_doc(run_dir: Path) -> dict:
    res = read_result(run_dir)
    if res is None:
        raise SpecError(
            f"{run_dir}: no readable result.json",
            path="run",
            value=str(run_dir),
            valid="a finished run folder",
        )
    return res.to_dict()


def _run_candidate(backend: str, work: Path) -> tuple[Path, dict[float, Path]]:
    from orchestrator.checks.collide import run_collision
    from orchestrator.run.runner import RunOptions, run_scene

    scene = S.load_scene("ci", g_eff="earth", seed=1)
    result = run_scene(
        S.Target.of(scene, backend),
        RunOptions(run_dir=work / "ci", bed_cache=work / "beds", progress=False),
    )
    if result.status is not RunStatus.ok:
        raise RuntimeError(f"the ci run failed: {result.error}")
    coll = {}
    for v in COLLIDE_SPEEDS:
        c = run_collision(scene, v, work / f"collide-v{v:g}", backend)
        (work / f"collide-v{v:g}" / "collision.json").write_text(json.dumps(c.to_dict(), indent=2))
        coll[v] = work / f"collide-v{v:g}"
    return work / "ci", coll


def update_reference(backend: str, reference: Path) -> Path:
    """Regenerate the references of one backend from a fresh run; records engine and machine."""
    from orchestrator.engines.registry import engine_version

    dest = Path(reference) / backend
    with tempfile.TemporaryDirectory(prefix="sinkdem-regress-") as tmp:
        run, coll = _run_candidate(backend, Path(tmp))
        if dest.exists():
            shutil.rmtree(dest)
        (dest / "ci").mkdir(parents=True)
        for name in ("log.bed", "log.sink", "trajectory.csv", "result.json", "sink.in", "bed.in"):
            shutil.copy2(run / name, dest / "ci" / name)
        for v, cdir in coll.items():
            (dest / f"collide-v{v:g}").mkdir()
            for name in ("log.collide", "collision.json", "collide.in"):
                shutil.copy2(cdir / name, dest / f"collide-v{v:g}" / name)
        result = _result_doc(run)
    meta = {
        "backend": backend,
        "engine_version": engine_version(backend),
        "engine_log_version": result.get("engine_version"),
        "np": 1,
        "scene": "ci",
        "g_eff": "earth",
        "seed": 1,
        "spec_hash": result.get("spec_hash"),
        "sinkdem_version": __version__,
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": f"sinkdem regress --backend {backend} --update",
    }
    (dest / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    return dest


def regress(
    backend: str, reference: Path | None = None, candidate: Path | None = None
) -> tuple[list[Drift], dict]:
    ref = Path(reference) if reference else default_reference_dir()
    ref_b = ref / backend
    if not (ref_b / "meta.json").is_file():
        raise SpecError(
            f"--reference {str(ref)!r}: no references for backend {backend} "
            f"(missing {ref_b / 'meta.json'}); valid: a folder made by `sinkdem regress --update`",
            path="--reference",
            value=str(ref),
            valid="reference folder",
        )
    meta = json.loads((ref_b / "meta.json").read_text())
    if candidate is not None:
        return compare(ref_b, Path(candidate)), meta
    with tempfile.TemporaryDirectory(prefix="sinkdem-regress-") as tmp:
        run, coll = _run_candidate(backend, Path(tmp))
        return compare(ref_b, run, coll), meta
