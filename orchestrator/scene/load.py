"""Loading a scene: presets, TOML files (with a `base` preset), `--set KEY=VALUE`, --g-eff and
--seed, and pydantic's validation errors turned into a SpecError naming the key path, the value and
the range.
"""

from __future__ import annotations

import json
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ValidationError

from orchestrator.core.errors import SpecError
from orchestrator.core.io import read_toml
from orchestrator.scene.gravity import parse_g_eff
from orchestrator.scene.model import Scene


def _presets_dir():
    return resources.files("orchestrator").joinpath("data/presets")


def preset_names() -> list[str]:
    return sorted(p.name[:-5] for p in _presets_dir().iterdir() if p.name.endswith(".toml"))


def _preset_data(name: str) -> dict:
    f = _presets_dir().joinpath(f"{name}.toml")
    return tomllib.loads(f.read_text())


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def scene_data(source: str | Path | dict, _depth: int = 0) -> dict:
    """Raw (unvalidated) scene dict from a preset name, TOML path or dict, with `base` resolved."""
    if _depth > 8:
        raise SpecError(
            "base: presets nest more than 8 deep", path="base", value=None, valid="<= 8 levels"
        )
    if isinstance(source, dict):
        data = dict(source)
    elif isinstance(source, str) and source in preset_names():
        data = _preset_data(source)
    elif isinstance(source, (str, Path)) and (
        str(source).endswith(".toml") or Path(source).exists()
    ):
        data = read_toml(
            source, "scene", f"a preset name ({', '.join(preset_names())}) or an existing TOML file"
        )
        if isinstance(data.get("templates"), str) and not Path(data["templates"]).is_absolute():
            data["templates"] = str(Path(source).resolve().parent / data["templates"])
        if isinstance(data.get("bed_from"), str) and _is_relative_folder(
            data["bed_from"], Path(source)
        ):
            data["bed_from"] = str(Path(source).resolve().parent / data["bed_from"])
    else:
        raise SpecError(
            f"scene {str(source)!r}: not a preset or a TOML file; valid: "
            f"{', '.join(preset_names())} or a path to a .toml file",
            path="scene",
            value=str(source),
            valid="preset or file",
        )
    if "base" in data:
        base = data.pop("base")
        if not isinstance(base, str) or base not in preset_names():
            raise SpecError(
                f"base = {base!r}: unknown preset; valid: {', '.join(preset_names())}",
                path="base",
                value=base,
                valid=", ".join(preset_names()),
            )
        data = _deep_merge(scene_data(base, _depth + 1), data)
    if "g_eff" in data:
        if "g_eff_m_s2" in data:
            raise SpecError(
                "g_eff and g_eff_m_s2 both given; valid: one of them",
                path="g_eff",
                value=data["g_eff"],
                valid="one of g_eff, g_eff_m_s2",
            )
        data["g_eff_m_s2"] = data.pop("g_eff")
    return data


def _is_relative_folder(value: str, source: Path) -> bool:
    """A relative path (not a backend name or bed key of `bed_from`) that exists beside the scene
    file."""
    return not Path(value).is_absolute() and (Path(source).resolve().parent / value).is_dir()


def parse_set(item: str) -> tuple[str, Any]:
    """Parse one ``--set key.path=value``; the value is read as a TOML value (number, bool,
    string)."""
    if "=" not in item:
        raise SpecError(
            f"--set {item!r}: expected key=value", path="--set", value=item, valid="key=value"
        )
    key, raw = item.split("=", 1)
    key = key.strip()
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key):
        raise SpecError(
            f"--set {item!r}: bad key {key!r}; valid: dotted field names like intruder.radius_m",
            path="--set",
            value=item,
            valid="dotted field name",
        )
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word: a string (validated by the field it lands in)
    return key, value


def apply_sets(data: dict, sets: list[tuple[str, Any]]) -> dict:
    data = json.loads(json.dumps(data))  # deep copy of plain data
    for key, value in sets:
        parts = key.split(".")
        if parts[0] == "g_eff":
            parts[0] = "g_eff_m_s2"
        node = data
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise SpecError(
                    f"--set {key}: {p} is not a table", path=key, value=value, valid="a field path"
                )
            node = nxt
        node[parts[-1]] = value
    return data


def load_scene(
    source: str | Path | dict,
    *,
    sets: list[str] | None = None,
    g_eff: object = None,
    seed: int | None = None,
    bed_from: str | None = None,
) -> Scene:
    """Resolve a scene: preset or TOML file, then ``--set`` overrides, then --g-eff, --seed and
    --bed-from (a folder made absolute)."""
    data = scene_data(source)
    pairs = [parse_set(s) for s in (sets or [])]
    if g_eff is not None:
        pairs.append(("g_eff_m_s2", parse_g_eff(g_eff, path="--g-eff")))
    if seed is not None:
        pairs.append(("seed", seed))
    if bed_from is not None:
        pairs.append(
            ("bed_from", str(Path(bed_from).resolve()) if Path(bed_from).is_dir() else bed_from)
        )
    data = apply_sets(data, pairs)
    return validate_scene(data)


