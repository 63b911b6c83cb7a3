"""``tests/quick_imports.py`` blocks ``rfc3987_syntax``: nbformat's validation still
accepts a valid notebook and refuses an invalid one, and the block saves the import."""

from __future__ import annotations

import subprocess
import sys

from tools.nbtools import ROOT

CHECK = """
import sys, time
t0 = time.process_time()
if sys.argv[1] == "blocked":
    import quick_imports
import nbformat
from nbformat.validator import ValidationError
nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1 + 1")])
nbformat.validate(nb)
bad = nbformat.from_dict(nbformat.v4.new_notebook())
bad.cells = [{"cell_type": "code", "source": 1}]
try:
    nbformat.validate(bad)
except ValidationError:
    refused = True
else:
    refused = False
print(refused, sys.modules.get("rfc3987_syntax", "absent") is None,
      "jsonschema" in sys.modules, round(time.process_time() - t0, 2))
"""


def run(mode: str) -> list[str]:
    r = subprocess.run(
        [sys.executable, "-c", CHECK, mode],
        cwd=ROOT / "tests",
        capture_output=True,
        text=True,
        check=True,
    )
    return r.stdout.split()


def test_nbformat_validates_with_rfc3987_syntax_blocked():
    refused, blocked, jsonschema, seconds = run("blocked")
    assert refused == "True"  # an invalid notebook is refused
    assert blocked == "True"  # and the grammar was not built
    assert jsonschema == "True", "nbformat validated without jsonschema: the test shows nothing"
    print(f"nbformat import and validation, blocked: {seconds} s of CPU")


def test_without_the_block_the_same_validation():
    refused, blocked, _, seconds = run("plain")
    assert refused == "True" and blocked == "False"
    print(f"nbformat import and validation, not blocked: {seconds} s of CPU")


def test_grading_processes_block_it_too():
    """The grading workers that autograde spawns import ``tools.course.autograde`` in a
    fresh interpreter, and ``tools.course.release.nbgrader`` runs each nbgrader command
    through ``NBGRADER_MAIN``: both block the grammar before nbformat loads jsonschema."""
    from tools.course.release import NBGRADER_MAIN

    probe = "import sys; print(sys.modules.get('rfc3987_syntax', 'absent') is None)"
    worker = "import tools.course.autograde, nbformat.validator; " + probe
    prefix, main = NBGRADER_MAIN.rsplit(";", 1)
    assert main.strip() == "main()"  # nbgrader's own entry point, after the block
    command = prefix + "; import nbformat.validator; " + probe
    for code in (worker, command):
        r = subprocess.run(
            [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
        )
        assert r.stdout.split() == ["True"], (code, r.stdout, r.stderr)
