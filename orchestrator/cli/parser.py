"""The `sinkdem` argument parser: one sub-parser per command, each naming the function that runs it
(commands are imported on first use, so `sinkdem --help` stays fast)."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from orchestrator import __version__
from orchestrator.engines.registry import DEFAULT_ENGINE, names


def _command(module: str, func: str):
    """The command function `func` of orchestrator.cli.`module`, imported when the command runs."""

    def run(args):
        return getattr(importlib.import_module(f"orchestrator.cli.{module}"), func)(args)

    run.__name__ = func
    return run


def _common(sp, scene=True, backend=True):
    if scene:
        sp.add_argument("scene", metavar="SCENE", help="preset name or scene TOML file")
        sp.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a scene field, e.g. intruder.density_kg_m3=300",
        )
        sp.add_argument("--templates", metavar="DIR", help="user template folder searched first")
    if backend:
        sp.add_argument("--backend", choices=names(), default=DEFAULT_ENGINE)
    sp.add_argument("--json", action="store_true", help="print JSON")


def _one_scene(sub) -> None:
    """The subcommands on one scene: presets, render, run, bed."""
    _presets_render_parsers(sub)
    _run_parser(sub)
    _bed_parser(sub)


def _presets_render_parsers(sub) -> None:
    """`sinkdem presets` (the preset table) and `sinkdem render` (a scene's decks)."""
    sp = sub.add_parser("presets", help="list presets with particle count and cost estimate")
    _common(sp, scene=False)
    sp.set_defaults(func=_command("scene_cmds", "cmd_presets"))

    sp = sub.add_parser("render", help="render a scene's decks")
    _common(sp)
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument("--g-eff", dest="g_eff")
    sp.add_argument("--seed", type=int)
    sp.set_defaults(func=_command("scene_cmds", "cmd_render"))


def _run_parser(sub) -> None:
    """`sinkdem run`: one scene end to end."""
    sp = sub.add_parser("run", help="run one scene end to end")
    _common(sp)
    sp.add_argument("--g-eff", dest="g_eff", help="m/s2, multiple of g (0.38g) or body name")
    sp.add_argument("--seed", type=int)
    sp.add_argument("--np", type=int, default=1, help="MPI ranks")
    sp.add_argument("--threads", type=int, default=1, help="OpenMP threads per rank (LAMMPS)")
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument(
        "--bed-cache", metavar="DIR", help="bed cache folder (default $SINKDEM_CACHE/beds)"
    )
    sp.add_argument(
        "--bed-from",
        dest="bed_from",
        metavar="BED",
        help="sink into another bed: lammps or liggghts (the bed this scene packs on that "
        "engine), a bed key, or a bed folder or run folder (scene field bed_from)",
    )
    sp.add_argument("--timeout", type=float, help="wall-time limit of the sink run [s]")
    sp.add_argument("--no-progress", action="store_true")
    sp.set_defaults(func=_command("scene_cmds", "cmd_run"))


def _bed_parser(sub) -> None:
    """`sinkdem bed`: pack (or find in the cache) the bed of a scene."""
    sp = sub.add_parser("bed", help="pack (or find in the bed cache) the bed of a scene, no sink")
    _common(sp)
    sp.add_argument(
        "--g-eff", dest="g_eff", help="g_eff (shapes the bed only when it settles at g_eff)"
    )
    sp.add_argument("--seed", type=int)
    sp.add_argument("--np", type=int, default=1, help="MPI ranks")
    sp.add_argument("--threads", type=int, default=1, help="OpenMP threads per rank (LAMMPS)")
    sp.add_argument(
        "--bed-cache", metavar="DIR", help="bed cache folder (default $SINKDEM_CACHE/beds)"
    )
    sp.add_argument(
        "--restart-steps",
        type=int,
        default=None,
        metavar="N",
        help="steps between restart points of the packing (default: about 2 min of "
        "one core; 0 = none); not part of the bed key",
    )
    sp.add_argument("--no-progress", action="store_true")
    sp.set_defaults(func=_command("scene_cmds", "cmd_bed"))


def _campaigns(sub) -> None:
    """The subcommands on a campaign: campaign, status, report, engines."""
    _campaign_parser(sub)
    _status_parser(sub)
    _report_parser(sub)
    _engines_parser(sub)


def _campaign_parser(sub) -> None:
    """`sinkdem campaign`: run a campaign TOML."""
    sp = sub.add_parser("campaign", help="run a campaign TOML (sweeps)")
    sp.add_argument("campaign", metavar="CAMPAIGN.toml")
    sp.add_argument("--jobs", type=int, default=None, help="concurrent runs (local executor)")
    sp.add_argument("--np", type=int, default=None, help="MPI ranks per run")
    sp.add_argument("--executor", choices=["local", "parsl"], default="local")
    sp.add_argument("--backend", choices=names(), default=None)
    sp.add_argument("--templates", metavar="DIR")
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument("--no-progress", action="store_true")
    sp.add_argument("--no-report", action="store_true")
    sp.add_argument(
        "--retry-failed",
        action="store_true",
        help="also rerun failed runs whose failure the same inputs repeat (blow-up guard, time "
        "limit, "
        "contact at release, unreachable packing); other failed runs are always rerun",
    )
    sp.add_argument(
        "--beds-only",
        action="store_true",
        help="pack (or find in the bed cache) every bed of the campaign, run no sink",
    )
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("campaign_cmds", "cmd_campaign"))


