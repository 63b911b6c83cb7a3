"""The stall watch (course_lib.kernelwatch) on its own: its three kinds on a fake clock
and fake CPU readings, and its readings of real processes (the CPU time of a process
tree, and what a blocked process is doing). The watch in the two clients that use it,
with real kernels: tests/tooling/test_nbtools.py (the tools) and
tests/tooling/test_grading_outputs.py (grading, in the sandbox)."""

from __future__ import annotations

import asyncio
import concurrent.futures
import subprocess
import sys
import time

import pytest

from course_lib import kernelwatch
from course_lib.kernelwatch import Watch


def _run(coro):
    """``asyncio.run`` in a thread of its own: an earlier test in the same pytest worker
    (nbclient's ``run_sync``, nest_asyncio) can leave this thread's event loop running,
    where ``asyncio.run`` refuses ("cannot be called from a running event loop")."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


BUSY = {"msg_type": "status", "content": {"execution_state": "busy"}}
IDLE = {"msg_type": "status", "content": {"execution_state": "idle"}}
STREAM = {"msg_type": "stream", "content": {"name": "stdout", "text": "x"}}


class Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def watch(clock, cpu=lambda pid: 5.0, pid=123, stall=30.0, busy=60.0) -> Watch:
    return Watch(lambda: pid, stall=stall, busy=busy, clock=clock, cpu=cpu)


def run_for(w: Watch, clock: Clock, seconds: float) -> list[str]:
    """Check once a second, as the clients do, for ``seconds``: the reasons given."""
    said = []
    for _ in range(int(seconds)):
        clock.now += 1.0
        why = w.check()
        if why is not None:
            said.append(why)
    return said


def test_a_request_never_heard_of_is_a_stall_after_the_limit():
    clock = Clock()
    w = watch(clock)
    assert run_for(w, clock, 30) == []
    assert run_for(w, clock, 1) == ["the kernel sent nothing for 30 s (the request was not read)"]
    assert w.kind == kernelwatch.UNREAD
    w.begin()  # the next request: its own silence
    assert w.kind is None
    assert run_for(w, clock, 30) == []


def test_an_idle_kernel_whose_reply_does_not_come_is_a_stall():
    clock = Clock()
    w = watch(clock, cpu=lambda pid: clock.now)  # busy and computing: CPU time grows
    w.saw(BUSY)
    assert run_for(w, clock, 100) == []
    w.saw(IDLE)
    assert run_for(w, clock, 30) == []
    assert run_for(w, clock, 1) == ["the kernel was done but its reply did not come in 30 s"]
    assert w.kind == kernelwatch.NO_REPLY  # (grading does not interrupt such a kernel)


def test_a_busy_kernel_is_a_stall_only_when_it_computes_nothing():
    clock = Clock()
    w = watch(clock, cpu=lambda pid: 5.0)  # blocked from the start
    w.saw(BUSY)
    assert run_for(w, clock, 59) == []  # busy, but not yet for BUSY_SECONDS
    said = run_for(w, clock, 1)
    assert said and said[0].startswith("the kernel was busy for 60 s and computed nothing")
    assert "in the last 30 s (0.00 s of CPU)" in said[0] and w.kind == kernelwatch.BLOCKED


def test_a_kernel_that_stops_computing_is_a_stall_a_window_later():
    clock = Clock()
    stop_at = clock.now + 100  # computes for 100 s, then blocks
    w = watch(clock, cpu=lambda pid: min(clock.now, stop_at))
    w.saw(BUSY)
    w.saw(STREAM)  # output while busy changes nothing
    assert run_for(w, clock, 129) == []
    said = run_for(w, clock, 1)  # 30 s after the last CPU was taken
    assert len(said) == 1 and "busy for 130 s" in said[0], said


def test_a_trickle_of_cpu_below_the_share_is_no_work():
    clock = Clock()
    # 0.01 s of CPU every 10 s (a blocked kernel's heartbeat thread): under the floor
    w = watch(clock, cpu=lambda pid: round(clock.now / 10) * 0.01)
    w.saw(BUSY)
    assert run_for(w, clock, 61)
    # a kernel that gets 1 % of a core (the machine loaded, the kernel niced) computes
    clock = Clock()
    w = watch(clock, cpu=lambda pid: clock.now * 0.01)
    w.saw(BUSY)
    assert run_for(w, clock, 600) == []


def test_without_a_kernel_process_kind_three_is_not_watched():
    clock = Clock()
    w = watch(clock, pid=None)
    w.saw(BUSY)
    assert run_for(w, clock, 600) == []


def test_the_cpu_is_read_only_near_the_busy_limit():
    clock, reads = Clock(), []
    w = watch(clock, cpu=lambda pid: reads.append(clock.now) or float(len(reads)))
    w.saw(BUSY)
    run_for(w, clock, 29)
    assert reads == []  # a short cell costs no reading of /proc
    run_for(w, clock, 40)
    assert len(reads) == 40


def test_the_limits_come_from_the_environment(monkeypatch):
    monkeypatch.delenv("NOTEBOOK_STALL_SECONDS", raising=False)
    monkeypatch.delenv("NOTEBOOK_STALL_BUSY_SECONDS", raising=False)
    assert kernelwatch.stall_seconds() == kernelwatch.STALL_SECONDS == 30
    assert kernelwatch.busy_seconds() == kernelwatch.BUSY_SECONDS == 60
    monkeypatch.setenv("NOTEBOOK_STALL_SECONDS", "2.5")
    monkeypatch.setenv("NOTEBOOK_STALL_BUSY_SECONDS", "7")
    w = Watch(lambda: None)
    assert (w.stall, w.busy) == (2.5, 7.0)
    for bad in ("soon", "0", "-3"):
        monkeypatch.setenv("NOTEBOOK_STALL_BUSY_SECONDS", bad)
        with pytest.raises(ValueError, match="NOTEBOOK_STALL_BUSY_SECONDS"):
            kernelwatch.busy_seconds()
    with pytest.raises(ValueError, match="stall and busy"):
        Watch(lambda: None, stall=0, busy=1)


def test_stalled_waits_for_the_task_or_the_watch():
    async def main():
        done = asyncio.ensure_future(asyncio.sleep(0.01))
        assert await kernelwatch.stalled(done, Watch(lambda: None, 5, 5), every=0.01) is None
        never = asyncio.ensure_future(asyncio.sleep(3600))
        w = Watch(lambda: None, stall=0.05, busy=5)  # never hears of the request
        why = await kernelwatch.stalled(never, w, every=0.01)
        assert "the request was not read" in why and not never.done()
        never.cancel()

    _run(main())


class FakeSocket:
    def __init__(self, events: int):
        self.events, self.reads = events, 0

    def get(self, option):
        import zmq

        assert option == zmq.EVENTS
        self.reads += 1
        return self.events


class FakeClient:
    def __init__(self, shell: int, iopub: int):
        self.shell_channel = type("C", (), {"socket": FakeSocket(shell)})()
        self.iopub_channel = type("C", (), {"socket": FakeSocket(iopub)})()


def test_each_check_wakes_the_sockets_and_counts_a_waiting_reply():
    import zmq

    async def main(kc):
        never = asyncio.ensure_future(asyncio.sleep(3600))
        w = Watch(lambda: None, stall=0.05, busy=5)
        await kernelwatch.stalled(never, w, every=0.01, kc=kc)
        never.cancel()
        return w

    kc = FakeClient(shell=zmq.POLLIN | zmq.POLLOUT, iopub=0)
    w = _run(main(kc))
    reads = kc.shell_channel.socket.reads
    assert reads >= 1 and kc.iopub_channel.socket.reads == reads and w.woken == reads
    kc = FakeClient(shell=zmq.POLLOUT, iopub=zmq.POLLIN)  # only IOPub: no reply waits
    assert _run(main(kc)).woken == 0 and kc.shell_channel.socket.reads >= 1
    assert kernelwatch.wake(object()) is False  # a client without sockets: nothing


def test_an_idle_that_the_kernel_does_not_confirm_is_forgotten():
    """The student's code can send the kernel's idle (issue 20, round 5): when the shell
    then does not answer (:func:`kernelwatch.confirm`), the watch forgets it, ignores the
    next ones, and the CPU read meanwhile shows at once that it computes nothing."""
    clock = Clock()
    w = watch(clock, cpu=lambda pid: 5.0)
    w.saw(BUSY)
    assert run_for(w, clock, 40) == []
    w.saw(IDLE)  # its word
    said = run_for(w, clock, 31)
    assert said == ["the kernel was done but its reply did not come in 30 s"], said
    w.refute_idle()
    w.saw(IDLE)  # said again: ignored
    said = run_for(w, clock, 1)
    assert said and said[0].startswith("the kernel was busy for 72 s and computed nothing")
    assert w.kind == kernelwatch.BLOCKED
    w.begin()  # the next request is heard again
    w.saw(BUSY)
    w.saw(IDLE)
    assert w.idle_at is not None and not w.refuted


def test_the_guard_is_asked_first():
    clock, found = Clock(), []
    w = Watch(lambda: 1, stall=30, busy=60, clock=clock, cpu=lambda pid: clock.now,
              guard=lambda: found[0] if found else None)  # fmt: skip
    w.saw(BUSY)
    assert run_for(w, clock, 5) == []
    found.append("it wrote where it must not")
    assert run_for(w, clock, 1) == ["it wrote where it must not"]
    assert w.kind == kernelwatch.GUARDED


class ShellRecord:
    """A client whose shell channel records the parents of the replies it received."""

    def __init__(self, replied=()):
        self.shell_channel = type("C", (), {"replied": list(replied)})()

    def kernel_info(self):
        return "asked-1"


def test_confirm_says_whether_the_kernel_answered():
    async def main(kc, finish: bool):
        task = asyncio.ensure_future(asyncio.sleep(0 if finish else 3600))
        got = await kernelwatch.confirm(kc, task, seconds=0.05, every=0.01)
        task.cancel()
        return got

    assert _run(main(ShellRecord(), False)) == (None, False)  # busy: no answer
    assert _run(main(ShellRecord(["asked-1"]), False)) == (None, True)  # answered: done
    came, answered = _run(main(ShellRecord(), True))  # the cell's reply itself came
    assert came.startswith("it came after a kernel_info request") and answered is True
    assert kernelwatch.answered(object(), "asked-1") is None  # a client without a record


# --- readings of real processes ---------------------------------------------------------
SPIN_CHILD = """
import subprocess, sys, time
subprocess.Popen([sys.executable, "-c",
    "import time\\nt = time.process_time()\\nwhile time.process_time() - t < 0.5: pass\\n"
    "print('spun', flush=True)\\ntime.sleep(600)"])
