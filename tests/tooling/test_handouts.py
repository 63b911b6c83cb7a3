"""The handout tools without a browser: the lint rules of the handout conventions, the
navigation read from the notebooks, problem anchors, MathJax's layout of aligned, bmatrix
and cases, the slider recording of course_lib.notebook and the player it feeds."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import handout_fixtures  # tests/ is on sys.path (pytest's rootdir insertion)
import nbformat
import numpy as np
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_output

import course_lib.notebook as cn
from course_lib.grader.compiled import CompiledTemplates
from tools import handout_cells, handout_nav, handouts, lint

NODE = shutil.which("node")
needs_node = pytest.mark.skipif(NODE is None, reason="node not found (MathJax runs under node)")


# --- lint -------------------------------------------------------------------------------
def nb_with_title(title: str) -> nbformat.NotebookNode:
    return nbformat.v4.new_notebook(cells=[new_markdown_cell(title + "\n\n**Lead.** Text.")])


@pytest.mark.parametrize(
    ("name", "title", "ok"),
    [
        ("05_ship_steering.ipynb", "# 05 · Ship steering: heading autopilots", True),
        ("05_ship_steering.ipynb", "# 5 · Ship steering", False),
        ("05_ship_steering.ipynb", "# 06 · Ship steering", False),
        ("05_ship_steering.ipynb", "# 05 Ship steering", False),
        ("05_ship_steering.ipynb", "# 05 - Ship steering", False),
        ("05_ship_steering.ipynb", "## 05 · Ship steering", False),
        ("05_ship_steering.ipynb", "Ship steering", False),
    ],
)
def test_title_rule(name, title, ok):
    problems = lint.title_problems(Path(name), nb_with_title(title))
    assert (problems == []) is ok, problems


def test_title_rule_needs_a_markdown_first_cell():
    nb = nbformat.v4.new_notebook(cells=[new_code_cell("x = 1")])
    assert lint.title_problems(Path("01_x.ipynb"), nb)


def test_stderr_rule_flags_any_stderr_stream():
    cell = new_code_cell("import warnings")
    cell.outputs = [
        new_output("stream", name="stdout", text="fine\n"),
        new_output("stream", name="stderr", text="UserWarning: Ignoring fixed y limits\n"),
    ]
    nb = nbformat.v4.new_notebook(cells=[new_markdown_cell("# 01 · T"), cell])
    problems = lint.stderr_problems(nb)
    assert len(problems) == 1 and "cell 1" in problems[0] and "Ignoring" in problems[0]
    cell.outputs = cell.outputs[:1]
    assert lint.stderr_problems(nb) == []


def test_machine_path_rule(tmp_path):
    home = "/" + "home/alice/notes.txt"
    work = "/" + "work/shared/seeds/x.txt"
    tmp = "/" + "tmp/ipykernel_1/2.py"
    (tmp_path / "a.toml").write_text(f"# Source: {work}\nx = 1\n")
    (tmp_path / "b.md").write_text(f"scratch space in {tmp} is fine in docs\n")
    (tmp_path / "c.ipynb").write_text(json.dumps({"text": f"warning in {tmp}"}))
    (tmp_path / "d.py").write_text(f"open('{home}')\n")
    (tmp_path / "e.txt").write_text("C:\\" + "Users\\bob\n")
    assert lint.machine_path_problems(tmp_path / "a.toml")[0].startswith("line 1:")
    assert lint.machine_path_problems(tmp_path / "b.md") == []
    assert lint.machine_path_problems(tmp_path / "c.ipynb")
    assert lint.machine_path_problems(tmp_path / "d.py")
    assert lint.machine_path_problems(tmp_path / "e.txt")


def test_tracked_text_files_are_the_repository_text_files():
    files = {p.relative_to(lint.ROOT).as_posix() for p in lint.tracked_text_files()}
    assert {"Makefile", "tools/lint.py", "tools/mathjax/package-lock.json"} <= files
    assert not any(f.startswith(("build/", ".venv/", "tools/mathjax/node_modules/")) for f in files)


def test_lint_module_does_not_match_itself():
    assert lint.machine_path_problems(Path(lint.__file__)) == []


# --- navigation ---------------------------------------------------------------------------
def test_lead_sections_and_problems_of_a_converted_notebook():
    nb = handout_fixtures.converted()
    lead = handouts.lead_of(nb, "91_lag_demo")
    assert lead["title"] == "91 · A first-order lag under proportional control"
    assert lead["lead"] == "Problems P90 and P91."
    assert lead["summary"].startswith("A fixture for the handout tools") and lead[
        "summary"
    ].endswith("margin.")
    assert handouts.problems_of(nb) == ["P90", "P91"]
    assert [t for t, _ in handouts.sections_of(nb)][0] == "1. The lag and its step response (P90)"


def test_lead_of_an_old_style_notebook_does_not_fail():
    nb = handout_fixtures.old_style()
    lead = handouts.lead_of(nb, "92_old_style")
    assert lead["title"] == "An old notebook" and lead["lead"] == ""
    assert lead["summary"] == "It has $x^2$ and no lead paragraph."
    assert handouts.problems_of(nb) == []


def test_problems_from_headings_with_ranges_and_thesis():
    nb = nbformat.v4.new_notebook(
        cells=[
            new_markdown_cell(
                "## 1. LQR (P31 to P34)\n\n## 2. Setup (thesis §3)\n\n## 3. x (a, b)"
            ),
            new_markdown_cell("## 4. More (P31, P35)"),
        ]
    )
    assert handouts.problems_of(nb) == ["P31", "P32", "P33", "P34", "P35", "thesis §3"]


def test_thesis_sections_are_one_ordered_list_without_repeats():
    """A bare ``§3.2`` after ``thesis §2.2`` in a heading is the thesis's section too: one
    item, sorted with the others, however many headings name it (08's index row listed
    "§6.2, §3.2, §4.2, §4.2.1" after "§6", twice over)."""
    nb = nbformat.v4.new_notebook(
        cells=[
            new_markdown_cell("## 1. A (thesis §2.2, §3.2)\n\n## 2. B (thesis §6.2)"),
            new_markdown_cell("## 3. C (thesis §3.1, §4.2)\n\n## 4. D (thesis §4.2)"),
        ]
    )
    probs = handouts.problems_of(nb)
    assert probs == ["thesis §2.2", "thesis §3.2", "thesis §6.2", "thesis §3.1", "thesis §4.2"]
    row = {"problems": probs, "page": "p.html", "sections": handouts.section_targets(nb)}
    links = handout_nav.problem_links(row)
    assert re.findall(r">([^<]+)</a>", links) == ["thesis §2.2", "§3.1", "§3.2", "§4.2", "§6.2"]
    assert 'href="p.html#sec-1">§3.2<' in links and 'href="p.html#sec-3">§4.2<' in links


def test_problems_of_an_unconverted_notebook_come_from_its_headings():
    nb = nbformat.v4.new_notebook(
        cells=[new_markdown_cell("# 07 LQR (P31 to P33)\n\n## P40 Kalman\n\n### P41 not here")]
    )
    assert handouts.problems_of(nb) == ["P31", "P32", "P33", "P40"]


def test_problem_anchor_goes_on_the_first_naming_heading_or_label():
    state = handouts.PageState()
    r = handouts.HandoutRenderer(state, escape=False)
    h = r.heading("2. Yaw rate (P22, P26)", 2)
    assert 'id="P22"' in h and 'id="P26"' in h
    assert 'id="P26"' not in r.heading("3. Again (P26)", 2)
    label = r.strong("P27.1")
    assert 'id="P27"' in label and '<strong id="P27.1">' in label
    assert "id=" not in r.strong("bold words")
    assert 'id="P27"' not in r.strong("P27.2")


# --- math -----------------------------------------------------------------------------
@needs_node
def test_mathjax_lays_out_aligned_bmatrix_cases():
    exprs = [
        (r"\begin{aligned} m\ddot r &= F \\ J\ddot\theta &= M \end{aligned}", True),
        (r"\begin{bmatrix} a & b \\ c & d \end{bmatrix}", True),
        (r"f(x) = \begin{cases} 1 & x > 0 \\ 0 & x \le 0 \end{cases}", True),
        (r"\frac{1}{s + 1}", False),
    ]
    out = handouts.typeset([exprs])
    page = out["pages"][0]
    assert page["errors"] == []
    aligned, bmatrix, cases, frac = page["math"]
    for svg in page["math"]:
        text = re.sub(r"<[^>]+>", "", svg)
        assert "&amp;" not in text and "\\begin" not in text and "\\\\" not in text
        assert "<svg" in svg and "<use " in svg  # glyphs from the page's shared font cache
    assert aligned.count("<mtr>") == 2 and 'columnalign="right left"' in aligned
    assert bmatrix.count("<mtr>") == 2 and 'data-mml-node="mrow"' in bmatrix
    # a stretched bracket is drawn from pieces or a stretched glyph, not one small "["
    assert "stretchy" in bmatrix or 'data-c="23A1"' in bmatrix or "MJX-TEX-S" in bmatrix
    assert "<mtr>" in cases and 'display="true"' in aligned and 'display="true"' not in frac
    assert page["defs"].count("<path") >= 10


@needs_node
def test_mathjax_reports_tex_errors():
    out = handouts.typeset([[(r"\undefinedmacro x", False), ("x^2", False)]])
    page = out["pages"][0]
    assert page["math"][0] is None and page["math"][1]
    assert page["errors"][0][0] == 0 and "undefinedmacro" in page["errors"][0][1]


# --- sliders ----------------------------------------------------------------------------
def _draw(k):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 1.5))
    ax.plot([0, 1], [0, k])
    ax.set_ylim(0, 3)
    return fig


@pytest.fixture
def fresh_sliders(monkeypatch):
    monkeypatch.setattr(cn, "_SLIDERS", [])
    return cn._SLIDERS


def test_handout_slider_records_and_renders_frames(fresh_sliders):
    cn.handout_slider(_draw, "k", [0.5, 1.5, 2.5], 1.0, label="gain k")
    (s,) = cn.slider_frames(dpi=30)
    assert s["values"] == [0.5, 1.0, 1.5, 2.5]  # the design point joins the positions
    assert s["label"] == "gain k" and s["value"] == 1.0
    assert len(s["frames"]) == 4 and len(set(s["frames"])) == 4
    import base64

    assert all(base64.b64decode(f)[:8] == b"\x89PNG\r\n\x1a\n" for f in s["frames"])


@pytest.mark.parametrize(
    ("args", "kw", "exc"),
    [
        (("not callable", "k", [1, 2], 1), {}, TypeError),
        ((_draw, "", [1, 2], 1), {}, ValueError),
        ((_draw, "k", [1], 1), {}, ValueError),
        ((_draw, "k", [2, 1], 1), {}, ValueError),
        ((_draw, "k", [1, 2], float("nan")), {}, ValueError),
        ((_draw, "k", [1, 2], 1), {"label": 3}, TypeError),
        ((lambda v: 1, "k", [1, 2], 1), {}, TypeError),
        ((_draw, "k", [1, 2], 1), {"frame": "png"}, TypeError),
    ],
)
def test_handout_slider_bad_input(fresh_sliders, args, kw, exc):
    with pytest.raises(exc):
        cn.handout_slider(*args, **kw)
    assert fresh_sliders == []


def _make(k, fig):
    """_draw's figure, built when ``fig`` is None and otherwise redrawn in place."""
    import matplotlib.pyplot as plt

    if fig is None:
        fig, ax = plt.subplots(figsize=(2, 1.5))
        ax.plot([], [])
        ax.set_ylim(0, 3)
    ax = fig.axes[0]
    ax.lines[0].set_data([0, 1], [0, k])
    ax.set_title(f"k = {k:g}")
    ax.relim()  # the limits of a new figure: autoscaled to the data (y fixed)
    ax.autoscale_view()
    return fig


