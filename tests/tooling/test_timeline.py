"""The per-worker timeline of a test run (tests/timeline.py, benchmarks/timeline.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from benchmarks import timeline
from tests import timeline as tl
from tools.nbtools import ROOT


def _run_with_the_plugin(tmp_path):
    """Run ``tmp_path/test_x.py`` in a pytest of its own with the timeline plugin writing
    to ``tmp_path/timeline``: the process and the lines it wrote (``main.jsonl``)."""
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
    lines = [json.loads(x) for x in (folder / "main.jsonl").read_text().splitlines()]
    return r, lines


def test_the_plugin_writes_each_phase_and_the_summary_reads_it(tmp_path):
    (tmp_path / "test_x.py").write_text(
        "import pytest\n"
        "@pytest.fixture\ndef broken():\n    raise RuntimeError\n"
        "def test_ok():\n    sum(range(10**5))\n"
        "def test_err(broken):\n    pass\n"
    )
    r, lines = _run_with_the_plugin(tmp_path)
    folder = tmp_path / "timeline"
    assert r.returncode == 1, r.stdout + r.stderr  # test_err errors in its setup
    lines = [d for d in lines if d["phase"] != "collect"]  # the collection's (below)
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
    assert '    "test_x.py",  # ' in timeline.groups(timeline.load(folder))


# a fork server: a child of the worker that outlives the test, forks a grader that
# computes for 0.6 s of CPU and reaps it itself (as multiprocessing's forkserver does for
# grading), then waits for the end of its input (the worker's exit)
SERVER = (
    "import os, sys, time\n"
    "pid = os.fork()\n"
    "if pid == 0:\n"
    "    t = time.process_time()\n"
    "    while time.process_time() - t < 0.6:\n"
    "        pass\n"
    "    os._exit(0)\n"
    "os.waitpid(pid, 0)\n"
    "print('graded', flush=True)\n"
    "sys.stdin.read()\n"
)


def test_a_fork_servers_work_counts_in_the_group_it_was_done_in(tmp_path):
    (tmp_path / "server.py").write_text(SERVER)
    (tmp_path / "test_x.py").write_text(
        "import subprocess, sys, pytest\n"
        "@pytest.fixture(scope='session')\n"
        "def server():\n"  # never waited for: it ends with the worker, init reaps it
        f"    return subprocess.Popen([sys.executable, {str(tmp_path / 'server.py')!r}],\n"
        "        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)\n"
        "@pytest.mark.xdist_group('grading')\n"
        "def test_grade(server):\n"
        "    assert server.stdout.readline() == 'graded\\n'\n"
        "@pytest.mark.xdist_group('after')\n"
        "def test_after():\n"
        "    pass\n"
    )
    r, lines = _run_with_the_plugin(tmp_path)
    folder = tmp_path / "timeline"
    assert r.returncode == 0, r.stdout + r.stderr
    by_group: dict[str, float] = {}
    for d in lines:
        by_group[d["group"]] = by_group.get(d["group"], 0.0) + timeline.cpu_of(d)
    # the grader's 0.6 s in its group, which the worker's own and reaped children's miss
    worker_seen = sum(d["cpu_self"] + d["cpu_children"] for d in lines if d["group"] == "grading")
    assert worker_seen < 0.3 and by_group["grading"] >= 0.55, (worker_seen, by_group)
    assert by_group["after"] < 0.2, by_group
    # the worker's start and collection: a line of its own, counted in --groups' sum
    (collect,) = [d for d in lines if d["phase"] == "collect"]
    assert collect["group"] == "(collection)" and collect["cpu_self"] > 0.1
    text = timeline.groups(timeline.load(folder), by_cpu=True)
    names = [line.split('"')[1] for line in text.splitlines() if '"' in line]
    assert names.index("grading") < names.index("after"), text  # the costlier first
    assert "# all 3 groups:" in text.splitlines()[-1]


def test_cpu_below_counts_a_live_descendants_reaped_children():
    # this process's children: none computing; the sum is what /proc says of them
    before = tl.cpu_below()
    p = subprocess.Popen(
        [sys.executable, "-c", SERVER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert p.stdout.readline() == "graded\n"
        assert tl.cpu_below() - before >= 0.55
    finally:
        p.stdin.close()
        p.wait()
    assert tl.cpu_below(root=p.pid) == 0.0  # an ended process has nothing below it
