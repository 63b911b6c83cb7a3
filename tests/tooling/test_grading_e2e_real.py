"""Each real notebook graded once end to end through the real pipeline (``make
release``'s release, the sandboxed autograde, the trusted grader, feedback): a perfect
submission scores full marks, the unchanged release 0, and a submission with one graded
value spoiled (tools.course.submissions.one_wrong) loses exactly that test's points.
(``make test`` grades 05 and 08 in part, tests/tooling/test_grading.py, and the
fixture.) Several minutes a notebook: ``slow`` (make test-slow)."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from tools.course import autograde, release, sandbox, submissions
from tools.nbtools import ROOT

#: what this grading found not to hold yet (sec20's report; non-strict until fixed)
NOT_YET: dict[str, str] = {}
STEMS = [
    pytest.param(stem, marks=[pytest.mark.xfail(strict=False, reason=NOT_YET[stem])])
    if stem in NOT_YET
    else stem
    for stem in (
        "01_dynamics_fundamentals",
        "02_hydrodynamic_coefficients",
        "03_submarine_pitch",
        "04_cables",
        "05_ship_steering",
        "06_nyquist_stability",
        "07_lqr_lqg_ltr",
        "08_formation_nyquist",
    )
]
pytestmark = [pytest.mark.grading, pytest.mark.grading_notebooks, pytest.mark.slow]


@pytest.mark.parametrize("stem", STEMS)
def test_a_real_notebook_grades_full_zero_and_one_wrong(stem):
    (ROOT / "build").mkdir(exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f"test-e2e-{stem[:2]}-", dir=ROOT / "build"))
    env = {"COURSE_CELL_TIMEOUT": "300"}  # a loaded machine: the slowest cells take 18-37 s
    try:
        c = tmp / "course"
        with mock.patch.dict(os.environ, env):
            nb_path = ROOT / "notebooks" / f"{stem}.ipynb"
            assert release.release(c, [nb_path], 10, release.POINTS) == {stem: "ok"}
            source = nbformat.read(submissions.paths(c, stem)[0], as_version=4)
            points = {
                x.metadata.nbgrader["grade_id"]: x.metadata.nbgrader["points"]
                for x in source.cells
                if x.metadata.get("nbgrader", {}).get("grade")
            }
            submissions.submit(c, "full", stem, submissions.solved(c, stem))
            submissions.submit(
                c, "blank", stem, nbformat.read(submissions.paths(c, stem)[1], as_version=4)
            )
            wrong, wrong_test = submissions.one_wrong(c, stem)
            submissions.submit(c, "wrong", stem, wrong)
            out = {
                o.student: o
                for o in autograde.autograde(c, jobs=1, sandboxed=sandbox.available() is not None)
            }
        total = sum(points.values())
        assert total > 0
        assert out["full"].max_score == total
        assert out["full"].score == total, out["full"].faults
        assert out["blank"].score == 0, out["blank"].faults
        assert out["wrong"].score == total - points[wrong_test], (wrong_test, out["wrong"].faults)
        for student in out:  # each has its feedback page
            assert list((c / "feedback" / student / stem).glob("*.html")), student
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
