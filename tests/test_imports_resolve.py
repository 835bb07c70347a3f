"""Every `from orchestrator.X import name` in the package, the tests and bench/ names something X
has: a re-export dropped by a refactor or by a linter's fix fails here, not at a user's import."""

from __future__ import annotations

import ast
import importlib

import pytest

from helpers import ROOT

FOLDERS = ("orchestrator", "tests", "bench")


def _imports():
    for folder in FOLDERS:
        for p in sorted((ROOT / folder).rglob("*.py")):
            for n in ast.walk(ast.parse(p.read_text())):
                if isinstance(n, ast.ImportFrom) and not n.level and n.module:
                    if n.module.split(".")[0] == "orchestrator":
                        for a in n.names:
                            if a.name != "*":
                                yield f"{p.relative_to(ROOT)}:{n.lineno}", n.module, a.name


def _resolves(module: str, name: str) -> bool:
    if hasattr(importlib.import_module(module), name):
        return True
    try:
        importlib.import_module(f"{module}.{name}")
    except ImportError:
        return False
    return True


def test_every_orchestrator_import_resolves():
    missing = [
        f"{where}: {mod} has no {name}"
        for where, mod, name in _imports()
        if not _resolves(mod, name)
    ]
    assert not missing, missing


def test_the_check_sees_a_missing_name():
    assert not _resolves("orchestrator.scene.cost", "no_such_name")
    with pytest.raises(ModuleNotFoundError):
        _resolves("orchestrator.no_such_module", "x")
