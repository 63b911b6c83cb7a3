"""Both editions of every committed notebook: no prose points at a slider, figure or printed
output that the page does not show near it (issue 22, item 1), and the instructor edition
reads as a worked solution: no solution or hidden-test markers, no tooling comments, no
stray reprs, every checked answer shown as one "✓ verified" mark (item 2).

These read the stored outputs (what ``make regen`` writes and the handout build shows)
through the handout build's own preparation (:func:`tools.handout_render.prepare`): no
kernel, no browser. A failure names the notebook, the edition, the cell and the phrase.
"""

from __future__ import annotations

import re

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_output

from tools import handout_cells as hc
from tools.handout_prose import absent_references, edition_notebook
from tools.nbtools import notebooks, read

EDITIONS = ("instructor", "student")
CASES = [(p, ed) for p in notebooks() for ed in EDITIONS]
MARKERS = re.compile(
    r"### (BEGIN|END) (SOLUTION|HIDDEN TESTS)|#\s*NBVAL_|#\s*fmt:\s*(skip|off|on)|#\s*noqa"
    r"|#\s*type:\s*ignore"
)


@pytest.mark.parametrize(("path", "edition"), CASES, ids=[f"{p.stem}-{e}" for p, e in CASES])
def test_no_prose_points_at_what_the_page_lacks(path, edition):
    absent = absent_references(read(path), path.stem, edition)
    assert not absent, "\n".join(str(a) for a in absent)


def _texts(nb) -> list[tuple[int, str]]:
    out = []
    for cell in nb.cells:
        i = cell.metadata.get("handout_source_index")
        if cell.cell_type != "code":
            continue
        out.append((i, cell.source))
        for o in cell.get("outputs", []):
            if o.get("output_type") == "stream":
                out.append((i, hc._text(o["text"])))
            for mime in ("text/plain", "text/html"):
                if mime in o.get("data", {}):
                    out.append((i, hc._text(o["data"][mime])))
    return out


@pytest.mark.parametrize("path", notebooks(), ids=[p.stem for p in notebooks()])
def test_instructor_page_is_a_worked_solution(path):
    nb = read(path)
    page = edition_notebook(nb, path.stem, "instructor")
    bad = [(i, MARKERS.search(t).group(0)) for i, t in _texts(page) if MARKERS.search(t)]
    assert not bad, f"{path.name}: markers or tooling comments left (cell, text): {bad}"
    raw = [
        i
        for c in page.cells
        for o in c.get("outputs", [])
        if o.get("output_type") == "stream"
        for i in [c.metadata.get("handout_source_index")]
        if re.search(r"^verified \[", hc._text(o["text"]), flags=re.M)
    ]
    assert not raw, f"{path.name}: raw 'verified' lines in cells {raw}"
    reprs = [
        c.metadata.get("handout_source_index")
        for c in page.cells
        for o in c.get("outputs", [])
        if hc.is_stray_repr(o)
    ]
    assert not reprs, f"{path.name}: stray reprs in cells {reprs}"
    # every cell whose stored output has verified lines shows exactly one mark
    expected = [
        i
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code"
        and any(
            re.search(r"^verified \[", hc._text(o.get("text", "")), flags=re.M)
            for o in c.get("outputs", [])
        )
    ]
    marks = [
        c.metadata.get("handout_source_index")
        for c in page.cells
        for o in c.get("outputs", [])
        if 'class="handout-verified"' in hc._text(o.get("data", {}).get("text/html", ""))
    ]
    assert expected and marks == expected


# --- the parts, on small cells -----------------------------------------------------------
def test_clean_source_strips_markers_hidden_tests_and_tooling_comments():
    src = (
        "# NBVAL_IGNORE_OUTPUT\n"
        "x = ...  # float, m\n"
        "### BEGIN SOLUTION\n"
        "x = compute(a,  b)  # fmt: skip\n"
        "import os  # noqa: F401  (used below)\n"
        "y = f(x)  # the yaw rate  # type: ignore[arg-type]\n"
        's = "# noqa inside a string"\n'
        "### END SOLUTION\n"
        'course_lib.verify("P1", "x", x)\n'
        "### BEGIN HIDDEN TESTS\n"
        "assert abs(x - lib.x()) < 1e-9\n"
        "### END HIDDEN TESTS\n"
    )
    code, hidden = hc.clean_source(src)
    assert hidden == 1
    assert code.splitlines() == [
        "x = ...  # float, m",
        "x = compute(a,  b)",
        "import os",
        "y = f(x)  # the yaw rate",
        's = "# noqa inside a string"',
        'course_lib.verify("P1", "x", x)',
    ]


