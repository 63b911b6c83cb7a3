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
  never says how far off a value is (the key does not know).

Key entries are numbers, (nested) arrays of numbers, booleans or strings. A complex
quantity is stored as an inline table ``{ re = [...], im = [...] }``. Each entry has
one **acceptance rule** (:func:`accepts`): its grid cell within the entry's ``rtol``
(default :data:`DEFAULT_RTOL`, 0.1 %); an entry overrides it as an inline table,
``x = { value = 2.5, rtol = 1e-2 }`` (``atol`` too: the zero floor). The same rule
is used by :func:`check` (against the student key) and by the grader
(:mod:`course_lib.grader.trusted`, against the plain key), so the self-check and the
grade cannot disagree.

At grading time the kernel that ran a student's code only **hands in** values
(:func:`hand_in`): plain data in a display output of type :data:`HAND_IN_MIME`, read
and scored by the grader's own process.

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
    "verify_method",
    "accepts",
    "entry_rule",
    "hand_in",
    "hand_in_results",
    "to_plain",
    "student_key_path",
    "load_student_key",
    "quantised_hashes",
    "GRID_STEP",
    "DEFAULT_RTOL",
    "HAND_IN_MIME",
]

_ROOT = Path(__file__).resolve().parent.parent
#: relative width of one cell of the student key's grid (magnitude and angle)
GRID_STEP = 1e-4
#: the acceptance rule of an entry that names none: 0.1 %
DEFAULT_RTOL = 1e-3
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
    key = _variant_key() or load_key()
    table = key.get(problem)
    if not isinstance(table, dict) or name not in table:
        return False, None
    return True, _decode(table[name])


def _variant_key() -> dict[str, Any]:
    """The plain key of the active variant, if an instructor's run gave one (issue 25).

    A variant's key (``course_lib.variants``) replaces ``data/answers.toml`` only for the
    problems it holds; without an active variant the key is the file's, variant 0.
    """
    from . import variants

    variant = variants.active()
    if variant is None or not variant.key:
        return {}
    return {**load_key(), **variant.key}


def _decode(raw: Any) -> Any:
    """The value of a plain-key entry: rule tables unwrapped, complex tables decoded."""
    if isinstance(raw, dict) and "value" in raw:
        raw = raw["value"]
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


def entry_rule(raw: Any) -> tuple[float, float]:
    """The acceptance rule ``(rtol, atol)`` of a plain-key entry as written in the key.

    ``x = 2.5`` has the default rule (:data:`DEFAULT_RTOL`, no zero floor);
    ``x = { value = 2.5, rtol = 1e-2, atol = 1e-9 }`` overrides either.

    Examples
    --------
    >>> entry_rule(2.5), entry_rule({"value": 2.5, "rtol": 0.01})
    ((0.001, 0.0), (0.01, 0.0))
    """
    if isinstance(raw, dict) and "value" in raw:
        extra = set(raw) - {"value", "rtol", "atol"}
        if extra:
            raise ValueError(f"a key entry's table may hold value, rtol and atol, not {extra}")
        rtol, atol = raw.get("rtol", DEFAULT_RTOL), raw.get("atol", 0.0)
        for label, x in (("rtol", rtol), ("atol", atol)):
            if isinstance(x, bool) or not isinstance(x, int | float) or not 0 <= x < 1:
                raise ValueError(f"a key entry's {label} must be a number in [0, 1), got {x!r}")
        return float(rtol), float(atol)
    return DEFAULT_RTOL, 0.0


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


def grid_steps(rtol: float) -> int:
    """Cells either way that the rule accepts: enough that every value within ``rtol``
    of the key (in magnitude, and ``asin(rtol)`` in angle) is accepted.

    Examples
    --------
    >>> grid_steps(1e-3), grid_steps(1e-2)
    (11, 101)
    """
    mag = -math.log1p(-min(rtol, 0.5)) / math.log1p(GRID_STEP)
    ang = math.asin(min(rtol, 1.0)) / (2 * math.pi / _N_ANGLE)
    return min(max(1, math.ceil(max(mag, ang))), 50_000)


