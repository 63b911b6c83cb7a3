"""The instructor's variant tools (``tools.variants``), cheap checks (no notebook runs)."""

from __future__ import annotations

from unittest import mock

import pytest

from course_lib import variants
from course_lib.data import load_data
from tools import variants as tv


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
