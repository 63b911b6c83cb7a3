"""The method tests of a notebook, read from its source, for the key tests of tests/key/.

Each ``verify_method`` call in a notebook's hidden tests is read once, with
:func:`tools.course.cells.exercise` (the parser the release uses), so the key tests run
the notebook's own unseen cases: an independent implementation must pass them and a
function with a typical mistake must fail them. No kernel, no nbgrader.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import nbformat

from course_lib.answers import verify_method
from tools.course import cells as course_cells

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def method_tests(notebook: str) -> dict[str, dict]:
    """``{function name: the call's cases, reference, rtol/atol and problem}`` of a notebook
    (its file name in ``notebooks/``)."""
    out = {}
    for i, cell in enumerate(nbformat.read(NOTEBOOKS / notebook, as_version=4).cells):
        if cell.cell_type != "code":
            continue
        ex = course_cells.exercise(cell.source, f"{notebook} cell {i}")
        for g in ex.graded if ex else ():
            if g.kind == "method":
                out[g.name] = dict(g.method, problem=g.problem)
    return out


def grade(methods: dict[str, dict], name: str, function: Callable) -> None:
    """Run the method test ``name`` of ``methods`` on ``function`` (raises AnswerMismatch)."""
    m = methods[name]
    grading = {k: m[k] for k in ("rtol", "atol") if k in m}
    verify_method(m["problem"], name, function, m["cases"], m["reference"], **grading)


def key_tests(notebook: str, right: dict[str, Callable], wrong: dict) -> tuple[Callable, ...]:
    """The three key tests of a notebook's method tests, for its test module to bind:
    every method test is covered by ``right`` and ``wrong``; each independent right
    function (``right[name]``) passes the hidden cases; each typical mistake
    (``wrong[name]``: a function, or ``{mistake: function}``) fails them."""
    import pytest

    from course_lib.answers import AnswerMismatch

    methods = method_tests(notebook)
    mistakes = {n: w if isinstance(w, dict) else {"a typical mistake": w} for n, w in wrong.items()}

    def test_every_method_test_is_covered_here():
        assert set(methods) == set(right) == set(mistakes)

    @pytest.mark.parametrize("name", sorted(right))
    def test_an_independent_right_function_passes_the_hidden_cases(name):
        grade(methods, name, right[name])

    @pytest.mark.parametrize(
        ("name", "mistake"), [(n, m) for n in sorted(mistakes) for m in mistakes[n]], ids=str
    )
    def test_a_typical_mistake_fails_the_hidden_cases(name, mistake):
        with pytest.raises(AnswerMismatch):
            grade(methods, name, mistakes[name][mistake])

    return (
        test_every_method_test_is_covered_here,
        test_an_independent_right_function_passes_the_hidden_cases,
        test_a_typical_mistake_fails_the_hidden_cases,
    )
