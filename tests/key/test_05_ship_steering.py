"""Every [P12], [P22], [P26] key entry checked a second, independent way.

The notebook computes with transfer functions (python-control, sympy); these tests use
other routes: exact rational arithmetic, eigenvalues of state-space realisations,
Rosenbrock transmission zeros, Hurwitz determinants, a fine ODE simulation and a dense
frequency sweep.
"""

from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from course_lib import steering
from course_lib.answers import expected
from course_lib.data import load_data, values
from tools.variants.ship_steering import hurwitz_min  # the key's Hurwitz test

SHIP = load_data("container_ship")
COEF = values(SHIP["coefficients"])
A = np.array(SHIP["printed_model"]["A"]["value"])
B = np.array(SHIP["printed_model"]["B"]["value"]).reshape(2, 1)
C = np.array([[0.0, 1.0]])
PILOT = values(SHIP["autopilot"])


def close(a, b, rtol=1e-6, atol=0.0):
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=rtol, atol=atol)


# ---- state-space building blocks, independent of transfer functions -------------


def heading_ss():
    """x = [v, r, psi]: psi' = r."""
    Ah = np.zeros((3, 3))
    Ah[:2, :2] = A
    Ah[2, 1] = 1.0
    Bh = np.vstack([B, [[0.0]]])
    Ch = np.array([[0.0, 0.0, 1.0]])
    return Ah, Bh, Ch


def pid_closed_loop(kp, tau_d, tau_i):
    """Closed loop of the heading plant with an ideal PID, as a state-space matrix.

    u = kp (e + tau_d e' + xi / tau_i), xi' = e, e = psi_ref - psi. With psi' = r and
    psi_ref constant, e' = -r: the derivative acts on the measured yaw rate (the same
    characteristic polynomial as the ideal PID on the error).
    """
    Ah, Bh, Ch = heading_ss()
    # states [v, r, psi, xi]; u = kp(-psi + psi_ref) - kp tau_d r + kp/tau_i xi
    K = np.array([[0.0, kp * tau_d, kp, -kp / tau_i]])
    Acl = np.zeros((4, 4))
    Acl[:3, :3] = Ah
    Acl[3, 2] = -1.0  # xi' = psi_ref - psi
    Acl[:3, :] -= Bh @ K
    Bcl = np.zeros((4, 1))
    Bcl[:3] += Bh * kp  # psi_ref enters through kp e
    Bcl[3, 0] = 1.0
    Ccl = np.array([[0.0, 0.0, 1.0, 0.0]])
    return Acl, Bcl, Ccl


# ---- P26: the model from its coefficients ----------------------------------------


def test_P26_matrices_by_exact_rational_arithmetic():
    q = {k: Fraction(str(v)) for k, v in COEF.items()}
    M = [[q["m"] - q["Yvdot"], q["m"] * q["xG"] - q["Yrdot"]],
         [q["m"] * q["xG"] - q["Nvdot"], q["Iz"] - q["Nrdot"]]]  # fmt: skip
    F = [[q["Yv"], q["Yr"] - q["m"]], [q["Nv"], q["Nr"] - q["m"] * q["xG"]]]
    G = [q["Ydelta"], q["Ndelta"]]
    det = M[0][0] * M[1][1] - M[0][1] * M[1][0]
    Minv = [[M[1][1] / det, -M[0][1] / det], [-M[1][0] / det, M[0][0] / det]]
    Ax = [[sum(Minv[i][k] * F[k][j] for k in range(2)) for j in range(2)] for i in range(2)]
    Bx = [sum(Minv[i][k] * G[k] for k in range(2)) for i in range(2)]
    close(expected("P26", "A_from_coefficients"), np.array(Ax, dtype=float), rtol=1e-8)
    close(expected("P26", "B_from_coefficients"), np.array(Bx, dtype=float), rtol=1e-8)
    # ... and the reading reproduces the printed matrices to their printed precision
    # (one unit of the last printed digit: the source truncates B1 = -0.136 to -0.13).
    close(np.array(Ax, dtype=float), A, atol=0.03)
    close(np.array(Bx, dtype=float), B.ravel(), atol=0.03)


