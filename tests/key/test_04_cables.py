"""Second, independent checks of the answer key for 04_cables ([P20], [P21]).

The notebook gets its answers from the closed forms and root finders of
``course_lib.cables``. Here nothing of that module is used: every key entry is recomputed
from the data file by *shooting* — integrating the governing ordinary differential equations
along the cable with ``scipy.integrate.solve_ivp`` and finding the roots of the boundary
residual — or, for the critical angle, by integrating the static towed-cable equations until
the cable settles on its angle at the ship.
"""

from __future__ import annotations

import math

import method_tests  # tests/ is on sys.path (pytest's rootdir insertion)
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from course_lib.answers import expected
from course_lib.data import load_data, values

RTOL = 1e-3  # the notebook's verify tolerance; shooting is far more accurate than that

DATA = load_data("cable")
CAB, P20, P21, ASSUMED = (values(DATA[k]) for k in ("cable", "P20", "P21", "assumed"))
D = CAB["diameter"]
RHO_W, G = ASSUMED["rho_water"], ASSUMED["g"]
AREA = math.pi * D**2 / 4
EA = CAB["modulus"] * AREA
M_LEN = CAB["density"] * AREA  # kg/m
M_TOT = M_LEN + ASSUMED["added_mass_coefficient"] * RHO_W * AREA  # lateral, with added mass
L = P20["length"]


def wet_weight() -> float:
    """In-water weight per metre by Archimedes: weight of a metre less the water it displaces."""
    volume = quad(lambda r: 2 * math.pi * r, 0.0, D / 2)[0]  # cross-section by integration
    return CAB["density"] * volume * G - RHO_W * volume * G


W = wet_weight()


# --- axial: shoot u'' = -k^2 u from the vehicle up ------------------------------------------


def axial_shot(omega: float, length: float, end_mass: float, s_eval=None):
    """Integrate the axial mode equation from the vehicle (u = 1) to the top.

    State (u, EA u'); at the vehicle M (-omega^2 u) = EA u'.
    """
    k2 = omega**2 * M_LEN / EA

    def rhs(s, y):
        return [y[1] / EA, -k2 * EA * y[0]]

    y0 = [1.0, -end_mass * omega**2]
    return solve_ivp(
        rhs, (0.0, length), y0, rtol=1e-11, atol=1e-12, t_eval=s_eval, dense_output=True
    )


def first_axial_frequency(length: float, end_mass: float) -> float:
    def residual(omega: float) -> float:
        return axial_shot(omega, length, end_mass).y[0, -1]  # u(L) must vanish

    grid = np.linspace(0.05, 4.0, 80)
    r = [residual(o) for o in grid]
    i = next(j for j in range(len(grid) - 1) if r[j] * r[j + 1] < 0)
    return brentq(residual, grid[i], grid[i + 1], xtol=1e-13)


def test_P20_w():
    assert W == pytest.approx(expected("P20", "w"), rel=RTOL)


def test_P20_first_axial_frequency_and_period():
    omega1 = first_axial_frequency(L, P20["vehicle_mass"])
    assert omega1 == pytest.approx(expected("P20", "omega1"), rel=RTOL)
    assert 2 * math.pi / omega1 == pytest.approx(expected("P20", "period1"), rel=RTOL)


def dynamic_tension_top(length, period, amplitude, end_mass) -> float:
    """Forced response by shooting: scale the free solution so that u(L) = P."""
    sol = axial_shot(2 * math.pi / period, length, end_mass)
    u_top, tension_top = sol.y[0, -1], sol.y[1, -1]
    return abs(tension_top * amplitude / u_top)


def static_tension_top(length) -> float:
    """Integrate the in-water weight of the cable below the top (vehicle weight neglected)."""
    return quad(lambda s: W, 0.0, length)[0] + ASSUMED["vehicle_wet_weight"]


def test_P20_dynamic_tension_at_top():
    T = dynamic_tension_top(L, P20["heave_period"], P20["heave_amplitude"], P20["vehicle_mass"])
    assert T == pytest.approx(expected("P20", "T_dyn_top"), rel=RTOL)


def test_P20_static_tension_and_unloading():
    Ts = static_tension_top(L)
    assert Ts == pytest.approx(expected("P20", "T_static_top"), rel=RTOL)
    Td = dynamic_tension_top(L, P20["heave_period"], P20["heave_amplitude"], P20["vehicle_mass"])
    assert bool(Td > Ts) is expected("P20", "unloads")


