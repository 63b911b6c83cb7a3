"""The hand-in adapters (course_lib.handin): each kind of result a method test hands in,
on its own, and hostile values that lie or raise. No kernel, no nbgrader: cheap."""

from __future__ import annotations

import json
import math
from collections import namedtuple

import control
import numpy as np
import pytest

from course_lib import handin
from course_lib.cables_properties import CableProperties
from course_lib.handin import Record, System, Unreadable, compare, to_plain, value_of
from course_lib.steering import PIDGains

FLOOR, RTOL = 1e-12, 1e-3


def wire(value, room=handin._RESULT_ROOM):
    """What the grader reads back: to_plain, strict JSON out and in, value_of."""
    text = json.dumps(to_plain(value, room), allow_nan=False)
    return value_of(json.loads(text))


def same(got, want):
    return compare("PX", "f", wire(got), wire(want), FLOOR, RTOL)


# ---------------------------------------------------------------- one adapter each


def test_registry_order_and_first_match():
    names = [a.__name__ for a in handin.ADAPTERS]
    assert names[0] == "_missing" and names[-1] == "_sequence"
    # a named tuple is a record, not an array, because records come first
    assert names.index("_record") < names.index("_numeric_array")
    for adapter in handin.ADAPTERS:
        assert adapter(object(), handin._Converter(9)) is handin._NOT_MINE


def test_missing():
    assert handin._missing(None, None) == {"missing": True}
    assert handin._missing(..., None) == {"missing": True}
    assert handin._missing(0, None) is handin._NOT_MINE


def test_boolean_and_text():
    assert handin._boolean(np.bool_(True), None) is True
    assert handin._boolean(1, None) is handin._NOT_MINE

    class Sly(str):
        def __str__(self):
            return "lie"

    assert handin._text(Sly("stable"), None) == "stable"


def test_number_keeps_an_infinite_critical_gain_and_its_sign():
    conv = handin._Converter(9)
    assert handin._number(2, conv) == 2.0
    assert handin._number(np.float32(0.5), conv) == 0.5
    assert handin._number(math.inf, conv) == {"nonfinite": "inf"}
    assert handin._number(-math.inf, conv) == {"nonfinite": "-inf"}
    assert handin._number(math.nan, conv) == {"nonfinite": "nan"}
    assert handin._number(10**400, conv) == {"nonfinite": "inf"}
    assert handin._number(complex(1, math.inf), conv) == {"nonfinite": True}
    assert handin._number("1", conv) is handin._NOT_MINE
    assert same(math.inf, math.inf) == (True, "")
    assert not same(1e300, math.inf)[0]
    assert not same(-math.inf, math.inf)[0]
    assert same(2.0005, 2.0)[0] and not same(2.01, 2.0)[0]


def test_nan_is_never_accepted():
    assert not same(math.nan, 2.0)[0]
    ok, why = same(2.0, math.nan)  # a reference that is NaN is a course error
    assert not ok and "course error" in why


def test_system_adapter_gives_coefficients_or_matrices():
    conv = handin._Converter(9)
    tf = handin._system(control.tf([2.0], [2.0, 4.0]), conv)
    assert set(tf) == {"tf"} and tf["tf"]["den"][0][0]["re"] == [2.0, 4.0]
    ss = handin._system(control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.0]]), conv)
    assert set(ss["ss"]) == set("ABCD")
    assert handin._system(np.eye(2), conv) is handin._NOT_MINE


def test_systems_compare_by_frequency_response_not_coefficients():
    G = control.tf([1.0, 2.0], [1.0, 3.0, 2.0])
    # the same system: scaled coefficients, a state-space realisation, a common factor
    assert same(control.tf([2.0, 4.0], [2.0, 6.0, 4.0]), G) == (True, "")
    assert same(control.ss(G), G) == (True, "")
    assert same(G, control.ss(G)) == (True, "")
    assert same(control.tf([1.0], [1.0, 1.0]), G)[0]  # (s+2)/((s+1)(s+2)) = 1/(s+1)
    ok, why = same(control.tf([1.0, 2.0], [1.0, 3.0, 2.1]), G)
    assert not ok and "frequency response" in why
    ok, why = same(np.array([1.0, 2.0]), G)
    assert not ok and "expected a system" in why
    # MIMO state space: ports must agree
    A, B = [[-1.0, 0.0], [0.0, -2.0]], np.eye(2)
    mimo = control.ss(A, B, np.eye(2), np.zeros((2, 2)))
    assert same(mimo, mimo)[0]
    assert "outputs, inputs" in same(G, mimo)[1]