# ---- P22: transfer function factors ------------------------------------------------


def test_P22_poles_are_eigenvalues_of_A():
    ev = np.sort(-np.linalg.eigvals(A).real)
    close([expected("P22", "p1"), expected("P22", "p2")], ev, rtol=1e-9)
    assert expected("P22", "poles_stable") == bool(np.all(np.linalg.eigvals(A).real < 0))


def test_P22_zero_is_the_rosenbrock_transmission_zero():
    # det [[A - sI, B], [C, 0]] = 0  <=>  generalised eigenproblem
    Mx = np.block([[A, B], [C, np.zeros((1, 1))]])
    Nx = np.block([[np.eye(2), np.zeros((2, 1))], [np.zeros((1, 3))]])
    z = sla.eigvals(Mx, Nx)
    z = z[np.isfinite(z)].real
    close([expected("P22", "z1")], -z, rtol=1e-9)
    # high-frequency gain: s G(s) -> C B
    close(expected("P22", "K"), (C @ B).item(), rtol=1e-12)


def test_P22_heading_poles_and_zero_of_the_three_state_realisation():
    # x = [v, r, psi] with psi' = r: its eigenvalues are the poles of psi/delta, and its
    # Rosenbrock transmission zero the zero (a different route from P = (r/delta)/s).
    Ah, Bh, Ch = heading_ss()
    close(
        np.sort(expected("P22", "heading_poles")),
        np.sort(np.linalg.eigvals(Ah).real),
        rtol=1e-9,
        atol=1e-12,
    )
    Mx = np.block([[Ah, Bh], [Ch, np.zeros((1, 1))]])
    Nx = np.block([[np.eye(3), np.zeros((3, 1))], [np.zeros((1, 4))]])
    z = sla.eigvals(Mx, Nx)
    close(expected("P22", "heading_zeros"), z[np.isfinite(z)].real, rtol=1e-9)


def char_poly(zero_pair, k):
    # den(s) = s^2 (s + p1)(s + p2) ; num = K (s + z1)(s + a)(s + b)
    Kp, z1 = (C @ B).item(), expected("P22", "z1")
    den = np.poly(np.concatenate([[0, 0], np.linalg.eigvals(A).real]))
    num = Kp * np.poly([-z1, -zero_pair[0], -zero_pair[1]])
    return np.polyadd(den, k * num)


def test_P22_critical_gains_by_hurwitz_determinants():
    kc = expected("P22", "k_crit_fast_zeros")
    assert hurwitz_min(char_poly((0.1, 0.3), kc * 0.99)) < 0
    assert hurwitz_min(char_poly((0.1, 0.3), kc * 1.01)) > 0
    assert expected("P22", "k_crit_proposed_zeros") == 0.0
    for k in np.logspace(-5, 3, 200):
        assert hurwitz_min(char_poly((0.02, 0.1), k)) > 0, k


def test_P22_root_locus_ends_of_the_proposed_zeros():
    """Which branch ends where (the discussion of P22.2): sign changes of the
    characteristic polynomial on the real segments, and its roots at a large gain."""
    zp = (0.02, 0.1)
    p1, p2, z1 = expected("P22", "p1"), expected("P22", "p2"), expected("P22", "z1")
    for k in np.logspace(-4, 6, 101):
        f = np.poly1d(char_poly(zp, k))
        # the branch from -p1 is held on [-0.02, -p1]: a sign change at every gain
        assert f(-zp[0]) * f(-p1) < 0, k
        roots = np.roots(char_poly(zp, k))
        real = roots[np.abs(roots.imag) < 1e-9].real
        assert np.sum((real > -zp[0]) & (real < -p1)) == 1, k
        assert np.sum(real < -p2) == 1, k  # the branch from -p2, towards -inf
    roots = np.sort(np.roots(char_poly(zp, 1e6)).real)
    close(roots[1:], [-z1, -zp[1], -zp[0]], rtol=1e-4)
    assert roots[0] < -1e6  # about -K k
    # just off the origin the two new roots are complex: they leave the real axis there
    small = np.roots(char_poly(zp, 1e-6))
    assert np.sum(np.abs(small.imag) > 1e-6) == 2