def _draw_titled(k):
    fig = _draw(k)
    fig.axes[0].set_title(f"k = {k:g}")
    return fig


def _pixels(frames):
    import base64
    import io

    from PIL import Image

    return [np.asarray(Image.open(io.BytesIO(base64.b64decode(f)))) for f in frames]


def test_redrawn_figure_gives_the_frames_of_new_figures(fresh_sliders):
    """One figure redrawn in place (course_lib.notebook.redrawn) and a new figure per
    frame give the same pixels, frame by frame, whatever was drawn before (the shared
    renderer of frame_png is cleared between figures)."""
    draw = cn.redrawn(_make)
    assert draw(1.0) is draw(2.0)
    cn.handout_slider(_draw_titled, "k", [0.5, 1.5, 2.5], 1.0)
    cn.handout_slider(cn.redrawn(_make), "k", [0.5, 1.5, 2.5], 1.0)
    new, again = cn.slider_frames(dpi=40)
    assert len(new["frames"]) == 4 and len(set(new["frames"])) == 4
    for a, b in zip(_pixels(new["frames"]), _pixels(again["frames"]), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(TypeError, match="make"):
        cn.redrawn("not callable")


def test_a_slider_frame_function_renders_the_frames(fresh_sliders):
    """handout_slider(frame=...) renders each frame of draw's figure (a LoopExplorer's
    blitted png in 05); without it, frame_png does."""
    seen = []

    def frame(fig, dpi):
        seen.append((fig.axes[0].lines[0].get_ydata()[1], dpi))
        return b"\x89PNG" + bytes([len(seen)])

    cn.handout_slider(_draw, "k", [0.5, 1.5], 1.0, frame=frame)
    (s,) = cn.slider_frames(dpi=30)
    assert seen == [(0.5, 30), (1.0, 30), (1.5, 30)]
    import base64

    assert [base64.b64decode(f)[-1] for f in s["frames"]] == [1, 2, 3]


def test_frame_png_draws_the_same_with_a_shared_renderer():
    """A figure drawn after another of its size (the renderer lent by frame_png) gives
    the bytes it gives drawn alone with a renderer of its own."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def figure(k):
        fig = Figure(figsize=(2, 1.5))
        FigureCanvasAgg(fig)
        fig.subplots().plot([0, 1], [0, k])
        return fig

    cn._RENDERERS.clear()
    alone = cn.frame_png(figure(2.0), 40)
    cn._RENDERERS.clear()
    cn.frame_png(figure(5.0), 40)
    shared = cn.frame_png(figure(2.0), 40)
    assert len(cn._RENDERERS) == 1 and shared == alone


@pytest.mark.parametrize("dpi", [0, 10, 1000, 72.5, True])
def test_slider_frames_bad_dpi(fresh_sliders, dpi):
    with pytest.raises(ValueError, match="dpi"):
        cn.slider_frames(dpi=dpi)


def _slider(name="k", n=3):
    return {
        "name": name,
        "label": name,
        "values": list(np.linspace(1, 2, n)),
        "value": 1.5,
        "frames": [f"F{i}" for i in range(n)],
    }


def test_player_starts_at_the_design_point_and_carries_every_frame():
    html = handouts.player_html(_slider(), 0)
    assert (
        'value="1"' in html
        and "<output>1.5</output>" in html
        and 'src="data:image/png;base64,F1"' in html
    )
    blob = re.search(r'<script type="application/json" class="handout-frames">(.*?)</script>', html)
    data = json.loads(blob.group(1))
    assert data["frames"] == ["F0", "F1", "F2"] and data["labels"] == ["1", "1.5", "2"]
    assert "http" not in html


def test_player_label_math_is_typeset_and_its_attributes_plain():
    """``$k_p$ (–)`` on a player is math like a caption's (a slot MathJax fills), not the
    raw TeX; its name and alt text read ``k_p (–)``."""
    from tools.handout_render import PageState, markdown_snippet

    state = PageState(edition="instructor", stems=["x"])
    slider = dict(_slider(), label=r"gain $k_p$ with $\tau_d = 2$ (–)")
    html = handouts.player_html(slider, 0, markdown_snippet(state))
    label = re.search(r"<label>(.*?) <input", html).group(1)
    assert "$" not in label and label.count("<mjx-slot") == 2
    assert [tex for tex, *_ in state.math] == ["k_p", r"\tau_d = 2"]
    assert 'data-name="gain k_p with τ_d = 2 (–)"' in html
    assert 'alt="gain k_p with τ_d = 2 (–) = 1.5"' in html


@pytest.mark.parametrize(
    ("source", "outputs", "noted"),
    [
        ("interact(\n    show, k=FloatSlider(value=1.0, min=0.0, max=2.0),\n)", False, True),
        ("_ = widgets.interact(show, k=widgets.FloatSlider())", False, True),
        ("interact(show, k=(0, 2))", True, False),  # it has an output: nothing to explain
        ("interactive_figure = 1\nprint(interact_count)", False, False),
    ],
)
def test_an_interact_cell_without_output_says_where_its_sliders_are(source, outputs, noted):
    cell = new_code_cell(source)
    if outputs:
        cell.outputs = [new_output("stream", name="stdout", text="k = 1\n")]
    handout_cells.widget_note(cell)
    html = "".join(o.get("data", {}).get("text/html", "") for o in cell.outputs)
    assert ("live sliders" in html) is noted


def test_players_go_in_the_figure_of_their_tagged_image_only():
    fig = new_output("display_data", data={"image/png": "AAAA"})
    fig.metadata = {handouts.SLIDER_META: {"index": 0, "name": "k"}}
    plain = new_output("display_data", data={"image/png": "BBBB"})
    cell = new_code_cell("handout_slider(...)")
    cell.outputs = [plain, fig]
    nb = nbformat.v4.new_notebook(cells=[cell])
    players = handouts.slider_players(nb, [_slider()])
    assert list(players) == [0]
    handouts.number_figures(nb, "03_x")
    handout_cells.figures(nb, lambda s: s, players)
    first, second = (o["data"]["text/html"] for o in nb.cells[0].outputs)
    assert "handout-player" not in first and "Figure 3.1." in first
    assert second.count('class="handout-player"') == 1 and "Figure 3.2." in second
    assert 'class="handout-static has-player"' in second
    with pytest.raises(ValueError, match="slider 0 is 'x'"):
        handouts.slider_players(nb_with_slider(), [_slider("x")])
    with pytest.raises(ValueError, match="no such frames"):
        handouts.slider_players(nb_with_slider(), [])


def nb_with_slider() -> nbformat.NotebookNode:
    fig = new_output("display_data", data={"image/png": "AAAA"})
    fig.metadata = {handouts.SLIDER_META: {"index": 0, "name": "k"}}
    cell = new_code_cell("handout_slider(...)")
    cell.outputs = [fig]
    return nbformat.v4.new_notebook(cells=[cell])


def test_hang_lines_keeps_indentation_and_balances_tags():
    inner = 'def f(x):\n    <span class="s">"""a\n    b"""</span>\n\n    return x\n'
    out = handouts.hang_pres(f"<pre>{inner}</pre>")
    lines = re.findall(
        r'<span class="hl" style="--i:(\d+)">(.*?)</span>(?=<span class="hl"|</pre>)', out
    )
    assert [int(i) for i, _ in lines] == [0, 4, 4, 0, 4]
    assert lines[1][1].endswith("</span>") and lines[2][1].startswith('<span class="s">')
    assert re.sub(r"<[^>]+>", "", out).split() == ["def", "f(x):", '"""a', 'b"""', "return", "x"]


# --- a whole build of the fixtures, without PDFs --------------------------------------------
SECRET_CODE = "k_gain = 0.93172 * 1.0  # zq-worked-solution"
SECRET_TEST = "assert abs(k_gain - 0.93172) < 1e-9  # zq-hidden-test"
SOLUTION_CELL = f"""### BEGIN SOLUTION
{SECRET_CODE}
### END SOLUTION
### BEGIN HIDDEN TESTS
{SECRET_TEST}
### END HIDDEN TESTS"""


def with_solution_code(src: list[Path]) -> list[str]:
    """Give the first fixture notebook a solution region and a hidden test; returns the
    solution-only texts (those and the solution-tagged Discussion cell's prose)."""
    nb = nbformat.read(src[0], as_version=4)
    nb.cells.insert(-1, new_code_cell(SOLUTION_CELL))
    nbformat.write(nb, src[0])
    discussion = handout_fixtures.DISCUSSION.splitlines()[-1]
    return ["0.93172", "zq-worked-solution", "zq-hidden-test", discussion[:40], "Discussion"]


@needs_node
def test_build_fixture_notebooks(tmp_path, monkeypatch):
    """Without chromium the HTML is still written and the log says the PDFs were skipped.
    The student edition is a site of its own (``student/``) holding nothing of the
    instructor edition: no file of it, no link to it, and no solution-only text in any
    of its files (pages, index, search index)."""
    monkeypatch.setattr(handouts, "CHROMIUM", str(tmp_path / "no-chromium"))
    src = handout_fixtures.write(tmp_path / "src")
    secrets = with_solution_code(src)
    out = tmp_path / "out"
    lines: list[str] = []
    written = handouts.build(out, src, pdf=True, jobs=1, log=lines.append)
    assert any("PDFs SKIPPED" in line and "chromium" in line for line in lines), lines
    assert not list(out.rglob("*.pdf"))
    names = {p.relative_to(out).as_posix() for p in written}
    assert names == {
        "index.html",
        "search-index.js",
        "student/index.html",
        "student/search-index.js",
        *(f"{p.stem}.instructor.html" for p in src),
        *(f"student/{p.stem}.student.html" for p in src),
    }
    inst = (out / "91_lag_demo.instructor.html").read_text()
    stud = (out / "student" / "91_lag_demo.student.html").read_text()
    assert inst.count('class="handout-player"') == 1 and 'class="handout-player"' not in stud
    assert inst.count('class="handout-figure"') == 1 and "Figure 91.1." in inst
    assert "No description has been provided" not in inst
    assert inst.count('id="P90"') == 1 and inst.count('id="P91"') == 1
    assert "<mjx-slot" not in inst and inst.count("<mjx-container") >= 14
    assert 'id="MJX-SVG-global-cache"' in inst
    assert not re.search(r'(src|href)="(https?:)?//', inst), "a page links the network"
    assert 'rel="next" href="92_old_style.instructor.html"' in inst
    assert 'href="student/91_lag_demo.student.html"' in inst  # its other edition
    assert 'rel="next" href="92_old_style.student.html"' in stud
    index = (out / "index.html").read_text()
    assert 'href="91_lag_demo.instructor.html#P90"' in index
    assert "A fixture for the handout tools" in index
    assert 'href="student/92_old_style.student.pdf"' in index
    # the instructor site searches both editions, the student pages under student/
    both = (out / "search-index.js").read_text()
    assert '"p":"student/91_lag_demo.student.html"' in both and "zq-worked-solution" in both
    # the student site: every file, every byte
    files = sorted(p for p in (out / "student").rglob("*") if p.is_file())
    assert {p.name for p in files} == {
        "index.html",
        "search-index.js",
        *(f"{p.stem}.student.html" for p in src),
    }
    assert 'href="91_lag_demo.student.html#P90"' in (out / "student" / "index.html").read_text()
    for f in files:
        text = f.read_text(encoding="utf-8")
        found = [s for s in secrets if s in text]
        assert not found, f"student/{f.name} holds solution-only text {found}"
        links = re.findall(r'(?:href|src)="([^"#]*)', text)
        outside = [u for u in links if "instructor" in u or u.startswith(("..", "/"))]
        assert not outside, f"student/{f.name} links outside the student site: {outside}"
    assert "NotImplementedError" in stud  # the solution cell is there, as a stub


def test_a_reused_execution_takes_the_current_markdown_and_metadata():
    """tools.executed keys an execution by the code cells only: the handout takes the
    outputs from it and everything else (markdown, captions, notes) from the source."""
    ran = nbformat.v4.new_notebook(cells=[new_markdown_cell("old text"), new_code_cell("x = 1")])
    ran.cells[1].outputs = [new_output("stream", name="stdout", text="1\n")]
    ran.cells[1].execution_count = 1
    now = nbformat.v4.new_notebook(cells=[new_markdown_cell("new text"), new_code_cell("x = 1")])
    now.cells[1].metadata["handout"] = {"caption": "A caption."}
    got = handouts.current_text(ran, now)
    assert got.cells[0].source == "new text"
    assert got.cells[1].metadata["handout"] == {"caption": "A caption."}
    assert got.cells[1].outputs[0]["text"] == "1\n" and got.cells[1].execution_count == 1


def test_search_index_cuts_a_page_at_its_headings():
    from tools.handout_search import sections

    page = (
        '<html><body class="jp-Notebook"><nav class="handout-nav">all problem sets</nav>'
        '<div class="jp-InputPrompt jp-InputArea-prompt">In&nbsp;[2]:</div><p>Lead text.</p>'
        '<h2 id="sec-a">1. Steps<a class="anchor-link" href="#sec-a">¶</a></h2>'
        "<p>The step &amp; its overshoot.</p><script>var hidden = 1;</script>"
        '<h3 id="b">Notes</h3><pre>x = 1e-12</pre></body></html>'
    )
    found = sections(page, "05_x.student.html", "05 · Steering", "student")
    assert [(s["a"], s["h"], s["x"]) for s in found] == [
        ("", "05 · Steering", "Lead text."),
        ("sec-a", "1. Steps", "1. Steps The step & its overshoot."),
        ("b", "Notes", "Notes x = 1e-12"),
    ]
    assert {s["p"] for s in found} == {"05_x.student.html"}


# --- equation numbers from one markup (tools/equation_tags.py) --------------------------
EQ_CELLS = [
    "# 93 · Equations\n\n**Problem P93.** Numbered displays.\n\n$$a = b$$\n\n"
    "\\begin{equation}c = d \\label{eq:c}\\end{equation}",
    "## 1. Refs (P93)\n\nBy \\eqref{eq:c} and $\\eqref{eq:c}$, and from equation $\\eqref{eq:c}$:\n"
    "$$e = f \\notag$$\nthen\n$$\ng = h\n$$\nand \\ref{eq:c}.",
]


def page_tags(nb: nbformat.NotebookNode, stem: str) -> tuple[list[str], str]:
    """The numbers the handout build draws on the instructor page, in order, and the
    finished page (the build's own path: render, typeset, finish)."""
    page = handouts.render(nb, stem, "instructor", [], [stem])
    exprs = [(t, d, d and w == "markdown") for t, d, w in page.state.math]
    mj = handouts.typeset([exprs], ["93"])
    typeset_page = mj["pages"][0]
    tags = [t for m in typeset_page["math"] if m and "display" in m for t in TAGS.findall(m)]
    return tags, handouts.finish(page, typeset_page, mj["css"], None, None)


TAGS = re.compile(r"<mlabeledtr><mtd><mtext>\(([^()]*)\)</mtext>")


@needs_node
def test_an_explicit_tag_keeps_its_number_and_the_count_goes_on_after_it():
    """Before: ``$$x \\tag{5.2}$$`` then an untagged display drew (5.2)... (5.1) twice."""
    exprs = [("a", True, True), ("b \\tag{5.2}", True, True), ("c", True, True)]
    exprs += [("d \\tag{A}", True, True), ("e", True, True)]
    math = handouts.typeset([exprs], ["5"])["pages"][0]["math"]
    assert [TAGS.findall(m) for m in math] == [["5.1"], ["5.2"], ["5.3"], ["A"], ["5.4"]]


@needs_node
def test_equation_tags_writes_the_renderers_numbers_idempotently(tmp_path):
    from tools import equation_tags

    nb = nbformat.v4.new_notebook(cells=[new_markdown_cell(s) for s in EQ_CELLS])
    before, _ = page_tags(nb, "93_eq")
    assert before == ["93.1", "93.2", "93.3"]  # e = f \notag has none
    new, edits = equation_tags.tag_notebook(nb, "93_eq")
    assert edits == 4  # three tags, one cell's references
    src = [c.source for c in new.cells]
    assert "$$a = b \\tag{93.1}$$" in src[0]
    assert "c = d \\label{eq:c} \\tag{93.2}\n\\end{equation}" in src[0]
    assert "$$\ng = h \\tag{93.3}\n$$" in src[1] and "e = f \\notag$$" in src[1]
    assert "By equation (93.2) and (93.2), and from equation (93.2):" in src[1]
    assert "and 93.2." in src[1] and "ref{" not in src[1]
    # the same numbers, drawn from the explicit tags, none twice; the prose links to them
    after, page = page_tags(new, "93_eq")
    assert after == before
    assert page.count('<a class="xref" href="#eq-eq_c">(93.2)</a>') == 3
    # idempotent: a second run changes nothing
    again, edits = equation_tags.tag_notebook(new, "93_eq")
    assert edits == 0 and [c.source for c in again.cells] == src
    # the tool's command line on a copy: writes it, then --check finds nothing to do
    path = tmp_path / "93_eq.ipynb"
    nbformat.write(nb, path)
    assert equation_tags.main([str(path)]) == 0
    assert equation_tags.main(["--check", str(path)]) == 0
    assert [c.source for c in nbformat.read(path, as_version=4).cells] == src


def test_every_notebook_carries_its_equation_numbers():
    """Each numbered display equation of the notebooks has its explicit ``\\tag`` (so JupyterLab
    shows the handout's number): ``python -m tools.equation_tags`` has nothing left to do.
    Fails for a new untagged equation; the fix is to run that command."""
    from tools import equation_tags

    assert equation_tags.main(["--check"]) == 0, "run: python -m tools.equation_tags"


JUPYTERLAB_LIKE = r"""
// each cell typeset on its own, with JupyterLab's settings (no tags option: 'none')
const { mathjax } = require('mathjax-full/js/mathjax.js');
const { TeX } = require('mathjax-full/js/input/tex.js');
const { SVG } = require('mathjax-full/js/output/svg.js');
const { liteAdaptor } = require('mathjax-full/js/adaptors/liteAdaptor.js');
const { RegisterHTMLHandler } = require('mathjax-full/js/handlers/html.js');
const { AllPackages } = require('mathjax-full/js/input/tex/AllPackages.js');
const { AssistiveMmlHandler } = require('mathjax-full/js/a11y/assistive-mml.js');
const adaptor = liteAdaptor();
AssistiveMmlHandler(RegisterHTMLHandler(adaptor));  // the MathML text beside the SVG
const cells = JSON.parse(require('fs').readFileSync(0, 'utf8'));
const out = cells.map((exprs) => {
  const doc = mathjax.document('', {
    InputJax: new TeX({ packages: AllPackages.filter((p) => p !== 'noerrors') }),
    OutputJax: new SVG(),
  });
  return exprs.map(([t, d]) => adaptor.outerHTML(doc.convert(t, { display: d }))).join('');
});
process.stdout.write(JSON.stringify(out));
"""


@needs_node
def test_tagged_notebook_shows_its_numbers_in_a_jupyterlab_like_mathjax(tmp_path):
    """Cell by cell, as JupyterLab typesets: the numbers are drawn, no (???)."""
    import subprocess

    from tools import equation_tags
    from tools.handout_render import PageState, ensure_mathjax

    def cells_math(nb):
        from nbconvert.filters.markdown_mistune import MarkdownWithMath

        from tools.handout_render import HandoutRenderer

        out = []
        for c in nb.cells:
            state = PageState()
            MarkdownWithMath(renderer=HandoutRenderer(state, escape=False)).render(c.source)
            out.append([[t, d] for t, d, _ in state.math])
        return out

    def lab(nb) -> list[str]:
        script = tmp_path / "lab.js"
        script.write_text(JUPYTERLAB_LIKE)
        r = subprocess.run(
            [str(NODE), str(script)],
            input=json.dumps(cells_math(nb)),
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "NODE_PATH": str(ensure_mathjax().parent / "node_modules")},
        )
        return json.loads(r.stdout)

    nb = nbformat.v4.new_notebook(cells=[new_markdown_cell(s) for s in EQ_CELLS])
    old = lab(nb)
    assert "???" in old[1] and "93.1" not in old[0]  # the defect: what JupyterLab showed
    new = lab(equation_tags.tag_notebook(nb, "93_eq")[0])
    assert "???" not in "".join(new)
    drawn = [t for cell in new for t in re.findall(r"<mtext>\((93\.\d)\)</mtext>", cell)]
    assert drawn == ["93.1", "93.2", "93.3"]


