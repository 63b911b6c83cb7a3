"""The student key ``data/answers_check.json``: salted hashes of the quantised plain key.

``python -m tools.course key`` rebuilds it from ``data/answers.toml`` (run it after
changing the key; a test fails while it is stale). Each entry carries its acceptance
rule: ``rtol`` as the plain key states it (``x = { value = ..., rtol = ... }``, default
``course_lib.answers.DEFAULT_RTOL``) and a zero floor, the larger of the entry's
``atol`` and the largest literal ``atol=`` that a notebook's ``verify`` of it uses.
"""

from __future__ import annotations

import ast
import json
import tomllib
from pathlib import Path

from course_lib.answers import entry_rule, quantised_hashes

from ..nbtools import ROOT, notebooks, read
from . import cells

PLAIN_KEY = ROOT / "data" / "answers.toml"
STUDENT_KEY = ROOT / "data" / "answers_check.json"


def verify_atols(paths: list[Path] | None = None) -> dict[tuple[str, str], float]:
    """Largest literal ``atol`` of every verify (or check) call in the notebooks."""
    out: dict[tuple[str, str], float] = {}
    for path in paths if paths is not None else notebooks():
        for cell in read(path).cells:
            if cell.cell_type != "code":
                continue
            try:
                tree = ast.parse(cells.python_text(cell.source))
            except SyntaxError:
                continue
            for node in ast.walk(tree):
                if not isinstance(node, ast.Call):
                    continue
                f = node.func
                fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
                if fname not in ("verify", "check") or len(node.args) < 2:
                    continue
                try:
                    problem, name = (ast.literal_eval(a) for a in node.args[:2])
                    atol = next(
                        (ast.literal_eval(k.value) for k in node.keywords if k.arg == "atol"), 0.0
                    )
                except ValueError:
                    continue
                if isinstance(problem, str) and isinstance(name, str):
                    key = (problem, name)
                    out[key] = max(out.get(key, 0.0), float(atol))
    return out


def _hashed(problem: str, name: str, raw, atols: dict[tuple[str, str], float]) -> dict:
    rtol, atol = entry_rule(raw)
    atol = max(atol, atols.get((problem, name), 0.0))
    return quantised_hashes(problem, name, raw, atol, rtol)


def student_key(plain: dict, atols: dict[tuple[str, str], float]) -> dict:
    entries = {
        problem: {name: _hashed(problem, name, raw, atols) for name, raw in table.items()}
        for problem, table in plain.items()
    }
    return {
        "format": "course_lib student key 2: salted SHA-256 of grid cells and each rule, no values",
        "entries": entries,
    }


def render(plain_path: Path = PLAIN_KEY, paths: list[Path] | None = None) -> str:
    plain = tomllib.loads(plain_path.read_text(encoding="utf-8"))
    return json.dumps(student_key(plain, verify_atols(paths)), indent=0, sort_keys=True) + "\n"


def build(plain_path: Path = PLAIN_KEY, target: Path = STUDENT_KEY) -> Path:
    target.write_text(render(plain_path), encoding="utf-8")
    return target
