"""Per-student variants, the instructor's side (issue 25): keys, claims, sampling, secret.

``course_lib.variants`` (in the student wheel) declares, draws and applies variants; this
package (not in the wheel) computes their keys and checks the notebooks' claims:

* :func:`student_variant` - a student's valid variant: the first attempt of
  ``course_lib.variants.draw`` whose data keep every claim of the notebook, with its key;
* :func:`sample` - the rejection rate of each claim over many draws;
* :func:`release_files` - each roster student's variant file (given data, hashed key);
* :func:`course_secret` - the course secret in ``COURSE_DIR/grading/variant_secret``
  (made with mode 0600 on first use);
* :func:`release_course` - at release, for every roster student: the variant file to
  deliver (``COURSE_DIR/variants/<student>/<assignment>.variant.json``: given data,
  hashed key) and the instructor's variant key
  (``COURSE_DIR/grading/variants/<assignment>/<student>.json``: the plain key with its
  rules, which the trusted grader reads with the installed course_lib alone);
* :func:`class_table` - student, attempt and given data of every released variant.

Examples
--------
>>> v = student_variant(b"course secret", "04_cables", "ann")
>>> v.key["P20"]["unloads"], failed(v)
(True, [])
>>> k0 = key_of(variant_zero("04_cables"))["P20"]["T_dyn_top"]
>>> abs(k0 / expected("P20", "T_dyn_top") - 1) < 1e-8
True
"""

from __future__ import annotations

import os
import secrets
import sys
from dataclasses import replace
from pathlib import Path
from types import ModuleType
from typing import Any

from course_lib.answers import expected, load_key
from course_lib.data import load_data
from course_lib.variants import (
    ASSIGNMENT_DATA,
    SUFFIX,
    Variant,
    active_variant,
    draw,
    given_lines,
    variant_zero,
    write_variant_file,
)

from . import cables, dynamics, formation, hydro, lqg_ltr, nyquist, ship_steering, submarine

__all__ = [
    "MODULES",
    "check_key_of",
    "class_table",
    "delivery_path",
    "plain_key_of",
    "release_course",
    "release_files",
    "roster",
    "course_secret",
    "data_of",
    "expected",
    "failed",
    "given_lines",
    "key_lines",
    "key_of",
    "sample",
    "student_variant",
    "variant_zero",
]

#: The instructor-side module (``key``, ``CLAIMS``, ``failed_claims``) of each assignment.
MODULES: dict[str, ModuleType] = {
    m.STEM: m for m in (dynamics, hydro, submarine, cables, ship_steering, nyquist, lqg_ltr)
}
MODULES[formation.STEM] = formation  # 08 (var08)
MAX_ATTEMPTS = 1000


def data_of(variant: Variant) -> dict[str, Any]:
    """The data tables the notebook reads under ``variant``: the tables of every data file
    of its assignment (:data:`course_lib.variants.ASSIGNMENT_DATA`), in one dict.

    Raises
    ------
    ValueError
        If two data files of the assignment have a table of the same name (the key
        functions name tables, not files).

    Examples
    --------
    >>> sorted(data_of(variant_zero("04_cables")))
    ['P20', 'P21', 'assumed', 'cable']
    """
    tables: dict[str, Any] = {}
    with active_variant(replace(variant, key={})):
        for file in ASSIGNMENT_DATA[variant.assignment]:
            own = load_data(file)
            both = sorted(set(tables) & set(own))
            if both:
                raise ValueError(
                    f"{variant.assignment}: data file {file!r} repeats the tables {both} "
                    f"of {list(ASSIGNMENT_DATA[variant.assignment])}"
                )
            tables.update(own)
    return tables


def key_of(variant: Variant) -> dict[str, dict[str, Any]]:
    """The key of ``variant``, computed by its assignment's key functions."""
    return MODULES[variant.assignment].key(data_of(variant))


