"""A grading kernel that never comes up is the grading machine's fault, not the
student's: the submission is graded once more, and if the kernel fails again it is not
graded (``make autograde`` exits non-zero naming it and the real reason), never scored 0
from a kernel that was not there, and never with a masking error.

Before the fix, CappedExecute's kernel start (course_lib/grader/outputs.py) deleted its
client factory from ``self.km`` in a ``finally``, after nbclient had dropped ``self.km``
on the failure: "AttributeError: 'NoneType' object has no attribute 'client'" replaced
nbclient's "Kernel didn't respond", and autograde did not try again (seen under load: 4
submissions of one run scored 0 that way)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tools.course import sandbox, submissions
from tools.nbtools import ROOT

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group("grading-kernel-start")]

A = "00_fixture"


def test_a_kernel_that_never_starts_is_retried_then_not_graded(fixture_release):
    with fixture_release.copied("kernel-start") as course:
        submissions.submit(course, "full", A, submissions.solved(course, A))
        config = course / "nbgrader_config.py"
        # a kernel that exits at once (an option it refuses): nbclient's wait_for_ready
        # says "Kernel died before replying to kernel_info"
        config.write_text(
            config.read_text() + "\nc.Execute.extra_arguments = ['--no-such-flag=1']\n"
        )
        env = dict(os.environ) | fixture_release.env(timeout=8)
        env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env["PATH"]
        cmd = [sys.executable, "-m", "tools.course", "autograde", str(course)]
        if sandbox.available() is None:
            cmd.append("--no-sandbox")
        run = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        said = run.stdout + run.stderr
        assert run.returncode != 0, said  # not graded: the run says so
        assert "full" in said and ("didn't respond" in said or "Kernel died" in said), (
            said
        )  # the real reason, named
        assert "'NoneType' object has no attribute 'client'" not in said, said
        assert "grading it once more" in said, said  # the machine's fault: tried again
        assert "NOT GRADED full/00_fixture" in said, said  # named at the end of the run
