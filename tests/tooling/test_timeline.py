"""The per-worker timeline of a test run (tests/timeline.py, benchmarks/timeline.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from benchmarks import timeline
from tools.nbtools import ROOT


def test_the_plugin_writes_each_phase_and_the_summary_reads_it(tmp_path):
    (tmp_path / "test_x.py").write_text(
        "import pytest\n"
        "@pytest.fixture\ndef broken():\n    raise RuntimeError\n"
        "def test_ok():\n    sum(range(10**5))\n"
        "def test_err(broken):\n    pass\n"
    )
    folder = tmp_path / "timeline"
    code = (
        "import sys, pytest, tests.timeline as t, pathlib; "
        f"t.FOLDER = pathlib.Path({str(folder)!r}); "
        f"sys.exit(pytest.main(['-q', '-p', 'no:cacheprovider', '-p', 'no:xdist', "
        f"'--rootdir', {str(tmp_path)!r}, {str(tmp_path / 'test_x.py')!r}], plugins=[t]))"
    )
    # a pytest of its own, not an xdist worker: under make test the worker's id is inherited
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_XDIST")}
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, env=env
    )
    assert r.returncode == 1, r.stdout + r.stderr  # test_err errors in its setup
    lines = [json.loads(x) for x in (folder / "main.jsonl").read_text().splitlines()]
    phases = {(d["test"].split("::")[1], d["phase"]): d for d in lines}
    assert set(phases) == {
        ("test_ok", "setup"), ("test_ok", "call"), ("test_ok", "teardown"),
        ("test_err", "setup"), ("test_err", "teardown"),
    }  # fmt: skip
    assert phases[("test_err", "setup")]["raised"] and not phases[("test_ok", "call")]["raised"]
    assert all(d["end"] >= d["start"] and d["cpu_self"] >= 0 for d in lines)
    # a line of another process (a pytest a test started) is left out of the worker's
    other = dict(lines[0], pid=-1, start=lines[0]["start"] - 100, test="elsewhere.py::t")
    with open(folder / "main.jsonl", "a") as out:
        out.write(json.dumps(other) + "\n")
    text = timeline.summary(timeline.load(folder), min_wall=0)
    assert text.startswith("main: 0 s to ")
    assert "test_x.py" in text and "1 raised" in text and "elsewhere" not in text
    # each line names its xdist group (its file, unmarked); --groups sums them
    assert {d["group"] for d in lines} == {"test_x.py"}
    assert timeline.groups(timeline.load(folder)).startswith('    "test_x.py",  # ')
