"""Argument checks of :mod:`course_lib`, declared once per public parameter.

A public function declares the rule of each parameter in one place, the
:func:`checked` decorator::

    @checked(m=Positive(), xG=Real(), A=Array(shape=(2, 2)), P=LTI(siso=True))
    def f(m, xG, A, P): ...

The decorator checks (and converts: a list becomes a float array, an integer a float)
every declared argument before the body runs. The same declaration generates the
bad-input test rows (:func:`bad_input_rows`, used by ``tests/unit/test_bad_input.py``), so a
rule is written once and tested automatically.

* A wrong type raises :class:`ArgumentTypeError`, a ``TypeError`` (it also derives from
  ``ValueError``, so older callers that catch ``ValueError`` keep working); a wrong value
  raises ``ValueError``. Every message names the parameter and the allowed range.
* Calls from inside a checked function that declares a rule for *every* one of its
  parameters skip the checks of the callee (all the arguments were checked at that
  boundary): only the cheap conversion is applied. So an internal chain of public
  functions evaluated on a grid does not re-validate at every point. A function that
  declares only some of its parameters, or takes ``*args`` / ``**kwargs`` (forwarded
  unchecked), does not switch the inner checks off.
* Relations between parameters (``wn_max > wn_min``) are declared with :class:`Compare`
  or :class:`Relation` (``checked(relations=[...])``).

The scalar helpers (:func:`positive`, :func:`finite_array`, ...) are the building blocks
of the rules and stay usable on their own.

Examples
--------
>>> @checked(speed=Positive(), n=Integer(minimum=1))
... def legs(speed: float, n: int = 2) -> float:
...     return speed * n
>>> legs(1.5, n=3)
4.5
>>> legs(-1.0)
Traceback (most recent call last):
...
ValueError: speed must be > 0, got -1.0
>>> legs("fast")
Traceback (most recent call last):
...
course_lib._checks.ArgumentTypeError: speed must be a real number, got str 'fast'
>>> [label for _, label, _, _ in bad_input_rows(legs, {"speed": 1.0, "n": 2})][:4]
['negative', 'zero', 'nan', 'inf']
"""

from __future__ import annotations

import contextvars
import functools
import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, ParamSpec, TypeVar, cast

import numpy as np

from . import _rules
from ._checks import (
    ArgumentTypeError,
    as_state_space,
    finite_array,
    finite_scalar,
    in_range,
    integer,
    nonnegative,
    positive,
    square_matrix,
)
from ._rules import *  # noqa: F403  (the rule vocabulary, re-exported: one list, _rules.__all__)
from ._rules import Rule

__all__ = [
    "ArgumentTypeError",
    "Compare",
    "Relation",
    "checked",
    "unchecked",
    "declared",
    "bad_input_rows",
    "as_state_space",
    "finite_scalar",
    "positive",
    "nonnegative",
    "in_range",
    "finite_array",
    "square_matrix",
    "integer",
]
__all__ += _rules.__all__

P = ParamSpec("P")
R = TypeVar("R")
T = TypeVar("T", bound=Callable[..., Any])


# ---------------------------------------------------------------------------
# the decorator
# ---------------------------------------------------------------------------

_INSIDE = contextvars.ContextVar("course_lib_inside_checked", default=False)
_RULES: dict[Callable[..., Any], dict[str, Rule]] = {}
_RELATIONS: dict[Callable[..., Any], tuple[Any, ...]] = {}

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "!=": lambda a, b: a != b,
}


def _lookup(args: dict[str, Any], name: str) -> Any:
    """The argument ``name``, or the attribute of an argument ``"parameter.attribute"``."""
    root, _, attr = name.partition(".")
    value = args.get(root)
    return getattr(value, attr) if attr and value is not None else value