# --- speed: one node for the build's math, PDFs of an unchanged page reused ----------------
@needs_node
def test_one_node_process_typesets_every_request_and_restarts_if_it_died():
    from tools.handout_render import MATHJAX_SERVER

    first = handouts.typeset([[("x^2", False)]])
    pid = MATHJAX_SERVER.proc.pid
    again = handouts.typeset([[("x^2", False)], [("y = 1", True, True)]], ["", "4"])
    assert MATHJAX_SERVER.proc.pid == pid  # the same process
    assert again["pages"][0]["math"] == first["pages"][0]["math"]
    assert TAGS.findall(again["pages"][1]["math"][0]) == ["4.1"]  # a page's count restarts
    MATHJAX_SERVER.proc.kill()
    MATHJAX_SERVER.proc.wait()
    assert handouts.typeset([[("x^2", False)]]) == first  # a new node took over
    assert MATHJAX_SERVER.proc.pid != pid


def test_pdfs_of_an_unchanged_page_come_from_the_cache(tmp_path, monkeypatch):
    from tools import handout_pdf

    monkeypatch.setattr(handout_pdf, "PDF_CACHE", tmp_path / "cache")
    page = tmp_path / "05_x.student.html"
    page.write_text("<p>one</p>")
    assert handout_pdf.from_cache(page, "05", "Student") is None
    printed = [handout_pdf.pdf_path(page, paper) for paper in handout_pdf.PAPERS]
    for pdf, body in zip(printed, (b"%PDF A4", b"%PDF Letter"), strict=True):
        pdf.write_bytes(body)
    handout_pdf.to_cache(page, printed, "05", "Student")
    for pdf in printed:
        pdf.unlink()
    assert handout_pdf.from_cache(page, "05", "Student") == printed
    assert [p.read_bytes() for p in printed] == [b"%PDF A4", b"%PDF Letter"]
    assert handout_pdf.from_cache(page, "05", "Instructor") is None  # another footer
    page.write_text("<p>two</p>")
    assert handout_pdf.from_cache(page, "05", "Student") is None  # the page changed


