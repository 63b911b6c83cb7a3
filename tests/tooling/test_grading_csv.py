"""No CSV the course writes runs as a formula in a spreadsheet (issue 20, CSV injection).

``grades.csv`` (the course's ``nbgrader export``) and ``autograde_report.csv`` carry
student ids, names, e-mail addresses and reasons that quote a submission. A text cell
beginning with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return is run as a formula
by Excel, LibreOffice and Google Sheets: each is written with a ``'`` in front
(:mod:`course_lib.grader.csvsafe`), and numbers stay numbers. Ids come from three places:
a folder name under ``submitted/`` (the report and, through the gradebook, the export),
nbgrader's database (the Formgrader's "Manage Students", the hub's roster), and a reason
holds names that the student's submission chose (a dropped link's).
"""

from __future__ import annotations

import csv
import io
import os
import sys
from pathlib import Path
from unittest import mock

import pytest

from course_lib.grader.csvsafe import FORMULA_START, number_cell, safe_rows, text_cell
from tools.course import autograde, incremental

#: ids, names and reasons a spreadsheet would run (no "/": they are folder names too)
HOSTILE = [
    '=HYPERLINK("http:e.example?"&A1,"grades")',
    "@SUM(A1:A9)",
    "+1+cmd|' -C calc'!A0",
    "-2+3",
    "\t=1+1",
    "\r=1+1",
    "  =1+1",
    "\uff1d1+1",  # a full-width equals sign
]


def _cells(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))


def _inert(text: str) -> bool:
    return not text.startswith(FORMULA_START) and not text.lstrip(" ").startswith(FORMULA_START)


@pytest.mark.parametrize("text", HOSTILE)
def test_a_text_cell_that_would_run_is_prefixed_and_keeps_its_text(text):
    cell = text_cell(text)
    assert cell == "'" + text and _inert(cell)
    # and read back as one cell, whatever it holds (quotes, commas, a carriage return)
    assert _cells_of(safe_rows([[text, 1.5]], {1})) == [["'" + text, "1.5"]]


def _cells_of(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text, newline="")))


def test_plain_text_and_numbers_are_left_as_they_are():
    assert [text_cell(x) for x in ("ann", "05_ship_steering", "", None, "a=b")] == [
        "ann", "05_ship_steering", "", "", "a=b"
    ]  # fmt: skip
    assert [number_cell(x) for x in (32.0, 0, -1.5, "-1", "", None)] == [
        "32.0", "0", "-1.5", "-1", "", ""
    ]  # fmt: skip
    assert number_cell("=1+1") == "'=1+1"  # a "number" that is none is text


def test_the_report_neutralises_ids_and_reasons_and_is_rewritten_only_on_change(tmp_path):
    report = tmp_path / incremental.REPORT
    outcomes = [
        incremental.Outcome(s, "hw1", score=2.0, max_score=3.0, faults=[f"{s}: a link"])
        for s in HOSTILE
    ]
    incremental.write_report(report, outcomes)
    rows = _cells(report)
    assert rows[0] == incremental.REPORT_HEADER
    assert len(rows) == 1 + len(HOSTILE)
    for row in rows[1:]:
        assert all(_inert(c) for c in row), row
        assert (float(row[2]), float(row[3])) == (2.0, 3.0)
    assert sorted(r[0][1:] for r in rows[1:]) == sorted(HOSTILE)  # the id, after its '
    before = report.stat().st_mtime_ns
    incremental.write_report(report, outcomes)  # the same rows: the file is not touched
    assert report.stat().st_mtime_ns == before
    assert len(_cells(report)) == 1 + len(HOSTILE)  # no row doubled by its prefix


def _gradebook(path: Path):
    """A new gradebook (nbgrader runs this environment's ``alembic`` to create it)."""
    from nbgrader.api import Gradebook

    bin_dir = str(Path(sys.executable).parent)
    with mock.patch.dict(os.environ, {"PATH": bin_dir + os.pathsep + os.environ["PATH"]}):
        return Gradebook("sqlite:///" + str(path))


@pytest.mark.grading  # (nbgrader creates the gradebook with alembic: seconds)
def test_the_export_neutralises_the_databases_ids_names_and_emails(tmp_path):
    from nbgrader.plugins import CsvExportPlugin

    from course_lib.grader.export import SafeCsvExport

    with _gradebook(tmp_path / "gradebook.db") as gb:
        gb.add_assignment("=hw1")
        gb.add_assignment("hw2")
        for i, bad in enumerate(HOSTILE):  # as the hub's roster writes them
            gb.update_or_create_student(
                bad, first_name=HOSTILE[-1 - i], last_name="Smith, Jr", email="@e.example"
            )
        gb.update_or_create_student("ann", first_name="Ann", last_name="Lee", email="a@e.x")
        SafeCsvExport(to=str(tmp_path / "grades.csv")).export(gb)
        CsvExportPlugin(to=str(tmp_path / "naive.csv")).export(gb)
    rows = _cells(tmp_path / "grades.csv")
    assert rows[0][3:5] == ["student_id", "last_name"] and len(rows[0]) == 11
    assert len(rows) == 1 + 2 * (len(HOSTILE) + 1)
    for row in rows[1:]:
        assert len(row) == 11 and all(_inert(c) for c in row), row
        assert [float(x) for x in row[7:10]] == [0.0, 0.0, 0.0] and float(row[10]) == 0.0
        assert row[4] == "Smith, Jr" or row[3] == "ann"  # a comma stays in its cell
    ids = {r[3] for r in rows[1:]}
    assert ids == {"ann", *("'" + s for s in HOSTILE)}
    # two ways: the benign student's rows are nbgrader's own exporter's, cell for cell
    naive = [r for r in _cells(tmp_path / "naive.csv") if r[3] == "ann" and r[0] == "hw2"]
    assert naive == [r for r in rows if r[3] == "ann" and r[0] == "hw2"] and len(naive) == 1


