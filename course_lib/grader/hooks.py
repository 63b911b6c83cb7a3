"""nbgrader, made to read a submission as data: the hooks that :func:`install` puts in.

``nbgrader_config.py`` calls :func:`course_lib.grader.config.configure`, which calls
:func:`install` in whatever process loads the config: ``make autograde``'s graders and
the Formgrader's server alike, so both grade the same way. Installed, nbgrader's

* ``Autograde`` stages each submission (:func:`course_lib.grader.staging.stage`) into
  a fresh folder under ``.grading/staging/`` and reads only that copy: a link, FIFO,
  device or hard link in ``submitted/`` is never opened, and what was dropped goes
  into the submission's notes (the report and the feedback show them). It removes the
  submission's completion marker first (graded again: not done until a new one), and
  after grading removes from ``autograded/<student>/<assignment>/`` every entry that
  is not a regular file or folder (links the student's code made at run time).
* ``Autograde`` and ``GenerateFeedback`` write their notebook or page to a temporary
  name and rename it into place (:func:`state.write_atomic`): a link that the
  student's code left at that name is replaced, never written through, and a killed
  run leaves no half-written result.
* ``Autograde`` gives the grading kernel the student's variant (issue 25): a copy of
  their given data and hashed key, staged per submission under ``.grading/staging/``
  from the instructor's variant key (never a file of the submission; the sandbox binds
  it read-only), removed after grading. The notebook's resources name it, and that
  kernel's own environment gets ``COURSE_LIB_VARIANT`` at its launch (empty: no
  variant, variant 0); the grading process's environment is never changed, so two
  submissions graded at once in one process (the Formgrader's) cannot mix variants.
* ``GenerateFeedback`` stages the autograded folder again, exports only the notebooks
  the gradebook knows, and copies no other file: a feedback folder holds the HTML
  pages and nothing else.

Kill points (tests only): with ``COURSE_GRADING_KILL_AT=<point>[:<who>]`` the process
group is killed (SIGKILL) when the named point is reached (for ``who``, a student or
file name, if given): ``kernel`` (before a kernel starts), ``execute`` (after the
second cell ran), ``gradebook`` (after the first grade was looked up, before the
scores are committed), ``write`` (half-way through writing a result), ``marker``
(before the completion marker).
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import stat
from pathlib import Path

from . import state
from .staging import StagingError, stage

__all__ = ["install", "kill_point", "prune", "remove_tree"]

_INSTALLED = False
KILL_ENV = "COURSE_GRADING_KILL_AT"
_counts: dict[str, int] = {}


def kill_point(point: str, who: str = "", after: int = 1) -> None:
    """Kill this process group if the tests asked for it at ``point`` (see the module
    docstring); ``after``: on the n-th time the point is reached."""
    want = os.environ.get(KILL_ENV, "")
    if not want:
        return
    name, _, target = want.partition(":")
    if name != point or (target and target != who):
        return
    _counts[point] = _counts.get(point, 0) + 1
    if _counts[point] >= after:
        os.killpg(os.getpgid(0), signal.SIGKILL)


def prune(folder: Path) -> list[tuple[str, str]]:
    """Remove from ``folder`` every entry that is not a regular file or folder, every
    regular file with more than one name, and every folder nested deeper than a
    submission may be (:class:`~course_lib.grader.staging.Limits`); returns (relative
    path, what it was).

    The walk is iterative and never follows a link, and a folder too deep is removed
    without walking it by path (:func:`_remove_tree`): a kernel that made thousands of
    nested folders made every recursive walk (``os.walk``, ``os.fwalk``, nbgrader's
    chmod, ``shutil.rmtree``) raise ``RecursionError``, and the submission went
    ungraded.

    >>> import tempfile
    >>> top = Path(tempfile.mkdtemp())
    >>> _ = (top / "a.txt").write_text("kept")
    >>> os.makedirs(top.joinpath(*["d"] * 7))
    >>> os.symlink("/etc/passwd", top / "link")
    >>> for where, why in sorted(prune(top)):
    ...     print(where, "-", why)
    d/d/d/d/d - a folder nested deeper than 4 levels
    link - a symbolic link (not followed)
    >>> sorted(p.name for p in top.iterdir()), top.joinpath(*["d"] * 4).is_dir()
    (['a.txt', 'd'], True)
    """
    from .staging import Limits, _kind

    out: list[tuple[str, str]] = []
    if not folder.is_dir() or folder.is_symlink():
        return out
    deepest = Limits().max_depth
    root = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    try:
        todo = [(Path(), 0)]  # folders to list: relative path, depth (root 0)
        while todo:
            rel, depth = todo.pop()
            fd = root if not rel.parts else os.open(rel, _DIR_FLAGS, dir_fd=root)
            try:
                with os.scandir(fd) as listing:
                    names = sorted(e.name for e in listing)
                for name in names:
                    st = os.stat(name, dir_fd=fd, follow_symlinks=False)
                    where = (rel / name).as_posix()
                    if stat.S_ISDIR(st.st_mode):
                        if depth + 1 > deepest:
                            _remove_tree(fd, name)
                            out.append((where, f"a folder nested deeper than {deepest} levels"))
                        else:
                            todo.append((rel / name, depth + 1))
                        continue
                    if stat.S_ISREG(st.st_mode) and st.st_nlink == 1:
                        continue
                    why = "a hard link" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)
                    os.unlink(name, dir_fd=fd)
                    out.append((where, why))
            finally:
                if fd != root:
                    os.close(fd)
    finally:
        os.close(root)
    return out


_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW


def remove_tree(path: str | os.PathLike[str]) -> None:
    """Remove the folder ``path`` (not followed if a link: the link goes) and all it
    holds, however deep: ``shutil.rmtree`` recurses once per level and raises
    ``RecursionError`` on a tree that a kernel nested thousands of levels deep."""
    path = Path(path)
    parent = os.open(path.parent, _DIR_FLAGS)
    try:
        st = os.stat(path.name, dir_fd=parent, follow_symlinks=False)
        if stat.S_ISDIR(st.st_mode):
            _remove_tree(parent, path.name)
        else:
            os.unlink(path.name, dir_fd=parent)
    finally:
        os.close(parent)


def _remove_tree(parent_fd: int, name: str) -> None:
    """Remove the folder ``name`` of ``parent_fd`` and all it holds, however deep, with
    a few file descriptors: each subfolder is moved up into ``parent_fd`` (a fresh
    name) before its folder is removed, so the tree is flattened as it goes."""
    import secrets

    todo = [name]
    while todo:
        here = todo.pop()
        fd = os.open(here, _DIR_FLAGS, dir_fd=parent_fd)
        try:
            with os.scandir(fd) as listing:
                entries = [(e.name, e.is_dir(follow_symlinks=False)) for e in listing]
            for entry, is_dir in entries:
                if is_dir:
                    moved = f".pruned-{secrets.token_hex(8)}"
                    os.rename(entry, moved, src_dir_fd=fd, dst_dir_fd=parent_fd)
                    todo.append(moved)
                else:
                    os.unlink(entry, dir_fd=fd)
        finally:
            os.close(fd)
        os.rmdir(here, dir_fd=parent_fd)


def _plain_folder(path: str) -> bool:
    """``path`` and its parent (the student's folder) are folders, not links."""
    for p in (path, os.path.dirname(path)):
        try:
            if not stat.S_ISDIR(os.lstat(p).st_mode):
                return False
        except OSError:
            return False
    return True


def _ids(converter, path: str, base: str) -> tuple[str, str]:
    rel = Path(os.path.relpath(path, base)).parts
    return rel[0], rel[1]  # directory_structure {step}/{student}/{assignment}


def _stage_all(converter, real_step: str, notes_kind: str) -> str:
    """Stage every submission the converter would read from ``real_step``; returns
    the staging step (a folder relative to the course root)."""
    cd = converter.coursedir
    root = Path(cd.root)
    staged = state.staging_folder(root)
    staged.mkdir(mode=0o700)
    base = os.path.join(cd.root, real_step)
    pattern = cd.format_path(real_step, cd.student_id, cd.assignment_id)
    for path in sorted(glob.glob(pattern)):
        if not _plain_folder(path):
            converter.log.warning("Not graded: %s is a link, not a folder", path)
            continue
        student, assignment = _ids(converter, path, base)
        (staged / student).mkdir(mode=0o700, exist_ok=True)
        if notes_kind == "autograde":
            state.remove_marker(root, student, assignment)
            state.clear_notes(root, student, assignment)
        try:
            report = stage(path, staged / student / assignment)
        except StagingError as exc:
            converter.log.warning("Not graded: %s", exc)
            continue
        if notes_kind == "autograde":
            state.add_notes(root, student, assignment, report.lines())
        for line in report.lines():
            converter.log.warning("%s/%s: %s", student, assignment, line)
    return os.path.relpath(staged, cd.root)


def _autograde_init_notebooks(self) -> None:
    self._course_staged = _stage_all(self, self.coursedir.submitted_directory, "autograde")
    _ORIG["Autograde.init_notebooks"](self)


def _autograde_input(self) -> str:
    staged = getattr(self, "_course_staged", None)
    if self._sanitizing:
        return staged or self.coursedir.submitted_directory
    return self.coursedir.autograded_directory


def _feedback_init_notebooks(self) -> None:
    self._course_staged = _stage_all(self, self.coursedir.autograded_directory, "feedback")
    _ORIG["GenerateFeedback.init_notebooks"](self)
    # only the notebooks of the assignment: a notebook the student's code wrote is data
    from nbgrader.api import Gradebook, MissingEntry

    with Gradebook(self.coursedir.db_url, self.coursedir.course_id) as gb:
        for folder, found in list(self.assignments.items()):
            assignment = Path(folder).name
            keep = []
            for nb in found:
                try:
                    gb.find_notebook(Path(nb).stem, assignment)
                    keep.append(nb)
                except MissingEntry:
                    self.log.warning("Not in the feedback (not an assignment notebook): %s", nb)
            self.assignments[folder] = keep


def _feedback_input(self) -> str:
    return getattr(self, "_course_staged", None) or self.coursedir.autograded_directory


def _no_copy(self, assignment_id: str, student_id: str) -> None:
    """Feedback holds the pages only: no other file of the autograded folder is copied."""


def _write_single_notebook(self, output, resources) -> None:
    nbg = resources["nbgrader"]
    dest = Path(self._format_dest(nbg["assignment"], nbg["student"]))
    name = resources["unique_key"] + resources.get("output_extension", ".ipynb")
    self.writer.build_directory = str(dest)  # nbgrader reads the result from there
    state.write_atomic(dest / name, output)


def _start(key: str):
    def start(self) -> None:
        try:
            _ORIG[key](self)
        finally:
            staged = getattr(self, "_course_staged", None)
            if staged:
                shutil.rmtree(os.path.join(self.coursedir.root, staged), ignore_errors=True)
            for folder in getattr(self, "_course_variant_dirs", []):
                shutil.rmtree(folder, ignore_errors=True)
            self._course_variant_dirs = []
            if key.startswith("Autograde"):
                _prune_autograded(self)

    return start


def _prune_autograded(self) -> None:
    cd = self.coursedir
    base = os.path.join(cd.root, cd.autograded_directory)
    for path in glob.glob(cd.format_path(cd.autograded_directory, cd.student_id, cd.assignment_id)):
        if _plain_folder(path):
            student, assignment = _ids(self, path, base)
            gone = prune(Path(path))
            lines = [f"{p}: removed after grading, {why} made at run time" for p, why in gone]
            state.add_notes(Path(cd.root), student, assignment, lines)


def _init_preprocessors(self) -> None:
    """nbgrader's, with nbconvert's validation of the notebook once after the sanitizing
    preprocessors rather than after each (``Exporter.optimistic_validation``: the same
    check of the same notebook, four fewer schema validations a submission; they only
    read the gradebook). The grading pass still validates after every preprocessor,
    before the trusted grades are written."""
    _ORIG["Autograde._init_preprocessors"](self)
    self.exporter.optimistic_validation = bool(self._sanitizing)


def _set_permissions(self, assignment_id: str, student_id: str) -> None:
    """nbgrader's chmod of every file follows links: the links go first."""
    _prune_autograded(self)
    _ORIG["Autograde.set_permissions"](self, assignment_id, student_id)


#: the key of a notebook's resources that names its staged variant file ("" for none)
VARIANT_RESOURCE = "course_lib_variant"


def _stage_variant(self, resources) -> None:
    """The student's variant for the grading kernel: a copy written here, under
    ``.grading/`` (given data and hashed key, from the instructor's variant key; never a
    file of the submission), which the sandbox binds read-only, named in this notebook's
    resources (:data:`VARIANT_RESOURCE`) for :func:`_setup_kernel`. No variant for them:
    "", and the kernel computes variant 0 (:func:`course_lib.grader.trusted.student_key`
    says so in the feedback)."""
    from .trusted import has_variants, staged_variant

    root = Path(self.coursedir.root)
    nbg = resources["nbgrader"]
    resources[VARIANT_RESOURCE] = ""
    if not has_variants(root, nbg["assignment"]):
        return
    folder = state.staging_folder(root)
    self._course_variant_dirs = [*getattr(self, "_course_variant_dirs", []), folder]
    path = staged_variant(root, nbg["assignment"], nbg["student"], folder)
    resources[VARIANT_RESOURCE] = str(path) if path is not None else ""


def _setup_kernel(self, **kwargs):
    """nbgrader's ``Execute.setup_kernel``, its kernel launched with the variant of the
    notebook being executed in its own environment (``COURSE_LIB_VARIANT``, from the
    resources :func:`_stage_variant` filled; nbconvert passes the environment of each
    kernel the same way, for ``JPY_SESSION_NAME``)."""
    from ..variants import ENV

    variant = (getattr(self, "resources", None) or {}).get(VARIANT_RESOURCE)
    if variant is not None:
        kwargs["env"] = {**kwargs.get("env", os.environ), ENV: variant}
    return _ORIG["Execute.setup_kernel"](self, **kwargs)


def _init_single(key: str):
    def init_single_notebook_resources(self, notebook_filename):
        resources = _ORIG[key](self, notebook_filename)
        if not getattr(self, "_sanitizing", True):
            if key.startswith("Autograde"):
                _stage_variant(self, resources)
            kill_point("kernel", resources["nbgrader"]["student"])
        return resources

    return init_single_notebook_resources


_ORIG: dict = {}


def _wrap_kill_points() -> None:
    """Only under the tests' kill switch: the points inside nbgrader's execution."""
    from nbgrader.api import Gradebook
    from nbgrader.preprocessors import Execute

    exec_cell = Execute.preprocess_cell
    find_grade = Gradebook.find_grade

    def preprocess_cell(self, cell, resources, index):
        out = exec_cell(self, cell, resources, index)
        if cell.get("cell_type") == "code":
            kill_point("execute", resources["nbgrader"]["student"], after=2)
        return out

    def find(self, *args, **kwargs):
        grade = find_grade(self, *args, **kwargs)
        kill_point("gradebook", args[3] if len(args) > 3 else kwargs.get("student", ""))
        return grade

    Execute.preprocess_cell = preprocess_cell  # type: ignore[method-assign]
    Gradebook.find_grade = find  # type: ignore[method-assign]


def install() -> None:
    """Put the hooks into nbgrader's converters (once per process)."""
    global _INSTALLED
    if _INSTALLED:
        return
    from nbgrader.converters import Autograde, GenerateFeedback
    from nbgrader.preprocessors import Execute

    for cls in (Autograde, GenerateFeedback):
        n = cls.__name__
        _ORIG[f"{n}.init_notebooks"] = cls.init_notebooks
        _ORIG[f"{n}.start"] = cls.start
        _ORIG[f"{n}.init_single_notebook_resources"] = cls.init_single_notebook_resources
        cls.start = _start(f"{n}.start")  # type: ignore[method-assign]
        cls.write_single_notebook = _write_single_notebook  # type: ignore[method-assign]
    _ORIG["Execute.setup_kernel"] = Execute.setup_kernel
    Execute.setup_kernel = _setup_kernel  # type: ignore[method-assign]
    _ORIG["Autograde._init_preprocessors"] = Autograde._init_preprocessors
    Autograde._init_preprocessors = _init_preprocessors  # type: ignore[method-assign]
    _ORIG["Autograde.set_permissions"] = Autograde.set_permissions
    Autograde.set_permissions = _set_permissions  # type: ignore[method-assign]
    Autograde.init_notebooks = _autograde_init_notebooks  # type: ignore[method-assign]
    Autograde._input_directory = property(_autograde_input)  # type: ignore[method-assign,assignment]
    Autograde.init_single_notebook_resources = _init_single(  # type: ignore[method-assign]
        "Autograde.init_single_notebook_resources"
    )
    GenerateFeedback.init_notebooks = _feedback_init_notebooks  # type: ignore[method-assign]
    GenerateFeedback._input_directory = property(_feedback_input)  # type: ignore[method-assign,assignment]
    GenerateFeedback.init_assignment = _no_copy  # type: ignore[method-assign]
    if os.environ.get(KILL_ENV):
        _wrap_kill_points()
    _INSTALLED = True