# ---- P26: the root-locus PID ----------------------------------------------------------


def slow_eigs(kp):
    Acl, _, _ = pid_closed_loop(kp, PILOT["tau_d"], PILOT["tau_i"])
    return steering.slow_poles(np.linalg.eigvals(Acl), 3)


def in_sector(kp):
    sector = steering.Sector(PILOT["wn_min"], PILOT["wn_max"], PILOT["zeta_min"])
    return steering.sector_check(slow_eigs(kp), sector)[0]


def test_P26_sector_interval_and_design_by_state_space_eigenvalues():
    lo, hi, kp = (expected("P26", k) for k in ("kp_min_sector", "kp_max_sector", "kp"))
    assert lo < kp < hi
    assert in_sector(lo * (1 + 1e-5)) and in_sector(hi * (1 - 1e-5)) and in_sector(kp)
    assert not in_sector(lo * (1 - 1e-4)) and not in_sector(hi * (1 + 1e-4))
    assert expected("P26", "slow_in_sector") is True
    close(np.sort_complex(expected("P26", "slow_poles")), np.sort_complex(slow_eigs(kp)), rtol=1e-6)


def test_P26_step_by_fine_ode_simulation():
    Acl, Bcl, Ccl = pid_closed_loop(expected("P26", "kp"), PILOT["tau_d"], PILOT["tau_i"])
    # The ideal PID's derivative on the error also differentiates the reference step:
    # an impulse kp tau_d that kicks the state at t = 0+ (x(0+) = B kp tau_d delta).
    Ah, Bh, _ = heading_ss()
    x0 = np.zeros(4)
    x0[:3] = (Bh * expected("P26", "kp") * PILOT["tau_d"]).ravel()
    t = np.linspace(0, 40, 40001)
    sol = solve_ivp(lambda _t, x: Acl @ x + Bcl[:, 0], (0, 40), x0, t_eval=t,
                    rtol=1e-10, atol=1e-12, method="DOP853")  # fmt: skip
    y = Ccl @ sol.y
    y = y.ravel()
    overshoot = (y.max() - 1) * 100
    outside = np.flatnonzero(np.abs(y - 1) > 0.02)
    settling = t[outside[-1] + 1]
    close(expected("P26", "pid_overshoot_percent"), overshoot, rtol=5e-3)
    close(expected("P26", "pid_settling_time"), settling, rtol=1e-2)


def test_P26_nyquist_count_against_closed_loop_poles():
    ev = np.linalg.eigvals(pid_closed_loop(expected("P26", "kp"), 2.0, 6.0)[0])
    Z = int(np.sum(ev.real > 0))
    P_open = 0  # poles of P C: 0, 0, -p1, -p2 - none in the open right half-plane
    assert expected("P26", "nyquist_encirclements") == Z - P_open


def test_P26_margins_by_dense_frequency_sweep():
    kp = expected("P26", "kp")
    Lf = lambda w: (steering.heading_transfer_function(A, B) * steering.pid_controller(kp, 2, 6))(
        1j * w
    )
    w = np.logspace(-3, 2, 400001)
    Lw = Lf(w)
    ph = np.unwrap(np.angle(Lw))
    mag = np.abs(Lw)
    # phase crossover(s): phase through -180 deg (mod 360)
    x = (ph + np.pi) / (2 * np.pi)
    cross = np.flatnonzero(np.diff(np.floor(x)) != 0)
    gms = [1 / mag[i] for i in cross]
    gm = min(gms, key=lambda g: abs(np.log(g)))
    close(expected("P26", "gain_margin"), gm, rtol=1e-3)
    # gain crossover
    gc = np.flatnonzero(np.diff(np.sign(mag - 1)) != 0)
    wc = w[gc[-1]]
    close(expected("P26", "crossover_frequency"), wc, rtol=1e-3)
    close(expected("P26", "phase_margin_deg"), (np.degrees(ph[gc[-1]]) + 180) % 360, rtol=1e-3)
    # and the gain margin means what it says: the closed loop loses stability there
    unstable = lambda g: np.max(np.linalg.eigvals(pid_closed_loop(kp * g, 2, 6)[0]).real) > 0
    assert unstable(gm * 0.99) and not unstable(gm * 1.01)


