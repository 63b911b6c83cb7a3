"""The README is the wheel's metadata (pyproject's ``readme``), which every student
receives: it names no method test's reference (the hub's leak scan refuses one there,
and found two when the README gave real ones as examples)."""

from __future__ import annotations

from tools.course import leaks
from tools.nbtools import ROOT, notebooks


def test_the_readme_names_no_method_test_reference():
    refs = leaks.method_references(list(notebooks()))
    assert refs, "the notebooks' method tests were not found"
    readme = (ROOT / "README.md").read_text()
    assert not sorted(r for r in refs if r in readme)
