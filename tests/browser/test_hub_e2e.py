"""A class on the hub, end to end in chromium: the instructor releases, two students
fetch, work and submit, the instructor collects, autogrades and releases feedback, and
each student reads their own score. The test starts its own hub with its own users
(tests/hub/hubharness.py) and removes them afterwards. Screenshots: build/screenshots/hub/.

Student 1 solves the first exercise (the instructor's solution, typed in), student 2
gets it wrong (every value it asks for doubled); so their scores differ, and each must
see exactly their own.
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

import nbformat
import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "hub"))

import hubharness  # noqa: E402
from hubharness import ASSIGNMENT, Hub, User  # noqa: E402

from . import labserver  # noqa: E402

pytestmark = pytest.mark.hub
BEGIN, END = "### BEGIN SOLUTION", "### END SOLUTION"
STUB = "# YOUR CODE HERE\nraise NotImplementedError()"


@pytest.fixture(scope="module")
def hub():
    yield from hubharness.hub_for_tests()


@pytest.fixture(scope="module")
def hub_shots(shots) -> Path:
    d = shots / "hub"
    d.mkdir(parents=True, exist_ok=True)
    return d


def solution_lines(hub: Hub, region: int) -> list[str]:
    """The instructor's solution lines of answer cell number ``region`` (0-based)."""
    src = nbformat.read(
        hub.instructor.home / "course" / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb", 4
    )
    answers = [c for c in src.cells if c.metadata.get("nbgrader", {}).get("solution")]
    text = answers[region].source
    inner = text[text.index(BEGIN) + len(BEGIN) : text.index(END)]
    return [ln.strip() for ln in inner.splitlines() if len(ln.strip()) > 12]


def first_exercise(hub: Hub) -> tuple[str, str, float]:
    """(the first answer cell as student 1 fills it, as student 2 does, its points)."""
    src = nbformat.read(
        hub.instructor.home / "course" / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb", 4
    )
    cells = src.cells
    i = next(k for k, c in enumerate(cells) if c.metadata.get("nbgrader", {}).get("solution"))
    right = "\n".join(ln for ln in cells[i].source.splitlines() if ln.strip() not in (BEGIN, END))
    names = re.findall(r"^(\w+) = \.\.\.", cells[i].source, flags=re.M)
    wrong = right + "\n" + "\n".join(f"{n} = 2 * {n}  # a mistake" for n in names)
    points = 0.0
    for c in cells[i + 1 :]:
        meta = c.metadata.get("nbgrader", {})
        if not meta.get("grade"):
            break
        points += float(meta.get("points", 0))
    return right, wrong, points


OPEN: list = []  # browser contexts, for a screenshot of every page when a step fails


@pytest.fixture(autouse=True)
def shots_of_open_pages(shots):
    yield
    for k, ctx in enumerate(OPEN):
        for j, page in enumerate(ctx.pages):
            try:
                page.screenshot(path=str(shots / "hub" / f"left_open_{k}_{j}.png"))
            except Exception:  # noqa: BLE001 - a closed page: nothing to show
                pass
    OPEN.clear()


def login(browser, hub: Hub, user: User):
    ctx = browser.new_context(viewport={"width": 1400, "height": 950})
    OPEN.append(ctx)
    ctx.set_default_timeout(120_000)
    page = ctx.new_page()
    page.goto(f"{hub.url}/hub/login")
    page.fill("#username_input", user.name)
    page.fill("#password_input", user.password)
    page.click("#login_submit")
    # the hub spawns the server (slow on a shared machine), then the OAuth round trip to Lab
    page.wait_for_url(re.compile(rf"/user/{re.escape(user.name)}/lab"), timeout=300_000)
    page.wait_for_selector("#jp-main-dock-panel", timeout=180_000)
    return ctx, page


# nbgrader's menu (its Lumino node id): a click on the title of an open menu closes it,
# and a Lab still restoring its layout can take the focus, so that Escape misses the
# menu; every step waits until the menu is really open or really closed.
NBGRADER_MENU = "#jp-mainmenu-nbgrader"


def open_nbgrader_menu(page):
    menu = page.locator(NBGRADER_MENU)
    for _ in range(6):
        if not menu.is_visible():
            page.click("li.lm-MenuBar-item:has-text('Nbgrader')")
        try:
            menu.wait_for(state="visible", timeout=10_000)
            return menu
        except PlaywrightTimeout:
            continue
    raise AssertionError("nbgrader's menu does not open")


def close_nbgrader_menu(page) -> None:
    menu = page.locator(NBGRADER_MENU)
    for _ in range(6):
        if not menu.is_visible():
            return
        page.keyboard.press("Escape")
        try:
            menu.wait_for(state="hidden", timeout=5_000)
            return
        except PlaywrightTimeout:
            page.click("li.lm-MenuBar-item:has-text('Nbgrader')")  # toggles it closed
    raise AssertionError("nbgrader's menu does not close")


