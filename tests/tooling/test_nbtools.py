"""Executing notebooks in the tools (tools.nbtools.execute, used by the handout build and
``make regen``): a time limit per cell, and one retry of the whole notebook in a fresh
kernel when a cell times out or the kernel dies. The stalls are faked: a cell that sleeps
(or kills its kernel) on the first run only, seen through a marker file in the notebook's
folder, with a limit of a few seconds."""

from __future__ import annotations

import nbformat
import pytest
from nbclient.exceptions import CellExecutionError, CellTimeoutError
from nbformat.v4 import new_code_cell, new_notebook

from tools import handouts, nbtools, regen

LIMIT = 5  # s: the fake stall's cell limit (the cells themselves take milliseconds)
FIRST_RUN = """import pathlib
_marker = pathlib.Path("first-run")
first = not _marker.exists()
_marker.touch()
"""
STALL = FIRST_RUN + "if first:\n    import time; time.sleep(60)\nprint('ran, first run:', first)"
DIE = FIRST_RUN + "if first:\n    import os; os._exit(1)\nprint('ran, first run:', first)"


def notebook(*sources: str) -> nbformat.NotebookNode:
    nb = new_notebook(cells=[new_code_cell(s) for s in sources])
    nb.metadata = nbformat.from_dict({"kernelspec": nbtools.KERNELSPEC})
    return nb


def printed(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))


def retries_said(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if "executing it again in a fresh kernel" in ln]


def test_a_cell_that_times_out_runs_the_notebook_again(tmp_path, capfd):
    """Through the handout build's execute: the stalled first run is dropped, the retry's
    outputs are the result, and the retry is said on stderr."""
    path = tmp_path / "stall.ipynb"
    nbformat.write(notebook(STALL, "print('second cell')"), path)
    nb, sliders, _ = handouts.execute(path, timeout=LIMIT)
    said = retries_said(capfd.readouterr().err)
    assert len(said) == 1 and "stall.ipynb: CellTimeoutError" in said[0], said
    assert "(retry 1 of 1)" in said[0]
    assert "ran, first run: False" in printed(nb) and "second cell" in printed(nb)
    assert sliders == []
    assert nbformat.read(path, as_version=4).cells[0].outputs == []  # the source untouched


def test_a_dead_kernel_runs_the_notebook_again(tmp_path, capfd):
    """Through ``make regen``: the notebook stored is the retry's."""
    path = tmp_path / "dies.ipynb"
    nbformat.write(notebook(DIE), path)
    regen.regen(path, timeout=LIMIT)
    said = retries_said(capfd.readouterr().err)
    assert len(said) == 1 and "dies.ipynb: DeadKernelError" in said[0], said
    assert "ran, first run: False" in printed(nbformat.read(path, as_version=4))


def test_a_second_timeout_is_raised(tmp_path, capfd):
    always = "import time\ntime.sleep(60)"
    with pytest.raises(CellTimeoutError):
        nbtools.execute(notebook(always), tmp_path, name="slow", timeout=LIMIT)
    assert len(retries_said(capfd.readouterr().err)) == 1


def test_an_error_in_a_cell_is_not_retried(tmp_path, capfd):
    with pytest.raises(CellExecutionError, match="ValueError"):
        nbtools.execute(notebook("raise ValueError('no')"), tmp_path, timeout=LIMIT)
    assert retries_said(capfd.readouterr().err) == []


def test_the_limit_comes_from_the_environment(monkeypatch):
    assert nbtools.cell_timeout() == nbtools.CELL_TIMEOUT
    monkeypatch.setenv("NOTEBOOK_CELL_TIMEOUT", "300")
    assert nbtools.cell_timeout() == 300
