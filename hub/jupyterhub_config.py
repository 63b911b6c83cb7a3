"""JupyterHub for one machine: the workbook's class on a department server.

* JupyterHub from PyPI, configurable-http-proxy from npm (``hub/node_modules``);
* real system users (PAM), each server started as that user by ``LocalProcessSpawner``;
  members of the group ``COURSE_INSTRUCTORS`` see the Formgrader, students do not;
* the single-user environment is ``HUB_VENV`` (made by ``python -m tools.hub venv`` from
  the runtime lock and the course_lib wheel), with nbgrader's course-wide settings and
  the exchange ``/srv/nbgrader/exchange`` (``NBGRADER_EXCHANGE``) in its ``etc/jupyter``.

Everything machine-specific comes from the environment that ``tools.hub`` sets; the
defaults serve http://127.0.0.1:8000 only.
"""

import os
from pathlib import Path

c = get_config()  # type: ignore[name-defined]  # noqa: F821 - injected by JupyterHub

HERE = Path(__file__).resolve().parent
STATE = Path(os.environ.get("HUB_STATE", HERE.parent / "build" / "hub"))
VENV = Path(os.environ.get("HUB_VENV", STATE / "venv"))
STUDENTS = os.environ.get("COURSE_STUDENTS", "course-students")
INSTRUCTORS = os.environ.get("COURSE_INSTRUCTORS", "course-instructors")

c.JupyterHub.ip = os.environ.get("HUB_IP", "127.0.0.1")
PORT = int(os.environ.get("HUB_PORT", "8000"))
c.JupyterHub.port = PORT
c.JupyterHub.hub_ip = "127.0.0.1"
# The proxy's API and the hub's own port next to the public one (8001, 8002 by default),
# so that a second hub on this machine (the tests' own) does not collide with it.
c.ConfigurableHTTPProxy.api_url = f"http://127.0.0.1:{PORT + 1}"
c.JupyterHub.hub_port = PORT + 2
c.JupyterHub.db_url = f"sqlite:///{STATE / 'jupyterhub.sqlite'}"
c.JupyterHub.cookie_secret_file = str(STATE / "jupyterhub_cookie_secret")
c.JupyterHub.pid_file = str(STATE / "jupyterhub.pid")
c.ConfigurableHTTPProxy.command = [str(HERE / "node_modules" / ".bin" / "configurable-http-proxy")]
c.ConfigurableHTTPProxy.pid_file = str(STATE / "proxy.pid")

# Who may log in: real system users in the course's groups; instructors are not hub
# admins by default either (HUB_ADMINS, comma-separated, names the admins).
c.JupyterHub.authenticator_class = "pam"
c.PAMAuthenticator.allowed_groups = {STUDENTS, INSTRUCTORS}
c.Authenticator.admin_users = {u for u in os.environ.get("HUB_ADMINS", "").split(",") if u}
c.PAMAuthenticator.open_sessions = False

# Each user's server runs as that user, from the course environment, in their home.
c.JupyterHub.spawner_class = "jupyterhub.spawner.LocalProcessSpawner"
c.Spawner.cmd = [str(VENV / "bin" / "jupyterhub-singleuser")]
c.Spawner.default_url = "/lab"
c.Spawner.notebook_dir = "~"
c.Spawner.environment = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    # The user's ~/.jupyter before the environment's etc/jupyter, for every user
    # (jupyter_core prefers a venv's own config only for the venv's owner, root).
    "JUPYTER_PREFER_ENV_PATH": "0",
    # nbgrader's course and exchange (read by the course-wide nbgrader_config.py)
    "COURSE_ID": os.environ.get("COURSE_ID", "marine-control"),
    "NBGRADER_EXCHANGE": os.environ.get("NBGRADER_EXCHANGE", "/srv/nbgrader/exchange"),
    "PATH": f"{VENV / 'bin'}:/usr/local/bin:/usr/bin:/bin",
    # the exchange service (below): the only way a submission reaches inbound/
    "COURSE_EXCHANGE_URL": f"http://127.0.0.1:{PORT + 3}",
}
# Generous on a shared machine; the load benchmark raises it (20 servers at once, 2 cores).
c.Spawner.start_timeout = int(os.environ.get("HUB_START_TIMEOUT", "120"))
c.Spawner.http_timeout = int(os.environ.get("HUB_START_TIMEOUT", "120"))


def instructor_config(spawner):
    """Members of the instructors' group get the Formgrader: their server reads the
    environment's instructor settings first (etc/jupyter-instructor, by tools.hub)."""
    import grp
    import pwd

    name = spawner.user.name
    try:
        groups = {g.gr_name for g in grp.getgrall() if name in g.gr_mem}
        groups.add(grp.getgrgid(pwd.getpwnam(name).pw_gid).gr_name)
    except KeyError:
        groups = set()
    env = {k: v for k, v in spawner.environment.items() if k != "JUPYTER_CONFIG_PATH"}
    if INSTRUCTORS in groups:
        env["JUPYTER_CONFIG_PATH"] = str(VENV / "etc" / "jupyter-instructor")
    spawner.environment = env


c.Spawner.pre_spawn_hook = instructor_config
# The exchange service (hub/exchange_service.py), run by the hub as root: it alone writes
# the exchange's inbound/, each submission attributed to the hub user whose token sent it
# and timed by its own clock (course_lib.grader.exchange). It listens on 127.0.0.1 only.
c.JupyterHub.services = [
    {
        "name": "course-exchange",
        "url": f"http://127.0.0.1:{PORT + 3}",
        "command": [str(VENV / "bin" / "python"), str(HERE / "exchange_service.py")],
        "environment": {
            "COURSE_ID": os.environ.get("COURSE_ID", "marine-control"),
            "NBGRADER_EXCHANGE": os.environ.get("NBGRADER_EXCHANGE", "/srv/nbgrader/exchange"),
            "COURSE_INSTRUCTORS": INSTRUCTORS,
            "COURSE_EXCHANGE_PORT": str(PORT + 3),
            "PATH": f"{VENV / 'bin'}:/usr/bin:/bin",
        },
        "display": False,
    }
]
# A student's server is theirs alone: no sharing, no access for other users.
c.JupyterHub.load_roles = [
    {"name": "user", "scopes": ["self"]},
]
