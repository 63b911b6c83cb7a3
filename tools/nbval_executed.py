"""Strict nbval on executed notebooks (a pytest plugin; the root ``conftest.py`` loads it).

``pytest --nbval-executed --nbval-sanitize-with tests/nbval_sanitize.cfg NB.ipynb``
collects a notebook as nbval does, one item per code cell, and checks each cell with
nbval's own rules: a cell that raised fails (unless tagged ``raises-exception`` or
marked ``NBVAL_RAISES_EXCEPTION``); an unrun cell must have no stored outputs; every
other cell's stored outputs are compared with the fresh ones by nbval's
``compare_outputs`` after its sanitize rules (text, HTML, LaTeX; images, metadata and
widget views skipped, as nbval does), ``NBVAL_IGNORE_OUTPUT`` and ``NBVAL_SKIP``
honoured. The difference is where the fresh outputs come from: not a kernel of nbval's
own, but the notebook's one execution in this run (:func:`tools.executed.executed`),
which the handout build, the stored-outputs check and the grading tests share.

It also gives every test the session fixture ``executed_notebook``: call it with a
notebook (a path, or a stem of ``notebooks/``) to get its
:class:`tools.executed.Execution`.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from nbval.plugin import IPyNbCell, IPyNbFile, coalesce_streams

from .executed import Execution, executed
from .nbtools import NOTEBOOK_DIR


def pytest_addoption(parser):
    group = parser.getgroup("nbval")
    group.addoption(
        "--nbval-executed",
        action="store_true",
        help="strict nbval on each notebook's one shared execution (tools/nbval_executed.py)",
    )


def pytest_collect_file(file_path, parent):
    opt = parent.config.option
    if opt.nbval_executed and file_path.suffix == ".ipynb":
        if opt.nbval or opt.nbval_lax:
            raise pytest.UsageError("--nbval-executed replaces --nbval and --nbval-lax")
        return ExecutedNbFile.from_parent(parent, path=file_path)
    return None


def notebook_path(notebook: str | Path) -> Path:
    """A path as given, or the notebook of ``notebooks/`` whose stem is ``notebook``."""
    p = Path(notebook)
    if p.suffix == ".ipynb":
        return p.resolve()
    found = sorted(NOTEBOOK_DIR.glob(f"{notebook}*.ipynb"))
    if len(found) != 1:
        raise ValueError(f"notebook must name one notebook of {NOTEBOOK_DIR}, got {notebook!r}")
    return found[0]


@pytest.fixture(scope="session")
def executed_notebook():
    """``executed_notebook("05_ship_steering")`` (or a path): the notebook's execution,
    run once per test session and content (``build/executed/``), shared by all tests."""

    def get(notebook: str | Path) -> Execution:
        return executed(notebook_path(notebook))

    return get


class ExecutedNbFile(IPyNbFile):
    """nbval's notebook collector, without a kernel: the cells read one execution."""

    execution: Execution | None = None
    failure: BaseException | None = None

    def setup(self):
        self.setup_sanitize_files()
        try:
            self.execution = executed(Path(self.fspath))
        except Exception as exc:  # a timeout twice, a dead kernel twice: every cell says it
            self.failure = exc

    def collect(self):
        for item in super().collect():
            yield ExecutedNbCell.from_parent(
                self, name=item.name, cell_num=item.cell_num, cell=item.cell, options=item.options
            )

    def teardown(self):
        pass


class ExecutedNbCell(IPyNbCell):
    def fresh_outputs(self) -> list:
        parent = self.parent
        if parent.failure is not None:
            self.raise_cell_error(f"the notebook did not execute: {parent.failure!r}")
        code = [c for c in parent.execution.notebook.cells if c.cell_type == "code"]
        if self.cell_num >= len(code) or code[self.cell_num].source != self.cell.source:
            self.raise_cell_error("the execution does not match the notebook's cells")
        return list(code[self.cell_num].outputs)

    def runtest(self):
        if self.options["skip"]:
            pytest.skip()
        outs = coalesce_streams(self.fresh_outputs())
        self.test_outputs = outs
        for out in outs:
            if out.get("output_type") == "error" and not self.options["check_exception"]:
                self.raise_cell_error(
                    "Cell execution caused an exception", "\n" + "\n".join(out["traceback"])
                )
        unrun = self.cell.execution_count is None
        if unrun and self.cell.outputs:
            self.raise_cell_error("Unrun reference cell has outputs")
        if self.options["check"] and not unrun:
            if not self.compare_outputs(outs, coalesce_streams(self.cell.outputs)):
                self.raise_cell_error("Cell outputs differ", "\n".join(self.comparison_traceback))
