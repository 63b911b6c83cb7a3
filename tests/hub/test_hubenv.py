"""The hub's environment build (tools.hubenv through ``tools.hub venv``): a changed lock
gets a fresh environment, and an interrupted build is never reused. No pip runs here:
the commands are recorded, and the fake ``python -m venv`` and ``pip install`` leave
files as the real ones would, or stop half-way as an interrupted one does."""

from __future__ import annotations

from pathlib import Path

import pytest

import tools.hub as hubtool
from tools import hubenv


class Interrupted(KeyboardInterrupt):
    """What a Ctrl-C or a killed job does to a build."""


class FakeBuild:
    """``run`` for tools.hub: records each command; ``stop_at`` names the step (``locks``
    or ``wheel``) at which the next build is interrupted, after writing half its files."""

    def __init__(self) -> None:
        self.calls: list[list[str]] = []
        self.stop_at: str | None = None

    def __call__(self, cmd, **kw) -> None:
        cmd = [str(c) for c in cmd]
        self.calls.append(cmd)
        if cmd[1:3] == ["-m", "venv"]:
            Path(cmd[3], "bin").mkdir(parents=True)
            Path(cmd[3], "bin", "python").write_text("")
        elif "-r" in cmd:  # the locks: a package half-copied, then maybe interrupted
            env = Path(cmd[0]).parent.parent
            (env / "half-installed-package").write_text("")
            if self.stop_at == "locks":
                self.stop_at = None
                raise Interrupted
        elif "--force-reinstall" in cmd and self.stop_at == "wheel":
            self.stop_at = None
            raise Interrupted

    def steps(self) -> list[str]:
        """Which steps the commands since the last call were, in order."""
        out = []
        for c in self.calls:
            if c[1:3] == ["-m", "venv"]:
                out.append("venv")
            elif "-r" in c:
                out.append("locks")
            elif "--force-reinstall" in c:
                out.append("wheel")
        self.calls.clear()
        return out


@pytest.fixture
def build(tmp_path, monkeypatch) -> FakeBuild:
    fake = FakeBuild()
    lock = tmp_path / "requirements-runtime.txt"
    lock.write_text("numpy==2.3.4\n")
    monkeypatch.setattr(hubtool, "VENV", tmp_path / "hub" / "venv")
    monkeypatch.setattr(hubtool, "requirement_files", lambda: [lock])
    monkeypatch.setattr(hubtool, "_grant_traverse", lambda p: None)
    monkeypatch.setattr(hubtool, "run", fake)
    monkeypatch.setattr(hubtool, "write_settings", lambda *a, **k: None)
    monkeypatch.setattr(hubtool, "_install_feedback", lambda py: None)
    return fake


def test_an_interrupted_lock_install_is_never_reused(build, tmp_path):
    venv = hubtool.VENV
    build.stop_at = "locks"
    with pytest.raises(Interrupted):
        hubtool.venv()
    assert build.steps() == ["venv", "locks"]  # stopped in the lock's pip install
    half = next(hubenv.envs_dir(venv).iterdir())
    assert (half / "half-installed-package").exists()
    assert not venv.exists() and not hubtool._up_to_date()  # nothing points at it
    # the next build (make hub, the hub tests' fixture) starts that environment afresh
    (half / "left-by-the-interrupted-build").write_text("")
    hubtool.venv()
    assert build.steps() == ["venv", "locks", "wheel"]
    assert venv.is_symlink() and venv.resolve() == half.resolve()
    assert not (half / "left-by-the-interrupted-build").exists()
    assert hubtool._up_to_date()
    hubtool.venv()  # complete: the locked environment is reused, the wheel reinstalled
    assert build.steps() == ["wheel"]


def test_an_interrupted_wheel_step_is_redone_on_the_same_locked_environment(build):
    hubtool.venv()
    env = hubtool.VENV.resolve()
    build.steps()
    build.stop_at = "wheel"
    with pytest.raises(Interrupted):
        hubtool.venv()
    assert not hubtool._up_to_date()  # make hub would build again, not start on it
    build.steps()
    hubtool.venv()
    assert build.steps() == ["wheel"] and hubtool.VENV.resolve() == env
    assert hubtool._up_to_date()


def test_a_changed_lock_gets_a_fresh_environment_and_the_old_one_goes(build, tmp_path):
    lock = hubtool.requirement_files()[0]
    hubtool.venv()
    first = hubtool.VENV.resolve()
    build.steps()
    for version in ("2.3.5", "2.3.6"):
        lock.write_text(f"numpy=={version}\n")
        assert not hubtool._up_to_date()  # the start of `make hub` notices
        hubtool.venv()
        assert build.steps() == ["venv", "locks", "wheel"]
        assert hubtool.VENV.resolve() != first and hubtool._up_to_date()
    kept = sorted(p.name for p in hubenv.envs_dir(hubtool.VENV).iterdir())
    assert len(kept) == 2 and first.name not in kept  # current and previous only


def test_an_environment_of_the_old_layout_is_replaced(build):
    old = hubtool.VENV
    (old / "bin").mkdir(parents=True)
    (old / ".hub-installed").write_text(hubtool._inputs_digest() + "\n")
    hubtool.venv()
    assert old.is_symlink() and (old / hubenv.LOCKS_STAMP).is_file()


@pytest.mark.parametrize("changed", ["README.md", "tools/hubsettings.py", "course_lib/cables.py"])
def test_what_goes_into_the_wheel_or_the_settings_rebuilds_them(tmp_path, monkeypatch, changed):
    """The wheel carries the README as its metadata (a stale one kept a README that the
    students' repository scan refused) and tools/hubsettings writes the environment's
    settings: a change to either makes the environment out of date."""
    import shutil

    root = tmp_path / "root"
    for rel in ["pyproject.toml", "README.md", "tools/hubsettings.py", "course_lib/cables.py"]:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(hubtool.ROOT / rel, root / rel)
    monkeypatch.setattr(hubtool, "ROOT", root)
    monkeypatch.setattr(hubtool, "requirement_files", lambda: [])
    before = hubtool._inputs_digest()
    with open(root / changed, "a") as fh:
        fh.write("\n# changed\n")
    assert hubtool._inputs_digest() != before
