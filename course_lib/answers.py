"""The answer key and the ways of checking against it.

Two keys:

* the **plain key** ``data/answers.toml`` (instructor only: a checkout of the
  repository; it is not in the wheel). :func:`verify` is for the solution notebooks:
  it raises :class:`AnswerMismatch` when a computed value is off the key, or when the
  key has no such entry, so that nbval fails and a wrong number can never ship.
* the **student key** ``data/answers_check.json`` (in the wheel, in every release),
  built from the plain key by ``python -m tools.course key``. It holds no value, only
  salted hashes of each value quantised on a grid (see :func:`quantised_hashes`).
  :func:`check` is for students: it says whether a value matches, never raises, and
  never says how far off a value is (the key does not know). :func:`require` is the
  same comparison for the autograder: it raises on a wrong answer.

Key entries are numbers, (nested) arrays of numbers, booleans or strings. A complex
quantity is stored as an inline table ``{ re = [...], im = [...] }``.

The environment variables ``COURSE_LIB_ANSWERS`` and ``COURSE_LIB_KEY`` point at
other plain and student keys (the tests use them).

Examples
--------
>>> answers_path().name
'answers.toml'
>>> check("P0", "no_such_entry", 1.0)
No answer key entry for [P0] no_such_entry: nothing to compare with yet.
False
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ._validate import NonNegative, Text, checked

__all__ = [
    "AnswerMismatch",
    "answers_path",
    "load_key",
    "expected",
    "verify",
    "check",
    "require",
    "student_key_path",
    "load_student_key",
    "quantised_hashes",
    "GRID_STEP",
]

_ROOT = Path(__file__).resolve().parent.parent
#: relative width of one cell of the student key's grid (magnitude and angle)
GRID_STEP = 1e-3
#: values with a magnitude at most this (or the entry's ``atol``) fall in the zero cell
ZERO_FLOOR = 1e-12
_N_ANGLE = math.ceil(2 * math.pi / GRID_STEP)
_HASH_CHARS = 16


class AnswerMismatch(AssertionError):
    """A computed value disagrees with the answer key (or the key lacks it)."""


def answers_path() -> Path:
    """Path of the plain answer key in use (instructor only).

    Returns
    -------
    pathlib.Path
        ``$COURSE_LIB_ANSWERS`` if set, else ``data/answers.toml`` next to the package.
    """
    env = os.environ.get("COURSE_LIB_ANSWERS")
    return Path(env) if env else _ROOT / "data" / "answers.toml"


def student_key_path() -> Path:
    """Path of the student (hashed) key in use: package data, or ``COURSE_LIB_KEY``."""
    env = os.environ.get("COURSE_LIB_KEY")
    if env:
        return Path(env)
    from .data import data_dir

    return data_dir() / "answers_check.json"


@lru_cache(maxsize=4)
def _load_json(path: str, mtime: float) -> dict[str, Any]:
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def load_student_key() -> dict[str, Any]:
    """The student key's entries ``{problem: {name: entry}}`` ({} when it is missing)."""
    path = student_key_path()
    if not path.exists():
        return {}
    data = _load_json(str(path), path.stat().st_mtime)
    return data.get("entries", {})


@lru_cache(maxsize=4)
def _load(path: str, mtime: float) -> dict[str, Any]:
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def load_key() -> dict[str, Any]:
    """The whole answer key as a dict of tables (re-read when the file changes).

    Returns
    -------
    dict
        One table per problem (empty when no key file exists).
    """
    path = answers_path()
    if not path.exists():
        return {}
    return _load(str(path), path.stat().st_mtime)


def _entry(problem: str, name: str) -> tuple[bool, Any]:
    key = load_key()
    table = key.get(problem)
    if not isinstance(table, dict) or name not in table:
        return False, None
    return True, _decode(table[name])


def _decode(raw: Any) -> Any:
    if isinstance(raw, dict) and set(raw) == {"re", "im"}:
        return np.asarray(raw["re"], dtype=float) + 1j * np.asarray(raw["im"], dtype=float)
    return raw


