"""Hand-in: the grading kernel gives back the named answers as plain data, nothing more.

At grading time the hidden part of each test cell is one call such as
``hand_in("P22", "K", K)`` (or :func:`hand_in_results` for a function the student
wrote, called on inputs the student never saw). It emits one display output of type
:data:`HAND_IN_MIME` whose text is one line of strict JSON: numbers, strings and
booleans; a complex number as ``{"re": x, "im": y}``; an array as
``{"shape": [...], "re": [...], "im": [...]}`` (flat, row-major; ``im`` only when
complex); a list or tuple of differently shaped parts as ``{"list": [...]}``; a record
(``PIDGains``, ``CableProperties``, a Nyquist verdict, a named tuple, a dict) as
``{"record": "<type>", "fields": {...}}``; a python-control system as its
coefficients (``tf``) or matrices (``ss``); an infinite number (a critical gain) as
``{"nonfinite": "inf"}``. One adapter a kind (:data:`ADAPTERS`). The grader's own
process (:mod:`course_lib.grader.trusted`) reads that text and nothing else of the
kernel (:func:`value_of`), and compares by one rule (:func:`compare`: systems by
their frequency responses): whatever a student's code does to this module, it can
only hand in values, as if typed.

Examples
--------
>>> to_plain(2.5), to_plain(True), to_plain("wide"), to_plain(1 - 2j)
(2.5, True, 'wide', {'re': 1.0, 'im': -2.0})
>>> to_plain([[1, 2], [3, 4]])
{'shape': [2, 2], 're': [1.0, 2.0, 3.0, 4.0]}
>>> to_plain(...), to_plain(float("nan"))
({'missing': True}, {'nonfinite': 'nan'})
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ADAPTERS",
    "HAND_IN_MIME",
    "MAX_HAND_IN_CHARS",
    "MAX_JSON_DEPTH",
    "Record",
    "System",
    "compare",
    "hand_in",
    "hand_in_results",
    "to_plain",
    "value_of",
]

#: MIME type of a hand-in output (one line of JSON text)
HAND_IN_MIME = "application/vnd.course-lib.hand-in.v1"
#: the longest hand-in text the grader reads (longer ones score 0, with the reason)
MAX_HAND_IN_CHARS = 2_000_000
#: the deepest JSON nesting the grader reads in a hand-in (deeper ones are refused)
MAX_JSON_DEPTH = 12
#: the most JSON nodes one value may take (a larger one is handed in as too large)
MAX_NODES = 100_000
#: a record's fields at most (dataclass, named tuple or str-keyed dict)
MAX_FIELDS = 64
#: the fields that make a record's answer, by type (others: all its fields)
RECORD_FIELDS = {
    # a Nyquist result's verdict, not its contour (which depends on the method)
    "course_lib.nyquist.DetNyquistResult": ("count", "open_loop_rhp", "closed_loop_rhp", "stable"),
}
# JSON depth a value takes inside a hand-in: {"problem", "name", "value": v} and
# {"value": {"results": [v, ...]}}
_VALUE_ROOM = MAX_JSON_DEPTH - 1
_RESULT_ROOM = MAX_JSON_DEPTH - 3
_NOT_MINE = object()  # an adapter's answer for a value of another kind


class _TooLarge(Exception):
    pass


class _Budget:
    """JSON nodes left for one value (a list that holds itself a thousand times, or a
    huge array, stops here instead of exhausting the kernel)."""

    def __init__(self, nodes: int = MAX_NODES):
        self.left = nodes

    def spend(self, n: int = 1) -> None:
        self.left -= n
        if self.left < 0:
            raise _TooLarge


def _finite(x: float) -> Any:
    """A float, or ``{"nonfinite": "inf" | "-inf" | "nan"}`` (a critical gain may be
    infinite: the sign is kept)."""
    if math.isfinite(x):
        return x
    return {"nonfinite": "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")}


def _array(arr: np.ndarray) -> dict[str, Any]:
    flat = arr.ravel()
    if not np.all(np.isfinite(flat)):
        return {"nonfinite": True}
    out: dict[str, Any] = {"shape": list(arr.shape), "re": [float(x) for x in flat.real.tolist()]}
    if np.iscomplexobj(flat) and np.any(flat.imag != 0):
        out["im"] = [float(x) for x in flat.imag.tolist()]
    return out


# ---------------------------------------------------------------- adapters (the kernel)
# Each adapter turns one kind of value into plain data, or answers _NOT_MINE; the first
# that takes a value wins (ADAPTERS, in order). ``conv(child)`` converts a part.


def _missing(value: Any, conv: Any) -> Any:
    return {"missing": True} if value is None or value is Ellipsis else _NOT_MINE


def _boolean(value: Any, conv: Any) -> Any:
    return bool(value) if type(value) in (bool, np.bool_) else _NOT_MINE


def _text(value: Any, conv: Any) -> Any:
    return str.__str__(value) if isinstance(value, str) else _NOT_MINE


def _number(value: Any, conv: Any) -> Any:
    """A Python or numpy scalar; a count or a critical gain too (``inf`` keeps its sign)."""
    if not isinstance(value, int | float | complex | np.number):
        return _NOT_MINE
    if np.iscomplexobj(value):
        z = complex(value)
        if not (math.isfinite(z.real) and math.isfinite(z.imag)):
            return {"nonfinite": True}
        return {"re": float(z.real), "im": float(z.imag)} if z.imag != 0 else float(z.real)
    real: Any = value  # a real scalar (complex ones are above)
    try:
        return _finite(float(real))
    except OverflowError:  # an int of hundreds of digits
        return _finite(math.inf if real > 0 else -math.inf)


def _system(value: Any, conv: Any) -> Any:
    """A python-control system as data: transfer-function coefficients (``tf``, one
    numerator and denominator per output and input) or state-space matrices (``ss``).
    The grader compares systems by their frequency responses (:func:`compare`)."""
    if not type(value).__module__.startswith("control"):
        return _NOT_MINE
    import control

    if isinstance(value, control.TransferFunction):
        num, den = control.tfdata(value)
        conv.budget.spend(sum(np.size(p) for rows in (num, den) for row in rows for p in row))
        return {
            "tf": {
                "num": [[_array(np.asarray(n, dtype=float)) for n in row] for row in num],
                "den": [[_array(np.asarray(d, dtype=float)) for d in row] for row in den],
            }
        }
    if isinstance(value, control.StateSpace):
        mats = [np.asarray(m, dtype=float) for m in control.ssdata(value)]
        conv.budget.spend(sum(m.size for m in mats))
        return {"ss": {k: _array(m) for k, m in zip("ABCD", mats, strict=True)}}
    return _NOT_MINE


def _fields_of(value: Any) -> list[str] | None:
    """The answer's fields of a record (dataclass instance or named tuple), else None."""
    kind = type(value)
    chosen = RECORD_FIELDS.get(f"{kind.__module__}.{kind.__qualname__}")
    if chosen is not None:
        return list(chosen)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return [f.name for f in dataclasses.fields(value)]
    if isinstance(value, tuple) and isinstance(getattr(kind, "_fields", None), tuple):
        return [str(f) for f in kind._fields]
    return None