def test_P20_tension_phase_and_slack_part_of_the_cycle():
    """Shooting gives the top tension per metre of top heave: its sign is the phase; the
    slack part of the cycle is found from the crossing time of the total tension (brentq)."""
    period = P20["heave_period"]
    sol = axial_shot(2 * math.pi / period, L, P20["vehicle_mass"])
    per_metre = sol.y[1, -1] / sol.y[0, -1]  # tension change per metre of heave, in phase
    phase = math.degrees(np.angle(complex(per_metre)))
    assert phase == pytest.approx(expected("P20", "tension_phase_deg"), rel=1e-12)
    T_s = static_tension_top(L)
    amp = per_metre * P20["heave_amplitude"]

    def total(t):
        return T_s + amp * math.cos(2 * math.pi * t / period)

    assert total(0.0) < 0 < total(period / 2)  # slack on the crest, taut in the trough
    t_cross = brentq(total, 0.0, period / 2, xtol=1e-14)
    assert 2 * t_cross / period == pytest.approx(expected("P20", "slack_fraction_top"), rel=1e-9)


def test_P20_amplification_over_the_rigid_cable():
    """The shot top tension against the force that moves the whole cable rigidly with the
    ship (the integral of m omega^2 P along it), and that force against the static tension."""
    omega = 2 * math.pi / P20["heave_period"]
    P = P20["heave_amplitude"]
    rigid = quad(lambda s: M_LEN * omega**2 * P, 0.0, L)[0]
    T = dynamic_tension_top(L, P20["heave_period"], P, P20["vehicle_mass"])
    assert T / rigid == pytest.approx(expected("P20", "tension_amplification"), rel=1e-8)
    assert rigid / static_tension_top(L) == pytest.approx(
        expected("P20", "inertial_over_static_top"), rel=1e-9
    )
    # the rigid-cable force alone cannot unload the cable; the amplification does
    assert rigid < static_tension_top(L) < T


def test_P21_axial_frequency_with_vehicle():
    omega1 = first_axial_frequency(L, P21["vehicle_mass"])
    assert omega1 == pytest.approx(expected("P21", "omega1_axial"), rel=RTOL)


def test_P21_threshold_depth():
    # At the wave frequency, the first zero of the shot solution is the length whose fixed top
    # makes that frequency the first natural one.
    omega = 2 * math.pi / P21["wave_period"]
    sol = axial_shot(omega, 2 * L, P21["vehicle_mass"])
    s = np.linspace(0.0, 2 * L, 20001)
    u = sol.sol(s)[0]
    i = int(np.flatnonzero(np.sign(u[:-1]) != np.sign(u[1:]))[0])
    L_thr = brentq(lambda x: sol.sol(x)[0], s[i], s[i + 1], xtol=1e-9)
    assert L_thr == pytest.approx(expected("P21", "L_threshold"), rel=RTOL)


# --- critical angle: integrate the static towed cable ------------------------------------------


def top_angle_from_vertical(U: float, start_deg: float = 45.0) -> float:
    Cn = P21["normal_drag_coefficient"]

    def rhs(s, y):
        T, phi = y
        drag = 0.5 * RHO_W * Cn * D * U**2 * math.sin(phi) ** 2
        return [W * math.sin(phi), (W * math.cos(phi) - drag) / T]

    sol = solve_ivp(rhs, (0.0, L), [200.0, math.radians(start_deg)], rtol=1e-10, atol=1e-10)
    return 90.0 - math.degrees(sol.y[1, -1])


def test_P21_maximum_towing_speed():
    limit = P21["angle_limit_from_vertical"]
    U = brentq(lambda u: top_angle_from_vertical(u) - limit, 0.2, 3.0, xtol=1e-8)
    assert U == pytest.approx(expected("P21", "U_max"), rel=RTOL)
    # and faster towing would exceed the limit
    assert top_angle_from_vertical(1.1 * U) > limit


# --- lateral: shoot (w s q')' + (m + m_a) omega^2 q = 0 from the vehicle -------------------------