_ENTRY = dict(problem=Text(example="'P22'"), name=Text(example="'K'"))  # a key entry
_TOL = dict(rtol=NonNegative(), atol=NonNegative())


@checked(**_ENTRY)
def expected(problem: str, name: str) -> Any:
    """The key's value for ``[problem] name``.

    Parameters
    ----------
    problem, name : str
        Table and entry in the key, non-empty strings, e.g. ``"P22", "K"``.

    Returns
    -------
    number, array, bool or str
        The stored value (complex entries decoded).

    Raises
    ------
    ValueError
        If ``problem`` or ``name`` is not a non-empty string.
    KeyError
        If the key has no such entry.
    """
    found, value = _entry(problem, name)
    if not found:
        raise KeyError(f"the answer key has no entry [{problem}] {name}")
    return value


def _fmt(value: Any) -> str:
    try:
        return _fmt_number(value)
    except (TypeError, ValueError):
        return repr(value)


def _fmt_number(value: Any) -> str:
    if isinstance(value, bool | str):
        return repr(value)
    arr = np.asarray(value)
    if arr.ndim == 0:
        v = arr.item()
        if isinstance(v, complex):
            return f"{v.real:.4g}{v.imag:+.4g}j"
        return f"{v:.4g}"
    with np.printoptions(precision=4, suppress=False, floatmode="maxprec"):
        text = np.array2string(arr, separator=", ", max_line_width=10_000)
    return " ".join(text.split())  # one line, so every verified answer is one line


def _compare(value: Any, key: Any, rtol: float, atol: float) -> tuple[bool, str]:
    """(matches, description of the difference)."""
    if isinstance(key, bool) or isinstance(key, str):
        ok = value == key and type(value) is type(key)
        if isinstance(key, bool) and isinstance(value, np.bool_):
            ok = bool(value) == key
        return ok, "" if ok else f"expected {key!r}, got {value!r}"
    if isinstance(value, str | bytes | bool | np.bool_):
        return False, f"expected a number or array, got {type(value).__name__} {value!r}"
    try:
        got = np.asarray(value, dtype=complex)
        want = np.asarray(key, dtype=complex)
    except (TypeError, ValueError):
        return False, f"expected a number or array, got {type(value).__name__}"
    if got.shape != want.shape:
        return False, f"shape {got.shape} differs from the key's {want.shape}"
    if not np.all(np.isfinite(got)):
        return False, "the value is not finite"
    err = np.abs(got - want)
    tol = atol + rtol * np.abs(want)
    ok = bool(np.all(err <= tol))
    scale = np.maximum(np.abs(want), 1e-300)
    rel = float(np.max(err / scale)) if err.size else 0.0
    return ok, f"largest relative difference {rel:.2g}"


@checked(**_TOL)
def verify(problem: str, name: str, value: Any, rtol: float = 1e-3, atol: float = 0.0) -> None:
    """Compare ``value`` with the key entry ``[problem] name``; raise on mismatch.

    Parameters
    ----------
    problem, name : str
        Table and entry in ``data/answers.toml``, e.g. ``"P22", "K"``.
    value : number, array, bool or str
        The value the notebook computed.
    rtol, atol : float
        Tolerance: ``|value - key| <= atol + rtol * |key|`` elementwise.

    Returns
    -------
    None (so that a cell ending with ``verify(...)`` stores no ``Out[]`` value); a
    line ``verified [problem] name = value (matches the key, rtol ...)`` is printed.

    Raises
    ------
    AnswerMismatch
        If the key has no such entry, or the value is off the key.
    """
    found, key = _entry(problem, name)
    if not found:
        raise AnswerMismatch(
            f"the answer key {answers_path().name} has no entry [{problem}] {name}"
        )
    ok, why = _compare(value, key, rtol, atol)
    if not ok:
        raise AnswerMismatch(
            f"[{problem}] {name} = {_fmt(value)} does not match the key {_fmt(key)}: {why}"
        )
    tol = f"rtol {rtol:g}" + (f", atol {atol:g}" if atol else "")
    print(f"verified [{problem}] {name} = {_fmt(value)}  (matches the key, {tol})")


