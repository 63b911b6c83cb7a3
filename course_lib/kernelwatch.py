"""A stalled kernel, caught while a cell runs: one watch for every notebook client.

Both clients that execute notebooks use it: the tools' (``tools.nbtools.execute``:
``make regen``, the handouts, the tests) and grading's
(:class:`course_lib.grader.outputs.CappedExecute`, nbgrader's ``Execute``). Both are
nbclient clients; each shows the watch every message of the cell's request
(:meth:`Watch.saw`) and asks it about once a second whether the kernel has stalled
(:meth:`Watch.check`). A kernel that stalls never says so, and without the watch the
client waits out the cell's time limit (300 s in the tools, 120 s at grading). Three
kinds, each found from what a working kernel does:

1. **The request was not read**: no message at all for it within
   :func:`stall_seconds` (a kernel that reads a request says ``busy`` for it at once,
   before it runs the cell).
2. **The reply did not come**: the kernel said ``idle`` for the request (it is done) and
   its ``execute_reply`` did not come within :func:`stall_seconds` (the two are sent
   together). The kernel's word is not taken for its state: the code it runs can send
   that ``idle`` itself (it has the session's key). So the client then asks the kernel
   for its ``kernel_info`` (:func:`confirm`), which its shell answers only once the
   cell's code has ended: a kernel that answers is done (its reply was lost); one that
   does not is still running the cell, and the watch forgets every ``idle`` it says for
   this request (:meth:`Watch.refute_idle`): kind 3 and the cell's time limit apply.
3. **Busy and doing nothing**: the kernel said ``busy``, not ``idle``, for longer than
   :func:`busy_seconds`, and the CPU time of its processes (all threads, and every
   process below it: in the grading sandbox the kernel runs under ``bwrap``, in a pid
   namespace of its own, and is found as a descendant of the process the client
   started) has not grown in the last :func:`stall_seconds` (less than
   :data:`IDLE_CPU_SHARE` of a core; a blocked kernel's threads take about 0.01 s in 20 s
   here). A cell that computes, for minutes, is never a stall; a cell that waits for
   longer than that without computing (a lock that is never released, a
   ``threading.Event().wait()``, a ``time.sleep(600)``) is one.

What the client does then is its own: the tools run the notebook again in a fresh
kernel; grading ends the cell as a timed-out one (the kernel interrupted, the cell's
error says why; see :mod:`course_lib.grader.outputs`). :meth:`Watch.diagnose` says what
the kernel was doing: a ``py-spy dump`` of each Python process of the kernel when py-spy
is found (:func:`py_spy`), else each thread's state and kernel wait channel from
``/proc``.
"""

from __future__ import annotations

import asyncio
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "BLOCKED",
    "BUSY_SECONDS",
    "GUARDED",
    "NO_REPLY",
    "UNREAD",
    "IDLE_CPU_SHARE",
    "STALL_SECONDS",
    "Watch",
    "answered",
    "busy_seconds",
    "confirm",
    "cpu_seconds",
    "diagnose",
    "kernel_pid",
    "nudged",
    "process_tree",
    "py_spy",
    "stall_seconds",
    "stalled",
    "wake",
]

#: silence (kinds 1 and 2) or no CPU (kind 3) for this long is a stall (s);
#: ``NOTEBOOK_STALL_SECONDS`` overrides it
STALL_SECONDS = 30.0
#: a kernel busy for longer than this (s), its CPU time unchanged for the last
#: :data:`STALL_SECONDS`, has stalled (kind 3); ``NOTEBOOK_STALL_BUSY_SECONDS``
BUSY_SECONDS = 60.0
#: the CPU time (share of one core) below which a busy kernel computes nothing
IDLE_CPU_SHARE = 0.002
#: but never less than two clock ticks (a reading moves in steps of one tick)
_MIN_CPU_GROWTH = 0.02
#: the environment variable that names a py-spy executable off the ``PATH`` (set by the
#: one who runs the grader: never a folder that other users can write)
PY_SPY_VARIABLE = "COURSE_PY_SPY"
_DIAGNOSE_TIMEOUT = 20.0
#: the three kinds (:attr:`Watch.kind`): the request not read; the kernel done (idle)
#: and its reply lost (nothing runs: an interrupt would hit the next cell); busy and
#: blocked
UNREAD, NO_REPLY, BLOCKED = "unread", "no reply", "blocked"
#: not a stall: the watch's guard found that the kernel must be stopped
GUARDED = "guarded"
_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _seconds(name: str, default: float) -> float:
    """A positive number of seconds from the environment variable ``name``."""
    raw = os.environ.get(name)
    if raw is None:
        return default
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{name} must be a number of seconds, not {raw!r}") from None
    if not value > 0:
        raise ValueError(f"{name} must be more than 0 s, not {raw!r}")
    return value


