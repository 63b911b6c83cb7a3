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

LIMIT = 3  # s: the fake stall's cell limit (the cells themselves take milliseconds)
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


# --- the same rule in grading (tools.course.autograde): nbgrader runs the kernel -------
def graded_notebook(path, *outputs_per_cell) -> None:
    from nbformat.v4 import new_output

    cells = []
    for i, enames in enumerate(outputs_per_cell):
        c = new_code_cell(f"x{i} = 1")
        c.metadata["nbgrader"] = {"grade_id": f"cell-{i}"}
        c.outputs = [new_output("error", ename=e, evalue="", traceback=[]) for e in enames]
        cells.append(c)
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(new_notebook(cells=cells), path)


def test_a_cell_that_timed_out_unrun_is_a_stall_but_an_interrupted_loop_is_not(tmp_path):
    from tools.course import autograde

    nb = tmp_path / "graded.ipynb"
    graded_notebook(nb, [], ["CellTimeoutError"], ["KeyboardInterrupt", "CellTimeoutError"])
    assert autograde.stalled_cells(nb) == ["cell-1"]
    graded_notebook(nb, ["ValueError"], ["KeyboardInterrupt", "CellTimeoutError"])
    assert autograde.stalled_cells(nb) == []
    assert autograde.stalled_cells(tmp_path / "missing.ipynb") == []


class FakeNbgrader:
    """nbgrader's API as the grading worker calls it: the first run of a submission
    leaves a stalled cell (or a dead kernel's log), the next a clean notebook ("always":
    every run stalls)."""

    def __init__(self, course, first: str):
        self.course, self.first, self.calls = course, first, 0

    def autograde(self, assignment, student, force, create):
        self.calls += 1
        nb = self.course / "autograded" / student / assignment / f"{assignment}.ipynb"
        stalled = self.first == "always" or (self.calls == 1 and self.first == "stall")
        graded_notebook(nb, [], ["CellTimeoutError"] if stalled else [])
        if self.calls == 1 and self.first == "dies":
            return {"success": False, "log": "nbclient.exceptions.DeadKernelError: Kernel died"}
        return {"success": True, "log": ""}


@pytest.mark.parametrize(("first", "said"), [("stall", "cells cell-1 timed out unrun"),
                                             ("dies", "the kernel died"),
                                             ("clean", None)])  # fmt: skip
def test_a_stalled_or_dead_grading_run_is_graded_once_more(tmp_path, monkeypatch, capfd,
                                                           first, said):  # fmt: skip
    from tools.course import autograde

    fake = FakeNbgrader(tmp_path, first)
    monkeypatch.chdir(tmp_path)  # a grading worker runs in the course folder
    monkeypatch.setattr(autograde, "_API", fake)
    ok, _, _ = autograde._autograde("ann", "a1")
    err = capfd.readouterr().err
    assert ok and fake.calls == (1 if said is None else 2)
    if said is None:
        assert "once more" not in err
    else:
        assert f"autograde ann/a1: {said}; grading it once more" in err


def test_a_stall_that_comes_back_is_not_graded_a_third_time(tmp_path, monkeypatch):
    from tools.course import autograde

    fake = FakeNbgrader(tmp_path, "always")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(autograde, "_API", fake)
    ok, _, _ = autograde._autograde("ann", "a1")
    assert ok and fake.calls == 2  # the second stall stands: a fault in the report
