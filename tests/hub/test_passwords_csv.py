"""The hub's passwords file is CSV written by the grade exports' one rule
(:mod:`course_lib.grader.csvsafe`): no cell a spreadsheet runs as a formula. No hub needed."""

from __future__ import annotations

import csv
import stat
from unittest import mock

import pytest

from course_lib.grader.csvsafe import FORMULA_START
from tools import hubclass


def test_no_cell_of_the_passwords_file_is_a_formula(tmp_path):
    path = tmp_path / "secrets" / "passwords.csv"
    pairs = [
        ('=HYPERLINK("http://x")', "-2+3"),
        ("@SUM(A1)", "+1"),
        ("ann", 'a,"b"'),
        (" =1", "\tx"),
    ]
    hubclass.write_passwords(path, pairs[:2])
    hubclass.write_passwords(path, pairs[2:])  # appended
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == len(pairs)
    for row, pair in zip(rows, pairs, strict=True):
        for cell, raw in zip(row, pair, strict=True):
            assert not cell.lstrip(" ").startswith(FORMULA_START), cell
            assert cell in (raw, "'" + raw), (cell, raw)  # only the text mark added
    assert rows[2] == ["ann", 'a,"b"']  # a comma and quotes kept, quoted
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700


def test_generated_passwords_never_need_the_text_mark():
    draws = iter(["-starts-with-minus", "=eq", "fine-one_23"])
    with mock.patch.object(hubclass.secrets, "token_urlsafe", lambda n: next(draws)):
        assert hubclass.new_password() == "fine-one_23"
    assert not any(hubclass.new_password().startswith(FORMULA_START) for _ in range(500))


@pytest.mark.parametrize("bad", ["=1+1", "-x", "+x", "@x", " =x", "a\nb"])
def test_a_chosen_password_that_would_be_a_formula_is_refused(bad):
    with pytest.raises(hubclass.RosterError, match="--password-stdin"):
        hubclass.check_password(bad)


def test_a_chosen_password_is_kept_as_it_is():
    assert hubclass.check_password("a=b-c@d") == "a=b-c@d"
