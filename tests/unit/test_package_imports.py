"""``import course_lib`` is lazy (PEP 562) and still gives what notebooks write after it.

Run in fresh interpreters: in this process the submodules are imported already.
"""

from __future__ import annotations

import subprocess
import sys

import pytest


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_submodules_are_attributes_after_a_bare_import():
    # 01 writes course_lib.answers.verify_method(...) after `import course_lib` (make test
    # caught it failing when the package's imports became lazy)
    r = _run(
        "import course_lib\n"
        "print(course_lib.answers.verify_method.__name__, course_lib.cables.__name__)"
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["verify_method", "course_lib.cables"]


def test_the_package_costs_no_numpy_until_a_name_is_used():
    r = _run(
        "import sys, course_lib, course_lib.grader.state\n"
        "print('numpy' in sys.modules)\n"
        "course_lib.check\n"
        "print('numpy' in sys.modules)"
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "True"]


@pytest.mark.parametrize("name", ["no_such_module", "__wrapped__"])
def test_an_unknown_name_is_an_attribute_error(name):
    r = _run(f"import course_lib\ngetattr(course_lib, {name!r})")
    assert "AttributeError" in r.stderr and "has no attribute" in r.stderr, r.stderr
