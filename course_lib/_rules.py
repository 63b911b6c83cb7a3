"""The rules of :func:`course_lib._validate.checked`: one object per parameter, with its
check, its conversion and the bad values it must reject.

Each rule is a frozen dataclass; :meth:`Rule.check` validates and converts a value from
outside course_lib, :meth:`Rule.coerce` only converts (a call nested in a checked
function), and :meth:`Rule.bad_values` lists values the rule must reject, from which
``tests/unit/test_bad_input.py`` builds its generated rows.

Examples
--------
>>> Positive().check("m", 2)
2.0
>>> Weight(definite=True).check("R", [[2.0, 0.0], [0.0, -1.0]])
Traceback (most recent call last):
...
ValueError: R must be positive definite, its smallest eigenvalue is -1
>>> Coefficients(keys=("m", "Iz"), positive=("m",)).check("c", {"m": 1, "Iz": 2.5})
{'m': 1.0, 'Iz': 2.5}
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._checks import (
    ArgumentTypeError,
    as_state_space,
    finite_array,
    finite_scalar,
    integer,
)

__all__ = [
    "Rule",
    "Real",
    "Positive",
    "NonNegative",
    "Integer",
    "Boolean",
    "Gain",
    "Array",
    "Square",
    "Weight",
    "Instance",
    "OneOf",
    "Coefficients",
    "LTI",
    "Text",
    "Record",
    "States",
]


Bad = tuple[str, Any, type[Exception]]


@dataclass(frozen=True)
class Rule:
    """Base rule: ``check`` validates and converts, ``coerce`` only converts (for calls
    from inside a checked function), ``bad_values`` lists values the rule must reject.

    ``optional=True`` lets ``None`` through (a documented default)."""

    optional: bool = False

    def check(self, name: str, value: Any) -> Any:
        return value

    def coerce(self, value: Any) -> Any:
        return value

    def dims(self) -> tuple[int | str | None, ...]:
        """The declared dimensions of an array argument (names included), () if none."""
        return ()

    def bad_values(self, good: Any) -> list[Bad]:
        return [] if self.optional else [("none", None, TypeError)]

    def __call__(self, name: str, value: Any) -> Any:
        if value is None and self.optional:
            return None
        return self.check(name, value)


@dataclass(frozen=True)
class Real(Rule):
    """A real number in an optional range; ``allow_inf`` lets +inf through (e.g. a time
    constant meaning "no integral action")."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    allow_inf: bool = False

    def check(self, name: str, value: Any) -> float:
        if self.allow_inf and isinstance(value, numbers.Real) and value == math.inf:
            return math.inf
        out = finite_scalar(name, value)
        lo, hi = self.low, self.high
        bad_lo = lo is not None and (out <= lo if self.low_open else out < lo)
        bad_hi = hi is not None and (out >= hi if self.high_open else out > hi)
        if bad_lo or bad_hi:
            raise ValueError(f"{name} must be {self.describe()}, got {out!r}")
        return out

    def describe(self) -> str:
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            lb, hb = "(" if self.low_open else "[", ")" if self.high_open else "]"
            return f"in {lb}{lo:g}, {hi:g}{hb}"
        if lo is not None:
            return f"> {lo:g}" if self.low_open else f">= {lo:g}"
        if hi is not None:
            return f"< {hi:g}" if self.high_open else f"<= {hi:g}"
        return "finite"

    def coerce(self, value: Any) -> Any:
        return value if value is None else float(value)

    def bad_values(self, good: Any) -> list[Bad]:
        out: list[Bad] = []
        if self.low is not None:
            label = "negative" if self.low == 0 else "below"
            out.append((label, self.low - 1.0 - abs(self.low), ValueError))
            if self.low_open:
                out.append(("zero" if self.low == 0 else "at_low", float(self.low), ValueError))
        if self.high is not None:
            out.append(("above", self.high + 1.0 + abs(self.high), ValueError))
        out.append(("nan", math.nan, ValueError))
        if not self.allow_inf:
            out.append(("inf", math.inf, ValueError))
        out.append(("str", "abc", TypeError))
        return out + super().bad_values(good)


