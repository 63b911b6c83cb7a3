"""The grading kernel in a bubblewrap sandbox.

nbgrader starts the kernel of the kernelspec ``course-sandbox`` (written by
``make release`` into ``COURSE_DIR/.jupyter/kernels``), whose argv is this module::

    python -P -m course_lib.grader.sandbox -f {connection_file}

(``python``: jupyter_client runs it with the interpreter that runs nbgrader, so the
kernelspec names no path of any machine. ``-P``: this launcher runs outside the sandbox,
in the submission's folder, and ``python -m`` would put that folder first on
``sys.path``: a submitted ``course_lib/grader/sandbox.py`` would run instead, as the
instructor, with the course's key and gradebook in reach.)

It execs ``bwrap`` with, inside the sandbox:

* read-only: the system (``/usr``), the Python installation and the virtual
  environment, the ``course_lib`` package and its given data files (not the plain key
  ``data/answers.toml``), the kernel's connection file;
* read-write: the kernel's working folder, its scratch and ``/dev/shm``, each a tmpfs
  of its own that ends with it (the folder holds copies of the files of the
  submission being graded, ``autograded/<student>/<assignment>/``, :func:`given_files`:
  the kernel may change the copies, never the disk's files), and the folder of its
  sockets (watched by the grader, :mod:`course_lib.grader.outputs`);
* no network (``--unshare-net``: the kernel talks to nbgrader over Unix sockets,
  ``KernelManager.transport = "ipc"``), no other process, no capability
  (``--cap-drop ALL``), a clean environment, and it dies with its parent;
* bounded writable space: the folder's tmpfs holds the copies and :data:`FOLDER_MB` MB
  more, the scratch tmpfs at most :data:`SCRATCH_MB` MB and
  ``/dev/shm`` :data:`SHM_MB` MB (an unbounded tmpfs is RAM: half the machine's each,
  which one kernel could fill), the rest of ``/dev`` is read-only, and no file it
  writes may exceed :data:`FILE_MB` MB (``RLIMIT_FSIZE``);
* no new process, only threads (a seccomp filter, :func:`no_fork_filter`, on x86_64
  and aarch64): ``RLIMIT_AS`` bounds each process, so forked children would each have
  as much again (and the grader may be root, to whom ``RLIMIT_NPROC`` does not apply);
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

import contextlib
import json
import os
import shutil
import sys
from pathlib import Path

from .staging import Limits, StageReport, walk
from .state import alive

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

#: the most files the kernel may hold open (RLIMIT_NOFILE; a grading kernel of the
#: fixture holds under a quarter of it, test_grading_hostile_round3.py)
OPEN_FILES = 1024
#: the kernel's scratch tmpfs (its HOME and TMPDIR), MB
SCRATCH_MB = 256
#: the kernel's /dev/shm, MB
SHM_MB = 16
#: the largest file the kernel may write anywhere (RLIMIT_FSIZE), MB: a submission's
#: files are staged up to 20 MB each, and nothing the kernel writes is read back
FILE_MB = 64

#: the kernel's own folder (the submission's, its working folder) is a tmpfs that ends
#: with it: the copies of the submission's files (:func:`given_files`), and this many MB
#: more for what the kernel writes there (it may grow a copy too: the disk's file stays
#: as it was)
FOLDER_MB = 64
#: the most entries (files, folders) of that tmpfs, the submission's own included: a
#: kernel that made 100 000 empty files filled the disk's inodes, or the machine's
#: memory on a tmpfs without this bound (each entry takes about 1 KB of it)
FOLDER_ENTRIES = 2000
#: what of the kernel's folder is copied into its tmpfs: regular files only (no link
#: followed, no hard link), at most FILE_MB each, 200 and 64 MB in all (the staging
#: keeps at most 100 files and 50 MB; nbgrader adds the graded notebooks, in their
#: place), 4 folders deep. The rest is left out, each with a line in the grader's log.
GIVEN_LIMITS = Limits(
    max_file_bytes=FILE_MB << 20, max_files=200, max_total_bytes=64 << 20, max_depth=4
)
#: the most entries (folders and files) copied into the kernel's folder: half its
#: entries (the staging bounds a submission's files, not its folders)
GIVEN_ENTRIES = FOLDER_ENTRIES // 2
_PAGE = 4096  # a tmpfs file takes whole pages
#: the most entries of the scratch tmpfs (HOME, TMPDIR) and of /dev/shm
SCRATCH_ENTRIES = 10_000
SHM_ENTRIES = 100
#: the prefix of the launcher's mount points (``<prefix><pid>-*`` in the temp folder)
MOUNT_PREFIX = "course-sandbox-mount-"

#: the most tasks (threads, bwrap's process 1 included) of one kernel's sandbox: a
#: grading kernel of the fixture runs about 10; each is a process of the machine, whose
#: pid_max may be 32768 for all (see :func:`task_bound`)
MAX_TASKS = 256
#: the name of each kernel's pids cgroup (``<prefix><launcher's pid>``)
CGROUP_PREFIX = "course-kernel-"
#: the kernel's command inside bwrap: Python sets ``RLIMIT_NPROC`` (in bwrap's user
#: namespace, where it counts the sandbox's own tasks: Linux >= 5.14), then runs the
#: module named after the limit as ``python -m`` would (``sys.argv[1:]``: limit, module,
#: its arguments)
INNER = (
    "import resource, runpy, sys; n = int(sys.argv.pop(1)); "
    "resource.setrlimit(resource.RLIMIT_NPROC, (n, n)); sys.argv.pop(0); "
    "runpy.run_module(sys.argv[0], run_name='__main__', alter_sys=True)"
)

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


def _tmpfs(mounts: dict[str, str] | None, name: str, where: str, mb: int) -> list[str]:
    """bwrap's arguments for the writable place ``where``: the launcher's bounded tmpfs
    ``mounts[name]`` (:func:`bounded_mounts`: size and entries), else bwrap's own
    tmpfs of ``mb`` MB (whose entries only the machine's memory bounds)."""
    if mounts and name in mounts:
        return ["--bind", mounts[name], where]
    return ["--size", str(mb << 20), "--tmpfs", where]


class Given:
    """The files of the kernel's folder that it gets copies of (:func:`given_files`).

    Attributes
    ----------
    entries : list of (str, int)
        Each folder (``-1``) and regular file (an open, inheritable descriptor, which
        bwrap's ``--file`` reads and closes) by its path relative to the folder, each
        folder before its entries.
    nbytes : int
        What the copies take in a tmpfs (whole pages).
    report : StageReport
        The files copied, and each entry left out with its reason.
    """

    def __init__(self) -> None:
        self.entries: list[tuple[str, int]] = []
        self.nbytes = 0
        self.report = StageReport()

    def folder_mb(self) -> int:
        """The size of the kernel's folder's tmpfs (MB): the copies, and FOLDER_MB."""
        return FOLDER_MB + -(-self.nbytes // (1 << 20))

    def argv(self, cwd: str) -> list[str]:
        """bwrap's arguments that make each folder and copy each file into ``cwd`` (a
        tmpfs, mounted at ``cwd`` first)."""
        out: list[str] = []
        for rel, fd in self.entries:
            where = os.path.join(cwd, rel)
            out += ["--dir", where] if fd < 0 else ["--file", str(fd), where]
        return out


def given_files(cwd: str, limits: Limits = GIVEN_LIMITS, max_entries: int = GIVEN_ENTRIES) -> Given:
    """The files of the kernel's folder ``cwd`` (on the disk: the submission, and the
    graded notebooks of the assignment's earlier notebooks), opened for bwrap to copy
    into the kernel's tmpfs, walked as the staging walks a submission
    (:func:`course_lib.grader.staging.walk`: regular files only, no link followed, no
    hard link, within ``limits``), at most ``max_entries`` of them (the walk's order:
    the first left out ends it). Before, they were bound in from the disk, read-write:
    each could grow to FILE_MB MB, which stayed in ``autograded/``.

    >>> import tempfile; top = tempfile.mkdtemp()
    >>> _ = Path(top, "nb.ipynb").write_text("{}"); Path(top, "sub").mkdir()
    >>> os.symlink("/etc/passwd", Path(top, "sub", "leak"))
    >>> g = given_files(top)
    >>> [(rel, fd >= 0) for rel, fd in g.entries], g.nbytes, g.folder_mb()
    ([('sub', False), ('nb.ipynb', True)], 4096, 65)
    >>> g.report.skipped
    [('sub/leak', 'a symbolic link (not followed)')]
    >>> g.argv("/k")[:3], g.argv("/k")[4]
    (['--dir', '/k/sub', '--file'], '/k/nb.ipynb')
    """
    given = Given()
    entries = walk(Path(cwd), limits, given.report)
    for rel, fd, size in entries:
        if len(given.entries) >= max_entries:
            if fd >= 0:
                os.close(fd)
            given.report.skipped.append((rel, f"more than {max_entries} entries (and after)"))
            break
        if fd >= 0:
            os.set_inheritable(fd, True)
            given.report.copied.append(rel)
            given.nbytes += max(1, -(-size // _PAGE)) * _PAGE
        given.entries.append((rel, fd))
    entries.close()
    return given


def bwrap_argv(
    connection_file: str,
    cwd: str,
    bwrap: str = "bwrap",
    mounts: dict[str, str] | None = None,
    given: Given | None = None,
) -> list[str]:
    """The full bwrap command line of one kernel; ``mounts``: the launcher's bounded
    tmpfs mounts (:func:`bounded_mounts`), if it could make them; ``given``: the files
    of ``cwd`` copied into the kernel's folder (:func:`given_files`, made here if
    None)."""
    import course_lib

    given = given_files(cwd) if given is None else given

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
        *_tmpfs(mounts, "shm", "/dev/shm", SHM_MB),
        "--tmpfs",
        "/tmp",
        *_tmpfs(mounts, "scratch", SCRATCH, SCRATCH_MB),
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
    # the kernel's folder: a tmpfs on no disk, with copies of the files of cwd
    argv += _tmpfs(mounts, "folder", cwd, given.folder_mb())
    argv += [*given.argv(cwd), "--chdir", cwd]
    argv += ["--remount-ro", "/"]  # nothing else writable, not even the mount points
    # /tmp too: a course (or a clone of the workbook) under /tmp must not leave the
    # folders above the submission writable; the kernel's scratch is SCRATCH.
    argv += ["--remount-ro", "/tmp"]
    argv += ["--remount-ro", "/dev"]  # its devices still work; /dev/shm is bounded above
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
        "-c",
        INNER,
        str(MAX_TASKS),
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
        # -P: not the submission's folder (the launcher's working folder) on sys.path
        "argv": ["python", "-P", "-m", "course_lib.grader.sandbox", "-f", "{connection_file}"],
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
    """Limit this process's address space (and its children's: bwrap, the kernel), and
    the size of any file they write (:data:`FILE_MB`)."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (mb << 20, mb << 20))
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_MB << 20, FILE_MB << 20))
    # each open socket pins up to a few hundred KB of the system's memory in its buffers,
    # which no address-space limit counts: bound the descriptors (the grader's own limit
    # may be tens of thousands)
    hard = resource.getrlimit(resource.RLIMIT_NOFILE)[1]
    files = OPEN_FILES if hard == resource.RLIM_INFINITY else min(OPEN_FILES, hard)
    resource.setrlimit(resource.RLIMIT_NOFILE, (files, files))


def _cgroup_paths() -> dict[str, str]:
    """{controller or "" (cgroup v2): this process's cgroup path}, from /proc/self/cgroup."""
    out: dict[str, str] = {}
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return out
    for line in lines:
        _, controllers, path = line.split(":", 2)
        for c in controllers.split(",") if controllers else [""]:
            out[c] = path
    return out


def pids_cgroup_base() -> Path | None:
    """The folder of this process's pids cgroup, if this process may make a child there
    (cgroup v1's pids hierarchy, or a cgroup v2 folder whose ``cgroup.subtree_control``
    enables pids: a delegated one, or the root run by root); else None."""
    own = _cgroup_paths()
    try:
        mounts = Path("/proc/self/mountinfo").read_text().splitlines()
    except OSError:
        return None
    for line in mounts:
        fields, _, after = line.partition(" - ")
        parts, sup = fields.split(), after.split()
        if len(parts) < 5 or len(sup) < 3:
            continue
        root, point = parts[3], parts[4]
        if sup[0] == "cgroup" and "pids" in sup[2].split(","):
            path = own.get("pids")
        elif sup[0] == "cgroup2":
            path = own.get("")
        else:
            continue
        if path is None or not (path + "/").startswith(root.rstrip("/") + "/"):
            continue
        base = Path(point) / path[len(root.rstrip("/")) :].lstrip("/")
        if sup[0] == "cgroup2":
            try:
                if "pids" not in (base / "cgroup.subtree_control").read_text().split():
                    continue
            except OSError:
                continue
        if os.access(base, os.W_OK):
            return base
    return None


def join_pids_cgroup(limit: int = MAX_TASKS) -> Path | None:
    """Put this process (and all it will run) into a pids cgroup of its own with
    ``pids.max`` = ``limit``; its folder, or None where there is no such cgroup to make.
    The empty cgroups of kernels that have ended are removed first (each kernel's
    launcher execs bwrap, so none is left to remove its own)."""
    base = pids_cgroup_base()
    if base is None:
        return None
    for old in base.glob(f"{CGROUP_PREFIX}*"):
        pid = old.name[len(CGROUP_PREFIX) :]
        if pid.isdigit() and not alive(int(pid)):  # (not one being made right now)
            with contextlib.suppress(OSError):  # busy: a process of it still runs
                old.rmdir()
    child = base / f"{CGROUP_PREFIX}{os.getpid()}"
    try:
        child.mkdir()
        (child / "pids.max").write_text(str(limit))
        (child / "cgroup.procs").write_text(str(os.getpid()))
    except OSError:
        with contextlib.suppress(OSError):
            child.rmdir()
        return None
    return child


_CLONE_NEWNS, _CLONE_NEWUSER = 0x00020000, 0x10000000
_MS_NOSUID, _MS_NODEV, _MS_REC, _MS_PRIVATE = 2, 4, 0x4000, 0x40000


def bounded_mounts(folder_mb: int = FOLDER_MB) -> dict[str, str] | None:
    """Make this process a user and mount namespace of its own (its uid and gid mapped
    to themselves), and there mount one tmpfs for each writable place of the kernel,
    bounded in size and in entries (``nr_inodes``, which bwrap's ``--tmpfs`` cannot
    set): {"folder", "scratch", "shm": mount point}; the folder's of ``folder_mb`` MB
    (:meth:`Given.folder_mb`). None where no user namespace can be made (bwrap then
    makes the three, bounded in size only). Call it single-threaded, just before
    exec'ing bwrap: the mounts, in this process's namespace, end with it."""
    import ctypes
    import tempfile

    base = Path(tempfile.gettempdir())
    for old in base.glob(f"{MOUNT_PREFIX}*"):  # the (empty) mount points of ended kernels
        pid = old.name[len(MOUNT_PREFIX) :].split("-")[0]
        if pid.isdigit() and not alive(int(pid)):
            with contextlib.suppress(OSError):
                old.rmdir()
    libc = ctypes.CDLL(None, use_errno=True)
    # tried first in a child: a system may let a user namespace be made but give it no
    # capability (Ubuntu's AppArmor rule), and this process could not leave it again
    child = os.fork()
    if child == 0:
        os._exit(0 if _own_namespace(libc) and _mount_tmpfs(libc, str(base), 1, 8) else 1)
    _, status = os.waitpid(child, 0)
    if status != 0 or not _own_namespace(libc):
        return None
    out = {}
    bounds = {
        "folder": (folder_mb, FOLDER_ENTRIES),
        "scratch": (SCRATCH_MB, SCRATCH_ENTRIES),
        "shm": (SHM_MB, SHM_ENTRIES),
    }
    for name, (mb, entries) in bounds.items():
        point = tempfile.mkdtemp(prefix=f"{MOUNT_PREFIX}{os.getpid()}-{name}-", dir=base)
        if _mount_tmpfs(libc, point, mb, entries):
            out[name] = point
    return out


def _own_namespace(libc) -> bool:
    """Enter a user and mount namespace of this process's own (uid and gid mapped to
    themselves, mounts private); whether it could."""
    uid, gid = os.getuid(), os.getgid()
    if libc.unshare(_CLONE_NEWUSER | _CLONE_NEWNS) != 0:
        return False
    try:
        Path("/proc/self/setgroups").write_text("deny")
        Path("/proc/self/uid_map").write_text(f"{uid} {uid} 1")
        Path("/proc/self/gid_map").write_text(f"{gid} {gid} 1")
    except OSError:
        return False
    return libc.mount(b"none", b"/", None, _MS_REC | _MS_PRIVATE, None) == 0


def _mount_tmpfs(libc, point: str, mb: int, entries: int) -> bool:
    opts = f"size={mb}m,nr_inodes={entries},mode=0700".encode()
    return libc.mount(b"none", point.encode(), b"tmpfs", _MS_NOSUID | _MS_NODEV, opts) == 0


def task_bound() -> str | None:
    """How a kernel started here is kept to :data:`MAX_TASKS` tasks: ``"cgroup"`` (a
    pids cgroup, :func:`join_pids_cgroup`), ``"rlimit"`` (``RLIMIT_NPROC`` in bwrap's
    user namespace, which binds every user but root), or None (root, and no pids
    cgroup it may make: its threads are bounded by its memory only)."""
    if pids_cgroup_base() is not None:
        return "cgroup"
    return "rlimit" if os.geteuid() != 0 else None


# seccomp: struct sock_filter {u16 code; u8 jt; u8 jf; u32 k} and struct seccomp_data
# {int nr; u32 arch; u64 ip; u64 args[6]} (little endian: args[0]'s low word at 16)
_LD, _JEQ, _JGE, _JSET, _RET = 0x20, 0x15, 0x35, 0x45, 0x06
_ALLOW, _ERRNO = 0x7FFF0000, 0x00050000
_EPERM, _ENOSYS = 1, 38
_CLONE_THREAD = 0x00010000
#: machine: (audit arch, syscalls refused outright, clone, clone3). Refused: making a
#: process (fork, vfork); making or entering a namespace (unshare, setns: in a user
#: namespace of its own the kernel could mount a tmpfs of any size, which is RAM); the
#: mount calls, old and new; memory that no address-space limit counts (a memfd
#: written through its descriptor, SysV shared memory detached after filling it:
#: 1.5 and 1.8 GB held by a kernel limited to 1280 MB, before this filter); and
#: another process's memory (ptrace, process_vm_*: bwrap's own process 1 in there,
#: which a kernel could stop or read).
_SYSCALLS = {
    "x86_64": (
        0xC000003E,
        (57, 58)  # fork, vfork
        + (272, 308)  # unshare, setns
        + (165, 166, 155, *range(428, 434), 442)  # mount, umount2, pivot_root, fs*, ...
        + (319, 447, 29, 30, 31)  # memfd_create, memfd_secret, shmget, shmat, shmctl
        + (101, 310, 311),  # ptrace, process_vm_readv, process_vm_writev
        56,
        435,
    ),
    "aarch64": (
        0xC00000B7,
        (97, 268)  # unshare, setns
        + (40, 39, 41, *range(428, 434), 442)  # mount, umount2, pivot_root, fs*, ...
        + (279, 447, 194, 196, 195)  # memfd_create, memfd_secret, shmget, shmat, shmctl
        + (117, 270, 271),  # ptrace, process_vm_readv, process_vm_writev
        220,
        435,
    ),
}


def no_fork_filter(machine: str | None = None) -> bytes | None:
    """A seccomp program (classic BPF, as ``bwrap --seccomp`` reads it) that refuses
    every new process and lets threads be made: ``fork`` and ``vfork`` fail with
    EPERM, ``clone`` without ``CLONE_THREAD`` too, ``clone3`` with ENOSYS (glibc then
    makes its threads with ``clone``), and any system call of another ABI (x32, i386
    on x86_64) with EPERM. Namespaces, mounts and memory outside ``RLIMIT_AS`` are
    refused with EPERM too (:data:`_SYSCALLS`). None on a machine not in the table
    (no filter there).

    >>> len(no_fork_filter("x86_64")) % 8, no_fork_filter("sparc") is None
    (0, True)
    """
    import platform
    import struct

    spec = _SYSCALLS.get(machine or platform.machine())
    if spec is None:
        return None
    arch, refused, clone, clone3 = spec
    # (code, jump if true, jump if false, k), jumps to labels: "next", "allow",
    # "deny" (EPERM) or "nosys" (ENOSYS)
    body = [(_LD, "", "", 4), (_JEQ, "next", "deny", arch), (_LD, "", "", 0)]
    body.append((_JGE, "deny", "next", 0x40000000))  # the x32 ABI
    body += [(_JEQ, "deny", "next", nr) for nr in refused]
    body.append((_JEQ, "nosys", "next", clone3))
    body.append((_JEQ, "next", "allow", clone))
    body.append((_LD, "", "", 16))  # args[0], low word: the clone flags
    body.append((_JSET, "allow", "deny", _CLONE_THREAD))
    at = {"allow": len(body), "deny": len(body) + 1, "nosys": len(body) + 2}

    def jump(label: str, i: int) -> int:
        return 0 if label in ("", "next") else at[label] - i - 1

    prog = [
        struct.pack("<HBBI", c, jump(t, i), jump(f, i), k) for i, (c, t, f, k) in enumerate(body)
    ]
    prog += [
        struct.pack("<HBBI", _RET, 0, 0, k) for k in (_ALLOW, _ERRNO | _EPERM, _ERRNO | _ENOSYS)
    ]
    return b"".join(prog)


def _filter_fd() -> int | None:
    """A file descriptor (inherited by bwrap) holding :func:`no_fork_filter`."""
    prog = no_fork_filter()
    if prog is None:
        return None
    fd = os.memfd_create("course-sandbox-seccomp", 0)  # not close-on-exec: bwrap reads it
    os.write(fd, prog)
    os.lseek(fd, 0, os.SEEK_SET)
    return fd


#: the most bytes of the kernel's standard output and error that reach the grader's
#: (its log, the instructor's terminal); the rest is dropped
STREAM_BYTES = 1 << 20


def printable(text: str, keep: str = "\n\t") -> str:
    """``text`` with each control character but newline and tab written out as an
    escape: what the kernel writes to its standard streams reaches the instructor's
    terminal, where escape sequences would rewrite the screen (a grading run's summary),
    the window's title or the clipboard (OSC 52). ``keep``: the control characters kept
    as they are (``""`` for one line of a report, where a newline would start a forged
    row).

    >>> printable("ok\\n\\x1b[2J\\x9b31m\\x07 done\\n")
    'ok\\n\\\\x1b[2J\\\\x9b31m\\\\x07 done\\n'
    >>> printable("a\\nb", keep="")
    'a\\\\x0ab'
    """
    import unicodedata

    return "".join(
        ch
        if ch in keep or unicodedata.category(ch) not in ("Cc", "Cf")
        else f"\\x{ord(ch):02x}"
        if ord(ch) < 0x100
        else f"\\u{ord(ch):04x}"
        for ch in text
    )


def _forward(read_fd: int, out_fd: int) -> None:
    """Copy what comes through ``read_fd`` to ``out_fd``, made :func:`printable`, at most
    :data:`STREAM_BYTES` (then read and dropped), until every writer has closed it."""
    import codecs

    decoder = codecs.getincrementaldecoder("utf-8")("replace")
    left = STREAM_BYTES
    while block := os.read(read_fd, 1 << 16):
        if left <= 0:
            continue
        text = printable(decoder.decode(block)).encode("utf-8", "replace")[:left]
        left -= len(text)
        if left <= 0:
            text += b"\n[grading] the kernel's output beyond this was dropped\n"
        with contextlib.suppress(OSError):
            os.write(out_fd, text)


def guard_streams() -> None:
    """The kernel's standard input becomes ``/dev/null``, and its standard output and
    error a pipe read by a process of this launcher's (forked here; it ends when the
    kernel and bwrap have), which copies what comes to this launcher's standard error
    (the grader's) made :func:`printable`, at most :data:`STREAM_BYTES`.

    They were the grader's own: ipykernel echoes every write to the kernel's file
    descriptors 1 and 2 to them (and keeps them open), and the kernel could open bwrap's
    (``/proc/1/fd/2``): a submission wrote escape sequences to the terminal of the
    instructor who ran ``make autograde`` (cleared it, set its title; OSC 52 puts text
    into the clipboard of a terminal that allows it)."""
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    out = os.dup(2)
    read_fd, write_fd = os.pipe()
    if os.fork() == 0:  # the forwarder: neither bwrap nor the kernel
        try:
            os.close(write_fd)
            for fd in (0, 1):
                with contextlib.suppress(OSError):
                    os.dup2(os.open(os.devnull, os.O_RDWR), fd)
            _forward(read_fd, out)
        finally:
            os._exit(0)
    os.close(read_fd)
    os.close(out)
    os.dup2(write_fd, 1)
    os.dup2(write_fd, 2)
    os.close(write_fd)


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] != "-f":
        print("usage: python -m course_lib.grader.sandbox -f CONNECTION_FILE", file=sys.stderr)
        return 2
    exe = shutil.which("bwrap")
    if exe is None:
        print("bwrap (Debian package bubblewrap) is not installed: no sandbox", file=sys.stderr)
        return 3
    join_pids_cgroup()  # root too (RLIMIT_NPROC, set inside, does not bind root)
    cwd = os.getcwd()
    given = given_files(cwd)
    for path, why in given.report.skipped:  # (the grader's log)
        print(
            printable(f"[grading] {path}: not given to the kernel, {why}", keep=""), file=sys.stderr
        )
    cmd = bwrap_argv(argv[1], cwd, exe, bounded_mounts(given.folder_mb()), given)
    fd = _filter_fd()
    if fd is not None:  # applied by bwrap to the kernel (and what it runs), not to itself
        cmd[1:1] = ["--seccomp", str(fd)]
    guard_streams()
    limit_memory(memory_mb())
    # bwrap's own environment is empty, not the grader's: bwrap stays in the sandbox as
    # its process 1, whose /proc/1/environ the kernel can read (--clearenv clears only
    # what bwrap passes on), and the grader's environment may hold a database password
    # (NBGRADER_DB_URL), the hub's API token, the keys' paths
    os.execve(exe, cmd, {})
    return 0  # not reached


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