@dataclass(frozen=True)
class Compare:
    """A relation between two scalar parameters, ``a op b`` (``op`` one of
    ``<, <=, >, >=, !=``); ``b`` is a parameter's name or a number, ``scale`` multiplies
    ``b`` (``Compare("base_radius", "<=", "diameter", scale=0.5)``). A name may also be an
    attribute of a parameter, ``"parameter.attribute"`` (``Compare("unit_fin.M_w", "<",
    0.0)``). Declared with ``checked(relations=...)``; a violation raises ``ValueError``
    naming ``a``."""

    a: str
    op: str
    b: str | float
    scale: float = 1.0

    def names(self) -> set[str]:
        both = {self.a} | ({self.b} if isinstance(self.b, str) else set())
        return {name.partition(".")[0] for name in both}

    def _limit(self, args: dict[str, Any]) -> float | None:
        b = _lookup(args, self.b) if isinstance(self.b, str) else self.b
        return None if b is None else float(b) * self.scale

    def __call__(self, args: dict[str, Any]) -> None:
        a, limit = _lookup(args, self.a), self._limit(args)
        if a is None or limit is None or _OPS[self.op](float(a), limit):
            return
        what = f"{self.scale:g} {self.b}" if self.scale != 1.0 else f"{self.b}"
        what = f"{what} = {limit!r}" if isinstance(self.b, str) else what
        want = "nonzero" if (self.op, limit) == ("!=", 0.0) else f"{self.op} {what}"
        raise ValueError(f"{self.a} must be {want}, got {float(a)!r}")

    def bad_row(self, good: dict[str, Any]) -> tuple[str, Any] | None:
        limit = self._limit(good)
        if limit is None:
            return None
        step = 1.0 + abs(limit)
        value = {"<": limit, "<=": limit + step, ">": limit, ">=": limit - step, "!=": limit}
        root, _, attr = self.a.partition(".")
        if not attr:
            return root, value[self.op]
        obj = good.get(root)  # a copy of the good object with the attribute made bad
        if obj is None:
            return None
        change = {attr: value[self.op]}
        return root, obj._replace(**change) if hasattr(obj, "_replace") else replace(obj, **change)


@dataclass(frozen=True)
class Relation:
    """A relation a comparison cannot say: ``test`` takes the named arguments (defaults
    filled in) and raises ``ValueError`` naming a parameter; ``bad`` is one violating
    ``{parameter: value}`` (a generated bad-input row)."""

    test: Callable[..., None]
    bad: tuple[str, Any] | None = None

    @functools.cached_property
    def _parameters(self) -> tuple[str, ...]:
        return tuple(inspect.signature(self.test).parameters)  # once, not at every call

    def names(self) -> set[str]:
        return set(self._parameters)

    def __call__(self, args: dict[str, Any]) -> None:
        self.test(**{k: args.get(k) for k in self._parameters})

    def bad_row(self, good: dict[str, Any]) -> tuple[str, Any] | None:
        return self.bad


def _bind_dims(rules: dict[str, Rule], arguments: dict[str, Any]) -> None:
    """Check that the named dimensions (``"n"``) agree across the parameters."""
    seen: dict[str, tuple[int, str]] = {}
    for name, rule in rules.items():
        dims = rule.dims()
        arr = arguments.get(name)
        if not isinstance(arr, np.ndarray) or not any(isinstance(d, str) for d in dims):
            continue
        for axis, d in enumerate(dims):
            if not isinstance(d, str) or axis >= arr.ndim:
                continue
            if d not in seen:
                seen[d] = (arr.shape[axis], name)
            elif arr.shape[axis] != seen[d][0]:
                size, source = seen[d]
                want = ", ".join(str(x) if x is not None else "-" for x in dims)
                raise ValueError(
                    f"{name} must have shape ({want}) with {d} = {size} (the {d} of "
                    f"{source}), got {arr.shape}"
                )


