"""What the class hub writes into its single-user environment (``tools.hub venv``).

Every user's server reads these files from the environment, not from a home folder:

* ``etc/jupyter/nbgrader_config.py``: nbgrader's course-wide settings (course id, the
  hardened exchange, autograding limits, feedback without the hidden tests, offline math);
* ``etc/jupyter/jupyter_server_config.json``: kernels over Unix sockets;
* ``share/jupyter/lab/settings/overrides.json``: JupyterLab asks nobody for news;
* ``etc/jupyter-instructor/``: the instructors' extra config folder (the Formgrader, the
  course folder ``~/course`` set up by course_lib.grader.config, the grading sandbox);
* ``share/jupyter/kernels/course-sandbox/``: the grading kernel in bubblewrap;
* the modules ``course_feedback`` and ``course_sandbox`` in its site-packages.

:mod:`tools.hub` builds the environment, probes the sandbox and calls
:func:`write_settings`.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

from tools.course import sandbox

ROOT = Path(__file__).resolve().parent.parent

# nbgrader's instructor-only parts: hidden from every server, enabled per instructor.
INSTRUCTOR_SERVER_EXTENSIONS = ["nbgrader.server_extensions.formgrader"]
INSTRUCTOR_LAB_PLUGINS = ["@jupyter/nbgrader:formgrader", "@jupyter/nbgrader:create-assignment"]
# The grading sandbox of `make autograde` (tools/course/sandbox.py) as a module of the
# single-user environment (tools/ is not on the users' path), and the folder of its
# kernels' Unix sockets in each instructor's Jupyter runtime folder.
SANDBOX_MODULE = "course_sandbox"
SANDBOX_SOCKETS = "course-grading"

#: nbgrader's course-wide settings, in the single-user environment's etc/jupyter (every
#: user's server reads them); an instructor's ~/.jupyter adds only their course folder.
NBGRADER_SETTINGS = """\
# Written by `python -m tools.hub` (tools/hubsettings.py); course-wide nbgrader settings. The hub
# passes COURSE_ID and NBGRADER_EXCHANGE to every server (hub/jupyterhub_config.py).
import os

c = get_config()  # noqa: F821
c.CourseDirectory.course_id = os.environ.get("COURSE_ID", "marine-control")
c.Exchange.root = os.environ.get("NBGRADER_EXCHANGE", "/srv/nbgrader/exchange")
c.Exchange.path_includes_course = True
# The hardened exchange (course_lib.grader.exchange): a submission goes to the hub's
# exchange service, which names and times it; collect takes only the service's
# submissions, through staging; feedback release goes on past a failing student.
# groupshared: the exchange's folders belong to root and the instructors' group, not to
# one instructor, so nbgrader must not insist on owning them.
c.CourseDirectory.groupshared = True
c.ExchangeFactory.submit = "course_lib.grader.nbexchange.ExchangeSubmit"
c.ExchangeFactory.collect = "course_lib.grader.nbexchange.ExchangeCollect"
c.ExchangeFactory.release_feedback = "course_lib.grader.nbexchange.ExchangeReleaseFeedback"
c.ClearSolutions.code_stub = {"python": "# YOUR CODE HERE\\nraise NotImplementedError()"}
# Autograding (run by the instructor's server): a time limit on every cell, a deleted
# test cell is put back, unknown students are added. Errors are graded, not fatal:
# nbgrader's Execute always allows them (its allow_errors is not a config option, and
# setting it makes every nbgrader command warn "not recognized by `Execute`").
c.Execute.timeout = 120
c.Execute.interrupt_on_timeout = True
c.OverwriteCells.add_missing_cells = True
c.Autograde.create_student = True
# Feedback shows each test's outcome, never the hidden tests (tools/course/feedback.py,
# installed into the environment as the module course_feedback by tools.hub venv).
from course_feedback import RedactTests  # noqa: E402
from nbconvert.preprocessors import CSSHTMLHeaderPreprocessor  # noqa: E402
from nbgrader.preprocessors import GetGrades  # noqa: E402

c.GenerateFeedback.preprocessors = [GetGrades, RedactTests, CSSHTMLHeaderPreprocessor]
# Feedback typesets its math offline: MathJax 3 (tools/mathjax, the handouts' copy) is
# inlined into every feedback page by share/jupyter/course-feedback/base/mathjax.html.j2,
# which replaces nbconvert's macro that loads MathJax from a CDN (tools/hubsettings.py).
# The instructors' settings replace this list by course_lib.grader.config's, which keeps
# this folder after the Formgrader's own macro (MathJax 2 from the server: the
# Formgrader's script needs MathJax 2's API, and with this folder first it got MathJax 3).
import sys  # noqa: E402

import nbgrader  # noqa: E402

_feedback = os.path.join(sys.prefix, "share", "jupyter", "course-feedback")
if os.path.isdir(_feedback):
    c.HTMLExporter.extra_template_basedirs = [
        _feedback,
        os.path.join(os.path.dirname(nbgrader.__file__), "server_extensions", "formgrader",
                     "templates"),
    ]
