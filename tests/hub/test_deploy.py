"""The large-class deployment on paper (hub/k8s/values.yaml, hub/Dockerfile), and the
single-user environment's package list: checked here, without Kubernetes or Docker."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import hubharness
import pytest
import yaml

import tools.hub as hubtool

ROOT = Path(__file__).resolve().parents[2]
VALUES = ROOT / "hub" / "k8s" / "values.yaml"
DOCKERFILE = ROOT / "hub" / "Dockerfile"
PIN = re.compile(r"^([A-Za-z0-9_.\-\[\]]+)==([^\s;#]+)")


def pins(path: Path, python: Path | None = None) -> dict[str, str]:
    """The ``==`` pins of a requirement file; with ``python``, only the lines whose
    environment marker holds for that interpreter (the lock pins some packages per
    Python version, e.g. ``soupsieve==2.10; python_full_version < "3.11.5"``)."""
    env = None
    if python is not None:
        from packaging.markers import default_environment

        version = subprocess.run(
            [str(python), "-c", "import platform; print(platform.python_version())"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
        env = dict(default_environment(), python_full_version=version,
                   python_version=".".join(version.split(".")[:2]))  # fmt: skip
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        m = PIN.match(line)
        assert m, f"{path.name}: not pinned with ==: {line!r}"
        if env is not None and ";" in line:
            from packaging.markers import Marker

            if not Marker(line.split(";", 1)[1]).evaluate(env):
                continue
        out[re.sub(r"[-_.]+", "-", m.group(1)).lower()] = m.group(2)
    return out


def dockerfile_env() -> dict[str, str]:
    text = DOCKERFILE.read_text().replace("\\\n", " ")
    env = {}
    for line in text.splitlines():
        if line.startswith("ENV "):
            env.update(re.findall(r"(\w+)=(\S+)", line))
    return env


def test_values_yaml_parses_and_matches_the_course():
    v = yaml.safe_load(VALUES.read_text())
    su = v["singleuser"]
    assert su["cmd"] == "jupyterhub-singleuser" and su["defaultUrl"] == "/lab"
    assert su["image"]["name"] and str(su["image"]["tag"])
    assert str(hubtool.EXCHANGE) == su["extraEnv"]["NBGRADER_EXCHANGE"]
    # a student's pod sees the release and the feedback, read-only, never inbound/
    mounts = [m for m in su["storage"]["extraVolumeMounts"] if m["name"] == "exchange"]
    course = hubtool.EXCHANGE / hubtool.COURSE_ID
    assert {m["mountPath"] for m in mounts} == {str(course / "outbound"), str(course / "feedback")}
    assert all(m["readOnly"] is True and "inbound" not in m["subPath"] for m in mounts)
    # the hub's pod holds the whole exchange and runs the exchange service
    hub_mounts = {m["name"]: m["mountPath"] for m in v["hub"]["extraVolumeMounts"]}
    assert hub_mounts["exchange"] == str(hubtool.EXCHANGE)
    assert "exchange_service.py" in v["hub"]["extraConfig"]["01-exchange"]
    assert su["extraEnv"]["COURSE_EXCHANGE_URL"].endswith(":8003")
    # the service is not root there (the chart's hub runs as uid 1000): it can give a
    # submission to the instructors' gid only as a member of that group
    gid = re.search(r'"COURSE_INSTRUCTORS": "(\d+)"', v["hub"]["extraConfig"]["01-exchange"])
    assert gid and int(gid.group(1)) in v["hub"]["podSecurityContext"]["supplementalGroups"]
    assert "runAsUser" not in v["hub"].get("containerSecurityContext", {})  # not made root
    # the hook pulls the students' repository, never the workbook's own
    hook = su["lifecycleHooks"]["postStart"]["exec"]["command"]
    assert hook[0] == "gitpuller" and "students" in hook[1] and "workbook" not in hook[1]
    assert su["extraEnv"]["COURSE_ID"] == hubtool.COURSE_ID
    cfg = v["hub"]["config"]
    assert cfg["Authenticator"]["admin_users"] == []
    assert set(cfg["GenericOAuthenticator"]["allowed_groups"]) == {
        hubtool.STUDENTS,
        hubtool.INSTRUCTORS,
    }
    assert v["hub"]["loadRoles"]["user"]["scopes"] == ["self"]
    for name, code in v["hub"]["extraConfig"].items():
        ast.parse(code, filename=f"values.yaml extraConfig {name}")
    # the instructors' settings path the hook names is where tools.hub writes them
    venv = Path(dockerfile_env()["HUB_VENV"])
    assert str(venv / "etc" / "jupyter-instructor") in v["hub"]["extraConfig"]["00-course"]
    assert v["cull"]["enabled"] is True


def test_the_image_is_made_by_tools_hub_venv_only():
    text = DOCKERFILE.read_text()
    joined = text.replace("\\\n", " ")
    runs = " ".join(line[4:] for line in joined.splitlines() if line.startswith("RUN "))
    assert "-m tools.hub venv" in runs
    assert not re.search(r"\bpip\b|\bconda\b|\bmamba\b", runs), (
        "the image installs Python packages only via tools.hub"
    )
    assert re.search(r"^FROM python:3\.11", text, flags=re.M)  # the lock is for Python 3.11
    assert 'CMD ["jupyterhub-singleuser"]' in text


def test_tools_hub_venv_installs_exactly_the_runtime_lock_hub_pins_and_the_wheel(
    tmp_path, monkeypatch
):
    calls: list[list[str]] = []
    monkeypatch.setattr(hubtool, "VENV", tmp_path / "venv")
    monkeypatch.setattr(hubtool, "STATE", tmp_path)
    monkeypatch.setattr(hubtool, "_grant_traverse", lambda p: None)

    def run(cmd, **kw):
        calls.append([str(c) for c in cmd])
        if cmd[1:3] == ["-m", "venv"]:
            Path(cmd[3]).mkdir(parents=True)

    monkeypatch.setattr(hubtool, "run", run)
    monkeypatch.setattr(hubtool, "write_settings", lambda *a, **k: None)
    monkeypatch.setattr(hubtool, "_install_feedback", lambda py: None)
    hubtool.venv()
    installs = [c for c in calls if c[1:4] == ["-m", "pip", "install"]]
    reqs = [c[i + 1] for c in installs for i, a in enumerate(c) if a == "-r"]
    assert reqs == [str(p) for p in hubtool.requirement_files()]
    others = [c for c in installs if "-r" not in c and "pip==26.3" not in c]
    assert len(others) == 1 and "--no-deps" in others[0]  # the course_lib wheel, nothing else
    runtime = ROOT / "requirements-runtime.txt"
    assert hubtool.requirement_files()[0] == (
        runtime if runtime.exists() else ROOT / "requirements-lock.txt"
    )
    locked = pins(hubtool.requirement_files()[0])
    extra = pins(hubtool.requirement_files()[1])
    clash = {k for k in extra if k in locked and locked[k] != extra[k]}
    assert not clash, f"hub/requirements-hub.txt pins differently from the lock: {sorted(clash)}"


def test_the_built_environment_holds_the_locked_versions(request):
    """What build/hub/venv has installed is the lock and the hub's pins (nothing else,
    nothing at another version) and course_lib."""
    py = hubtool.VENV / "bin" / "python"
    if not (hubtool.VENV / ".hub-installed").exists() and hubharness.skip_reason() is None:
        request.getfixturevalue("hub")  # `make hub-test`: the hub fixture builds it
    if not (hubtool.VENV / ".hub-installed").exists():
        pytest.skip(f"{hubtool.VENV} not built (python -m tools.hub venv)")
    frozen = subprocess.run(
        [str(py), "-m", "pip", "freeze", "--all"], capture_output=True, text=True, check=True
    )
    have = {}
    for line in frozen.stdout.splitlines():
        m = PIN.match(line)
        if m:
            have[re.sub(r"[-_.]+", "-", m.group(1)).lower()] = m.group(2)
        elif " @ " in line:
            have[re.sub(r"[-_.]+", "-", line.split(" @ ")[0]).lower()] = "direct"
    want = {}
    for f in hubtool.requirement_files():
        want.update(pins(f, py))  # the pins for the environment's Python
    assert "course-lib" in have
    wrong = {k: (want[k], have.get(k)) for k in want if have.get(k) != want[k]}
    assert not wrong, f"not at the locked version: {wrong}"
    # pip and setuptools: what `python3.11 -m venv` itself installs (ensurepip)
    unlocked = set(have) - set(want) - {"course-lib", "pip", "setuptools"}
    assert not unlocked, f"installed but in no lock: {sorted(unlocked)}"


def test_the_hub_config_compiles():
    compile((ROOT / "hub" / "jupyterhub_config.py").read_text(), "jupyterhub_config.py", "exec")
    assert sys.version_info >= (3, 11)


@pytest.mark.parametrize("bwrap", [None, "/usr/bin/bwrap"])
def test_instructors_grade_in_the_sandbox_only_where_bwrap_works(
    tmp_path, monkeypatch, capsys, bwrap
):
    """The instructors' settings name the sandbox kernel where bwrap can make a sandbox;
    elsewhere they grade as before, and tools.hub says so loudly."""
    import json

    from traitlets.config import Config

    monkeypatch.setattr(hubtool, "sandbox_available", lambda: bwrap)
    venv = tmp_path / "venv"
    hubtool.write_settings(venv)
    text = (venv / "etc" / "jupyter-instructor" / "nbgrader_config.py").read_text()
    spec = venv / "share" / "jupyter" / "kernels" / "course-sandbox" / "kernel.json"
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    # the settings run course_lib.grader.config.configure, as in the instructor's server:
    # its environment variables and nbgrader hooks stay inside this test
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("NBGRADER_EXCHANGE", str(tmp_path / "exchange"))
    for var in ("COURSE_SANDBOX", "COURSE_KERNEL_RUN", "COURSE_MPL_CACHE", "JUPYTER_PATH"):
        monkeypatch.setenv(var, "")
        monkeypatch.delenv(var)  # restored (removed or reset) after the test
    hooked = []
    monkeypatch.setattr("course_lib.grader.hooks.install", lambda: hooked.append(True))
    c = Config()
    exec(compile(text, "nbgrader_config.py", "exec"), {"get_config": lambda: c})
    assert c.CourseDirectory.root.endswith("/course")
    # the course folder is set up as `make release` sets one up: the trusted scorer
    # (course_lib.grader.trusted, the key that `tools.hub course` writes) and the hooks
    from course_lib.grader import trusted

    assert trusted.TrustedGrades in c.Autograde.autograde_preprocessors
    assert c.TrustedGrades.key_file == str(tmp_path / "home" / "course" / "grading" /
                                           "trusted_key.json")  # fmt: skip
    assert hooked == [True]
    sockets = tmp_path / "runtime" / hubtool.SANDBOX_SOCKETS
    err = capsys.readouterr().err
    if bwrap is None:
        assert "kernel_name" not in c.Execute and "NO SANDBOX" in text
        assert not spec.exists() and not sockets.exists()
        assert "WARNING" in err and "AS THE INSTRUCTOR" in err
    else:
        assert c.Execute.kernel_name == "course-sandbox" and c.KernelManager.transport == "ipc"
        # a folder of its own a grading process (no kernel sees another's sockets)
        assert c.KernelManager.ip == str(sockets / str(os.getpid()) / "kernel")
        assert sockets.is_dir() and (sockets.stat().st_mode & 0o777) == 0o700
        assert (sockets / str(os.getpid())).stat().st_mode & 0o777 == 0o700
        argv = json.loads(spec.read_text())["argv"]
        assert argv == [str(venv / "bin" / "python"), "-P", "-m", hubtool.SANDBOX_MODULE, "-f",
                        "{connection_file}"]  # fmt: skip
        assert "WARNING" not in err
    # every user's (the students') settings keep the ordinary kernel
    assert "kernel_name" not in (venv / "etc" / "jupyter" / "nbgrader_config.py").read_text()