def Positive(optional: bool = False, allow_inf: bool = False) -> Real:  # noqa: N802
    """A finite number > 0 (a physical magnitude).

    Parameters
    ----------
    optional : bool
        Let ``None`` through (a documented default).
    allow_inf : bool
        Let ``+inf`` through (e.g. a time constant meaning "no integral action").

    Returns
    -------
    Real
        The rule.
    """
    return Real(optional=optional, low=0.0, low_open=True, allow_inf=allow_inf)


def NonNegative(optional: bool = False) -> Real:  # noqa: N802
    """A finite number >= 0.

    Parameters
    ----------
    optional : bool
        Let ``None`` through (a documented default).

    Returns
    -------
    Real
        The rule.
    """
    return Real(optional=optional, low=0.0)


@dataclass(frozen=True)
class Integer(Rule):
    """An integer (not a bool), optionally >= ``minimum``."""

    minimum: int | None = None

    def check(self, name: str, value: Any) -> int:
        return integer(name, value, self.minimum)

    def bad_values(self, good: Any) -> list[Bad]:
        out: list[Bad] = [("float", 2.5, TypeError), ("str", "abc", TypeError)]
        if self.minimum is not None:
            out.insert(1, ("below_min", self.minimum - 1, ValueError))
        return out + super().bad_values(good)


@dataclass(frozen=True)
class Boolean(Rule):
    """``True`` or ``False`` (a numpy bool too), never a number or a string."""

    def check(self, name: str, value: Any) -> bool:
        if not isinstance(value, bool | np.bool_):
            raise ArgumentTypeError(f"{name} must be True or False, got {value!r}")
        return bool(value)

    def bad_values(self, good: Any) -> list[Bad]:
        return [("int", 1, TypeError), ("str", "yes", TypeError)] + super().bad_values(good)


@dataclass(frozen=True)
class Gain(Rule):
    """A finite real or complex scalar, returned as ``complex``."""

    def check(self, name: str, value: Any) -> complex:
        if isinstance(value, np.ndarray) and value.shape == () and value.dtype != object:
            value = value.item()
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Complex):
            raise ArgumentTypeError(
                f"{name} must be a real or complex number, got {type(value).__name__} {value!r}"
            )
        out = complex(value)
        if not (math.isfinite(out.real) and math.isfinite(out.imag)):
            raise ValueError(f"{name} must be finite, got {out!r}")
        return out

    def coerce(self, value: Any) -> Any:
        return value if value is None else complex(value)

    def bad_values(self, good: Any) -> list[Bad]:
        return [
            ("nan", math.nan, ValueError),
            ("inf", complex(math.inf, 0.0), ValueError),
            ("str", "abc", TypeError),
        ] + super().bad_values(good)


