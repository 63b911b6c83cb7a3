"""Second, independent checks of the answer key of 03_submarine_pitch ([P11], [P13], [P23]).

Nothing here calls the notebook's code path: the DSRV model is rebuilt from the data
file with explicit 2x2 inverse formulas (as Fossen's MSS ``DSRV.m`` writes them), gains
come from our own Ackermann formula, responses from tightly tolerated ``solve_ivp``
runs, stability edges from eigenvalue sweeps and simulated growth, and the reversal
speed from its closed form. The method tests (at the end) take only the hidden cases
from the notebook, and grade functions written here against them.
"""

from __future__ import annotations

import math

import method_tests  # tests/ is on sys.path (pytest's rootdir insertion)
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from course_lib.answers import expected
from course_lib.data import load_data, values

G_ACC = 9.81
DATA = load_data("dsrv")
C = values(DATA["coefficients"])
U = DATA["operating_point"]["U"]["value"]
L = DATA["operating_point"]["L"]["value"]
X0 = np.array([0.1, 0.01, np.deg2rad(3.0), 1.0])  # the notebook's X0 (see the key comment)
POLES = np.array([-0.95 + 0.31j, -0.95 - 0.31j, -0.59 + 0.81j, -0.59 - 0.81j])


def close(value, key, rtol=1e-3, atol=0.0):
    np.testing.assert_allclose(np.asarray(value), np.asarray(key), rtol=rtol, atol=atol)


# ---------------------------------------------------------------- P11 roll


ROLL = values(load_data("submarine_roll")["roll"])


def roll_matrix(k, speed, unit_force, inertia, damping):
    """State matrix of [phi, p] in a chosen force unit (N or kN), built by hand."""
    W = ROLL["weight"] * 1000.0 * G_ACC / unit_force
    K_d = ROLL["K_delta"] * 1000.0 * G_ACC / unit_force * 180.0 / math.pi
    K_d *= (speed / ROLL["U_ref"]) ** 2
    stiffness = -W * ROLL["g_above_b"] - K_d * k
    return np.array([[0.0, 1.0], [-stiffness / inertia, -damping / inertia]])


@pytest.mark.parametrize(
    ("name", "speed"), [("k_min_5", 5.0), ("k_min_2p5", 2.5)], ids=["5 m/s", "2.5 m/s"]
)
def test_roll_gain_edge_from_eigenvalue_bisection(name, speed):
    """The eigenvalue edge in kN units, for two unrelated inertia/damping pairs."""
    for inertia, damping in ((1.0e4, 2.0e3), (5.0e4, 50.0)):  # kN m s^2, kN m s

        def growth(k, inertia=inertia, damping=damping):
            return np.max(np.linalg.eigvals(roll_matrix(k, speed, 1e3, inertia, damping)).real)

        edge = brentq(growth, 0.0, 200.0, xtol=1e-12)
        close(edge, expected("P11", name), rtol=1e-6)


def test_roll_edge_by_simulation_and_ratio():
    """Just above the edge roll decays, just below it grows (simulated, SI units)."""
    k5 = expected("P11", "k_min_5")
    for k, grows in ((0.99 * k5, True), (1.01 * k5, False)):
        A = roll_matrix(k, 5.0, 1.0, 1.0e7, 2.0e6)
        sol = solve_ivp(lambda _t, x, A=A: A @ x, (0, 400), [0.01, 0.0], rtol=1e-9, atol=1e-12)
        assert (abs(sol.y[0, -1]) > 0.01) == grows
    close(expected("P11", "k_min_ratio"), expected("P11", "k_min_2p5") / k5, rtol=1e-9)
    close(expected("P11", "k_min_ratio"), (5.0 / 2.5) ** 2, rtol=1e-9)


def test_roll_statically_unstable_without_fins():
    eig = np.linalg.eigvals(roll_matrix(0.0, 5.0, 1.0, 1.0e7, 2.0e6))
    assert expected("P11", "statically_unstable") == bool(np.max(eig.real) > 0)


