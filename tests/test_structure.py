"""The shape of the package (issues 14, 25): no module over 450 lines, no function over 50 lines,
no import circle among orchestrator's modules, and no import from a lower layer to a higher one
(the layers of docs/design.md). Read from the source with ast; nothing is imported."""

from __future__ import annotations

import ast
from pathlib import Path

from helpers import ROOT

PKG = ROOT / "orchestrator"
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 50
# bottom to top (docs/design.md); a module may import from its own layer and the ones below
# (engines below scene since issue 25: a run's numbers and its bed_from ask the engine registry)
LAYERS = [
    "core",
    "readers",
    "engines",
    "scene",
    "analysis",
    "decks",
    "run",
    "campaign",
    "checks",
    "ladder",
    "cli",
]


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _type_checking_only(tree: ast.AST) -> set[int]:
    """ids of the import nodes under `if TYPE_CHECKING:` (annotations only: never executed)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            out.update(id(n) for b in node.body for n in ast.walk(b))
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """orchestrator modules `name` imports (anywhere in the file, lazy imports included; an
    import under `if TYPE_CHECKING:` names a type for annotations and runs never, so it is not
    counted)."""
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    skip = _type_checking_only(tree)
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            mods = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for m in mods:
            while m and m not in known:
                m = m.rpartition(".")[0]
            if m and m != name and m != "orchestrator":
                found.add(m)
    return found


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {n: _imports(n, p, set(mods)) for n, p in mods.items()}


def _layer(mod: str) -> int | None:
    parts = mod.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), excluding a package's face
    importing its own modules (`scene/__init__` re-exporting `scene.model`)."""
    edges = {n: {m for m in ms if not m.startswith(n + ".")} for n, ms in graph.items()}
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def _function_lengths() -> dict[str, int]:
    """Length in lines (end_lineno - lineno + 1) of every function, keyed "path:name"."""
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                key = f"{p.relative_to(ROOT)}:{node.name}"
                out[key] = max(out.get(key, 0), node.end_lineno - node.lineno + 1)
    return out


def test_no_module_over_450_lines():
    long = {
        str(p.relative_to(ROOT)): n
        for p in PKG.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert not long, long


def test_no_function_over_50_lines():
    long = {k: n for k, n in _function_lengths().items() if n > MAX_FUNCTION_LINES}
    assert not long, long


def test_no_import_circle():
    assert _cycles(_graph()) == []


def test_no_import_from_a_lower_layer_to_a_higher_one():
    upward = []
    for mod, deps in _graph().items():
        lm = _layer(mod)
        for d in deps:
            ld = _layer(d)
            if lm is not None and ld is not None and ld > lm:
                upward.append(f"{mod} -> {d}")
    assert not upward, upward


def test_every_module_lives_in_a_layer_and_every_layer_says_what_it_owns():
    stray = [
        m
        for m in _modules()
        if m != "orchestrator"
        and _layer(m) is None
        and not m.startswith(("orchestrator.data", "orchestrator.templates"))
    ]
    assert not stray, stray
    for layer in LAYERS:
        doc = ast.get_docstring(ast.parse((PKG / layer / "__init__.py").read_text())) or ""
        assert len(doc.strip().splitlines()) == 2, f"{layer}/__init__.py: two lines on what it owns"


def test_the_checks_can_fail():
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]
    assert _layer("orchestrator.cli.main") > _layer("orchestrator.scene.model")


ENGINE_NAMES = {"lammps", "liggghts"}
"""Names no code outside orchestrator/engines/ (and templates/) compares (issue 25): the engines
registry (orchestrator/engines/registry.py) answers every question that depends on the engine."""


def _is_name(node) -> bool:
    """A string literal that is an engine's name (any case), or a tuple/list/set holding one."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value.lower() in ENGINE_NAMES
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_is_name(e) for e in node.elts)
    return False


def engine_name_dispatch(source: str) -> list[int]:
    """Lines of `source` that dispatch on an engine's name: a comparison (==, !=, in, not in,
    is) with one, a match/case on one, a dict with one as a key, a subscript or .get/.pop by one."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        sides = [node.left, *node.comparators] if isinstance(node, ast.Compare) else []
        if any(_is_name(x) for x in sides):
            lines.append(node.lineno)
        elif isinstance(node, ast.match_case) and any(
            isinstance(p, ast.MatchValue) and _is_name(p.value) for p in ast.walk(node.pattern)
        ):
            lines.append(node.pattern.lineno)
        elif isinstance(node, ast.Dict) and any(k is not None and _is_name(k) for k in node.keys):
            lines.append(node.lineno)
        elif (
            isinstance(node, ast.Subscript)
            and _is_name(node.slice)
            and not (isinstance(node.value, ast.Name) and node.value.id == "Literal")
        ):
            lines.append(node.lineno)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr in ("get", "pop")
            and node.args
            and _is_name(node.args[0])
        ):
            lines.append(node.lineno)
    return sorted(lines)


def test_no_code_outside_engines_compares_an_engine_name():
    """A third engine gets no one else's physics by an `else`: outside engines/ the code asks the
    registry (engines/registry.py), it never compares a backend's name."""
    found = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(PKG)
        if rel.parts[0] in ("engines", "templates"):
            continue
        if lines := engine_name_dispatch(p.read_text()):
            found[str(p.relative_to(ROOT))] = lines
    assert not found, found


def test_the_engine_name_check_can_fail():
    src = (
        'if backend == "liggghts":\n    pass\nx = b in ("lammps", "other")\n'
        'match b:\n    case "lammps":\n        pass\nt = {"lammps": 1}\ny = tab["LIGGGHTS"]\n'
        'z = tab.get("lammps", 0)\nok = backend == other and f("lammps")\n'
        'law: Literal["paper", "liggghts"] = "paper"\n'
    )
    assert engine_name_dispatch(src) == [1, 3, 5, 7, 8, 9]
