"""Per-student variants of 07_lqr_lqg_ltr (issue 25): key, claims, the notebook under one.

* ``tools/variants/lqg_ltr.key`` on the printed data gives every ``[P31]``-``[P34]`` entry
  of ``data/answers.toml``; on random valid variants it agrees with python-control
  (``control.lqe``, ``control.lqr``, ``zeros``: the notebook's own route, a second way to
  the key's ``course_lib.lqg`` and closed forms);
* the sampler reports the rejection rate of each claim (20 draws here, 200 in the slow
  test: a draw's key runs the whole LQG/LTR design, about a second);
* with ``COURSE_LIB_VARIANT`` naming a variant file that holds the variant's given data
  and its key, the instructor notebook reads the variant's data and every
  ``course_lib.verify`` compares against that key: every verify cell, hidden second-way
  block and assert must pass. One variant here; twenty in the slow test.
"""

from __future__ import annotations

import re
from pathlib import Path

import control
import numpy as np
import pytest
from variant_runs import (  # tests/key/ is on sys.path (pytest's rootdir insertion)
    assert_key_is_answers_toml,
    notebook_tests,
    run_under,
)

from course_lib.answers import expected
from course_lib.data import load_data
from tools.variants import data_of, sample, student_variant
from tools.variants.lqg_ltr import CLAIMS, RHO_SHOW, failed_claims, key, plant_p34

STEM = "07_lqr_lqg_ltr"
SECRET = b"tests/key/test_07_variants.py"
PROBLEMS = ("P31", "P32", "P33", "P34")
# LQR and LTR at rho = 1e-10 solve a Riccati equation of condition about 1e10: control.lqr
# (answers.toml) and course_lib.lqg.lqr_gain (the key) differ there by round-off of a few
# 1e-6 (the sway gain; the notebook prints these gains to 6 digits for that reason, and
# verify's rule is 1e-3); every other entry agrees to 1e-9
RTOL = {"K_substitute": 1e-5, "ltr_max_error": 1e-5}


@pytest.fixture(scope="module")
def key0():
    return key(load_data("lqg_problems"))


def test_the_key_functions_reproduce_answers_toml_for_variant_0(key0):
    looser = {name: (rtol, 1e-12) for name, rtol in RTOL.items()}
    assert_key_is_answers_toml(key0, PROBLEMS, looser=looser)


def test_every_claim_holds_for_variant_0_and_the_sampler_reports_each_claim(key0):
    assert failed_claims(load_data("lqg_problems"), key0) == []
    stats = sample(STEM, 20, secret=SECRET)
    assert stats["n"] == 20 and set(stats["per_claim"]) == set(CLAIMS)
    assert stats["rejected"] >= max(stats["per_claim"].values())


@pytest.mark.slow
def test_the_sampler_over_200_draws_rejects_a_minority():
    stats = sample(STEM, 200, secret=SECRET)
    assert stats["rejected"] <= 200 * 0.3, stats


def test_a_variants_key_agrees_with_python_control():
    variant = student_variant(SECRET, STEM, "student-01")
    k, tables = variant.key, data_of(variant)
    assert not np.isclose(
        k["P34"]["H_substitute"][0], expected("P34", "H_substitute")[0], rtol=1e-3
    )
    p33 = tables["P33"]
    A33, C33, V1 = (np.asarray(p33[n]["value"], float) for n in ("A", "C", "V1"))
    H33 = control.lqe(A33, np.eye(2), C33, V1, [[p33["V2"]["value"]]])[0].ravel()
    np.testing.assert_allclose(k["P33"]["H"], H33, rtol=1e-8)
    A, B, C = plant_p34(tables)
    p34 = tables["P34"]
    H = control.lqe(A, np.eye(3), C, np.eye(3), [[p34["V2"]["value"]]])[0]
    np.testing.assert_allclose(np.ravel(k["P34"]["H_substitute"]), H.ravel(), rtol=1e-8)
    plant = control.ss(A, B, C, 0)
    np.testing.assert_allclose(k["P34"]["zero_substitute"], plant.zeros().real, rtol=1e-9)
    np.testing.assert_allclose(
        k["P34"]["poles_substitute"], np.sort(plant.poles().real), atol=1e-12
    )
    K = np.vstack([control.lqr(A, B, C.T @ C, r)[0] for r in RHO_SHOW])
    np.testing.assert_allclose(k["P34"]["K_substitute"], K, rtol=RTOL["K_substitute"])


def _run_under(i: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    variant = student_variant(SECRET, STEM, f"student-{i:02d}")
    text = run_under(variant, tmp_path, monkeypatch)
    v2 = variant.data["lqg_problems"]["P34"]["V2"]
    assert re.search(rf"P34\.V2\s+{v2:.4g} ", text), "the first cell prints the given data"


(
    test_the_instructor_notebook_passes_every_verify_under_a_variant,
    test_the_instructor_notebook_under_20_more_variants,
) = notebook_tests(_run_under)