@dataclass(frozen=True)
class Array(Rule):
    """A finite array of numbers.

    ``shape`` may hold ``None`` for a free dimension or a name (``"n"``) for a dimension
    shared with the other parameters of the call that use the same name, e.g.
    ``A=Square(shape=("n", "n")), B=Array(shape=("n", "m")), K=Array(shape=("m", "n"))``.
    ``min_size`` is the least number of entries (1 by default: an empty array is
    refused, naming the parameter; 0 lets it through), ``positive`` asks every entry > 0,
    ``nonnegative`` every entry >= 0,
    ``increasing`` a strictly increasing array and ``equal_steps`` equal spacing;
    ``vector="column"`` (or ``"row"``) reads a 1-D array as a column (row) matrix;
    ``note`` is appended to the message of a failed ``increasing`` check.
    """

    shape: tuple[int | str | None, ...] | None = None
    ndim: int | None = None
    complex: bool = False
    min_size: int = 1
    positive: bool = False
    nonnegative: bool = False
    increasing: bool = False
    equal_steps: bool = False
    vector: str | None = None
    note: str = ""

    def _promote(self, arr: np.ndarray) -> np.ndarray:
        if self.vector is not None and arr.ndim == 1 and arr.size:
            return arr.reshape((-1, 1) if self.vector == "column" else (1, -1))
        return arr

    def check(self, name: str, value: Any) -> np.ndarray:
        empty = self.min_size == 0
        if self.vector is not None:
            value = self._promote(finite_array(name, value, None, None, self.complex, empty))
        arr = finite_array(name, value, self.shape, self.ndim, self.complex, empty)
        if arr.size < self.min_size:
            raise ValueError(f"{name} must hold at least {self.min_size} value(s), got {arr.size}")
        if self.positive and np.any(arr.real <= 0):
            raise ValueError(f"{name} must be > 0 in every entry")
        if self.nonnegative and np.any(arr.real < 0):
            raise ValueError(f"{name} must be >= 0 in every entry, got min {arr.real.min()!r}")
        if self.increasing and np.any(np.diff(arr.reshape(-1).real) <= 0):
            raise ValueError(f"{name} must be strictly increasing" + self.note)
        if self.equal_steps and arr.size > 2:
            steps = np.diff(arr.reshape(-1))
            if not np.allclose(steps, steps.mean()):
                raise ValueError(f"{name} must be equally spaced")
        return arr

    def coerce(self, value: Any) -> Any:
        if value is None:
            return None
        return self._promote(np.asarray(value, dtype=complex if np.iscomplexobj(value) else float))

    def dims(self) -> tuple[int | str | None, ...]:
        return self.shape or ()

    def _empty(self, good: np.ndarray) -> np.ndarray:
        """An array of the right number of dimensions without entries."""
        nd = len(self.shape) if self.shape is not None else self.ndim or max(1, good.ndim)
        return np.zeros((0,) * nd)

    def _wrong_shape(self, good: np.ndarray) -> np.ndarray | None:
        if self.shape is not None:
            fixed = [i for i, s in enumerate(self.shape) if isinstance(s, int)]
            if fixed:
                shape = [s if isinstance(s, int) else 1 for s in self.shape]
                shape[fixed[0]] += 1
                return np.ones(shape)
            return np.ones((1,) * (len(self.shape) + 1))
        if self.ndim is not None:
            return np.ones((1,) * (self.ndim + 1))
        return None

    def bad_values(self, good: Any) -> list[Bad]:
        arr = np.array(
            np.ones([s if isinstance(s, int) else 2 for s in (self.shape or (2,))])
            if good is None
            else good,
            dtype=complex if self.complex else float,
        )
        out: list[Bad] = []
        wrong = self._wrong_shape(arr)
        if wrong is not None:
            out.append(("shape", wrong, ValueError))
        for label, x in (("nan", math.nan), ("inf", math.inf)):
            bad = arr.copy()
            if bad.size:
                bad.reshape(-1)[0] = x
                out.append((label, bad, ValueError))
        if self.min_size >= 1:
            out.append(("empty", self._empty(arr), ValueError))
        if (self.positive or self.nonnegative) and arr.size:
            bad = arr.copy()
            bad.reshape(-1)[-1] = -1.0
            out.append(("negative_entry", bad, ValueError))
        if self.increasing and arr.size >= 2:
            out.append(("decreasing", arr[::-1].copy(), ValueError))
        if self.equal_steps and arr.size > 2:
            out.append(("unequal_steps", np.r_[arr[:-1], 2 * arr[-1] - arr[0]], ValueError))
        out.append(("str", "abc", TypeError))
        return out + super().bad_values(good)


@dataclass(frozen=True)
class Square(Array):
    """A finite square matrix, optionally ``n`` x ``n``."""

    n: int | str | None = None

    def dims(self) -> tuple[int | str | None, ...]:
        return (self.n, self.n) if isinstance(self.n, str) else ()

    def check(self, name: str, value: Any) -> np.ndarray:
        arr = finite_array(name, value, None, 2, self.complex, self.min_size == 0)
        n = self.n if isinstance(self.n, int) else None
        if arr.shape[0] != arr.shape[1] or (n is not None and arr.shape[0] != n):
            want = f"{n} x {n}" if n is not None else "square"
            raise ValueError(f"{name} must be {want}, got shape {arr.shape}")
        return arr

    def _wrong_shape(self, good: np.ndarray) -> np.ndarray | None:
        k = good.shape[0] if good.ndim == 2 else 2
        return np.ones((k, k + 1))

    def _empty(self, good: np.ndarray) -> np.ndarray:
        return np.zeros((0, 0))


