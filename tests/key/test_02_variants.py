"""Notebook 02_hydrodynamic_coefficients under per-student variants (issue 25).

The key of any variant comes from ``tools/variants/hydro.py``; here (cheap) it equals
``data/answers.toml`` for variant 0, every claim of the notebook's prose can fail, and the
sampler reports the rejection rate of each claim. Then (one execution in make test, twenty
more marked slow) the instructor notebook runs under a variant file that holds the
variant's given data and its key (``COURSE_LIB_VARIANT``): every verify cell, hidden
second-way block and assert must pass against that key, and cell 1 prints the variant's
given data.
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
    tables_with,
)

from course_lib.answers import expected
from course_lib.data import load_data
from tools.variants import hydro, sample, student_variant

STEM = hydro.STEM
SECRET = b"tests/key/test_02_variants.py"
PROBLEMS = ("P8", "P14", "P15", "P17", "P19")


def _tables(**changes: dict[str, float]) -> dict:
    return tables_with("hydro_problems", **changes)


def test_the_key_of_variant_0_is_answers_toml():
    key = hydro.key(load_data("hydro_problems"))
    assert_key_is_answers_toml(key, PROBLEMS)
    assert hydro.failed_claims(load_data("hydro_problems"), key) == []


@pytest.mark.parametrize(
    ("changes", "claim"),
    [
        ({"P14": {"tail_radius": 0.6}}, "the tailed hull is unstable, a modest fin neutralises it"),
        ({"P14": {"radius": 1.5}}, "the tailed hull is unstable, a modest fin neutralises it"),
        ({"P15": {"height": 5.0}}, "the sail's K_v is an order above the substitute's"),
        ({"P15": {"x_sail": -5.0}}, "the sail's K_v is an order above the substitute's"),
        ({"P19": {"fin_area": 3.0}}, "the fitted fins leave the submarine unstable"),
        ({"P19": {"fin_offset": 0.1}}, "the fitted fins leave the submarine unstable"),
    ],
)
def test_every_claim_can_fail(changes, claim):
    tables = _tables(**changes)
    assert claim in hydro.failed_claims(tables, hydro.key(tables))


def test_the_claim_on_hoerner_can_fail():
    """Its ratios do not depend on the varied data (Hoerner's curve is fixed, L/D too):
    a key with another Hoerner moment breaks it."""
    tables = load_data("hydro_problems")
    key = hydro.key(tables)
    key["P19"] = {**key["P19"], "Mw_hoerner": 3 * key["P19"]["Mw_hoerner"]}
    assert "potential theory gives about twice Hoerner's M_w" in hydro.failed_claims(tables, key)


def test_sampling_200_draws_reports_the_rejection_rate_of_every_claim():
    result = sample(STEM, 200)
    assert set(result["per_claim"]) == set(hydro.CLAIMS) and result["n"] == 200
    assert result["rejected"] <= sum(result["per_claim"].values())
    assert result["rejected"] < 0.1 * 200, result  # the ranges keep the claims, mostly


def _run_under(i: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    variant = student_variant(SECRET, STEM, f"student-{i:02d}")
    # the variant really differs from the printed problem, where the key would refuse it
    differs = [
        not np.isclose(variant.key[p][n], expected(p, n), rtol=1e-3)
        for p, n in (("P14", "M_w_flat"), ("P15", "N_v"), ("P19", "x_ac_net"))
    ]
    assert any(differs)
    text = run_under(variant, tmp_path, monkeypatch)
    speed = variant.data["hydro_problems"]["P15"]["U"]
    assert re.search(rf"P15\.U\s+{speed:.4g} m/s", text), "cell 1 prints the variant's data"


(
    test_the_instructor_notebook_passes_every_verify_under_a_variant,
    test_the_instructor_notebook_under_20_more_variants,
) = notebook_tests(_run_under)