def _status_parser(sub) -> None:
    """`sinkdem status`: the state of each run of a campaign folder."""
    sp = sub.add_parser("status", help="done / running / failed / pending of a campaign folder")
    sp.add_argument("campaign_dir", metavar="CAMPAIGN_DIR")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("campaign_cmds", "cmd_status"))


def _report_parser(sub) -> None:
    """`sinkdem report`: figures and report.md of a campaign folder (and the paper document)."""
    sp = sub.add_parser("report", help="figures and report.md of a campaign folder")
    sp.add_argument("campaign_dir", metavar="CAMPAIGN_DIR")
    sp.add_argument("--json", action="store_true")
    _paper_args(sp)
    sp.add_argument(
        "--table",
        action="store_true",
        help="CAMPAIGN_DIR is a data folder (docs/data/NAME) holding results.csv: rewrite "
        "its summary.json from the table alone (no run folders needed)",
    )
    sp.add_argument(
        "--add-runs",
        metavar="CAMPAIGN_DIR",
        type=Path,
        action="append",
        help="with --table: first add (or replace, by run id) the runs of a campaign folder in "
        "the data folder's results.csv (a campaign finished in parts; repeatable)",
    )
    sp.set_defaults(func=_command("campaign_cmds", "cmd_report"))


def _engines_parser(sub) -> None:
    """`sinkdem engines`: the engines and contact laws on one bed, judged by the bed spread."""
    sp = sub.add_parser(
        "engines",
        help="the engines and contact laws on one bed against LAMMPS with the paper's law "
        "(campaign/report_engines.py)",
    )
    sp.add_argument("folders", metavar="DIR", nargs="+", type=Path, help="campaign or data folders")
    sp.add_argument(
        "--spread",
        metavar="DIR",
        type=Path,
        required=True,
        help="the replicate campaign (or its data folder) whose bed-to-bed sd judges the "
        "differences",
    )
    sp.add_argument(
        "--doc", metavar="FILE.md", type=Path, help="write the table into FILE's generated block"
    )
    sp.set_defaults(func=_command("campaign_cmds", "cmd_engines"))


def _paper_args(sp) -> None:
    """`sinkdem report`'s --paper and the options that go with it."""
    sp.add_argument(
        "--paper",
        metavar="OUT.md",
        type=Path,
        help="also write the paper-against-this-tool document (docs/paper-reproduction.md)",
    )
    sp.add_argument(
        "--data",
        metavar="DIR",
        type=Path,
        help="with --paper: where results.csv and summary.json are copied (default: OUT's "
        "folder/data/CAMPAIGN)",
    )
    sp.add_argument(
        "--figures",
        metavar="DIR",
        type=Path,
        help="with --paper: where its figures go (default: OUT's folder/figures/CAMPAIGN)",
    )
    sp.add_argument(
        "--gaps",
        metavar="DIR",
        type=Path,
        action="append",
        help="with --paper: a campaign of one-knob variants to put beside the baseline "
        "(repeatable)",
    )
    sp.add_argument(
        "--liggghts",
        metavar="DIR",
        type=Path,
        action="append",
        help="with --paper: the same study on LIGGGHTS (repeatable: one table per campaign)",
    )
    sp.add_argument(
        "--notes", metavar="FILE.md", type=Path, help="with --paper: a section appended as written"
    )
    sp.add_argument(
        "--causes",
        metavar="FILE.toml",
        type=Path,
        help="with --paper: the measured cause of each gap of the table ([[cause]] quantity, "
        "text); a gap without one says 'not explained'",
    )


def _fits_and_checks(sub) -> None:
    """The subcommands on one trajectory or run folder: fits, pictures, checks, log parsing."""
    _fit_parsers(sub)
    _picture_parsers(sub)
    _check_parsers(sub)


def _fit_parsers(sub) -> None:
    """`sinkdem fit` (one trajectory.csv) and `sinkdem predict` (the sinking equation)."""
    sp = sub.add_parser("fit", help="kinematics and kappa of one trajectory.csv")
    sp.add_argument("trajectory", metavar="TRAJECTORY.csv")
    sp.add_argument("--g-eff", dest="g_eff", required=True)
    sp.add_argument("--mass", type=float, required=True, help="intruder mass [kg]")
    sp.add_argument("--lambda", dest="lambda_m", type=float, required=True, help="lambda [m]")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("file_cmds", "cmd_fit"))

    sp = sub.add_parser("predict", help="z_sink (Eq. 7) and t_sink of the sinking equation")
    sp.add_argument("--alpha", type=float, required=True, help="alpha [N s2/m2]")
    sp.add_argument("--lambda", dest="lambda_m", type=float, required=True, help="lambda [m]")
    sp.add_argument("--mass", type=float, required=True, help="intruder mass [kg]")
    sp.add_argument("--eta", type=float, default=0.0, help="inertial drag eta [kg/m]")
    sp.add_argument("--g-eff", dest="g_eff")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("file_cmds", "cmd_predict"))