def key_lines(key: dict[str, dict[str, Any]]) -> list[str]:
    """``[P20] T_dyn_top = 132331`` for every entry of a variant's key (numbers ``:g``;
    ``answers.toml`` gives a key entry's unit in a comment only, so none is shown).

    Examples
    --------
    >>> key_lines({"P20": {"T_dyn_top": 132331.2, "unloads": True, "w": [1.5, 2.0]}})
    ['[P20] T_dyn_top = 132331', '[P20] unloads = True', '[P20] w = [1.5, 2]']
    >>> key_lines({"P23": {"eig": {"re": [-1.5, 0.0], "im": [2.0, 0.0]}}})
    ['[P23] eig = [-1.5+2j, 0+0j]']
    """

    def text(value: Any) -> str:
        if isinstance(value, dict) and set(value) == {"re", "im"}:  # complex, as answers.toml
            return text([complex(r, i) for r, i in zip(value["re"], value["im"], strict=True)])
        if isinstance(value, complex):
            return f"{value:g}"
        if isinstance(value, bool) or not isinstance(value, int | float | list | tuple):
            return str(value)
        if isinstance(value, list | tuple):
            return "[" + ", ".join(text(v) for v in value) + "]"
        return f"{value:g}"

    return [f"[{p}] {n} = {text(v)}" for p, table in key.items() for n, v in table.items()]


def failed(variant: Variant) -> list[str]:
    """The claims of the notebook that ``variant`` breaks (an empty list: valid)."""
    module = MODULES[variant.assignment]
    tables = data_of(variant)
    return module.failed_claims(tables, variant.key or module.key(tables))


def plain_key_of(variant: Variant) -> dict[str, dict[str, Any]]:
    """The variant's key with each entry's acceptance rule from ``answers.toml``."""
    return {p: {n: _with_rule(p, n, v) for n, v in t.items()} for p, t in variant.key.items()}


def check_key_of(
    variant: Variant, notebooks: list[Path] | None = None
) -> dict[str, dict[str, Any]]:
    """The variant's student key: its key hashed as ``make key`` hashes ``answers.toml``
    (the ``atol`` of the verify calls of ``notebooks``, default the assignment's)."""
    from tools.course.key import student_key, verify_atols

    if notebooks is None:
        own = Path(__file__).resolve().parents[2] / "notebooks" / f"{variant.assignment}.ipynb"
        notebooks = [own] if own.is_file() else []
    return student_key(plain_key_of(variant), verify_atols(notebooks))["entries"]


def _with_rule(problem: str, name: str, value: Any) -> Any:
    """``value`` with the acceptance rule of its entry in ``answers.toml`` (if it has one)."""
    raw = load_key().get(problem, {}).get(name)
    return {**raw, "value": value} if isinstance(raw, dict) and "value" in raw else value


def release_files(
    secret: bytes, assignment: str, students: list[str], out: str | os.PathLike[str]
) -> list[Path]:
    """Write each student's variant file (given data and hashed key, no plain key, 0600)
    as ``out/<student>/<assignment>.variant.json``; the instructor copies each into the
    student's home (on the hub) or hands it to that student only."""
    written = []
    for student in students:
        variant = student_variant(secret, assignment, student)
        folder = Path(out) / student
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        variant = replace(variant, check_key=check_key_of(variant))
        written.append(write_variant_file(folder / f"{assignment}{SUFFIX}", variant))
    return written


def delivery_path(course_dir: str | os.PathLike[str], assignment: str, student: str) -> Path:
    """``COURSE_DIR/variants/<student>/<assignment>.variant.json``: the file to deliver."""
    return Path(course_dir) / "variants" / student / f"{assignment}{SUFFIX}"


def _write_if_changed(path: Path, write) -> bool:
    """``write(tmp)`` then replace ``path`` unless the content is the same; changed?"""
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    if path.is_file() and path.read_bytes() == tmp.read_bytes():
        tmp.unlink()
        return False
    tmp.replace(path)
    return True