def test_a_hidden_test_block_leaves_no_gap():
    """07's P31.3 printed its four verify lines two blank lines apart: the blank lines
    that set off each removed hidden-test block (a def inside it) stayed."""
    block = (
        "\n\n### BEGIN HIDDEN TESTS\ndef g(r):\n    return r\n\n\nassert g(1)\n"
        "### END HIDDEN TESTS\n"
    )
    src = 'verify("P", "a", a)' + block + 'verify("P", "b", b)' + block + "\n\ndef h():\n    pass\n"
    code, hidden = hc.clean_source(src)
    assert hidden == 2
    assert code.splitlines() == [
        'verify("P", "a", a)',
        'verify("P", "b", b)',
        "",
        "",
        "def h():",
        "    pass",
    ]


def test_verified_lines_become_one_mark_and_reprs_go():
    cell = new_code_cell("print(1)")
    cell.outputs = [
        new_output(
            "stream",
            name="stdout",
            text="A =\n 2.0\nverified [P1] A = 2  (matches the key, rtol 0.001)\n",
        ),
        new_output(
            "stream", name="stdout", text="verified [P1] B = 3  (matches the key, rtol 0.001)\n"
        ),
        new_output(
            "execute_result", data={"text/plain": "<function __main__.f(x)>"}, execution_count=1
        ),
        new_output("execute_result", data={"text/plain": "2.5"}, execution_count=1),
    ]
    hc.clean_outputs(cell, hidden=2)
    kinds = [o.output_type for o in cell.outputs]
    assert kinds == ["stream", "execute_result", "display_data"]
    assert cell.outputs[0]["text"] == "A =\n 2.0\n"
    mark = cell.outputs[-1]["data"]["text/html"]
    assert mark.count("<details") == 1 and "✓ verified (2)" in mark
    assert "[P1] A = 2" in mark and "rtol 0.001" in mark and "2 hidden checks" in mark


def _fig_cell(
    caption=None, note=None, source="ax.set_xlabel('time (s)')\nax.set_ylabel('yaw rate r (deg/s)')"
):
    cell = new_code_cell(source)
    cell.outputs = [new_output("display_data", data={"image/png": "iVBORw0KGgo="})]
    if caption or note:
        cell.metadata["handout"] = {
            k: v for k, v in (("caption", caption), ("student_note", note)) if v
        }
    return cell


def test_figures_numbered_captioned_with_alt_texts():
    nb = nbformat.v4.new_notebook(
        cells=[
            new_markdown_cell("## 1. A (P1)"),
            _fig_cell("The step response $r(t)$."),
            _fig_cell(),
        ]
    )
    assert hc.number_figures(nb, "05_ship_steering") == 2
    assert hc.figures(nb, lambda s: s, {}) == 2
    first = nb.cells[1].outputs[0]["data"]["text/html"]
    second = nb.cells[2].outputs[0]["data"]["text/html"]
    assert 'id="figure-5-1"' in first and "Figure 5.1." in first
    assert 'alt="The step response r(t)."' in first and "<figcaption>" in first
    assert 'alt="yaw rate r (deg/s) against time (s)"' in second and "Figure 5.2." in second
    assert "No description" not in first + second