@checked(**_ENTRY, atol=NonNegative(), rtol=NonNegative())
def quantised_hashes(
    problem: str, name: str, value: Any, atol: float = 0.0, rtol: float = DEFAULT_RTOL
) -> dict[str, Any]:
    """The student-key entry of one plain-key value: no value, only salted hashes.

    A number ``z`` (real or complex) is put on a polar grid: the index of
    ``log|z|`` in steps of ``log(1 + GRID_STEP)`` and the index of ``arg z`` in
    steps of about ``GRID_STEP`` radians. Each index is hashed (SHA-256) with a salt
    naming the entry and the element, so equal values in different entries give
    different hashes. ``|z| <= max(atol, ZERO_FLOOR)`` is the zero cell. Booleans and
    strings are hashed whole. The shape of an array and the entry's ``rtol`` are kept
    (the stub says the shape anyway; the rule is no secret).

    Examples
    --------
    >>> e = quantised_hashes("P1", "x", 2.0)
    >>> e["kind"], e["shape"], len(e["mag"][0]), e["rtol"]
    ('number', [], 16, 0.001)
    >>> "2.0" in str(e)
    False
    """
    salt = f"course_lib/{problem}/{name}"
    value = _decode(value)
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
    return {
        "kind": "number",
        "shape": list(arr.shape),
        "floor": floor,
        "rtol": float(rtol),
        "mag": mag,
        "ang": ang,
    }


def _holds_missing(value: Any, depth: int = 0) -> bool:
    """``...`` or None anywhere in a (nested) list or tuple: an answer not computed yet."""
    if value is None or value is Ellipsis:
        return True
    if isinstance(value, list | tuple) and depth < 32:
        return any(_holds_missing(v, depth + 1) for v in value)
    return False


def _not_a_number(value: Any) -> str:
    """Why ``value`` is no number or array of numbers, in the student's words."""
    kind = type(value).__name__
    if isinstance(value, list | tuple):
        odd = next((v for v in np.ravel(np.asarray(value, dtype=object)) if not _scalar(v)), None)
        what = f"a {type(odd).__name__}" if odd is not None else "rows of different lengths"
        return f"expected a number or an array of numbers, got a {kind} holding {what}"
    return f"expected a number or an array of numbers, got {kind}"


def _scalar(v: Any) -> bool:
    return isinstance(v, int | float | complex | np.number) and not isinstance(v, bool)


def accepts(problem: str, name: str, value: Any, entry: dict[str, Any]) -> tuple[bool, str]:
    """The acceptance rule: does ``value`` match the student-key ``entry``? (ok, reason).

    The one comparison of the course: :func:`check` calls it with the student key's
    entry; the grader builds the same entry from the plain key
    (:func:`quantised_hashes`) and calls it on the handed-in value. A number matches
    when, element by element, its grid cell lies within :func:`grid_steps` of the
    entry's ``rtol`` cells of the key's, in log-magnitude and in angle, or both are in
    the zero cell (``|value| <= floor * (1 + rtol)``). The reason never holds a key
    value.
    """
    salt = f"course_lib/{problem}/{name}"
    kind = entry.get("kind")
    if _holds_missing(value):
        return False, "no value yet: compute it above (the stub's ... is still there)"
    if kind in ("bool", "str"):
        if kind == "bool" and isinstance(value, bool | np.bool_):
            return _digest(salt, "bool", bool(value)) == entry["hash"], ""
        if kind == "str" and isinstance(value, str):
            return _digest(salt, "str", value) == entry["hash"], ""
        want = "True or False" if kind == "bool" else "a string"
        return False, f"expected {want}, got {type(value).__name__}"
    if isinstance(value, str | bytes | bool | np.bool_):
        return False, f"expected a number or an array of numbers, got {type(value).__name__}"
    try:
        got = np.asarray(value, dtype=complex)
    except (TypeError, ValueError):
        return False, _not_a_number(value)
    shape = tuple(entry["shape"])
    if got.shape != shape:
        return False, f"shape {got.shape} differs from the key's {shape}"
    if not np.all(np.isfinite(got)):
        return False, "the value is not finite"
    with np.errstate(over="ignore"):  # |z| of finite parts can overflow
        if not np.all(np.isfinite(np.abs(got))):
            return False, "the value is too large"
    rtol = float(entry.get("rtol", DEFAULT_RTOL))
    k = grid_steps(rtol)
    floor = float(entry["floor"])
    for i, z in enumerate(got.ravel()):
        cell = _cells(complex(z), floor)
        if cell is None or abs(z) <= floor * (1 + rtol):
            if entry["mag"][i] == _digest(salt, i, "zero"):
                continue
            if cell is None:
                return False, ""
        m, a = cell
        if entry["mag"][i] not in {_digest(salt, i, "m", m + d) for d in range(-k, k + 1)}:
            return False, ""
        angs = {_digest(salt, i, "a", (a + d) % _N_ANGLE) for d in range(-k, k + 1)}
        if entry["ang"][i] not in angs:
            return False, ""
    return True, ""


