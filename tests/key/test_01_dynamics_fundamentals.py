"""Second, independent checks of the answer key of 01_dynamics_fundamentals.

Each test recomputes a key entry by a method other than the notebook's (rigid-body
Coriolis matrix, numerical integration of the kinematics, matrix exponential, exact
rationals and a long simulation for the container ship, python-control poles, fine ODE
simulation, least-squares attitude fit) and compares it with
``course_lib.answers.expected``.
"""

from __future__ import annotations

import control as ct
import method_tests  # tests/ is on sys.path (pytest's rootdir insertion)
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq, least_squares, minimize_scalar

from course_lib.answers import expected
from course_lib.data import load_data, values

DATA = {k: values(v) for k, v in load_data("dynamics_problems").items()}


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


# ----------------------------------------------------------------------------- P1
def test_p1_force_from_rigid_body_coriolis_matrix():
    """Fossen's C_RB(nu) nu (origin on the axis, spin p only) gives the bearing force."""
    d = DATA["P1"]
    m = d["mass"]
    r_g = np.array([d["x_G"], d["y_G"], d["z_G"]])
    p = d["rpm"] * 2 * np.pi / 60
    nu1, nu2 = np.zeros(3), np.array([p, 0.0, 0.0])
    i_o = np.diag([1.0, 2.0, 3.0])  # any diagonal inertia: it does not enter the force
    c_rb = np.block(
        [
            [m * _skew(nu2), -m * _skew(nu2) @ _skew(r_g)],
            [m * _skew(r_g) @ _skew(nu2), -_skew(i_o @ nu2)],
        ]
    )
    tau = c_rb @ np.concatenate([nu1, nu2])  # = external force/moment needed (nu dot = 0)
    force = tau[:3]
    assert force[0] == pytest.approx(0.0, abs=1e-9)
    assert force[2] == pytest.approx(0.0, abs=1e-9)
    assert np.linalg.norm(force) == pytest.approx(expected("P1", "F_bearing"), rel=1e-9)


def test_p1_force_from_finite_difference_of_the_rotating_centre_of_mass():
    d = DATA["P1"]
    p = d["rpm"] * 2 * np.pi / 60
    h = 1e-3 / p  # p h = 1e-3: truncation ~1e-7, round-off ~1e-10

    def pos(t):
        return d["y_G"] * np.array([np.cos(p * t), np.sin(p * t)])

    acc = (pos(h) - 2 * pos(0.0) + pos(-h)) / h**2
    assert d["mass"] * np.linalg.norm(acc) == pytest.approx(expected("P1", "F_bearing"), rel=1e-5)


# ----------------------------------------------------------------------------- P2
def _heading(t):
    d = DATA["P2"]
    return np.interp(
        t,
        [0.0, d["t_up"], d["t_hold_end"], d["t_end"]],
        [0.0, d["psi_max"], d["psi_max"], 0.0],
    )


def test_p2_track_by_solve_ivp():
    d = DATA["P2"]
    u = d["speed"]
    breaks = [0.0, d["t_up"], d["t_hold_end"], d["t_end"]]
    pos = np.zeros(2)
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):  # integrate piecewise: smooth
        sol = solve_ivp(
            lambda t, x: [u * np.cos(_heading(t)), u * np.sin(_heading(t))],
            (a, b),
            pos,
            method="DOP853",
            rtol=1e-12,
            atol=1e-10,
        )
        pos = sol.y[:, -1]
    assert pos[0] == pytest.approx(expected("P2", "X_total"), rel=1e-9)
    assert pos[1] == pytest.approx(expected("P2", "Y_total"), rel=1e-9)


def test_p2_segments_by_quadrature():
    d = DATA["P2"]
    u = d["speed"]
    breaks = [0.0, d["t_up"], d["t_hold_end"], d["t_end"]]
    xs = [
        quad(lambda t: u * np.cos(_heading(t)), a, b)[0]
        for a, b in zip(breaks[:-1], breaks[1:], strict=True)
    ]
    ys = [
        quad(lambda t: u * np.sin(_heading(t)), a, b)[0]
        for a, b in zip(breaks[:-1], breaks[1:], strict=True)
    ]
    np.testing.assert_allclose(xs, expected("P2", "X_segments"), rtol=1e-9)
    np.testing.assert_allclose(ys, expected("P2", "Y_segments"), rtol=1e-9)