"""

#: nbconvert's ``mathjax`` macro, offline: MathJax 3 (SVG output, no fonts to fetch, no
#: menu that would load more) in the page itself, for feedback opened anywhere.
MATHJAX_MACRO = """{%- macro mathjax(url="") -%}
<script>window.MathJax = {tex: {inlineMath: [["$", "$"], ["\\\\(", "\\\\)"]],
  displayMath: [["$$", "$$"], ["\\\\[", "\\\\]"]], processEscapes: true,
  processEnvironments: true}, options: {enableMenu: false}, svg: {fontCache: "global"}};
</script>
<script>{% raw %}@@MATHJAX@@{% endraw %}</script>
{%- endmacro %}
"""


#: JupyterHub forbids framing a single-user server's pages (frame-ancestors 'none'); the
#: Formgrader is a frame inside the instructor's JupyterLab, so their server allows frames
#: from its own origin. (HTML that a user serves from /files/ is sandboxed by Jupyter
#: Server, so another user's page cannot script such a frame.)
LAB_NOTIFICATIONS = {"fetchNews": "false", "checkForUpdates": False}
FRAMES = {"headers": {"Content-Security-Policy": "frame-ancestors 'self'"}}


#: The instructors' nbgrader settings: their course folder ``~/course``, configured by the
#: installed course_lib as ``make release`` configures a course folder
#: (:func:`course_lib.grader.config.configure`), and the grading kernel
#: (``{before}`` and ``{after}`` are filled in by :func:`write_settings`).
INSTRUCTOR_NBGRADER = """\
# Written by tools/hubsettings.py: an instructor's course folder is ~/course, set up by the
# installed course_lib exactly as `make release` sets up a course folder
# (course_lib.grader.config.configure): the Formgrader's autograde scores in its own
# trusted process from the values the test cells hand in (course_lib.grader.trusted,
# key ~/course/grading/trusted_key.json, written by `python -m tools.hub course`),
# stages each submission and writes its results atomically (course_lib.grader.hooks).
import os

c = get_config()  # noqa: F821
{before}
from course_lib.grader.config import configure  # noqa: E402

configure(c, os.path.expanduser("~/course"))
{after}"""

#: Autograding (the Formgrader's, an instructor's nbgrader) in the sandbox: before
#: configure(), the kernels' socket folder; after it, one socket prefix per process.
SANDBOX_BEFORE = """\
# Autograding runs the student's code in the bubblewrap sandbox of `make autograde`
# (course_lib.grader.sandbox, run as the module {module} of this environment): the
# kernelspec {kernel} of this environment. The sandbox has no network, so the kernel
# talks over Unix sockets, in a folder of the instructor's runtime folder that holds
# nothing else (the sandbox can write there) and that only they can enter: one folder
# a grading process (the sandbox binds it into the kernel, and a kernel that could see
# another's sockets, two submissions graded at once, could read the other's IOPub).
from jupyter_core.paths import jupyter_runtime_dir  # noqa: E402

from course_lib.grader.config import own_run_folder  # noqa: E402

