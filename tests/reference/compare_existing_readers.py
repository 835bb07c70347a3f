"""What the existing log readers make of our reference logs (evidence for docs/parsers.md).

    cd /work/main && .venv/bin/pip install lammps-logfile   # optional, not a project dependency
    .venv/bin/python tests/reference/compare_existing_readers.py

For every log under tests/reference/ prints rows per run as read by (1) `lammps.formats.LogFile`
from the LAMMPS wheel (imported by file: pure Python, no liblammps needed), (2) the PyPI package
`lammps-logfile` (`read_log`, and its older `File` class) and (3) orchestrator.parse.parse_log.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

HERE = Path(__file__).resolve().parent
from orchestrator.readers.parse import parse_log  # noqa: E402


def _lammps_formats():
    import sysconfig

    path = Path(sysconfig.get_paths()["purelib"]) / "lammps" / "formats.py"
    spec = importlib.util.spec_from_file_location("lammps_formats", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    lf = _lammps_formats()
    try:
        import lammps_logfile as ll
    except ImportError:
        ll = None
    for path in sorted(p for p in HERE.rglob("log.*") if p.is_file()):
        print(f"== {path.relative_to(HERE)}")
        ours = parse_log(path)
        print(
            f"  sinkdem          rows {[len(r.table) for r in ours.runs]} status "
            f"{[r.status for r in ours.runs]} errors {len(ours.errors)}"
        )
        try:
            log = lf.LogFile(str(path))
            rows = [len(next(iter(r.values()), [])) for r in log.runs]
            print(f"  lammps.formats   rows {rows} errors {len(log.errors)}")
        except Exception as exc:  # noqa: BLE001 - report whatever it does
            print(f"  lammps.formats   {type(exc).__name__}: {exc}")
        if ll is None:
            continue
        try:
            df = ll.read_log(str(path))
            rows = df.groupby("run_num").size().tolist() if len(df) else []
            nan = int(df.isna().sum().sum()) if len(df) else 0
            print(f"  lammps_logfile   rows {rows} NaN cells {nan}")
        except Exception as exc:  # noqa: BLE001
            print(f"  lammps_logfile   {type(exc).__name__}: {exc}")
        try:
            f = ll.File(str(path))
            print(
                f"  lammps_logfile.File rows "
                f"{[len(next(iter(p.values()))) for p in f.partial_logs]}"
            )
        except Exception as exc:  # noqa: BLE001
            print(f"  lammps_logfile.File {type(exc).__name__}: {exc}")


if __name__ == "__main__":
    main()