time.sleep(600)
"""


def _wait_for(predicate, what: str, limit: float = 120.0):
    """Poll until ``predicate()`` (a wait, not a timed assertion: the limit only ends
    a test that would otherwise hang)."""
    deadline = time.monotonic() + limit
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"never: {what}")
        time.sleep(0.1)


def test_the_cpu_time_of_a_process_tree_counts_its_children():
    parent = subprocess.Popen([sys.executable, "-c", SPIN_CHILD])
    try:
        _wait_for(lambda: len(kernelwatch.process_tree(parent.pid)) == 2, "the child started")
        tree = kernelwatch.process_tree(parent.pid)
        assert tree[0] == parent.pid
        _wait_for(lambda: kernelwatch.cpu_seconds(tree[1:]) >= 0.5, "the child spun 0.5 s")
        whole, own = kernelwatch.cpu_seconds(tree), kernelwatch.cpu_seconds(tree[:1])
        assert whole - own >= 0.5 - 0.02  # the spin is the child's, and counted
    finally:
        for pid in reversed(kernelwatch.process_tree(parent.pid)):
            subprocess.run(["kill", str(pid)], check=False)
        parent.wait()
    assert kernelwatch.process_tree(parent.pid) == [] and kernelwatch.cpu_seconds([parent.pid]) == 0


def test_a_diagnosis_says_where_each_thread_waits(monkeypatch):
    sleeper = subprocess.Popen([sys.executable, "-c", "import time\ntime.sleep(600)"])
    try:
        _wait_for(lambda: "nanosleep" in _wchan(sleeper.pid), "the sleep began")
        if kernelwatch.py_spy():
            seen = kernelwatch.diagnose(sleeper.pid)
            assert f"py-spy dump --pid {sleeper.pid}" in seen and "<module> (<string>:2)" in seen
        monkeypatch.setattr(kernelwatch, "py_spy", lambda: None)  # /proc only
        # (py-spy stops the process to read it: its sleep resumes a moment later)
        _wait_for(lambda: "nanosleep" in _wchan(sleeper.pid), "the sleep resumed")
        seen = kernelwatch.diagnose(sleeper.pid)
        assert f"process {sleeper.pid} (" in seen and "time.sleep(600)" in seen
        assert f"thread {sleeper.pid} 'python" in seen and "waiting in hrtimer_nanosleep" in seen
    finally:
        sleeper.kill()
        sleeper.wait()
    assert "is gone" in kernelwatch.diagnose(sleeper.pid)
    assert kernelwatch.diagnose(None) == "(no kernel process to look at)"


def _wchan(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/wchan") as fh:
            return fh.read()
    except OSError:
        return ""


def test_py_spy_is_only_what_the_grader_names_or_installs(tmp_path, monkeypatch):
    """The grader runs py-spy outside the sandbox: a file planted in a shared folder
    (a fixed fallback in a world-writable folder once was one) must never be what it runs."""
    planted = tmp_path / "py-spy"
    planted.write_text("#!/bin/sh\nexit 0\n")
    planted.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.setattr(kernelwatch.sys, "executable", str(tmp_path / "venv" / "python"))
    monkeypatch.delenv(kernelwatch.PY_SPY_VARIABLE, raising=False)
    assert kernelwatch.py_spy() is None  # nothing named, nothing installed
    monkeypatch.setenv(kernelwatch.PY_SPY_VARIABLE, str(planted))
    assert kernelwatch.py_spy() == str(planted)
    planted.chmod(0o644)
    assert kernelwatch.py_spy() is None  # named but not executable
