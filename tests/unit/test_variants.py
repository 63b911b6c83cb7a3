"""course_lib.variants: declarations, deterministic draws, the active variant, variant files."""

from __future__ import annotations

import math
import stat
from dataclasses import replace

import pytest

import course_lib
from course_lib import answers, variants
from course_lib.data import _data_names, load_data, values
from course_lib.variants import active_variant, declarations, draw, variant_zero

SECRET = b"a course secret"


def test_every_data_file_still_loads_and_strips_to_values():
    for name in _data_names():
        for table in load_data(name).values():
            stripped = values(table)
            assert all(not isinstance(v, dict) for v in stripped.values()), name


def test_cable_declarations_hold_the_printed_value_and_say_why():
    decl = declarations("cable")
    assert ("P20", "length") in decl and decl[("P21", "length")].same_as == ("P20", "length")
    for d in decl.values():
        assert d.why.strip()
        if d.low is not None:
            assert d.low <= d.value <= d.high


@pytest.mark.parametrize(
    "vary, match",
    [
        ("{ range = [1.0, 2.0] }", "why"),
        ('{ range = [3.0, 4.0], why = "x" }', r"hold the printed value"),
        ('{ range = [2.0, 1.0], why = "x" }', "increasing"),
        ('{ choices = [3.0, 4.0], why = "x" }', "must be a choice"),
        ('{ why = "x" }', "exactly one of"),
        ('{ same_as = "T.other", why = "x" }', r"T\.other, not declared"),
        ('{ same_as = "other", why = "x" }', "table.name"),
    ],
)
def test_a_malformed_declaration_names_its_entry(tmp_path, monkeypatch, vary, match):
    (tmp_path / "toy.toml").write_text(f'[T]\nx = {{ value = 1.5, unit = "m", vary = {vary} }}\n')
    monkeypatch.setenv("COURSE_LIB_DATA", str(tmp_path))
    with pytest.raises(ValueError, match=match) as err:
        declarations("toy")
    assert "T.x" in str(err.value)


def test_draws_are_deterministic_per_secret_assignment_student_and_attempt():
    a = draw(SECRET, "04_cables", "ann")
    assert a == draw(SECRET, "04_cables", "ann")
    others = [
        draw(SECRET, "04_cables", "bob"),
        draw(b"another secret", "04_cables", "ann"),
        draw(SECRET, "04_cables", "ann", attempt=1),
    ]
    assert all(o.data != a.data for o in others)


def test_draws_lie_on_the_declared_grid_and_cover_the_range():
    decl = declarations("cable")
    drawn = [draw(SECRET, "04_cables", f"s{i}").data["cable"] for i in range(200)]
    for (table, name), d in decl.items():
        got = [v[table][name] for v in drawn]
        if d.same_as is not None:
            assert got == [v[d.same_as[0]][d.same_as[1]] for v in drawn]
            continue
        assert all(d.low <= x <= d.high for x in got)
        steps = [(x - d.low) / d.step for x in got]
        assert all(abs(s - round(s)) < 1e-6 for s in steps), d.label
        span = d.high - d.low
        assert min(got) < d.low + 0.2 * span and max(got) > d.high - 0.2 * span, d.label


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(secret=b""), ValueError, "secret"),
        (dict(secret="text"), TypeError, "secret"),
        (dict(assignment="99_no_such_notebook"), ValueError, "assignment"),
        (dict(student=""), ValueError, "student"),
        (dict(attempt=-1), ValueError, "attempt"),
    ],
)
def test_bad_draw_arguments_name_the_parameter(kwargs, exc, match):
    args = dict(secret=SECRET, assignment="04_cables", student="ann") | kwargs
    with pytest.raises(exc, match=match):
        draw(**args)


def test_variant_zero_is_the_printed_data_and_no_variant_changes_nothing():
    before = load_data("cable")
    with active_variant(variant_zero("04_cables")):
        assert values(load_data("cable")["P20"]) == values(before["P20"])
    assert variants.active() is None and load_data("cable") == before


def test_an_active_variant_replaces_only_its_entries_and_is_restored():
    v = draw(SECRET, "04_cables", "ann")
    plain, ship = load_data("cable"), load_data("container_ship")
    with active_variant(v):
        got = load_data("cable")
        assert got["P20"]["length"]["value"] == v.data["cable"]["P20"]["length"]
        assert got["P20"]["length"]["source"] == "variant of ann"
        assert got["cable"] == plain["cable"]  # not declared: unchanged
        assert load_data("container_ship") == ship  # another assignment's file
    assert load_data("cable") == plain


def test_an_out_of_range_or_undeclared_value_is_refused_by_name():
    v = draw(SECRET, "04_cables", "ann")
    bad = {"cable": {**v.data["cable"], "P20": {**v.data["cable"]["P20"], "length": 1e6}}}
    with pytest.raises(
        ValueError, match=r"P20\.length = 1000000\.0 is outside \[3600\.0, 4900\.0\]"
    ):
        variants.activate(replace(v, data=bad))
    extra = {"cable": {**v.data["cable"], "cable": {"diameter": 0.05}}}
    with pytest.raises(ValueError, match="undeclared or missing"):
        variants.activate(replace(v, data=extra))
    assert variants.active() is None


def test_variant_files_hold_given_data_only_unless_asked_and_are_private(tmp_path):
    v = replace(draw(SECRET, "04_cables", "ann"), key={"P20": {"w": 1.0}})
    path = variants.write_variant_file(tmp_path / "ann.json", v)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert '"key"' not in path.read_text() and "secret" not in path.read_text()
    assert variants.read_variant_file(path) == replace(v, key={})
    with_key = variants.write_variant_file(tmp_path / "k.json", v, with_key=True)
    assert variants.read_variant_file(with_key) == v
    (tmp_path / "junk.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="not a readable variant file"):
        variants.read_variant_file(tmp_path / "junk.json")


def test_setup_and_the_environment_activate_a_students_file(tmp_path, monkeypatch):
    v = draw(SECRET, "04_cables", "ann")
    path = variants.write_variant_file(tmp_path / "ann.json", v)
    try:
        with pytest.raises(ValueError, match="'bob'.*'ann'"):
            course_lib.setup(student="bob", variant_file=str(path))
        course_lib.setup(student="ann", variant_file=str(path))
        assert variants.active() == v
    finally:
        variants.deactivate()
    with pytest.raises(ValueError, match="variant_file"):
        course_lib.setup(student="ann")
    monkeypatch.setenv(variants.ENV, str(path))
    assert load_data("cable")["P20"]["length"]["value"] == v.data["cable"]["P20"]["length"]


def test_verify_and_expected_use_the_variants_key_when_it_has_one(capsys):
    v = draw(SECRET, "04_cables", "ann")
    key = {"P20": {"w": 12.5}}
    with active_variant(v):  # a student's variant holds no key: the file's key
        assert answers.expected("P20", "w") == pytest.approx(27.5637645)
    with active_variant(replace(v, key=key)):
        course_lib.verify("P20", "w", 12.5)
        with pytest.raises(course_lib.AnswerMismatch):
            course_lib.verify("P20", "w", 27.5637645)
        with pytest.raises(course_lib.AnswerMismatch, match="no entry"):
            course_lib.verify("P20", "omega1", 1.756)  # the variant's table replaces the file's
        assert answers.expected("P22", "K") == answers.load_key()["P22"]["K"]  # other tables
    course_lib.verify("P20", "w", 27.5637645)
    assert math.isclose(answers.expected("P20", "w"), 27.5637645)