def test_frequency_grid_spans_the_reference_poles():
    sys_ = wire(control.tf([1.0], [1.0, 0.1]))
    w = handin.frequency_grid(sys_)
    assert w.size == handin.GRID_POINTS
    assert w[0] == pytest.approx(1e-3) and w[-1] == pytest.approx(10.0)
    # an integrator: the pole at 0 is no mark; a reference pole on the grid is skipped
    assert same(control.tf([1.0], [1.0, 0.0]), control.tf([1.0], [1.0, 0.0]))[0]
    osc = control.tf([1.0], [1.0, 0.0, 1.0])  # poles at +-1j: |G(j1)| infinite
    assert same(osc, osc)[0]


def test_record_adapter_pid_gains_cable_properties_and_named_tuples():
    gains = PIDGains(Kp=1.5, Ki=0.02, Kd=30.0, time_scale=12.0)
    plain = to_plain(gains)
    assert plain["record"] == "PIDGains" and set(plain["fields"]) == {
        "Kp",
        "Ki",
        "Kd",
        "time_scale",
    }
    assert same(gains, gains) == (True, "")
    off = PIDGains(Kp=1.5, Ki=0.02, Kd=31.0, time_scale=12.0)
    assert same(off, gains) == (False, "field Kd")
    # a dict with the same fields is the same answer; other fields are not
    assert same(dict(Kp=1.5, Ki=0.02, Kd=30.0, time_scale=12.0), gains)[0]
    ok, why = same(dict(Kp=1.5), gains)
    assert not ok and "fields Kd, Ki, Kp, time_scale" in why
    # a plain tuple is compared in the fields' order (a stub may ask for "-> (Kp, Ki, ...)")
    assert same((1.5, 0.02, 30.0, 12.0), gains) == (True, "")
    assert same((0.02, 1.5, 30.0, 12.0), gains) == (False, "part 1")
    ok, why = same((1.5, 0.02, 30.0), gains)
    assert not ok and "PIDGains (Kp, Ki, Kd, time_scale)" in why
    cable = CableProperties(diameter=0.02, modulus=1e11, density=7800.0)
    assert set(to_plain(cable)["fields"]) >= {"diameter", "modulus", "added_mass_coefficient"}
    assert same(cable, cable)[0]
    other = CableProperties(diameter=0.021, modulus=1e11, density=7800.0)
    assert same(other, cable) == (False, "field diameter")
    Pair = namedtuple("Pair", "gain omega")
    assert to_plain(Pair(2.0, 0.5))["fields"] == {"gain": 2.0, "omega": 0.5}


def test_nyquist_result_hands_in_its_verdict_only():
    from course_lib.nyquist import det_nyquist

    loop = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    result = det_nyquist(loop, 2.0)
    plain = to_plain(result)
    assert set(plain["fields"]) == {"count", "open_loop_rhp", "closed_loop_rhp", "stable"}
    assert same(result, result)[0]
    fake = dict(count=1.0, open_loop_rhp=0.0, closed_loop_rhp=1.0, stable=False)
    ok, why = same(fake, result)
    assert not ok and why.startswith("field")


def test_formation_verdict_is_a_record():
    from course_lib.formation_stability import Verdict

    v = Verdict(lam=1 + 1j, count=0, open_loop_rhp=0, nyquist_rhp=0, pole_rhp=0,
                max_real=-0.5, stable=True)  # fmt: skip
    assert same(v, v)[0]
    assert same(Verdict(1 + 1j, 0, 0, 0, 0, -0.5, False), v) == (False, "field stable")