@dataclass(frozen=True)
class Weight(Rule):
    """A weight or noise intensity: a number ``w`` (meaning ``w I``) or a symmetric
    square matrix, positive semidefinite (``definite=True``: positive definite). ``n``
    names the matrix's dimension, shared with other parameters (``Array(shape=("n",
    "m"))``). Returns the exactly symmetric part (a number stays a 0-d array)."""

    definite: bool = False
    n: int | str | None = None

    def dims(self) -> tuple[int | str | None, ...]:
        return (self.n, self.n) if isinstance(self.n, str) else ()

    def check(self, name: str, value: Any) -> np.ndarray:
        M = finite_array(name, value)
        if M.ndim == 0:
            M = M * np.eye(1)
        n = self.n if isinstance(self.n, int) else None
        if M.ndim != 2 or M.shape[0] != M.shape[1] or (n is not None and M.shape[0] != n):
            raise ValueError(
                f"{name} must be {'square' if n is None else f'{n} x {n}'} (or a number), "
                f"got shape {M.shape}"
            )
        scale = max(1.0, float(np.abs(M).max()))
        if not np.allclose(M, M.T, rtol=1e-10, atol=1e-12 * scale):
            raise ValueError(f"{name} must be symmetric")
        lam = np.linalg.eigvalsh(0.5 * (M + M.T))
        low = 1e-14 * float(lam.max()) if self.definite else -1e-12 * max(1.0, scale)
        if lam.min() <= low or (self.definite and lam.min() <= 0.0):
            kind = "definite" if self.definite else "semidefinite"
            raise ValueError(
                f"{name} must be positive {kind}, its smallest eigenvalue is {lam.min():.4g}"
            )
        return self.coerce(value)

    def coerce(self, value: Any) -> Any:
        M = np.asarray(value, dtype=float)
        return M if M.ndim == 0 else 0.5 * (M + M.T)

    def bad_values(self, good: Any) -> list[Bad]:
        k = np.shape(good)[0] if np.ndim(good) == 2 else 2
        out: list[Bad] = [
            ("shape", np.ones((k, k + 1)), ValueError),
            ("empty", np.zeros((0, 0)), ValueError),
            ("asymmetric", np.triu(np.ones((k, k))), ValueError),
            ("negative", -np.eye(k), ValueError),
            ("nan", math.nan, ValueError),
            ("str", "abc", TypeError),
        ]
        if self.definite:
            out.append(("singular", np.zeros((k, k)), ValueError))
        return out + super().bad_values(good)


@dataclass(frozen=True)
class Instance(Rule):
    """An instance of one of ``types`` (abstract types such as ``Callable`` and
    ``Mapping`` too); ``hint`` says where to get one (``"from cable_properties"``)."""

    types: tuple[Any, ...] = ()  # classes, or abstract types such as Callable
    hint: str = ""

    def check(self, name: str, value: Any) -> Any:
        if isinstance(value, self.types):
            return value
        want = " or ".join(t.__name__ for t in self.types)
        hint = f" ({self.hint})" if self.hint else ""
        raise ArgumentTypeError(f"{name} must be a {want}{hint}, got {type(value).__name__}")

    def bad_values(self, good: Any) -> list[Bad]:
        # a string is the wrong type, unless strings are the right one (a label)
        wrong: Bad = ("number", 1.0, TypeError) if isinstance("abc", self.types) else (
            "str", "abc", TypeError)  # fmt: skip
        return [wrong] + super().bad_values(good)


@dataclass(frozen=True)
class OneOf(Rule):
    """One of a fixed set of values (e.g. a convention's name)."""

    choices: tuple[Any, ...] = ()

    def check(self, name: str, value: Any) -> Any:
        plain = isinstance(value, str | numbers.Number)
        if plain and value in self.choices:
            return value
        kind = ValueError if plain else ArgumentTypeError
        raise kind(f"{name} must be one of {list(self.choices)}, got {value!r}")

    def bad_values(self, good: Any) -> list[Bad]:
        return [("unknown", "no-such-choice", ValueError)] + super().bad_values(good)