class _FakeBrowser:
    """Stands for chromium in the printer's tests: contexts with a route and a page."""

    started = 0

    async def new_context(self):
        return self

    async def route(self, pattern, handler):
        pass

    async def new_page(self):
        return object()


def _fake_printer(monkeypatch, tmp_path, fail: str | None = None):
    import asyncio
    import contextlib

    from tools import handout_pdf

    monkeypatch.setattr(handout_pdf, "PDF_CACHE", tmp_path / "cache")
    state = {"now": 0, "most": 0}

    @contextlib.asynccontextmanager
    async def browser():
        _FakeBrowser.started += 1
        yield _FakeBrowser()

    async def print_pdf(page, src, title, edition, steps=None):
        state["now"] += 1
        state["most"] = max(state["most"], state["now"])
        await asyncio.sleep(0.05)
        state["now"] -= 1
        if src.stem == fail:
            raise ValueError(f"cannot print {src.name}")
        written = [handout_pdf.pdf_path(src, paper) for paper in handout_pdf.PAPERS]
        for pdf in written:
            pdf.write_bytes(b"%PDF " + title.encode())
        return written

    monkeypatch.setattr(handout_pdf, "offline_browser", browser)
    monkeypatch.setattr(handout_pdf, "print_pdf", print_pdf)
    pages = []
    for i in range(5):
        page = tmp_path / f"0{i}_x.student.html"
        page.write_text(f"<p>{i}</p>")
        pages.append(page)
    return handout_pdf, pages, state