def test_configured_nbgrader_export_uses_the_safe_exporter(tmp_path):
    from traitlets.config import Config

    from course_lib.grader.config import configure

    c = Config()
    with mock.patch.dict(os.environ, {"COURSE_SANDBOX": "none"}):
        configure(c, tmp_path)
    assert c.ExportApp.plugin_class == "course_lib.grader.export.SafeCsvExport"


@pytest.mark.grading
def test_autograde_writes_hostile_ids_and_reasons_as_text(fixture_release):
    """Folder names under ``submitted/`` as ids, and a reason that starts with a name the
    submission chose (a link it held), through ``make autograde``'s own report and
    export (submissions that are no notebook: no kernel is started)."""
    with fixture_release.copied("csv-injection") as course:
        students = [s for s in HOSTILE if s.strip() == s]  # names the gradebook keeps
        for s in students:
            folder = course / "submitted" / s / "00_fixture"
            folder.mkdir(parents=True)
            (folder / "00_fixture.ipynb").write_text("not a notebook")
            os.symlink("/etc/passwd", folder / "=HYPERLINK(A1)")
        with mock.patch.dict(os.environ, fixture_release.env()):
            out = autograde.autograde(course, jobs=1, sandboxed=False)
        assert sorted(o.student for o in out) == sorted(students)
        assert all(o.faults[0].startswith("=HYPERLINK(A1)") for o in out), out[0].faults
        report = _cells(course / incremental.REPORT)
        grades = _cells(course / "grades.csv")
        for row in report[1:] + grades[1:]:
            assert all(_inert(c) for c in row), row
        assert sorted(r[0] for r in report[1:]) == sorted("'" + s for s in students)
        assert all(r[4].startswith("'=HYPERLINK(A1)") for r in report[1:])
        assert sorted(r[3] for r in grades[1:]) == sorted("'" + s for s in students)
        assert all(float(r[9]) == 0.0 and float(r[10]) == 8.0 for r in grades[1:])


def test_the_printed_report_holds_no_control_character_of_a_student(tmp_path, capsys):
    """``make autograde``'s lines reach the instructor's terminal: a student's folder name
    and a fault with an escape sequence and a line break print as one line of text each
    (a forged row, a cleared screen before), the report file keeps the text itself."""
    hostile = "Boom\x1b[2J\nmallory,hw,8,8"
    outcomes = [
        incremental.Outcome("eve\x1b]0;pwned\x07", "hw", 0.0, 8.0, [hostile], 1.0),
        incremental.Outcome("ann", "hw", not_graded="kernel lost\x1b[31m\nann,hw,8,8"),
    ]
    assert incremental.print_outcomes(tmp_path, outcomes) == 1
    out, err = capsys.readouterr()
    rows = out.splitlines()[:-1]  # the summary line last
    assert len(rows) == 2 and not any(ch in out + err for ch in "\x1b\x07")
    assert rows[0].startswith("eve\\x1b]0;pwned\\x07,hw,0,8,Boom\\x1b[2J\\x0amallory,hw,8,8,")
    assert err.splitlines()[0] == "NOT GRADED ann/hw: kernel lost\\x1b[31m\\x0aann,hw,8,8"


def test_each_grading_process_has_a_private_socket_folder_and_ended_ones_go(tmp_path):
    """``course_lib.grader.config.own_run_folder``, used by ``make autograde``'s config and
    the hub's (tools.hubsettings): ``top/<pid>``, both private; the folder of a process
    that ended is removed, a live one's kept."""
    import subprocess

    from course_lib.grader.config import own_run_folder

    top = tmp_path / "run"
    ended = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                           capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        for pid in (ended, str(live.pid)):
            (top / pid).mkdir(parents=True)
            (top / pid / "kernel-1").write_text("")
        own = Path(own_run_folder(top))
        assert own == top / str(os.getpid())
        assert {p.name for p in top.iterdir()} == {str(os.getpid()), str(live.pid)}
        assert top.stat().st_mode & 0o777 == own.stat().st_mode & 0o777 == 0o700
    finally:
        live.kill()
        live.wait()