@dataclass(frozen=True)
class Coefficients(Rule):
    """A mapping of named coefficients (e.g. hydrodynamic derivatives), returned as a
    ``dict`` of floats in the order of ``keys``: every key of ``keys`` must be present
    and finite, the keys of ``positive`` > 0; other keys are ignored, or refused when
    ``extra=False``."""

    keys: tuple[str, ...] = ()
    positive: tuple[str, ...] = ()
    extra: bool = True

    def check(self, name: str, value: Any) -> dict[str, float]:
        if not isinstance(value, Mapping):
            raise ArgumentTypeError(
                f"{name} must be a mapping of coefficient names, got {type(value).__name__}"
            )
        missing = [k for k in self.keys if k not in value]
        unknown = sorted(set(value) - set(self.keys), key=str)
        if missing or (unknown and not self.extra):
            what = f"is missing {missing}" if missing else f"has unknown keys {unknown}"
            raise ValueError(f"{name} {what}; it needs {list(self.keys)}")
        out = {k: finite_scalar(f"{name}[{k!r}]", value[k]) for k in self.keys}
        for k in self.positive:
            if not out[k] > 0:
                raise ValueError(f"{name}[{k!r}] must be > 0, got {out[k]!r}")
        return out

    def coerce(self, value: Any) -> Any:
        return value if value is None else {k: float(value[k]) for k in self.keys}

    def bad_values(self, good: Any) -> list[Bad]:
        good = dict(good or {k: 1.0 for k in self.keys})
        out: list[Bad] = [("str", "abc", TypeError)]
        if self.keys:
            first = self.keys[0]
            out.append(("missing", {k: v for k, v in good.items() if k != first}, ValueError))
            out.append(("nan_entry", {**good, first: math.nan}, ValueError))
        if not self.extra:
            out.append(("unknown_key", {**good, "no_such_key": 1.0}, ValueError))
        for k in self.positive[:1]:
            out.append(("nonpositive_entry", {**good, k: -1.0}, ValueError))
        return out + super().bad_values(good)


@dataclass(frozen=True)
class LTI(Rule):
    """A python-control LTI system, TransferFunction or StateSpace (any form python-control
    accepts), converted to ``to`` ("ss", "tf" or None to keep it). ``siso`` and ``square``
    restrict the number of inputs and outputs; ``tuple4`` also accepts a tuple
    ``(A, B, C, D)`` (complex matrices allowed) when ``to="ss"`` (returned as that tuple
    of arrays). With ``to="ss"`` the matrices must be finite and the tuple's shapes
    consistent. ``scalar`` also accepts a finite real number (a static gain).
    """

    to: str | None = None
    siso: bool = False
    square: bool = False
    tuple4: bool = False
    scalar: bool = False

    def check(self, name: str, value: Any) -> Any:
        import control as ct

        if (
            self.scalar
            and isinstance(value, numbers.Number | np.generic)
            and not (isinstance(value, ct.TransferFunction | ct.StateSpace))
        ):
            return finite_scalar(name, value)  # a static gain
        if self.tuple4 and isinstance(value, tuple) and len(value) == 4:
            return self._matrices(name, value)
        if not isinstance(value, ct.TransferFunction | ct.StateSpace) or not value.isctime():
            raise ArgumentTypeError(
                f"{name} must be a continuous-time control.TransferFunction or "
                f"control.StateSpace, got {type(value).__name__}"
            )
        self._inputs_outputs(name, value.noutputs, value.ninputs)
        out = self.coerce(value)
        if self.to == "ss":
            self._matrices(name, (out.A, out.B, out.C, out.D))
        return out

    def _inputs_outputs(self, name: str, p: int, m: int) -> None:
        if self.siso and (m != 1 or p != 1):
            raise ValueError(f"{name} must be SISO, got {p} outputs x {m} inputs")
        if self.square and m != p:
            raise ValueError(f"{name} must be square (as many outputs as inputs), got {p} x {m}")

    def _matrices(self, name: str, value: tuple[Any, ...]) -> tuple[np.ndarray, ...]:
        a, b, c, d = (  # a static gain has no states: A, B, C may be empty, D not
            finite_array(f"{name}.{k}", x, None, 2, True, allow_empty=k != "D")
            for k, x in zip("ABCD", value, strict=True)
        )
        n = a.shape[0]
        if a.shape[1] != n or b.shape[0] != n or c.shape[1] != n or d.shape != (len(c), b.shape[1]):
            raise ValueError(
                f"{name} must be (A, B, C, D) of shapes (n, n), (n, m), (p, n), (p, m), got "
                f"{a.shape}, {b.shape}, {c.shape}, {d.shape}"
            )
        self._inputs_outputs(name, c.shape[0], b.shape[1])
        return a, b, c, d

    def coerce(self, value: Any) -> Any:
        import control as ct

        if self.tuple4 and isinstance(value, tuple):
            return tuple(np.asarray(x, complex if np.iscomplexobj(x) else float) for x in value)
        if self.to == "ss" and isinstance(value, ct.TransferFunction):
            return as_state_space(value)
        if self.to == "tf" and isinstance(value, ct.StateSpace):
            return ct.tf(value)
        return value

    def bad_values(self, good: Any) -> list[Bad]:
        import control as ct

        out: list[Bad] = [("str", "abc", TypeError)]
        if self.siso or self.square:
            out.append(("mimo_2x1", ct.ss(-np.eye(2), np.ones((2, 1)), np.eye(2), 0), ValueError))
        if self.to == "ss":
            out.append(("nan_matrix", ct.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]), ValueError))
        if self.tuple4:
            one = np.ones((1, 1))
            out.append(("tuple_nan", (np.full((1, 1), np.nan), one, one, one), ValueError))
            out.append(("tuple_shapes", (np.eye(2), np.ones((3, 1)), one, one), ValueError))
            none = np.zeros((1, 0))  # no inputs: B and D without columns
            out.append(("tuple_empty", (one, none, one, none), ValueError))
            if self.siso or self.square:
                out.append(("tuple_2x1", (one, one, np.ones((2, 1)), np.ones((2, 1))), ValueError))
        return out + super().bad_values(good)


