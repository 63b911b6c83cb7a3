"""The figure-label lint (:mod:`tools.figure_labels`): every axis of every figure of every
notebook labelled ``name (unit)``. Static (no kernel): it reads the code of each cell whose
stored outputs hold a figure, the notebook functions it reaches and course_lib.plotting's."""

from __future__ import annotations

import ast

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_notebook, new_output

from tools import figure_labels as fl
from tools.nbtools import notebooks, read

# Notebooks with violations when the lint was written (2026-12-20), each a strict xfail
# that names them: the notebook's owner fixes its labels (nb22: 01-03, 05-08; var25: 04),
# the lead removes the entry when the test says XPASS.
KNOWN: dict[str, str] = {}


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(p, marks=pytest.mark.xfail(strict=True, reason=KNOWN[p.name]))
        if p.name in KNOWN
        else p
        for p in notebooks()
    ],
    ids=lambda p: p.stem,
)
def test_every_axis_has_a_label_with_its_unit(path):
    bad = fl.lint_notebook(read(path), path.name)
    assert not bad, "\n".join(str(v) for v in bad)


def _figure_cell(source: str) -> nbformat.NotebookNode:
    cell = new_code_cell(source)
    cell.outputs = [new_output("display_data", data={"image/png": "iVBORw0KGgo="})]
    return cell


def _lint(*cells) -> list[str]:
    return [v.problem for v in fl.lint_notebook(new_notebook(cells=list(cells)), "x.ipynb")]


def test_labels_with_units_pass():
    ok = _figure_cell(
        'fig, ax = plt.subplots()\nax.plot(t, y)\nax.set_xlabel("t (s)")\n'
        'ax.set(ylabel=r"$\\psi$ (deg)")'
    )
    assert _lint(ok) == []
    nested = _figure_cell('plt.plot(t, g)\nplt.xlabel(f"{name} (m)")\nplt.ylabel("g (m/(N s))")')
    assert _lint(nested) == []


def test_a_label_without_its_unit_fails():
    assert _lint(_figure_cell('ax.plot(t, y)\nax.set_xlabel("time")\nax.set_ylabel("y (m)")')) == [
        "x label 'time' has no unit in parentheses"
    ]


def test_a_figure_without_a_y_label_fails_but_not_a_cell_without_a_figure():
    source = 'ax.plot(t, y)\nax.set_xlabel("t (s)")'
    assert _lint(_figure_cell(source)) == ["a figure with no y label"]
    assert _lint(new_code_cell(source)) == []  # no figure in its outputs: not a figure cell


def test_labels_are_found_in_the_functions_a_cell_calls():
    define = new_code_cell(
        "def draw(k, ylabel='r (deg/s)'):\n    fig, ax = plt.subplots()\n"
        "    ax.plot(t, k * t)\n    ax.set(xlabel='t (s)', ylabel=ylabel)\n    return fig"
    )
    assert _lint(define, _figure_cell("handout_slider(draw, 'k', ks, 1.0)")) == []
    found = _lint(define, _figure_cell("draw(2.0, ylabel='yaw rate')"))
    assert "y label 'yaw rate' has no unit in parentheses (in draw)" in found


def test_labels_taken_from_a_literal_table():
    cell = _figure_cell(
        'LABELS = ("x (m)", "speed")\nfor ax, lab in zip(axs, LABELS):\n'
        '    ax.plot(t, t)\n    ax.set_ylabel(lab)\n    ax.set_xlabel("t (s)")'
    )
    assert _lint(cell) == ["y label 'speed' has no unit in parentheses"]
    unknown = _figure_cell('ax.plot(t, t)\nax.set_xlabel(name)\nax.set_ylabel("y (m)")')
    assert _lint(unknown) == ["x label name is not text the lint can read"]


def test_categories_and_pictures_need_no_unit():
    bars = _figure_cell('ax.barh(list(methods), values)\nax.set_xlabel("M (1)")')
    assert _lint(bars) == []
    picture = _figure_cell("ax.imshow(img)\nax.axis('off')")
    assert _lint(picture) == []


def test_course_lib_plotting_is_read_through_its_imports(monkeypatch):
    # course_lib.plotting labels its axes with units today (checked through 05 and 06,
    # which draw with it); a plotting class that does not is found when imported
    fake = ast.parse(
        "class LoopExplorer:\n    def __init__(self, G):\n"
        "        fig, ax = plt.subplots()\n        ax.set_xlabel('Re L')\n"
    ).body[0]
    monkeypatch.setattr(fl, "plotting_functions", lambda: {"LoopExplorer": fake})
    imports = new_code_cell("from course_lib.plotting import LoopExplorer")
    use = _figure_cell('LoopExplorer(G)\nax.set(xlabel="t (s)", ylabel="y (m)")')
    found = _lint(imports, use)
    assert "x label 'Re L' has no unit in parentheses" in found
    # a method of the same name as one of plotting's, not imported: not read
    assert _lint(_figure_cell('ax.plot(t, y)\nax.set(xlabel="t (s)", ylabel="y (m)")')) == []


@pytest.mark.parametrize("path", notebooks(), ids=lambda p: p.stem)
def test_captions_notes_and_player_labels_write_math_as_math(path):
    """No ``K_v``, ``k_p`` or ``rho^(-1/4)`` as ASCII in the words the handout prints next to
    a figure it typesets (``$K_v$``, or ```U_max``` for a name of the code)."""
    assert fl.ascii_math(read(path)) == []


@pytest.mark.parametrize(
    ("caption", "bad"),
    [
        ("K_v of the sail", True),
        ("M'_w by each method", True),
        ("the asymptote ρ^(−1/4)", True),
        ("$K_v$ of the sail, $M'_w$, $\\rho^{-1/4}$", False),
        ("against `solve_ivp`, with your `U_max`", False),
        ("a 2 m heave at 4.5 s; P20 (left)", False),
    ],
)
def test_ascii_math_in_a_caption(caption, bad):
    cell = new_code_cell("x = 1")
    cell.metadata["handout"] = {"caption": caption}
    assert bool(fl.ascii_math(new_notebook(cells=[cell]))) is bad


def test_ascii_math_in_a_slider_label():
    src = 'handout_slider(draw, "k", ks, 1.0, label="{}")'
    bad = new_code_cell(src.format("Kp (–) and t_up (s)"))
    good = new_code_cell(src.replace('label="{}"', 'label=r"$K_p$ (–)"'))
    assert fl.ascii_math(new_notebook(cells=[bad, good])) == ["slider label: Kp (–) and t_up (s)"]
