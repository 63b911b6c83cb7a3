"""The grading kernel in a bubblewrap sandbox.

nbgrader starts the kernel of the kernelspec ``course-sandbox`` (written by
``make release`` into ``COURSE_DIR/.jupyter/kernels``), whose argv is this module::

    python -m course_lib.grader.sandbox -f {connection_file}

(``python``: jupyter_client runs it with the interpreter that runs nbgrader, so the
kernelspec names no path of any machine.)

It execs ``bwrap`` with, inside the sandbox:

* read-only: the system (``/usr``), the Python installation and the virtual
  environment, the ``course_lib`` package and its given data files (not the plain key
  ``data/answers.toml``), the kernel's connection file;
* read-write: only the kernel's working folder (the submission being graded, under
  ``autograded/<student>/<assignment>/``) and a private ``/tmp``;
* no network (``--unshare-net``: the kernel talks to nbgrader over Unix sockets,
  ``KernelManager.transport = "ipc"``), no other process, no capability
  (``--cap-drop ALL``), a clean environment, and it dies with its parent;
* at most :func:`memory_mb` MB of address space (``RLIMIT_AS``, set by the launcher
  before it execs bwrap, and inherited by the kernel): a cell that builds hundreds of
  MB fails with ``MemoryError`` (a print of one such string fails in the kernel, so the
  message never reaches nbgrader, whose memory it would triple), and the grading goes on.
  glibc's malloc keeps at most two arenas (``MALLOC_ARENA_MAX=2``): with one 64 MB
  arena a thread, an idle kernel with numpy, scipy, control and matplotlib reserves
  about 1 GB of address space, with two about 480 MB.

Nothing else of the file system exists in there: not the instructor's source
notebooks, not the gradebook, not the repository.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

KERNEL_NAME = "course-sandbox"
MPL_CACHE_ENV = "COURSE_MPL_CACHE"
# The data folder whose given files the kernel reads (:func:`course_lib.data.data_dir`
# of the grader, which :func:`course_lib.grader.config.configure` puts here): the
# launcher of every kernel then imports neither course_lib.data nor numpy nor
# matplotlib (0.7 s of CPU per kernel: a quarter of grading a small notebook).
DATA_ENV = "COURSE_SANDBOX_DATA"
# The kernel's private, writable scratch (its HOME and TMPDIR): a tmpfs at a path that
# is no real folder on any machine, so no bound folder can lie below it.
SCRATCH = "/sandbox-scratch"
# The system the kernel sees: /usr read-only, with the usual top-level links into it
# (the availability probe and every kernel use the same).
#: where the student's staged variant is bound in the sandbox
VARIANT_MOUNT = "/run/course-lib-variant"
#: the environment variable that sets the kernel's memory (MB of address space)
MEMORY_ENV = "COURSE_KERNEL_MEMORY_MB"
#: the kernel's address space unless ``COURSE_KERNEL_MEMORY_MB`` says otherwise (MB).
#: Measured (MALLOC_ARENA_MAX=2): the kernel of each real notebook, run whole, peaks at
#: 572 to 665 MB of address space (VmPeak; 08 the most) and 205 to 271 MB resident
#: (VmHWM), so 1280 MB leaves 615 MB of room. One 300 MB string printed once then fails
#: in the kernel (its message takes a few copies), which goes on: nbgrader peaked at
#: 120 MB grading it; at 1536 MB the message went through, and nbgrader peaked at
#: 973 MB (test_grading_outputs.py). In general nbgrader's peak is about this limit.
MEMORY_MB = 1280

SYSTEM = ["--ro-bind", "/usr", "/usr"] + [
    arg for d in ("bin", "sbin", "lib", "lib64") for arg in ("--symlink", f"usr/{d}", f"/{d}")
]


def build_mpl_cache(folder: Path) -> None:
    """matplotlib's font cache for the sandbox (else every kernel rebuilds it, seconds);
    kept when the folder already has one (a release run again)."""
    import subprocess

    from matplotlib.font_manager import FontManager

    if (folder / f"fontlist-v{FontManager.__version__}.json").exists():
        return
    folder.mkdir(parents=True, exist_ok=True)
    code = "import matplotlib.font_manager as f; f._load_fontmanager(try_read_cache=False)"
    env = {**os.environ, "MPLCONFIGDIR": str(folder)}
    subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)


def available() -> str | None:
    """The bwrap executable if it can make a sandbox here, else None."""
    exe = shutil.which("bwrap")
    if exe is None:
        return None
    import subprocess

    probe = [exe, "--unshare-all", *SYSTEM, "/bin/true"]
    try:
        ok = subprocess.run(probe, capture_output=True, timeout=20).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    return exe if ok else None


def _data_dir() -> Path:
    from course_lib.data import data_dir  # numpy, through the argument checks

    return data_dir()


def _ro(path: Path) -> list[str]:
    p = str(path)
    return ["--ro-bind", p, p] if path.exists() else []


def bwrap_argv(connection_file: str, cwd: str, bwrap: str = "bwrap") -> list[str]:
    """The full bwrap command line of one kernel."""
    import course_lib

    conn = Path(connection_file).resolve()
    info = json.loads(conn.read_text())
    argv = [
        bwrap,
        "--unshare-all",
        "--die-with-parent",
        "--new-session",
        "--cap-drop",
        "ALL",
        "--clearenv",
        *SYSTEM,
        "--proc",
        "/proc",
        "--dev",
        "/dev",
        "--tmpfs",
        "/tmp",
        "--tmpfs",
        SCRATCH,
    ]
    cache = os.environ.get(MPL_CACHE_ENV)
    if cache:  # matplotlib's font list, read-only in the writable scratch: every
        # version's list the cache has (build_mpl_cache writes this matplotlib's; the
        # kernel reads the one of its version, fontlist-v<FontManager.__version__>.json)
        for f in sorted(Path(cache).glob("fontlist-v*.json")):
            if f.is_file():
                argv += ["--ro-bind", str(f.resolve()), f"{SCRATCH}/{f.name}"]
    argv += _ro(Path("/etc/fonts")) + _ro(Path("/etc/localtime"))
    for prefix in {Path(sys.base_prefix).resolve(), Path(sys.prefix)}:
        argv += _ro(prefix)
    argv += _ro(Path(course_lib.__file__).resolve().parent)
    data = Path(os.environ.get(DATA_ENV) or _data_dir()).resolve()
    for f in sorted(data.iterdir()):
        if f.is_file() and f.name not in ("answers.toml", "points.toml"):
            argv += _ro(f)
    extra_env = {}
    if os.environ.get("COURSE_LIB_KEY"):  # the student key
        target = Path(os.environ["COURSE_LIB_KEY"]).resolve()
        argv += _ro(target)
        extra_env["COURSE_LIB_KEY"] = str(target)
    if os.environ.get("COURSE_LIB_VARIANT"):  # the student's staged variant (file or folder)
        # at a path of its own in the sandbox: bound where it is staged, it would show the
        # course folder's grading folders to the kernel (as mount points)
        target = Path(os.environ["COURSE_LIB_VARIANT"]).resolve()
        inside = f"{VARIANT_MOUNT}/{target.name}"
        argv += ["--ro-bind", str(target), inside] if target.exists() else []
        extra_env["COURSE_LIB_VARIANT"] = inside
    argv += ["--ro-bind", str(conn), str(conn)]
    if info.get("transport") == "ipc":
        sock_dir = Path(info["ip"]).resolve().parent
        argv += ["--bind", str(sock_dir), str(sock_dir)]
    argv += ["--bind", cwd, cwd, "--chdir", cwd]
    argv += ["--remount-ro", "/"]  # nothing else writable, not even the mount points
    # /tmp too: a course (or a clone of the workbook) under /tmp must not leave the
    # folders above the submission writable; the kernel's scratch is SCRATCH.
    argv += ["--remount-ro", "/tmp"]
    env = {
        "HOME": SCRATCH,
        "MPLCONFIGDIR": SCRATCH,
        "TMPDIR": SCRATCH,
        "PATH": f"{sys.prefix}/bin:/usr/bin:/bin",
        "LANG": "C.UTF-8",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "PYTHONHASHSEED": "0",
        "MPLBACKEND": "Agg",
        "MALLOC_ARENA_MAX": "2",  # see the module docstring (the memory limit)
    }
    env.update(extra_env)
    for k, v in env.items():
        argv += ["--setenv", k, v]
    python = str(Path(sys.prefix) / "bin" / "python")
    argv += [
        python,
        "-m",
        "ipykernel_launcher",
        "-f",
        str(conn),
        "--HistoryManager.hist_file=:memory:",
    ]
    return argv


def kernelspec(repo: Path | None = None, mpl_cache: Path | None = None) -> dict:
    """The sandbox's kernelspec: no path in it (see the module docstring). The
    arguments are unused (the font cache comes from ``COURSE_MPL_CACHE``, which
    :func:`course_lib.grader.config.configure` sets); kept for older callers."""
    return {
        "argv": ["python", "-m", "course_lib.grader.sandbox", "-f", "{connection_file}"],
        "display_name": "Python 3 (grading sandbox)",
        "language": "python",
        # a signal would not reach the kernel through bwrap's new session: ask ipykernel
        "interrupt_mode": "message",
    }


def memory_mb() -> int:
    """The kernel's memory limit in MB: ``COURSE_KERNEL_MEMORY_MB`` or :data:`MEMORY_MB`.

    >>> import os; from unittest import mock
    >>> with mock.patch.dict(os.environ, {MEMORY_ENV: "3000"}):
    ...     memory_mb()
    3000
    >>> with mock.patch.dict(os.environ, {MEMORY_ENV: "2GB"}):
    ...     memory_mb()
    Traceback (most recent call last):
    ...
    ValueError: COURSE_KERNEL_MEMORY_MB='2GB': a whole number of MB from 256 to 1000000
    """
    text = os.environ.get(MEMORY_ENV, "").strip()
    if not text:
        return MEMORY_MB
    if not text.isdigit() or not 256 <= int(text) <= 1_000_000:
        raise ValueError(f"{MEMORY_ENV}={text!r}: a whole number of MB from 256 to 1000000")
    return int(text)


def limit_memory(mb: int) -> None:
    """Limit this process's address space (and its children's: bwrap, the kernel)."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (mb << 20, mb << 20))


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] != "-f":
        print("usage: python -m course_lib.grader.sandbox -f CONNECTION_FILE", file=sys.stderr)
        return 2
    exe = shutil.which("bwrap")
    if exe is None:
        print("bwrap (Debian package bubblewrap) is not installed: no sandbox", file=sys.stderr)
        return 3
    cmd = bwrap_argv(argv[1], os.getcwd(), exe)
    limit_memory(memory_mb())
    os.execv(exe, cmd)
    return 0  # not reached


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
