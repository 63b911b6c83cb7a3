"""Unit tests of course_lib.submarine (pitch/heave model, scaling, roll with fins)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from course_lib import submarine as sub
from course_lib.constants import GRAVITY
from course_lib.data import load_data, values

DSRV = values(load_data("dsrv")["coefficients"])
U, L = 2.0, 15.0


def dsrv_coeffs(U: float = U) -> dict[str, float]:
    c = dict(DSRV)
    c["M_theta"] = c["M_theta_U2"] / U**2
    return c


def test_matrices_satisfy_the_equations_of_motion():
    """A and B solve M x' = F x + G delta, written out term by term."""
    c = dsrv_coeffs()
    c["x_G"] = 0.01  # exercise the x_G terms too
    A, B = sub.pitch_heave_from_mapping(c)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.normal(size=4)
        d = rng.normal()
        xd = A @ x + B[:, 0] * d
        w, q, th, _z = x
        wd, qd, thd, zd = xd
        m, xG = c["m"], c["x_G"]
        heave = (m - c["Z_wdot"]) * wd - (m * xG + c["Z_qdot"]) * qd
        heave -= c["Z_w"] * w + (c["Z_q"] + m) * q + c["Z_delta"] * d
        pitch = -(m * xG + c["M_wdot"]) * wd + (c["I_y"] - c["M_qdot"]) * qd
        pitch -= c["M_w"] * w + (c["M_q"] - m * xG) * q + c["M_theta"] * th + c["M_delta"] * d
        assert abs(heave) < 1e-12 and abs(pitch) < 1e-12
        assert thd == pytest.approx(q)
        assert zd == pytest.approx(th - w)


def test_positional_and_mapping_forms_agree():
    c = dsrv_coeffs()
    A1, B1 = sub.pitch_heave_from_mapping(c)
    A2, B2 = sub.pitch_heave_matrices(*(c[k] for k in sub.PITCH_HEAVE_KEYS))
    np.testing.assert_array_equal(A1, A2)
    np.testing.assert_array_equal(B1, B2)


def test_depth_is_a_pure_integrator():
    A, _ = sub.pitch_heave_from_mapping(dsrv_coeffs())
    np.testing.assert_array_equal(A[:, 3], 0.0)
    assert np.min(np.abs(np.linalg.eigvals(A))) < 1e-12


def test_stability_parameter_against_determinant():
    """C_h is the determinant of the damping block (x_G = 0: no mass coupling)."""
    c = dsrv_coeffs()
    damping = np.array([[c["Z_w"], c["Z_q"] + c["m"]], [c["M_w"], c["M_q"]]])
    assert sub.vertical_stability_parameter(c) == pytest.approx(np.linalg.det(damping))
    # with M_theta = 0 the (w, q) pair is stable iff C_h > 0 (trace is negative here)
    c0 = dict(c, M_theta=0.0)
    A, _ = sub.pitch_heave_from_mapping(c0)
    eig = np.linalg.eigvals(A[:2, :2])
    assert np.all(eig.real < 0) == (sub.vertical_stability_parameter(c0) > 0)
    c_bad = dict(c0, M_w=0.05)
    A, _ = sub.pitch_heave_from_mapping(c_bad)
    assert sub.vertical_stability_parameter(c_bad) < 0
    assert np.max(np.linalg.eigvals(A[:2, :2]).real) > 0


def test_hydrostatic_BG_against_dimensional_weight():
    """BG from M'_theta equals M_theta / W computed dimensionally (any L, rho)."""
    c = dsrv_coeffs()
    for rho, length in ((1025.0, 15.0), (1000.0, 5.0)):
        q = 0.5 * rho * U**2 * length**3
        M_theta_dim = c["M_theta"] * q
        W = c["m"] * 0.5 * rho * length**3 * GRAVITY
        assert sub.hydrostatic_BG(c["M_theta"], c["m"], U) == pytest.approx(-M_theta_dim / W)


def test_dimensional_model_matches_simulated_nondimensional_model():
    """Simulate x' in t' and convert, against simulating x in t directly."""
    A, B = sub.pitch_heave_from_mapping(dsrv_coeffs())
    Ad, Bd = sub.to_dimensional(A, B, U, L)
    x0_dim = np.array([0.2, -0.01, 0.05, 1.0])
    delta = np.deg2rad(2.0)
    t = np.linspace(0, 60, 121)
    sol_d = solve_ivp(
        lambda _t, x: Ad @ x + Bd[:, 0] * delta, (0, 60), x0_dim, t_eval=t, rtol=1e-10, atol=1e-12
    )
    tp = sub.nondimensional_time(t, U, L)
    x0p = sub.nondimensional_states(x0_dim, U, L)
    sol_n = solve_ivp(
        lambda _t, x: A @ x + B[:, 0] * delta,
        (0, tp[-1]),
        x0p,
        t_eval=tp,
        rtol=1e-10,
        atol=1e-12,
    )
    np.testing.assert_allclose(sub.dimensional_states(sol_n.y, U, L), sol_d.y, rtol=1e-6, atol=1e-8)