def _picture_parsers(sub) -> None:
    """`sinkdem snapshot` (slices of a run) and `sinkdem stress` (the bed's stress profiles)."""
    sp = sub.add_parser(
        "snapshot",
        help="PNG slices through the axis of a run: beads, intruder, walls, force chains",
    )
    sp.add_argument("run_dir", metavar="RUN_DIR")
    sp.add_argument(
        "--time",
        type=float,
        action="append",
        metavar="T",
        help="time since release [s] (repeatable; "
        "the nearest frame of dump.bed.gz); without --time: at rest",
    )
    sp.add_argument("--rest", action="store_true", help="also at rest when --time is given")
    sp.add_argument(
        "--color",
        choices=["auto", "speed", "force", "none"],
        default="auto",
        help="bead colour (auto: contact force when the run has contacts, else speed)",
    )
    sp.add_argument(
        "--slab",
        type=float,
        metavar="W",
        help="force chains: slab width about the plane [m] (default 4 r: two bead diameters)",
    )
    sp.add_argument("-o", "--output", metavar="DIR", help="where the PNGs go (default RUN_DIR)")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("file_cmds", "cmd_snapshot"))

    sp = sub.add_parser(
        "stress",
        help="the bed's stress state before release of runs made with "
        "output.stress_profile: one figure of the profiles, Janssen's K and "
        "length",
    )
    sp.add_argument("run_dirs", metavar="RUN_DIR", nargs="+")
    sp.add_argument(
        "-o", "--output", metavar="PNG", help="the figure (default stress_profiles.png here)"
    )
    sp.add_argument("--label", action="append", metavar="TEXT", help="a label per run, in order")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("file_cmds", "cmd_stress"))


def _check_parsers(sub) -> None:
    """`sinkdem collide` (the contact model's binary collision) and `sinkdem parse-log`."""
    sp = sub.add_parser("collide", help="binary-collision check of the contact model")
    sp.add_argument("--backend", choices=names(), default=DEFAULT_ENGINE)
    sp.add_argument("--speed", type=float, action="append", help="impact speed [m/s] (repeatable)")
    sp.add_argument("--scene", default="ci", help="scene whose beads and contact model are checked")
    sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    sp.add_argument("--templates", metavar="DIR")
    sp.add_argument(
        "--oblique",
        type=float,
        metavar="VT/VN",
        help="also an oblique collision, tangential speed VT/VN times the normal one: the "
        "tangential restitution (checks/oblique.py)",
    )
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("check_cmds", "cmd_collide"))

    sp = sub.add_parser("parse-log", help="parse a LAMMPS/LIGGGHTS log")
    sp.add_argument("log", metavar="LOG")
    sp.add_argument("--run", type=int)
    sp.add_argument("--format", default="csv", choices=["csv", "json"])
    sp.set_defaults(func=_command("file_cmds", "cmd_parse_log"))


def _tools(sub) -> None:
    sp = sub.add_parser("regress", help="compare this engine install with tests/reference")
    sp.add_argument("--backend", choices=names(), default=DEFAULT_ENGINE)
    sp.add_argument(
        "--reference", metavar="DIR", help="reference folder (default tests/reference/regression)"
    )
    sp.add_argument(
        "--candidate", metavar="RUN_DIR", help="compare this ci run folder instead of running now"
    )
    sp.add_argument(
        "--update", action="store_true", help="regenerate the references from a fresh run"
    )
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("check_cmds", "cmd_regress"))

    sp = sub.add_parser("estimate", help="particles, steps and predicted wall time of a scene")
    _common(sp)
    sp.set_defaults(backend=None)  # a campaign file's own backend unless --backend is given
    sp.add_argument("--g-eff", dest="g_eff")
    sp.add_argument(
        "--np",
        type=int,
        default=None,
        help="MPI ranks per run (a campaign file's own executor.np unless given)",
    )
    sp.set_defaults(func=_command("scene_cmds", "cmd_estimate"))

    sp = sub.add_parser("bench", help="speed against error: the fidelity ladder")
    sp.add_argument("--quick", action="store_true")
    sp.add_argument("-o", "--output", metavar="DIR", default="runs/bench")
    sp.add_argument("--jobs", type=int, default=2)
    sp.set_defaults(func=_command("check_cmds", "cmd_bench"))

    sp = sub.add_parser("templates", help="list, copy or document deck templates")
    sp.add_argument("action", choices=["list", "copy", "doc"])
    sp.add_argument("name", nargs="?", help="copy: template name; doc: output file")
    sp.add_argument("dir", nargs="?", help="copy: destination folder")
    sp.add_argument("--templates", metavar="DIR")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_command("scene_cmds", "cmd_templates"))


def build_parser(description: str = "sinkdem") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sinkdem", description=description)
    p.add_argument("--version", action="version", version=f"sinkdem {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for group in (_one_scene, _campaigns, _fits_and_checks, _tools):
        group(sub)
    return p