# ----------------------------------------------------------------------------- P6
def _tail_moment(theta, thetadot, arm=None):
    d = DATA["P6"]
    arm = d["tail_arm"] if arm is None else arm
    alpha = theta + arm * thetadot / d["U_a"]
    lift = 0.5 * d["rho_air"] * d["U_a"] ** 2 * d["tail_area"] * d["lift_slope"] * alpha
    return -arm * lift


def test_p6_vane_derivatives_by_finite_differences():
    h = 1e-6
    n_th = (_tail_moment(h, 0.0) - _tail_moment(-h, 0.0)) / (2 * h)
    n_thd = (_tail_moment(0.0, h) - _tail_moment(0.0, -h)) / (2 * h)
    assert n_th == pytest.approx(expected("P6", "N_theta_vane"), rel=1e-8)
    assert n_thd == pytest.approx(expected("P6", "N_thetadot_vane"), rel=1e-8)


def test_p6_tail_damps_on_either_side_of_the_pivot():
    """N_thetadot < 0 (a moment against the rotation rate, B > 0) for the tail aft and
    ahead; only the stiffness changes sign. A free swing of the tail-ahead vane diverges
    while the moment still does negative work on the rotation."""
    d, h = DATA["P6"], 1e-6
    a = d["inertia"] + d["added_inertia"]
    for arm, restoring in ((d["tail_arm"], True), (-d["tail_arm"], False)):
        n_th = (_tail_moment(h, 0.0, arm) - _tail_moment(-h, 0.0, arm)) / (2 * h)
        n_thd = (_tail_moment(0.0, h, arm) - _tail_moment(0.0, -h, arm)) / (2 * h)
        assert n_thd == pytest.approx(expected("P6", "N_thetadot_vane"), rel=1e-8)
        assert n_thd < 0 and (n_th < 0) == restoring
        # the rate part of the moment times the rate: the power it puts in is negative
        assert _tail_moment(0.0, 0.3, arm) * 0.3 < 0
        poles = np.roots([a, -n_thd, -n_th])
        assert (poles.real.max() < 0) == restoring


def test_p6_vane_damping_ratio_from_poles():
    d = DATA["P6"]
    a = d["inertia"] + d["added_inertia"]
    b = -expected("P6", "N_thetadot_vane")
    c = -expected("P6", "N_theta_vane")
    poles = ct.tf([1.0], [a, b, c]).poles()
    zeta = -poles[0].real / abs(poles[0])
    assert zeta == pytest.approx(expected("P6", "zeta_vane"), rel=1e-9)


def _cases():
    d = DATA["P6"]
    return [(d["A"], sb * d["B_abs"], sc * d["C_abs"]) for sb in (1, -1) for sc in (1, -1)]


def test_p6_eigenvalues_and_matrix_exponential():
    d = DATA["P6"]
    max_real, theta_t = [], []
    for a, b, c in _cases():
        max_real.append(np.roots([a, b, c]).real.max())
        m = np.array([[-b / a, -c / a], [1.0, 0.0]])
        theta_t.append((expm(m * d["t_final"]) @ [d["thetadot0"], d["theta0"]])[1])
    np.testing.assert_allclose(max_real, expected("P6", "max_real_eigenvalue"), rtol=1e-9)
    np.testing.assert_allclose(theta_t, expected("P6", "theta_T"), rtol=1e-8)


def _simulate_p6(a, b, c, x0, t_end, method, rtol, atol):
    """a theta'' + b theta' + c theta = 0 as [theta', theta], integrated to t_end."""
    return solve_ivp(
        lambda t, x: [(-b * x[0] - c * x[1]) / a, x[0]],
        (0.0, t_end),
        x0,
        method=method,
        rtol=rtol,
        atol=atol,
        dense_output=True,
    )


def test_p6_stability_from_long_simulation():
    """Stable means the simulated state has died out; unstable means it has blown up."""
    d = DATA["P6"]
    verdict = []
    for a, b, c in _cases():
        sol = _simulate_p6(a, b, c, [d["thetadot0"], d["theta0"]], 20.0, "RK45", 1e-9, 1e-12)
        size = np.abs(sol.y[:, -1]).max()
        assert size < 1e-6 or size > 1e3, "neither decayed nor grew"
        verdict.append(bool(size < 1e-6))
    assert verdict == expected("P6", "stable")


