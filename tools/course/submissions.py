"""Made-up submissions for the tests and the benchmark, from a built course.

All start from the released notebook (what a student receives) and paste in the
instructor's answer cells from the source notebook, as a student who solved them
would: :func:`solved` (all, or the first ``n`` answer cells), :func:`one_wrong` (all
solved, one graded value spoiled), :func:`with_code` (one answer cell replaced).
"""

from __future__ import annotations

import ast
import copy
from pathlib import Path

import nbformat

WRONG = """
def _spoil(v):  # a wrong answer of the same type
    import numpy as _np
    if isinstance(v, bool | _np.bool_):
        return not v
    if isinstance(v, str):
        return v + " (wrong)"
    return _np.asarray(v) * 1.5 + 0.75
{name} = _spoil({name})"""


def _nbg(cell) -> dict:
    return cell.get("metadata", {}).get("nbgrader", {})


def answer_ids(nb) -> list[str]:
    return [_nbg(c)["grade_id"] for c in nb.cells if _nbg(c).get("solution")]


def test_ids(nb) -> list[str]:
    return [_nbg(c)["grade_id"] for c in nb.cells if _nbg(c).get("grade")]


def paths(course: Path, assignment: str) -> tuple[Path, Path]:
    return (
        course / "source" / assignment / f"{assignment}.ipynb",
        course / "release" / assignment / f"{assignment}.ipynb",
    )


def solved(course: Path, assignment: str, n: int | None = None):
    """The released notebook with the first ``n`` answer cells solved (all if None)."""
    src_path, rel_path = paths(course, assignment)
    source = nbformat.read(src_path, as_version=4)
    nb = nbformat.read(rel_path, as_version=4)
    answers = {_nbg(c)["grade_id"]: c.source for c in source.cells if _nbg(c).get("solution")}
    ids = answer_ids(nb)
    keep = set(ids if n is None else ids[:n])
    for c in nb.cells:
        gid = _nbg(c).get("grade_id")
        if gid in keep:
            c.source = answers[gid]
    return nb


def with_code(nb, grade_id: str, code: str, append: bool = False):
    """A copy of ``nb`` whose cell ``grade_id`` holds ``code`` (or has it appended)."""
    nb = copy.deepcopy(nb)
    for c in nb.cells:
        if _nbg(c).get("grade_id") == grade_id:
            c.source = (c.source + "\n" + code) if append else code
            return nb
    raise KeyError(grade_id)


def wrong_target(course: Path, assignment: str) -> tuple[str, str, str]:
    """(answer cell id, test cell id, variable) of a graded value that no later cell
    reads: spoiling it costs exactly that test's points."""
    source = nbformat.read(paths(course, assignment)[0], as_version=4)
    cells = source.cells
    answer = None
    candidates = []
    for i, c in enumerate(cells):
        m = _nbg(c)
        if m.get("solution"):
            answer = m["grade_id"]
        elif m.get("grade") and answer:
            visible = c.source.split("### BEGIN HIDDEN TESTS")[0]  # the check, maybe multi-line
            body = ast.parse(visible).body  # a method test's visible part is a comment
            call = body[0].value if body else None  # type: ignore[attr-defined]
            args = call.args if isinstance(call, ast.Call) else []
            if len(args) >= 3 and isinstance(args[2], ast.Name):
                var = args[2].id
                later = "\n".join(x.source for x in cells[i + 1 :] if x.cell_type == "code")
                if not _reads(later, var):
                    candidates.append((answer, m["grade_id"], var))
    if not candidates:
        raise LookupError(f"{assignment}: no graded value that no later cell reads")
    return candidates[-1]


def _reads(code: str, name: str) -> bool:
    try:
        tree = ast.parse(code)
    except SyntaxError:
        return name in code
    return any(isinstance(n, ast.Name) and n.id == name for n in ast.walk(tree))


def one_wrong(course: Path, assignment: str):
    """All solved, the value of one graded answer spoiled; returns (nb, test id)."""
    answer, test, var = wrong_target(course, assignment)
    nb = with_code(solved(course, assignment), answer, WRONG.format(name=var), append=True)
    return nb, test


def submit(course: Path, student: str, assignment: str, nb=None, raw: bytes | None = None):
    folder = course / "submitted" / student / assignment
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{assignment}.ipynb"
    if raw is not None:
        target.write_bytes(raw)
    else:
        nbformat.write(nb, target)
    return target