def test_stall_speed_by_moment_balance_and_saturated_simulation():
    """Below U_stall the fins at their stall angle cannot right a 2 deg heel.

    Two independent routes: bisection on the moment balance |K_delta(U)| delta_stall =
    W GB phi (kN units), and simulations of the fin-saturated closed loop just above and
    just below the key's speed (recovers / capsizes), with a gain above k_min.
    """
    stall, phi = math.radians(15.0), math.radians(2.0)
    W = ROLL["weight"] * 1000.0 * G_ACC / 1e3  # kN
    K_ref = abs(ROLL["K_delta"]) * 1000.0 * G_ACC / 1e3 * 180.0 / math.pi  # kN m / rad

    def surplus(speed):
        return K_ref * (speed / ROLL["U_ref"]) ** 2 * stall - W * ROLL["g_above_b"] * phi

    close(brentq(surplus, 0.5, 10.0, xtol=1e-12), expected("P11", "U_stall"), rtol=1e-6)
    U_key = expected("P11", "U_stall")
    for speed, recovers in ((1.02 * U_key, True), (0.98 * U_key, False)):
        K_d = -K_ref * (speed / ROLL["U_ref"]) ** 2
        k = 1.5 * W * ROLL["g_above_b"] / -K_d  # 1.5 x the smallest stabilising gain

        def rhs(_t, x, K_d=K_d, k=k):
            fin = np.clip(k * x[0], -stall, stall)
            return [x[1], (W * ROLL["g_above_b"] * np.sin(x[0]) + K_d * fin - 2e3 * x[1]) / 1e4]

        sol = solve_ivp(rhs, (0, 300), [phi, 0.0], rtol=1e-9, atol=1e-12)
        assert (abs(sol.y[0, -1]) < 1e-3) == recovers


# ---------------------------------------------------------------- the DSRV, rebuilt


def dsrv_nondim(coeffs=None, speed=U):
    """A, B as MSS DSRV.m writes them: explicit 2x2 inverse of the mass matrix."""
    c = dict(C if coeffs is None else coeffs)
    Mth = c["M_theta_U2"] / speed**2 if "M_theta" not in c else c["M_theta"]
    m11, m12 = c["m"] - c["Z_wdot"], -c["Z_qdot"]
    m21, m22 = -c["M_wdot"], c["I_y"] - c["M_qdot"]
    det = m11 * m22 - m12 * m21
    # Z = Z_w w + (Z_q + m) q + Z_d d;  M = M_w w + M_q q + M_th th + M_d d
    zrow = np.array([c["Z_w"], c["Z_q"] + c["m"], 0.0, 0.0])
    mrow = np.array([c["M_w"], c["M_q"], Mth, 0.0])
    A = np.zeros((4, 4))
    A[0] = (m22 * zrow - m12 * mrow) / det
    A[1] = (-m21 * zrow + m11 * mrow) / det
    A[2, 1] = 1.0
    A[3, 0], A[3, 2] = -1.0, 1.0
    B = np.array(
        [
            (m22 * c["Z_delta"] - m12 * c["M_delta"]) / det,
            (-m21 * c["Z_delta"] + m11 * c["M_delta"]) / det,
            0.0,
            0.0,
        ]
    )
    return A, B


def dsrv_dim(speed=U, length=L):
    """Dimensional model: d/dt = (U/L) d/dt', w = U w', q = U/L q', z = L z'."""
    A, B = dsrv_nondim(speed=speed)
    s = np.array([speed, speed / length, 1.0, length])
    Ad = (speed / length) * A * s[:, None] / s[None, :]
    Bd = (speed / length) * B * s
    return Ad, Bd


def ackermann(A, B, poles):
    """K = [0 ... 0 1] C^-1 phi(A), phi the desired characteristic polynomial."""
    n = A.shape[0]
    ctrb = np.column_stack([np.linalg.matrix_power(A, i) @ B for i in range(n)])
    coeffs = np.real(np.poly(poles))
    phi = sum(c * np.linalg.matrix_power(A, n - i) for i, c in enumerate(coeffs))
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    return e_n @ np.linalg.solve(ctrb, phi)


def sorted_eigs(v):
    return np.array(sorted(np.asarray(v, complex), key=lambda z: (round(z.real, 9), z.imag)))


# ---------------------------------------------------------------- P13