def test_p6_growth_rate_from_simulation():
    """The late-time log-slope of |theta| matches the largest real part (real-root cases)
    and the envelope of the oscillation does (complex cases, one period apart)."""
    d = DATA["P6"]
    rates = expected("P6", "max_real_eigenvalue")
    for (a, b, c), rate in zip(_cases(), rates, strict=True):
        sol = _simulate_p6(a, b, c, [d["thetadot0"], d["theta0"]], 16.0, "DOP853", 1e-12, 1e-25)
        disc = b * b - 4 * a * c
        if disc > 0:
            t1, t2 = 12.0, 16.0
        else:
            t1 = 8.0
            t2 = t1 + 2 * np.pi / (np.sqrt(-disc) / (2 * abs(a)))  # one damped period
        x1, x2 = sol.sol(t1), sol.sol(t2)
        est = np.log(np.linalg.norm(x2) / np.linalg.norm(x1)) / (t2 - t1)
        assert est == pytest.approx(rate, rel=1e-3)


# ----------------------------------------------------------------------------- P6.5
def _ship_exact():
    """The container ship's prime coefficients as exact fractions of their printed decimals."""
    from fractions import Fraction

    coef = values(load_data("container_ship")["coefficients"])
    return {k: Fraction(repr(v)) for k, v in coef.items()}


def _ship_mf(c):
    m_mat = [[c["m"] - c["Yvdot"], c["m"] * c["xG"] - c["Yrdot"]],
             [c["m"] * c["xG"] - c["Nvdot"], c["Iz"] - c["Nrdot"]]]  # fmt: skip
    f_mat = [[c["Yv"], c["Yr"] - c["m"]], [c["Nv"], c["Nr"] - c["m"] * c["xG"]]]
    return m_mat, f_mat


def _det(a):
    return a[0][0] * a[1][1] - a[0][1] * a[1][0]


def test_p6_ship_criterion_in_exact_arithmetic():
    """det F, det M and N'v/Y'v in exact rationals: C = det F, det A = det F / det M."""
    c = _ship_exact()
    m_mat, f_mat = _ship_mf(c)
    crit = _det(f_mat)
    assert float(crit) == pytest.approx(expected("P6", "C_ship"), rel=1e-12)
    assert float(crit / _det(m_mat)) == pytest.approx(expected("P6", "det_A_ship"), rel=1e-12)
    assert float(c["Nv"] / c["Yv"]) == pytest.approx(expected("P6", "x_cp_ship"), rel=1e-12)
    assert expected("P6", "straight_line_stable_ship") == (crit > 0)


def test_p6_ship_eigenvalues_from_a_long_simulation():
    """Integrate M x' = F x: the late log-slope is the slow eigenvalue, and the trace of
    M^-1 F (exact) minus it is the fast one; the sign of the slope is the verdict."""
    c = _ship_exact()
    m_mat, f_mat = _ship_mf(c)
    m_num, f_num = np.array(m_mat, dtype=float), np.array(f_mat, dtype=float)
    sol = solve_ivp(
        lambda t, x: np.linalg.solve(m_num, f_num @ x),
        (0.0, 400.0),
        [1.0, 0.3],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        dense_output=True,
    )
    slow = np.log(np.linalg.norm(sol.sol(400.0)) / np.linalg.norm(sol.sol(200.0))) / 200.0
    det_m = _det(m_mat)
    trace = float(
        (m_mat[1][1] * f_mat[0][0] - m_mat[0][1] * f_mat[1][0]
         + m_mat[0][0] * f_mat[1][1] - m_mat[1][0] * f_mat[0][1]) / det_m
    )  # fmt: skip
    np.testing.assert_allclose([trace - slow, slow], expected("P6", "eig_ship"), rtol=1e-6)
    assert (slow < 0) == expected("P6", "straight_line_stable_ship")


# ----------------------------------------------------------------------------- P10
def _p10():
    d = DATA["P10"]
    return d["m"], d["k"], d["b_under"], d["b_over"]


def test_p10_critical_damping_where_the_poles_meet():
    """Root-find on a signed pole-separation measure computed from python-control poles:
    Im(p)^2 for a complex pair, -(real gap / 2)^2 for two real poles."""
    m, k, _, _ = _p10()

    def separation(b):
        p = ct.tf([1.0], [m, b, k]).poles()
        if abs(p[0].imag) > 0:
            return float(p[0].imag ** 2)
        return -float((p[0].real - p[1].real) ** 2 / 4)

    b_c = brentq(separation, 1e-3, 100.0, xtol=1e-13)
    assert b_c == pytest.approx(expected("P10", "b_crit"), rel=1e-6)


