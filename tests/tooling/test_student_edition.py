"""The student edition holds no solution: markers, solution code or key values."""

from __future__ import annotations

import json
import os
import re
import tomllib
from pathlib import Path

import nbformat
import numpy as np
import pytest

from tools import student
from tools.executed import executed
from tools.nbtools import notebooks

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = notebooks()


def solution_lines(nb) -> set[str]:
    """Substantial code lines that appear only inside solution blocks or cells."""
    inside, outside = set(), set()
    for cell in nb.cells:
        tags = set(cell.get("metadata", {}).get("tags", []))
        if cell.cell_type != "code":
            continue
        in_block = False
        for line in cell.source.splitlines():
            s = line.strip()
            if s.startswith(student.BEGIN):
                in_block = True
                continue
            if s.startswith(student.END):
                in_block = False
                continue
            if len(s) < 25 or s.startswith("#"):
                continue
            (inside if in_block or "solution" in tags else outside).add(s)
    return inside - outside


def given_numbers() -> str:
    """All text of the source-data files: numbers there are given, not answers."""
    return "\n".join(
        p.read_text() for p in (ROOT / "data").glob("*.toml") if p.name != "answers.toml"
    )


def key_value_strings() -> set[str]:
    key = tomllib.loads((ROOT / "data" / "answers.toml").read_text())
    out = set()
    for table in key.values():
        for raw in table.values():
            v = raw["value"] if isinstance(raw, dict) and "value" in raw else raw  # a rule table
            if isinstance(v, bool | str):
                continue
            leaves = (
                np.concatenate([np.ravel(v["re"]), np.ravel(v["im"])])
                if isinstance(v, dict)
                else np.ravel(np.asarray(v, dtype=float))
            )
            for x in leaves:
                s = f"{abs(float(x)):.4g}"
                if len(s.replace(".", "").replace("0", "")) >= 4 and "e" not in s:
                    out.add(s)
    return out


RUN = re.compile(r"(?<![\d.])\d[\d.]*")  # a run of digits and dots, not inside another


def numbers_in(text: str) -> set[str]:
    """Every string ``v`` (a number as :func:`key_value_strings` writes it) that occurs in
    ``text`` neither preceded by a digit or a dot nor followed by a digit: each run of
    digits and dots that starts a number, and each of its prefixes that a dot follows.
    One pass over ``text``, where a search per key value took 0.7 s a notebook."""
    found = set()
    for run in RUN.findall(text):
        found.add(run)
        found.update(run[:i] for i, ch in enumerate(run) if ch == "." and i)
    return found


def test_numbers_in_is_the_search_for_each_value():
    text = 'x 12.345, 7.25. 0.5e3 -3.1416 1234 99.9x 4.56.7 [12.3"'
    values = ["12.34", "12.345", "7.25", "0.5", "3.1416", "123", "1234", "99.9", "4.56", "12.3"]

    def searched(v):
        return re.search(rf"(?<![\d.]){re.escape(v)}(?!\d)", text) is not None

    assert {v for v in values if searched(v)} == set(values) & numbers_in(text)
    assert {"12.345", "7.25", "0.5", "3.1416", "1234", "99.9", "4.56", "12.3"} == {
        v for v in values if searched(v)
    }


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_student_notebook_has_no_solution(path):
    nb = nbformat.read(path, as_version=4)
    st = student.student_notebook(nb, path.name)
    text = json.dumps(st)
    assert student.BEGIN not in text and student.END not in text
    for cell in st.cells:
        assert "solution" not in cell.get("metadata", {}).get("tags", [])
        if cell.cell_type == "code":
            assert cell.outputs == [] or "student-output" in cell.metadata.get("tags", [])
            assert "verify(" not in cell.source, "verify( must become check( for students"
    code = {ln.strip() for c in st.cells if c.cell_type == "code" for ln in c.source.splitlines()}
    leaked = sorted(solution_lines(nb) & code)
    assert not leaked, f"solution code in the student edition: {leaked[:3]}"
    given = given_numbers()
    values = sorted(key_value_strings() & numbers_in(text))
    values = [v for v in values if v not in given]
    assert not values, f"answer-key values in the student edition: {values[:5]}"


def test_solution_markers_are_checked():
    bad = nbformat.v4.new_notebook()
    bad.cells = [nbformat.v4.new_code_cell("### BEGIN SOLUTION\nx = 1\n")]
    with pytest.raises(student.SolutionMarkerError, match="without"):
        student.student_notebook(bad)
    ok = nbformat.v4.new_notebook()
    ok.cells = [
        nbformat.v4.new_code_cell(
            "def f():\n    ### BEGIN SOLUTION\n    return 42\n    ### END SOLUTION\n"
            "verify('P1', 'x', f())"
        ),
        nbformat.v4.new_markdown_cell("the answer is 42", metadata={"tags": ["solution"]}),
    ]
    st = student.student_notebook(ok)
    assert len(st.cells) == 1
    assert "return 42" not in st.cells[0].source
    assert "    raise NotImplementedError" in st.cells[0].source  # stub keeps the indentation
    assert "check('P1'" in st.cells[0].source


