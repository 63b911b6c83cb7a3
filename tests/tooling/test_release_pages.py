"""The pages of a released course name nothing outside the machine (no browser here).

nbgrader's Formgrader page calls nbconvert's ``mathjax()`` macro with no URL (MathJax 2
from cdnjs) and its script needs ``MathJax.Hub``; the course's config gives it
``course_lib/grader/templates/formgrade/mathjax.html.j2`` instead, which loads MathJax 2
from the Jupyter server (jupyter-server-mathjax). The browser checks, offline, are
``tests/browser/test_formgrader.py::test_formgrader_grades_offline`` and
``tests/hub/test_formgrader_offline.py``.
"""

from __future__ import annotations

import fnmatch
import re
import sys
import tomllib
from pathlib import Path

import pytest
from nbconvert.exporters import HTMLExporter
from traitlets.config import Config

from course_lib.grader import config
from tools.nbtools import ROOT


def _macro_file(template: str, basedirs: list[str]) -> Path:
    c = Config()
    c.HTMLExporter.template_name = template
    c.HTMLExporter.extra_template_basedirs = basedirs
    return Path(HTMLExporter(config=c).environment.get_template("mathjax.html.j2").filename)


def _configured(root: Path, monkeypatch) -> Config:
    """The course's config of a course folder, without what it installs into nbgrader
    (the hooks, the trusted scorer: this is no nbgrader process)."""
    from course_lib.grader import hooks, trusted

    monkeypatch.setattr(hooks, "install", lambda: None)
    monkeypatch.setattr(trusted, "configure", lambda c, root: None)
    monkeypatch.setenv("COURSE_SANDBOX", "none")
    monkeypatch.setenv("NBGRADER_EXCHANGE", str(root / "exchange"))
    c = Config()
    config.configure(c, root)
    return c


def test_the_formgrader_page_gets_the_servers_mathjax(tmp_path, monkeypatch):
    dirs = list(_configured(tmp_path, monkeypatch).HTMLExporter.extra_template_basedirs)
    assert _macro_file("formgrade", dirs) == config.TEMPLATES / "formgrade" / "mathjax.html.j2"
    assert _macro_file("formgrade", dirs[-1:]).parts[-2] == "base"  # nbgrader's own: cdnjs
    env = HTMLExporter(config=Config()).environment
    html = env.from_string("{% from 'mathjax.html.j2' import mathjax %}{{ mathjax() }}").render()
    assert "cdnjs" in html  # control: nbconvert's macro is the CDN's
    ours = env.from_string((config.TEMPLATES / "formgrade" / "mathjax.html.j2").read_text())
    page = ours.module.mathjax()
    assert "cdnjs" not in page and "http" not in page
    src = re.search(r"/static/jupyter_server_mathjax/([^?\"']+)\?config=([^\"']+)\"", page)
    assert src, page
    # the files the page asks for are what the installed extension serves
    import jupyter_server_mathjax.app as ext

    static = Path(ext.STATIC_ASSETS_PATH)
    assert (static / src.group(1)).is_file()
    for name in src.group(2).split(","):
        assert (static / "config" / f"{name}.js").is_file(), name
    assert (static / "fonts" / "HTML-CSS" / "STIX-Web" / "woff").is_dir()  # webFont STIX-Web
    assert 'webFont: "STIX-Web"' in page
    assert re.search(r'fileversion="2\.7\.\d+"', (static / "MathJax.js").read_text())


def test_the_hubs_feedback_math_stays_the_feedback_pages(tmp_path, monkeypatch):
    """On the hub the environment's course-feedback folder (MathJax 3 inside each feedback
    page, tools.hubsettings) still makes the feedback pages' macro, not the Formgrader's."""
    prefix = tmp_path / "env"
    feedback = prefix / "share" / "jupyter" / "course-feedback" / "base"
    feedback.mkdir(parents=True)
    (feedback / "mathjax.html.j2").write_text('{%- macro mathjax(url="") -%}3{%- endmacro %}')
    monkeypatch.setattr(sys, "prefix", str(prefix))
    dirs = list(_configured(tmp_path / "course", monkeypatch).HTMLExporter.extra_template_basedirs)
    assert _macro_file("feedback", dirs) == feedback / "mathjax.html.j2"
    assert _macro_file("formgrade", dirs) == config.TEMPLATES / "formgrade" / "mathjax.html.j2"


def test_the_wheel_carries_the_templates():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    globs = data["package-data"]["course_lib.grader"]
    base = ROOT / "course_lib" / "grader"
    files = [p.relative_to(base).as_posix() for p in (base / "templates").rglob("*") if p.is_file()]
    assert files
    for f in files:
        assert any(fnmatch.fnmatch(f, g) for g in globs), f


@pytest.mark.parametrize("lock", ["requirements-dev.txt", "hub/requirements-hub.txt"])
def test_the_server_extension_is_pinned(lock):
    assert re.search(r"^jupyter-server-mathjax==\S+$", (ROOT / lock).read_text(), re.M)
