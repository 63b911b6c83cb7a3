"""The instructor notebook 04_cables run under random valid variants (issue 25).

With ``COURSE_LIB_VARIANT`` naming a variant file that holds the variant's given data and
its key (computed by ``tools/variants/cables.py``), the notebook reads the variant's data
and every ``course_lib.verify`` compares against that key: every verify cell, hidden
second-way block and assert of the notebook must pass. One variant here; twenty in the
slow test.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from variant_runs import (  # tests/key/ is on sys.path (pytest's rootdir insertion)
    assert_key_is_answers_toml,
    notebook_tests,
    run_under,
)

from course_lib.answers import expected
from tools.variants import student_variant

SECRET = b"tests/key/test_04_variants.py"
# answers.toml holds these entries to 9-10 significant digits (w is off by 1.05e-9)
RTOL_STORED = 1e-8


def _run_under(i: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    variant = student_variant(SECRET, "04_cables", f"student-{i:02d}")
    # the variant really differs from the printed problem, where the key would refuse it
    assert not np.isclose(variant.key["P20"]["T_dyn_top"], expected("P20", "T_dyn_top"), rtol=1e-3)
    text = run_under(variant, tmp_path, monkeypatch)
    length = variant.data["cable"]["P20"]["length"]
    assert re.search(rf"P20\.length\s+{length:.4g} m", text), "cell 1 prints the variant's data"


(
    test_the_instructor_notebook_passes_every_verify_under_a_variant,
    test_the_instructor_notebook_under_20_more_variants,
) = notebook_tests(_run_under)


def test_the_key_of_variant_zero_is_every_p20_p21_entry_of_answers_toml():
    from course_lib.data import load_data
    from tools.variants import cables

    assert_key_is_answers_toml(cables.key(load_data("cable")), ("P20", "P21"), RTOL_STORED)


def test_sampling_200_draws_reports_the_rejection_rate_of_every_claim():
    from tools.variants import cables, sample

    result = sample("04_cables", 200)
    assert set(result["per_claim"]) == set(cables.CLAIMS)
    assert result["rejected"] < 0.3 * 200, result  # the declared ranges keep most draws
    print({"rejected": result["rejected"] / 200, **result["per_claim"]})
