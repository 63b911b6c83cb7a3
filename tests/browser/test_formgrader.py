"""nbgrader in JupyterLab (``make lab-instructor``): the Formgrader lists the course's
assignments, nbgrader's lab extension is loaded, and a released notebook opens as a
student sees it (stubs, no solution)."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from unittest import mock

import pytest

from tools import lab as labtool
from tools.course import key, release

from .labserver import TOKEN, running

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = ROOT / "tests" / "fixtures" / "course"


@pytest.fixture(scope="module")
def course():
    tmp = Path(tempfile.mkdtemp(prefix="formgrader-"))
    student_key = tmp / "answers_check.json"
    student_key.write_text(key.render(FIXTURE / "answers.toml", [FIXTURE / "00_fixture.ipynb"]))
    env = {"COURSE_LIB_ANSWERS": str(FIXTURE / "answers.toml"), "COURSE_LIB_KEY": str(student_key)}
    c = tmp / "course"
    with mock.patch.dict(os.environ, env):
        status = release.release(c, [FIXTURE / "00_fixture.ipynb"], 10, FIXTURE / "points.toml")
    assert status == {"00_fixture": "ok"}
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
    page.goto(f"{lab}/lab/tree/release/00_fixture/00_fixture.ipynb?token={TOKEN}")
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=120_000)
    page.wait_for_function(
        "() => document.body.innerText.includes('YOUR CODE HERE')", timeout=60_000
    )
    page.screenshot(path=str(shots / "released_notebook.png"))
    text = page.inner_text(".jp-Notebook")
    ctx.close()
    assert "total = ...  # float, m" in text.replace("\u00a0", " ")
    assert "np.sum(x)" not in text and "BEGIN SOLUTION" not in text
