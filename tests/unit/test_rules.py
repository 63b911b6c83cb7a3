"""The rules of :mod:`course_lib._rules`: each one rejects what it must, accepts what it
must, and its generated bad values really are rejected (checked on random inputs)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from course_lib import _validate as v


def _rejects_every_bad_value(rule: v.Rule, good: object, name: str = "W") -> None:
    for label, bad, exc in rule.bad_values(good):
        with pytest.raises(exc, match=rf"\b{name}\b"):
            rule(name, bad)
        assert label


# --- Weight: against an independent test (Cholesky of the symmetric matrix) ----------


def _cholesky_ok(M: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return False
    return True


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(1, 5),
    seed=st.integers(0, 2**32 - 1),
    shift=st.floats(-3.0, 3.0),
)
def test_weight_definite_agrees_with_cholesky(n: int, seed: int, shift: float) -> None:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, n))
    M = X @ X.T / n + shift * np.eye(n)
    lam_min = np.linalg.eigvalsh(M).min()
    if abs(lam_min) < 1e-6:  # too close to call either way
        return
    if _cholesky_ok(M):
        out = v.Weight(definite=True).check("W", M)
        np.testing.assert_allclose(out, M)
        assert np.array_equal(out, out.T)
    else:
        with pytest.raises(ValueError, match=r"\bW must be positive definite"):
            v.Weight(definite=True).check("W", M)


@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 5), rank=st.integers(0, 5), seed=st.integers(0, 2**32 - 1))
def test_weight_semidefinite_accepts_low_rank(n: int, rank: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, min(rank, n)))
    M = X @ X.T  # positive semidefinite of rank <= rank
    np.testing.assert_allclose(v.Weight().check("W", M), M, atol=1e-12)
    if rank >= 1 and np.linalg.eigvalsh(M).max() > 1e-6:
        with pytest.raises(ValueError, match="semidefinite"):
            v.Weight().check("W", -M)
    if n >= 2 and rank >= 1:
        with pytest.raises(ValueError, match="symmetric"):
            v.Weight().check("W", M + np.triu(np.ones((n, n)), 1))


def test_weight_numbers_shapes_and_dims() -> None:
    assert v.Weight(definite=True).check("R", 2).ndim == 0
    with pytest.raises(ValueError, match=r"R must be 3 x 3"):
        v.Weight(n=3).check("R", np.eye(2))
    _rejects_every_bad_value(v.Weight(definite=True), np.eye(2))
    _rejects_every_bad_value(v.Weight(), np.eye(3))

    @v.checked(A=v.Square(n="n"), Q=v.Weight(n="n"))
    def f(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
        return Q

    assert f(np.eye(2), 1.0) == 1.0  # a number fits every n
    with pytest.raises(ValueError, match=r"\bQ must have shape \(n, n\) with n = 2"):
        f(np.eye(2), np.eye(3))


# --- Coefficients ------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(values=st.dictionaries(st.sampled_from("abcd"), st.floats(-5, 5), min_size=0, max_size=4))
def test_coefficients_accept_exactly_the_complete_finite_sets(values: dict[str, float]) -> None:
    rule = v.Coefficients(keys=("a", "b"), positive=("a",), extra=False)
    complete = {"a", "b"} <= set(values)
    clean = set(values) <= {"a", "b"}
    if complete and clean and values["a"] > 0:
        assert rule.check("c", values) == {"a": values["a"], "b": values["b"]}
    else:
        with pytest.raises(ValueError, match=r"\bc\b"):
            rule.check("c", values)


def test_coefficients_extra_keys_ignored_by_default_and_bad_values() -> None:
    rule = v.Coefficients(keys=("m", "x"), positive=("m",))
    assert rule.check("c", {"m": 1, "x": -2, "note": "ignored"}) == {"m": 1.0, "x": -2.0}
    with pytest.raises(TypeError, match=r"\bc must be a mapping"):
        rule.check("c", [("m", 1.0)])
    _rejects_every_bad_value(rule, {"m": 1.0, "x": 0.0}, name="c")


# --- Boolean, Instance, OneOf ------------------------------------------------------


@pytest.mark.parametrize("bad", [0, 1, 1.0, "True", None, np.int64(1)])
def test_boolean_refuses_numbers_and_strings(bad: object) -> None:
    with pytest.raises(TypeError, match=r"\bflag must be True or False"):
        v.Boolean().check("flag", bad)


def test_boolean_accepts_numpy_bools() -> None:
    assert v.Boolean().check("flag", np.bool_(True)) is True


def test_instance_takes_abstract_types_and_hints() -> None:
    rule = v.Instance(types=(Callable,), hint="r(x) in metres")
    f = rule.check("radius", abs)
    assert f is abs
    with pytest.raises(TypeError, match=r"radius must be a Callable \(r\(x\) in metres\), got int"):
        rule.check("radius", 3)


def test_instance_bad_values_are_of_a_wrong_type() -> None:
    for rule in (v.Instance(types=(str,)), v.Instance(types=(Callable,))):
        for _label, value, exc in rule.bad_values(None):
            assert exc is TypeError
            with pytest.raises(TypeError, match=r"\blabel\b"):
                rule("label", value)


def test_one_of_value_and_type_errors() -> None:
    rule = v.OneOf(choices=(-1, 1))
    assert rule.check("direction", -1) == -1
    with pytest.raises(ValueError, match="direction must be one of"):
        rule.check("direction", 0)
    with pytest.raises(TypeError, match="direction must be one of"):
        rule.check("direction", [1])


# --- a checked class -------------------------------------------------------------------


@v.checked(m=v.Positive(), weights=v.Array(ndim=1, nonnegative=True), flag=v.Boolean())
@dataclass(frozen=True)
class _Body:
    m: float
    weights: np.ndarray
    flag: bool = False


def test_checked_class_checks_and_converts_its_fields() -> None:
    body = _Body(2, [0.0, 1.0])
    assert body.m == 2.0 and isinstance(body.m, float)
    assert isinstance(body.weights, np.ndarray) and body.flag is False
    with pytest.raises(ValueError, match=r"\bm must be > 0"):
        _Body(-1.0, [1.0])
    with pytest.raises(ValueError, match=r"\bweights must be >= 0 in every entry"):
        _Body(1.0, [1.0, -0.5])
    with pytest.raises(TypeError, match=r"_Body.__init__\(\)"):
        _Body(**{})
    rows = v.bad_input_rows(_Body, {"m": 1.0, "weights": np.ones(2), "flag": True})
    assert {p for p, *_ in rows} == {"m", "weights", "flag"}
    for p, _, bad, exc in rows:
        kwargs = {"m": 1.0, "weights": np.ones(2), "flag": True, p: bad}
        with pytest.raises(exc, match=rf"\b{p}\b"):
            _Body(**kwargs)


# --- Text (lib-steer) -------------------------------------------------------------------


@pytest.mark.parametrize("good", ["P22", " K ", "kp"])
def test_text_keeps_a_nonempty_string(good: str) -> None:
    assert v.Text().check("name", good) == good


def test_text_type_and_value_errors() -> None:
    rule = v.Text(example="'P22'")
    with pytest.raises(TypeError, match=r"problem must be a non-empty string \(e.g. 'P22'\)"):
        rule.check("problem", 22)
    with pytest.raises(ValueError, match=r"problem must be a non-empty string"):
        rule.check("problem", "   ")
    assert not isinstance(_raised(rule, "problem", ""), TypeError)
    _rejects_every_bad_value(rule, "P22", name="problem")
    assert v.Text(optional=True)("label", None) is None


def _raised(rule: v.Rule, name: str, value: object) -> Exception:
    try:
        rule(name, value)
    except Exception as exc:  # noqa: BLE001 - the test inspects the exception's type
        return exc
    raise AssertionError("no exception")


# --- Record ----------------------------------------------------------------------------


@v.checked(lo=v.Real(), hi=v.Real(), relations=[v.Compare("hi", ">", "lo")])
@dataclass(frozen=True)
class _Band:
    lo: float
    hi: float


def test_record_builds_the_class_from_a_tuple_or_a_mapping() -> None:
    rule = v.Record(of=_Band)
    band = _Band(1.0, 2.0)
    assert rule.check("band", band) is band
    assert rule.check("band", (1, 2)) == band == rule.check("band", {"lo": 1, "hi": 2})
    with pytest.raises(ValueError, match=r"^band: hi must be > lo"):
        rule.check("band", (2.0, 1.0))
    with pytest.raises(TypeError, match=r"^band: "):
        rule.check("band", (1.0,))
    with pytest.raises(TypeError, match=r"band must be a _Band \(or its fields"):
        rule.check("band", 1.5)
    _rejects_every_bad_value(rule, band, name="band")
    assert v.Record(of=_Band, optional=True)("band", None) is None


# --- States: one state vector or states by columns --------------------------------------


def test_states_accepts_a_vector_or_columns_and_keeps_the_shape() -> None:
    rule = v.States(n=4)
    assert rule.check("x", [1, 2, 3, 4]).shape == (4,)
    assert rule.check("x", np.ones((4, 7))).shape == (4, 7)
    for bad in (np.ones(3), np.ones((3, 4)), np.ones((4, 1, 1)), np.ones(())):
        with pytest.raises(ValueError, match=r"\bx must have shape \(4,\) or \(4, k\)"):
            rule.check("x", bad)
    _rejects_every_bad_value(rule, np.ones(4), name="x")
    _rejects_every_bad_value(v.States(n=2), None, name="u")


# --- LTI: the matrices of a tuple (A, B, C, D) and of a state-space system -------------


def test_lti_checks_the_matrices_of_a_tuple_and_of_a_state_space() -> None:
    import control as ct

    rule = v.LTI(to="ss", square=True, tuple4=True)
    a, b, _, _ = rule.check("G", ([[1j]], [[1]], [[1]], [[0]]))
    assert a.dtype == complex and b.dtype == float
    with pytest.raises(ValueError, match=r"\bG must be \(A, B, C, D\) of shapes"):
        rule.check("G", (np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1))))
    with pytest.raises(ValueError, match=r"\bG must be square"):
        rule.check("G", (np.eye(2), np.ones((2, 1)), np.ones((2, 2)), np.zeros((2, 1))))
    with pytest.raises(ValueError, match=r"\bG\.A must contain only finite"):
        rule.check("G", ct.ss([[np.inf]], [[1.0]], [[1.0]], [[0.0]]))
    assert isinstance(rule.check("G", ct.tf([1.0], [1.0, 1.0])), ct.StateSpace)
    _rejects_every_bad_value(rule, None, name="G")


# --- empty arrays: every array rule names the parameter ------------------------------

_ARRAY_RULES = [
    v.Array(),
    v.Array(ndim=1, complex=True),
    v.Array(shape=("n", "m"), vector="column"),
    v.Array(shape=(2, 2)),
    v.Array(positive=True),
    v.Square(),
    v.Square(n="n", complex=True),
    v.Weight(),
    v.Weight(definite=True, n="p"),
    v.States(n=3),
]
_EMPTIES = [np.zeros(0), [], np.zeros((0, 0)), np.zeros((2, 0)), np.zeros((0, 3)), [[]]]


@pytest.mark.parametrize("rule", _ARRAY_RULES, ids=repr)
@pytest.mark.parametrize("empty", _EMPTIES, ids=lambda e: str(np.shape(e)))
def test_every_array_rule_refuses_an_empty_array_naming_the_parameter(rule, empty) -> None:
    """numpy's own "zero-size array" message (or a range such as "[1, 0]") named nothing;
    an empty array is refused by the rule, its message naming the parameter."""
    with pytest.raises(ValueError, match=r"\bx_in\b"):
        rule("x_in", empty)


@pytest.mark.parametrize("rule", _ARRAY_RULES, ids=repr)
def test_every_array_rule_lists_the_empty_array_among_its_bad_values(rule) -> None:
    assert "empty" in [label for label, _, _ in rule.bad_values(None)]
    _rejects_every_bad_value(rule, None)


def test_an_empty_array_passes_only_where_declared_and_a_static_gain_has_no_states() -> None:
    assert v.Array(min_size=0)("x", []).shape == (0,)
    assert v.Square(min_size=0)("A", np.zeros((0, 0))).shape == (0, 0)
    none = np.zeros((0, 0))
    a, b, c, d = v.LTI(to="ss", tuple4=True)(
        "sys", (none, np.zeros((0, 1)), np.zeros((1, 0)), [[2.0]])
    )
    assert a.shape == (0, 0) and d.shape == (1, 1)
    with pytest.raises(ValueError, match=r"\bsys\.D\b"):
        v.LTI(to="ss", tuple4=True)(
            "sys", (none, np.zeros((0, 0)), np.zeros((1, 0)), np.zeros((1, 0)))
        )
