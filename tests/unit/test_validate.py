from typing import NamedTuple

import numpy as np
import pytest

from course_lib import _validate as v


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "1", None, True, [1.0], 1 + 2j])
def test_finite_scalar_rejects(bad):
    with pytest.raises(ValueError, match="speed"):
        v.finite_scalar("speed", bad)


def test_positive_and_ranges():
    assert v.positive("m", 2) == 2.0
    assert v.finite_scalar("x", np.float32(1.5)) == 1.5
    assert v.finite_scalar("x", np.array(2.0)) == 2.0
    with pytest.raises(ValueError, match="m must be > 0"):
        v.positive("m", 0)
    with pytest.raises(ValueError, match=r"zeta must be in \[0, 1\]"):
        v.in_range("zeta", 1.5, 0, 1)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        v.integer("n", 0, minimum=1)
    with pytest.raises(ValueError, match="n must be an integer"):
        v.integer("n", 1.0)


def test_arrays():
    a = v.finite_array("A", [[1, 2], [3, 4]], shape=(2, 2))
    assert a.dtype == float
    with pytest.raises(ValueError, match=r"A must have shape \(2, 2\)"):
        v.finite_array("A", [1, 2], shape=(2, 2))
    with pytest.raises(ValueError, match="A must contain only finite"):
        v.finite_array("A", [1, np.nan])
    with pytest.raises(ValueError, match="A must be real"):
        v.finite_array("A", [1j])
    with pytest.raises(ValueError, match="A must be an array of numbers"):
        v.finite_array("A", ["a", "b"])
    with pytest.raises(ValueError, match="A must be an array of numbers"):
        v.finite_array("A", "ab")
    with pytest.raises(ValueError, match="A must be square"):
        v.square_matrix("A", np.ones((2, 3)))


@v.checked(x=v.Positive(), A=v.Array(shape=(2, None)), k=v.Integer(minimum=1))
def _outer(x, A, k=1):
    return _inner(-x, A.tolist())


@v.checked(x=v.Positive())
def _partial(x, A):
    return _inner(x, A)  # A is not declared here: _inner must still check it


@v.checked(x=v.Positive(), A=v.Array(shape=(2, None)))
def _inner(x, A):
    return x, A


def test_checked_declares_checks_and_converts():
    x, A = _inner(2, [[1, 2], [3, 4]])
    assert x == 2.0 and isinstance(x, float) and A.dtype == float
    with pytest.raises(TypeError, match=r"\bx must be a real number"):
        _inner("a", np.eye(2))
    with pytest.raises(ValueError, match=r"\bx must be > 0"):
        _inner(0.0, np.eye(2))
    with pytest.raises(ValueError, match=r"\bA must have shape \(2, n\)"):
        _inner(1.0, np.eye(3))
    with pytest.raises(TypeError, match=r"\bk must be an integer"):
        _outer(1.0, np.eye(2), k=1.5)


def test_nested_calls_skip_the_checks_but_convert():
    # _outer passes -x (invalid for _inner) and a list: the nested call does not check it
    # again but still converts the list to an array
    x, A = _outer(1.0, np.eye(2))
    assert x == -1.0 and isinstance(A, np.ndarray)
    assert v.unchecked(_inner)(-3, "raw") == (-3, "raw")
    with pytest.raises(ValueError, match=r"\bA must have shape"):
        _partial(1.0, np.eye(3))


def test_declared_rules_generate_rows():
    rows = v.bad_input_rows(_inner, {"x": 1.0, "A": np.eye(2)})
    labels = {(p, label): exc for p, label, _, exc in rows}
    assert labels[("x", "str")] is TypeError and labels[("x", "zero")] is ValueError
    assert labels[("A", "shape")] is ValueError and labels[("A", "none")] is TypeError
    for p, _, bad, exc in rows:
        kwargs = {"x": 1.0, "A": np.eye(2)}
        kwargs[p] = bad
        with pytest.raises(exc, match=rf"\b{p}\b"):
            _inner(**kwargs)


class _Pair(NamedTuple):
    low: float
    high: float


@v.checked(pair=v.Instance(types=(_Pair,)), relations=[v.Compare("pair.low", "<", "pair.high")])
def _spread(pair):
    return pair.high - pair.low


def test_compare_an_attribute_of_a_parameter():
    assert _spread(_Pair(1.0, 3.0)) == 2.0
    with pytest.raises(ValueError, match=r"\bpair\.low must be < pair\.high = 1\.0, got 2\.0"):
        _spread(_Pair(2.0, 1.0))
    rows = v.bad_input_rows(_spread, {"pair": _Pair(1.0, 3.0)})
    [(param, label, bad, exc)] = [row for row in rows if row[1] == "relation"]
    assert (param, bad, exc) == ("pair", _Pair(3.0, 3.0), ValueError)
    with pytest.raises(exc, match=r"\bpair\b"):
        _spread(bad)


def test_rule_for_unknown_parameter_fails_at_import():
    with pytest.raises(TypeError, match="unknown parameters"):
        v.checked(y=v.Real())(lambda x: x)


def test_type_errors_are_value_errors_too():
    err = v.ArgumentTypeError("x")
    assert isinstance(err, TypeError) and isinstance(err, ValueError)


@v.checked(x=v.Positive())
def _forwarding(x, **options):
    return _inner(x, **options)


def test_forwarded_keywords_are_checked_by_the_callee():
    # **options is never declared, so _forwarding is no boundary: _inner checks A
    with pytest.raises(ValueError, match=r"\bA must have shape"):
        _forwarding(1.0, A=np.eye(3))


def test_forwarded_options_of_formation_verdicts_are_checked():
    import control as ct

    from course_lib import formation

    loop = ct.ss(ct.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ValueError, match=r"\bn\b"):
        formation.verdicts(loop, [1.0], n=2)
