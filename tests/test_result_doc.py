"""The typed reader of result.json (run.result.read_result) gives back the document as written: the
campaign tables, regress and the ladders read every result through it (issue 14)."""

from __future__ import annotations

import json

import pytest

from helpers import ROOT
from orchestrator.run.result import RunStatus, is_finished, read_result

DOCS = sorted((ROOT / "tests").glob("data/legacy_campaign/out/runs/*/result.json")) + sorted(
    (ROOT / "tests" / "reference" / "regression").glob("*/ci/result.json")
)


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_read_result_is_the_document_as_written(path):
    res = read_result(path.parent)
    assert res is not None and res.status is RunStatus.ok and res.finished
    assert res.to_dict() == json.loads(path.read_text())


def test_unreadable_result_is_none_and_finished_is_decided_once(tmp_path):
    assert read_result(tmp_path) is None
    (tmp_path / "result.json").write_text("{not json")
    assert read_result(tmp_path) is None
    assert [is_finished(s) for s in RunStatus] == [True, True, False, False]
    assert is_finished("ok") and not is_finished(None)
