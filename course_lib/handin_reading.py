"""Handed-in data as values, and the one rule that compares them: the grader's side of
:mod:`course_lib.handin`.

The grader's own process reads the text of a hand-in output and nothing else of the
kernel: :func:`value_of` turns its plain data (strict JSON, as
:func:`course_lib.handin.to_plain` writes it) into a value (a float, complex, ndarray,
bool, str, ``...``, list, :class:`Record`, :class:`System` or :class:`Unreadable`),
refusing data that is no value (:class:`Refused`), and :func:`compare` judges it
against a reference by the entry's acceptance rule (:func:`course_lib.answers.accepts`,
the students' ``check``; systems by their frequency responses). Nothing here imports,
calls or unpickles anything of a student's. :mod:`course_lib.handin` re-exports these
names.

Examples
--------
>>> value_of({"shape": [2], "re": [1.0, 2.0]})
array([1., 2.])
>>> compare("P1", "x", value_of(2.0005), 2.0, 1e-12, 1e-3)
(True, '')
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

__all__ = [
    "GRID_POINTS",
    "MAX_FIELDS",
    "MAX_HAND_IN_CHARS",
    "MAX_JSON_DEPTH",
    "Record",
    "Refused",
    "System",
    "Unreadable",
    "compare",
    "frequency_grid",
    "value_of",
]

#: the longest hand-in text the grader reads (longer ones score 0, with the reason)
MAX_HAND_IN_CHARS = 2_000_000
#: the deepest JSON nesting the grader reads in a hand-in (deeper ones are refused)
MAX_JSON_DEPTH = 12
#: a record's fields at most (dataclass, named tuple or str-keyed dict)
MAX_FIELDS = 64


class Refused(ValueError):
    """A hand-in that is not plain data within bounds (the message says why)."""


def _float(x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise Refused("a number was expected in the handed-in data")
    try:
        return float(x)
    except OverflowError:  # an int of hundreds of digits
        raise Refused("a number in the handed-in data is too large") from None


def _flat(obj: Any) -> np.ndarray:
    if not isinstance(obj, dict):
        raise Refused("an array was expected in the handed-in data")
    shape = obj.get("shape")
    re_ = obj.get("re")
    if not (isinstance(shape, list) and isinstance(re_, list)):
        raise Refused("an array needs its shape and values")
    if not all(
        isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_HAND_IN_CHARS
        for s in shape
    ):
        raise Refused("an array's shape must be whole numbers within bounds")
    dims = [int(s) for s in shape]
    if len(dims) > 32 or math.prod(dims) != len(re_):
        raise Refused("an array's shape does not match its values")
    arr = np.array([_float(x) for x in re_], dtype=float)
    if "im" in obj:
        im = obj["im"]
        if not isinstance(im, list) or len(im) != len(re_):
            raise Refused("an array's imaginary part does not match its values")
        arr = arr + 1j * np.array([_float(x) for x in im], dtype=float)
    return arr.reshape(dims)


class Unreadable:
    """A handed-in value that no rule accepts (``why`` says what it was)."""

    def __init__(self, why: str):
        self.why = why


#: bounds of a handed-in system that the grader evaluates
MAX_STATES = 200
MAX_PORTS = 50
MAX_DEGREE = 200
#: frequencies of the grid on which two systems are compared
GRID_POINTS = 41


@dataclasses.dataclass(frozen=True)
class Record:
    """A handed-in record: its type's name (for messages) and its fields' values."""

    kind: str
    fields: dict[str, Any]


@dataclasses.dataclass(frozen=True)
class System:
    """A handed-in linear system: ``tf`` (``num``, ``den``: rows of coefficient arrays,
    one per output and input) or ``ss`` (matrices ``A, B, C, D``). It is data: the
    grader evaluates it itself (:meth:`response`) and never calls python-control on
    it."""

    kind: str
    parts: tuple

    @property
    def ports(self) -> tuple[int, int]:
        """(outputs, inputs)."""
        if self.kind == "tf":
            num = self.parts[0]
            return len(num), len(num[0])
        _, B, C, _ = self.parts
        return C.shape[0], B.shape[1]

    def marks(self) -> np.ndarray:
        """The magnitudes of its poles (and, for a transfer function, its zeros)."""
        if self.kind == "tf":
            polys = [p for rows in self.parts for row in rows for p in row]
            roots = [np.roots(p) for p in polys if np.count_nonzero(p) > 1]
            found = np.concatenate(roots) if roots else np.zeros(0)
        else:
            found = np.linalg.eigvals(self.parts[0]) if self.parts[0].size else np.zeros(0)
        mags = np.abs(found)
        return mags[np.isfinite(mags) & (mags > 0)]

    def response(self, omega: np.ndarray) -> np.ndarray:
        """Frequency response at ``1j * omega``, shape (len(omega), outputs, inputs);
        NaN where the system has a pole on the grid."""
        s = 1j * np.asarray(omega, dtype=float)
        with np.errstate(all="ignore"):
            if self.kind == "tf":
                num, den = self.parts
                out = np.empty((s.size, len(num), len(num[0])), dtype=complex)
                for i, (nr, dr) in enumerate(zip(num, den, strict=True)):
                    for j, (n, d) in enumerate(zip(nr, dr, strict=True)):
                        out[:, i, j] = np.polyval(n, s) / np.polyval(d, s)
                return out
            A, B, C, D = self.parts
            out = np.empty((s.size, *D.shape), dtype=complex)
            eye = np.eye(A.shape[0])
            for i, si in enumerate(s):
                try:
                    out[i] = C @ np.linalg.solve(si * eye - A, B) + D
                except np.linalg.LinAlgError:
                    out[i] = np.nan
            return out


def frequency_grid(system: System) -> np.ndarray:
    """Where two systems are compared: :data:`GRID_POINTS` log-spaced frequencies from a
    hundredth of the reference's slowest pole or zero to a hundred times its fastest
    (0.01 to 100 rad/s without any).

    Examples
    --------
    >>> w = frequency_grid(System("tf", ([[np.array([1.0])]], [[np.array([1.0, 2.0])]])))
    >>> round(float(w[0]), 6), round(float(w[-1]), 6), len(w)
    (0.02, 200.0, 41)
    """
    marks = system.marks()
    lo, hi = (float(marks.min()), float(marks.max())) if marks.size else (1.0, 1.0)
    return np.logspace(math.log10(lo) - 2, math.log10(hi) + 2, GRID_POINTS)


def _tf_of(obj: Any) -> System | Unreadable:
    num, den = obj.get("num"), obj.get("den")
    if not (isinstance(num, list) and isinstance(den, list) and num and len(num) == len(den)):
        return Unreadable("a transfer function without its numerators and denominators")
    if len(num) > MAX_PORTS or not all(
        isinstance(a, list) and isinstance(b, list) and a and len(a) == len(b) == len(num[0])
        for a, b in zip(num, den, strict=True)
    ):
        return Unreadable("a transfer function whose rows do not fit")
    rows = (
        [[_flat(p).ravel() for p in row] for row in num],
        [[np.trim_zeros(_flat(p).ravel(), "f") for p in row] for row in den],
    )
    polys = [p for part in rows for row in part for p in row]
    if any(p.size > MAX_DEGREE + 1 or np.iscomplexobj(p) for p in polys):
        return Unreadable("a transfer function of too high a degree, or complex")
    if any(d.size == 0 for row in rows[1] for d in row):
        return Unreadable("a transfer function with a zero denominator")
    return System("tf", rows)


def _ss_of(obj: Any) -> System | Unreadable:
    try:
        A, B, C, D = (_flat(obj[k]) for k in "ABCD")
    except (KeyError, TypeError):
        return Unreadable("a state-space system without its matrices")
    n = A.shape[0] if A.ndim == 2 else -1
    fits = (
        all(m.ndim == 2 for m in (A, B, C, D))
        and A.shape == (n, n) and B.shape[0] == n and C.shape[1] == n
        and D.shape == (C.shape[0], B.shape[1])
    )  # fmt: skip
    if not fits:
        return Unreadable("a state-space system whose matrices do not fit")
    if n > MAX_STATES or max(D.shape) > MAX_PORTS or any(np.iscomplexobj(m) for m in (A, B, C, D)):
        return Unreadable("a state-space system too large, or complex")
    return System("ss", (A, B, C, D))


def _record_of(obj: dict[str, Any]) -> Record | Unreadable:
    fields = obj.get("fields")
    if not isinstance(fields, dict) or len(fields) > MAX_FIELDS:
        return Unreadable("a record without its fields")
    order = obj.get("order", list(fields))
    if not (isinstance(order, list) and sorted(map(str, order)) == sorted(map(str, fields))):
        return Unreadable("a record whose field order does not name its fields")
    values = {str(k): value_of(v) for k, v in fields.items()}
    return Record(str(obj.get("record", ""))[:60], {str(k): values[str(k)] for k in order})


_NONFINITE = {"inf": math.inf, "-inf": -math.inf}


def value_of(obj: Any) -> Any:
    """Plain data as a value :func:`compare` compares: float, complex, ndarray, bool,
    str, ``...`` (missing), list, :class:`Record`, :class:`System` or
    :class:`Unreadable`; raises :class:`Refused` (and nothing else) on data that is no
    value.

    Examples
    --------
    >>> value_of({"nonfinite": "inf"}), value_of({"list": [1.0, {"re": 0.0, "im": 1.0}]})
    (inf, [1.0, 1j])
    """
    if isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int | float):
        return _float(obj)
    if isinstance(obj, list):
        return [value_of(v) for v in obj]
    if not isinstance(obj, dict):
        return Unreadable("unknown data")
    keys = set(obj)
    if keys == {"missing"}:
        return ...
    if keys == {"nonfinite"}:
        return (
            _NONFINITE.get(obj["nonfinite"], math.nan)
            if isinstance(obj["nonfinite"], str)
            else math.nan
        )
    if keys == {"re", "im"}:
        return complex(_float(obj["re"]), _float(obj["im"]))
    if keys in ({"shape", "re"}, {"shape", "re", "im"}):
        return _flat(obj)
    if keys == {"list"} and isinstance(obj["list"], list):
        return [value_of(v) for v in obj["list"]]
    if keys in ({"record", "fields"}, {"record", "fields", "order"}):
        return _record_of(obj)
    if keys == {"tf"} and isinstance(obj["tf"], dict):
        return _tf_of(obj["tf"])
    if keys == {"ss"} and isinstance(obj["ss"], dict):
        return _ss_of(obj["ss"])
    if keys == {"unsupported"}:
        return Unreadable(f"a {str(obj['unsupported'])[:60]}, which is no number or array")
    if keys == {"too_large"}:
        return Unreadable("a value too large to hand in")
    if keys == {"too_deep"}:
        return Unreadable("a value nested too deeply to hand in")
    return Unreadable("unknown data")


# ---------------------------------------------------------------- comparing (the rule)


def _what(value: Any) -> str:
    if isinstance(value, Record):
        return f"a {value.kind or 'record'}"
    if isinstance(value, System):
        return "a system"
    if isinstance(value, list):
        return "a list of parts"
    if isinstance(value, Unreadable):
        return value.why
    return f"a {type(value).__name__}"


def _leaf(problem: str, label: str, got: Any, want: Any, floor: float, rtol: float):
    from . import answers

    if want is Ellipsis:  # the reference gave None (a record's unused field)
        return got is Ellipsis, "" if got is Ellipsis else "expected None"
    if isinstance(want, float) and not math.isfinite(want):
        if math.isnan(want):
            return False, "the reference is not a number (a course error)"
        ok = isinstance(got, float) and got == want
        return ok, "" if ok else f"expected {want}"  # an infinite gain is no secret
    if isinstance(got, list | Record | System):
        return False, f"expected a number or an array, got {_what(got)}"
    entry = answers.quantised_hashes(problem, label, want, floor, rtol)
    return answers.accepts(problem, label, got, entry)


def _systems(problem: str, label: str, got: Any, want: System, floor: float, rtol: float):
    if not isinstance(got, System):
        return False, f"expected a system, got {_what(got)}"
    if got.ports != want.ports:
        return False, f"a system of {got.ports} (outputs, inputs), expected {want.ports}"
    omega = frequency_grid(want)
    ref, res = want.response(omega), got.response(omega)
    keep = np.all(np.isfinite(ref), axis=(1, 2))  # a reference pole on the grid: skip it
    ok, why = _leaf(problem, label, res[keep], ref[keep], floor, rtol)
    return ok, "" if ok else "its frequency response differs" + (f" ({why})" if why else "")


def _parts(value: Any, n: int) -> list | None:
    """A list or an array of ``n`` parts (along its first axis) as a list, else None: the
    positional form that a record's fields are compared with when the stub asks for a
    tuple (``-> (Z_w, M_w, Z_q, M_q)``) and the reference returns a named record."""
    if isinstance(value, list) and len(value) == n:
        return value
    if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n:
        return list(value)
    return None


def compare(
    problem: str, label: str, got: Any, want: Any, floor: float, rtol: float
) -> tuple[bool, str]:
    """The rule on any handed-in value (both from :func:`value_of`): (ok, reason).

    Numbers and arrays go to :func:`course_lib.answers.accepts` (the students'
    ``check``); a list of parts, part by part; a record, field by field (the same
    fields, whatever the type), or, against a plain tuple or array of as many values, in
    its fields' order; a system, by its frequency response on the reference's
    :func:`frequency_grid` (a transfer function matches an equal state-space system).

    Examples
    --------
    >>> compare("P1", "x", [1.0, np.ones(2)], [1.0005, np.ones(2)], 1e-12, 1e-3)
    (True, '')
    >>> compare("P1", "x", Record("PIDGains", {"Kp": 2.0}), Record("dict", {"Kp": 3.0}),
    ...         1e-12, 1e-3)
    (False, 'field Kp')
    >>> compare("P1", "x", np.array([1.0, 2.0]), Record("Fins", {"Z_w": 1.0, "M_w": 2.0}),
    ...         1e-12, 1e-3)
    (True, '')
    """
    if isinstance(got, Unreadable):
        return False, f"the value handed in was {got.why}"
    if isinstance(want, Unreadable):
        return False, f"the reference is {want.why} (a course error)"
    if isinstance(want, System):
        return _systems(problem, label, got, want, floor, rtol)
    if isinstance(want, Record) and not isinstance(got, Record):
        parts = _parts(got, len(want.fields))
        if parts is None:
            names = ", ".join(want.fields)
            return False, f"expected {_what(want)} ({names}) or a tuple of those values"
        got, want = parts, list(want.fields.values())
    if isinstance(want, Record):
        if not isinstance(got, Record) or set(got.fields) != set(want.fields):
            return False, f"expected {_what(want)} with fields {', '.join(sorted(want.fields))}"
        for k in sorted(want.fields):
            ok, why = compare(problem, f"{label}.{k}", got.fields[k], want.fields[k], floor, rtol)
            if not ok:
                return False, f"field {k}" + (f": {why}" if why else "")
        return True, ""
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return False, f"expected {len(want)} parts, got {_what(got)}"
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            ok, why = compare(problem, f"{label}.{i}", g, w, floor, rtol)
            if not ok:
                return False, f"part {i + 1}" + (f": {why}" if why else "")
        return True, ""
    return _leaf(problem, label, got, want, floor, rtol)
