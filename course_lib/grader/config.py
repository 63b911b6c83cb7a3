"""nbgrader's configuration of a course folder, from the installed package.

The ``nbgrader_config.py`` that ``make release`` writes is three lines::

    from course_lib.grader.config import configure
    c = get_config()
    configure(c, os.path.dirname(os.path.abspath(__file__)))

so the folder names no checkout and moves as it is (to an instructor's account on the
hub, say): whichever environment runs nbgrader on it grades with its own installed
course_lib. Environment variables, read when nbgrader loads the config:
``COURSE_ID`` (default ``marine-control``, the hub's), ``NBGRADER_DB_URL`` (a server
gradebook instead of ``gradebook.db``), ``NBGRADER_EXCHANGE``, ``COURSE_CELL_TIMEOUT``
(s), ``COURSE_SANDBOX=none`` (trusted notebooks only: no bubblewrap),
``COURSE_KERNEL_RUN`` (the folder of the kernels' Unix sockets). It sets
``COURSE_SANDBOX_DATA`` (this course_lib's data folder, which each kernel's launcher
binds: :mod:`course_lib.grader.sandbox`).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["COURSE_ID", "configure"]

COURSE_ID = "marine-control"


def _sandbox_kernel(c, root: Path) -> None:
    from ..data import data_dir
    from .sandbox import DATA_ENV, KERNEL_NAME, MPL_CACHE_ENV

    c.Execute.kernel_name = KERNEL_NAME
    jupyter = str(root / ".jupyter")
    paths = os.environ.get("JUPYTER_PATH", "").split(os.pathsep)
    if jupyter not in paths:  # the course's kernelspec, found without a shell setting
        os.environ["JUPYTER_PATH"] = os.pathsep.join([jupyter, *filter(None, paths)])
    os.environ.setdefault(MPL_CACHE_ENV, str(root / ".jupyter" / "mplcache"))
    os.environ[DATA_ENV] = str(data_dir().resolve())  # what each kernel's launcher binds
    # Unix sockets in a folder of their own (the sandbox has no network, not even
    # loopback); an absolute path, so nbgrader and the kernel agree on it. One folder a
    # grading process: the sandbox binds it read-write (the kernel makes its sockets
    # there), and parallel nbgrader processes sharing one (the hub's "Autograde all",
    # -j 2) let a kernel connect to another's IOPub and read the other student's cells
    # as they ran, the hidden cases of the method tests' last step among them
    run = os.environ.get("COURSE_KERNEL_RUN") or own_run_folder(root / ".run")
    os.makedirs(run, mode=0o700, exist_ok=True)
    c.KernelManager.transport = "ipc"
    c.KernelManager.ip = os.path.join(run, "kernel")


#: the course's page templates (package data): ``formgrade/mathjax.html.j2``, the
#: Formgrader's MathJax from the Jupyter server instead of a CDN
TEMPLATES = Path(__file__).resolve().parent / "templates"


def template_basedirs() -> list[str]:
    """nbconvert's ``HTMLExporter.extra_template_basedirs`` of every nbgrader page: this
    package's templates first (a ``formgrade/`` file is found before nbconvert's
    ``base/``), then the hub environment's offline feedback math
    (``share/jupyter/course-feedback``, written by tools.hubsettings) if it is there,
    then nbgrader's own formgrade and feedback templates, which the Formgrader and
    ``generate_feedback`` put there themselves and a configured list replaces. (Each
    config file is loaded on its own, so the list is whole here: an instructor's file
    that calls :func:`configure` does not see the course-wide file's setting.)"""
    import sys

    import nbgrader

    dirs = [TEMPLATES]
    feedback = Path(sys.prefix) / "share" / "jupyter" / "course-feedback"
    if feedback.is_dir():
        dirs.append(feedback)
    dirs.append(Path(nbgrader.__file__).parent / "server_extensions" / "formgrader" / "templates")
    return [str(d) for d in dirs]


def own_run_folder(top: str | os.PathLike[str]) -> str:
    """``top/<this process's pid>``, made (``top`` too, both private: mode 0700), the
    folders of ended processes removed first: the folder of one grading process's kernel
    sockets (``make autograde``'s, under the course's ``.run``; the hub's, under the
    instructor's runtime folder: tools.hubsettings)."""
    import shutil

    from .state import alive

    top = Path(top)
    top.mkdir(mode=0o700, parents=True, exist_ok=True)
    top.chmod(0o700)
    for old in top.iterdir():
        if old.name.isdigit() and int(old.name) != os.getpid() and not alive(int(old.name)):
            shutil.rmtree(old, ignore_errors=True)
    own = top / str(os.getpid())
    own.mkdir(mode=0o700, exist_ok=True)
    return str(own)


def configure(c, root: str | os.PathLike[str], cell_timeout: int = 120) -> None:
    """Fill the nbgrader config ``c`` of the course folder ``root``.

    Parameters
    ----------
    c : traitlets.config.Config
        The config being loaded (``get_config()`` in ``nbgrader_config.py``).
    root : path
        The course folder.
    cell_timeout : int
        Time limit of one cell at grading (s), unless ``COURSE_CELL_TIMEOUT`` is set.
    """
    from nbconvert.preprocessors import CSSHTMLHeaderPreprocessor
    from nbgrader.preprocessors import (
        CheckCellMetadata,
        ClearOutput,
        GetGrades,
        OverwriteCells,
        OverwriteKernelspec,
    )

    from . import hooks, trusted
    from .feedback import RedactTests, SubmissionNotes
    from .repair import RepairCells

    root = Path(root).resolve()
    c.CourseDirectory.root = str(root)
    c.CourseDirectory.course_id = os.environ.get("COURSE_ID", COURSE_ID)
    # The gradebook: SQLite beside the config unless NBGRADER_DB_URL names a server
    # database, e.g. postgresql://grader:PASSWORD@db.example.org/course (and its driver).
    c.CourseDirectory.db_url = os.environ.get(
        "NBGRADER_DB_URL", "sqlite:///" + str(root / "gradebook.db")
    )
    c.CourseDirectory.assignment_id = ""
    # The exchange (release_assignment / collect on a shared JupyterHub): a folder beside
    # the course unless NBGRADER_EXCHANGE names the hub's shared one.
    c.Exchange.root = os.environ.get("NBGRADER_EXCHANGE", str(root / "exchange"))
    os.makedirs(c.Exchange.root, exist_ok=True)
    c.GenerateAssignment.create_assignment = True
    c.ClearSolutions.code_stub = {"python": "# YOUR CODE HERE\nraise NotImplementedError()"}
    # Autograding: every cell has a time limit; a deleted test cell is put back (graded).
    c.Execute.timeout = int(os.environ.get("COURSE_CELL_TIMEOUT", str(cell_timeout)))
    c.Execute.interrupt_on_timeout = True
    c.Execute.raise_on_iopub_timeout = False  # a timed-out cell is an error output
    # (errors are always allowed: nbgrader's Execute.allow_errors is True and not a config
    # option, so setting it only prints "Config option `allow_errors` not recognized")
    c.OverwriteCells.add_missing_cells = True
    c.Autograde.create_student = True
    # nbgrader's DeduplicateIds (last copy wins, and crashes OverwriteCells) replaced by
    # the repairs of course_lib.grader.repair (first copy wins)
    c.Autograde.sanitize_preprocessors = [
        ClearOutput,
        RepairCells,
        OverwriteKernelspec,
        OverwriteCells,
        CheckCellMetadata,
    ]
    c.RepairCells.root = str(root)
    c.SubmissionNotes.root = str(root)
    # the feedback page without nbconvert's BeautifulSoup round trip (half its time)
    c.GenerateFeedback.exporter_class = "course_lib.grader.feedback.FeedbackExporter"
    # the page's notebook validated once, after its preprocessors (which only read the
    # gradebook), not after each of them
    c.FeedbackExporter.optimistic_validation = True
    c.GenerateFeedback.preprocessors = [
        GetGrades,
        RedactTests,
        SubmissionNotes,
        CSSHTMLHeaderPreprocessor,
    ]
    if os.environ.get("COURSE_SANDBOX", "bwrap") != "none":
        _sandbox_kernel(c, root)
    # the Formgrader works offline: its MathJax from the server (templates/formgrade)
    c.HTMLExporter.extra_template_basedirs = template_basedirs()
    # nbgrader export: every text cell inert in a spreadsheet (course_lib.grader.csvsafe)
    c.ExportApp.plugin_class = "course_lib.grader.export.SafeCsvExport"
    hooks.install()  # staging, atomic writes, feedback pages only: course_lib.grader.hooks
    trusted.configure(c, root)  # scores computed here, from handed-in data (issue 20 item 2)