def vertical_plane_residual(xdot, x, zG, delta=0.0):
    """Nonlinear surge/heave/pitch/kinematics residual with DSRV-like numbers (SI-free).

    x = [u, w, q, theta, z]; Fossen's rigid-body terms with (x_G, z_G), hydrostatics of a
    neutrally buoyant body with B at height BG above G, and linear hydrodynamics that
    respect the top/bottom symmetry.
    """
    m, Iy, xG, W, BG, U0 = 2.0, 0.7, 0.0, 3.0, 0.4, 1.0
    Xud, Xu = -0.1, -0.3
    Zwd, Zqd, Zw, Zq, Zd = -1.5, -0.01, -2.0, -0.8, -1.0
    Mwd, Mqd, Mw, Mq, Md = -0.01, -0.1, 0.5, -0.6, -0.4
    u, w, q, th, _z = x
    ud, wd, qd, thd, zd = xdot
    X = m * (ud + q * w - xG * q**2 + zG * qd) - Xud * ud - Xu * (u - U0)
    Z = m * (wd - u * q - zG * q**2 - xG * qd) - (
        Zwd * wd + Zqd * qd + Zw * w + Zq * q + Zd * delta
    )
    M = Iy * qd + m * (zG * (ud + w * q) - xG * (wd - u * q))
    M -= Mwd * wd + Mqd * qd + Mw * w + Mq * q + Md * delta - W * BG * math.sin(th)
    return np.array([X, Z, M, thd - q, zd - (u * math.sin(th) - w * math.cos(th))])


def surge_coupling(zG):
    x0 = np.array([1.0, 0, 0, 0, 0])
    h = 1e-6
    J = np.zeros((5, 10))
    for j in range(10):
        e = np.zeros(10)
        e[j] = h
        J[:, j] = (
            vertical_plane_residual(e[:5], x0 + e[5:], zG)
            - vertical_plane_residual(-e[:5], x0 - e[5:], zG)
        ) / (2 * h)
    off = [J[0, j] for j in (1, 2, 3, 4, 6, 7, 8, 9)] + [
        J[i, j] for i in range(1, 5) for j in (0, 5)
    ]
    return float(np.max(np.abs(off)))


def test_surge_decouples_by_numerical_jacobian():
    """Finite-difference Jacobian of the nonlinear equations, origin level with G."""
    assert surge_coupling(0.3) > 0.1  # with z_G != 0 the m z_G terms couple (the test can fail)
    assert expected("P13", "surge_decouples") == (surge_coupling(0.0) < 1e-8)


def test_char_poly_and_pitch_stability():
    A, _ = dsrv_nondim()
    A3 = A[:3, :3]
    m11, m12 = C["m"] - C["Z_wdot"], -C["Z_qdot"]
    m21, m22 = -C["M_wdot"], C["I_y"] - C["M_qdot"]
    det_m = m11 * m22 - m12 * m21
    close(expected("P13", "char_poly_wqtheta"), det_m * np.real(np.poly(A3)), rtol=1e-6)
    stable = bool(np.all(np.linalg.eigvals(A3).real < 0))
    assert expected("P13", "pitch_stable_open_loop") == stable


def _poly_for(Mth):
    c = dict(C, M_theta=Mth)
    A, _ = dsrv_nondim(c)
    return np.real(np.poly(A[:3, :3]))


def test_Mtheta_bounds_by_root_finding():
    a1 = lambda Mth: _poly_for(Mth)[2]
    hur = lambda Mth: _poly_for(Mth)[1] * _poly_for(Mth)[2] - _poly_for(Mth)[0] * _poly_for(Mth)[3]
    close(brentq(a1, -0.1, 0.1, xtol=1e-14), expected("P13", "Mtheta_bound_a1"), rtol=1e-6)
    close(brentq(hur, -0.1, 0.1, xtol=1e-14), expected("P13", "Mtheta_bound_hurwitz"), rtol=1e-6)
    # the binding edge is M_theta = 0 (a0 = Z_w M_theta): eigenvalues change side there
    lead = lambda Mth: np.max(np.linalg.eigvals(dsrv_nondim(dict(C, M_theta=Mth))[0][:3, :3]).real)
    assert lead(-1e-4) < 0 < lead(1e-4)


def test_Mw_critical_by_eigenvalues():
    """With M_theta = 0, the [w, q] pair loses stability when M_w passes the key value."""

    def lead(Mw):
        A, _ = dsrv_nondim(dict(C, M_w=Mw, M_theta=0.0))
        return np.max(np.linalg.eigvals(A[:2, :2]).real)

    close(brentq(lead, 0.0, 0.1, xtol=1e-14), expected("P13", "Mw_critical"), rtol=1e-6)


