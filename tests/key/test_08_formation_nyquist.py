"""Second, independent checks of the [formation] answer key (notebook 08_formation_nyquist).

Each test recomputes a key entry by a different route from the notebook's: closed forms,
a hand-written equation 3, scipy's Riccati solver, characteristic polynomials instead of
python-control's ss -> tf conversion, closed loops built with control.feedback, and the
brute-force eigenvalues of the whole six-vehicle interconnection.
"""

from __future__ import annotations

import ast
import importlib
import json
import warnings
from pathlib import Path

import control as ct
import networkx as nx
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from scipy.integrate import solve_ivp

from course_lib import formation as fm
from course_lib.answers import AnswerMismatch, expected, verify_method
from course_lib.data import load_data, values

KEY = "formation"


def _set(which: str) -> dict:
    return values(load_data("kelly_vehicle")[which])


def _eq3(x: np.ndarray, u: np.ndarray, p: dict) -> np.ndarray:
    """Equation 3 of the thesis, written out again (independent of course_lib.kelly)."""
    r, b, th, rd, bd, thd = x
    f = u[0] + u[1]
    m = p["m"]
    return np.array(
        [
            rd,
            bd,
            thd,
            r * bd**2 - p["mu"] * rd / m + f * np.cos(th - b) / m,
            (-p["mu"] * r * bd - 2 * m * rd * bd + f * np.sin(th - b)) / (m * r),
            (-p["psi"] * thd + (u[0] - u[1]) * p["r_f"]) / p["J"],
        ]
    )


def _thesis_ab(p: dict) -> tuple[np.ndarray, np.ndarray]:
    """ComputeA.m / ComputeB.m as listed in appendix B."""
    m, mu, rho, xd = p["m"], p["mu"], p["rho"], p["xidot"]
    a = np.block(
        [
            [np.zeros((3, 3)), np.eye(3)],
            [
                np.array(
                    [
                        [xd**2, mu * rho * xd / m, -mu * rho * xd / m],
                        [0, xd**2, -(xd**2)],
                        [0, 0, 0],
                    ]
                ),
                np.array(
                    [
                        [-mu / m, 2 * rho * xd, 0],
                        [-2 * xd / rho, -mu / m, 0],
                        [0, 0, -p["psi"] / p["J"]],
                    ]
                ),
            ],
        ]
    )
    a0 = np.arctan(m * xd / mu)
    s = np.sign(xd)
    b = np.vstack(
        [
            np.zeros((3, 2)),
            [-s * np.sin(a0) / m, -s * np.sin(a0) / m],
            [-s * np.cos(a0) / rho / m, -s * np.cos(a0) / rho / m],
            [p["r_f"] / p["J"], -p["r_f"] / p["J"]],
        ]
    )
    return a, b


def _orbit(p: dict) -> tuple[np.ndarray, np.ndarray, float]:
    m, mu, rho, xd = p["m"], p["mu"], p["rho"], p["xidot"]
    alpha0 = np.pi - np.arctan(mu / (m * xd))  # thrust inward and forward, xd > 0
    f = rho * abs(xd) * np.hypot(m * xd, mu)
    d = p["psi"] * xd / p["r_f"]
    return np.array([rho, 0.0, alpha0, 0.0, xd, xd]), np.array([(f + d) / 2, (f - d) / 2]), alpha0


def _fd_jacobian(p: dict) -> tuple[np.ndarray, np.ndarray]:
    x0, u0, _ = _orbit(p)
    h = 1e-6
    a = np.column_stack(
        [(_eq3(x0 + h * e, u0, p) - _eq3(x0 - h * e, u0, p)) / (2 * h) for e in np.eye(6)]
    )
    b = np.column_stack(
        [(_eq3(x0, u0 + h * e, p) - _eq3(x0, u0 - h * e, p)) / (2 * h) for e in np.eye(2)]
    )
    return a, b


