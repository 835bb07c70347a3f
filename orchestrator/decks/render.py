"""Spec -> deck text through Jinja.

Templates live in ``templates/<backend>/`` (shipped inside the wheel as
``orchestrator.templates``); a user folder is searched first, template by
template (Jinja ChoiceLoader), so a user may override one block and keep the
rest. Rendering is strict: StrictUndefined, a sandboxed environment, and a
``finalize`` hook through which every ``{{ value }}`` passes, so a number is
written in its exact shortest round-trip form and a string that is not a plain
token (letters, digits, ``_ . / + -``) can never reach a deck.
"""

from __future__ import annotations

import hashlib
import math
import re
import traceback
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import jinja2
from jinja2 import meta
from jinja2.sandbox import SandboxedEnvironment

from orchestrator import __version__
from orchestrator.core.errors import RenderError
from orchestrator import scene as S
from orchestrator.decks.variables import target_context
from orchestrator.engines import registry

BACKENDS = registry.names()
SAFE_TOKEN = re.compile(r"^[A-Za-z0-9_./+-]*$")
DECKS = {
    "bed": "bed.in.j2",
    "sink": "sink.in.j2",
    "collide": "collide.in.j2",
    "oblique": "collide_oblique.in.j2",
    # opt-in decks of a bed's restart points (run/bed_restart.py), outside every identity
    "bed_restart": "bed_restart.in.j2",
    "bed_resume": "bed_resume.in.j2",
}
BED_DECKS = ("bed", "bed_restart", "bed_resume")
"""The decks rendered with the bed's variables (its stiffness, timestep and settling numbers)."""
SINK_REST_DECK = (
    "sink_rest.in.j2"  # the sink deck with a snapshot at its end (output.snapshot_at_rest)
)
FAST_BED_DECK = "bed_fast.in.j2"  # the bed deck of settle.protocol = "fast"
SINK_RELEASE_DECK = "sink_release.in.j2"  # the sink deck with steps at release (release_context)


def _release_steps(context: dict) -> bool:
    """The sink deck has one of the opt-in steps at release (decks/release_context.py)."""
    return any(context.get(k) for k in ("stress_dump", "wall_loading", "release_at_surface"))


def shipped_dir() -> Path:
    """The shipped templates folder (package data `orchestrator.templates`)."""
    return Path(str(resources.files("orchestrator.templates")))