def test_p10_roots_are_the_poles_of_the_transfer_function():
    m, k, bu, bo = _p10()
    pu = ct.tf([1.0], [m, bu, k]).poles()
    po = np.sort(ct.tf([1.0], [m, bo, k]).poles().real)[::-1]
    pu = pu[np.argsort(-pu.imag)]
    np.testing.assert_allclose(pu, expected("P10", "roots_under"), rtol=1e-9)
    np.testing.assert_allclose(po, expected("P10", "roots_over"), rtol=1e-9)
    assert abs(pu[0].imag) == pytest.approx(expected("P10", "omega_d_under"), rel=1e-9)


def _simulate(m, b, k, x0, v0, u, t_end):
    return solve_ivp(
        lambda t, x: [x[1], (u - b * x[1] - k * x[0]) / m],
        (0.0, t_end),
        [x0, v0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        dense_output=True,
    )


def test_p10_step_peak_by_fine_simulation():
    m, k, bu, _ = _p10()
    sol = _simulate(m, bu, k, 0.0, 0.0, 1.0, 5.0)
    res = minimize_scalar(
        lambda t: -sol.sol(t)[0], bounds=(0.5, 3.0), method="bounded", options={"xatol": 1e-10}
    )
    final = 1.0 / k
    assert res.x == pytest.approx(expected("P10", "step_peak_time"), rel=1e-6)
    assert (-res.fun - final) / final == pytest.approx(expected("P10", "step_overshoot"), rel=1e-6)


def test_p10_overdamped_impulse_peak_by_fine_simulation():
    m, k, _, bo = _p10()
    sol = _simulate(m, bo, k, 0.0, 1.0 / m, 0.0, 3.0)  # impulse: x(0+) = 0, x'(0+) = 1/m
    t_peak = brentq(lambda t: sol.sol(t)[1], 0.01, 2.0, xtol=1e-13)
    assert t_peak == pytest.approx(expected("P10", "impulse_peak_time_over"), rel=1e-7)


# ----------------------------------------------------------------------------- P67
def _reading():
    """f_x, f_y as printed; f_z > 0 found by root-finding |f| = g (not the square root)."""
    d = DATA["P67"]
    f_z = brentq(
        lambda z: np.hypot(np.hypot(d["f_x"], d["f_y"]), z) - d["g"], 0.0, 2 * d["g"], xtol=1e-14
    )
    return np.array([d["f_x"], d["f_y"], f_z]), d["g"]


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _gravity_in_body(roll, pitch, size):
    """Specific force at rest, (fwd, port, up), by rotating (0, 0, -size) (NED) into FSD."""
    r_nb = _ry(pitch) @ _rx(roll)  # body (fwd, stbd, down) -> level NED axes, zero yaw
    f_fsd = r_nb.T @ np.array([0.0, 0.0, -size])
    return f_fsd * np.array([1.0, -1.0, -1.0])


def test_p67_angles_by_least_squares_rotation_fit():
    f, _ = _reading()
    fit = least_squares(
        lambda ang: _gravity_in_body(ang[0], ang[1], np.linalg.norm(f)) - f,
        x0=[0.0, 0.0],
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    roll, pitch = np.degrees(fit.x)
    assert roll == pytest.approx(expected("P67", "roll_deg"), rel=1e-8, abs=1e-10)
    assert pitch == pytest.approx(expected("P67", "pitch_deg"), rel=1e-8)


def test_p67_rebuilt_reading_magnitude_and_small_angle():
    f, g = _reading()
    rebuilt = _gravity_in_body(
        np.radians(expected("P67", "roll_deg")),
        np.radians(expected("P67", "pitch_deg")),
        float(np.sqrt(np.sum(f**2))),
    )
    np.testing.assert_allclose(rebuilt, expected("P67", "f_rebuilt"), rtol=1e-8)
    np.testing.assert_allclose(rebuilt, f, rtol=1e-9)
    assert np.sqrt(f @ f) == pytest.approx(expected("P67", "magnitude"), rel=1e-12)
    assert f[2] == pytest.approx(expected("P67", "f_z_rebuilt"), rel=1e-12)
    assert f[1] == 0.0 == expected("P67", "roll_deg")  # y = 0.00 as printed: no roll
    # the small-angle pitch is the first Taylor term of asin(f_x/g)
    assert np.degrees(f[0] / g) == pytest.approx(expected("P67", "pitch_small_deg"), rel=1e-12)
    assert abs(expected("P67", "pitch_small_deg") - np.degrees(np.arcsin(f[0] / g))) < 0.01


# ------------------------------------------------------------------ method tests
# Each method test of the notebook (a verify_method call in a hidden block) is run here
# on its own unseen cases twice: an independent implementation (numerical integration,
# finite differences, a rotation) must pass it, and a function with one typical mistake
# must fail it. Cheap: no kernel, no nbgrader.


def _bearing_by_differences(mass, offset, rpm):
    """m |r_G''| with r_G = y_G (0, cos pt, sin pt) differenced twice in time."""
    p, h = rpm * 2 * np.pi / 60, 1e-3 / (rpm * 2 * np.pi / 60)
    r = [offset * np.array([0.0, np.cos(p * t), np.sin(p * t)]) for t in (-h, 0.0, h)]
    return mass * float(np.linalg.norm((r[0] - 2 * r[1] + r[2]) / h**2))


def _position_by_quadrature(t, speed, psi_max, t_up, t_hold_end, t_end):
    knots = [0.0, t_up, t_hold_end, t_end]

    def psi(s):
        return np.interp(s, knots, [0.0, psi_max, psi_max, 0.0])

    pts = [k for k in knots if 0 < k < t]
    X = quad(lambda s: speed * np.cos(psi(s)), 0.0, t, points=pts or None, epsrel=1e-12)[0]
    Y = quad(lambda s: speed * np.sin(psi(s)), 0.0, t, points=pts or None, epsrel=1e-12)[0]
    return X, Y


def _tail_by_differences(rho, speed, area, lift_slope, arm, h=1e-4):
    def moment(th, thd):
        return -arm * 0.5 * rho * speed**2 * area * lift_slope * (th + arm * thd / speed)

    return (
        (moment(h, 0.0) - moment(-h, 0.0)) / (2 * h),
        (moment(0.0, h) - moment(0.0, -h)) / (2 * h),
    )


def _simulated(t, m, b, k, x0, v0, u):
    sol = solve_ivp(
        lambda _t, s: [s[1], (u - b * s[1] - k * s[0]) / m],
        (0.0, max(t)),
        [x0, v0],
        t_eval=t,
        rtol=1e-11,
        atol=1e-14,
    )
    return sol.y[0]


def _gravity_by_rotation(roll, pitch, g):
    from scipy.spatial.transform import Rotation

    f = Rotation.from_euler("ZYX", [0.0, pitch, roll]).inv().apply([0.0, 0.0, -g])
    return f * np.array([1.0, -1.0, -1.0])  # (fwd, stbd, down) -> (fwd, port, up)


RIGHT = {
    "bearing_force": _bearing_by_differences,
    "position_at": _position_by_quadrature,
    "tail_derivatives": _tail_by_differences,
    "impulse_g": lambda t, m, b, k: _simulated(t, m, b, k, 0.0, 1.0 / m, 0.0),
    "step_h": lambda t, m, b, k: _simulated(t, m, b, k, 0.0, 0.0, 1.0),
    "gravity_reading": _gravity_by_rotation,
}

WRONG = {  # one typical mistake each
    "bearing_force": lambda mass, offset, rpm: mass * offset * (rpm / 60) ** 2,  # no 2 pi
    # the heading jumps to psi_max at t_up instead of ramping
    "position_at": lambda t, speed, psi_max, t_up, t_hold_end, t_end: _position_by_quadrature(
        t, speed, psi_max, 1e-9, t_hold_end, t_hold_end + 1e-9
    ),
    # N_thetadot with the arm once, not squared
    "tail_derivatives": lambda rho, speed, area, lift_slope, arm: (
        -0.5 * rho * speed**2 * area * lift_slope * arm,
        -0.5 * rho * speed * area * lift_slope * arm,
    ),
    # the impulse response without the 1/m
    "impulse_g": lambda t, m, b, k: m * _simulated(t, m, b, k, 0.0, 1.0 / m, 0.0),
    # the step response without the static gain 1/k
    "step_h": lambda t, m, b, k: k * _simulated(t, m, b, k, 0.0, 0.0, 1.0),
    # the y axis to starboard instead of port
    "gravity_reading": lambda roll, pitch, g: (
        _gravity_by_rotation(roll, pitch, g) * np.array([1.0, -1.0, 1.0])
    ),
}


(
    test_every_method_test_is_covered_here,
    test_an_independent_right_function_passes_the_hidden_cases,
    test_a_typical_mistake_fails_the_hidden_cases,
) = method_tests.key_tests("01_dynamics_fundamentals.ipynb", RIGHT, WRONG)
