"""tools.variants: the course secret, a student's variant and key, the sampler's command."""

from __future__ import annotations

import doctest
import importlib
import json
import pkgutil
import stat
from unittest import mock

import pytest

from course_lib import variants
from course_lib.data import load_data
from tools import variants as tv
from tools.variants import __main__ as cli
from tools.variants import course_secret, failed, release_files, student_variant


def test_the_course_secret_is_made_once_private_and_kept(tmp_path):
    first = course_secret(tmp_path)
    path = tmp_path / "grading" / "variant_secret"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and len(first) == 64
    assert course_secret(tmp_path) == first
    assert course_secret(tmp_path / "other") != first


def test_show_prints_a_students_valid_variant_and_key_reproducibly(tmp_path, capsys):
    argv = ["show", "04_cables", "--student", "ann", "--course-dir", str(tmp_path)]
    assert cli.main([*argv, "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    variant = student_variant(course_secret(tmp_path), "04_cables", "ann")
    assert shown["given"] == variant.data and shown["key"] == variant.key
    assert failed(variant) == [] and shown["key"]["P20"]["unloads"] is True
    other = student_variant(course_secret(tmp_path), "04_cables", "bob")
    assert other.data != variant.data
    assert cli.main(argv) == 0  # for reading: each value with its unit, as the notebook names it
    lines = capsys.readouterr().out.splitlines()
    length = variant.data["cable"]["P20"]["length"]
    assert f"  P20.length = {length:g} m" in lines
    angle = variant.data["cable"]["P21"]["angle_limit_from_vertical"]
    assert f"  P21.angle_limit_from_vertical = {angle:g} deg" in lines
    assert f"  [P20] T_dyn_top = {variant.key['P20']['T_dyn_top']:g}" in lines


def test_the_variant_cell_shows_each_value_with_its_unit():
    """The Formgrader's first cell (and the feedback, the report's note): ``P20.length =
    4540 m``, the name as the notebook prints it, the unit of data/cable.toml."""
    from course_lib.grader import trusted

    data = {"cable": {"P20": {"length": 4540.0}, "P21": {"normal_drag_coefficient": 1.4}}}
    record = {"attempt": 2, "data": data}
    cell = trusted.variant_cell("ann", "04_cables", record, "")
    assert "- P20.length = 4540 m\n" in cell.source
    # markdown-escaped underscores; unit 1: a plain number
    assert cell.source.endswith(r"- P21.normal\_drag\_coefficient = 1.4")
    assert trusted.given_lines(data) == variants.given_lines(data)


def test_sample_reports_the_rejection_rate_of_every_claim(capsys):
    assert cli.main(["sample", "04_cables", "--n", "10"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("04_cables: 10 draws, ")
    assert "the cable unloads at the top" in out and out.count(" %  ") == 7


def test_a_students_release_file_self_checks_their_variant_and_leaks_no_key(tmp_path, capsys):
    from course_lib.answers import check, expected
    from tools.course import leaks

    secret = course_secret(tmp_path)
    (path,) = release_files(secret, "04_cables", ["ann"], tmp_path / "out")
    assert path == tmp_path / "out" / "ann" / "04_cables.variant.json"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    text = path.read_text()
    ann = student_variant(secret, "04_cables", "ann")
    given = json.dumps(ann.data) + leaks.given_text()
    secret_numbers = {s for s in leaks.key_strings(ann.key) if not leaks._number_in(given, s)}
    assert secret_numbers and not [s for s in secret_numbers if leaks._number_in(text, s)]
    assert '"key"' not in text and secret.decode() not in text
    try:
        variants.from_file(path, "ann")
        ok = check("P20", "T_dyn_top", ann.key["P20"]["T_dyn_top"])
        printed = check("P20", "T_dyn_top", expected("P20", "T_dyn_top"))  # variant 0's
        n_ok = check("P21", "n_modes_below_U_max", ann.key["P21"]["n_modes_below_U_max"])
    finally:
        variants.deactivate()
    assert (ok, printed, n_ok) == (True, False, True)
    assert "Correct" in capsys.readouterr().out


def test_data_of_reads_every_data_file_of_the_assignment():
    """An assignment of two data files (08: formation_thesis and kelly_vehicle) gets the
    tables of both, each under the variant's values."""
    with mock.patch.dict(variants.ASSIGNMENT_DATA, {"04_cables": ("cable", "dsrv")}):
        v = variants.draw(b"two files", "04_cables", "ann")
        tables = tv.data_of(v)
    assert set(load_data("cable")) | set(load_data("dsrv")) == set(tables)
    assert tables["P20"]["length"]["value"] == v.data["cable"]["P20"]["length"]
    assert tables["operating_point"]["U"]["value"] == v.data["dsrv"]["operating_point"]["U"]


def test_data_of_refuses_two_files_with_a_table_of_the_same_name():
    with mock.patch.dict(variants.ASSIGNMENT_DATA, {"04_cables": ("cable", "cable")}):
        with pytest.raises(ValueError, match=r"repeats the tables \['P20'"):
            tv.data_of(variants.variant_zero("04_cables"))


VARIANT_MODULES = ["tools.variants"] + [
    f"tools.variants.{m.name}" for m in pkgutil.iter_modules(tv.__path__) if m.name != "__main__"
]


@pytest.mark.parametrize("name", VARIANT_MODULES)
def test_the_examples_of_every_tools_variants_module_run(name):
    """The numpydoc examples of tools/variants (make test's --doctest-modules reads
    course_lib and tests only): each module has some, and all pass."""
    module = importlib.import_module(name)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    result = doctest.testmod(module, optionflags=flags, verbose=False)
    assert result.attempted > 0 and result.failed == 0, result