def test_the_printer_prints_two_pages_at_a_time_in_one_browser(tmp_path, monkeypatch):
    handout_pdf, pages, state = _fake_printer(monkeypatch, tmp_path)
    _FakeBrowser.started = 0
    printer = handout_pdf.PdfPrinter(tabs=2)
    for page in pages:
        printer.submit(page, page.stem, "Student")
    written = printer.close()
    assert sorted(written) == sorted(
        handout_pdf.pdf_path(p, q) for p in pages for q in handout_pdf.PAPERS
    )
    assert state["most"] == 2 and _FakeBrowser.started == 1
    assert sorted(name for name, _, _ in printer.seconds) == sorted(p.stem for p in pages)
    # a second printer finds every page in the cache and starts no browser
    again = handout_pdf.PdfPrinter(tabs=2)
    for page in pages:
        again.submit(page, page.stem, "Student")
    assert sorted(again.close()) == sorted(written)
    assert _FakeBrowser.started == 1
    assert all(steps["cached"] == 1.0 for _, _, steps in again.seconds)


def test_a_page_that_fails_to_print_fails_the_build(tmp_path, monkeypatch):
    handout_pdf, pages, _ = _fake_printer(monkeypatch, tmp_path, fail="02_x.student")
    printer = handout_pdf.PdfPrinter(tabs=2)
    for page in pages:
        printer.submit(page, page.stem, "Student")
    with pytest.raises(RuntimeError, match="cannot print 02_x.student.html"):
        printer.close()


