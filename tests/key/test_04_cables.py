"""Second, independent checks of the answer key for 04_cables ([P20], [P21]).

The notebook gets its answers from the closed forms and root finders of
``course_lib.cables``. Here nothing of that module is used: every key entry is recomputed
from the data file by *shooting* — integrating the governing ordinary differential equations
along the cable with ``scipy.integrate.solve_ivp`` and finding the roots of the boundary
residual — or, for the critical angle, by integrating the static towed-cable equations until
the cable settles on its angle at the ship.

Each check is a function of the given data and a key, run on the printed data against
``data/answers.toml`` (variant 0) and on random valid variants (issue 25) against the key
functions of ``tools/variants/cables.py``.
"""

from __future__ import annotations

import functools
import math

import method_tests  # tests/ is on sys.path (pytest's rootdir insertion)
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from course_lib.answers import expected, load_key
from course_lib.data import load_data, values
from tools.variants import data_of, sample, student_variant
from tools.variants.cables import failed_claims
from tools.variants.cables import key as cables_key

RTOL = 1e-3  # the notebook's verify tolerance; shooting is far more accurate than that
N_VARIANTS = 2  # random valid variants in make test (20 more in the slow test below)


class Cable:
    """The given data of notebook 04 (any variant), as the shooting computations read them."""

    def __init__(self, tables: dict) -> None:
        cab, assumed = values(tables["cable"]), values(tables["assumed"])
        area = math.pi * cab["diameter"] ** 2 / 4
        self.P20, self.P21, self.ASSUMED = values(tables["P20"]), values(tables["P21"]), assumed
        self.D, self.RHO_W, self.G = cab["diameter"], assumed["rho_water"], assumed["g"]
        self.EA = cab["modulus"] * area
        self.M_LEN = cab["density"] * area  # kg/m
        # lateral, with added mass
        self.M_TOT = self.M_LEN + assumed["added_mass_coefficient"] * self.RHO_W * area
        self.L = self.P20["length"]  # the notebook's L, also P21's depth
        self.W = wet_weight(cab["diameter"], cab["density"], self.RHO_W, self.G)


def wet_weight(d: float, density: float, rho_w: float, g: float) -> float:
    """In-water weight per metre by Archimedes: weight of a metre less the water it displaces."""
    volume = quad(lambda r: 2 * math.pi * r, 0.0, d / 2)[0]  # cross-section by integration
    return density * volume * g - rho_w * volume * g


def _file_key(problem: str) -> dict:
    return {name: expected(problem, name) for name in load_key()[problem]}


SECRET = b"tests/key/test_04_cables.py"  # the variants drawn here, reproducibly


def _variant(i: int):
    variant = student_variant(SECRET, "04_cables", f"student-{i:02d}")
    return Cable(data_of(variant)), variant.key


def _cases(n: int, first: int = 0) -> list:
    return [pytest.param(i, id=f"variant-{i:02d}") for i in range(first, first + n)]


@functools.cache
def case(i: int | None) -> tuple[Cable, dict]:
    """(the data, the key) of variant ``i``; ``None``: the printed data and answers.toml."""
    if i is None:
        return Cable(load_data("cable")), {p: _file_key(p) for p in ("P20", "P21")}
    return _variant(i)


CASES = [pytest.param(None, id="variant-0")] + _cases(N_VARIANTS, first=1)


# --- axial: shoot u'' = -k^2 u from the vehicle up ------------------------------------------


def axial_shot(c: Cable, omega: float, length: float, end_mass: float, s_eval=None):
    """Integrate the axial mode equation from the vehicle (u = 1) to the top.

    State (u, EA u'); at the vehicle M (-omega^2 u) = EA u'.
    """
    k2 = omega**2 * c.M_LEN / c.EA

    def rhs(s, y):
        return [y[1] / c.EA, -k2 * c.EA * y[0]]

    y0 = [1.0, -end_mass * omega**2]
    return solve_ivp(
        rhs, (0.0, length), y0, rtol=1e-11, atol=1e-12, t_eval=s_eval, dense_output=True
    )


def first_axial_frequency(c: Cable, length: float, end_mass: float) -> float:
    def residual(omega: float) -> float:
        return axial_shot(c, omega, length, end_mass).y[0, -1]  # u(L) must vanish

    grid = np.linspace(0.05, 4.0, 80)
    r = [residual(o) for o in grid]
    i = next(j for j in range(len(grid) - 1) if r[j] * r[j + 1] < 0)
    return brentq(residual, grid[i], grid[i + 1], xtol=1e-13)


def check_P20_w(c: Cable, key: dict) -> None:
    assert c.W == pytest.approx(key["P20"]["w"], rel=RTOL)


def check_P20_first_axial_frequency_and_period(c: Cable, key: dict) -> None:
    omega1 = first_axial_frequency(c, c.L, c.P20["vehicle_mass"])
    assert omega1 == pytest.approx(key["P20"]["omega1"], rel=RTOL)
    assert 2 * math.pi / omega1 == pytest.approx(key["P20"]["period1"], rel=RTOL)


