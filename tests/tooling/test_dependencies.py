"""Every third-party module that course_lib imports (outside course_lib.grader, the
instructor's side, which runs in the development lock) is a declared dependency of the
wheel and is pinned in the students' runtime lock.

A student's environment (Binder, the class hub) installs requirements-runtime.txt and the
wheel; a module that only the development lock brings works in make test and fails on
every student's machine (networkx did: the hub's own nbgrader validate failed on it).
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

from tools import lockcheck

ROOT = Path(__file__).resolve().parents[2]
STUDENT_SIDE = [p for p in (ROOT / "course_lib").rglob("*.py") if "grader" not in p.parts]


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~;\[ ]", requirement.strip(), maxsplit=1)[0].lower().replace("_", "-")


def third_party_imports(files: list[Path]) -> dict[str, set[str]]:
    """Top-level module name -> the files importing it, for modules outside the stdlib."""
    found: dict[str, set[str]] = {}
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top not in sys.stdlib_module_names and top != "course_lib":
                    found.setdefault(top, set()).add(path.relative_to(ROOT).as_posix())
    return found


def test_the_scan_sees_the_imports_it_must_check():
    imports = third_party_imports(STUDENT_SIDE)
    assert {"numpy", "scipy", "control", "networkx"} <= set(imports)


def test_every_import_is_declared_and_pinned_for_students():
    declared = {
        _name(r)
        for r in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    }
    runtime = {
        _name(p)
        for v in lockcheck.VERSIONS
        for p in lockcheck.pins_for(ROOT / "requirements-runtime.txt", v)
    }
    dists = packages_distributions()
    missing = []
    for module, files in sorted(third_party_imports(STUDENT_SIDE).items()):
        names = {d.lower().replace("_", "-") for d in dists.get(module, [module])}
        if not names & declared:
            missing.append(
                f"{module} (imported by {sorted(files)[0]}) is not in pyproject's dependencies"
            )
        if not names & runtime:
            missing.append(f"{module} (imported by {sorted(files)[0]}) is not in the runtime lock")
    assert not missing, "\n".join(missing)