_sockets = own_run_folder(os.path.join(jupyter_runtime_dir(), "{sockets}"))
os.environ["COURSE_KERNEL_RUN"] = _sockets
"""

SANDBOX_AFTER = """\
c.Execute.kernel_name = "{kernel}"
c.KernelManager.transport = "ipc"
c.KernelManager.ip = os.path.join(_sockets, "kernel")  # (the folder is this process's)
"""

NO_SANDBOX = """\
# NO SANDBOX: bubblewrap could not make one on this machine when tools.hub wrote this
# file, so autograding runs the student's code as the instructor (see README).
os.environ["COURSE_SANDBOX"] = "none"
"""


def _warn_no_sandbox() -> None:
    bar = "!" * 88
    print(
        f"{bar}\nWARNING: bubblewrap (bwrap) cannot make a sandbox on this machine, so "
        "autograding\nin the Formgrader runs the STUDENTS' CODE AS THE INSTRUCTOR: a hostile "
        "submission can\nread or delete the gradebook and the source notebooks. Install the "
        "Debian package\nbubblewrap (and allow unprivileged user namespaces), then run "
        f"`make hub` again.\n{bar}",
        file=sys.stderr,
        flush=True,
    )


def write_kernelspec(venv_dir: Path, bwrap: str | None = None) -> Path | None:
    """The kernelspec ``course-sandbox`` of the environment (its python runs the
    installed sandbox module), or none if ``bwrap`` is None. Returns its folder."""
    folder = venv_dir / "share" / "jupyter" / "kernels" / sandbox.KERNEL_NAME
    if bwrap is None:
        shutil.rmtree(folder, ignore_errors=True)
        return None
    spec = sandbox.kernelspec(ROOT)
    # -P: the launcher runs outside the sandbox in the submission's folder, which ``-m``
    # would put first on sys.path (a submitted course_sandbox.py ran as the instructor)
    spec["argv"] = [str(venv_dir / "bin" / "python"), "-P", "-m", SANDBOX_MODULE]
    spec["argv"] += ["-f", "{connection_file}"]
    spec["env"] = {}  # the module is installed: no checkout on the path
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "kernel.json").write_text(json.dumps(spec, indent=1) + "\n", encoding="utf-8")
    return folder


def write_settings(venv_dir: Path, bwrap: str | None) -> None:
    """nbgrader's course-wide settings into the single-user environment, and the
    instructors' extra config folder beside them: the hub puts it first on
    JUPYTER_CONFIG_PATH for members of the instructors' group only, which re-enables the
    Formgrader that the environment's own settings disable (and lock) for everyone."""
    etc = venv_dir / "etc" / "jupyter"
    etc.mkdir(parents=True, exist_ok=True)
    (etc / "nbgrader_config.py").write_text(NBGRADER_SETTINGS, encoding="utf-8")
    # The server's kernels over Unix sockets in the user's private runtime folder (their
    # paths come from the connection files there), not loopback TCP
    # ports: many servers starting kernels at once race for free ports ("Address already
    # in use", seen with 20 students at once), and no other user can reach a socket.
    server_json = etc / "jupyter_server_config.json"  # also holds jpserver_extensions
    server = json.loads(server_json.read_text()) if server_json.exists() else {}
    server.pop("KernelManager", None)  # not every kernel: nbgrader's autograde keeps TCP
    server.setdefault("ServerKernelManager", {})["transport"] = "ipc"
    server_json.write_text(json.dumps(server, indent=2) + "\n", encoding="utf-8")
    (etc / "jupyter_server_config.d" / "course-kernels.json").unlink(missing_ok=True)
    # JupyterLab asks nobody outside the hub for news or updates (every user's Lab)
    overrides = venv_dir / "share" / "jupyter" / "lab" / "settings"
    overrides.mkdir(parents=True, exist_ok=True)
    (overrides / "overrides.json").write_text(
        json.dumps({"@jupyterlab/apputils-extension:notification": LAB_NOTIFICATIONS}) + "\n",
        encoding="utf-8",
    )
    inst = venv_dir / "etc" / "jupyter-instructor"
    (inst / "labconfig").mkdir(parents=True, exist_ok=True)
    servers = {e: True for e in INSTRUCTOR_SERVER_EXTENSIONS}
    plugins = {p: False for p in INSTRUCTOR_LAB_PLUGINS}
    (inst / "jupyter_server_config.json").write_text(
        json.dumps({"ServerApp": {"jpserver_extensions": servers, "tornado_settings": FRAMES}})
        + "\n",
        encoding="utf-8",
    )
    (inst / "labconfig" / "page_config.json").write_text(
        json.dumps({"disabledExtensions": plugins}, indent=1) + "\n", encoding="utf-8"
    )
    _feedback_mathjax(venv_dir)
    if write_kernelspec(venv_dir, bwrap) is None:
        _warn_no_sandbox()
        before, after = NO_SANDBOX, ""
    else:
        print(f"autograding runs in the bubblewrap sandbox ({bwrap}, kernel {sandbox.KERNEL_NAME})")
        names = {
            "module": SANDBOX_MODULE,
            "kernel": sandbox.KERNEL_NAME,
            "sockets": SANDBOX_SOCKETS,
        }
        before, after = SANDBOX_BEFORE.format(**names), SANDBOX_AFTER.format(**names)
    text = INSTRUCTOR_NBGRADER.format(before=before, after=after)
    (inst / "nbgrader_config.py").write_text(text, encoding="utf-8")


def _feedback_mathjax(venv_dir: Path) -> Path | None:
    """The offline MathJax macro for feedback pages (see NBGRADER_SETTINGS), from the
    handouts' MathJax install (npm ci in tools/mathjax); none, with a warning, without npm."""
    from tools.handout_render import MathJaxMissing, ensure_mathjax

    folder = venv_dir / "share" / "jupyter" / "course-feedback" / "base"
    try:
        script = ensure_mathjax().parent / "node_modules" / "mathjax-full" / "es5" / "tex-svg.js"
        js = script.read_text(encoding="utf-8")
    except (MathJaxMissing, OSError, subprocess.CalledProcessError) as exc:
        print(f"WARNING: feedback math needs the network (MathJax from a CDN): {exc}")
        shutil.rmtree(folder.parent, ignore_errors=True)
        return None
    if "{% endraw" in js or "</script" in js.lower():
        raise RuntimeError(f"{script} cannot be inlined in a page")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "mathjax.html.j2").write_text(MATHJAX_MACRO.replace("@@MATHJAX@@", js), "utf-8")
    return folder / "mathjax.html.j2"


def _install_feedback(py: Path) -> None:
    """grading's modules into the environment: the feedback preprocessor
    (tools/course/feedback.py, for the course-wide nbgrader settings) as course_feedback
    and the sandbox launcher (tools/course/sandbox.py, the kernelspec course-sandbox's
    argv) as course_sandbox."""
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    shutil.copy(ROOT / "tools" / "course" / "feedback.py", Path(site) / "course_feedback.py")
    shutil.copy(ROOT / "tools" / "course" / "sandbox.py", Path(site) / f"{SANDBOX_MODULE}.py")