def nbgrader_menu(page) -> list[str]:
    menu = open_nbgrader_menu(page)
    labels = menu.locator(".lm-Menu-itemLabel").all_inner_texts()
    close_nbgrader_menu(page)
    return labels


def open_assignment_list(page):
    open_nbgrader_menu(page).locator(".lm-Menu-item:has-text('Assignment List')").click()
    page.wait_for_selector("#released_assignments_list", timeout=60_000)


def formgrader_action(page, row: str, cls: str) -> str:
    """Click the action ``cls`` of the table row ``row``; wait for nbgrader's modal."""
    page.locator(f"tr:has-text('{row}') td.{cls} a").first.click()
    modal = page.locator("#success-modal, #error-modal")
    modal.wait_for(state="visible", timeout=600_000)
    text = modal.inner_text()
    ok = page.locator("#success-modal").count() > 0
    modal.locator("button.close, .modal-footer button").first.click()
    modal.wait_for(state="detached", timeout=30_000)
    assert ok, text
    return text


def run_all(page):
    # Run All stops at the first unsolved exercise (its stub raises NotImplementedError)
    labserver.run_all(page, idle_s=180, run_s=600, settle_s=120, wait_start=False)


def student_works(browser, hub: Hub, user: User, text: str, shots: Path, tag: str) -> None:
    ctx, page = login(browser, hub, user)
    try:
        assert "Formgrader" not in nbgrader_menu(page)  # the Formgrader is the instructor's only
        open_assignment_list(page)
        row = page.locator(f"#released_assignments_list .list_item:has-text('{ASSIGNMENT}')")
        row.wait_for(timeout=120_000)
        page.screenshot(path=str(shots / f"02_{tag}_assignments.png"))
        row.locator("button:has-text('Fetch')").click()
        page.locator(
            f"#fetched_assignments_list .list_item:has-text('{ASSIGNMENT}')"
        ).first.wait_for(timeout=120_000)
        page.goto(
            f"{hub.url}/user/{user.name}/lab/tree/{hub.course_id}/{ASSIGNMENT}/{ASSIGNMENT}.ipynb"
        )
        page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=180_000)
        cell = page.locator(".jp-Notebook .jp-CodeCell:has-text('NotImplementedError')").first
        cell.locator(".cm-content").click()
        page.keyboard.press("Control+a")
        page.keyboard.press("Delete")
        page.keyboard.insert_text(text)
        page.keyboard.press("Escape")
        run_all(page)
        page.keyboard.press("Control+s")
        page.wait_for_timeout(2000)
        cell.scroll_into_view_if_needed()
        page.screenshot(path=str(shots / f"03_{tag}_worked.png"))
        # the file on disk holds the student's work
        saved = Path(user.home / hub.course_id / ASSIGNMENT / f"{ASSIGNMENT}.ipynb").read_text()
        assert json.dumps(text.splitlines()[-1])[1:-1] in saved
        page.goto(f"{hub.url}/user/{user.name}/lab")
        page.wait_for_selector("#jp-main-dock-panel")
        open_assignment_list(page)
        fetched = page.locator(
            f"#fetched_assignments_list .list_item:has-text('{ASSIGNMENT}')"
        ).first
        fetched.locator("button:has-text('Submit')").click()
        page.locator(
            f"#submitted_assignments_list .list_item:has-text('{ASSIGNMENT}')"
        ).first.wait_for(timeout=120_000)
        page.screenshot(path=str(shots / f"04_{tag}_submitted.png"))
    finally:
        ctx.close()


def student_feedback(browser, hub: Hub, user: User, shots: Path, tag: str) -> str:
    ctx, page = login(browser, hub, user)
    try:
        open_assignment_list(page)
        sub = page.locator(f"#submitted_assignments_list .list_item:has-text('{ASSIGNMENT}')").first
        sub.wait_for(timeout=120_000)
        sub.locator("button:has-text('Fetch Feedback')").click()
        folder = f"{hub.course_id}/{ASSIGNMENT}/feedback"
        feedback = user.home / folder  # nbgrader writes feedback/<timestamp>/<notebook>.html
        stamp = None
        deadline = time.monotonic() + 120
        while stamp is None and time.monotonic() < deadline:
            found = sorted(feedback.glob(f"*/{ASSIGNMENT}.html")) if feedback.exists() else []
            stamp = found[-1].parent.name if found else None
            if stamp is None:
                page.wait_for_timeout(1000)
        assert stamp, "no feedback fetched"
        page.screenshot(path=str(shots / f"07_{tag}_feedback_fetched.png"))
        # offline, as on a hub without internet access: anything not from the hub fails
        outside: list[str] = []

        def offline(route):
            if route.request.url.startswith(hub.url):
                return route.continue_()
            outside.append(route.request.url)
            return route.abort()

        ctx.route("**/*", offline)
        page.goto(f"{hub.url}/user/{user.name}/files/{folder}/{stamp}/{ASSIGNMENT}.html")
        page.wait_for_selector("body")
        # the math is typeset by the MathJax inlined in the page (tools.hub), not a CDN's
        page.wait_for_selector("mjx-container svg", timeout=60_000)
        assert not outside, outside
        assert page.locator("mjx-container").count() > 0
        body = page.inner_text("body")
        (shots / f"08_{tag}_feedback.html").write_text(page.content())
        page.screenshot(path=str(shots / f"08_{tag}_feedback.png"), full_page=False)
        return body
    finally:
        ctx.close()