# ---- item 1 of issue 12: every student edition is well posed and completable ----

from tools.course import cells as course_cells  # noqa: E402

FIXTURE_NB = ROOT / "tests" / "fixtures" / "course" / "00_fixture.ipynb"
ALL = [FIXTURE_NB, *NOTEBOOKS]
# Notebooks that do not yet follow the exercise conventions (strict xfail: remove a
# name once its reworked notebook passes).
UNDECLARED_TODAY: set[str] = set()
PASTED_FAILS_TODAY: set[str] = set()


def _param(path: Path, failing: set[str], group: str | None = None):
    """``group``: an xdist group of its own (one notebook run each, on either worker)."""
    marks = [pytest.mark.xfail(strict=True, reason="not yet in the exercise conventions")]
    marks = marks if path.stem in failing else []
    if group:
        marks.append(pytest.mark.xdist_group(f"{group}-{path.stem}"))
    return pytest.param(path, id=path.stem, marks=marks)


IPYTHON_NAMES = {"display", "get_ipython", "In", "Out", "_", "__", "exit", "quit"}


def undeclared_reads(nb, name: str) -> list[str]:
    """Names a cell of the student edition reads that no stub or given code binds."""
    import builtins

    st = student.student_notebook(nb, name)
    defined = set(dir(builtins)) | IPYTHON_NAMES
    bound_by_cell = []
    for cell in st.cells:
        if cell.cell_type == "code":
            read_, bound = course_cells.names_read_and_bound(cell.source)
            bound_by_cell.append((read_, bound))
    problems = []
    for i, (read_, bound) in enumerate(bound_by_cell):
        missing = sorted(read_ - defined - bound)
        if missing:
            problems.append(f"code cell {i}: {', '.join(missing)}")
        defined |= bound
    return problems


@pytest.mark.parametrize("path", [_param(p, UNDECLARED_TODAY) for p in ALL])
def test_every_name_read_is_declared_by_a_stub_or_given_code(path):
    problems = undeclared_reads(nbformat.read(path, as_version=4), path.name)
    assert not problems, f"{path.stem}: names only a removed solution defines: {problems}"


def test_the_static_check_catches_a_missing_stub():
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell("import numpy as np\nx = np.ones(2)"),
        nbformat.v4.new_code_cell(
            "### BEGIN SOLUTION\ny = 2 * x\nz = [k for k in x]\n### END SOLUTION"
        ),
        nbformat.v4.new_code_cell("def f(a):\n    return a + y\nprint(f(1))"),
    ]
    assert undeclared_reads(nb, "t") == ["code cell 2: y"]
    nb.cells[1].source = "y = ...  # array\n" + nb.cells[1].source
    assert undeclared_reads(nb, "t") == []


def pasted(nb, name: str):
    """The student edition with the instructor's regions pasted back into its stubs."""
    st = student.student_notebook(nb, name)
    regions = [r for c in nb.cells if c.cell_type == "code"
               and student.SOLUTION_TAG not in c.metadata.get("tags", [])
               for r in course_cells.regions(c.source)]  # fmt: skip
    stub = course_cells.STUB.splitlines()
    it = iter(regions)
    for cell in st.cells:
        if cell.cell_type != "code":
            continue
        lines, out, i = cell.source.splitlines(), [], 0
        while i < len(lines):
            if [ln.strip() for ln in lines[i : i + 2]] == stub:
                out.append(next(it))
                i += 2
            else:
                out.append(lines[i])
                i += 1
        cell.source = "\n".join(out)
    assert next(it, None) is None, "more regions than stubs"
    return st


@pytest.mark.parametrize("path", [_param(p, PASTED_FAILS_TODAY, "pasted") for p in ALL])
def test_student_edition_with_the_solutions_pasted_back_runs(path, monkeypatch):
    """A kernel of its own, not the shared execution of the instructor notebook: the program
    differs (no solution-tagged cells, no hidden tests, ``check`` against the hashed
    student key instead of ``verify``), and that difference is what is tested. It costs one
    run of each notebook, kept in build/executed/ (tools.executed, variant "pasted") while
    the notebook, course_lib, the data and the locks stay the same; a kernel that stalls is
    caught by the cell limit and the notebook runs once more (nbtools.execute)."""
    if path == FIXTURE_NB:
        from tools.course import key

        fx = path.parent / "answers.toml"
        target = Path(os.environ.get("TMPDIR", "/tmp")) / f"fixture-key-{os.getpid()}.json"
        target.write_text(key.render(fx, [path]))
        monkeypatch.setenv("COURSE_LIB_KEY", str(target))
    source = pasted(nbformat.read(path, as_version=4), path.name)
    nb = executed(path, source, variant="pasted", frames=False).notebook
    errors, not_yet = [], []
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                errors.append(f"cell {i}: {out['ename']}: {out['evalue'][:200]}")
            text = "".join(out.get("text", ""))
            not_yet += [f"cell {i}: {ln}" for ln in text.splitlines()
                        if ln.startswith(("Not yet", "No answer key"))]  # fmt: skip
    assert not errors, errors
    assert not not_yet, not_yet