def test_P26_loopshaping_controller_roots():
    # C = L/P = wc (s + p1)(s + p2) / (K (s + z1)): zeros at the eigenvalues of A,
    # pole at the transmission zero.
    close(
        np.sort(expected("P26", "loopshaping_C_zeros")),
        np.sort(np.linalg.eigvals(A).real),
        rtol=1e-9,
    )
    close(expected("P26", "loopshaping_C_poles"), [-expected("P22", "z1")], rtol=1e-9)
    # L = wc/s has phase -90 deg at every frequency: PM = 90 exactly.
    close(expected("P26", "loopshaping_phase_margin_deg"), 90.0, rtol=1e-9)


def test_P26_pid_equivalent_by_coefficient_matching():
    K, z1 = expected("P22", "K"), expected("P22", "z1")
    p1, p2 = expected("P22", "p1"), expected("P22", "p2")
    wc = PILOT["wc"]
    kp, td, ti = expected("P26", "pid_equivalent_of_loopshaping")
    # kp (td s^2 + s + 1/ti) == wc/(K z1) (s^2 + (p1+p2) s + p1 p2)
    k = wc / (K * z1)
    close([kp * td, kp, kp / ti], [k, k * (p1 + p2), k * p1 * p2], rtol=1e-8)


def test_P26_dimensional_gains_in_the_time_domain():
    # A PID in real time acting on e(t) = sin(w t) must give the same u(t) as the
    # nondimensional PID acting on e(t') = sin(w (L/U) t') at t' = t U/L.
    L, U = SHIP["ship"]["L"]["value"], SHIP["ship"]["U"]["value"]
    Kp, Ki, Kd = expected("P26", "dimensional_gains")
    kp = expected("P26", "kp")
    w, t = 0.05, np.linspace(0, 200, 7)
    u_real = Kp * np.sin(w * t) + Ki * (1 - np.cos(w * t)) / w + Kd * w * np.cos(w * t)
    T = L / U
    tp, wp = t / T, w * T  # nondimensional time and frequency
    u_nd = kp * (np.sin(wp * tp) + (1 - np.cos(wp * tp)) / (wp * PILOT["tau_i"])
                 + PILOT["tau_d"] * wp * np.cos(wp * tp))  # fmt: skip
    close(u_real, u_nd, rtol=1e-8)


# ---- P12 -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unstable_ship():
    sp_ = values(SHIP["spiral"])
    return steering.SpiralCurve(K=sp_["K"], n1=sp_["n1_unstable"], n3=sp_["n3"], T=sp_["T"])


def test_P12_loop_width_by_simulated_spiral_test(unstable_ship):
    d_key = expected("P12", "delta_loop_half_width")
    n = 241
    d, r = steering.spiral_test_simulation(unstable_ship, delta_max=0.6, n_steps=n)
    down_d, down_r = d[:n], r[:n]
    jump = np.flatnonzero(np.sign(down_r[1:]) != np.sign(down_r[:-1]))[0]
    step = 1.2 / (n - 1)
    # the jump to the other branch happens at the first rudder angle beyond -d_key
    assert down_d[jump] >= -d_key - 1e-12 and down_d[jump + 1] < -d_key + step
    close(-down_d[jump + 1], d_key, atol=step)