def _record(value: Any, conv: Any) -> Any:
    """A record (``PIDGains``, ``CableProperties``, a Nyquist verdict, a named tuple, a
    dict with string keys): its type's name and its fields, each converted."""
    if isinstance(value, dict):
        if not all(type(k) is str for k in value):
            return _NOT_MINE
        items = list(dict.items(value))
    else:
        names = _fields_of(value)
        if names is None:
            return _NOT_MINE
        items = [(n, getattr(value, n)) for n in names]
    if len(items) > MAX_FIELDS or any(len(k) > 64 for k, _ in items):
        return {"unsupported": f"{type(value).__name__} with too many or too long fields"}
    return {
        "record": type(value).__name__[:60],
        "fields": {str(k): conv(v, 2) for k, v in items},
    }


def _numeric_array(value: Any, conv: Any) -> Any:
    """Anything numpy reads as an array of numbers (a list of equal rows, an ndarray)."""
    if isinstance(value, list | tuple):
        if not value:
            return _array(np.zeros(0))
        if not conv.small(value):  # numpy would walk it all (a list that holds itself)
            return _NOT_MINE
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):  # rows of different shapes: a sequence (below)
        return _NOT_MINE
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "biufc":
        return _NOT_MINE
    conv.budget.spend(int(arr.size))
    return _array(arr.astype(complex if arr.dtype.kind == "c" else float))