def _digest(*parts: str | int | bool) -> str:
    text = "|".join(str(x) for x in parts)
    return hashlib.sha256(text.encode()).hexdigest()[:_HASH_CHARS]


def _cells(z: complex, floor: float) -> tuple[int, int] | None:
    """Grid cell (log-magnitude index, angle index) of ``z``; None for the zero cell."""
    r = abs(z)
    if r <= floor:
        return None
    m = math.floor(math.log(r) / math.log1p(GRID_STEP))
    a = math.floor((math.atan2(z.imag, z.real) % (2 * math.pi)) / (2 * math.pi) * _N_ANGLE)
    return m, a % _N_ANGLE


@checked(**_ENTRY, atol=NonNegative())
def quantised_hashes(problem: str, name: str, value: Any, atol: float = 0.0) -> dict[str, Any]:
    """The student-key entry of one plain-key value: no value, only salted hashes.

    A number ``z`` (real or complex) is put on a polar grid: the index of
    ``log|z|`` in steps of ``log(1 + GRID_STEP)`` and the index of ``arg z`` in
    steps of about ``GRID_STEP`` radians. Each index is hashed (SHA-256) with a salt
    naming the entry and the element, so equal values in different entries give
    different hashes. ``|z| <= max(atol, ZERO_FLOOR)`` is the zero cell. Booleans and
    strings are hashed whole. The shape of an array is kept (the stub says it anyway).

    Examples
    --------
    >>> e = quantised_hashes("P1", "x", 2.0)
    >>> e["kind"], e["shape"], len(e["mag"][0])
    ('number', [], 16)
    >>> "2.0" in str(e)
    False
    """
    salt = f"course_lib/{problem}/{name}"
    if isinstance(value, bool | np.bool_):
        return {"kind": "bool", "hash": _digest(salt, "bool", bool(value))}
    if isinstance(value, str):
        return {"kind": "str", "hash": _digest(salt, "str", value)}
    try:
        arr = np.asarray(_decode(value), dtype=complex)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"value must be a number, an array of numbers, a bool or a str, got {value!r}"
        ) from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"value must be finite, got {value!r}")
    floor = max(atol, ZERO_FLOOR)
    mag, ang = [], []
    for i, z in enumerate(arr.ravel()):
        cell = _cells(complex(z), floor)
        if cell is None:
            mag.append(_digest(salt, i, "zero"))
            ang.append(_digest(salt, i, "zero"))
        else:
            mag.append(_digest(salt, i, "m", cell[0]))
            ang.append(_digest(salt, i, "a", cell[1]))
    return {"kind": "number", "shape": list(arr.shape), "floor": floor, "mag": mag, "ang": ang}


def _hashed_compare(
    problem: str, name: str, value: Any, entry: dict[str, Any], rtol: float, atol: float
) -> tuple[bool, str]:
    """(matches, reason when not) of ``value`` against a student-key entry."""
    salt = f"course_lib/{problem}/{name}"
    kind = entry.get("kind")
    if kind in ("bool", "str"):
        if kind == "bool" and isinstance(value, bool | np.bool_):
            return _digest(salt, "bool", bool(value)) == entry["hash"], ""
        if kind == "str" and isinstance(value, str):
            return _digest(salt, "str", value) == entry["hash"], ""
        want = "True or False" if kind == "bool" else "a string"
        return False, f"expected {want}, got {type(value).__name__}"
    if value is None or value is Ellipsis or isinstance(value, str | bytes | bool | np.bool_):
        return False, f"expected a number or array, got {type(value).__name__} {value!r}"
    try:
        got = np.asarray(value, dtype=complex)
    except (TypeError, ValueError):
        return False, f"expected a number or array, got {type(value).__name__}"
    shape = tuple(entry["shape"])
    if got.shape != shape:
        return False, f"shape {got.shape} differs from the key's {shape}"
    if not np.all(np.isfinite(got)):
        return False, "the value is not finite"
    # cells within rtol of the value's cell: k steps either way (at least one)
    k = min(max(1, math.ceil(rtol / GRID_STEP)), 5000)
    floor = max(float(entry["floor"]), atol)
    for i, z in enumerate(got.ravel()):
        cell = _cells(complex(z), floor)
        if cell is None or abs(z) <= floor * (1 + rtol):
            zero = _digest(salt, i, "zero")
            if entry["mag"][i] == zero:
                continue
            if cell is None:
                return False, ""
        m, a = cell
        mags = {_digest(salt, i, "m", m + d) for d in range(-k, k + 1)}
        if entry["mag"][i] not in mags:
            return False, ""
        # the angle tolerance scales like rtol radians (|dz| ~ |z| d(arg z))
        angs = {_digest(salt, i, "a", (a + d) % _N_ANGLE) for d in range(-k, k + 1)}
        if entry["ang"][i] not in angs:
            return False, ""
    return True, ""