@dataclass(frozen=True)
class Text(Rule):
    """A non-empty string (a name, a label, a key); ``example`` is quoted in the message
    (``Text(example="'P22'")``). A string of blanks is empty."""

    example: str = ""

    def check(self, name: str, value: Any) -> str:
        if not isinstance(value, str) or not value.strip():
            kind = ValueError if isinstance(value, str) else ArgumentTypeError
            eg = f" (e.g. {self.example})" if self.example else ""
            raise kind(
                f"{name} must be a non-empty string{eg}, got {type(value).__name__} {value!r}"
            )
        return value

    def bad_values(self, good: Any) -> list[Bad]:
        return [
            ("empty", "", ValueError),
            ("blank", "  ", ValueError),
            ("number", 1.0, TypeError),
        ] + super().bad_values(good)


@dataclass(frozen=True)
class Record(Rule):
    """An instance of the checked class ``of`` (a small dataclass describing one thing,
    such as a design sector), or its fields as a tuple in field order or as a mapping,
    which is built into one (so the class's own declaration checks it). A field's error
    names the parameter too (``sector: wn_max must be > wn_min = 0.5, got 0.3``)."""

    of: type | None = None

    def check(self, name: str, value: Any) -> Any:
        cls = self.of
        if cls is None or isinstance(value, cls):
            return value
        if not isinstance(value, tuple | list | Mapping):
            raise ArgumentTypeError(
                f"{name} must be a {cls.__name__} (or its fields as a tuple or a mapping), "
                f"got {type(value).__name__}"
            )
        try:
            return self.coerce(value)
        except ArgumentTypeError as exc:
            raise ArgumentTypeError(f"{name}: {exc}") from None
        except TypeError as exc:  # a wrong number of fields, or an unknown one
            raise ArgumentTypeError(f"{name}: {exc}") from None
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None

    def coerce(self, value: Any) -> Any:
        cls = self.of
        if cls is None or value is None or isinstance(value, cls):
            return value
        return cls(**value) if isinstance(value, Mapping) else cls(*value)

    def bad_values(self, good: Any) -> list[Bad]:
        return [("str", "abc", TypeError), ("no_fields", (), TypeError)] + super().bad_values(good)


@dataclass(frozen=True)
class States(Array):
    """One state vector of ``n`` entries, shape ``(n,)``, or several as the columns of an
    ``(n, k)`` array (a trajectory, or one state per vehicle); finite, returned with its
    shape (a function of it can answer in the same shape)."""

    n: int = 1

    def check(self, name: str, value: Any) -> np.ndarray:
        arr = finite_array(name, value, None, None, self.complex, self.min_size == 0)
        if arr.ndim not in (1, 2) or arr.shape[0] != self.n:
            raise ValueError(
                f"{name} must have shape ({self.n},) or ({self.n}, k), got {arr.shape}"
            )
        return arr

    def _wrong_shape(self, good: np.ndarray) -> np.ndarray | None:
        return np.ones(self.n + 1)

    def _empty(self, good: np.ndarray) -> np.ndarray:
        return np.zeros((self.n, 0))  # no state at all

    def bad_values(self, good: Any) -> list[Bad]:
        good = np.ones(self.n) if good is None else good
        return [("three_d", np.ones((self.n, 1, 1)), ValueError)] + super().bad_values(good)
