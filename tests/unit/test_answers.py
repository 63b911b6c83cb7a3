"""The answer-key API: verify raises, check never does; the student key hides values."""

import json
import tomllib

import numpy as np
import pytest

from course_lib import answers
from course_lib.answers import (
    DEFAULT_RTOL,
    GRID_STEP,
    AnswerMismatch,
    accepts,
    check,
    entry_rule,
    expected,
    grid_steps,
    quantised_hashes,
    verify,
)
from course_lib.grader import trusted
from course_lib.handin import to_plain

KEY = """
[T]
x = 2.0          # a number
v = [1.0, 2.0]   # an array
z = { re = [-1.0, -1.0], im = [1.0, -1.0] }
flag = true
word = "stable"
zero = 0.0
loose = { value = 10.0, rtol = 1e-2 }   # an entry with its own rule
"""


def student_key(text: str, atol: dict | None = None) -> str:
    plain = tomllib.loads(text)
    atol = atol or {}
    entries = {
        t: {
            n: quantised_hashes(t, n, v, max(entry_rule(v)[1], atol.get(n, 0.0)), entry_rule(v)[0])
            for n, v in tab.items()
        }
        for t, tab in plain.items()
    }
    return json.dumps({"entries": entries})


@pytest.fixture
def key(tmp_path, monkeypatch):
    p = tmp_path / "answers.toml"
    p.write_text(KEY)
    monkeypatch.setenv("COURSE_LIB_ANSWERS", str(p))
    h = tmp_path / "answers_check.json"
    h.write_text(student_key(KEY, {"zero": 1e-9}))
    monkeypatch.setenv("COURSE_LIB_KEY", str(h))
    return p


def test_verify_accepts_within_tolerance(key, capsys):
    assert verify("T", "x", 2.0019) is None
    assert "verified [T] x" in capsys.readouterr().out
    verify("T", "v", np.array([1.0, 2.0]))
    verify("T", "z", np.array([-1 + 1j, -1 - 1j]))
    verify("T", "flag", True)
    verify("T", "flag", np.bool_(True))
    verify("T", "word", "stable")
    verify("T", "zero", 1e-13, atol=1e-12)


@pytest.mark.parametrize(
    "name, value",
    [
        ("x", 2.1),
        ("x", -2.0),
        ("v", [1.0, 2.2]),
        ("v", [1.0]),
        ("z", [-1 + 1j, -1 + 1j]),
        ("flag", False),
        ("word", "unstable"),
        ("x", float("nan")),
        ("zero", 1e-3),
        ("x", "2.0"),
    ],
)
def test_verify_raises_on_mismatch(key, name, value):
    with pytest.raises(AnswerMismatch):
        verify("T", name, value)


def test_verify_raises_on_missing_entry(key):
    with pytest.raises(AnswerMismatch, match="no entry"):
        verify("T", "nope", 1.0)
    with pytest.raises(AnswerMismatch, match="no entry"):
        verify("NOPE", "x", 1.0)


def test_ten_percent_change_is_caught(key):
    with pytest.raises(AnswerMismatch):
        verify("T", "x", 2.0 * 1.1)
    with pytest.raises(AnswerMismatch):
        verify("T", "x", 2.0 * 0.9)


def test_verify_rejects_bad_tolerance(key):
    with pytest.raises(ValueError, match="rtol"):
        verify("T", "x", 2.0, rtol=-1)


def test_check_is_friendly(key, capsys):
    assert check("T", "x", 2.0) is True
    assert "Correct" in capsys.readouterr().out
    assert check("T", "x", 3.0) is False
    assert "Not yet" in capsys.readouterr().out
    assert check("T", "missing", 3.0) is False
    assert "No answer key entry" in capsys.readouterr().out
    assert check("T", "x", None) is False
    assert check("T", "v", [1.0]) is False  # wrong shape: says so, no exception
    assert check("T", "x", object()) is False


def test_check_survives_a_broken_key(tmp_path, monkeypatch, capsys):
    p = tmp_path / "answers_check.json"
    p.write_text('{"entries": {"T": ')
    monkeypatch.setenv("COURSE_LIB_KEY", str(p))
    assert check("T", "x", 1.0) is False
    assert "Could not read" in capsys.readouterr().out


