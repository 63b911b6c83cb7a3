"""nbgrader in JupyterLab (``make lab-instructor``): the Formgrader lists the course's
assignments, nbgrader's lab extension is loaded, a released notebook opens as a
student sees it (stubs, no solution; its Markdown rendered and its kernel up), and the
Formgrader shows a graded hostile submission to the instructor without running or
fetching anything the student sent (scripts in Markdown and outputs, a remote image)."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import unicodedata
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from tools import lab as labtool
from tools.course import autograde, key, release, sandbox, submissions

from .labserver import TOKEN, running

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = ROOT / "tests" / "fixtures" / "course"
STEM = "00_fixture"
#: the student whose submission the instructor opens in the Formgrader
MALLORY = "mallory"
#: FX.4 solved, with outputs of every kind a browser would run
ACTIVE_OUTPUTS = """
from IPython.display import display
display({"application/javascript": "window.red40js = 1",
         "text/html": "<b>html</b><script>window.red40html = 1</script>"
                      "<img src=x onerror='window.red40img = 1'>",
         "image/svg+xml": "<svg xmlns='http://www.w3.org/2000/svg' onload='window.red40svg = 1'/>",
         "text/plain": "outputs"}, raw=True)
spread = float(np.std(x))
verdict = "wide" if spread > 0.5 else "narrow"
"""
#: a Markdown cell of the student's own, put first
ACTIVE_MARKDOWN = (
    "**Mallory's notes** <script>window.red40md = 1</script>"
    "<img src=x onerror='window.red40mdimg = 1'> ![beacon](http://198.51.100.7/seen.png)"
)
#: a comment the instructor types into the Formgrader (Markdown and math)
COMMENT = "Right spread; see $\\sigma^2$ next time"
FLAGS = ["red40js", "red40html", "red40img", "red40svg", "red40md", "red40mdimg"]


@pytest.fixture(scope="module")
def course():
    tmp = Path(tempfile.mkdtemp(prefix="formgrader-"))
    student_key = tmp / "answers_check.json"
    student_key.write_text(key.render(FIXTURE / "answers.toml", [FIXTURE / "00_fixture.ipynb"]))
    env = {"COURSE_LIB_ANSWERS": str(FIXTURE / "answers.toml"), "COURSE_LIB_KEY": str(student_key)}
    c = tmp / "course"
    with mock.patch.dict(os.environ, env):
        status = release.release(c, [FIXTURE / "00_fixture.ipynb"], 10, FIXTURE / "points.toml")
        assert status == {STEM: "ok"}
        nb = submissions.with_code(submissions.solved(c, STEM), "answer-FX-spread", ACTIVE_OUTPUTS)
        nb.cells.insert(0, nbformat.v4.new_markdown_cell(ACTIVE_MARKDOWN))
        submissions.submit(c, MALLORY, STEM, nb)
        (o,) = autograde.autograde(c, jobs=1, sandboxed=sandbox.available() is not None)
    assert (o.score, o.max_score) == (8.0, 8.0), o.faults
    yield c, env
    shutil.rmtree(tmp, ignore_errors=True)


@pytest.fixture(scope="module")
def lab(course):
    c, extra = course
    args = [*labtool.lab_args(c), f"--LabApp.workspaces_dir={c.parent / 'workspaces'}"]
    with running(c.parent, args, cwd=c, env={**release.env_for(c), **extra},
                 start_timeout=240) as url:  # fmt: skip
        yield url


def test_formgrader_lists_the_assignments(browser, lab, shots):
    ctx = browser.new_context(viewport={"width": 1300, "height": 900})
    page = ctx.new_page()
    page.goto(f"{lab}/formgrader?token={TOKEN}")
    page.wait_for_function("() => document.body.innerText.includes('00_fixture')", timeout=120_000)
    page.screenshot(path=str(shots / "formgrader_assignments.png"))
    text = page.inner_text("body")
    ctx.close()
    assert "Manage Assignments" in text and "00_fixture" in text


def test_nbgrader_lab_extension_is_loaded(browser, lab):
    ctx = browser.new_context()
    page = ctx.new_page()
    page.goto(f"{lab}/lab?token={TOKEN}")
    page.wait_for_selector("#jupyter-config-data", state="attached", timeout=120_000)
    config = json.loads(page.inner_text("#jupyter-config-data") or "{}")
    names = [e["name"] for e in config.get("federated_extensions", [])]
    page.wait_for_selector(".lm-MenuBar-item", timeout=120_000)
    menus = page.inner_text(".lm-MenuBar-content")
    ctx.close()
    assert "@jupyter/nbgrader" in names
    assert "Nbgrader" in menus


def test_released_notebook_opens_as_a_student(browser, lab, shots):
    ctx = browser.new_context(viewport={"width": 1300, "height": 1000})
    page = ctx.new_page()
    page.goto(f"{lab}/lab/tree/release/{STEM}/{STEM}.ipynb?token={TOKEN}")
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=120_000)
    page.wait_for_function(
        "() => document.body.innerText.includes('YOUR CODE HERE')", timeout=60_000
    )
    # the first Markdown cell rendered, and the kernel up: what the student sees once the
    # notebook has opened (the first screenshot showed blank Markdown, "No Kernel")
    page.wait_for_function(
        "() => [...document.querySelectorAll('.jp-RenderedMarkdown')]"
        ".some(e => e.innerText.includes('Fixture'))",
        timeout=60_000,
    )
    page.wait_for_function(
        "() => (document.querySelector('#jp-main-statusbar') || {innerText: ''})"
        ".innerText.includes('| Idle')",
        timeout=120_000,
    )
    # JupyterLab has written the kernel's language_info into the notebook by now (the
    # control below: the old release's is dirty before its kernel says Idle); a moment
    # more for anything else it would change
    page.wait_for_timeout(3000)
    dirty = page.locator(".lm-TabBar-tab.jp-mod-dirty").count()
    page.screenshot(path=str(shots / "released_notebook.png"))
    text = page.inner_text(".jp-Notebook")
    status = page.inner_text("#jp-main-statusbar")
    ctx.close()
    assert dirty == 0, "the freshly opened release is marked modified"
    assert "total = ...  # float, m" in text.replace("\u00a0", " ")
    assert "np.sum(x)" not in text and "BEGIN SOLUTION" not in text
    assert "Problem FX." in text  # Markdown, rendered
    assert "Python 3 (ipykernel) | Idle" in status, status


def test_a_release_with_the_old_language_info_is_dirty_at_once(browser, lab, course):
    """Control of the check above: the release as it was made before (the repository's
    minimal language_info) is marked modified as soon as its kernel is up."""
    c = course[0]
    nb = json.loads((c / "release" / STEM / f"{STEM}.ipynb").read_text(encoding="utf-8"))
    nb["metadata"]["language_info"] = {"name": "python"}
    control = c / "control" / f"{STEM}.ipynb"
    control.parent.mkdir(exist_ok=True)
    control.write_text(json.dumps(nb), encoding="utf-8")
    ctx = browser.new_context(viewport={"width": 1300, "height": 1000})
    page = ctx.new_page()  # a workspace of its own: the other test's notebook stays closed
    page.goto(f"{lab}/lab/workspaces/control/tree/control/{STEM}.ipynb?token={TOKEN}")
    try:
        page.wait_for_selector(".lm-TabBar-tab.jp-mod-dirty", timeout=120_000)
    finally:
        ctx.close()


def _submission_id(course: Path) -> str:
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        return gb.find_submission_notebook(STEM, STEM, MALLORY).id


def test_formgrader_shows_a_hostile_submission_inert(browser, lab, course, shots):
    ctx = browser.new_context(viewport={"width": 1300, "height": 1000})
    page = ctx.new_page()
    asked: list[str] = []
    page.on("request", lambda r: asked.append(r.url))
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(f"{lab}/formgrader/submissions/{_submission_id(course[0])}/?token={TOKEN}")
    page.wait_for_function(
        "() => document.body.innerText.includes('notes') "
        "&& document.body.innerText.includes('outputs')",
        timeout=120_000,
    )
    page.wait_for_load_state("networkidle")
    print("page errors:", errors)
    boxes = "[...document.querySelectorAll('input.score, textarea.comment')]"
    shown = page.evaluate(f"() => {boxes}.map(e => e.placeholder)")
    print("score and comment placeholders:", shown)
    page.screenshot(path=str(shots / "formgrader_hostile_submission.png"), full_page=True)
    ran = page.evaluate(f"() => {FLAGS!r}.filter(k => window[k] !== undefined)")
    text = page.inner_text("body")
    ctx.close()
    assert ran == [], ran  # no script of the student's ran in the instructor's browser
    away = sorted({u for u in asked if not u.startswith(("http://127.0.0.1", "data:"))})
    print("fetched from elsewhere:", away)
    theirs = [u for u in away if "198.51.100.7" in u or "unpkg.com" in u or "red40" in u]
    assert theirs == [], theirs  # nothing the student chose: a beacon, a widget's module
    assert "Mallory's notes" in text and "[image removed: remote URL]" in text


def _offline(ctx, outside: list[str]) -> None:
    """Every request that is not to this machine fails (as with no network at all)."""

    def route(r):
        if r.request.url.startswith(("http://127.0.0.1", "http://localhost", "data:", "about:")):
            return r.continue_()
        outside.append(r.request.url)
        return r.abort()

    ctx.route("**/*", route)


def _log_in(page, lab: str) -> None:
    """Log in as an instructor does (the server's login form, the token as password): the
    Formgrader's own requests carry the login cookie, not the page's ``?token=``."""
    page.goto(f"{lab}/login")
    page.fill("#password_input", TOKEN)
    page.click("#login_submit")
    page.wait_for_url(f"{lab}/lab**", timeout=120_000)


def test_formgrader_grades_offline(browser, lab, course, shots):
    """Manual grading needs no network: nbgrader's page loaded MathJax 2 from cdnjs and its
    formgrade.js called ``MathJax.Hub``, so offline it stopped ("MathJax is not defined")
    and no score or comment box was filled. Now MathJax comes from the server
    (jupyter-server-mathjax, course_lib/grader/templates/formgrade): the math is typeset,
    a score and a comment typed in are saved, and the gradebook has them."""
    from nbgrader.api import Gradebook

    ctx = browser.new_context(viewport={"width": 1300, "height": 1000})
    outside: list[str] = []
    _offline(ctx, outside)
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    failed: list[str] = []
    page.on("response", lambda r: failed.append(f"{r.status} {r.url}") if r.status >= 400 else None)
    log: list[str] = []  # what the page said and asked, printed if a wait fails
    page.on("console", lambda m: log.append(f"console {m.type}: {m.text}"))
    page.on("requestfinished", lambda r: log.append(f"got {r.url}"))
    page.on("requestfailed", lambda r: log.append(f"failed {r.url} {r.failure}"))
    try:
        _log_in(page, lab)
        errors.clear()  # JupyterLab's page is not under test here
        failed.clear()
        page.goto(f"{lab}/formgrader/submissions/{_submission_id(course[0])}/")
        # formgrade.js sets MathJax.loaded when MathJax has typeset the page ("End")
        page.wait_for_function(
            "() => window.MathJax && window.MathJax.loaded === true", timeout=120_000
        )
        score = "input.score#test-FX-spread"
        comment = "textarea.comment#answer-FX-spread-comment"
        page.wait_for_function(
            f"() => document.querySelector({score!r}).placeholder !== ''", timeout=60_000
        )  # nbgrader's models have filled the box from the gradebook (the autograded score)
        typeset = page.evaluate(
            "() => [...document.querySelectorAll('.MathJax')].map(e => e.innerText.trim())"
        )
        print("typeset math:", typeset[:5], "page errors:", errors, "failed:", failed)
        page.evaluate(  # nbgrader's models trigger this when the server answered a save
            "() => $(document).on('finished_saving', "
            "() => { window.saves = (window.saves || 0) + 1; })"
        )
        page.fill(score, "0.5")
        page.press(score, "Tab")
        page.fill(comment, COMMENT)
        page.press(comment, "Tab")
        page.wait_for_function("() => window.saves >= 2", timeout=60_000)
        page.screenshot(path=str(shots / "formgrader_offline.png"))
        page.locator(".MathJax").first.scroll_into_view_if_needed()
        page.screenshot(path=str(shots / "formgrader_offline_math.png"))
    except Exception:
        print("\n".join(log))
        raise
    text = page.inner_text("body")
    ctx.close()
    with Gradebook(f"sqlite:///{course[0] / 'gradebook.db'}") as gb:
        grade = gb.find_grade("test-FX-spread", STEM, STEM, MALLORY)
        note = gb.find_comment("answer-FX-spread", STEM, STEM, MALLORY)
        saved = (grade.manual_score, note.manual_comment)
    assert errors == [], errors  # formgrade.js ran to its end
    # MathJax's files and fonts, nbgrader's scripts and API: all there (the student's
    # own <img src=x> is not found, as it should be)
    assert [f for f in failed if "/static/" in f or "/api/" in f] == [], failed
    assert outside == [], outside  # nothing asked of the network
    # FX.2's "$s^2 + 2 s + 5 x_0$" typeset (MathJax's own text of it), no TeX left
    # (STIX-Web draws math italic letters: U+1D460 for s, which NFKC reads as s)
    flat = ["".join(unicodedata.normalize("NFKC", t).split()) for t in typeset]
    assert any(t.startswith("s2+2s+5x0") for t in flat), typeset
    assert "$s^2" not in text
    assert saved == (0.5, COMMENT), saved
