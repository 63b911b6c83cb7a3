"""Notebook 08_formation_nyquist under per-student variants (issue 25).

The key of any variant comes from ``tools/variants/formation.py``; here (cheap) it equals
``data/answers.toml`` for variant 0, every claim of the notebook's prose can fail, and the
sampler reports the rejection rate of each claim. Then (one execution in make test, twenty
more marked slow) the instructor notebook runs under a variant file that holds the
variant's given data and its key (``COURSE_LIB_VARIANT``): every verify cell, hidden
second-way block and assert must pass against that key, and cell 1 prints the variant's
given data. A slow test computes the PID simulations' entries, which ``key`` takes from
the printed key while their inputs are the printed ones, and compares them with
``data/answers.toml``.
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

from course_lib.answers import _decode, entry_rule, expected, load_key
from course_lib.data import load_data
from course_lib.variants import declarations
from tools.variants import formation, sample, student_variant

STEM = formation.STEM
SECRET = b"tests/key/test_08_variants.py"
# the key designs the LQR with kelly.closed_loop_plant, the notebook with ct.lqr on its
# own matrices: they agree to 2e-7 .. 6e-7 (J on the semicircle, g*)
RTOL_ROUTE = 1e-6


def _tables(**changes: dict[str, float]) -> dict:
    """``load_data("formation_thesis")`` with some values changed: ``controllers={...}``."""
    tables = load_data("formation_thesis")
    out = {t: {n: dict(e) for n, e in entries.items()} for t, entries in tables.items()}
    for table, names in changes.items():
        for name, value in names.items():
            out[table][name]["value"] = value
    return out


def test_the_key_of_variant_0_is_answers_toml():
    tables = load_data("formation_thesis")
    key = formation.key(tables)
    assert_key_is_answers_toml(key, ("formation",), rtol=RTOL_ROUTE)
    assert formation.failed_claims(tables, key) == []
    assert formation.pid_inputs_printed(tables)  # the PID runs' entries are the printed ones


def test_only_the_formation_gains_vary_and_the_pid_inputs_do_not():
    varied = {d.label for d in declarations("formation_thesis").values()}
    assert varied == {"controllers.P_Kp", "controllers.PI1_Ti", "controllers.PI2_Ti"}
    assert not declarations("kelly_vehicle")  # P(s) must stay the thesis's printed one
    assert not any(label.startswith(formation.PID_INPUTS) for label in varied)
    # a PID input off its printed value: key computes those entries (not the printed ones)
    assert not formation.pid_inputs_printed(_tables(controllers={"PID_Td": 1.1}))
    assert not formation.pid_inputs_printed(_tables(case1={"omega_ref": 0.3}))


@pytest.mark.parametrize(
    ("changes", "claim"),
    [
        ({"PI1_Ti": 1.25}, "PI1 unstable at lambda = 2 only, N = [0, 0, 2]"),
        ({"PI1_Ti": 0.9}, "PI1 unstable at lambda = 2 only, N = [0, 0, 2]"),
        ({"P_Kp": 3.0}, "P, PI2 and PID stable at every eigenvalue"),
        ({"PI1_Ti": 1.25}, "the thesis's four poles are two, counted per column"),
        ({"PI1_Ti": 5.0}, "J on the small semicircle is (lambda Kp / Ti)^2"),
        ({"PI1_Ti": 0.97}, "the PI1 run diverges at a rate close to sigma"),
        ({"PI1_Ti": 1.25}, "the PI1 run leaves the gain table both ways"),
        ({"PI2_Ti": 1.85}, "the PI2 run settles below the 3e-4 residual"),
        ({"P_Kp": 1.25}, "P settles at -(I + Kp L)^-1 Z_ref, on the table"),
        ({"PI1_Ti": 1.15}, "of all rings only the ring of three is stable with PI1"),
        ({"PI2_Ti": 2.2}, "PI2 barely unstable on the derived model, PID stable"),
        ({"PI2_Ti": 3.0}, "PI2 tolerates far less delay than the PID"),
    ],
)
def test_every_claim_can_fail(changes, claim):
    tables = _tables(controllers=changes)
    assert claim in formation.failed_claims(tables, formation.key(tables))


def test_every_claim_has_a_failing_case():
    cases = test_every_claim_can_fail.pytestmark[0].args[1]
    assert {claim for _, claim in cases} == set(formation.CLAIMS)


def test_sampling_reports_the_rejection_rate_of_every_claim():
    result = sample(STEM, 3)  # 200 draws: the rate in the report (a key is 5-9 s)
    assert set(result["per_claim"]) == set(formation.CLAIMS) and result["n"] == 3
    assert result["rejected"] <= sum(result["per_claim"].values())


def _run_under(i: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    variant = student_variant(SECRET, STEM, f"student-{i:02d}")
    k = variant.key["formation"]
    # the variant really differs from the printed problem, where the key would refuse it
    differs = [
        not np.allclose(_decode(k[n]), expected("formation", n), rtol=1e-3, atol=1e-4)
        for n in ("case1_P_stationary_error", "J_small_semicircle_PI1_lam05", "g_star_PI1")
    ]
    data = variant.data["formation_thesis"]["controllers"]
    assert any(differs) or data["PI2_Ti"] != 2.0
    text = run_under(variant, tmp_path, monkeypatch)
    ti = data["PI1_Ti"]
    assert re.search(rf"controllers\.PI1_Ti\s+{ti:.4g} s", text), "cell 1 prints the given data"


(
    test_the_instructor_notebook_passes_every_verify_under_a_variant,
    test_the_instructor_notebook_under_20_more_variants,
) = notebook_tests(_run_under)


@pytest.mark.slow
def test_the_pid_simulations_reproduce_answers_toml():
    """The entries key takes from the printed key, computed (twelve runs, minutes)."""
    computed = formation.simulated_pid_entries(load_data("formation_thesis"))
    assert set(computed) == set(formation.SIMULATED_PID)
    stored = load_key()["formation"]
    for name, value in computed.items():
        want = _decode(stored[name])
        if np.asarray(want).dtype == bool:
            assert list(np.atleast_1d(value)) == list(np.atleast_1d(want)), name
            continue
        rtol, atol = entry_rule(stored[name])
        np.testing.assert_allclose(value, want, rtol=max(rtol, 1e-6), atol=atol, err_msg=name)