@pytest.mark.parametrize(
    "name, value, ok",
    [("x", 2.0, True), ("x", 2.0019, True), ("x", 1.9981, True), ("x", 2.004, False),
     ("x", 1.996, False), ("x", -2.0, False), ("v", [1.0005, 1.9995], True),
     ("v", [1.0, 2.01], False),
     ("z", [-1 + 1j, -1 - 1j], True), ("z", [-1.0005 + 1.0003j, -1 - 1j], True),
     ("z", [-1 - 1j, -1 + 1j], False), ("z", [-1.005 + 1j, -1 - 1j], False),
     ("zero", 0.0, True), ("zero", 1e-10, True), ("zero", 1e-3, False),
     ("flag", True, True), ("flag", np.bool_(True), True), ("flag", False, False),
     ("flag", 1, False), ("word", "stable", True), ("word", "Stable", False),
     ("loose", 10.09, True), ("loose", 10.3, False)],
)  # fmt: skip
def test_check_against_the_hashed_key(key, capsys, name, value, ok):
    assert check("T", name, value) is ok
    out = capsys.readouterr().out
    assert ("Correct" in out) is ok
    assert "difference" not in out and "2.0" not in out.replace(str(value), "")


def test_check_takes_no_tolerance_from_the_caller(key):
    with pytest.raises(TypeError):
        check("T", "x", 2.08, rtol=0.05)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        check("T", "x", 2.08, atol=1.0)  # type: ignore[call-arg]


def test_the_rule_accepts_everything_within_rtol():
    rng = np.random.default_rng(7)
    for rtol in (1e-3, 2e-3, 1e-2):
        for v in rng.lognormal(0, 5, 50) * rng.choice([-1, 1], 50):
            e = quantised_hashes("T", "r", v, 0.0, rtol)
            for f in (1 + rtol * 0.999, 1 - rtol * 0.999):
                assert accepts("T", "r", v * f, e)[0], (v, rtol, f)
            z = v * np.exp(1j * rtol * 0.999)  # the angle too
            assert accepts("T", "r", z, quantised_hashes("T", "r", v, 0.0, rtol))[0]
            # and nothing beyond two grid steps more than its cells
            far = v * (1 + rtol + 3 * GRID_STEP)
            assert not accepts("T", "r", far, e)[0]


@pytest.mark.parametrize(
    "value, words",
    [([..., ...], "no value yet"), ([1.0, None], "no value yet"), (..., "no value yet"),
     ([1.0, "a"], "a list holding a str"), ({"a": 1}, "got dict"), ([[1.0], [1.0, 2.0]], "list")],
)  # fmt: skip
def test_unset_or_odd_answers_say_so_plainly(key, capsys, value, words):
    assert check("T", "v", value) is False
    out = capsys.readouterr().out
    assert words in out, out
    assert "expected a number or array, got list" not in out


def test_student_key_holds_no_value():
    e = quantised_hashes("P1", "x", [219324.542246, -0.001095])
    text = json.dumps(e)
    for s in ("219324", "2.193", "0.001095", "1.095"):
        assert s not in text
    # the same value in two entries hashes differently (salted by entry and element)
    assert quantised_hashes("P1", "y", 219324.542246)["mag"][0] != e["mag"][0]


def test_the_committed_student_key_is_up_to_date():
    from tools.course import key as course_key

    assert course_key.STUDENT_KEY.read_text() == course_key.render(), (
        "data/answers_check.json is stale: run `make key` (python -m tools.course key)"
    )


def test_every_plain_key_entry_is_in_the_student_key():
    plain = answers.load_key()
    hashed = answers.load_student_key()
    assert {(t, n) for t in plain for n in plain[t]} == {(t, n) for t in hashed for n in hashed[t]}