def lateral_shot(omega: float, length: float, rtol: float = 1e-10, **kw):
    gamma = M_TOT * omega**2 / W
    s0 = 1e-4 / gamma  # start just above the singular point with the regular series
    q0 = 1 - gamma * s0 + (gamma * s0) ** 2 / 4
    dq0 = -gamma + gamma**2 * s0 / 2

    def rhs(s, y):  # y = (q, w s q')
        return [y[1] / (W * s), -M_TOT * omega**2 * y[0]]

    return solve_ivp(rhs, (s0, length), [q0, W * s0 * dq0], rtol=rtol, atol=1e-12, **kw)


def lateral_frequencies(n: int) -> np.ndarray:
    def residual(omega: float) -> float:
        return lateral_shot(omega, L).y[0, -1]

    grid = np.linspace(0.01, 0.25, 60)
    r = np.array([residual(o) for o in grid])
    idx = np.flatnonzero(np.sign(r[:-1]) != np.sign(r[1:]))[:n]
    return np.array([brentq(residual, grid[i], grid[i + 1], xtol=1e-13) for i in idx])


@pytest.fixture(scope="module")
def omega_lateral() -> np.ndarray:
    return lateral_frequencies(3)


def test_P21_lateral_frequencies(omega_lateral):
    np.testing.assert_allclose(omega_lateral, expected("P21", "omega_lateral"), rtol=RTOL)


def test_P21_strumming_speeds(omega_lateral):
    U = omega_lateral / (2 * math.pi) * D / P21["strouhal"]
    np.testing.assert_allclose(U, expected("P21", "U_strum"), rtol=RTOL)


def test_P21_number_of_modes_below_the_maximum_speed():
    # Sturm oscillation: the number of natural frequencies below omega equals the number of
    # zeros in (0, L) of the solution regular at the vehicle, shot at omega.
    limit = P21["angle_limit_from_vertical"]
    U = brentq(lambda u: top_angle_from_vertical(u) - limit, 0.2, 3.0, xtol=1e-8)
    omega_shed = 2 * math.pi * P21["strouhal"] * U / D

    def crossing(s, y):
        return y[0]

    sol = lateral_shot(omega_shed, L, rtol=1e-8, events=crossing)
    zeros = len(sol.t_events[0])
    assert sol.y[0, -1] != 0.0
    assert zeros == expected("P21", "n_modes_below_U_max")


# --- method tests (issue 20): the notebook's hidden cases fail typical mistakes -------------


def _axial_by_shooting(mass_ratio, n_modes):
    """beta_n from the frequency equation by a sign scan and Brent, no brackets given."""

    def f(b):
        return mass_ratio * b * math.sin(b) - math.cos(b)

    grid = np.linspace(1e-9, (n_modes + 1) * math.pi, 20000 * (n_modes + 1))
    vals = np.array([f(b) for b in grid])
    edges = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0][:n_modes]
    return np.array([brentq(f, grid[i], grid[i + 1], xtol=1e-15) for i in edges])


def _lateral_by_series(s, length, mode):
    """J0(j_0n sqrt(s/L)) from the power series of J0 (no scipy.special.jv)."""
    from scipy.special import jn_zeros

    z = jn_zeros(0, mode)[-1] * np.sqrt(np.asarray(s, float) / length)
    terms = [(-1) ** k * (z / 2) ** (2 * k) / math.factorial(k) ** 2 for k in range(60)]
    return np.sum(terms, axis=0)


RIGHT = {"axial_eigenvalues": _axial_by_shooting, "lateral_mode_shape": _lateral_by_series}
WRONG = {
    "axial_eigenvalues": {
        "the massless roots for every vehicle": lambda mu, n: (
            (2 * np.arange(1, n + 1) - 1) * np.pi / 2
        ),
        "beta tan(beta) = mu instead of 1/mu": lambda mu, n: _axial_by_shooting(
            1.0 / mu if mu else 0.0, n
        ),
    },
    "lateral_mode_shape": {
        "s/L without the square root": lambda s, L, n: _lateral_by_series(
            np.asarray(s, float) ** 2 / L, L, n
        ),
        "the zero of the next mode": lambda s, L, n: _lateral_by_series(s, L, n + 1),
    },
}


(
    test_every_method_test_is_covered_here,
    test_an_independent_right_function_passes_the_hidden_cases,
    test_a_typical_mistake_fails_the_hidden_cases,
) = method_tests.key_tests("04_cables.ipynb", RIGHT, WRONG)
