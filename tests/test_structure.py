"""The shape of the package (issue 14): no module of 500 lines or more, no function over 60 lines,
no import circle among orchestrator's modules, and no import from a lower layer to a higher one
(the layers of docs/design.md). Read from the source with ast; nothing is imported."""
from __future__ import annotations

import ast
from pathlib import Path

from helpers import ROOT

PKG = ROOT / "orchestrator"
MAX_MODULE_LINES = 499
MAX_FUNCTION_LINES = 60
# bottom to top (docs/design.md); a module may import from its own layer and the ones below
LAYERS = ["core", "scene", "readers", "analysis", "engines", "decks", "run", "campaign", "checks", "ladder",
          "cli"]


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """orchestrator modules `name` imports (anywhere in the file, lazy imports included)."""
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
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


def test_no_module_of_500_lines_or_more():
    long = {str(p.relative_to(ROOT)): n for p in PKG.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, long


def test_no_function_over_60_lines():
    long = {}
    for p in PKG.rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long[f"{p.relative_to(ROOT)}:{node.name}"] = n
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
    stray = [m for m in _modules() if m != "orchestrator" and _layer(m) is None
             and not m.startswith(("orchestrator.data", "orchestrator.templates"))]
    assert not stray, stray
    for layer in LAYERS:
        doc = ast.get_docstring(ast.parse((PKG / layer / "__init__.py").read_text())) or ""
        assert len(doc.strip().splitlines()) == 2, f"{layer}/__init__.py: two lines on what it owns"


def test_the_checks_can_fail():
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]
    assert _layer("orchestrator.cli.main") > _layer("orchestrator.scene.model")