def validate_scene(data: dict) -> Scene:
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise spec_error_from(exc, Scene) from None


def _field_range(model: type[BaseModel], loc: tuple) -> str:
    """Human-readable valid range of the field at `loc` from its Field constraints."""
    cls: Any = model
    info = None
    for part in loc:
        if (
            not (isinstance(cls, type) and issubclass(cls, BaseModel))
            or part not in cls.model_fields
        ):
            return ""
        info = cls.model_fields[part]
        ann = info.annotation
        args = getattr(ann, "__args__", ())
        cls = next(
            (a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)), ann
        )
    if info is None:
        return ""
    bounds = {}
    for m in info.metadata:
        for k in ("gt", "ge", "lt", "le"):
            if getattr(m, k, None) is not None:
                bounds[k] = getattr(m, k)
    lo = (
        f"> {bounds['gt']:g}"
        if "gt" in bounds
        else (f">= {bounds['ge']:g}" if "ge" in bounds else "")
    )
    hi = (
        f"< {bounds['lt']:g}"
        if "lt" in bounds
        else (f"<= {bounds['le']:g}" if "le" in bounds else "")
    )
    ann = info.annotation
    lits = getattr(ann, "__args__", None)
    if getattr(ann, "__origin__", None) is Literal and lits:
        return "one of " + ", ".join(repr(x) for x in lits)
    return " and ".join(x for x in (lo, hi) if x)


def spec_error_from(exc: ValidationError, model: type[BaseModel]) -> SpecError:
    """One SpecError naming key path, value and valid range (first problem first; the rest
    listed)."""
    msgs = []
    first = None
    for err in exc.errors(include_url=False):
        loc = tuple(p for p in err["loc"] if not isinstance(p, int) or True)
        path = ".".join(str(p) for p in loc) or "(scene)"
        value = err.get("input")
        rng = _field_range(model, tuple(str(p) for p in loc))
        etype = err["type"]
        if etype == "extra_forbidden":
            parent = loc[:-1]
            allowed = _allowed_keys(model, parent)
            msg = f"{path}: unknown key; valid keys here: {allowed}"
        elif etype == "missing":
            msg = f"{path}: required field is missing" + (f"; valid: {rng}" if rng else "")
        elif etype.endswith("_type") or etype in ("model_type", "dict_type"):
            msg = f"{path} = {value!r}: wrong type ({err['msg'].lower()})" + (
                f"; valid: {rng}" if rng else ""
            )
        elif etype == "value_error" and not loc:
            msg = err["msg"].removeprefix("Value error, ")
            path = _path_from_message(msg)
        else:
            text = err["msg"].removeprefix("Value error, ")
            said = text.lower() if text[:1].isupper() and " " in text else text
            msg = f"{path} = {value!r}: {said}"
            if rng and "valid:" not in msg:
                msg += f"; valid: {rng}"
        msgs.append(msg)
        if first is None:
            first = (path, value, rng)
    text = (
        msgs[0]
        if len(msgs) == 1
        else msgs[0] + f" (and {len(msgs) - 1} more: " + "; ".join(msgs[1:]) + ")"
    )
    path, value, rng = first or ("", None, "")
    return SpecError(text, path=path, value=value, valid=rng)


def _path_from_message(msg: str) -> str:
    m = re.match(r"([a-z_]+\.[A-Za-z_]+)", msg)
    return m.group(1) if m else "(scene)"


def _allowed_keys(model: type[BaseModel], parent: tuple) -> str:
    cls: Any = model
    for part in parent:
        if (
            not (isinstance(cls, type) and issubclass(cls, BaseModel))
            or part not in cls.model_fields
        ):
            return "?"
        ann = cls.model_fields[part].annotation
        args = getattr(ann, "__args__", ())
        cls = next(
            (a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)), ann
        )
    if isinstance(cls, type) and issubclass(cls, BaseModel):
        keys = list(cls.model_fields)
        if cls is Scene:
            keys = ["base", "g_eff"] + keys
        return ", ".join(keys)
    return "?"


def field_docs() -> list[dict]:
    """Every scene field with its type, default, range and meaning (for docs and `templates
    list`)."""
    rows = []

    def walk(model: type[BaseModel], prefix: str):
        for name, info in model.model_fields.items():
            ann = info.annotation
            args = getattr(ann, "__args__", ())
            sub = next(
                (a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)), None
            )
            path = f"{prefix}{name}"
            if sub is not None:
                walk(sub, path + ".")
                continue
            rows.append(
                {
                    "path": path,
                    "default": info.default if info.default is not None else "None",
                    "range": _field_range(Scene, tuple(path.split("."))),
                    "meaning": info.description or "",
                }
            )

    walk(Scene, "")
    return rows
