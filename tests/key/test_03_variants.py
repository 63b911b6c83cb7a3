"""Notebook 03_submarine_pitch under per-student variants (issue 25).

The key functions of ``tools/variants/submarine.py`` reproduce every ``[P11]``, ``[P13]``
and ``[P23]`` entry of ``data/answers.toml`` for the printed data (variant 0), and the
notebook's claims hold there and fail where the prose would be wrong. With
``COURSE_LIB_VARIANT`` naming a variant file that holds a variant's given data (the
DSRV's ``U`` and ``L``) and its key, the instructor notebook reads the variant's data and
every ``course_lib.verify`` compares against that key: every verify cell, hidden
second-way block and assert must pass. One variant here; twenty in the slow test.
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import numpy as np
import pytest
from variant_runs import (  # tests/key/ is on sys.path (pytest's rootdir insertion)
    assert_key_is_answers_toml,
    notebook_tests,
    run_under,
)

from course_lib.answers import expected
from course_lib.data import load_data
from tools.variants import student_variant
from tools.variants.submarine import CLAIMS, failed_claims, key

SECRET = b"tests/key/test_03_variants.py"
PROBLEMS = ("P11", "P13", "P23")
# numerical integrations of a switching system: the key's LSODA run against the
# notebook's RK45 run that made answers.toml (both about 1e-8 apart; the notebook's rule
# for them is rtol 1e-3)
INTEGRATED = {"saturated_depth_amplitude_sweep": 1e-6, "limit_cycle_period_g1": 1e-6}


@functools.cache
def key_zero() -> dict:
    return key(load_data("dsrv"))


def test_the_key_functions_reproduce_answers_toml_for_variant_0():
    """tools/variants/submarine.key on the printed data gives every entry, to 1e-9 (the
    two integrated entries to 1e-6; a recovered amplitude is 0 in both, within 1e-6)."""
    looser = dict.fromkeys(INTEGRATED, (1e-6, 1e-6))
    assert_key_is_answers_toml(key_zero(), PROBLEMS, looser=looser)


def test_every_claim_holds_for_variant_0_and_each_can_fail():
    """The printed problem keeps every claim; each claim refuses data or a key that would
    make its sentence of the prose false."""
    tables, k = load_data("dsrv"), key_zero()
    assert failed_claims(tables, k) == []

    def with_(fn):
        t, kk = copy.deepcopy(tables), copy.deepcopy(k)
        fn(t, kk)
        return set(failed_claims(t, kk))

    def slow(t, kk):  # far below the reversal speed: no longer 'just below'
        t["operating_point"]["U"]["value"] = 1.4

    def no_pair(t, kk):  # two real modes instead of the oscillatory pair
        kk["P23"]["eig_open_loop"]["im"] = [0.0, 0.0, 0.0, 0.0]

    def short(t, kk):  # a 5 m vehicle: its own modes are as fast as the requested poles
        t["operating_point"]["L"]["value"] = 5.0

    def modest_fins(t, kk):
        kk["P23"]["peak_fin_g1"] = 2 * np.deg2rad(25.0)

    def recovers(t, kk):
        kk["P23"]["saturated_depth_amplitude_sweep"][8] = 0.0

    def no_limit(t, kk):
        kk["P23"]["g_fin_limit"] = float("nan")

    broken = {
        slow: "just below the reversal speed: nose down, yet it rises",
        no_pair: "an oscillatory pair, a real heave mode and the depth integrator",
        short: "the requested poles are faster than the vehicle's modes",
        modest_fins: "plane angles far beyond range at g = 1 (MSS's L much less)",
        recovers: "a limit cycle at g >= 1, recovery below",
        no_limit: "settling ~ 1/g, fin demand ~ g^4, the 25 deg limit inside (0.1, 1)",
    }
    assert set(broken.values()) == set(CLAIMS)
    for fn, claim in broken.items():
        assert claim in with_(fn), claim


def _run_under(i: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    variant = student_variant(SECRET, "03_submarine_pitch", f"student-{i:02d}")
    # the variant really differs from the printed problem, where the key would refuse it
    assert not np.allclose(
        variant.key["P23"]["K_dimensional"], expected("P23", "K_dimensional"), rtol=1e-3
    )
    text = run_under(variant, tmp_path, monkeypatch)
    op = variant.data["dsrv"]["operating_point"]
    shown = f"DSRV: U = {op['U']:.4g} m/s, L = {op['L']:.4g} m"
    assert shown in text, "cell 1 prints the variant's data"


(
    test_the_instructor_notebook_passes_every_verify_under_a_variant,
    test_the_instructor_notebook_under_20_more_variants,
) = notebook_tests(_run_under)


# --- the key of a random valid variant, a second way (not course_lib.submarine) -------------


def _second_way_model(variant) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The dimensional DSRV of the variant, as MSS DSRV.m writes it: the explicit inverse
    of the 2 x 2 mass matrix, then x = diag(U, U/L, 1, L) x', t = t' L/U."""
    tables = load_data("dsrv")
    c = {n: e["value"] for n, e in tables["coefficients"].items()}
    op = variant.data["dsrv"]["operating_point"]
    U, L = op["U"], op["L"]
    Mth = c["M_theta_U2"] / U**2
    m11, m12, m21, m22 = c["m"] - c["Z_wdot"], -c["Z_qdot"], -c["M_wdot"], c["I_y"] - c["M_qdot"]
    det = m11 * m22 - m12 * m21
    zrow = np.array([c["Z_w"], c["Z_q"] + c["m"], 0.0, 0.0])
    mrow = np.array([c["M_w"], c["M_q"], Mth, 0.0])
    A = np.zeros((4, 4))
    A[0], A[1] = (m22 * zrow - m12 * mrow) / det, (-m21 * zrow + m11 * mrow) / det
    A[2, 1], A[3, 0], A[3, 2] = 1.0, -1.0, 1.0
    B = np.array(
        [m22 * c["Z_delta"] - m12 * c["M_delta"], -m21 * c["Z_delta"] + m11 * c["M_delta"]]
    )
    B = np.concatenate([B / det, [0.0, 0.0]])
    s = np.array([U, U / L, 1.0, L])
    return (U / L) * A * s[:, None] / s[None, :], (U / L) * B * s, U, L