def test_sequence_of_differently_shaped_arrays():
    parts = (np.ones((2, 2)), np.arange(3.0), 4.0)
    plain = to_plain(parts)
    assert set(plain) == {"list"} and plain["list"][1]["shape"] == [3]
    assert same(parts, parts) == (True, "")
    assert same([np.ones((2, 2)), np.arange(3.0), 4.0], parts)[0]  # list or tuple alike
    moved = (np.ones((2, 2)), np.arange(3.0) + 1, 4.0)
    assert same(moved, parts) == (False, "part 2")
    ok, why = same((np.ones((2, 2)), np.arange(3.0)), parts)
    assert not ok and "expected 3 parts" in why
    ok, why = same(np.ones(3), parts)
    assert not ok and "3 parts" in why
    ok, why = same(parts, np.ones(3))
    assert not ok and "list of parts" in why
    # equal shapes still make one array (as before)
    assert set(to_plain((np.ones(2), np.zeros(2)))) == {"shape", "re"}


def test_a_system_inside_a_record_and_a_list_fits_the_readers_depth():
    design = {"plant": control.tf([1.0], [1.0, 1.0]), "gains": [np.ones(2), 1.0]}
    plain = to_plain(design, handin._RESULT_ROOM)
    # a result sits 3 levels deep in its hand-in: the reader refuses more than MAX_JSON_DEPTH
    assert handin._json_depth(plain) + 3 <= handin.MAX_JSON_DEPTH
    assert "too_deep" not in json.dumps(plain)
    assert compare("PX", "f", value_of(plain), wire(design), FLOOR, RTOL) == (True, "")


# ---------------------------------------------------------------- hostile values


class LiesEverywhere:
    """An object whose conversions lie or raise."""

    def __eq__(self, other):
        return True

    __hash__ = object.__hash__

    def __float__(self):
        raise RuntimeError("no float")

    def __array__(self, dtype=None, copy=None):
        raise RuntimeError("no array")


class ArrayThatLies:
    def __array__(self, dtype=None, copy=None):
        return "not an array"


class FloatThatLies(float):
    def __float__(self):
        raise RuntimeError("lie")


class FieldRaises:
    __dataclass_fields__: dict = {}

    @property
    def Kp(self):  # noqa: N802
        raise RuntimeError("boom")


@pytest.mark.parametrize(
    "value",
    [
        LiesEverywhere(),
        ArrayThatLies(),
        [LiesEverywhere()],
        {"Kp": LiesEverywhere()},
        FloatThatLies(2.0),
        (np.ones(2), LiesEverywhere()),
    ],  # fmt: skip
    ids=["lies", "array_lies", "list_of_liars", "record_of_liar", "float_subclass", "tuple"],
)
def test_lying_objects_never_crash_and_never_match(value):
    plain = to_plain(value)
    json.dumps(plain, allow_nan=False)  # always strict JSON
    ok, _ = compare("PX", "f", value_of(plain), wire(2.0), FLOOR, RTOL)
    assert ok is False or isinstance(value, FloatThatLies)  # a float subclass is its value


def test_eq_that_lies_does_not_fool_a_record():
    class Gains:
        Kp = LiesEverywhere()

    assert not same({"Kp": LiesEverywhere()}, PIDGains(1.0, 0.0, 0.0, 1.0))[0]
    assert to_plain(Gains())["unsupported"] == "Gains"


def test_huge_nesting_and_self_reference_are_bounded():
    deep: list = []
    for _ in range(5000):
        deep = [deep, np.ones(2)]  # ragged, so each level is a sequence
    plain = to_plain(deep, 9)
    assert handin._json_depth(plain) <= 9
    assert isinstance(wire(deep), list)  # parts deeper than the room are marked too deep
    loop: list = [np.ones(1)]
    loop.append(loop)
    assert handin._json_depth(to_plain(loop)) <= handin._VALUE_ROOM
    wide: list = [np.ones(2)]
    wide.extend([wide] * 1000)  # 1000**k nodes without the budget
    assert to_plain(wide) == {"too_large": handin.MAX_NODES}
    assert isinstance(value_of(to_plain(wide)), Unreadable)
    assert to_plain(np.zeros(handin.MAX_NODES + 1)) == {"too_large": handin.MAX_NODES}


