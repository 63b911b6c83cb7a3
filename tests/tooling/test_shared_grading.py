"""The shared grading run's guard (tests/tooling/shared_grading.py): a module that
submits under a student name another module (or the shared ``full``) already uses would
change what the other's tests read, so building the run refuses it before grading."""

from __future__ import annotations

from unittest import mock

import pytest
import shared_grading  # tests/tooling/ is on sys.path (pytest's rootdir insertion)

from tools.course import submissions

A = shared_grading.A


def _first(course, env):
    submissions.submit(course, "alice", A, submissions.solved(course, A))
    return "first"


def _second_rewrites_full(course, env):
    submissions.submit(course, "full", A, submissions.solved(course, A, 1))
    return "second"


def _second_adds_to_alice(course, env):
    (course / "submitted" / "alice" / A / "extra.txt").write_text("mine")
    return "second"


def _second_is_its_own(course, env):
    submissions.submit(course, "bob", A, submissions.solved(course, A))
    return "second"


@pytest.mark.parametrize("second", [_second_rewrites_full, _second_adds_to_alice])
def test_a_module_submitting_under_another_ones_name_is_refused(fixture_release, second):
    registered = {"first": _first, "second": second}
    with fixture_release.copied("shared-guard") as course:
        with (
            mock.patch.dict(shared_grading.SUBMITTERS, registered, clear=True),
            mock.patch.object(shared_grading.SharedRun, "grade") as grade,
        ):
            with pytest.raises(AssertionError, match="second rewrote submissions"):
                shared_grading.build(course, fixture_release.env())
        grade.assert_not_called()


def test_modules_with_names_of_their_own_are_graded_in_one_run(fixture_release):
    registered = {"first": _first, "second": _second_is_its_own}
    with fixture_release.copied("shared-guard") as course:
        with (
            mock.patch.dict(shared_grading.SUBMITTERS, registered, clear=True),
            mock.patch.object(shared_grading.SharedRun, "grade", return_value={"x": 1}) as grade,
        ):
            run = shared_grading.build(course, fixture_release.env())
        grade.assert_called_once()
        assert run.state == {"first": "first", "second": "second"} and run.out == {"x": 1}
        assert sorted(p.name for p in (course / "submitted").iterdir()) == ["alice", "bob", "full"]
