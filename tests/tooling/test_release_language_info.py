"""A released notebook stores the ``language_info`` that the students' kernel reports.

JupyterLab writes the kernel's ``language_info`` (its ``kernel_info`` reply) into the
notebook's metadata as soon as the kernel is up; a release that stored the repository's
minimal one (``{"name": "python"}``) was "modified" the moment a student opened it, and
closing it asked them to save changes they never made. The browser check of the same
thing is ``tests/browser/test_formgrader.py::test_released_notebook_opens_as_a_student``.
"""

from __future__ import annotations

import json

import pytest
from jupyter_client.manager import start_new_kernel

from tools.course.source import kernel_language_info
from tools.nbtools import LANGUAGE_INFO, ROOT


def _kernel_reply() -> dict:
    """The ``language_info`` of a real kernel of the students' kernelspec (python3)."""
    km, kc = start_new_kernel(kernel_name="python3")
    try:
        kc.kernel_info()
        reply = kc.get_shell_msg(timeout=60)
        while reply["msg_type"] != "kernel_info_reply":
            reply = kc.get_shell_msg(timeout=60)
        return reply["content"]["language_info"]
    finally:
        kc.stop_channels()
        km.shutdown_kernel(now=True)


@pytest.fixture(scope="module")
def kernel_info() -> dict:
    return _kernel_reply()


def test_release_stores_the_kernels_language_info(fixture_release, kernel_info):
    released = fixture_release.course / "release" / "00_fixture" / "00_fixture.ipynb"
    meta = json.loads(released.read_text(encoding="utf-8"))["metadata"]
    assert meta["language_info"] == kernel_info  # what JupyterLab would write: no change
    assert meta["kernelspec"]["name"] == "python3"


def test_language_info_of_another_interpreter_is_asked_of_it(kernel_info):
    # the hub's environment: its own python is asked (here the same interpreter, by a
    # path that is not sys.executable, so the subprocess route runs)
    import sys
    from pathlib import Path

    other = Path(sys.executable).parent / ".." / "bin" / Path(sys.executable).name
    assert kernel_language_info(other) == kernel_info == kernel_language_info()


def test_repository_notebooks_keep_the_minimal_language_info():
    # the determinism rule: the committed notebooks store no Python version
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        meta = json.loads(path.read_text(encoding="utf-8"))["metadata"]
        assert meta["language_info"] == LANGUAGE_INFO, path.name