def _lqr_riccati(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    q = np.diag([10.0, 10, 3, 4, 4, 2])
    s = scipy.linalg.solve_continuous_are(a, b, q, np.eye(2))
    return b.T @ s


def _plant(which: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = _set(which)
    a, b = _thesis_ab(p)
    k = _lqr_riccati(a, b)
    c = np.zeros((2, 6))
    c[0, 0] = c[1, 1] = 1
    acl = a - b @ k
    t = np.linalg.inv(c @ np.linalg.solve(-acl, b))
    return acl, b @ t, c


def test_laplacian_eigenvalues() -> None:
    lap = nx.normalized_laplacian_matrix(
        nx.cycle_graph(6)
    ).toarray()  # I - D^-1/2 A D^-1/2 = H here
    np.testing.assert_allclose(
        np.sort(np.linalg.eigvalsh(lap)), expected(KEY, "laplacian_eigenvalues"), atol=1e-12
    )
    k = np.arange(6)
    np.testing.assert_allclose(
        np.sort(1 - np.cos(2 * np.pi * k / 6)), expected(KEY, "laplacian_eigenvalues"), atol=1e-12
    )


def test_derived_linearisation_entries() -> None:
    p = _set("stabiltest")
    a, b = _fd_jacobian(p)
    assert a[4, 0] == pytest.approx(expected(KEY, "A_derived_r_to_betaddot"), rel=1e-6)
    assert -p["mu"] * p["xidot"] / (p["m"] * p["rho"]) == pytest.approx(
        expected(KEY, "A_derived_r_to_betaddot"), rel=1e-9
    )
    assert b[4, 0] == pytest.approx(expected(KEY, "B_derived_betaddot"), rel=1e-6)
    _, _, alpha0 = _orbit(p)
    assert np.degrees(alpha0) == pytest.approx(expected(KEY, "alpha0_deg"), rel=1e-9)


def test_thesis_b_entry_is_the_derived_one_with_the_sign_flipped() -> None:
    p = _set("stabiltest")
    # cos(arctan x) = 1 / sqrt(1 + x^2): the ComputeB.m entry in closed form
    closed = -p["mu"] / (p["rho"] * p["m"] * np.hypot(p["mu"], p["m"] * p["xidot"]))
    assert closed == pytest.approx(expected(KEY, "B_thesis_betaddot"), rel=1e-9)
    _, b_true = _fd_jacobian(p)  # equation 3 by central differences: the same size, other sign
    assert -b_true[4, 0] == pytest.approx(expected(KEY, "B_thesis_betaddot"), rel=1e-6)
    assert _thesis_ab(p)[1][4, 1] == pytest.approx(expected(KEY, "B_thesis_betaddot"), rel=1e-12)


def test_thesis_lqr_on_equation_3() -> None:
    p = _set("stabiltest")
    a_th, b_th = _thesis_ab(p)
    a_true, b_true = _fd_jacobian(p)
    k = _lqr_riccati(a_th, b_th)
    worst = np.max(np.linalg.eigvals(a_true - b_true @ k).real)
    assert worst == pytest.approx(expected(KEY, "thesis_lqr_on_eq3_max_real"), rel=1e-5)


def _coefficients(which: str) -> dict[str, np.ndarray]:
    """den = char. polynomial; c adj(sI - A) b = det(sI - A + b c) - det(sI - A)."""
    acl, bt, c = _plant(which)
    den = np.poly(acl)
    out = {"den": den}
    for i in range(2):
        for j in range(2):
            num = np.poly(acl - np.outer(bt[:, j], c[i])) - den
            out[f"{i + 1}{j + 1}"] = np.where(np.abs(num) < 1e-9, 0.0, num)
    return out


def test_P_coefficients_by_characteristic_polynomials() -> None:
    got = _coefficients("stabiltest")
    np.testing.assert_allclose(got["den"], expected(KEY, "P_den"), rtol=1e-7)
    for key in ("11", "12", "21", "22"):
        np.testing.assert_allclose(got[key], expected(KEY, f"P_num{key}"), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(
        _coefficients("compute")["den"], expected(KEY, "P_den_compute_set"), rtol=1e-7
    )


def test_P_reproduces_the_printed_coefficients() -> None:
    printed = values(load_data("formation_thesis")["printed_P"])
    for name, key in (
        ("den", "P_den"),
        ("num11", "P_num11"),
        ("num12", "P_num12"),
        ("num21", "P_num21"),
        ("num22", "P_num22"),
    ):
        want = np.asarray(printed[name])
        got = np.asarray(expected(KEY, key))
        mask = want != 0
        # four significant digits printed: half a unit in the fourth digit
        assert np.all(np.abs(got[mask] - want[mask]) <= 5.01e-4 * np.abs(want[mask]) + 5e-5)
        np.testing.assert_allclose(got[~mask], 0.0, atol=1e-9)
    den_other = np.asarray(expected(KEY, "P_den_compute_set"))
    assert np.max(np.abs(den_other - printed["den"]) / np.asarray(printed["den"])) > 1e-2


def test_precompensator_by_the_settled_step_responses() -> None:
    # T^-1 is the DC gain of the LQR closed loop from u to [r_e, beta_e]: read it off the
    # settled unit-step responses (numerical integration), with the gain from scipy's Riccati
    a, b = _thesis_ab(_set("stabiltest"))
    acl = a - b @ _lqr_riccati(a, b)
    dc = np.empty((2, 2))
    for j in range(2):
        sol = solve_ivp(
            lambda t, x, j=j: acl @ x + b[:, j], (0.0, 120.0), np.zeros(6), rtol=1e-11, atol=1e-13
        )
        dc[:, j] = sol.y[:2, -1]
    np.testing.assert_allclose(np.linalg.inv(dc), expected(KEY, "T_precompensator"), rtol=1e-6)


def test_J_on_the_small_semicircle() -> None:
    # K ~ Kp / (Ti s), P(0) = I: det[I + lambda P K] ~ (lambda Kp / Ti)^2 / s^2
    assert expected(KEY, "J_small_semicircle_PI1_lam05") == pytest.approx(
        (0.5 * 1.0 / 1.0) ** 2, rel=1e-3
    )


def _controller(kp: float, ti: float | None, td: float) -> ct.StateSpace:
    """K(s) I_2 as a state-space system (derivative filtered with tau = 1e-4 s)."""
    k_tf = ct.tf([kp], [1.0])
    if ti is not None:
        k_tf = k_tf + ct.tf([kp / ti], [1.0, 0.0])
    if td > 0:
        k_tf = k_tf + ct.tf([kp * td, 0.0], [1e-4, 1.0])
    k1 = ct.ss(k_tf)
    z = np.zeros_like
    return ct.ss(
        np.block([[k1.A, z(k1.A)], [z(k1.A), k1.A]]),
        np.block([[k1.B, z(k1.B)], [z(k1.B), k1.B]]),
        np.block([[k1.C, z(k1.C)], [z(k1.C), k1.C]]),
        np.block([[k1.D, z(k1.D)], [z(k1.D), k1.D]]),
    )


CONTROLLERS = {
    "P": (1.0, None, 0.0),
    "PI1": (1.0, 1.0, 0.0),
    "PI2": (1.0, 2.0, 0.0),
    "PID": (1.0, 2.0, 1.0),
}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_verdicts_by_feedback_and_by_the_whole_formation(name: str) -> None:
    acl, bt, c = _plant("stabiltest")
    plant = ct.ss(acl, bt, c, np.zeros((2, 2)))
    loop = ct.series(_controller(*CONTROLLERS[name]), plant)
    counts = []
    for lam in (0.5, 1.5, 2.0):
        poles = ct.feedback(lam * loop, np.eye(2)).poles()
        counts.append(int(np.sum(poles.real > 1e-9)))
    # Z = N + P with P = 0 (stable P, integrators on the axis): closed-loop counts = Nyquist counts
    assert counts == list(expected(KEY, f"count_{name}"))
    assert counts == list(expected(KEY, f"rhp_poles_{name}"))
    # the whole six-vehicle formation: block diagonal loops coupled through H kron I2
    lap = np.eye(6) - 0.5 * (np.roll(np.eye(6), 1, axis=1) + np.roll(np.eye(6), -1, axis=1))
    n = loop.nstates
    core = np.eye(12) + np.kron(lap, loop.D)  # u = -(H kron I) y, y = C x + D u
    big_a = np.kron(np.eye(6), loop.A) - np.kron(np.eye(6), loop.B) @ np.linalg.solve(
        core, np.kron(lap, loop.C)
    )
    eig = np.linalg.eigvals(big_a)
    rhp_whole = int(np.sum(eig.real > 1e-7))
    mult = {0.5: 2, 1.5: 2, 2.0: 1}
    assert rhp_whole == sum(mult[lam] * z for lam, z in zip((0.5, 1.5, 2.0), counts, strict=True))
    assert (rhp_whole == 0) == expected(KEY, f"stable_{name}")
    assert eig.size == 6 * n


def test_thesis_four_poles_are_two_columns_of_two() -> None:
    acl, bt, c = _plant("stabiltest")
    plant = ct.ss(acl, bt, c, np.zeros((2, 2)))
    loop = ct.series(_controller(1.0, 1.0, 0.0), plant)
    closed = ct.feedback(2.0 * loop, np.eye(2))
    minimal = int(np.sum(closed.poles().real > 1e-9))
    per_column = 0
    for j in range(2):
        g = ct.tf(closed[0, j])
        per_column += int(np.sum(np.roots(g.den[0][0]).real > 1e-9))
    assert per_column == 2 * minimal == expected(KEY, "rhp_PI1_lambda2_columnwise")
    assert fm.PID(1.0, 1.0).Ti == 1.0


# ---------------------------------------------------------------------------------------
# simulations and the items beyond the thesis
# ---------------------------------------------------------------------------------------


def _hexagon_case() -> tuple:
    from course_lib import kelly

    p, _, _ = kelly.load_params("stabiltest")
    lap = fm.laplacian(fm.ring_adjacency(6), normalise=True)
    case1 = values(load_data("formation_thesis")["case1"])
    x0 = np.zeros((6, 6))
    x0[:, 0], x0[:, 1], x0[:, 2] = case1["r0"], case1["beta0"], case1["beta0"]
    zr = fm.formation_offsets(lap, fm.hexagon_target(6, 2.0))
    return p, lap, x0, zr


def test_P_stationary_error_is_minus_inverse_of_I_plus_L() -> None:
    _, lap, _, zr = _hexagon_case()
    np.testing.assert_allclose(
        expected(KEY, "case1_P_stationary_error"), -np.linalg.solve(np.eye(6) + lap, zr), atol=1e-5
    )


@pytest.mark.parametrize(
    "name, controller, index, tol",
    [
        ("case1_PID_error_20s", (1.0, 2.0, 1.0), 200, dict(rtol=2e-3)),
        ("case1_PID_final_error", (1.0, 2.0, 1.0), -1, dict(atol=1e-5)),
        ("case1_PI2_final_error", (1.0, 2.0, 0.0), -1, dict(atol=1e-4)),
    ],
)
def test_case1_errors_by_a_finer_simulation(
    name: str, controller: tuple, index: int, tol: dict
) -> None:
    p, lap, x0, zr = _hexagon_case()
    sim = fm.simulate_formation(p, lap, zr, x0, fm.PID(*controller), dt=0.01)  # notebook: 0.05 s
    np.testing.assert_allclose(sim.formation_error()[index], expected(KEY, name), **tol)


def test_case2_and_separations_by_a_finer_simulation() -> None:
    p, lap, x0, zr = _hexagon_case()
    sim1 = fm.simulate_formation(p, lap, zr, x0, fm.PID(1.0, 2.0, 1.0), dt=0.01, output_every=0.01)
    case2 = values(load_data("formation_thesis")["case2"])
    x2 = np.zeros((6, 6))
    x2[:, 0], x2[:, 1], x2[:, 2] = case2["r0"], case2["beta0"], case2["beta0"]
    z2 = fm.formation_offsets(lap, fm.clock_hand_target(6, 2.0 - 2.5 * 1.4 / 3, 1.4 / 3))
    with pytest.warns(RuntimeWarning, match="rho_grid"):  # vehicle 1's rho_s dips below 0.2 m
        sim2 = fm.simulate_formation(
            p, lap, z2, x2, fm.PID(1.0, 2.0, 1.0), dt=0.01, output_every=0.01
        )
    assert sim2.schedule_held and sim2.rho_scheduled[0] < 0.2 < sim2.rho_scheduled[1]
    np.testing.assert_allclose(
        sim2.formation_error()[-1], expected(KEY, "case2_PID_final_error"), atol=1e-4
    )
    # a finer sampling can only find a smaller minimum, and not by much
    for sim, key in ((sim1, "case1_min_separation"), (sim2, "case2_min_separation")):
        fine = sim.min_separation.min()
        assert fine <= expected(KEY, key) + 1e-6
        assert fine == pytest.approx(expected(KEY, key), rel=5e-2)


def _pi1_formation_sigma() -> float:
    """Largest real part of the whole six-vehicle PI (Ti = 1) formation, linear (brute force)."""
    _, lap, _, _ = _hexagon_case()
    acl, bt, c = _plant("stabiltest")
    loop = ct.series(_controller(1.0, 1.0, 0.0), ct.ss(acl, bt, c, np.zeros((2, 2))))
    big_a = np.kron(np.eye(6), loop.A) - np.kron(lap, loop.B @ loop.C)
    return float(np.max(np.linalg.eigvals(big_a).real))


def test_PI1_divergence_is_an_unstable_formation() -> None:
    # the linear formation has a growing mode (the notebook: per-lambda loops and Nyquist)
    sigma = _pi1_formation_sigma()
    assert (sigma > 1e-6) == expected(KEY, "case1_PI1_diverges")
    assert sigma == pytest.approx(0.0504277, rel=1e-5)


def test_PI1_growth_rate_by_a_finer_simulation() -> None:
    # the key's criterion recomputed: a simulation at dt = 0.01 s (notebook: 0.05 s) sampled
    # every 0.01 s, its ln-error slope over 20-60 s, against sigma of the brute-force formation
    p, lap, x0, zr = _hexagon_case()
    with pytest.warns(RuntimeWarning, match="rho_grid"):  # the schedule holds below its table
        sim = fm.simulate_formation(p, lap, zr, x0, fm.PID(1.0, 1.0), dt=0.01, output_every=0.01)
    assert sim.schedule_held and sim.rho_scheduled[0] < 0.2
    err = np.max(np.abs(sim.z - zr[None]), axis=(1, 2))
    sel = (sim.t > 20 - 1e-9) & (sim.t < 60 + 1e-9)
    rate = np.polyfit(sim.t[sel], np.log(err[sel]), 1)[0]
    assert rate == pytest.approx(expected(KEY, "case1_PI1_growth_rate"), rel=1e-3)
    sigma = _pi1_formation_sigma()
    assert (rate > 0 and rate >= sigma / 2) == expected(KEY, "case1_PI1_diverges")
    # and it keeps growing over the next minute
    with pytest.warns(RuntimeWarning, match="rho_grid"):
        late = fm.simulate_formation(p, lap, zr, x0, fm.PID(1.0, 1.0), t_final=120.0)
    assert late.schedule_held
    assert late.formation_error()[-1].max() > 3 * late.formation_error()[600].max()


@pytest.mark.parametrize(
    "name, ti, td", [("count_PI2_derived", 2.0, 0.0), ("count_PID_derived", 2.0, 1.0)]
)
def test_derived_model_verdicts_by_feedback(name: str, ti: float, td: float) -> None:
    p = _set("stabiltest")
    a, b = _fd_jacobian(p)
    k = _lqr_riccati(a, b)
    c = np.zeros((2, 6))
    c[0, 0] = c[1, 1] = 1
    t = np.linalg.inv(c @ np.linalg.solve(-(a - b @ k), b))
    loop = ct.series(_controller(1.0, ti, td), ct.ss(a - b @ k, b @ t, c, np.zeros((2, 2))))
    counts = [
        int(np.sum(ct.feedback(lam * loop, np.eye(2)).poles().real > 1e-9))
        for lam in (0.5, 1.5, 2.0)
    ]
    assert counts == list(expected(KEY, name))


def test_nonlinear_boundary_by_a_finer_simulation() -> None:
    from course_lib import kelly

    p, lap, x0, zr = _hexagon_case()
    alpha0, _ = kelly.equilibrium(p, 2.0, 0.2)
    flags = expected(KEY, "nonlinear_converges")
    for scale, want in zip((0.3, 0.4), flags[2:4], strict=True):
        xs = x0.copy()
        xs[:, 0] = 2.0 + scale * (xs[:, 0] - 2.0)
        xs[:, 2] += alpha0
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                sim = fm.simulate_formation(
                    p,
                    lap,
                    scale * zr,
                    xs,
                    fm.PID(1.0, 2.0, 1.0),
                    plant="nonlinear",
                    model="derived",
                    dt=0.02,
                )
                ok = sim.formation_error()[-1].max() / np.abs(scale * zr).max() < 1e-3
            except RuntimeError:
                ok = False
        assert ok == want
        # the only warning: the schedule held below its table, which happens when it is lost
        assert all("rho_grid" in str(w.message) for w in caught)
        assert bool(caught) == (not ok)


def _whole_ring_stable(kp: float, ti: float | None, td: float, n: int = 6) -> bool:
    acl, bt, c = _plant("stabiltest")
    loop = ct.series(_controller(kp, ti, td), ct.ss(acl, bt, c, np.zeros((2, 2))))
    lap = np.eye(n) - 0.5 * (np.roll(np.eye(n), 1, axis=1) + np.roll(np.eye(n), -1, axis=1))
    core = np.eye(2 * n) + np.kron(lap, loop.D)
    big_a = np.kron(np.eye(n), loop.A) - np.kron(np.eye(n), loop.B) @ np.linalg.solve(
        core, np.kron(lap, loop.C)
    )
    eig = np.linalg.eigvals(big_a)
    # the common mode (lambda = 0) keeps the integrator poles at 0: ignore those
    eig = eig[np.abs(eig) > 1e-7]
    return bool(np.all(eig.real < 0))


def test_largest_stable_gains_by_brute_force_on_the_ring() -> None:
    kp_star = expected(KEY, "Kp_max_ring6_PID")
    assert kp_star == pytest.approx(expected(KEY, "g_star_PID") / 2.0, rel=1e-9)
    assert _whole_ring_stable(0.99 * kp_star, 2.0, 1.0)
    assert not _whole_ring_stable(1.01 * kp_star, 2.0, 1.0)
    # PI (Ti = 1): g* / lambda_max for the ring of three (lambda_max = 1.5)
    g1 = expected(KEY, "g_star_PI1")
    assert _whole_ring_stable(0.99 * g1 / 1.5, 1.0, 0.0, n=3)
    assert not _whole_ring_stable(1.01 * g1 / 1.5, 1.0, 0.0, n=3)


def test_delay_margin_by_pade_approximation() -> None:
    acl, bt, c = _plant("stabiltest")
    loop = ct.series(_controller(1.0, 2.0, 1.0), ct.ss(acl, bt, c, np.zeros((2, 2))))
    margins = expected(KEY, "delay_margin_PID")
    verdict = []
    for lam, h in zip((0.5, 1.5, 2.0), margins, strict=True):
        for factor, want_stable in ((0.98, True), (1.02, False)):
            num, den = ct.pade(factor * h, 12)
            d1 = ct.ss(ct.tf(num, den))
            z = np.zeros_like
            delay = ct.ss(
                np.block([[d1.A, z(d1.A)], [z(d1.A), d1.A]]),
                np.block([[d1.B, z(d1.B)], [z(d1.B), d1.B]]),
                np.block([[d1.C, z(d1.C)], [z(d1.C), d1.C]]),
                np.block([[d1.D, z(d1.D)], [z(d1.D), d1.D]]),
            )
            poles = ct.feedback(lam * ct.series(delay, loop), np.eye(2)).poles()
            stable = bool(np.all(poles.real < 0))
            assert stable == want_stable, (lam, factor)
            if lam == 2.0:
                verdict.append(stable)
    # the simulations at 0.9 and 1.1 x the smallest margin: decays, then grows
    assert expected(KEY, "delay_bracket_decays_grows") == [verdict[0], not verdict[1]]


def test_delay_margin_by_its_crossover_equations() -> None:
    # solve |g(w)| = 1 for each eigenvalue branch g of lambda G(jw) with brentq, then
    # h = ((arg g - pi) mod 2 pi) / w: the key holds the exact crossovers (rtol 1e-7)
    acl, bt, c = _plant("stabiltest")

    def branches(lam: float, w: float) -> np.ndarray:
        s = 1j * w  # P(s) k(s), the pure PID k = Kp (1 + 1/(Ti s) + Td s) with 1, 2, 1
        p_s = c @ np.linalg.solve(s * np.eye(6) - acl, bt)
        g = np.linalg.eigvals(lam * p_s * (1.0 + 1.0 / (2.0 * s) + s))
        return g[np.argsort(np.abs(g))]

    w_grid = np.geomspace(1e-3, 1e3, 6001)
    for lam, want in zip((0.5, 1.5, 2.0), expected(KEY, "delay_margin_PID"), strict=True):
        best = np.inf
        for k in range(2):
            mag = np.array([abs(branches(lam, w)[k]) - 1.0 for w in w_grid])
            for i in np.flatnonzero(mag[:-1] * mag[1:] < 0):
                wc = scipy.optimize.brentq(
                    lambda w, k=k, lam=lam: abs(branches(lam, w)[k]) - 1.0,
                    w_grid[i],
                    w_grid[i + 1],
                    xtol=1e-14,
                    rtol=1e-14,
                )
                h = np.mod(np.angle(branches(lam, wc)[k]) - np.pi, 2 * np.pi) / wc
                best = min(best, h)
        assert best == pytest.approx(want, rel=1e-7), lam


def test_gain_margin_per_eigenvalue_by_feedback() -> None:
    acl, bt, c = _plant("stabiltest")
    loop = ct.series(_controller(1.0, 2.0, 1.0), ct.ss(acl, bt, c, np.zeros((2, 2))))
    for lam, gm in zip((0.5, 1.5, 2.0), expected(KEY, "gain_margin_PID"), strict=True):
        below = ct.feedback(0.99 * gm * lam * loop, np.eye(2)).poles()
        above = ct.feedback(1.01 * gm * lam * loop, np.eye(2)).poles()
        assert np.all(below.real < 0) and np.any(above.real > 0)


def test_ramped_nonlinear_case1_by_a_finer_simulation() -> None:
    from course_lib import kelly

    p, lap, x0, zr = _hexagon_case()
    alpha0, _ = kelly.equilibrium(p, 2.0, 0.2)
    xs = x0.copy()
    xs[:, 2] += alpha0
    sim = fm.simulate_formation(
        p,
        lap,
        zr,
        xs,
        fm.PID(1.0, 2.0, 1.0),
        plant="nonlinear",
        model="derived",
        dt=0.02,
        t_final=80.0,
        ramp_time=20.0,
    )
    assert (sim.formation_error()[-1].max() < 1e-5) == expected(
        KEY, "nonlinear_case1_ramped_converges"
    )


# ---------------------------------------------------------------- method tests (issue 20)
# The notebook's verify_method calls, read from its source (one copy of the hidden cases):
# the reference passes its own cases, and a plausible wrong function fails them.

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "08_formation_nyquist.ipynb"


def _method_tests() -> dict[str, dict]:
    out = {}
    for cell in json.loads(NOTEBOOK.read_text(encoding="utf-8"))["cells"]:
        if cell["cell_type"] != "code" or "verify_method(" not in "".join(cell["source"]):
            continue
        for node in ast.walk(ast.parse("".join(cell["source"]))):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "verify_method":
                kw = {k.arg: ast.literal_eval(k.value) for k in node.keywords}
                out[ast.literal_eval(node.args[1])] = kw
    return out


METHOD_TESTS = _method_tests()


def _reference(name: str):
    module, _, attr = METHOD_TESTS[name]["reference"].partition(":")
    return getattr(importlib.import_module(module), attr)


def _check(name: str, function) -> None:
    spec = METHOD_TESTS[name]
    verify_method(
        KEY,
        name,
        function,
        cases=spec["cases"],
        reference=spec["reference"],
        **{k: spec[k] for k in ("rtol", "atol") if k in spec},
    )


def _wrong_laplacian_column_sums(graph, normalise):
    """Divides by the column sums (who senses j) instead of the row sums."""
    adj = np.asarray(graph, dtype=float)
    deg = adj.sum(axis=0)
    if not normalise:
        return np.diag(deg) - adj
    return np.diag((deg > 0).astype(float)) - adj / np.where(deg > 0, deg, 1.0)[None, :]


def _wrong_laplacian_leader(graph, normalise):
    """Forgets the leader: I - D^-1 A with a one on the leader's diagonal."""
    adj = np.asarray(graph, dtype=float)
    deg = adj.sum(axis=1)
    if not normalise:
        return np.diag(deg) - adj
    return np.eye(adj.shape[0]) - adj / np.where(deg > 0, deg, 1.0)[:, None]


def _wrong_gain_positive_feedback(loop):
    """Scans A + g B C (positive feedback) instead of A - g B C."""
    a, b, c, _ = (np.atleast_2d(np.asarray(m, dtype=float)) for m in loop)
    for g in np.geomspace(1e-4, 100.0, 400):
        if np.max(np.linalg.eigvals(a + g * b @ c).real) >= 0:
            return float(g)
    return float("inf")


def _wrong_delay_largest_crossing(loop, lam):
    """The largest delay over the unit-gain crossings instead of the smallest."""
    w = np.logspace(-3, 3, 20000)
    resp = ct.ss(*loop)(1j * w, squeeze=False)
    g = np.linalg.eigvals(lam * np.moveaxis(resp, -1, 0))
    hs = []
    for branch in np.sort_complex(g).T:
        mag = np.abs(branch) - 1.0
        for i in np.flatnonzero(mag[:-1] * mag[1:] < 0):
            hs.append(float(np.mod(np.angle(branch[i]) - np.pi, 2 * np.pi) / w[i]))
    return max(hs)


def test_method_tests_are_the_three_functions() -> None:
    assert set(METHOD_TESTS) == {"laplacian_of", "largest_stable_gain", "delay_margin_of"}
    assert all(len(spec["cases"]) >= 3 for spec in METHOD_TESTS.values())


@pytest.mark.parametrize("name", sorted(METHOD_TESTS))
def test_method_reference_passes_its_own_cases(name: str) -> None:
    _check(name, _reference(name))


@pytest.mark.parametrize(
    ("name", "wrong"),
    [
        ("laplacian_of", _wrong_laplacian_column_sums),
        ("laplacian_of", _wrong_laplacian_leader),
        ("largest_stable_gain", _wrong_gain_positive_feedback),
        ("largest_stable_gain", lambda loop: 1.01 * fm.max_stable_gain(loop)),
        ("delay_margin_of", _wrong_delay_largest_crossing),
        ("delay_margin_of", lambda loop, lam: 0.99 * fm.delay_margin(loop, lam)),
    ],
)
def test_method_wrong_function_fails(name: str, wrong) -> None:
    with pytest.raises(AnswerMismatch):
        _check(name, wrong)


def test_method_cases_by_independent_computations() -> None:
    """The cases' references a second way: the Routh limit of the lag, networkx's
    Laplacian, and the delay margin of the SISO lag from its phase margin."""
    lag = METHOD_TESTS["largest_stable_gain"]["cases"][0][0]
    assert fm.max_stable_gain(lag) == pytest.approx(8.0, rel=1e-9)  # (s + 1)^3 + g: g < 8
    wc = np.sqrt(4.0 ** (2 / 3) - 1)  # |4 / (1 + jw)^3| = 1
    h = (np.pi - 3 * np.arctan(wc)) / wc  # phase margin / crossover
    lag_case = METHOD_TESTS["delay_margin_of"]["cases"][0]
    assert lag_case[1] == 4.0
    assert fm.delay_margin(*lag_case) == pytest.approx(h, rel=1e-9)
    star = METHOD_TESTS["laplacian_of"]["cases"][3]  # the star of five, plain
    assert star["graph"][0] == [0, 1, 1, 1, 1] and not star["normalise"]
    want = nx.laplacian_matrix(nx.from_numpy_array(np.array(star["graph"], float))).toarray()
    np.testing.assert_allclose(_reference("laplacian_of")(star["graph"], normalise=False), want)