def stall_seconds() -> float:
    """Silence, or a busy kernel's CPU time unchanged, for this long is a stall (s).

    Returns
    -------
    float
        ``NOTEBOOK_STALL_SECONDS`` if set, else :data:`STALL_SECONDS`.

    Raises
    ------
    ValueError
        If the variable is not a positive number.
    """
    return _seconds("NOTEBOOK_STALL_SECONDS", STALL_SECONDS)


def busy_seconds() -> float:
    """How long a kernel may be busy before a lack of CPU makes it stalled (s).

    Returns
    -------
    float
        ``NOTEBOOK_STALL_BUSY_SECONDS`` if set, else :data:`BUSY_SECONDS`.

    Raises
    ------
    ValueError
        If the variable is not a positive number.
    """
    return _seconds("NOTEBOOK_STALL_BUSY_SECONDS", BUSY_SECONDS)


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (those of each of its threads)."""
    out: list[int] = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for tid in tasks:
        try:
            out += [int(c) for c in Path(f"/proc/{pid}/task/{tid}/children").read_text().split()]
        except (OSError, ValueError):
            continue
    return out


def process_tree(pid: int) -> list[int]:
    """``pid`` and every process below it, parents first.

    Parameters
    ----------
    pid : int
        The process the client started (the kernel, or the sandbox launcher that
        became ``bwrap``).

    Returns
    -------
    list of int
        Host pids; empty if ``pid`` is gone.
    """
    if not Path(f"/proc/{pid}").exists():
        return []
    tree, todo = [], [pid]
    while todo:
        p = todo.pop(0)
        if p in tree:
            continue
        tree.append(p)
        todo += _children(p)
    return tree


def _stat(pid: int, tid: int | None = None) -> list[str] | None:
    """The fields of ``/proc/<pid>[/task/<tid>]/stat`` after the command name (which
    may hold spaces), or None if the process is gone."""
    path = f"/proc/{pid}/stat" if tid is None else f"/proc/{pid}/task/{tid}/stat"
    try:
        text = Path(path).read_text()
    except OSError:
        return None
    return text.rsplit(")", 1)[1].split()


def cpu_seconds(pids: list[int]) -> float:
    """The CPU time (user and system, all threads, and the children each has reaped) of
    the processes ``pids``.

    Parameters
    ----------
    pids : list of int
        Processes, e.g. :func:`process_tree`.

    Returns
    -------
    float
        Seconds; a process that is gone counts 0.
    """
    total = 0
    for pid in pids:
        fields = _stat(pid)
        if fields is not None:  # utime stime cutime cstime: fields 14 to 17 of stat(5)
            total += sum(int(x) for x in fields[11:15])
    return total / _TICK


def py_spy() -> str | None:
    """The py-spy executable: the one ``$COURSE_PY_SPY`` names, else beside this Python
    (``pip install py-spy``) or on the ``PATH``; None if there is none. No fixed fallback
    in a shared folder: the grader runs it outside the sandbox, so a file that another
    user could plant there would run as the instructor."""
    named = os.environ.get(PY_SPY_VARIABLE)
    if named:
        return named if os.path.isfile(named) and os.access(named, os.X_OK) else None
    here = os.path.dirname(sys.executable)
    return shutil.which("py-spy", path=os.pathsep.join([here, os.environ.get("PATH", "")]))


def _threads(pid: int) -> list[str]:
    """One line per thread of ``pid``: its id, name, state and kernel wait channel."""
    lines = []
    try:
        tids = sorted(os.listdir(f"/proc/{pid}/task"), key=int)
    except OSError:
        return [f"  process {pid} is gone"]
    for tid in tids:
        try:
            name = Path(f"/proc/{pid}/task/{tid}/comm").read_text().strip()
            wchan = Path(f"/proc/{pid}/task/{tid}/wchan").read_text().strip()
            wchan = "-" if wchan in ("", "0") else wchan  # (running: it waits for nothing)
        except OSError:
            continue
        fields = _stat(pid, int(tid))
        state = fields[0] if fields else "?"
        lines.append(f"  thread {tid} {name!r}: state {state}, waiting in {wchan}")
    return lines


def _is_python(pid: int) -> bool:
    try:
        return os.path.basename(os.readlink(f"/proc/{pid}/exe")).startswith("python")
    except OSError:
        return False


def diagnose(pid: int | None) -> str:
    """What the kernel below ``pid`` is doing: a ``py-spy dump`` of each of its Python
    processes when py-spy is found, else (or when py-spy fails) each thread's state and
    wait channel.

    Parameters
    ----------
    pid : int or None
        The process the client started (see :func:`process_tree`).

    Returns
    -------
    str
        Several lines of text, for a log or an exception's message.
    """
    if pid is None:
        return "(no kernel process to look at)"
    tree = process_tree(pid)
    if not tree:
        return f"(the kernel's process {pid} is gone)"
    spy = py_spy()
    parts = []
    for p in tree:
        dump = _dump(spy, p) if spy and _is_python(p) else None
        if dump:
            parts.append(f"py-spy dump --pid {p}:\n{dump.rstrip()}")
        else:
            try:
                cmd = Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                cmd = "?"
            parts.append("\n".join([f"process {p} ({cmd.strip()[:120]}):", *_threads(p)]))
    return "\n".join(parts)


def _dump(spy: str, pid: int) -> str | None:
    try:
        run = subprocess.run(
            [spy, "dump", "--pid", str(pid)],
            capture_output=True, text=True, timeout=_DIAGNOSE_TIMEOUT, check=False,
        )  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return None
    return run.stdout if run.returncode == 0 and run.stdout.strip() else None


class Watch:
    """The watch over one kernel, one request at a time (see the module).

    Parameters
    ----------
    pid : callable
        Returns the host pid of the process the client started, or None when unknown
        (then kind 3 is not watched).
    stall, busy : float, optional
        Seconds; default :func:`stall_seconds` and :func:`busy_seconds`, read when the
        watch is made.
    clock : callable, optional
        Monotonic seconds (a test's own clock).
    cpu : callable, optional
        The CPU seconds of the process below a pid (default: :func:`cpu_seconds` of
        its :func:`process_tree`).
    guard : callable, optional
        Asked first at each check: why the kernel must be stopped (one sentence), or
        None; a reason is kind :data:`GUARDED` (grading's folder of the kernel's
        sockets, :class:`course_lib.grader.outputs.CappedExecute`).
    """

    def __init__(
        self,
        pid: Callable[[], int | None],
        stall: float | None = None,
        busy: float | None = None,
        clock: Callable[[], float] = time.monotonic,
        cpu: Callable[[int], float] | None = None,
        guard: Callable[[], str | None] | None = None,
    ) -> None:
        self.pid = pid
        self.stall = stall_seconds() if stall is None else stall
        self.busy = busy_seconds() if busy is None else busy
        if not (self.stall > 0 and self.busy > 0):
            raise ValueError(f"stall and busy must be more than 0 s, not {stall}, {busy}")
        self.clock = clock
        self.cpu = cpu or (lambda p: cpu_seconds(process_tree(p)))
        self.guard = guard
        self.begin()

    def begin(self) -> None:
        """A new request was sent: forget the last one's messages and CPU readings."""
        self.kind: str | None = None  # the kind of stall found: UNREAD, NO_REPLY, BLOCKED
        self.woken = 0  # checks that found the reply waiting unseen (:func:`wake`)
        self.start = self.clock()
        self.heard_at: float | None = None  # the first message for the request
        self.idle_at: float | None = None  # the kernel said it is done with it
        self.refuted = False  # it said so, and its shell did not answer (:meth:`refute_idle`)
        self.samples: list[tuple[float, float]] = []  # (time, CPU s) while busy

    def saw(self, msg: dict[str, Any]) -> None:
        """A message of the request (IOPub or shell) reached the client."""
        now = self.clock()
        self.heard_at = self.heard_at if self.heard_at is not None else now
        content = msg.get("content") or {}
        if msg.get("msg_type") == "status" and content.get("execution_state") == "idle":
            self.idle_at = None if self.refuted else now

    def refute_idle(self) -> None:
        """The kernel said ``idle`` for the request, and its shell did not answer a
        ``kernel_info`` request (:func:`confirm`): it is still running the cell. Its
        ``idle`` is forgotten, and every later one for this request is ignored: the cell
        is watched as a busy one (kind 3: the CPU readings were taken meanwhile)."""
        self.refuted = True
        self.idle_at = None

    def check(self) -> str | None:
        """Why the kernel has stalled on the request (one sentence), or None; which kind
        it was is then :attr:`kind`."""
        why = self.guard() if self.guard is not None else None
        if why is not None:
            self.kind = GUARDED
            return why
        why, self.kind = self._check(self.clock())
        return why

    def _check(self, now: float) -> tuple[str | None, str | None]:
        if self.heard_at is None:
            if now - self.start > self.stall:
                why = f"the kernel sent nothing for {self.stall:g} s (the request was not read)"
                return why, UNREAD
            return None, None
        # the CPU is read even after an idle (the kernel's word): if its shell then does
        # not answer, the readings show at once whether it computes (:meth:`refute_idle`)
        blocked = self._idle_while_busy(now)
        if self.idle_at is not None:
            if now - self.idle_at > self.stall:
                why = f"the kernel was done but its reply did not come in {self.stall:g} s"
                return why, NO_REPLY
            return None, None
        return blocked, (BLOCKED if blocked else None)

    def _idle_while_busy(self, now: float) -> str | None:
        busy_for = now - self.heard_at  # type: ignore[operator]
        pid = self.pid() if busy_for >= self.busy - self.stall else None
        if pid is None:  # (too early to look, or no process known)
            return None
        self.samples.append((now, self.cpu(pid)))
        old = [s for s in self.samples if s[0] <= now - self.stall]
        if busy_for < self.busy or not old:
            return None
        self.samples = self.samples[len(old) - 1 :]  # the newest old one is enough
        then, cpu_then = old[-1]
        grown = self.samples[-1][1] - cpu_then
        if grown >= max(_MIN_CPU_GROWTH, IDLE_CPU_SHARE * (now - then)):
            return None
        return (
            f"the kernel was busy for {busy_for:.0f} s and computed nothing in the last "
            f"{now - then:.0f} s ({grown:.2f} s of CPU): it is blocked, not computing"
        )

    def diagnose(self) -> str:
        """What the kernel is doing now (:func:`diagnose`)."""
        return diagnose(self.pid())


def kernel_pid(km: Any) -> int | None:
    """The host pid of the process that a jupyter_client ``KernelManager`` started (its
    provisioner's), or None (no kernel, or a provisioner without a local process)."""
    pid = getattr(getattr(km, "provisioner", None), "pid", None)
    return pid if isinstance(pid, int) else None


async def stalled(task: Any, watch: Watch, every: float = 1.0, kc: Any = None) -> str | None:
    """Wait for ``task`` (an asyncio task: the cell's run, or its wait for the reply),
    asking ``watch`` every ``every`` seconds; the reason it gives, as soon as it gives
    one (the task is left running: the caller decides), or None once the task is done.
    With the kernel's client ``kc``, each check also wakes its sockets (:func:`wake`).

    Parameters
    ----------
    task : asyncio.Future
        What the client waits for.
    watch : Watch
        The kernel's watch, :meth:`Watch.begin` already called for the request.
    every : float
        Seconds between two checks.
    kc : jupyter_client.AsyncKernelClient, optional
        The client whose shell and IOPub sockets are woken at each check.

    Returns
    -------
    str or None
    """
    while not (await asyncio.wait({task}, timeout=every))[0]:
        if kc is not None and wake(kc):
            watch.woken += 1
        why = watch.check()
        if why is not None:
            return why
    return None


def wake(kc: Any) -> bool:
    """Read ``ZMQ_EVENTS`` of the client's shell and IOPub sockets, which makes pyzmq
    hand a message that waits there to the poll that waits for it. The poll of
    ``zmq.asyncio`` waits for the socket's edge-triggered file descriptor, and here it
    missed the edge of a reply that had come (a stall of kind :data:`NO_REPLY`: the reply
    found in the client's own socket, the kernel idle): without this the client waited
    out the cell's time limit.

    Parameters
    ----------
    kc : jupyter_client.AsyncKernelClient
        The client.

    Returns
    -------
    bool
        Whether a message was waiting on the shell socket: one more second than it
        should have, since the loop that calls this ran meanwhile.
    """
    waiting = False
    for name in ("shell_channel", "iopub_channel"):
        readable = _readable(kc, name)
        waiting = waiting or (name == "shell_channel" and bool(readable))
    return waiting


async def confirm(
    kc: Any, task: Any, seconds: float, every: float = 1.0
) -> tuple[str | None, bool | None]:
    """After a stall of kind :data:`NO_REPLY` (the kernel said idle, no reply came): ask
    the kernel for its ``kernel_info`` on the shell channel and wait up to ``seconds``
    for ``task`` (the cell's wait for its reply), waking the client's sockets every
    ``every`` seconds (:func:`wake`).

    The kernel's shell answers that request only once the cell's code has ended, so the
    answer is the kernel's real state, where its ``idle`` was only its word (the code
    it runs can send one: it has the session's key).

    Parameters
    ----------
    kc : jupyter_client.AsyncKernelClient
        The client of the stalled kernel.
    task : asyncio.Future
        What the client waits for.
    seconds : float
        How long to wait after the request.
    every : float
        Seconds between two wakes of the sockets.

    Returns
    -------
    came : str or None
        How the cell's reply came (see :func:`nudged`), or None if it did not.
    answered : bool or None
        Whether the kernel answered the ``kernel_info`` request (:func:`answered`): True
        (it is done, its reply was lost), False (it is still running the cell), None
        (the client keeps no record of its replies, or could not send).
    """
    waiting = _readable(kc)
    try:
        asked = kc.kernel_info()
    except Exception:  # noqa: BLE001 (a client that cannot send: no nudge)
        return None, None
    loop = asyncio.get_running_loop()
    deadline = loop.time() + seconds
    while not task.done() and (left := deadline - loop.time()) > 0:
        await asyncio.wait({task}, timeout=min(every, left))
        wake(kc)
    if not task.done():
        return None, answered(kc, asked)
    where = {
        True: "it was waiting in the client's shell socket, unseen by its poll",
        False: "it was not in the client's shell socket before: the kernel held it",
        None: "the client's shell socket could not be read",
    }[waiting]
    return f"it came after a kernel_info request ({where}; no rerun)", True


def answered(kc: Any, msg_id: Any) -> bool | None:
    """Whether the client's shell channel has received a reply to the request
    ``msg_id``: its channel's ``replied`` (the parents of the replies it received, which
    :class:`course_lib.grader.outputs.CappedExecute`'s channels keep), or None when it
    keeps none.

    >>> class Channel: replied = ["a", "b"]
    >>> class Client: shell_channel = Channel()
    >>> answered(Client(), "b"), answered(Client(), "c"), answered(object(), "b")
    (True, False, None)
    """
    replied = getattr(getattr(kc, "shell_channel", None), "replied", None)
    if replied is None or not isinstance(msg_id, str):
        return None
    return msg_id in replied


async def nudged(kc: Any, task: Any, seconds: float) -> str | None:
    """After a stall of kind :data:`NO_REPLY`: send the kernel a ``kernel_info``
    request on the shell channel and wait up to ``seconds`` for ``task`` (the cell's
    wait for its reply). If the reply came (it was held until a new message went through
    the shell sockets), the cell goes on as if it had come in time.

    Parameters
    ----------
    kc : jupyter_client.AsyncKernelClient
        The client of the stalled kernel.
    task : asyncio.Future
        What the client waits for.
    seconds : float
        How long to wait after the request.

    Returns
    -------
    str or None
        None if the reply did not come; else how it came, and whether it was already
        waiting in the client's own socket before the request (then the client's poll
        missed it; else the kernel had not sent it).
    """
    return (await confirm(kc, task, seconds))[0]


def _readable(kc: Any, channel: str = "shell_channel") -> bool | None:
    """Whether a socket of the client holds a message (its ``ZMQ_EVENTS`` has POLLIN);
    None if it cannot be read."""
    try:
        import zmq

        return bool(getattr(kc, channel).socket.get(zmq.EVENTS) & zmq.POLLIN)
    except Exception:  # noqa: BLE001 (no socket, or a closed one)
        return None