@checked(**_ENTRY, **_TOL)
def _checked_entry(problem: str, name: str, rtol: float, atol: float) -> dict[str, Any] | None:
    """The student-key entry ``[problem] name`` (None if absent), after the checks of the
    arguments :func:`require` and :func:`check` share."""
    return _student_entry(problem, name)


def _student_entry(problem: str, name: str) -> dict[str, Any] | None:
    table = load_student_key().get(problem)
    if not isinstance(table, dict):
        return None
    return table.get(name)


def require(problem: str, name: str, value: Any, rtol: float = 1e-2, atol: float = 0.0) -> None:
    """The autograder's check: raise :class:`AnswerMismatch` unless ``value`` matches.

    Compares against the student key (hashes), like :func:`check`, with the same
    tolerance; the message never contains a key value.

    Raises
    ------
    AnswerMismatch
        If the student key has no such entry, or the value does not match.
    """
    entry = _checked_entry(problem, name, rtol, atol)
    if entry is None:
        raise AnswerMismatch(f"the student key has no entry [{problem}] {name}")
    ok, why = _hashed_compare(problem, name, value, entry, rtol, atol)
    if not ok:
        raise AnswerMismatch(
            f"[{problem}] {name} does not match the key" + (f": {why}" if why else "")
        )


def check(problem: str, name: str, value: Any, rtol: float = 1e-2, atol: float = 0.0) -> bool:
    """A student's self-check: print whether ``value`` matches the key. Never raises.

    The comparison is against the student key (salted hashes on a grid, see
    :func:`quantised_hashes`): a value within about ``rtol`` (plus one grid step,
    0.1 %) of the key's matches; ``|value| <= atol`` matches a zero. It cannot say
    how far off a value is.

    Parameters
    ----------
    problem, name : str
        Table and entry in the key.
    value : number, array_like, bool or str
        The student's value (``...`` or None: not computed yet).
    rtol, atol : float, optional
        Relative and absolute tolerances, >= 0 (a bad tolerance says False).

    Returns
    -------
    bool
        True when it matches, False otherwise (including when no key exists).

    Examples
    --------
    >>> check("P1", "no_such_entry", 1.0)
    No answer key entry for [P1] no_such_entry: nothing to compare with yet.
    False
    """
    try:
        entry = _checked_entry(problem, name, rtol, atol)
    except Exception as exc:  # a broken key file must not break a student's notebook
        print(f"Could not read the answer key: {exc}")
        return False
    if entry is None:
        print(f"No answer key entry for [{problem}] {name}: nothing to compare with yet.")
        return False
    if value is None or value is Ellipsis:
        print(f"[{problem}] {name}: no value yet - compute it above, then run this cell again.")
        return False
    try:
        ok, why = _hashed_compare(problem, name, value, entry, rtol, atol)
    except Exception as exc:
        print(f"[{problem}] {name}: could not compare ({exc}).")
        return False
    if ok:
        print(f"Correct: [{problem}] {name} matches the key (within {rtol:.1%}).")
    else:
        print(
            f"Not yet: [{problem}] {name} does not match the key" + (f" ({why})." if why else ".")
        )
    return ok