def _ackermann(A, B, poles):
    n = A.shape[0]
    ctrb = np.column_stack([np.linalg.matrix_power(A, i) @ B for i in range(n)])
    phi = sum(c * np.linalg.matrix_power(A, n - i) for i, c in enumerate(np.real(np.poly(poles))))
    return np.linalg.solve(ctrb.T, np.eye(n)[-1]) @ phi


@functools.cache
def _variant(i: int):
    return student_variant(SECRET, "03_submarine_pitch", f"second-way-{i}")


def test_a_variants_key_by_a_second_way():
    """Gain by Ackermann on MSS's explicit model, steady climb by the steady state of the
    nondimensional equations, peak fin and settling by a DOP853 run at 1e-12."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    from tools.variants.submarine import POLES_BASE, X0

    variant = _variant(1)
    k = variant.key["P23"]
    Ad, Bd, U, L = _second_way_model(variant)
    K = _ackermann(Ad, Bd, POLES_BASE)
    np.testing.assert_allclose(K, k["K_dimensional"], rtol=1e-6)
    ss = np.linalg.solve(Ad[:3, :3], -Bd[:3])  # w, q, theta per rad of plane
    np.testing.assert_allclose([ss[0], ss[2], U * ss[2] - ss[0]],
                               [k["step_steady_w"], k["step_steady_theta"], k["step_climb_rate"]],
                               rtol=1e-9)  # fmt: skip
    Acl = Ad - np.outer(Bd, K)
    sol = solve_ivp(lambda _t, x: Acl @ x, (0, 40.0), X0, method="DOP853", rtol=1e-12,
                    atol=1e-14, dense_output=True)  # fmt: skip
    t = np.linspace(0, 40.0, 200001)
    x = sol.sol(t)
    np.testing.assert_allclose(np.max(np.abs(K @ x)), k["peak_fin_g1"], rtol=1e-3)
    z, band = np.abs(x[3]), 0.02 * np.abs(x[3]).max()
    i = int(np.nonzero(z > band)[0][-1])
    t_s = brentq(lambda tt: abs(sol.sol(tt)[3]) - band, t[i], t[i + 1], xtol=1e-12)
    np.testing.assert_allclose(t_s, k["settling_time_g1"], rtol=1e-3)


@pytest.mark.slow
def test_a_variants_saturated_planes_by_the_notebooks_integrator_and_a_later_window():
    """The limit cycle at g = 1 by RK45 (max step 0.5 s) over 600 s, and its period from
    the upward crossings of z after 700 s of a 900 s run; recovery at g = 0.7."""
    from scipy.integrate import solve_ivp

    from tools.variants.submarine import POLES_BASE, X0

    variant = _variant(1)
    k = variant.key["P23"]
    Ad, Bd, _, _ = _second_way_model(variant)
    lim = np.deg2rad(25.0)
    for g, amp in ((1.0, k["saturated_depth_amplitude_sweep"][8]),
                   (0.7, k["saturated_depth_amplitude_sweep"][7])):  # fmt: skip
        K = _ackermann(Ad, Bd, g * POLES_BASE)

        def up(_t, x):
            return x[3]

        up.direction = 1.0
        sol = solve_ivp(lambda _t, x, K=K: Ad @ x + Bd * min(max(-(K @ x), -lim), lim),
                        (0, 900.0), X0, rtol=1e-9, atol=1e-12, max_step=0.5,
                        dense_output=True, events=up)  # fmt: skip
        tail = sol.sol(np.linspace(500.0, 600.0, 20001))[3]
        np.testing.assert_allclose(np.max(np.abs(tail)), amp, rtol=1e-3, atol=1e-6)
        if g == 1.0:
            ups = sol.t_events[0][sol.t_events[0] > 700.0]
            np.testing.assert_allclose(np.mean(np.diff(ups)), k["limit_cycle_period_g1"],
                                       rtol=1e-3)  # fmt: skip