def dynamic_tension_top(c: Cable, length, period, amplitude, end_mass) -> float:
    """Forced response by shooting: scale the free solution so that u(L) = P."""
    sol = axial_shot(c, 2 * math.pi / period, length, end_mass)
    u_top, tension_top = sol.y[0, -1], sol.y[1, -1]
    return abs(tension_top * amplitude / u_top)


def static_tension_top(c: Cable, length) -> float:
    """Integrate the in-water weight of the cable below the top (vehicle weight neglected)."""
    return quad(lambda s: c.W, 0.0, length)[0] + c.ASSUMED["vehicle_wet_weight"]


def _p20_dynamic(c: Cable) -> float:
    p = c.P20
    return dynamic_tension_top(c, c.L, p["heave_period"], p["heave_amplitude"], p["vehicle_mass"])


def check_P20_dynamic_tension_at_top(c: Cable, key: dict) -> None:
    assert _p20_dynamic(c) == pytest.approx(key["P20"]["T_dyn_top"], rel=RTOL)


def check_P20_static_tension_and_unloading(c: Cable, key: dict) -> None:
    Ts = static_tension_top(c, c.L)
    assert Ts == pytest.approx(key["P20"]["T_static_top"], rel=RTOL)
    assert bool(_p20_dynamic(c) > Ts) is key["P20"]["unloads"]


def check_P20_tension_phase_and_slack_part_of_the_cycle(c: Cable, key: dict) -> None:
    """Shooting gives the top tension per metre of top heave: its sign is the phase; the
    slack part of the cycle is found from the crossing time of the total tension (brentq)."""
    period = c.P20["heave_period"]
    sol = axial_shot(c, 2 * math.pi / period, c.L, c.P20["vehicle_mass"])
    per_metre = sol.y[1, -1] / sol.y[0, -1]  # tension change per metre of heave, in phase
    phase = math.degrees(np.angle(complex(per_metre)))
    assert phase == pytest.approx(key["P20"]["tension_phase_deg"], rel=1e-12)
    T_s = static_tension_top(c, c.L)
    amp = per_metre * c.P20["heave_amplitude"]

    def total(t):
        return T_s + amp * math.cos(2 * math.pi * t / period)

    assert total(0.0) < 0 < total(period / 2)  # slack on the crest, taut in the trough
    t_cross = brentq(total, 0.0, period / 2, xtol=1e-14)
    assert 2 * t_cross / period == pytest.approx(key["P20"]["slack_fraction_top"], rel=1e-9)


def check_P20_amplification_over_the_rigid_cable(c: Cable, key: dict) -> None:
    """The shot top tension against the force that moves the whole cable rigidly with the
    ship (the integral of m omega^2 P along it), and that force against the static tension."""
    omega = 2 * math.pi / c.P20["heave_period"]
    P = c.P20["heave_amplitude"]
    rigid = quad(lambda s: c.M_LEN * omega**2 * P, 0.0, c.L)[0]
    T = _p20_dynamic(c)
    assert T / rigid == pytest.approx(key["P20"]["tension_amplification"], rel=1e-8)
    assert rigid / static_tension_top(c, c.L) == pytest.approx(
        key["P20"]["inertial_over_static_top"], rel=1e-9
    )
    # the rigid-cable force alone cannot unload the cable; the amplification does
    assert rigid < static_tension_top(c, c.L) < T


def check_P21_axial_frequency_with_vehicle(c: Cable, key: dict) -> None:
    omega1 = first_axial_frequency(c, c.L, c.P21["vehicle_mass"])
    assert omega1 == pytest.approx(key["P21"]["omega1_axial"], rel=RTOL)


def check_P21_threshold_depth(c: Cable, key: dict) -> None:
    # At the wave frequency, the first zero of the shot solution is the length whose fixed top
    # makes that frequency the first natural one.
    omega = 2 * math.pi / c.P21["wave_period"]
    sol = axial_shot(c, omega, 2 * c.L, c.P21["vehicle_mass"])
    s = np.linspace(0.0, 2 * c.L, 20001)
    u = sol.sol(s)[0]
    i = int(np.flatnonzero(np.sign(u[:-1]) != np.sign(u[1:]))[0])
    L_thr = brentq(lambda x: sol.sol(x)[0], s[i], s[i + 1], xtol=1e-9)
    assert L_thr == pytest.approx(key["P21"]["L_threshold"], rel=RTOL)


# --- critical angle: integrate the static towed cable ------------------------------------------


def top_angle_from_vertical(c: Cable, U: float, start_deg: float = 45.0) -> float:
    Cn = c.P21["normal_drag_coefficient"]

    def rhs(s, y):
        T, phi = y
        drag = 0.5 * c.RHO_W * Cn * c.D * U**2 * math.sin(phi) ** 2
        return [c.W * math.sin(phi), (c.W * math.cos(phi) - drag) / T]

    sol = solve_ivp(rhs, (0.0, c.L), [200.0, math.radians(start_deg)], rtol=1e-10, atol=1e-10)
    return 90.0 - math.degrees(sol.y[1, -1])