def _student_entry(problem: str, name: str) -> dict[str, Any] | None:
    from . import variants

    variant = variants.active()  # a student's variant file brings its own hashed tables
    own = variant.check_key if variant is not None else {}
    table = own[problem] if problem in own else load_student_key().get(problem)
    if not isinstance(table, dict):
        return None
    return table.get(name)


@checked(**_ENTRY)
def _checked_entry(problem: str, name: str) -> dict[str, Any] | None:
    """The student-key entry ``[problem] name`` (None if absent), labels checked."""
    return _student_entry(problem, name)


def check(problem: str, name: str, value: Any) -> bool:
    """A student's self-check: print whether ``value`` matches the key. Never raises.

    The comparison is the entry's acceptance rule (:func:`accepts`) against the student
    key (salted hashes on a grid, see :func:`quantised_hashes`): the same rule the
    grader applies, so "Correct" here earns the point. The tolerance is the entry's
    (0.1 % unless the key says otherwise), never the caller's. It cannot say how far
    off a value is.

    Parameters
    ----------
    problem, name : str
        Table and entry in the key.
    value : number, array_like, bool or str
        The student's value (``...`` or None: not computed yet).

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
        entry = _checked_entry(problem, name)
    except Exception as exc:  # a broken key file must not break a student's notebook
        print(f"Could not read the answer key: {exc}")
        return False
    if entry is None:
        print(f"No answer key entry for [{problem}] {name}: nothing to compare with yet.")
        return False
    if _holds_missing(value):
        print(f"[{problem}] {name}: no value yet - compute it above, then run this cell again.")
        return False
    try:
        ok, why = accepts(problem, name, value, entry)
    except Exception as exc:
        print(f"[{problem}] {name}: could not compare ({exc}).")
        return False
    if ok:
        rtol = float(entry.get("rtol", DEFAULT_RTOL))
        within = f" (within {rtol:.2g} relative)" if entry.get("kind") == "number" else ""
        print(f"Correct: [{problem}] {name} matches the key{within}.")
    else:
        print(
            f"Not yet: [{problem}] {name} does not match the key" + (f" ({why})." if why else ".")
        )
    return ok


def _reference(spec: str) -> Any:
    import importlib

    module, _, attr = spec.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def verify_method(
    problem: str,
    name: str,
    function: Any,
    cases: list,
    reference: str,
    rtol: float = DEFAULT_RTOL,
    atol: float = 0.0,
) -> None:
    """A method test, for the instructor notebook's hidden block: ``function`` (the
    worked solution's) must agree with ``reference`` on every case, by the rule the
    grader applies to the student's function on the same cases.

    Parameters
    ----------
    problem, name : str
        Labels of the graded item (its test cell is ``test-<problem>-<name>``; points
        from ``data/points.toml``).
    function : callable
        The function the student writes (a stub declares it).
    cases : list
        Literal inputs the student never sees: each a tuple of positional arguments
        or a dict of keyword arguments.
    reference : str
        ``"module:function"`` in course_lib, numpy, scipy, control or math: the second
        way, called by the grader's own process.
    rtol, atol : float
        The rule (grid cells within ``rtol``; ``atol`` the zero floor).

    Raises
    ------
    AnswerMismatch
        If ``function`` disagrees with ``reference`` on a case.
    """
    from .handin import compare, to_plain, value_of

    ref = _reference(reference)
    for i, case in enumerate(cases):
        want, got = (value_of(to_plain(_call(f, case))) for f in (ref, function))
        floor = max(atol, ZERO_FLOOR)
        ok, why = compare(problem, f"{name}#{i}", got, want, floor, rtol)
        if not ok:
            raise AnswerMismatch(
                f"[{problem}] {name}: case {i + 1} of {len(cases)} disagrees with the reference"
                + (f" ({why})" if why else "")
            )
    print(f"verified [{problem}] {name} on {len(cases)} hidden cases against {reference}")


def _call(function: Any, case: Any) -> Any:
    return function(**case) if isinstance(case, dict) else function(*case)


from .handin import HAND_IN_MIME, hand_in, hand_in_results, to_plain  # noqa: E402
