"""Hand-in: the grading kernel gives back the named answers as plain data, nothing more.

At grading time the hidden part of each test cell is one call such as
``hand_in("P22", "K", K)`` (or :func:`hand_in_results` for a function the student
wrote, called on inputs the student never saw). It emits one display output of type
:data:`HAND_IN_MIME` whose text is one line of strict JSON: numbers, nested lists,
strings and booleans, a complex number as ``{"re": x, "im": y}``, an array as
``{"shape": [...], "re": [...], "im": [...]}`` (flat, row-major; ``im`` only when
complex), a python-control system as its coefficients or matrices. The grader's own
process (:mod:`course_lib.grader.trusted`) reads that text and nothing else of the
kernel: whatever a student's code does to this module, it can only hand in values,
as if typed.

Examples
--------
>>> to_plain(2.5), to_plain(True), to_plain("wide"), to_plain(1 - 2j)
(2.5, True, 'wide', {'re': 1.0, 'im': -2.0})
>>> to_plain([[1, 2], [3, 4]])
{'shape': [2, 2], 're': [1.0, 2.0, 3.0, 4.0]}
>>> to_plain(...), to_plain(float("nan"))
({'missing': True}, {'nonfinite': True})
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = [
    "HAND_IN_MIME",
    "MAX_HAND_IN_CHARS",
    "hand_in",
    "hand_in_results",
    "to_plain",
    "value_of",
]

#: MIME type of a hand-in output (one line of JSON text)
HAND_IN_MIME = "application/vnd.course-lib.hand-in.v1"
#: the longest hand-in text the grader reads (longer ones score 0, with the reason)
MAX_HAND_IN_CHARS = 2_000_000
_MAX_DEPTH = 16


def _array(arr: np.ndarray) -> dict[str, Any]:
    flat = arr.ravel()
    if not np.all(np.isfinite(flat)):
        return {"nonfinite": True}
    out: dict[str, Any] = {"shape": list(arr.shape), "re": [float(x) for x in flat.real]}
    if np.iscomplexobj(flat) and np.any(flat.imag != 0):
        out["im"] = [float(x) for x in flat.imag]
    return out


def _number(z: complex | float) -> Any:
    if isinstance(z, complex):
        if not (np.isfinite(z.real) and np.isfinite(z.imag)):
            return {"nonfinite": True}
        return {"re": float(z.real), "im": float(z.imag)} if z.imag != 0 else float(z.real)
    return float(z) if np.isfinite(z) else {"nonfinite": True}


def _system(value: Any) -> Any:
    """A python-control system as data: SISO transfer function coefficients (``tf``) or
    state-space matrices (``ss``); None if ``value`` is no such system."""
    if not type(value).__module__.startswith("control"):
        return None
    import control

    if isinstance(value, control.TransferFunction):
        num, den = control.tfdata(value)
        return {
            "tf": {
                "num": [[_array(np.asarray(n, dtype=float)) for n in row] for row in num],
                "den": [[_array(np.asarray(d, dtype=float)) for d in row] for row in den],
            }
        }
    if isinstance(value, control.StateSpace):
        mats = control.ssdata(value)
        return {
            "ss": {k: _array(np.asarray(m, dtype=float)) for k, m in zip("ABCD", mats, strict=True)}
        }
    return None


def to_plain(value: Any, depth: int = 0) -> Any:
    """``value`` as JSON-safe plain data (see the module docstring); never raises.

    Anything that is no number, array, bool, str or python-control system becomes
    ``{"unsupported": "<type name>"}``; ``...`` and None become ``{"missing": true}``.
    """
    try:
        if value is None or value is Ellipsis:
            return {"missing": True}
        if isinstance(value, bool | np.bool_):
            return bool(value)
        if isinstance(value, str):
            return value
        if isinstance(value, int | float | complex | np.number):
            z = complex(value) if np.iscomplexobj(value) else float(value)  # type: ignore[arg-type]
            return _number(z)
        system = _system(value)
        if system is not None:
            return system
        arr = np.asarray(value)
        if arr.dtype.kind in "biufc":
            return _array(arr.astype(complex if arr.dtype.kind == "c" else float))
        if isinstance(value, list | tuple) and depth < _MAX_DEPTH:
            return {"list": [to_plain(v, depth + 1) for v in value]}
        return {"unsupported": type(value).__name__}
    except Exception as exc:  # a student's object that raises when converted
        return {"unsupported": f"{type(value).__name__} ({type(exc).__name__})"}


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
    ``{"raised": "ErrorName"}`` where the call raised. ``grading`` (the reference and
    the rule) is read by the trusted grader from the source, not from here; in the
    kernel it only serves the fail-safe of :func:`hand_in` (the same check by
    :func:`course_lib.answers.verify_method`, raising on a mismatch)."""
    results = []
    for case in cases:
        try:
            out = function(**case) if isinstance(case, dict) else function(*case)
            results.append(to_plain(out))
        except Exception as exc:
            results.append({"raised": type(exc).__name__})
    _emit({"problem": str(problem), "name": str(name), "value": {"results": results}})
    # the fail-safe of hand_in: without the trusted grader, nbgrader scores the error
    from . import answers

    answers.verify_method(problem, name, function, cases, **grading)


