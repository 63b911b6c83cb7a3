"""Per-student variants of the given data (issue 25): declared ranges, draws, the active one.

A given quantity of ``data/<name>.toml`` may declare how it varies between students::

    length = { value = 4000.0, unit = "m", source = "...",
               vary = { range = [3600.0, 4900.0], step = 10.0, why = "..." } }

(``choices = [...]`` instead of ``range``; ``same_as = "P20.length"`` ties it to another
entry of the same file). The printed value is **variant 0**: with no variant active,
:func:`course_lib.data.load_data` returns the file as it is.

A student's variant is drawn from a course secret that only the instructor holds
(:func:`draw`: HMAC-SHA256 over the assignment and the student id seeds the draw), so no
student can compute another's, or their own. The instructor's release writes each
student's *given data* (never the secret, never a key) to a variant file that the
notebook reads: ``course_lib.setup(student=..., variant_file=...)``, or the environment
variable ``COURSE_LIB_VARIANT``. This module is in the student wheel and holds no key;
the keys of a variant are computed by instructor-only code (``tools/variants/``).

Examples
--------
>>> decl = declarations("cable")
>>> decl[("P20", "length")].low, decl[("P20", "length")].high
(3600.0, 4900.0)
>>> v = draw(b"course secret", "04_cables", "ann")
>>> v == draw(b"course secret", "04_cables", "ann"), v == draw(b"other", "04_cables", "ann")
(True, False)
>>> 3600.0 <= v.data["cable"]["P20"]["length"] <= 4900.0
True
>>> v.data["cable"]["P21"]["length"] == v.data["cable"]["P20"]["length"]  # same_as
True
>>> with active_variant(v):
...     from course_lib.data import load_data
...     load_data("cable")["P20"]["length"]["value"] == v.data["cable"]["P20"]["length"]
True
>>> load_data("cable")["P20"]["length"]["value"]  # variant 0 again
4000.0
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import hmac
import json
import math
import os
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._validate import Instance, Integer, Text, checked

__all__ = [
    "ASSIGNMENT_DATA",
    "Declaration",
    "Variant",
    "activate",
    "active",
    "active_variant",
    "apply",
    "deactivate",
    "declarations",
    "draw",
    "find",
    "from_file",
    "given_lines",
    "read_variant_file",
    "variant_zero",
    "write_variant_file",
]

#: The data files whose declared quantities make an assignment's variant.
ASSIGNMENT_DATA: dict[str, tuple[str, ...]] = {
    "01_dynamics_fundamentals": ("dynamics_problems",),
    "02_hydrodynamic_coefficients": ("hydro_problems",),
    "03_submarine_pitch": ("dsrv",),
    "04_cables": ("cable",),
    "05_ship_steering": ("container_ship",),
    "06_nyquist_stability": ("lqg_problems",),
    "07_lqr_lqg_ltr": ("lqg_problems",),
    "08_formation_nyquist": ("formation_thesis",),
}

ENV = "COURSE_LIB_VARIANT"  # a variant file, or a folder of <assignment>.variant.json
#: where a released notebook finds its student's variant with no setup (the hub's
#: release puts each student's files there, in their home, mode 0600)
DEFAULT_FOLDER = Path("~/.course_lib/variants")
SUFFIX = ".variant.json"


@dataclass(frozen=True)
class Declaration:
    """How one given quantity ``[table] name`` of a data file may vary.

    Exactly one of ``(low, high)``, ``choices`` or ``same_as`` is set.
    """

    table: str
    name: str
    value: Any
    low: float | None = None
    high: float | None = None
    step: float | None = None
    choices: tuple[Any, ...] | None = None
    same_as: tuple[str, str] | None = None
    why: str = ""

    @property
    def label(self) -> str:
        """``table.name``, as errors and tables name it."""
        return f"{self.table}.{self.name}"

    def check(self, value: Any) -> None:
        """Raise ``ValueError`` naming the quantity and its range if ``value`` is outside."""
        if self.choices is not None:
            if value not in self.choices:
                raise ValueError(f"{self.label} = {value!r} is not one of {list(self.choices)}")
        elif self.low is not None and self.high is not None:
            ok = isinstance(value, int | float) and math.isfinite(value)
            if not ok or not self.low <= value <= self.high:
                raise ValueError(f"{self.label} = {value!r} is outside [{self.low}, {self.high}]")


def _declaration(table: str, name: str, entry: dict[str, Any]) -> Declaration:
    """One ``vary`` table parsed, with a clear error for a malformed one."""
    spec = entry["vary"]
    where = f"{table}.{name}"
    if not isinstance(spec, dict) or not str(spec.get("why", "")).strip():
        raise ValueError(f"{where}: vary must be a table with a non-empty 'why' (provenance)")
    kinds = [k for k in ("range", "choices", "same_as") if k in spec]
    if len(kinds) != 1:
        raise ValueError(f"{where}: vary needs exactly one of range, choices, same_as")
    base = dict(table=table, name=name, value=entry["value"], why=spec["why"])
    if "same_as" in spec:
        other = str(spec["same_as"]).split(".")
        if len(other) != 2:
            raise ValueError(f"{where}: same_as must be 'table.name', got {spec['same_as']!r}")
        return Declaration(**base, same_as=(other[0], other[1]))
    if "choices" in spec:
        choices = tuple(spec["choices"])
        if entry["value"] not in choices:
            raise ValueError(f"{where}: the printed value {entry['value']!r} must be a choice")
        return Declaration(**base, choices=choices)
    low, high = (float(x) for x in spec["range"])
    step = float(spec["step"]) if "step" in spec else None
    if not low < high or not low <= entry["value"] <= high or (step is not None and step <= 0):
        raise ValueError(
            f"{where}: range [{low}, {high}] must be increasing, hold the printed value "
            f"{entry['value']!r}, and step must be positive"
        )
    return Declaration(**base, low=low, high=high, step=step)


def _raw(name: str) -> dict[str, Any]:
    from .data import data_dir  # here, not at import: data imports this module

    with open(Path(data_dir()) / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


@checked(name=Text(example="'cable'"))
def declarations(name: str) -> dict[tuple[str, str], Declaration]:
    """The declared variability of ``data/<name>.toml``, keyed by ``(table, name)``.

    Parameters
    ----------
    name : str
        Data file stem, e.g. ``"cable"``.

    Returns
    -------
    dict
        In the file's order; empty when nothing varies.

    Raises
    ------
    ValueError
        If a ``vary`` table is malformed (the message names the entry) or a ``same_as``
        names an entry that does not exist.
    """
    found: dict[tuple[str, str], Declaration] = {}
    for table, entries in _raw(name).items():
        for key, entry in entries.items() if isinstance(entries, dict) else ():
            if isinstance(entry, dict) and "vary" in entry:
                found[(table, key)] = _declaration(table, key, entry)
    for d in found.values():
        if d.same_as is not None and d.same_as not in found:
            raise ValueError(f"{d.label}: same_as names {'.'.join(d.same_as)}, not declared")
    return found


@dataclass(frozen=True)
class Variant:
    """One student's given data: ``data[file][table][name] = value`` for the varied ones.

    ``key`` (instructor runs only, never in a student's file) holds plain key tables that
    :func:`course_lib.verify` then uses instead of ``data/answers.toml``; ``check_key``
    (the student's own, in their file) holds the variant's student-key tables (salted
    hashes, no values, as ``data/answers_check.json``) that :func:`course_lib.check` uses.
    """

    assignment: str
    student: str
    attempt: int = 0
    data: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    key: dict[str, dict[str, Any]] = field(default_factory=dict)
    check_key: dict[str, dict[str, Any]] = field(default_factory=dict)

    def value(self, file: str, table: str, name: str) -> Any:
        """The varied value, or ``KeyError`` if this quantity does not vary here."""
        return self.data[file][table][name]


def _seed(secret: bytes, assignment: str, student: str, attempt: int) -> int:
    """HMAC-SHA256 of the secret over the assignment, the student and the attempt."""
    message = "\0".join((assignment, student, str(attempt))).encode()
    return int.from_bytes(hmac.new(secret, message, hashlib.sha256).digest(), "big")


def _pick(d: Declaration, rng: np.random.Generator) -> Any:
    if d.choices is not None:
        return d.choices[int(rng.integers(len(d.choices)))]
    assert d.low is not None and d.high is not None
    if d.step is None:
        return float(rng.uniform(d.low, d.high))
    n = int(math.floor((d.high - d.low) / d.step + 1e-9))
    return float(round(d.low + d.step * int(rng.integers(n + 1)), 12))


@checked(
    secret=Instance(types=(bytes,), hint="the course secret"),
    assignment=Text(example="'04_cables'"),
    student=Text(example="'ann'"),
    attempt=Integer(minimum=0),
)
def draw(secret: bytes, assignment: str, student: str, attempt: int = 0) -> Variant:
    """A student's variant, drawn deterministically from the course secret.

    Parameters
    ----------
    secret : bytes
        The course secret (instructor only; ``COURSE_DIR/grading/``).
    assignment : str
        Assignment stem with declared data (:data:`ASSIGNMENT_DATA`), e.g. ``"04_cables"``.
    student : str
        Student id (the hub user name, nbgrader's student id).
    attempt : int, optional, >= 0
        Counter of the draw; the instructor's sampler moves to the next attempt when a
        draw breaks one of the notebook's claims.

    Returns
    -------
    Variant
        Each declared quantity uniform on its range (on its ``step`` grid) or its
        choices; ``same_as`` entries copy their partner.

    Raises
    ------
    ValueError
        If the assignment declares no varied data or the secret is empty.
    """
    if assignment not in ASSIGNMENT_DATA:
        raise ValueError(
            f"assignment {assignment!r} has no declared variants: {list(ASSIGNMENT_DATA)}"
        )
    if not secret:
        raise ValueError("secret must be a non-empty bytes string, got b''")
    rng = np.random.default_rng(_seed(secret, assignment, student, attempt))
    data: dict[str, dict[str, dict[str, Any]]] = {}
    for file in ASSIGNMENT_DATA[assignment]:
        decl = declarations(file)
        drawn = {k: _pick(d, rng) for k, d in decl.items() if d.same_as is None}
        drawn.update({k: drawn[d.same_as] for k, d in decl.items() if d.same_as is not None})
        for (table, name), v in drawn.items():
            data.setdefault(file, {}).setdefault(table, {})[name] = v
    return Variant(assignment, student, attempt, data)


def variant_zero(assignment: str) -> Variant:
    """The printed problem as a variant (every declared quantity at its printed value)."""
    data: dict[str, dict[str, dict[str, Any]]] = {}
    for file in ASSIGNMENT_DATA[assignment]:
        for (table, name), d in declarations(file).items():
            data.setdefault(file, {}).setdefault(table, {})[name] = d.value
    return Variant(assignment, "", 0, data)


def validate(variant: Variant) -> None:
    """Raise ``ValueError`` naming the quantity and its range if a value is off its declaration.

    Every varied entry must be declared, every declared one present (a file names
    ``same_as`` partners with their partner's value).
    """
    for file, tables in variant.data.items():
        decl = declarations(file)
        got = {(t, n) for t, names in tables.items() for n in names}
        if got != set(decl):
            raise ValueError(
                f"variant of {file}: entries {sorted(got ^ set(decl))} undeclared or missing"
            )
        for (table, name), d in decl.items():
            value = tables[table][name]
            d.check(value)
            if d.same_as is not None and value != tables[d.same_as[0]][d.same_as[1]]:
                raise ValueError(f"{d.label} = {value!r} must equal {'.'.join(d.same_as)}")


# --- the active variant: what load_data and verify see ------------------------------------

_ACTIVE: list[Variant | None] = [None]


@checked(variant=Instance(types=(Variant,), hint="from draw or read_variant_file"))
def activate(variant: Variant) -> None:
    """Make ``variant`` the active one (after :func:`validate`); :func:`deactivate` undoes it."""
    validate(variant)
    _ACTIVE[0] = variant


def deactivate() -> None:
    """Back to variant 0 (or to the variant :func:`find` finds, if any)."""
    _ACTIVE[0] = None


@contextlib.contextmanager
def active_variant(variant: Variant) -> Iterator[Variant]:
    """Context manager: ``variant`` is active inside, the previous one after."""
    before = _ACTIVE[0]
    activate(variant)
    try:
        yield variant
    finally:
        _ACTIVE[0] = before


def active(data_file: str | None = None) -> Variant | None:
    """The active variant: the one activated, else the one found (:func:`find`)."""
    if _ACTIVE[0] is not None:
        return _ACTIVE[0]
    return find(data_file)


def _assignment_here() -> str | None:
    """The notebook's assignment: the folder it runs in (nbgrader's ``<assignment>/``,
    fetched or graded), else the notebook named by the server (``JPY_SESSION_NAME``)."""
    for name in (Path.cwd().name, Path(os.environ.get("JPY_SESSION_NAME", "")).stem):
        if name in ASSIGNMENT_DATA:
            return name
    return None


@checked(data_file=Instance(types=(str, type(None)), hint="a data file stem, e.g. 'cable'"))
def find(data_file: str | None = None) -> Variant | None:
    """The student's variant, found with no setup (None: variant 0).

    ``COURSE_LIB_VARIANT`` names a variant file, or a folder of
    ``<assignment>.variant.json`` files; unset, the folder is ``~/.course_lib/variants/``
    (where the hub's release puts each student's files); set but empty: variant 0. In a
    folder, the file of the notebook's assignment (:func:`_assignment_here`), else the
    only file whose data include ``data_file``.

    Raises
    ------
    ValueError
        If the file found is not a readable variant file, or (on the hub) is not the
        hub user's own.
    """
    setting = os.environ.get(ENV)
    if setting == "":
        return None
    path = Path(setting).expanduser() if setting else DEFAULT_FOLDER.expanduser()
    if path.is_dir():
        here = _assignment_here()
        files = sorted(path.glob(f"*{SUFFIX}"))
        mine = [f for f in files if f.name == f"{here}{SUFFIX}"] if here else []
        if not mine and data_file is not None:
            mine = [
                f for f in files if data_file in ASSIGNMENT_DATA.get(f.name[: -len(SUFFIX)], ())
            ]
        if len(mine) != 1:
            return None
        path = mine[0]
    elif not setting:
        return None
    variant = read_variant_file(path)
    user = os.environ.get("JUPYTERHUB_USER")
    if user and variant.student and user != variant.student:
        raise ValueError(f"variant file {path} is {variant.student!r}'s, not {user!r}'s")
    return variant


def apply(name: str, tables: dict[str, Any]) -> dict[str, Any]:
    """``tables`` of ``data/<name>.toml`` with the active variant's values (a copy if any)."""
    variant = active(name)
    if variant is None or name not in variant.data:
        return tables
    out = copy.deepcopy(tables)
    for table, entries in variant.data[name].items():
        for key, value in entries.items():
            out[table][key]["value"] = value
            out[table][key]["source"] = f"variant of {variant.student or 'the course'}"
    return out


def _quantity(value: Any, unit: str) -> str:
    """``4540 m``: a value (``:g``) and its unit (none for a pure number, unit ``1``)."""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    text = f"{value:g}" if number else str(value)
    return text if unit in ("", "1") else f"{text} {unit}"


def given_lines(data: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    """``table.name = value unit`` of every given quantity of a variant's ``data``, as the
    notebook names it (``P20.length``), with its unit from the data file; in order.

    Examples
    --------
    >>> given_lines({"cable": {"P20": {"length": 4540.0}, "P21": {"length": 4540.0}}})
    ['P20.length = 4540 m', 'P21.length = 4540 m']
    """
    lines = []
    for file, tables in data.items():
        raw = _raw(file)
        for table, names in tables.items():
            for name, value in names.items():
                entry = raw.get(table, {}).get(name)
                unit = str(entry.get("unit", "")) if isinstance(entry, dict) else ""
                lines.append(f"{table}.{name} = {_quantity(value, unit)}")
    return lines


# --- variant files ---------------------------------------------------------------------------


def write_variant_file(
    path: str | os.PathLike[str], variant: Variant, with_key: bool = False
) -> Path:
    """Write ``variant`` as JSON, mode 0600: its given data and its student key (hashes);
    the plain key only with ``with_key`` (instructor runs, never a student's file)."""
    body = {
        "assignment": variant.assignment,
        "student": variant.student,
        "attempt": variant.attempt,
    }
    body["data"] = variant.data
    body["check_key"] = variant.check_key
    if with_key:
        body["key"] = variant.key
    target = Path(path)
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        json.dump(body, fh, indent=1, sort_keys=True)
    return target


def read_variant_file(path: str | os.PathLike[str]) -> Variant:
    """Read a variant file (:func:`write_variant_file`), checked against the declarations.

    Raises
    ------
    ValueError
        If the file is not a variant file, or a value is off its declared range (named).
    """
    try:
        body = json.loads(Path(path).read_text())
        variant = Variant(
            str(body["assignment"]),
            str(body["student"]),
            int(body.get("attempt", 0)),
            dict(body["data"]),
            dict(body.get("key", {})),
            dict(body.get("check_key", {})),
        )
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"variant file {path}: not a readable variant file ({err})") from err
    validate(variant)
    return variant


def from_file(path: str | os.PathLike[str], student: str | None = None) -> Variant:
    """Read and activate a variant file; ``student``, if given, must be the file's."""
    variant = read_variant_file(path)
    if student is not None and student != variant.student:
        raise ValueError(f"student {student!r}: the variant file {path} is {variant.student!r}'s")
    activate(variant)
    return variant