def checked(
    **declarations: Rule | Sequence[Compare | Relation],
) -> Callable[[T], T]:
    """Declare the rule of each named parameter, and the relations between parameters;
    the wrapped function checks its arguments on a call from outside course_lib and only
    converts them on a call nested in a fully declared checked function.

    A class (a dataclass, say) can be decorated too: its ``__init__`` is wrapped, so a
    directly built object is checked like a function's arguments.

    Named dimensions of array rules (``shape=("n", "m")``) must agree across the
    parameters; ``relations`` are :class:`Compare` or :class:`Relation` objects, checked
    after the parameters' own rules.

    Parameters
    ----------
    **declarations : Rule or sequence of Compare/Relation
        One rule per parameter name; the keyword ``relations`` holds the relations.

    Returns
    -------
    decorator : callable
        Wraps a function (or a class's ``__init__``) and returns the same kind of object.

    Raises
    ------
    TypeError
        At decoration time, if a rule names no parameter or is not a :class:`Rule`.
    """
    given = declarations.pop("relations", ())
    if isinstance(given, Rule) or not all(isinstance(r, Compare | Relation) for r in given):
        raise TypeError(f"checked: relations must be Compare or Relation objects, got {given!r}")
    relations: tuple[Compare | Relation, ...] = tuple(given)
    rules: dict[str, Rule] = {}
    for name, rule in declarations.items():
        if not isinstance(rule, Rule):
            raise TypeError(f"checked: the rule of {name} must be a Rule, got {rule!r}")
        rules[name] = rule

    def decorate(target: T) -> T:
        if isinstance(target, type):
            init = _wrap(vars(target)["__init__"])
            type.__setattr__(target, "__init__", init)
            _RULES[target], _RELATIONS[target] = _RULES[init], _RELATIONS[init]
            return target
        return cast(T, _wrap(target))

    def _wrap(func: Callable[P, R]) -> Callable[P, R]:
        sig = inspect.signature(func)
        named = set(rules).union(*(rel.names() for rel in relations))
        unknown = named - set(sig.parameters)
        if unknown:
            raise TypeError(f"{func.__qualname__}: rules for unknown parameters {unknown}")
        defaults = {n: p.default for n, p in sig.parameters.items() if p.default is not p.empty}

        # Every parameter declared: inner calls may skip their checks. A ``*args`` or
        # ``**kwargs`` is never declared, so what it forwards is checked by the callee.
        params = {n for n in sig.parameters if n != "self"}
        boundary = set(rules) >= params

        @functools.wraps(func)
        def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
            try:
                bound = sig.bind(*args, **kwargs)
            except TypeError as exc:
                raise TypeError(f"{func.__qualname__}(): {exc}") from None
            inside = _INSIDE.get()
            arguments = bound.arguments
            for name, rule in rules.items():
                if name in arguments:
                    value = arguments[name]
                    arguments[name] = rule.coerce(value) if inside else rule(name, value)
            if not inside:
                _bind_dims(rules, arguments)
                full = {**defaults, **arguments}
                for rel in relations:
                    rel(full)
            if not boundary:
                return func(*bound.args, **bound.kwargs)
            token = _INSIDE.set(True)
            try:
                return func(*bound.args, **bound.kwargs)
            finally:
                _INSIDE.reset(token)

        _RULES[wrapper] = dict(rules)
        _RELATIONS[wrapper] = relations
        return wrapper

    return decorate


def unchecked(func: Callable[P, R]) -> Callable[P, R]:
    """The body of a :func:`checked` function, without any check or conversion.

    Parameters
    ----------
    func : callable
        A function decorated with :func:`checked` (any other callable is returned as is).

    Returns
    -------
    callable
        The undecorated function.
    """
    inner: Callable[P, R] = getattr(func, "__wrapped__", func)
    return inner


def declared(func: Callable[..., Any]) -> dict[str, Rule]:
    """The rules :func:`checked` declared for ``func``.

    Parameters
    ----------
    func : callable
        A checked function or class.

    Returns
    -------
    dict of str to Rule
        The rule of each declared parameter (empty if none).
    """
    return _RULES.get(func, {})


def bad_input_rows(
    func: Callable[..., Any], good: dict[str, Any]
) -> list[tuple[str, str, Any, type[Exception]]]:
    """The bad-input test rows generated from the declarations of ``func``.

    Parameters
    ----------
    func : callable
        A checked function or class.
    good : dict
        One valid set of keyword arguments (used to shape the bad arrays).

    Returns
    -------
    list of (parameter, label, bad value, expected exception)
        One row for every bad value of every declared rule, every named dimension a
        parameter shares with an earlier one, and every relation.
    """
    rows = []
    seen: set[str] = set()
    for name, rule in declared(func).items():
        for label, value, exc in rule.bad_values(good.get(name)):
            rows.append((name, label, value, exc))
        dims = rule.dims()
        arr = good.get(name)
        for d in dict.fromkeys(x for x in dims if isinstance(x, str)):
            if d in seen and arr is not None:
                shape = [k + (dims[i] == d) for i, k in enumerate(np.shape(arr))]
                rows.append((name, f"dim_{d}", np.ones(shape), ValueError))
            seen.add(d)
    for rel in _RELATIONS.get(func, ()):
        row = rel.bad_row(good)
        if row is not None:
            rows.append((row[0], "relation", row[1], ValueError))
    return rows