def test_BG_dimensionally():
    rho = 1025.0
    Mth_dim = C["M_theta_U2"] / U**2 * 0.5 * rho * U**2 * L**3  # N m / rad
    weight = C["m"] * 0.5 * rho * L**3 * G_ACC  # N (neutrally buoyant)
    close(-Mth_dim / weight, expected("P13", "BG"), rtol=1e-9)


def test_depth_is_marginal_by_simulation():
    A, _ = dsrv_nondim()
    assert np.min(np.abs(np.linalg.eigvals(A))) < 1e-12
    close(expected("P13", "depth_eigenvalue"), 0.0, atol=1e-12)
    sol = solve_ivp(lambda _t, x: A @ x, (0, 200), [0, 0, 0, 1.0], rtol=1e-10, atol=1e-12)
    decays = abs(sol.y[3, -1]) < 0.5
    assert expected("P13", "depth_stable_open_loop") == decays
    assert expected("P23", "open_loop_asymptotically_stable") == decays


# ---------------------------------------------------------------- P23


def test_A_B_against_explicit_inverse():
    A, B = dsrv_nondim()
    close(A, expected("P23", "A"), rtol=1e-9, atol=1e-12)
    close(B, expected("P23", "B"), rtol=1e-9, atol=1e-12)


def test_open_loop_eigenvalues_from_the_determinant():
    """Roots of det(s M - F) by sympy, not numpy's eigenvalue solver."""
    s = sp.symbols("s")
    Mth = C["M_theta_U2"] / U**2
    Mm = sp.Matrix(
        [
            [C["m"] - C["Z_wdot"], -C["Z_qdot"], 0, 0],
            [-C["M_wdot"], C["I_y"] - C["M_qdot"], 0, 0],
            [0, 0, 1, 0],
            [0, 0, 0, 1],
        ]
    )
    F = sp.Matrix(
        [
            [C["Z_w"], C["Z_q"] + C["m"], 0, 0],
            [C["M_w"], C["M_q"], Mth, 0],
            [0, 1, 0, 0],
            [-1, 0, 1, 0],
        ]
    )
    roots = sp.Poly(sp.expand((s * Mm - F).det(method="berkowitz")), s).nroots(n=15)
    close(sorted_eigs([complex(r) for r in roots]), expected("P23", "eig_open_loop"), atol=1e-9)


def test_C_h_and_mode_stability_by_simulation():
    damping = np.array([[C["Z_w"], C["Z_q"] + C["m"]], [C["M_w"], C["M_q"]]])
    close(np.linalg.det(damping), expected("P23", "C_h"), rtol=1e-9)
    A, _ = dsrv_nondim()
    sol = solve_ivp(lambda _t, x: A @ x, (0, 60), [0.1, 0.1, 0.1, 0.0], rtol=1e-10, atol=1e-13)
    decayed = np.max(np.abs(sol.y[:3, -1])) < 1e-6
    assert expected("P23", "pitch_heave_modes_stable") == decayed


def test_step_steady_state_by_long_simulation():
    Ad, Bd = dsrv_dim()
    sol = solve_ivp(
        lambda _t, x: Ad @ x + Bd, (0, 500), np.zeros(4), rtol=1e-11, atol=1e-13, dense_output=True
    )
    w_end, th_end = sol.y[0, -1], sol.y[2, -1]
    z_rate = (sol.sol(500.0)[3] - sol.sol(490.0)[3]) / 10.0
    close(w_end, expected("P23", "step_steady_w"), rtol=1e-6)
    close(th_end, expected("P23", "step_steady_theta"), rtol=1e-6)
    close(z_rate, expected("P23", "step_climb_rate"), rtol=1e-6)


def test_reversal_speed_closed_form():
    """Steady state: Z_w w + Z_d d = 0, M_w w + M_th th + M_d d = 0, th - w = 0."""
    c = C
    U2 = c["M_theta_U2"] * c["Z_delta"] / (c["M_delta"] * c["Z_w"] - c["M_w"] * c["Z_delta"])
    close(math.sqrt(U2), expected("P23", "reversal_speed"), rtol=1e-9)