def towing_speed_by_integration(c: Cable) -> float:
    limit = c.P21["angle_limit_from_vertical"]
    return brentq(lambda u: top_angle_from_vertical(c, u) - limit, 0.2, 3.0, xtol=1e-8)


def check_P21_maximum_towing_speed(c: Cable, key: dict) -> None:
    U = towing_speed_by_integration(c)
    assert U == pytest.approx(key["P21"]["U_max"], rel=RTOL)
    # and faster towing would exceed the limit
    assert top_angle_from_vertical(c, 1.1 * U) > c.P21["angle_limit_from_vertical"]


# --- lateral: shoot (w s q')' + (m + m_a) omega^2 q = 0 from the vehicle -------------------------


def lateral_shot(c: Cable, omega: float, length: float, rtol: float = 1e-10, **kw):
    gamma = c.M_TOT * omega**2 / c.W
    s0 = 1e-4 / gamma  # start just above the singular point with the regular series
    q0 = 1 - gamma * s0 + (gamma * s0) ** 2 / 4
    dq0 = -gamma + gamma**2 * s0 / 2

    def rhs(s, y):  # y = (q, w s q')
        return [y[1] / (c.W * s), -c.M_TOT * omega**2 * y[0]]

    return solve_ivp(rhs, (s0, length), [q0, c.W * s0 * dq0], rtol=rtol, atol=1e-12, **kw)


def lateral_frequencies(c: Cable, n: int) -> np.ndarray:
    def residual(omega: float) -> float:
        return lateral_shot(c, omega, c.L).y[0, -1]

    grid = np.linspace(0.01, 0.25, 60)
    r = np.array([residual(o) for o in grid])
    idx = np.flatnonzero(np.sign(r[:-1]) != np.sign(r[1:]))[:n]
    assert len(idx) == n, "the scan must bracket every mode"
    return np.array([brentq(residual, grid[i], grid[i + 1], xtol=1e-13) for i in idx])


def check_P21_lateral_frequencies_and_strumming_speeds(c: Cable, key: dict) -> None:
    omega_lateral = lateral_frequencies(c, 3)
    np.testing.assert_allclose(omega_lateral, key["P21"]["omega_lateral"], rtol=RTOL)
    U = omega_lateral / (2 * math.pi) * c.D / c.P21["strouhal"]
    np.testing.assert_allclose(U, key["P21"]["U_strum"], rtol=RTOL)


def check_P21_number_of_modes_below_the_maximum_speed(c: Cable, key: dict) -> None:
    # Sturm oscillation: the number of natural frequencies below omega equals the number of
    # zeros in (0, L) of the solution regular at the vehicle, shot at omega.
    omega_shed = 2 * math.pi * c.P21["strouhal"] * towing_speed_by_integration(c) / c.D

    def crossing(s, y):
        return y[0]

    sol = lateral_shot(c, omega_shed, c.L, rtol=1e-8, events=crossing)
    zeros = len(sol.t_events[0])
    assert sol.y[0, -1] != 0.0
    assert zeros == key["P21"]["n_modes_below_U_max"]


CHECKS = {
    name.removeprefix("check_"): f
    for name, f in dict(globals()).items()
    if name.startswith("check_")
}


@pytest.mark.parametrize("check", sorted(CHECKS))
@pytest.mark.parametrize("i", CASES)
def test_key_by_shooting(i, check):
    """Every key entry, for the printed data (answers.toml) and random valid variants (the
    key functions of tools/variants/cables.py), against the shooting computations."""
    CHECKS[check](*case(i))


@pytest.mark.slow
@pytest.mark.parametrize("i", _cases(20, first=1 + N_VARIANTS))
def test_key_by_shooting_on_20_more_variants(i):
    c, key = case(i)
    for check in CHECKS.values():
        check(c, key)


def test_the_key_functions_reproduce_answers_toml_for_variant_0():
    """tools/variants/cables.key on the printed data gives every [P20], [P21] entry."""
    computed = cables_key(load_data("cable"))
    for problem in ("P20", "P21"):
        assert set(computed[problem]) == set(load_key()[problem])
        for name, value in computed[problem].items():
            want = expected(problem, name)
            if isinstance(want, bool | int):
                assert value == want and type(value) is type(want), name
            else:
                np.testing.assert_allclose(value, want, rtol=1e-8, err_msg=name)


def test_every_claim_holds_for_variant_0_and_the_sampler_rejects_draws():
    """The printed problem keeps every claim; the declared ranges reach past the unloading
    boundary, so the sampler rejects some draws (the other claims guard the ranges)."""
    assert failed_claims(load_data("cable"), cables_key(load_data("cable"))) == []
    stats = sample("04_cables", 40, secret=SECRET)
    assert stats["rejected"] > 0
    assert stats["per_claim"]["the cable unloads at the top"] > 0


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
