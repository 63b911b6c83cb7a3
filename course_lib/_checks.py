"""The building blocks of :mod:`course_lib._validate`: scalar and array checks that name
the parameter, and the conversions used by internal callers.

Examples
--------
>>> positive("m", 2)
2.0
>>> finite_array("A", [[1, 2]], shape=(1, None)).shape
(1, 2)
>>> finite_array("t", [])
Traceback (most recent call last):
...
ValueError: t must not be empty, got shape (0,)
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong type (a ``TypeError``; also a ``ValueError`` for callers
    written before the two were told apart)."""


# ---------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------


def finite_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a float; wrong type: ArgumentTypeError, NaN/inf: ValueError."""
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype != object:
        value = value.item()
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real | np.generic):
        raise ArgumentTypeError(
            f"{name} must be a real number, got {type(value).__name__} {value!r}"
        )
    if isinstance(value, complex | np.complexfloating):
        raise ArgumentTypeError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def positive(name: str, value: Any) -> float:
    """A finite number > 0."""
    out = finite_scalar(name, value)
    if out <= 0.0:
        raise ValueError(f"{name} must be > 0, got {out!r}")
    return out


def nonnegative(name: str, value: Any) -> float:
    """A finite number >= 0."""
    out = finite_scalar(name, value)
    if out < 0.0:
        raise ValueError(f"{name} must be >= 0, got {out!r}")
    return out


def in_range(
    name: str,
    value: Any,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """A finite number in [low, high] (ends open on request)."""
    out = finite_scalar(name, value)
    bad_low = out <= low if low_open else out < low
    bad_high = out >= high if high_open else out > high
    if bad_low or bad_high:
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ValueError(f"{name} must be in {lb}{low}, {high}{hb}, got {out!r}")
    return out


def integer(name: str, value: Any, minimum: int | None = None) -> int:
    """An integer (not a bool), optionally >= minimum."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise ArgumentTypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {out}")
    return out


def finite_array(
    name: str,
    value: Any,
    shape: Sequence[int | str | None] | None = None,
    ndim: int | None = None,
    allow_complex: bool = False,
    allow_empty: bool = False,
) -> np.ndarray:
    """Return ``value`` as a float (or complex) array of the given shape.

    ``shape`` may hold ``None`` (or a name such as ``"n"``, which :func:`checked` binds
    across parameters) for a free dimension, e.g. ``(None, 2)``. An array without
    entries is refused, naming ``name``, unless ``allow_empty``.
    """
    if value is None or isinstance(value, str | bytes):
        raise ArgumentTypeError(
            f"{name} must be an array of numbers, got {type(value).__name__} {value!r}"
        )
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged nested lists
        raise ValueError(f"{name} must be a rectangular array of numbers") from exc
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise ArgumentTypeError(f"{name} must be an array of numbers, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        if not allow_complex:
            raise ArgumentTypeError(f"{name} must be real, got complex values")
        arr = arr.astype(complex)
    else:
        arr = arr.astype(float)
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if shape is not None:
        if arr.ndim != len(shape) or any(
            isinstance(s, int) and s != a for s, a in zip(shape, arr.shape, strict=False)
        ):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape)
            want += ",)" if len(shape) == 1 else ")"
            raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.size == 0 and not allow_empty:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite numbers (no NaN or inf)")
    return arr


def square_matrix(name: str, value: Any, n: int | None = None) -> np.ndarray:
    """A finite real square matrix, optionally n x n."""
    arr = finite_array(name, value, ndim=2)
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be square, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must be {n} x {n}, got shape {arr.shape}")
    return arr


def as_array(value: ArrayLike) -> np.ndarray:
    """``value`` as a float or complex ndarray (no checks), for internal callers."""
    return np.asarray(value, dtype=complex if np.iscomplexobj(value) else float)


def as_state_space(sys: Any) -> Any:
    """A python-control StateSpace for a StateSpace or TransferFunction (SISO or MIMO).

    A MIMO TransferFunction, which python-control converts only with Slycot, is realised
    entry by entry (block-diagonal A, one block per entry of G): a valid realisation with
    the same transfer matrix, not a minimal one.
    """
    import control as ct

    if isinstance(sys, ct.StateSpace):
        return sys
    if sys.ninputs == 1 and sys.noutputs == 1:
        return ct.ss(sys)
    p, m = sys.noutputs, sys.ninputs
    blocks = [[ct.ss(ct.tf(sys.num[i][j], sys.den[i][j])) for j in range(m)] for i in range(p)]
    sizes = [blk.nstates for row in blocks for blk in row]
    n = sum(sizes)
    a, b, c, d = np.zeros((n, n)), np.zeros((n, m)), np.zeros((p, n)), np.zeros((p, m))
    k = 0
    for i in range(p):
        for j in range(m):
            blk = blocks[i][j]
            q = blk.nstates
            a[k : k + q, k : k + q] = blk.A
            b[k : k + q, j] = blk.B[:, 0]
            c[i, k : k + q] = blk.C[0, :]
            d[i, j] = blk.D[0, 0]
            k += q
    return ct.ss(a, b, c, d)