def test_check_uses_only_the_student_key(key, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COURSE_LIB_ANSWERS", str(tmp_path / "absent.toml"))
    assert check("T", "x", 2.0) is True  # the plain key is not needed


def test_expected_and_reload(key):
    assert expected("T", "x") == 2.0
    with pytest.raises(KeyError):
        expected("T", "nope")


def test_real_key_parses_and_every_table_is_a_problem():
    key = answers.load_key()
    assert key, "data/answers.toml is empty or missing"
    for table in key:
        assert table == "formation" or (table.startswith("P") and table[1:].isdigit()), table


@pytest.mark.parametrize(
    "problem, name, bad",
    [(None, "x", "problem"), (1.0, "x", "problem"), ("", "x", "problem"), ("T", None, "name"),
     ("T", 3, "name"), ("T", "  ", "name"), ("T", b"x", "name")],
)  # fmt: skip
def test_expected_needs_string_labels(key, problem, name, bad):
    with pytest.raises(ValueError, match=rf"^{bad} must be a non-empty string"):
        expected(problem, name)


def _edge(value, k_out: int, floor: float):
    """``value`` moved to the middle of the grid cell ``k_out`` cells above the key's
    in magnitude (every non-zero element; zero elements stay): inside the rule for
    ``k_out = grid_steps(rtol)``, outside for one more."""
    lstep = np.log1p(GRID_STEP)
    arr = np.asarray(answers._decode(value), dtype=complex)
    out = arr.copy().ravel()
    for i, z in enumerate(arr.ravel()):
        if abs(z) > 2 * floor:
            m = np.floor(np.log(abs(z)) / lstep)
            out[i] = z / abs(z) * np.exp((m + k_out + 0.5) * lstep)
    out = out.reshape(arr.shape)
    return out if np.iscomplexobj(answers._decode(value)) else out.real


def test_every_key_entry_just_inside_earns_and_just_outside_does_not(capsys):
    """Over the whole key: check() and the grader (the trusted process, from handed-in
    plain data) agree at the edges of each entry's rule."""
    plain = answers.load_key()
    student = answers.load_student_key()
    course = {"entries": trusted._entry_rules(plain, student)}
    n = 0
    for problem, table in plain.items():
        for name, raw in table.items():
            value = answers._decode(raw)
            item = {"kind": "value", "problem": problem, "name": name}
            if isinstance(value, bool | str):
                inside, outside = value, (not value if isinstance(value, bool) else value + "?")
            else:
                floor = student[problem][name]["floor"]
                if not np.any(np.abs(np.asarray(value, dtype=complex)) > 2 * floor):
                    continue  # zero up to its floor: the zero rule (tested above)
                k = grid_steps(student[problem][name]["rtol"])
                inside, outside = _edge(value, k, floor), _edge(value, k + 1, floor)
            for v, ok in ((inside, True), (outside, False)):
                assert check(problem, name, v) is ok, (problem, name, v)
                said = capsys.readouterr().out
                assert said.startswith("Correct" if ok else "Not yet"), said
                graded, why = trusted.judge(item, course, to_plain(v))
                assert graded is ok, (problem, name, v, why)
            n += 1
    assert n > 200


def test_notebook_tolerances_fit_inside_each_entry_rule():
    """A worked solution verified at (rtol, atol) earns its point only if the entry's rule
    accepts all that verify accepts: at the edges of every notebook verify's band (every
    element moved by 0.999 of its tolerance, either way: ``atol`` for an element inside
    the entry's zero floor, ``rtol`` for the others) the student key says Correct."""
    import ast

    from tools.course import cells
    from tools.nbtools import notebooks, read

    plain = answers.load_key()
    student = answers.load_student_key()
    loose = []
    for path in notebooks():
        for cell in read(path).cells:
            if cell.cell_type != "code":
                continue
            for node in ast.walk(ast.parse(cells.python_text(cell.source))):
                if not (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "verify"):
                    continue
                kw = {k.arg: k.value for k in node.keywords}
                try:
                    problem, name = (ast.literal_eval(a) for a in node.args[:2])
                    rtol = ast.literal_eval(kw["rtol"]) if "rtol" in kw else 1e-3
                    atol = ast.literal_eval(kw["atol"]) if "atol" in kw else 0.0
                except ValueError:
                    continue
                value = answers._decode(plain.get(problem, {}).get(name))
                if value is None or isinstance(value, bool | str):
                    continue
                k = np.asarray(value, dtype=complex)
                unit = np.where(np.abs(k) > 0, k / np.where(k == 0, 1, np.abs(k)), 1)
                floor = student[problem][name]["floor"]
                band = np.where(np.abs(k) <= floor, atol, rtol * np.abs(k))
                for sign in (1, -1):
                    v = k + sign * 0.999 * band * unit
                    v = v if np.iscomplexobj(value) else v.real
                    if not accepts(problem, name, v, student[problem][name])[0]:
                        loose.append(f"{path.stem} [{problem}] {name} rtol {rtol} atol {atol}")
    assert not loose, sorted(set(loose))


def test_default_rule_is_a_tenth_of_a_percent():
    assert entry_rule(1.0) == (DEFAULT_RTOL, 0.0) == (1e-3, 0.0)
    with pytest.raises(ValueError, match="rtol"):
        entry_rule({"value": 1.0, "rtol": 2})
    with pytest.raises(ValueError, match="not"):
        entry_rule({"value": 1.0, "tol": 0.1})


def test_hand_in_fails_safe_without_the_trusted_grader(key, capsys):
    """In the kernel, hand_in also raises on a value the student key rejects: a course
    whose nbgrader lacks the trusted grader still scores a wrong answer 0."""
    from course_lib.answers import hand_in

    hand_in("T", "x", 2.0)
    assert "handed in" in capsys.readouterr().out
    for bad in (3.0, ..., [1.0, 2.0]):
        with pytest.raises(AnswerMismatch):
            hand_in("T", "x", bad)
    with pytest.raises(AnswerMismatch):
        hand_in("T", "nope", 1.0)