def format_value(value: Any) -> str:
    """Exact text of a value for a deck: ints as ints, floats as shortest round-trip repr."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise RenderError(f"non-finite number {value!r} cannot be written to a deck")
        return repr(value)
    if isinstance(value, str):
        if not SAFE_TOKEN.fullmatch(value):
            raise RenderError(
                f"string {value!r} is not a plain token and cannot be written to a deck "
                "(allowed: letters, digits, '_', '.', '/', '+', '-')"
            )
        return value
    if isinstance(value, jinja2.Undefined):
        value._fail_with_undefined_error()  # StrictUndefined: names the variable
    if value is None:
        raise RenderError("None cannot be written to a deck")
    raise RenderError(f"value of type {type(value).__name__} cannot be written to a deck")


def _refuse(message: str):
    raise RenderError(f"template refused the input: {message}")


@dataclass
class TemplateUse:
    name: str
    origin: str  # "shipped" | "user"
    path: str
    sha256: str


class _TrackingLoader(jinja2.BaseLoader):
    """User folder before the shipped folder; records which file served each template."""

    def __init__(self, user_dir: Path | None):
        self.user_dir = Path(user_dir) if user_dir else None
        self.shipped = shipped_dir()
        self.used: dict[str, TemplateUse] = {}

    def locate(self, name: str) -> tuple[str, Path] | None:
        if ".." in Path(name).parts or name.startswith("/"):
            return None
        if self.user_dir is not None and (self.user_dir / name).is_file():
            return "user", self.user_dir / name
        if (self.shipped / name).is_file():
            return "shipped", self.shipped / name
        return None

    def get_source(self, environment, template):
        hit = self.locate(template)
        if hit is None:
            raise jinja2.TemplateNotFound(template)
        origin, path = hit
        text = path.read_text()
        self.used[template] = TemplateUse(
            template, origin, str(path), hashlib.sha256(text.encode()).hexdigest()
        )
        mtime = path.stat().st_mtime
        return text, str(path), lambda: path.stat().st_mtime == mtime

    def list_templates(self):
        names = set()
        for base in [self.shipped] + ([self.user_dir] if self.user_dir else []):
            for p in base.rglob("*.j2"):
                names.add(str(p.relative_to(base)))
        return sorted(names)


class _MemoryBytecodeCache(jinja2.BytecodeCache):
    """Compiled templates kept for the life of the process, keyed by template name and file and
    checked against the source's checksum (an edited template is compiled again). Every render
    still reads each template through the tracking loader, so provenance is complete; only the
    compile (about 0.1 s per deck) is done once."""

    def __init__(self) -> None:
        self._store: dict[str, bytes] = {}

    def load_bytecode(self, bucket) -> None:
        data = self._store.get(bucket.key)
        if data is not None:
            bucket.bytecode_from_string(data)

    def dump_bytecode(self, bucket) -> None:
        self._store[bucket.key] = bucket.bytecode_to_string()


_BYTECODE = _MemoryBytecodeCache()


def environment(user_dir: Path | str | None = None) -> tuple[SandboxedEnvironment, _TrackingLoader]:
    if user_dir is not None and not Path(user_dir).is_dir():
        raise RenderError(f"templates directory {str(user_dir)!r} does not exist")
    loader = _TrackingLoader(Path(user_dir) if user_dir else None)
    env = SandboxedEnvironment(
        loader=loader,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
        finalize=format_value,
        bytecode_cache=_BYTECODE,
    )
    env.globals["refuse"] = _refuse
    return env, loader


def _where(exc: Exception) -> str:
    for frame in reversed(traceback.extract_tb(exc.__traceback__)):
        if frame.filename.endswith(".j2"):
            return f"{frame.filename}, line {frame.lineno}"
    return ""


def _template_error(exc: Exception) -> RenderError:
    """Name the template file and line of a Jinja failure."""
    where = _where(exc)
    if isinstance(exc, jinja2.TemplateSyntaxError):
        where = f"{exc.filename or exc.name}, line {exc.lineno}"
    msg = str(exc.message if hasattr(exc, "message") and exc.message else exc)
    return RenderError(f"template error in {where or 'template'}: {msg}")


@dataclass
class RenderedDeck:
    name: str
    text: str
    templates: list[TemplateUse] = field(default_factory=list)


def render_deck(
    kind: str,
    context: dict,
    backend: str = registry.DEFAULT_ENGINE,
    templates_dir: Path | str | None = None,
) -> RenderedDeck:
    """Render one deck (`bed`, `sink`, `collide` or `oblique`) for a backend from a prepared
    context."""
    if backend not in BACKENDS:
        raise RenderError(f"backend {backend!r}: valid: {', '.join(BACKENDS)}")
    env, loader = environment(templates_dir)
    name = f"{backend}/{_deck_file(kind, context, backend)}"
    try:
        text = env.get_template(name).render(**context)
    except RenderError as exc:
        where = _where(exc)
        if where and "template refused" not in str(exc):
            raise RenderError(f"{where}: {exc}") from None
        raise
    except jinja2.TemplateNotFound as exc:
        raise RenderError(
            f"template {exc.name!r} not found (searched "
            f"{templates_dir or '-'} then {shipped_dir()})"
        ) from None
    except (jinja2.TemplateError, TypeError, ValueError) as exc:
        raise _template_error(exc) from None
    return RenderedDeck(kind, text, sorted(loader.used.values(), key=lambda u: u.name))


def _offered(capability: str, otherwise: str) -> str:
    """ "offered on the <engines> backend only; valid: --backend <engine>, or <otherwise>": the
    engines whose capabilities declare `capability`."""
    have = [n for n in BACKENDS if getattr(registry.backend(n).capabilities, capability)]
    flags = " or ".join(f"--backend {n}" for n in have)
    return f"offered on the {', '.join(have) or 'no'} backend only; valid: {flags}, or {otherwise}"


def _deck_file(kind: str, context: dict, backend: str) -> str:
    """The template file of a deck: the kind's, or an opt-in deck the engine declares it offers."""
    caps = registry.backend(backend).capabilities
    if kind == "sink" and context.get("rest_dump"):  # opt-in: the sink deck, a snapshot at its end
        if not caps.rest_snapshot:
            raise RenderError(
                "output.snapshot_at_rest and output.contact_forces are "
                + _offered("rest_snapshot", "both false")
            )
        return SINK_REST_DECK
    if kind == "bed" and context.get("fast_bed"):  # opt-in: the fast bed protocol's deck
        if not caps.fast_bed:
            raise RenderError(
                "settle.protocol = 'fast' is "
                + _offered("fast_bed", "settle.protocol = 'poured' or 'target'")
            )
        return FAST_BED_DECK
    if kind == "sink" and _release_steps(context):  # opt-in: steps at release (release_context)
        if not caps.release_steps:
            raise RenderError(
                "output.stress_profile, settle.wall_loading and intruder.release_at "
                "are " + _offered("release_steps", "their defaults")
            )
        return SINK_RELEASE_DECK
    return DECKS[kind]


def render_target(target: S.Target, kind: str, **extra) -> RenderedDeck:
    """Render one deck of a target (scene, backend and the user templates Target.of resolved)."""
    ctx = target_context(target, "bed" if kind in BED_DECKS else kind, **extra)
    return render_deck(kind, ctx, target.backend, target.templates)


def render_scene(
    scene, kind: str, backend: str = registry.DEFAULT_ENGINE, templates_dir=None, **extra
) -> RenderedDeck:
    """Thin form of `render_target` for tests and one-off renders: the target of these three."""
    return render_target(S.Target.of(scene, backend, templates_dir), kind, **extra)


def list_templates(templates_dir: Path | str | None = None) -> list[dict]:
    """Every template with its origin and the variables it uses."""
    env, loader = environment(templates_dir)
    rows = []
    for name in loader.list_templates():
        origin, path = loader.locate(name)
        src = path.read_text()
        try:
            used = sorted(meta.find_undeclared_variables(env.parse(src)) - set(env.globals))
        except jinja2.TemplateSyntaxError as exc:
            used = [f"<syntax error line {exc.lineno}: {exc.message}>"]
        rows.append({"name": name, "origin": origin, "path": str(path), "variables": used})
    return rows


def copy_template(name: str, dest_dir: Path | str) -> Path:
    """Copy a shipped template out to start an override from (keeps the backend subfolder)."""
    src = shipped_dir() / name
    if not src.is_file():
        names = [str(p.relative_to(shipped_dir())) for p in shipped_dir().rglob("*.j2")]
        raise RenderError(f"template {name!r} is not shipped; valid: {', '.join(sorted(names))}")
    dest = Path(dest_dir) / name
    if dest.exists():
        raise RenderError(f"{dest} exists already; not overwritten")
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(src.read_text())
    return dest


__all__ = [
    "render_deck",
    "render_target",
    "render_scene",
    "list_templates",
    "copy_template",
    "format_value",
    "shipped_dir",
    "BACKENDS",
    "__version__",
]