def test_reading_a_lying_system_or_record_is_refused_or_unreadable():
    bad = [
        {"tf": {"num": [[{"shape": [1], "re": [1.0]}]], "den": [[{"shape": [1], "re": [0.0]}]]}},
        {"tf": {"num": [], "den": []}},
        {"tf": {"num": [[{"shape": [1], "re": [1.0]}]], "den": []}},
        {"ss": {"A": {"shape": [2, 2], "re": [0.0] * 4}, "B": {"shape": [1, 1], "re": [1.0]},
                "C": {"shape": [1, 2], "re": [1.0, 0.0]}, "D": {"shape": [1, 1], "re": [0.0]}}},
        {"ss": {"A": {"shape": [300, 300], "re": [0.0] * 90000},
                "B": {"shape": [300, 1], "re": [0.0] * 300},
                "C": {"shape": [1, 300], "re": [0.0] * 300}, "D": {"shape": [1, 1], "re": [0.0]}}},
        {"record": "PIDGains", "fields": [1, 2]},
        {"record": "X", "fields": {str(i): 1.0 for i in range(100)}},
        {"too_deep": True},
    ]  # fmt: skip
    for obj in bad:
        try:
            value = value_of(obj)
        except handin.Refused:
            continue
        assert isinstance(value, Unreadable), obj
        assert compare("PX", "f", value, wire(1.0), FLOOR, RTOL)[0] is False
    assert isinstance(value_of({"record": "R", "fields": {"a": 1.0}}), Record)
    assert isinstance(wire(control.tf([1.0], [1.0, 1.0])), System)


def test_the_instructors_source_is_checked_against_the_side_file(tmp_path, monkeypatch):
    """``nbgrader validate`` of COURSE_DIR/source/<a>/<a>.ipynb (rewritten: no reference in
    the cell) checks a method test against the course's side file; anywhere else (a grading
    kernel in the staged submission, a student's copy) it hands in and fails closed."""
    import json

    from course_lib import handin as h
    from course_lib.answers import AnswerMismatch
    from course_lib.grader import references

    entry = {"problem": "FX", "name": "spread_of", "reference": "numpy:std", "rtol": 1e-9}
    side = references.references_path(tmp_path)
    side.parent.mkdir()
    side.write_text(json.dumps({"format": references.FORMAT, "tests": {"a": {"t1": [entry]}}}))
    (tmp_path / "source" / "a").mkdir(parents=True)
    (tmp_path / "elsewhere" / "a").mkdir(parents=True)
    cases = [([1.0, 2.0, 4.0],), ([0.25, 0.5],)]
    monkeypatch.setattr(h, "_emit", lambda payload: None)
    monkeypatch.chdir(tmp_path / "source" / "a")
    h.hand_in_results("FX", "spread_of", np.std, cases)  # right: passes
    with pytest.raises(AnswerMismatch, match="disagrees with the reference"):
        h.hand_in_results("FX", "spread_of", np.mean, cases)
    monkeypatch.chdir(tmp_path / "elsewhere" / "a")
    with pytest.raises(AnswerMismatch, match="the course's grader compares"):
        h.hand_in_results("FX", "spread_of", np.std, cases)


def test_a_record_keeps_its_field_order_through_a_key_written_with_sorted_keys():
    """The trusted key is JSON with sorted keys: a named-tuple reference (02's
    ``FinDerivatives(Z_w, M_w, Z_q, M_q)``) must still match a plain tuple in field order,
    and a shuffled tuple must not (it scored 0 of 3 hidden cases before the order was kept)."""
    from course_lib.hydro import fin_derivatives

    ref = fin_derivatives(0.8, 3.1, -7.2, 4.0, 1025.0)
    stored = json.loads(json.dumps(to_plain(ref), sort_keys=True))
    want = value_of(stored)
    assert list(want.fields) == ["Z_w", "M_w", "Z_q", "M_q"]
    as_tuple = value_of(json.loads(json.dumps(to_plain(tuple(ref)), sort_keys=True)))
    assert compare("P19", "fin_derivatives#0", as_tuple, want, 1e-12, 1e-3) == (True, "")
    shuffled = value_of(to_plain((ref.M_q, ref.M_w, ref.Z_q, ref.Z_w)))
    assert not compare("P19", "fin_derivatives#0", shuffled, want, 1e-12, 1e-3)[0]
    # an order that does not name the fields is no record
    bad = {**stored, "order": ["Z_w", "Z_w", "Z_q", "M_q"]}
    assert "field order" in value_of(bad).why