def _small_nesting(value: list | tuple) -> bool:
    """At most :data:`MAX_NODES` elements in nested lists and tuples, 32 levels deep
    (counted as pushed, so a list that holds itself a thousand times stops at once)."""
    stack, count = [(value, 0)], 1
    while stack:
        x, d = stack.pop()
        if isinstance(x, list | tuple):
            count += len(x)
            if count > MAX_NODES or d >= 32:
                return False
            stack.extend((v, d + 1) for v in x)
    return True


def _sequence(value: Any, conv: Any) -> Any:
    """A list or tuple of differently shaped parts: each part converted."""
    if not isinstance(value, list | tuple):
        return _NOT_MINE
    return {"list": [conv(v, 2) for v in value]}


#: the adapters, in order: the first that takes a value converts it
ADAPTERS = (_missing, _boolean, _text, _number, _system, _record, _numeric_array, _sequence)


def _json_depth(obj: Any) -> int:
    deepest, stack = 0, [(obj, 0)]
    while stack:
        x, d = stack.pop()
        deepest = max(deepest, d)
        if isinstance(x, dict):
            stack.extend((v, d + 1) for v in x.values())
        elif isinstance(x, list):
            stack.extend((v, d + 1) for v in x)
    return deepest


class _Converter:
    def __init__(self, room: int):
        self.budget = _Budget()
        self.room = room
        self._small: dict[int, bool] = {}  # by id: the value outlives the conversion

    def small(self, value: list | tuple) -> bool:
        """:func:`_small_nesting`, once per object."""
        if id(value) not in self._small:
            self._small[id(value)] = _small_nesting(value)
        return self._small[id(value)]

    def __call__(self, value: Any, cost: int = 0) -> Any:
        """``value`` as plain data within ``self.room`` JSON levels, ``cost`` of them
        taken by the container that holds it."""
        outer = self.room
        self.room -= cost
        try:
            self.budget.spend()
            if self.room < 0:
                return {"too_deep": True}
            plain = self._adapt(value)
            return plain if _json_depth(plain) <= self.room else {"too_deep": True}
        finally:
            self.room = outer

    def _adapt(self, value: Any) -> Any:
        try:
            for adapter in ADAPTERS:
                plain = adapter(value, self)
                if plain is not _NOT_MINE:
                    return plain
            return {"unsupported": type(value).__name__[:60]}
        except (_TooLarge, RecursionError, MemoryError):
            raise
        except Exception as exc:  # a student's object that raises when converted
            return {"unsupported": f"{type(value).__name__[:60]} ({type(exc).__name__})"}


def to_plain(value: Any, room: int = _VALUE_ROOM) -> Any:
    """``value`` as JSON-safe plain data (see the module docstring); never raises.

    The adapters (:data:`ADAPTERS`) handle numbers, arrays, bools, strings,
    python-control systems, records (dataclasses such as ``PIDGains`` or
    ``CableProperties``, named tuples, dicts with string keys) and lists or tuples of
    differently shaped parts. Anything else becomes ``{"unsupported": "<type name>"}``;
    ``...`` and None become ``{"missing": true}``; a value deeper than ``room`` JSON
    levels ``{"too_deep": true}``, one of more than :data:`MAX_NODES` nodes
    ``{"too_large": ...}``.

    Examples
    --------
    >>> to_plain((np.zeros(2), 1.5))
    {'list': [{'shape': [2], 're': [0.0, 0.0]}, 1.5]}
    >>> to_plain(float("-inf"))
    {'nonfinite': '-inf'}
    """
    try:
        return _Converter(room)(value)
    except (_TooLarge, MemoryError):
        return {"too_large": MAX_NODES}
    except RecursionError:
        return {"too_deep": True}


