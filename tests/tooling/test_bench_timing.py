"""The benchmarks' CPU count of a process tree (benchmarks.timing.ProcessTreeCPU): it
sees a child that getrusage does not (one never waited for), by kind, and this process
with include_self, and counts nothing from before the block."""

from __future__ import annotations

import subprocess
import sys
import time

from benchmarks.timing import ProcessTreeCPU

SPIN = (
    "import time  # spinner\nt0 = time.process_time()\nwhile time.process_time() - t0 < {s}: pass\n"
)


def _spinner(cmd: str, comm: str) -> str:
    return "spinner" if "# spinner" in cmd else "other"


def test_a_child_never_waited_for_is_counted_by_kind():
    spin = SPIN.format(s=0.8) + "print('spun', flush=True)\ntime.sleep(3)\n"
    with ProcessTreeCPU(period=0.1, kind=_spinner) as c:
        child = subprocess.Popen([sys.executable, "-c", spin], stdout=subprocess.PIPE, text=True)
        assert child.stdout.readline() == "spun\n"  # its CPU is spent, however loaded we are
        time.sleep(0.5)  # a few samples while it is alive and not waited for
    child.kill()
    child.wait()
    # (in a test worker, other children of this process, such as a grading fork server
    # left by an earlier test, are counted too: under another kind)
    spun = c.by_kind()["spinner"]
    assert 0.6 < spun < 1.6 and c.seconds >= spun, c.by_kind()


def test_this_process_counts_only_with_include_self_and_only_from_the_block():
    t = time.process_time()
    while time.process_time() - t < 0.5:  # CPU before the block: not counted
        pass
    with ProcessTreeCPU(period=0.1) as without, ProcessTreeCPU(period=0.1, include_self=True) as w:
        t = time.process_time()
        while time.process_time() - t < 0.6:
            pass
    # this process's 0.6 s not counted; a clock tick (0.01 s) of another child of an xdist
    # worker, sampled in the block, once made it 0.01 in make test
    assert without.seconds < 0.1
    assert 0.4 < w.seconds < 1.0, w.seconds