def test_gains_by_ackermann():
    Ad, Bd = dsrv_dim()
    K = ackermann(Ad, Bd, POLES)
    close(K, expected("P23", "K_dimensional"), rtol=1e-6)
    A, B = dsrv_nondim()
    Kp = ackermann(A, B, POLES * L / U)
    close(Kp, expected("P23", "K_nondimensional"), rtol=1e-6)
    # the key gain really puts the poles where asked
    Kk = np.asarray(expected("P23", "K_dimensional"))
    eig = sorted_eigs(np.linalg.eigvals(Ad - np.outer(Bd, Kk)))
    close(eig, expected("P23", "closed_loop_poles"), rtol=1e-6)
    close(expected("P23", "closed_loop_poles"), sorted_eigs(POLES), rtol=1e-12)


def closed_loop_metrics(g):
    """(peak |delta|, 2 % settling time of z) from X0, by a fine solve_ivp run."""
    Ad, Bd = dsrv_dim()
    K = ackermann(Ad, Bd, g * POLES)
    Acl = Ad - np.outer(Bd, K)
    t_end = 40.0 / g
    sol = solve_ivp(
        lambda _t, x: Acl @ x,
        (0, t_end),
        X0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        dense_output=True,
    )
    t = np.linspace(0, t_end, 200001)
    x = sol.sol(t)
    peak = float(np.max(np.abs(K @ x)))
    z = np.abs(x[3])
    band = 0.02 * z.max()
    i = int(np.nonzero(z > band)[0][-1])
    t_s = brentq(lambda tt: abs(sol.sol(tt)[3]) - band, t[i], t[i + 1], xtol=1e-12)
    return peak, t_s


def test_closed_loop_design_point_by_fine_simulation():
    peak, t_s = closed_loop_metrics(1.0)
    close(peak, expected("P23", "peak_fin_g1"), rtol=1e-6)
    close(t_s, expected("P23", "settling_time_g1"), rtol=1e-3)


def test_g_sweep_by_fine_simulation():
    gs = np.asarray(expected("P23", "g_sweep"))
    metrics = np.array([closed_loop_metrics(g) for g in gs])
    close(metrics[:, 0], expected("P23", "peak_fin_sweep"), rtol=1e-3)
    close(metrics[:, 1], expected("P23", "settling_sweep"), rtol=1e-3)
    # the fin-limit g really gives a 25 deg peak
    peak, _ = closed_loop_metrics(expected("P23", "g_fin_limit"))
    close(peak, np.deg2rad(25.0), rtol=1e-3)


def saturated_solution(g, t_end, **kw):
    """LSODA run of the closed loop with planes clipped at 25 deg (Ackermann gains)."""
    Ad, Bd = dsrv_dim()
    K = ackermann(Ad, Bd, g * POLES)
    lim = np.deg2rad(25.0)

    def rhs(_t, x):
        return Ad @ x + Bd * min(max(-(K @ x), -lim), lim)

    return solve_ivp(rhs, (0, t_end), X0, method="LSODA", rtol=1e-10, atol=1e-12, **kw)


def test_saturated_planes_by_other_integrator_and_window():
    """Amplitude over [800, 900] s of a 900 s LSODA run: the limit cycle is the attractor."""
    gs = np.asarray(expected("P23", "g_sweep"))
    amps = []
    for g in gs:
        sol = saturated_solution(g, 900.0, dense_output=True)
        amps.append(np.max(np.abs(sol.sol(np.linspace(800.0, 900.0, 40001))[3])))
    close(amps, expected("P23", "saturated_depth_amplitude_sweep"), rtol=1e-3, atol=1e-6)


def test_limit_cycle_period_by_events():
    sol = saturated_solution(1.0, 900.0, events=_upward_z)
    times = sol.t_events[0]
    times = times[times > 700.0]
    assert times.size >= 5
    close(np.mean(np.diff(times)), expected("P23", "limit_cycle_period_g1"), rtol=1e-3)


def _upward_z(_t, x):
    return x[3]


_upward_z.direction = 1.0


# ---------------------------------------------------------------- method tests (issue 20)
# The hidden cases of the notebook's verify_method calls, read from the notebook itself:
# the right function passes them, and each typical mistake fails at least one case.


def _roll_poles_flipped_fin(k, inertia, damping, stiffness, K_delta):
    disc = np.sqrt(complex(damping**2 - 4.0 * inertia * (stiffness + K_delta * k)))
    return np.array([-damping + disc, -damping - disc]) / (2.0 * inertia)