def test_a_class_on_the_hub(browser, hub: Hub, hub_shots: Path):
    prof = hub.instructor
    s1, s2 = hub.students
    right, wrong, points = first_exercise(hub)
    unsolved = solution_lines(hub, 1)  # nobody solved the second exercise
    assert unsolved
    assert points > 0

    # 1. the instructor sees the Formgrader and releases the assignment
    ctx, page = login(browser, hub, prof)
    assert "Formgrader" in nbgrader_menu(page)
    open_nbgrader_menu(page).locator(".lm-Menu-item").filter(
        has_text=re.compile(r"^Formgrader$")
    ).click()
    page.wait_for_selector("iframe[src*='formgrader']", timeout=120_000)
    frame = page.frame_locator("iframe[src*='formgrader']").first
    frame.locator("body").wait_for(timeout=120_000)
    page.wait_for_timeout(3000)
    print("formgrader panel:", frame.locator("body").inner_text()[:500])
    frame.locator(f"text={ASSIGNMENT}").first.wait_for(timeout=120_000)
    page.screenshot(path=str(hub_shots / "01_instructor_formgrader.png"))
    fg = ctx.new_page()
    fg.goto(f"{hub.url}/user/{prof.name}/formgrader/manage_assignments")
    fg.locator(f"tr:has-text('{ASSIGNMENT}') td.assign a").wait_for(timeout=120_000)
    formgrader_action(fg, ASSIGNMENT, "assign")
    fg.locator(f"tr:has-text('{ASSIGNMENT}') td.release a").wait_for(timeout=60_000)
    formgrader_action(fg, ASSIGNMENT, "release")
    fg.locator(f"tr:has-text('{ASSIGNMENT}') .label-success:has-text('released')").wait_for(
        timeout=60_000
    )
    fg.screenshot(path=str(hub_shots / "01_instructor_released.png"))
    ctx.close()

    # 2. each student fetches, works and submits
    student_works(browser, hub, s1, right, hub_shots, "student1")
    student_works(browser, hub, s2, wrong, hub_shots, "student2")

    # 3. the instructor collects, autogrades and releases feedback
    ctx, _ = login(browser, hub, prof)
    fg = ctx.new_page()
    fg.goto(f"{hub.url}/user/{prof.name}/formgrader/manage_assignments")
    fg.locator(f"tr:has-text('{ASSIGNMENT}') td.collect a").wait_for(timeout=120_000)
    formgrader_action(fg, ASSIGNMENT, "collect")
    fg.goto(f"{hub.url}/user/{prof.name}/formgrader/manage_submissions/{ASSIGNMENT}")
    scores = {}
    for s in (s1, s2):
        fg.locator(f"tr:has-text('{s.name}') td.autograde a").wait_for(timeout=120_000)
        formgrader_action(fg, s.name, "autograde")
        score = fg.locator(f"tr:has-text('{s.name}') td.score")
        fg.wait_for_function(
            "(n) => [...document.querySelectorAll('tr')].some(r => r.innerText.includes(n)"
            " && /\\d+(\\.\\d+)? \\/ \\d+/.test(r.querySelector('td.score')?.innerText || ''))",
            arg=s.name,
            timeout=120_000,
        )
        scores[s.name] = float(score.inner_text().split("/")[0])
    fg.screenshot(path=str(hub_shots / "05_instructor_autograded.png"))
    fg.goto(f"{hub.url}/user/{prof.name}/formgrader/manage_assignments")
    fg.locator(f"tr:has-text('{ASSIGNMENT}') td.generate-feedback a").wait_for(timeout=120_000)
    formgrader_action(fg, ASSIGNMENT, "generate-feedback")
    formgrader_action(fg, ASSIGNMENT, "release-feedback")
    fg.screenshot(path=str(hub_shots / "06_instructor_feedback_released.png"))
    ctx.close()
    assert scores[s1.name] == pytest.approx(points), scores  # the solved exercise's tests
    assert scores[s2.name] == 0, scores

    # 4. each student fetches their feedback and sees their own score
    for s, tag in ((s1, "student1"), (s2, "student2")):
        body = student_feedback(browser, hub, s, hub_shots, tag)
        m = re.search(r"Score:\s*([\d.]+)\s*/\s*([\d.]+)", body)
        assert m, body[:500]
        assert float(m.group(1)) == pytest.approx(scores[s.name]), (s.name, m.group(0))
        # no hidden test and no instructor solution in what a student receives
        assert "BEGIN HIDDEN TESTS" not in body and "_require(" not in body
        assert not [ln for ln in unsolved if ln in body], s.name