def _emit(payload: dict[str, Any]) -> None:
    text = json.dumps(payload, allow_nan=False, separators=(",", ":"))
    if len(text) > MAX_HAND_IN_CHARS:
        text = json.dumps({**payload, "value": {"too_large": len(text)}})
    from IPython.display import display

    label = f"[{payload['problem']}] {payload['name']} handed in for grading"
    display({HAND_IN_MIME: text, "text/plain": label}, raw=True)


def hand_in(problem: str, name: str, value: Any) -> None:
    """Hand the value of the answer ``[problem] name`` in for grading (a display output;
    the grader's process compares it with the key).

    Then, as a fail-safe for a course whose nbgrader is not set up with the trusted
    grader (which discards this cell's other outputs), raise
    :class:`course_lib.answers.AnswerMismatch` unless the student key accepts the
    value: nbgrader's own scoring then still gives no point for a wrong answer.
    """
    _emit({"problem": str(problem), "name": str(name), "value": to_plain(value)})
    from . import answers

    entry = answers._student_entry(str(problem), str(name))
    ok, why = (
        (False, "no key entry") if entry is None else answers.accepts(problem, name, value, entry)
    )
    if not ok:
        raise answers.AnswerMismatch(
            f"[{problem}] {name} does not match the key" + (f": {why}" if why else "")
        )


def hand_in_results(problem: str, name: str, function: Any, cases: list, **grading: Any) -> None:
    """Call the student's ``function`` on each case (a tuple of positional arguments, or
    a dict of keyword arguments) and hand in the results: one value per case, or
    ``{"raised": "ErrorName"}`` where the call raised.

    A released course's test cell passes no ``grading``: the reference and the rule
    are in the instructor's ``COURSE_DIR/grading/`` only
    (:mod:`course_lib.grader.references`), and this raises
    :class:`course_lib.answers.AnswerMismatch` after handing in, so that an nbgrader
    not set up with the trusted grader gives no point (fails closed). With
    ``reference=...`` (the instructor's source form) the fail-safe is the check of
    :func:`course_lib.answers.verify_method`."""
    results = []
    for case in cases:
        try:
            out = function(**case) if isinstance(case, dict) else function(*case)
            results.append(to_plain(out, _RESULT_ROOM))
        except Exception as exc:
            results.append({"raised": type(exc).__name__})
    _emit({"problem": str(problem), "name": str(name), "value": {"results": results}})
    # the fail-safe of hand_in: without the trusted grader, nbgrader scores the error
    from . import answers

    if "reference" not in grading:
        grading = _source_grading(str(problem), str(name))
    if "reference" not in grading:
        raise answers.AnswerMismatch(
            f"[{problem}] {name}: handed in; the course's grader compares the results"
        )
    answers.verify_method(problem, name, function, cases, **grading)


def _source_grading(problem: str, name: str) -> dict[str, Any]:
    """The reference and rule of a method test when its notebook is the instructor's source
    (``COURSE_DIR/source/<assignment>/``, as in ``nbgrader validate`` of the source): read
    from that course's side file, which only the instructor can read and which no grading
    kernel sees (it runs in the staged submission's folder). {} anywhere else."""
    here = Path.cwd()
    if here.parent.name != "source":
        return {}
    from .grader.references import read_references

    try:
        tests = read_references(here.parent.parent)
    except (OSError, ValueError):
        return {}
    found = [
        {k: e[k] for k in ("reference", "rtol", "atol") if e.get(k) is not None}
        for entries in tests.get(here.name, {}).values()
        for e in entries
        if e.get("problem") == problem and e.get("name") == name
    ]
    return found[0] if found and all(f == found[0] for f in found) else {}


# ---------------------------------------------------------------- reading (the grader)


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
    return Record(str(obj.get("record", ""))[:60], {str(k): value_of(v) for k, v in fields.items()})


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
    if keys == {"record", "fields"}:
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