def test_round_trips_and_gain_invariance():
    A, B = sub.pitch_heave_from_mapping(dsrv_coeffs())
    Ad, Bd = sub.to_dimensional(A, B, U, L)
    A2, B2 = sub.to_nondimensional(Ad, Bd, U, L)
    np.testing.assert_allclose(A2, A, atol=1e-12)
    np.testing.assert_allclose(B2, B, atol=1e-12)
    x = np.array([0.3, 0.02, -0.1, 4.0])
    xp = sub.nondimensional_states(x, U, L)
    np.testing.assert_allclose(xp, [0.15, 0.15, -0.1, 4.0 / 15.0])
    np.testing.assert_allclose(sub.dimensional_states(xp, U, L), x)
    K = np.array([[1.0, -2.0, 3.0, 0.5]])
    Kp = sub.nondimensional_gain(K, U, L)
    assert (Kp @ xp).item() == pytest.approx((K @ x).item())
    np.testing.assert_allclose(sub.dimensional_gain(Kp, U, L), K)
    assert sub.dimensional_time(sub.nondimensional_time(12.0, U, L), U, L) == pytest.approx(12.0)
    assert float(sub.dimensional_time(1.0, U, L)) == pytest.approx(7.5)


def test_eigenvalues_scale_by_U_over_L():
    A, B = sub.pitch_heave_from_mapping(dsrv_coeffs())
    Ad, _ = sub.to_dimensional(A, B, U, L)
    e = np.sort_complex(np.linalg.eigvals(A))
    ed = np.sort_complex(np.linalg.eigvals(Ad))
    np.testing.assert_allclose(ed, e * U / L, atol=1e-12)


# ------------------------------------------------------------------ roll


def test_roll_gain_range_against_pole_sweep():
    W, gb = 1200.0, 0.5
    K_deg = -2.8
    K_rad = K_deg * 180.0 / math.pi
    stiff = sub.roll_restoring_stiffness(W, gb)
    assert stiff == pytest.approx(-600.0)
    lo, hi = sub.roll_gain_range(stiff, K_rad)
    assert hi == math.inf and lo == pytest.approx(600.0 / (2.8 * 180 / math.pi))
    for k in np.linspace(lo - 2, lo + 2, 41):
        if abs(k - lo) < 1e-9:
            continue
        poles = sub.roll_closed_loop_poles(
            k, inertia=3.0, damping=0.7, stiffness=stiff, K_delta=K_rad
        )
        np.testing.assert_allclose(
            np.sort_complex(poles), np.sort_complex(np.roots([3.0, 0.7, stiff - K_rad * k]))
        )
        assert (np.max(poles.real) < 0) == (k > lo)


def test_roll_gain_range_positive_derivative():
    lo, hi = sub.roll_gain_range(-10.0, 4.0)
    assert lo == -math.inf and hi == pytest.approx(-2.5)


def test_fin_derivative_scales_with_speed_squared():
    assert sub.fin_derivative_at_speed(-2.8, 5.0, 2.5) == pytest.approx(-0.7)
    assert sub.fin_derivative_at_speed(-2.8, 5.0, 0.0) == 0.0


def test_settling_time_of_an_exponential():
    t = np.linspace(0, 10, 20001)
    assert sub.settling_time(t, 2.0 * np.exp(-t)) == pytest.approx(math.log(50.0), rel=1e-6)
    assert sub.settling_time(t, -np.exp(-t), threshold=0.1) == pytest.approx(
        math.log(10.0), rel=1e-6
    )
    assert sub.settling_time(t, np.exp(-0.1 * t)) == math.inf


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: sub.state_scale(0.0, 15.0), "U"),
        (lambda: sub.state_scale(2.0, -1.0), "L"),
        (lambda: sub.to_dimensional(np.eye(3), np.ones(3), 2.0, 15.0), "A"),
        (lambda: sub.to_dimensional(np.eye(4), np.ones(3), 2.0, 15.0), "B"),
        (lambda: sub.dimensional_states(np.ones(3), 2.0, 15.0), "x_prime"),
        (lambda: sub.dimensional_gain(np.ones(5), 2.0, 15.0), "K_prime"),
        (lambda: sub.pitch_heave_from_mapping({"m": 1.0}), "coeffs"),
        (lambda: sub.pitch_heave_from_mapping(dict(dsrv_coeffs(), m=-1.0)), "m"),
        (lambda: sub.pitch_heave_from_mapping(dict(dsrv_coeffs(), Z_w=float("nan"))), "Z_w"),
        (lambda: sub.pitch_heave_from_mapping(dict(dsrv_coeffs(), Z_wdot=1.0)), "coeffs"),
        (lambda: sub.hydrostatic_BG(-0.04, 0.0364, 0.0), "U"),
        (lambda: sub.roll_restoring_stiffness(-1.0, 0.5), "weight"),
        (lambda: sub.roll_gain_range(-1.0, 0.0), "K_delta"),
        (lambda: sub.fin_derivative_at_speed(-2.8, 5.0, -1.0), "U"),
        (lambda: sub.roll_closed_loop_poles(1.0, 0.0, 1.0, 1.0, 1.0), "inertia"),
        (lambda: sub.settling_time([0, 1, 1], [1, 0.5, 0.1]), "t"),
        (lambda: sub.settling_time([0, 1, 2], [1, 0.5, 0.1], threshold=1.5), "threshold"),
    ],
)
def test_bad_input_names_the_parameter(call, name):
    # the parameter, or the entry of the mapping: coeffs['m']
    with pytest.raises(ValueError, match=rf"^(coeffs\[')?{name}\b"):
        call()
