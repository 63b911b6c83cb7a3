"""A notebook's execution takes the same path in every kernel (issue 22: "no notebook's
execution more than twice its run under ``make regen``").

sympy draws on generators of its own (``sympy.core.random``), seeded afresh when it is
imported: Wang's multivariate factorisation picks random evaluation points, and the
assumptions system shuffles the facts it checks. 03's ``sp.factor`` of its four-state
characteristic polynomial (12 symbols) took 0.1 s of CPU for most draws and about 60 s
for one in 13 (sympy seeds 10, 12 and 20 of 0 to 39, each again when repeated): the
131 s and 145 s executions of 03 seen in the handout build and in ``make test``, which
no single run reproduced. ``course_lib.setup()`` now seeds those generators, and 03
cancels the common factor (a gcd, no random draw) instead of factoring.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[2]
NB03 = ROOT / "notebooks" / "03_submarine_pitch.ipynb"

# Runs 03's code cells in an IPython shell up to the cell that divides the characteristic
# polynomials, and reports whether sympy's generators are seeded after the first cell
# (setup) and whether that cell drew on ``rng``, the generator of the polynomial
# algorithms (the assumptions' shuffle, which almost every sympy call draws on, only
# orders the facts checked: seeded by setup, and no cell measured varied with it).
PROBE = r"""
import contextlib, io, json, os, sys
import nbformat
from IPython.core.interactiveshell import InteractiveShell
import sympy.core.random as R

path, target = sys.argv[1], int(sys.argv[2])
nb = nbformat.read(path, as_version=4)
os.chdir(os.path.dirname(path))
InteractiveShell.enable_gui = lambda *a, **k: None  # setup's %matplotlib inline
shell = InteractiveShell.instance()
report = {}
for i, cell in enumerate(nb.cells[: target + 1]):
    if cell.cell_type != "code" or "interact(" in cell.source:
        continue
    before = (R.rng.getstate(), R._assumptions_rng.getstate())
    with contextlib.redirect_stdout(io.StringIO()):
        ok = shell.run_cell(cell.source, silent=True).success
    if not ok:
        report["failed"] = i
        break
    if "setup(" in cell.source and "after_setup" not in report:
        after = (R.rng.getstate(), R._assumptions_rng.getstate())
        from course_lib.notebook import SEED
        R.seed(SEED)
        report["after_setup"] = after == (R.rng.getstate(), R._assumptions_rng.getstate())
    if i == target:
        report["drew"] = before[0] != R.rng.getstate()
print(json.dumps(report))
"""


def _division_cell(nb: nbformat.NotebookNode) -> int:
    cells = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and "char4" in c.source]
    assert len(cells) == 1, f"03's cells naming char4: {cells}"
    return cells[0]


def test_setup_seeds_sympy_and_03s_division_draws_no_random_number():
    target = _division_cell(nbformat.read(NB03, as_version=4))
    env = dict(os.environ, MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1")
    env.pop("PYTHONHASHSEED", None)
    done = subprocess.run(
        [sys.executable, "-c", PROBE, str(NB03), str(target)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        check=True,
    )
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert "failed" not in report, f"03's cell {report.get('failed')} raised: {done.stderr}"
    assert report["after_setup"], "course_lib.setup() left sympy's generators unseeded"
    assert report["drew"] is False, (
        f"03's cell {target} draws on sympy's random generator: its run time then depends "
        "on the draw (sp.factor of a polynomial in 12 symbols: 0.1 s or a minute)"
    )