# ---------------------------------------------------------------- reading (the grader)


class Refused(ValueError):
    """A hand-in that is not plain data within bounds (the message says why)."""


def _float(x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise Refused("a number was expected in the handed-in data")
    return float(x)


def _flat(obj: dict[str, Any]) -> np.ndarray:
    shape = obj.get("shape")
    re_ = obj.get("re")
    if not (isinstance(shape, list) and isinstance(re_, list)):
        raise Refused("an array needs its shape and values")
    dims = [int(_float(s)) for s in shape]
    if any(d < 0 for d in dims) or math.prod(dims) != len(re_):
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


def value_of(obj: Any) -> Any:
    """Plain data as a value :func:`course_lib.answers.accepts` compares: float,
    complex, ndarray, bool, str, ``...`` (missing), list, or :class:`Unreadable`.
    A system becomes its coefficients (transfer function: numerator and denominator
    over the denominator's leading coefficient) or its matrices A, B, C, D, flattened."""
    if isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int | float):
        return float(obj)
    if isinstance(obj, list):
        return [value_of(v) for v in obj]
    if not isinstance(obj, dict):
        return Unreadable("unknown data")
    keys = set(obj)
    if keys == {"missing"}:
        return ...
    if keys == {"nonfinite"}:
        return float("nan")
    if keys == {"re", "im"}:
        return complex(_float(obj["re"]), _float(obj["im"]))
    if keys in ({"shape", "re"}, {"shape", "re", "im"}):
        return _flat(obj)
    if keys == {"list"} and isinstance(obj["list"], list):
        return [value_of(v) for v in obj["list"]]
    if keys == {"tf"} and isinstance(obj["tf"], dict):
        num: Any = obj["tf"].get("num")
        den: Any = obj["tf"].get("den")
        try:
            n, d = _flat(num[0][0]).ravel(), _flat(den[0][0]).ravel()
        except (TypeError, KeyError, IndexError, AttributeError):
            return Unreadable("a transfer function that is not SISO")
        if len(num) != 1 or len(num[0]) != 1 or not d.size or d[0] == 0:
            return Unreadable("a transfer function that is not SISO")
        return np.concatenate([n, d]) / d[0]
    if keys == {"ss"} and isinstance(obj["ss"], dict):
        try:
            return np.concatenate([_flat(obj["ss"][k]).ravel() for k in "ABCD"])
        except KeyError:
            return Unreadable("a state-space system without its matrices")
    if keys == {"unsupported"}:
        return Unreadable(f"a {str(obj['unsupported'])[:60]}, which is no number or array")
    if keys == {"too_large"}:
        return Unreadable("a value too large to hand in")
    return Unreadable("unknown data")
