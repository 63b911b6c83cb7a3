"""JupyterLab end to end: open the ship-steering notebook as a student would, run all
cells, move a slider and check that the explorer's figure changes."""

from __future__ import annotations

import shutil
from pathlib import Path

import nbformat
import pytest

from tools import lab as labtool

from .labserver import TOKEN, run_all, running

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """One server for both tests (a server's start is about 4 s of CPU): 05 for the
    first, :func:`equations_notebook` for the second, each test in a workspace of its own
    (``/lab/workspaces/<name>/...``: JupyterLab reopens a workspace's last notebooks)."""
    root = tmp_path_factory.mktemp("lab")
    shutil.copy(ROOT / "notebooks" / "05_ship_steering.ipynb", root)
    nbformat.write(equations_notebook(), root / "equations.ipynb")
    # No virtual scrolling of cells (windowingMode 'none'): output widgets stay in the DOM.
    settings = root / ".jupyter" / "lab" / "user-settings" / "@jupyterlab" / "notebook-extension"
    settings.mkdir(parents=True)
    (settings / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
    with running(root, labtool.lab_args(root), cwd=root) as url:
        yield url


def equations_notebook() -> nbformat.NotebookNode:
    """An untagged label, an explicit tag, and a cell citing both."""
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell("$$\nx = 1 \\label{eq:untagged}\n$$"),
        nbformat.v4.new_markdown_cell("$$\ny = 2 \\tag{5.2}\\label{eq:tagged}\n$$"),
        nbformat.v4.new_markdown_cell("see $\\eqref{eq:tagged}$ and $\\eqref{eq:untagged}$"),
    ]
    return nb


def explorer_image(page) -> str | None:
    return page.evaluate(
        """() => { const imgs = [...document.querySelectorAll('.widget-interact img')];
                   return imgs.length ? imgs[imgs.length - 1].src : null; }"""
    )


def test_run_all_and_move_a_slider(browser, lab, shots):
    ctx = browser.new_context(viewport={"width": 1300, "height": 1000})
    page = ctx.new_page()
    page.goto(f"{lab}/lab/workspaces/slider/tree/05_ship_steering.ipynb?token={TOKEN}")
    page.wait_for_selector(".jp-Notebook", timeout=90_000)
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
    run_all(page, idle_s=90, run_s=240)
    # locators (not element handles) re-resolve if JupyterLab re-renders the output
    slider = page.locator(".widget-interact .widget-slider .noUi-handle").first
    slider.wait_for(state="attached", timeout=60_000)
    page.wait_for_function(
        "() => document.querySelectorAll('.widget-interact img').length > 0", timeout=60_000
    )
    # Scroll to and focus the kp handle from the page itself: the widget's DOM may be
    # re-laid out while JupyterLab settles, which trips Playwright's element actions.
    handle = ".widget-interact .widget-slider .noUi-handle"
    focus = (
        f"() => {{ const h = document.querySelector('{handle}'); if (!h) return false;"
        " h.scrollIntoView({block: 'center'}); h.focus(); return document.activeElement === h; }"
    )
    changed = (
        "(b) => { const i = [...document.querySelectorAll('.widget-interact img')];"
        " return i.length && i[i.length - 1].src !== b; }"
    )
    page.wait_for_function(focus, timeout=30_000)
    before = explorer_image(page)
    page.screenshot(path=str(shots / "lab_before_slider.png"))
    for attempt in range(3):  # focus is lost if the output is re-rendered meanwhile
        page.wait_for_function(focus, timeout=30_000)
        for _ in range(40):
            page.keyboard.press("ArrowRight")
        page.keyboard.press("Enter")
        page.mouse.click(5, 5)  # blur: a slider with continuous_update=False commits
        try:
            page.wait_for_function(changed, arg=before, timeout=30_000)
            break
        except Exception:
            if attempt == 2:
                raise
    after = explorer_image(page)
    page.evaluate(
        "() => { const i = [...document.querySelectorAll('.widget-interact img')];"
        " i[i.length - 1].scrollIntoView({block: 'center'}); }"
    )
    page.screenshot(path=str(shots / "lab_after_slider.png"))
    errors = page.evaluate(
        "() => document.querySelectorAll('.jp-OutputArea-output[data-mime-type*=error]').length"
    )
    ctx.close()
    assert before and after and before != after
    assert errors == 0


def test_tagged_equations_and_eqref_render(browser, lab, shots):
    """The equation markup the notebooks may use renders in JupyterLab (issue 22 item 6).

    JupyterLab 4's MathJax numbers no display by itself (its TeX input has no ``tags``
    option and no setting), so an unnumbered ``\\label`` is cited as "(???)"; an explicit
    ``\\tag{N.k}`` is drawn. An ``$\\eqref{...}$`` to a tag in another cell resolves only
    if that cell was typeset first: the lab typesets cells as they come into view, and
    make test saw "(5.2)" in one run and "(???)" in the next. So the notebooks cite no
    equation across cells (CONTRIBUTING), and this test asserts only what holds always."""
    page = browser.new_context(viewport={"width": 1100, "height": 700}).new_page()
    page.goto(f"{lab}/lab/workspaces/equations/tree/equations.ipynb?token={TOKEN}")
    page.wait_for_function(
        "() => document.querySelectorAll('.jp-MarkdownCell mjx-container').length >= 4",
        timeout=120_000,
    )
    texts = page.evaluate(
        "() => [...document.querySelectorAll('.jp-MarkdownCell .jp-RenderedMarkdown')]"
        ".map(e => e.innerText.replace(/\\s+/g, ''))"
    )
    page.screenshot(path=str(shots / "lab_equations.png"))
    page.context.close()
    assert len(texts) == 3
    assert "(" not in texts[0]  # no automatic number
    assert "(5.2)" in texts[1]  # the explicit tag
    assert texts[2].endswith("and(???)")  # the untagged label never resolves
    assert texts[2] in ("see(5.2)and(???)", "see(???)and(???)")  # the tagged: by typeset order