def release_course(
    course_dir: str | os.PathLike[str],
    assignment: str,
    students: list[str],
    notebooks: list[Path] | None = None,
) -> list[str]:
    """Write each student's variant file and variant key (see the module docstring);
    returns the students whose files are new or changed. Deterministic (the course
    secret): a release run again changes nothing; a student new on the roster gets
    theirs. A changed variant key makes that student's grade due again, and theirs
    only: it is an input of their submission
    (:func:`tools.course.incremental.submission_inputs`)."""
    from course_lib.grader import trusted

    course = Path(course_dir)
    secret = course_secret(course)
    changed = []
    for student in students:
        variant = student_variant(secret, assignment, student)
        variant = replace(variant, check_key=check_key_of(variant, notebooks))
        record = {
            "assignment": assignment,
            "student": student,
            "attempt": variant.attempt,
            "data": variant.data,
            "check_key": variant.check_key,
            "entries": trusted.variant_entries(plain_key_of(variant), variant.check_key),
        }
        key_file = trusted.variant_key_path(course, assignment, student)
        before = key_file.read_bytes() if key_file.is_file() else None
        trusted.write_variant_key(course, record)
        out = delivery_path(course, assignment, student)
        for folder in (out.parent.parent, out.parent):
            folder.mkdir(mode=0o700, exist_ok=True)
        given = replace(variant, key={})  # given data and hashed key only
        delivered = _write_if_changed(out, lambda tmp, v=given: write_variant_file(tmp, v))
        if delivered or before != key_file.read_bytes():
            changed.append(student)
    return changed


def roster(course_dir: str | os.PathLike[str]) -> list[str]:
    """The course's students: those of its gradebook (nbgrader's roster: ``nbgrader db
    student add``, the hub's ``roster``), sorted; [] without a gradebook."""
    from nbgrader.api import Gradebook

    course = Path(course_dir)
    url = os.environ.get("NBGRADER_DB_URL") or f"sqlite:///{course / 'gradebook.db'}"
    if url.startswith("sqlite:///") and not Path(url[len("sqlite:///") :]).is_file():
        return []
    bindir = str(Path(sys.executable).parent)  # nbgrader's gradebook may run alembic
    path = os.environ.get("PATH", "")
    os.environ["PATH"] = bindir + os.pathsep + path
    try:
        with Gradebook(url) as gb:
            return sorted(s.id for s in gb.students)
    finally:
        os.environ["PATH"] = path


def class_table(course_dir: str | os.PathLike[str], assignment: str) -> list[dict[str, Any]]:
    """``{student, attempt, given}`` of every variant released for ``assignment``."""
    from course_lib.grader import trusted

    folder = trusted.variant_key_path(course_dir, assignment, "x").parent
    rows = []
    for path in sorted(folder.glob("*.json")):
        record = trusted.read_variant_key(course_dir, assignment, path.stem)
        if record is not None:
            given = trusted.given_lines(record["data"])
            row = {"student": record["student"], "attempt": record["attempt"], "given": given}
            rows.append(row)
    return rows


def student_variant(secret: bytes, assignment: str, student: str) -> Variant:
    """The student's valid variant with its key: the first attempt that keeps every claim.

    Raises
    ------
    RuntimeError
        If no attempt of :data:`MAX_ATTEMPTS` is valid (the declared ranges are wrong).
    """
    for attempt in range(MAX_ATTEMPTS):
        variant = draw(secret, assignment, student, attempt)
        variant = replace(variant, key=key_of(variant))
        if not failed(variant):
            return variant
    raise RuntimeError(f"{assignment}: no valid variant for {student!r} in {MAX_ATTEMPTS} draws")


def sample(assignment: str, n: int, secret: bytes = b"sampling") -> dict[str, Any]:
    """Draw ``n`` variants and count, per claim, the draws that break it.

    Returns
    -------
    dict
        ``{"n": n, "rejected": count of invalid draws, "per_claim": {claim: count}}``.
    """
    module = MODULES[assignment]
    per_claim = dict.fromkeys(module.CLAIMS, 0)
    rejected = 0
    for i in range(n):
        v = draw(secret, assignment, f"sample-{i}")
        broken = failed(v)
        rejected += bool(broken)
        for name in broken:
            per_claim[name] += 1
    return {"n": n, "rejected": rejected, "per_claim": per_claim}


def course_secret(course_dir: str | os.PathLike[str]) -> bytes:
    """The course's variant secret, ``COURSE_DIR/grading/variant_secret`` (0600, made once)."""
    folder = Path(course_dir) / "grading"
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = folder / "variant_secret"
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        return path.read_bytes()
    with os.fdopen(fd, "wb") as fh:
        fh.write(secrets.token_hex(32).encode())
    return path.read_bytes()
