"""Per-student variants of 06_nyquist_stability (issue 25): key, claims, the notebook under one.

* ``tools/variants/nyquist.key`` on the printed data gives every ``[P25]`` entry of
  ``data/answers.toml``; on random valid variants it agrees with python-control (a second
  way: the key is polynomial algebra, the argument principle and root finding);
* the sampler reports the rejection rate of each claim over 200 draws;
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

from course_lib.answers import _decode, expected
from course_lib.data import load_data
from tools.variants import data_of, sample, student_variant
from tools.variants.nyquist import CLAIMS, failed_claims, key, loop_polynomials

STEM = "06_nyquist_stability"
SECRET = b"tests/key/test_06_variants.py"


def test_the_key_functions_reproduce_answers_toml_for_variant_0():
    assert_key_is_answers_toml(key(load_data("lqg_problems")), ("P25",))


def test_every_claim_holds_for_variant_0_and_the_sampler_reports_each_claim(capsys):
    tables = load_data("lqg_problems")
    assert failed_claims(tables, key(tables)) == []
    stats = sample(STEM, 200, secret=SECRET)
    assert stats["n"] == 200 and set(stats["per_claim"]) == set(CLAIMS)
    assert 0 <= stats["rejected"] <= 200 * 0.2  # the ranges keep the claims for most draws
    assert stats["rejected"] >= max(stats["per_claim"].values())


@pytest.mark.parametrize("i", [1, 2, 3])
def test_a_variants_key_agrees_with_python_control(i):
    variant = student_variant(SECRET, STEM, f"student-{i:02d}")
    k = variant.key["P25"]
    assert not np.isclose(_decode(k["L_2p2"]), expected("P25", "L_2p2"), rtol=1e-3)
    loop = control.tf(*loop_polynomials(data_of(variant)))
    gm, pm, _, _, w_gc, _ = control.stability_margins(loop)
    assert (pm, w_gc, gm) == pytest.approx(
        (k["phase_margin_deg"], k["crossover_frequency"], k["gain_margin_lower"]), rel=1e-6
    )
    assert int(control.nyquist_response(loop).count) == k["N_clockwise"]
    poles = control.feedback(loop, 1).poles()
    np.testing.assert_allclose(
        np.sort_complex(poles), np.sort_complex(_decode(k["closed_loop_poles"])), rtol=1e-9
    )
    w = data_of(variant)["P25"]["omega_mid"]["value"]
    assert complex(loop(1j * w)) == pytest.approx(_decode(k["L_2p2"]), rel=1e-12)


def _run_under(i: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    variant = student_variant(SECRET, STEM, f"student-{i:02d}")
    # the variant really differs from the printed problem, where the key would refuse it
    assert not np.isclose(
        variant.key["P25"]["phase_margin_deg"], expected("P25", "phase_margin_deg"), rtol=1e-3
    ) or not np.isclose(_decode(variant.key["P25"]["L_2p2"]), expected("P25", "L_2p2"), rtol=1e-3)
    text = run_under(variant, tmp_path, monkeypatch)
    gain = variant.data["lqg_problems"]["P25"]["controller_gain"]
    assert re.search(rf"P25\.controller_gain\s+{gain!r} ", text), "cell 3 prints the given data"


(
    test_the_instructor_notebook_passes_every_verify_under_a_variant,
    test_the_instructor_notebook_under_20_more_variants,
) = notebook_tests(_run_under)
