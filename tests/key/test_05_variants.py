"""The instructor notebook 05_ship_steering run under random valid variants (issue 25).

With ``COURSE_LIB_VARIANT`` naming a variant file that holds the variant's given data and
its key (computed by ``tools/variants/ship_steering.py``), the notebook reads the
variant's data and every ``course_lib.verify`` compares against that key: every verify
cell, hidden second-way block and assert of the notebook must pass. One variant here;
twenty in the slow test. Two cheap tests: the key of variant 0 is ``answers.toml``, and
the sampler reports each claim's rejection rate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from variant_runs import (  # tests/key/ is on sys.path (pytest's rootdir insertion)
    assert_key_is_answers_toml,
    notebook_tests,
    run_under,
)

from course_lib.answers import entry_rule, expected, load_key
from course_lib.data import load_data
from tools.variants import sample, ship_steering, student_variant

SECRET = b"tests/key/test_05_variants.py"
PROBLEMS = ("P12", "P22", "P26")


def _run_under(i: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    variant = student_variant(SECRET, "05_ship_steering", f"student-{i:02d}")
    # the variant really differs from the printed problem, where the key would refuse it
    gains = variant.key["P26"]["dimensional_gains"]
    assert not np.allclose(gains, expected("P26", "dimensional_gains"), rtol=1e-3)
    text = run_under(variant, tmp_path, monkeypatch)
    ship = variant.data["container_ship"]["ship"]
    assert f"ship: L = {ship['L']:g} m, U = {ship['U']:g} m/s" in text, "cell 1 prints the data"


(
    test_the_instructor_notebook_passes_every_verify_under_a_variant,
    test_the_instructor_notebook_under_20_more_variants,
) = notebook_tests(_run_under)


def test_the_key_of_variant_zero_is_every_p12_p22_p26_entry_of_answers_toml():
    # a sampled step response's overshoot and settling time: their entries' own rule, 1 %
    stored = load_key()["P26"]
    looser = {n: entry_rule(stored[n]) for n in ("pid_overshoot_percent", "pid_settling_time")}
    key = ship_steering.key(load_data("container_ship"))
    assert_key_is_answers_toml(key, PROBLEMS, looser=looser)


def test_sampling_200_draws_reports_the_rejection_rate_of_every_claim():
    result = sample("05_ship_steering", 200)
    assert set(result["per_claim"]) == set(ship_steering.CLAIMS)
    assert result["rejected"] < 0.3 * 200, result  # the declared ranges keep most draws
    print({"rejected": result["rejected"] / 200, **result["per_claim"]})


def test_a_variant_without_a_design_is_rejected_not_an_error():
    """tau_d = 1.6 puts no gain in the sector: the key says so and the claims reject it."""
    tables = load_data("container_ship")
    tables["autopilot"]["tau_d"]["value"] = 1.6
    k = ship_steering.key(tables)
    assert np.isnan(k["P26"]["kp"]) and k["P26"]["slow_in_sector"] is False
    failed = ship_steering.failed_claims(tables, k)
    assert "the sector is met over a band of gains" in failed
