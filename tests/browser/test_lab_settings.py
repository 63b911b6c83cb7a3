"""``make lab`` (tools.lab): no news popup, the settings override is served, and the file
browser opens on the workbook's notebooks folder."""

from __future__ import annotations

import json
import urllib.request

import pytest

from tools import lab as labtool

from .labserver import TOKEN, running


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """``make lab``'s server (its settings override, its options), once for both tests."""
    labtool.install_settings()
    tmp = tmp_path_factory.mktemp("lab-settings")
    args = [
        *labtool.lab_args(),
        f"--LabApp.workspaces_dir={tmp / 'workspaces'}",
        f"--LabApp.user_settings_dir={tmp / 'user-settings'}",
    ]
    with running(tmp, args, cwd=labtool.ROOT) as url:
        yield url


def test_settings_override_is_served(lab):
    plugin = "@jupyterlab/apputils-extension:notification"
    with urllib.request.urlopen(f"{lab}/lab/api/settings/{plugin}?token={TOKEN}") as r:
        settings = json.load(r)
    # jupyterlab_server applies overrides to the schema's defaults
    props = settings["schema"]["properties"]
    assert props["fetchNews"]["default"] == "false"
    assert props["checkForUpdates"]["default"] is False


def test_no_news_popup_and_notebooks_folder_open(browser, lab, shots):
    ctx = browser.new_context(viewport={"width": 1300, "height": 900})
    page = ctx.new_page()
    outside: list[str] = []
    page.on(
        "request",
        lambda r: outside.append(r.url) if not r.url.startswith((lab, "data:", "blob:")) else None,
    )
    page.goto(f"{lab}/?token={TOKEN}")
    page.wait_for_selector(".jp-DirListing-item", timeout=90_000)
    page.wait_for_function(
        "() => document.body.innerText.includes('05_ship_steering.ipynb')", timeout=60_000
    )
    page.wait_for_timeout(4000)  # the news question used to appear a moment after load
    text = page.inner_text("body")
    crumbs = page.inner_text(".jp-BreadCrumbs")
    toasts = page.locator(".Toastify__toast").count()
    page.screenshot(path=str(shots / "lab_start.png"))
    ctx.close()
    assert "official Jupyter news" not in text
    assert toasts == 0
    assert "notebooks" in crumbs
    assert "01_dynamics_fundamentals.ipynb" in text
    assert not outside, f"JupyterLab asked the network: {outside[:3]}"
