"""tools.variants: the course secret, a student's variant and key, the sampler's command."""

from __future__ import annotations

import json
import stat

from tools.variants import __main__ as cli
from tools.variants import course_secret, failed, student_variant


def test_the_course_secret_is_made_once_private_and_kept(tmp_path):
    first = course_secret(tmp_path)
    path = tmp_path / "grading" / "variant_secret"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and len(first) == 64
    assert course_secret(tmp_path) == first
    assert course_secret(tmp_path / "other") != first


def test_show_prints_a_students_valid_variant_and_key_reproducibly(tmp_path, capsys):
    assert cli.main(["show", "04_cables", "--student", "ann", "--course-dir", str(tmp_path)]) == 0
    shown = json.loads(capsys.readouterr().out)
    variant = student_variant(course_secret(tmp_path), "04_cables", "ann")
    assert shown["given"] == variant.data and shown["key"] == variant.key
    assert failed(variant) == [] and shown["key"]["P20"]["unloads"] is True
    other = student_variant(course_secret(tmp_path), "04_cables", "bob")
    assert other.data != variant.data


def test_sample_reports_the_rejection_rate_of_every_claim(capsys):
    assert cli.main(["sample", "04_cables", "--n", "10"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("04_cables: 10 draws, ")
    assert "the cable unloads at the top" in out and out.count(" %  ") == 7
