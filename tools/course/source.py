"""Instructor notebook -> nbgrader source notebook, with the cell metadata generated
from our markers (never edited by hand).

* a code cell with a region -> an *autograded answer* cell (``solution: true``) that
  ends before the cell's first graded verify (nbgrader replaces the region by its stub
  and keeps the stub declarations);
* each graded ``course_lib.verify(...)`` (with its hidden block) -> its own
  *autograded test* cell (``grade: true``, ``points`` from ``data/points.toml``, default
  1). Its visible text is the student's ``course_lib.check(...)``; its hidden part
  (``### BEGIN HIDDEN TESTS``, restored by nbgrader at grading time) only hands the
  value in (:func:`course_lib.answers.hand_in`): the score is computed by the grader's
  own process (:mod:`course_lib.grader.trusted`). The second-way blocks stay in the
  instructor edition (nbval runs them); they no longer decide a grade;
* each ``course_lib.answers.verify_method(...)`` in a hidden block -> its own test
  cell whose hidden part names the student's function for the grader
  (:func:`course_lib.handin.hand_in_later`): the release moves its cases and reference
  to the instructor's side file (:mod:`course_lib.grader.references`), and the grader
  calls the function on the hidden cases after the notebook's last cell (so the
  feedback can show every output of the student's cells: none was made after a hidden
  input reached the kernel). A change of this form needs a new release;
* other code cells -> *read-only* cells (nbgrader restores their source at grading), with
  ``verify(`` -> ``check(``; markdown cells stay plain; cells tagged ``solution`` go.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import nbformat

from ..nbtools import ROOT
from . import cells

POINTS = ROOT / "data" / "points.toml"
SCHEMA = 3
HAND_IN = "from course_lib.answers import hand_in as _hand_in"
HAND_IN_LATER = "from course_lib.handin import hand_in_later as _hand_in_later"
_ID = re.compile(r"[^A-Za-z0-9_-]+")


def load_points(path: Path = POINTS) -> dict[str, dict[str, float]]:
    """``data/points.toml``: ``[P26] A_from_coefficients = 2`` overrides the default 1."""
    if not path.exists():
        return {}
    table = tomllib.loads(path.read_text(encoding="utf-8"))
    for problem, entries in table.items():
        if not isinstance(entries, dict):
            raise ValueError(f"{path.name}: [{problem}] must be a table of name = points")
        for name, pts in entries.items():
            if isinstance(pts, bool) or not isinstance(pts, int | float) or pts < 0:
                raise ValueError(
                    f"{path.name}: [{problem}] {name} must be points >= 0, got {pts!r}"
                )
    return table


def points_for(points: dict, problem: str, name: str) -> float:
    return float(points.get(problem, {}).get(name, 1))


def cell_id(text: str) -> str:
    """A valid nbformat/nbgrader id (letters, digits, - and _; at most 64 characters)."""
    return _ID.sub("_", text)[:64]


def _meta(grade_id: str, *, solution: bool, grade: bool, locked: bool, points: float = 0):
    nb = {
        "grade": grade,
        "grade_id": grade_id,
        "locked": locked,
        "schema_version": SCHEMA,
        "solution": solution,
    }
    if grade:
        nb["points"] = points
    return {"nbgrader": nb}


def test_source(g: cells.Graded) -> str:
    """The test cell: the visible check (a method test: a comment), the hidden hand-in."""
    if g.kind == "method":
        m = g.method
        visible = (
            f"# [{g.problem}] {g.name}: at grading time your function {m['function']} is "
            "called on inputs you do not see, and its results are compared with the key's."
        )
        kw = "".join(f", {k}={m[k]!r}" for k in ("rtol", "atol") if k in m)
        call = (
            f"_hand_in_later({g.problem!r}, {g.name!r}, {m['function']}, "
            f"{list(m['cases'])!r}, reference={m['reference']!r}{kw})"
        )
        body = [HAND_IN_LATER, call]
    else:
        visible = cells.to_check(g.statement)
        body = [HAND_IN, f"_hand_in({g.problem!r}, {g.name!r}, {g.value})"]
    return "\n".join([visible, cells.BEGIN_HIDDEN, *body, cells.END_HIDDEN])


#: the students' kernel (the kernelspec ``python3``, ipykernel), as JupyterLab names it
KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}


def kernel_language_info(python: str | Path | None = None) -> dict:
    """The ``language_info`` that the students' kernel reports in its ``kernel_info``
    reply (ipykernel's, Python version included), which JupyterLab writes into a
    notebook's metadata as soon as the kernel is up. A released notebook that stores
    exactly this one is not "modified" by that: with the repository's minimal
    ``language_info`` (deterministic across Python versions: tools.nbtools), every
    freshly opened release was dirty, and closing it asked the student to save changes
    they never made. ``python``: the interpreter of the students' kernels (the hub's
    environment, or the Python it is built from), asked for its version only (the rest
    is ipykernel's, the same pin in both environments); default this one.

    >>> info = kernel_language_info()
    >>> info["name"], info["pygments_lexer"], info["mimetype"]
    ('python', 'ipython3', 'text/x-python')
    """
    import json
    import subprocess
    import sys

    from ipykernel.ipkernel import IPythonKernel

    info = json.loads(json.dumps(IPythonKernel.language_info))
    if python is not None and Path(python) != Path(sys.executable):
        code = "import sys; print(sys.version.split()[0])"
        version = subprocess.run(
            [str(python), "-I", "-c", code], capture_output=True, text=True, check=True
        ).stdout.strip()
        info["version"] = version
        info["codemirror_mode"]["version"] = int(version.split(".")[0])
    return info


def source_notebook(
    nb: nbformat.NotebookNode,
    stem: str,
    points: dict | None = None,
    language_info: dict | None = None,
) -> nbformat.NotebookNode:
    """The nbgrader source notebook of one instructor notebook; its metadata name the
    students' kernel and its ``language_info`` (default :func:`kernel_language_info`),
    which the release keeps."""
    points = load_points() if points is None else points
    out = nbformat.v4.new_notebook()
    info = kernel_language_info() if language_info is None else language_info
    out.metadata = nbformat.from_dict({"kernelspec": dict(KERNELSPEC), "language_info": info})
    seen: set[str] = set()

    def unique(base: str) -> str:
        gid, k = cell_id(base), 2
        while gid in seen:
            gid = cell_id(f"{base}_{k}")
            k += 1
        seen.add(gid)
        return gid

    def add(cell_type: str, source: str, meta: dict | None, gid: str | None = None) -> None:
        new = (nbformat.v4.new_code_cell if cell_type == "code" else nbformat.v4.new_markdown_cell)(
            source
        )
        if meta:
            new.metadata.update(meta)
        new.id = gid or unique(f"plain-{len(out.cells):03d}")
        out.cells.append(new)

    for i, cell in enumerate(nb.cells):
        where = f"{stem} cell {i}"
        tags = set(cell.get("metadata", {}).get("tags", []))
        if cells.SOLUTION_TAG in tags:
            continue
        if cell.cell_type != "code":
            add(cell.cell_type, cell.source, None)
            continue
        ex = cells.exercise(cell.source, where)
        if ex is None:
            gid = unique(f"given-{i:03d}")
            src = cells.to_check(cell.source)
            add("code", src, _meta(gid, solution=False, grade=False, locked=True), gid)
            continue
        first = ex.graded[0] if ex.graded else None
        base = f"answer-{first.problem}-{first.name}" if first else f"answer-{i:03d}"
        gid = unique(base)
        answer = cells.to_check(ex.answer)
        add("code", answer, _meta(gid, solution=True, grade=False, locked=False), gid)
        for g in ex.graded:
            gid = unique(f"test-{g.problem}-{g.name}")
            pts = points_for(points, g.problem, g.name)
            meta = _meta(gid, solution=False, grade=True, locked=True, points=pts)
            add("code", test_source(g), meta, gid)
    return out


def graded_entries(nb: nbformat.NotebookNode, stem: str) -> list[cells.Graded]:
    """The graded verifies of an instructor notebook, in order."""
    out: list[cells.Graded] = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code" or cells.SOLUTION_TAG in cell.metadata.get("tags", []):
            continue
        ex = cells.exercise(cell.source, f"{stem} cell {i}")
        if ex is not None:
            out.extend(ex.graded)
    return out