def test_pages_share_compiled_templates_and_an_edited_template_compiles_again(
    tmp_path, monkeypatch
):
    """Every page's exporter has a Jinja environment of its own; the templates are
    compiled once per process (:mod:`course_lib.grader.compiled`), and a
    template whose source changed is compiled again, not served stale."""
    from jinja2 import Environment

    from tools import handout_render as hr

    templates = tmp_path / "templates"
    shutil.copytree(hr.TEMPLATES, templates)
    monkeypatch.setattr(hr, "TEMPLATES", templates)
    monkeypatch.setattr(hr, "COMPILED", CompiledTemplates())
    compiled: list[str] = []
    real = Environment.compile

    def counting(self, source, name=None, *a, **kw):
        compiled.append(str(name))
        return real(self, source, name, *a, **kw)

    monkeypatch.setattr(Environment, "compile", counting)
    nb = nb_with_title("# 01 · A title")
    nb.cells.append(new_code_cell("x = 1"))
    first = hr.render(nb, "01_x", "instructor", []).html
    n = len(compiled)
    assert n > 0 and "x=1" in "".join(re.sub(r"<[^>]+>", "", first).split())
    assert hr.render(nb, "01_x", "instructor", []).html == first
    assert len(compiled) == n, f"compiled again: {compiled[n:]}"
    page = templates / "offline" / "index.html.j2"
    text = page.read_text(encoding="utf-8")
    assert "--handout-width: 60rem" in text
    page.write_text(text.replace("--handout-width: 60rem", "--handout-width: 61rem"), "utf-8")
    assert "--handout-width: 61rem" in hr.render(nb, "01_x", "instructor", []).html
    assert len(compiled) > n
