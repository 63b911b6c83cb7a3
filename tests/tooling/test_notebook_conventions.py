"""Every code cell of every notebook follows the exercise conventions that the release,
the student edition and the hub's leak scan parse (tools.course.cells.exercise): one
hidden block after a verify, stubs before regions... A cell that breaks them fails the
release of that assignment (the hub's student-repo scan met 08's two hidden blocks)."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

from tools.course import cells

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_code_cell_parses_as_an_exercise(path):
    nb = nbformat.read(path, as_version=4)
    graded = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            ex = cells.exercise(cell.source, f"{path.name} cell {i}")
            graded += list(ex.graded) if ex else []
    assert graded, f"{path.name} grades nothing"