def test_student_note_stands_in_for_the_missing_figure():
    from tools.handout_prose import edition_notebook as page

    cell = _fig_cell(note="Your code draws the step response of your autopilot.")
    cell.source = "### BEGIN SOLUTION\nplot_it()\n### END SOLUTION"
    nb = nbformat.v4.new_notebook(cells=[new_markdown_cell("## 1. A (P1)"), cell])
    student = page(nb, "01_x", "student")
    (out,) = student.cells[1].outputs
    html = out["data"]["text/html"]
    assert 'class="handout-note"' in html and "Figure 1.1." in html
    assert "your autopilot" in html
    instructor = page(nb, "01_x", "instructor")
    assert "<figure" in instructor.cells[1].outputs[0]["data"]["text/html"]


def test_each_edition_numbers_the_figures_it_shows_with_no_gap():
    """Instructor: five figures 1-5. Student: the kept figure (1), none for the dropped
    one, the note standing for the two figures of the solution cell (2, 3), the last (4)."""
    from tools.handout_prose import edition_notebook as page

    kept = _fig_cell("A given figure.")
    kept.metadata["tags"] = ["student-output"]
    dropped = _fig_cell("A figure of the solution, no note.")
    solved = _fig_cell(note="Your code draws two figures.")
    solved.outputs = solved.outputs * 2
    last = _fig_cell("Another given figure.")
    last.metadata["tags"] = ["student-output"]
    nb = nbformat.v4.new_notebook(
        cells=[new_markdown_cell("## 1. A (P1)"), kept, dropped, solved, last]
    )

    def numbers(edition: str) -> list[str]:
        shown = page(nb, "05_x", edition)
        found = []
        for cell in shown.cells[1:]:
            for out in cell.get("outputs", []):
                text = out["data"]["text/html"]
                found += re.findall(r'handout-fignum">Figure ([\d., ]+)\.</span>', text)
        return found

    assert numbers("instructor") == ["5.1", "5.2", "5.3", "5.4", "5.5"]
    assert numbers("student") == ["5.1", "5.2, 5.3", "5.4"]


@pytest.mark.parametrize(
    ("markdown", "tagged", "edition", "phrase"),
    [
        ("The handout's slider moves $k$.", False, "student", "slider"),
        ("The handout's slider moves $k$.", True, "student", None),
        ("The handout's slider moves $k$.", False, "instructor", None),
        ("With the keys as printed above, build it.", False, "student", "printed above"),
        ("See Figure 1.9 for the loop.", False, "instructor", "Figure 1.9"),
        ("See Figure 1.1 for the loop.", False, "instructor", None),
        ('The source says "as shown below" and stops.', False, "student", None),
    ],
)
def test_absent_references(markdown, tagged, edition, phrase):
    slider = new_code_cell("handout_slider(draw, 'k', values, 1.0)")
    out = new_output("display_data", data={"image/png": "iVBORw0KGgo="})
    out.metadata = {"handout_slider": {"index": 0, "name": "k"}}
    slider.outputs = [out, new_output("stream", name="stdout", text="k = 1\n")]
    if tagged:
        slider.metadata["tags"] = ["student-output"]
    nb = nbformat.v4.new_notebook(
        cells=[new_markdown_cell("## 1. A (P1)"), slider, new_markdown_cell(markdown)]
    )
    found = absent_references(nb, "01_x", edition)
    if phrase is None:
        assert not found, [str(a) for a in found]
    else:
        assert [a.phrase for a in found] == [phrase]
        assert "01_x" in str(found[0]) and "cell 2" in str(found[0])


@pytest.mark.parametrize(("needs", "found"), [("slider", None), ("printed above", "printed above")])
def test_a_student_note_answers_for_the_figure_it_replaces(needs, found):
    """In the student edition a note in place of a player (what the reader's code will draw)
    answers for prose about that player, not for prose about printed numbers."""
    cell = _fig_cell(note="With your gains, this cell draws the locus, with a slider over k.")
    cell.source = "### BEGIN SOLUTION\nplot_it()\n### END SOLUTION"
    prose = {"slider": "Once P1 is done, a slider moves $k$.", "printed above": "As printed above."}
    nb = nbformat.v4.new_notebook(
        cells=[new_markdown_cell("## 1. A (P1)"), cell, new_markdown_cell(prose[needs])]
    )
    assert [a.phrase for a in absent_references(nb, "01_x", "student")] == (
        [found] if found else []
    )