def _roll_poles_by_numpy(k, inertia, damping, stiffness, K_delta, ascending=False):
    """numpy's roots, the larger real part first (of a pair, +imag first), or reversed."""
    roots = np.roots([inertia, damping, stiffness - K_delta * k]).astype(complex)
    order = sorted(roots, key=lambda z: (-round(z.real, 9), -z.imag))
    return np.array(order[::-1] if ascending else order)


def _model(c, with_x_G=True, added_mass=True):
    m, x_g = c["m"], c["x_G"] if with_x_G else 0.0
    za, ma = (c["Z_wdot"], c["M_qdot"]) if added_mass else (0.0, 0.0)
    mass = np.eye(4)
    mass[:2, :2] = [[m - za, -(m * x_g + c["Z_qdot"])], [-(m * x_g + c["M_wdot"]), c["I_y"] - ma]]
    force = np.array(
        [
            [c["Z_w"], c["Z_q"] + m, 0.0, 0.0],
            [c["M_w"], c["M_q"] - m * x_g, c["M_theta"], 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [-1.0, 0.0, 1.0, 0.0],
        ]
    )
    plane = np.array([[c["Z_delta"]], [c["M_delta"]], [0.0], [0.0]])
    return np.linalg.solve(mass, force), np.linalg.solve(mass, plane)


def _scaled(A, B, U, L, time_factor=True, inverse=False):
    T = np.diag([U, U / L, 1.0, L])
    Ti = np.linalg.inv(T)
    f = U / L if time_factor else 1.0
    A_d = f * (Ti @ np.asarray(A) @ T if inverse else T @ np.asarray(A) @ Ti)
    return A_d, f * T @ np.reshape(B, (4, 1))


def _ackermann(A, B, poles, sign=1.0, flat=False):
    a, b = np.asarray(A, float), np.asarray(B, float).reshape(-1, 1)
    n = a.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(a, i) @ b for i in range(n)])
    phi = np.real(np.poly(poles))
    phi_a = sum(c * np.linalg.matrix_power(a, n - i) for i, c in enumerate(phi))
    K = sign * np.linalg.solve(ctrb.T, np.eye(n)[-1]) @ phi_a
    return K if flat else K.reshape(1, n)


RIGHT = {
    "roll_poles": _roll_poles_by_numpy,
    "pitch_heave_matrices": _model,
    "dimensional_model": _scaled,
    "stability_parameter": lambda c: (
        c["Z_w"] * (c["M_q"] - c["m"] * c["x_G"]) - c["M_w"] * (c["Z_q"] + c["m"])
    ),
    "placement_gain": _ackermann,
}
WRONG = {
    "roll_poles": {
        "the fin moment with the wrong sign": _roll_poles_flipped_fin,
        "the smaller real part first": lambda *a: _roll_poles_by_numpy(*a, ascending=True),
    },
    "pitch_heave_matrices": {
        "x_G left out": lambda c: _model(c, with_x_G=False),
        "no added mass": lambda c: _model(c, added_mass=False),
        "B flat, shape (4,)": lambda c: (_model(c)[0], _model(c)[1].ravel()),
    },
    "dimensional_model": {
        "time left nondimensional": lambda A, B, U, L: _scaled(A, B, U, L, time_factor=False),
        "T^-1 A T": lambda A, B, U, L: _scaled(A, B, U, L, inverse=True),
    },
    "stability_parameter": {
        "x_G left out": lambda c: c["Z_w"] * c["M_q"] - c["M_w"] * (c["Z_q"] + c["m"]),
        "the sign of the Munk term": lambda c: (
            c["Z_w"] * (c["M_q"] - c["m"] * c["x_G"]) + c["M_w"] * (c["Z_q"] + c["m"])
        ),
    },
    "placement_gain": {
        "the gain of A + BK": lambda A, B, p: _ackermann(A, B, p, sign=-1.0),
        "a flat gain, shape (n,)": lambda A, B, p: _ackermann(A, B, p, flat=True),
        "the poles' conjugates dropped": lambda A, B, p: _ackermann(A, B, np.real(p)),
    },
}


(
    test_every_method_test_is_covered_here,
    test_an_independent_right_function_passes_the_hidden_cases,
    test_a_typical_mistake_fails_the_hidden_cases,
) = method_tests.key_tests("03_submarine_pitch.ipynb", RIGHT, WRONG)
