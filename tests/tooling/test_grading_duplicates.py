"""Duplicate cells: one rule in the whole pipeline, the first copy counts
(course_lib.grader.repair.first_copies), for the repairs before execution and for the
trusted scores after it. No kernel and no course folder: a fake gradebook."""

from __future__ import annotations

import json
from types import SimpleNamespace
from unittest import mock

import nbformat
import pytest

from course_lib.grader import repair, trusted
from course_lib.handin import HAND_IN_MIME, to_plain

pytestmark = pytest.mark.grading

GID = "test-FX-total"
TOTAL = 6.875


def _test_cell(value: float):
    cell = nbformat.v4.new_code_cell("check('FX', 'total', total)")
    cell.metadata["nbgrader"] = {"grade": True, "solution": False, "grade_id": GID,
                                 "points": 1.0, "locked": True}  # fmt: skip
    text = json.dumps({"problem": "FX", "name": "total", "value": to_plain(value)})
    cell.outputs = [nbformat.v4.new_output("display_data", data={HAND_IN_MIME: text})]
    return cell


class FakeGradebook:
    """What SaveAutoGrades touches: find_grade, find_comment, db.commit."""

    def __init__(self, url):
        self.grades: dict[str, SimpleNamespace] = {}
        self.db = SimpleNamespace(commit=lambda: None)
        FakeGradebook.last = self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def find_grade(self, gid, *_):
        return self.grades.setdefault(
            gid, SimpleNamespace(max_score=1.0, manual_score=None, auto_score=None)
        )

    def find_comment(self, *_):
        return SimpleNamespace(auto_comment=None)


def _score(values: list[float], tmp_path) -> tuple[float, list]:
    key = {
        "entries": {"FX": {"total": {"value": to_plain(TOTAL), "floor": 1e-12, "rtol": 1e-3}}},
        "tests": {"A": {GID: [{"kind": "value", "problem": "FX", "name": "total"}]}},
    }
    path = tmp_path / "key.json"
    path.write_text(json.dumps(key))
    nb = nbformat.v4.new_notebook()
    nb.cells = [_test_cell(v) for v in values]
    resources = {"nbgrader": {"notebook": "A", "assignment": "A", "student": "s", "db_url": ""}}
    grader = trusted.TrustedGrades(key_file=str(path))
    with mock.patch("nbgrader.preprocessors.saveautogrades.Gradebook", FakeGradebook):
        nb, _ = grader.preprocess(nb, resources)
    return FakeGradebook.last.grades[GID].auto_score, nb.cells


@pytest.mark.parametrize(("values", "score"), [([TOTAL, 1.0], 1.0), ([1.0, TOTAL], 0.0)])
def test_the_trusted_score_is_the_first_copys(values, score, tmp_path):
    got, cells = _score(values, tmp_path)
    assert got == score
    assert "the first copy is graded" in cells[1].outputs[0].text


def test_repairs_and_scores_keep_the_same_copy():
    nb = nbformat.v4.new_notebook()
    nb.cells = [_test_cell(TOTAL), _test_cell(1.0), _test_cell(2.0)]
    first = repair.first_copies(nb.cells)
    assert first == {GID: 0}
    known = {GID: repair._canonical(GID, True, SimpleNamespace(max_score=1.0), False)}
    notes = repair.RepairCells._dedupe(nb, known)
    assert [c.metadata.get("nbgrader", {}).get("grade_id") for c in nb.cells] == [GID, None, None]
    assert notes == [f"cell {GID} appears more than once: the first copy is graded"] * 2