def test_P12_turning_against_the_rudder_by_simulation(unstable_ship):
    r0 = expected("P12", "r_against_rudder")
    # The nonzero roots of n1 r + n3 r^3 = 0
    roots = np.roots([unstable_ship.n3, 0, unstable_ship.n1, 0]).real
    close(r0, roots.max(), rtol=1e-10)
    # Hold a small negative rudder angle starting from a steady port turn: the ship keeps
    # turning positive, against the rudder, at a rate below r0.
    sol = solve_ivp(lambda t, y: [(-0.05 * unstable_ship.K - unstable_ship.n1 * y[0]
                                   - unstable_ship.n3 * y[0] ** 3) / unstable_ship.T],
                    (0, 200), [0.9], rtol=1e-10)  # fmt: skip
    assert 0 < sol.y[0, -1] < r0 * 1.2


def steady_turn_is_stable(curve, r_star, eps=1e-3, horizon=40.0):
    """Start a steady turn r* (held rudder delta(r*)) with a small kick: does it come back?"""
    d = curve.rudder(np.array([r_star]))[0]
    rhs = lambda t, y: [(curve.K * d - curve.n1 * y[0] - curve.n3 * y[0] ** 3) / curve.T]
    ends = [solve_ivp(rhs, (0, horizon), [r_star + s * eps], rtol=1e-10, atol=1e-12).y[0, -1]
            for s in (-1, 1)]  # fmt: skip
    return all(abs(e - r_star) < eps for e in ends)


def test_P12_fold_is_the_stability_edge_by_simulation(unstable_ship):
    r_fold = expected("P12", "r_fold")
    # perturbed steady turns decay just outside the fold and run away just inside it
    for r_star in (1.02 * r_fold, 0.9 * expected("P12", "r_against_rudder"), 1.0):
        assert steady_turn_is_stable(unstable_ship, r_star), r_star
    for r_star in (0.98 * r_fold, 0.5 * r_fold, 0.05):
        assert not steady_turn_is_stable(unstable_ship, r_star), r_star
    # and d delta / d r vanishes there (centred finite difference, not the formula)
    h = 1e-6
    slope = (
        unstable_ship.rudder(np.array([r_fold + h])) - unstable_ship.rudder(np.array([r_fold - h]))
    ) / (2 * h)
    assert abs(slope[0]) < 1e-9


def test_P12_trial_counts_by_an_own_sweep(unstable_ship):
    # An own spiral trial with solve_ivp (not steering.spiral_test_simulation), started on
    # the upper branch, rudder +0.6 -> -0.6 -> +0.6 in steps of 0.02 as in the notebook.
    c = unstable_ship
    down = np.linspace(0.6, -0.6, 61)
    sweep = np.concatenate([down, down[::-1][1:]])
    r, rec = 1.0, []
    for d in sweep:
        rhs = lambda t, y, d=d: [(c.K * d - c.n1 * y[0] - c.n3 * y[0] ** 3) / c.T]
        r = solve_ivp(rhs, (0, 80.0), [r], method="LSODA", rtol=1e-10, atol=1e-12).y[0, -1]
        rec.append(r)
    rec = np.array(rec)
    against = np.sign(sweep) * np.sign(rec) < 0
    assert int(against.sum()) == expected("P12", "trial_points_against_rudder")
    assert int(np.sum(np.abs(rec) < expected("P12", "r_fold"))) == expected(
        "P12", "trial_points_on_unstable_branch"
    )
    # every recorded turn against the rudder lies on a stable outer branch
    assert np.all(np.abs(rec[against]) > expected("P12", "r_fold"))
    assert np.all(np.abs(rec[against]) < expected("P12", "r_against_rudder"))
    # the count is the number of rudder angles inside the loop, 0 < |delta| < delta_loop
    inside = (np.abs(down) > 1e-12) & (np.abs(down) < expected("P12", "delta_loop_half_width"))
    assert int(inside.sum()) == expected("P12", "trial_points_against_rudder")
