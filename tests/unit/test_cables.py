"""Unit tests of course_lib.cables."""

from __future__ import annotations

import inspect
import math
import warnings

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import jv

from course_lib import cables as cb
from course_lib.constants import GRAVITY


@pytest.fixture
def cable() -> cb.CableProperties:
    return cb.cable_properties(0.03, 100e9, 5000.0)


# --- properties -------------------------------------------------------------------------


def test_properties_by_hand(cable):
    A = math.pi * 0.015**2
    assert cable.area == pytest.approx(A, rel=1e-14)
    assert cable.EA == pytest.approx(100e9 * A, rel=1e-14)
    assert cable.mass_per_length == pytest.approx(5000 * A, rel=1e-14)
    assert cable.added_mass_per_length == pytest.approx(1025 * A, rel=1e-14)
    # weight in air minus buoyancy
    assert cable.wet_weight_per_length == pytest.approx(
        5000 * GRAVITY * A - 1025 * GRAVITY * A, rel=1e-12
    )
    assert cable.axial_wave_speed == pytest.approx(math.sqrt(100e9 / 5000), rel=1e-14)


def test_seawater_density_is_a_parameter():
    fresh = cb.cable_properties(0.03, 100e9, 5000.0, rho_water=1000.0)
    salt = cb.cable_properties(0.03, 100e9, 5000.0)
    assert fresh.wet_weight_per_length > salt.wet_weight_per_length
    assert fresh.wet_weight_per_length == pytest.approx(4000 * GRAVITY * fresh.area)


# --- axial ------------------------------------------------------------------------------


def test_free_end_roots_closed_form():
    beta = cb.axial_eigenvalues(0.0, 4)
    np.testing.assert_allclose(
        beta, [math.pi / 2, 3 * math.pi / 2, 5 * math.pi / 2, 7 * math.pi / 2]
    )


@pytest.mark.parametrize("mu", [1e-6, 1e-3, 0.1, 1.0, 30.0])
def test_end_mass_roots_solve_the_frequency_equation(mu):
    beta = cb.axial_eigenvalues(mu, 6)
    np.testing.assert_allclose(mu * beta * np.sin(beta), np.cos(beta), atol=1e-12)
    assert np.all(np.diff(beta) > 0)
    # one root in each bracket [(n-1) pi, (n-1) pi + pi/2]
    n = np.arange(6)
    assert np.all((beta > n * math.pi) & (beta < n * math.pi + math.pi / 2))


def _axial_root_mpmath(mass_ratio: float, n: int, digits: int = 80) -> float:
    """The n-th root of mass_ratio beta sin(beta) = cos(beta) by bisection in mpmath at
    ``digits`` digits, on the equation as written (the library solves other forms)."""
    with mpmath.workdps(digits):
        mu = mpmath.mpf(mass_ratio)
        lo, hi = (n - 1) * mpmath.pi, (n - 1) * mpmath.pi + mpmath.pi / 2
        sign_lo = mu * lo * mpmath.sin(lo) - mpmath.cos(lo) > 0
        for _ in range(300):  # width (pi/2) 2^-300 ~ 1e-90
            mid = (lo + hi) / 2
            if (mu * mid * mpmath.sin(mid) - mpmath.cos(mid) > 0) == sign_lo:
                lo = mid
            else:
                hi = mid
        return float((lo + hi) / 2)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(log_ratio=st.floats(-20.0, 20.0), n_modes=st.integers(1, 4))
def test_axial_eigenvalues_match_mpmath_over_forty_decades_of_mass_ratio(log_ratio, n_modes):
    mu = 10.0**log_ratio
    beta = cb.axial_eigenvalues(mu, n_modes)
    want = [_axial_root_mpmath(mu, n) for n in range(1, n_modes + 1)]
    np.testing.assert_allclose(beta, want, rtol=4e-15, atol=0)


@pytest.mark.parametrize("mu", [1e-300, 1e-20, 1e-17, 1e-12, 1e12, 1e16, 1e17, 1e20, 1e300])
def test_axial_eigenvalues_at_extreme_ratios_are_the_asymptotic_limits(mu):
    """Below 1e-16 the old bracket had no sign change; above 1e8 its absolute
    tolerances lost digits. The limits: the fixed-free string with its first correction,
    beta_n = b (1 - mu) with b = (n - 1/2) pi, and the spring and mass, beta_1 =
    1 / sqrt(mu), beta_n = (n - 1) pi + 1 / (mu (n - 1) pi)."""
    beta = cb.axial_eigenvalues(mu, 3)
    n = np.arange(1, 4)
    if mu < 1:
        b = (n - 0.5) * math.pi
        np.testing.assert_allclose(beta, b - mu * b, rtol=1e-15 + 10 * (mu * b.max()) ** 2)
    else:
        want = np.r_[1 / math.sqrt(mu), (n[1:] - 1) * math.pi + 1 / (mu * (n[1:] - 1) * math.pi)]
        np.testing.assert_allclose(beta, want, rtol=1e-15 + 1 / mu)
    if abs(math.log10(mu)) <= 40:
        np.testing.assert_allclose(beta, [_axial_root_mpmath(mu, k) for k in n], rtol=4e-15)


def test_threshold_length_of_a_heavy_vehicle_is_the_spring_and_mass(cable):
    """M >> m c / omega: L = EA / (M omega^2); the old root search, with an absolute
    tolerance of 1e-9 of the free-end length, was 3 % off at 1e12 kg."""
    omega = 2 * math.pi / 8.0
    for M in (1e9, 1e12, 1e20):
        L = cb.axial_threshold_length(8.0, cable, M)
        assert L == pytest.approx(cable.EA / (M * omega**2), rel=1e-9)
        assert cb.axial_natural_frequencies(L, cable, M)[0] == pytest.approx(omega, rel=1e-13)


def test_heavy_end_mass_is_a_spring_mass_system(cable):
    L, M = 10.0, 1e5  # M >> m L: omega -> sqrt((EA / L) / M)
    omega = cb.axial_natural_frequencies(L, cable, M, 1)[0]
    assert omega == pytest.approx(math.sqrt(cable.EA / L / M), rel=1e-4)


def test_end_mass_lowers_the_frequency(cable):
    w0 = cb.axial_natural_frequencies(4000.0, cable, 0.0, 3)
    w1 = cb.axial_natural_frequencies(4000.0, cable, 100.0, 3)
    assert np.all(w1 < w0)


@pytest.mark.parametrize("M", [0.0, 100.0, 20000.0])
def test_lumped_axial_model_converges_at_second_order(cable, M):
    exact = cb.axial_natural_frequencies(4000.0, cable, M, 3)
    errs = []
    for n in (50, 100, 200):
        K, Mm = cb.axial_lumped_model(4000.0, cable, n, M)
        errs.append(np.abs(cb.lumped_frequencies(K, Mm, 3) - exact) / exact)
    errs = np.array(errs)
    assert errs[-1].max() < 2e-4
    ratio = errs[0] / errs[1]
    np.testing.assert_allclose(ratio, 4.0, rtol=0.05)  # O(h^2)


def test_threshold_length(cable):
    omega = 2 * math.pi / 4.0
    assert cb.axial_threshold_length(4.0, cable) == pytest.approx(
        math.pi * cable.axial_wave_speed / (2 * omega)
    )
    for M in (1e-3, 100.0, 1e5):
        L = cb.axial_threshold_length(4.0, cable, M)
        assert cb.axial_natural_frequencies(L, cable, M)[0] == pytest.approx(omega, rel=1e-13)


# --- dynamic tension --------------------------------------------------------------------


def test_dynamic_tension_boundary_conditions_and_ode(cable):
    L, omega, P = 4000.0, 2 * math.pi / 4.5, 2.0
    k = omega * math.sqrt(cable.mass_per_length / cable.EA)
    # free lower end: no tension at s = 0
    heaving = cb.HeavingCable(cable, L, omega, P)
    assert cb.dynamic_tension(0.0, heaving) == 0.0
    # T'' + k^2 T = 0 (tension obeys the wave equation too)
    s = np.linspace(100.0, 3900.0, 7)
    h = 1.0
    T = lambda x: cb.dynamic_tension(x, heaving)
    d2 = (T(s + h) - 2 * T(s) + T(s - h)) / h**2
    np.testing.assert_allclose(d2, -(k**2) * T(s), rtol=1e-4)
    # the source's formula
    np.testing.assert_allclose(T(s), cable.EA * P * k * np.sin(k * s) / np.cos(k * L))


def test_dynamic_tension_top_is_consistent_with_prescribed_heave(cable):
    # Integrate the strain -T/EA from the bottom with the displacement at s = 0 that the
    # tension implies; the displacement reached at the top must be the heave amplitude.
    L, omega, P, M = 3000.0, 1.1, 2.0, 500.0
    k = omega * math.sqrt(cable.mass_per_length / cable.EA)
    heaving = cb.HeavingCable(cable, L, omega, P, M)
    T0 = cb.dynamic_tension(0.0, heaving)
    u0 = T0 / (M * omega**2)  # vehicle: M (-omega^2 u0) = EA u_s(0) = -T0
    s = np.linspace(0.0, L, 20001)
    T = cb.dynamic_tension(s, heaving)
    from scipy.integrate import trapezoid

    uL = u0 - trapezoid(T, s) / cable.EA
    assert uL == pytest.approx(P, rel=1e-6)
    assert k * L < math.pi  # (sanity of the case chosen)


def test_dynamic_tension_quasistatic_limit(cable):
    # at low frequency the cable moves rigidly: the tension change is the inertia m omega^2 P s
    s = np.array([500.0, 4000.0])
    omega = 1e-3
    T = cb.dynamic_tension(s, cb.HeavingCable(cable, 4000.0, omega, 2.0, 100.0))
    expect = (cable.mass_per_length * s + 100.0) * omega**2 * 2.0
    np.testing.assert_allclose(T, expect, rtol=1e-6)


def test_heaving_cable_is_checked_and_converted(cable):
    heaving = cb.HeavingCable(cable, 4000, 1, 2)
    assert (heaving.length, heaving.omega, heaving.amplitude, heaving.end_mass) == (
        4000.0, 1.0, 2.0, 0.0)  # fmt: skip
    assert isinstance(heaving.length, float) and isinstance(heaving.omega, float)
    with pytest.raises(TypeError, match=r"\bcable\b"):
        cb.HeavingCable("steel", 4000.0, 1.0, 2.0)
    with pytest.raises(ValueError, match=r"\bamplitude\b"):
        cb.HeavingCable(cable, 4000.0, 1.0, math.nan)
    with pytest.raises(TypeError, match=r"\bheaving\b"):
        cb.axial_lumped_forced_tension(cable, 50)


def test_dynamic_tension_matches_lumped_forced_solution(cable):
    omega = 2 * math.pi / 4.5
    for M in (0.0, 100.0):
        heaving = cb.HeavingCable(cable, 4000.0, omega, 2.0, M)
        s, Tn = cb.axial_lumped_forced_tension(heaving, 800)
        Ta = cb.dynamic_tension(s, heaving)
        np.testing.assert_allclose(Tn, Ta, rtol=2e-5, atol=1e-3)


def test_resonance_gives_inf_and_a_warning(cable):
    omega1 = cb.axial_natural_frequencies(4000.0, cable, 0.0)[0]
    with pytest.warns(cb.ResonanceWarning, match="natural frequency"):
        T = cb.dynamic_tension([0.0, 4000.0], cb.HeavingCable(cable, 4000.0, omega1, 2.0))
    assert T[0] == 0.0 and np.isinf(T[1])
    omega1m = cb.axial_natural_frequencies(4000.0, cable, 100.0)[0]
    with pytest.warns(cb.ResonanceWarning):
        T = cb.dynamic_tension(4000.0, cb.HeavingCable(cable, 4000.0, omega1m, 2.0, 100.0))
    assert np.isinf(T)


def test_off_resonance_no_warning(cable):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        T = cb.dynamic_tension(4000.0, cb.HeavingCable(cable, 4000.0, 1.0, 2.0))
    assert np.isfinite(T)


def test_static_tension(cable):
    np.testing.assert_allclose(
        cb.static_tension([0.0, 4000.0], cable, 50.0),
        [50.0, 50.0 + 4000.0 * cable.wet_weight_per_length],
    )


# --- critical angle ---------------------------------------------------------------------


def test_critical_angle_balances_the_normal_forces(cable):
    U, Cn = 1.3, 1.2
    phi = cb.critical_angle(U, cable, Cn)
    # The ship tows in +x; the cable trails behind it, its tangent from the vehicle up to the
    # ship is (cos phi, sin phi); the water passes the cable at (-U, 0). Forces on a straight
    # element: weight (0, -w) and the normal drag of the normal flow component.
    t = np.array([math.cos(phi), math.sin(phi)])
    nrm = np.array([-math.sin(phi), math.cos(phi)])
    Un = np.dot([-U, 0.0], nrm)
    drag = 0.5 * cable.rho_water * Cn * cable.diameter * Un * abs(Un) * nrm
    F = drag + np.array([0.0, -cable.wet_weight_per_length])
    assert abs(np.dot(F, nrm)) < 1e-10 * cable.wet_weight_per_length
    assert np.dot(F, t) != 0.0  # the tangential part is carried by the tension gradient


def test_critical_angle_round_trip_and_limits(cable):
    for deg in (10.0, 45.0, 65.0, 89.0):
        U = cb.towing_speed_at_critical_angle(math.radians(deg), cable, 1.2)
        assert math.degrees(cb.critical_angle(U, cable, 1.2)) == pytest.approx(deg, rel=1e-12)
    assert math.degrees(cb.critical_angle(1e-3, cable, 1.2)) > 89.9  # slow: vertical
    assert math.degrees(cb.critical_angle(100.0, cable, 1.2)) < 5.0  # fast: flat


def test_buoyant_cable_rejected():
    light = cb.cable_properties(0.03, 1e9, 900.0)
    with pytest.raises(ValueError, match="heavier than water"):
        cb.critical_angle(1.0, light, 1.2)
    with pytest.raises(ValueError, match="heavier than water"):
        cb.lateral_natural_frequencies(100.0, light)


# --- lateral ----------------------------------------------------------------------------


def test_bessel_mode_solves_the_lateral_equation(cable):
    L = 4000.0
    omega = cb.lateral_natural_frequencies(L, cable, 3)
    mt = cable.mass_per_length + cable.added_mass_per_length
    for n, om in enumerate(omega, start=1):
        gamma = mt * om**2 / cable.wet_weight_per_length
        s = np.linspace(200.0, 3800.0, 9)
        h = 0.5
        q = lambda x, n=n: cb.lateral_mode_shape(x, L, n)
        q1 = (q(s + h) - q(s - h)) / (2 * h)
        q2 = (q(s + h) - 2 * q(s) + q(s - h)) / h**2
        np.testing.assert_allclose(s * q2 + q1 + gamma * q(s), 0.0, atol=1e-6)
        np.testing.assert_allclose(q(s), jv(0, 2 * np.sqrt(gamma * s)), atol=1e-12)
        assert q(L) == pytest.approx(0.0, abs=1e-12)
        assert q(0.0) == 1.0


def test_lateral_lumped_model_converges(cable):
    exact = cb.lateral_natural_frequencies(4000.0, cable, 3)
    errs = []
    for n in (100, 200, 400):
        K, M = cb.lateral_lumped_model(4000.0, cable, n)
        errs.append(np.abs(cb.lumped_frequencies(K, M, 3) - exact) / exact)
    errs = np.array(errs)
    assert errs[-1].max() < 1e-4
    assert np.all(errs[0] / errs[1] > 3.0)


def test_strumming_speeds_shape_and_scaling(cable):
    L = np.array([1000.0, 4000.0])
    U = cb.strumming_speeds(L, cable, 3)
    assert U.shape == (3, 2)
    np.testing.assert_allclose(U[:, 0] / U[:, 1], 2.0)  # 1/sqrt(L)
    f = cb.lateral_natural_frequencies(4000.0, cable, 3) / (2 * math.pi)
    np.testing.assert_allclose(0.2 * U[:, 1] / cable.diameter, f)


def test_tridiagonal_and_dense_solvers_agree(cable):
    for K, M in (
        cb.axial_lumped_model(4000.0, cable, 120, 100.0),
        cb.lateral_lumped_model(4000.0, cable, 120),
    ):
        fast = cb.lumped_frequencies(K, M, 10, method="tridiagonal")
        dense = cb.lumped_frequencies(K, M, 10, method="dense")
        np.testing.assert_allclose(fast, dense, rtol=1e-10)
        np.testing.assert_array_equal(cb.lumped_frequencies(K, M, 10), fast)


def test_dense_solver_for_general_matrices():
    K = np.array([[2.0, -1.0, 0.5], [-1.0, 2.0, -1.0], [0.5, -1.0, 2.0]])  # not tridiagonal
    M = np.eye(3)
    np.testing.assert_allclose(cb.lumped_frequencies(K, M, 3), np.sqrt(np.linalg.eigvalsh(K)))
    with pytest.raises(ValueError, match="tridiagonal"):
        cb.lumped_frequencies(K, M, 1, method="tridiagonal")


# --- bad input --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda c: cb.cable_properties(0.0, 1e9, 5000.0), "diameter"),
        (lambda c: cb.cable_properties(-0.03, 1e9, 5000.0), "diameter"),
        (lambda c: cb.cable_properties(0.03, 0.0, 5000.0), "modulus"),
        (lambda c: cb.cable_properties(0.03, 1e9, 5000.0, rho_water=-1.0), "rho_water"),
        (lambda c: cb.axial_natural_frequencies(-4000.0, c), "length"),
        (lambda c: cb.axial_natural_frequencies(4000.0, c, -1.0), "end_mass"),
        (lambda c: cb.axial_natural_frequencies(4000.0, c, 0.0, 0), "n_modes"),
        (lambda c: cb.axial_eigenvalues(-0.1), "mass_ratio"),
        (lambda c: cb.HeavingCable(c, -4000.0, 1.0, 2.0), "length"),
        (lambda c: cb.dynamic_tension(5000.0, cb.HeavingCable(c, 4000.0, 1.0, 2.0)), "s must lie"),
        (lambda c: cb.HeavingCable(c, 4000.0, 0.0, 2.0), "omega"),
        (lambda c: cb.HeavingCable(c, 4000.0, 1.0, 2.0, -1.0), "end_mass"),
        (lambda c: cb.dynamic_tension(10.0, c), "heaving"),
        (lambda c: cb.dynamic_tension(10.0, cb.HeavingCable(c, 4e3, 1.0, 2.0), 2.0), "resonance"),
        (lambda c: cb.static_tension(-1.0, c), "s must be"),
        (lambda c: cb.critical_angle(0.0, c, 1.2), "speed"),
        (lambda c: cb.critical_angle(1.0, c, 0.0), "normal_drag_coefficient"),
        (lambda c: cb.towing_speed_at_critical_angle(2.0, c, 1.2), "phi_c"),
        (lambda c: cb.lateral_natural_frequencies(0.0, c), "length"),
        (lambda c: cb.strumming_speeds([-1.0, 10.0], c), "length"),
        (lambda c: cb.strumming_speeds(10.0, c, strouhal=0.0), "strouhal"),
        (lambda c: cb.axial_lumped_model(4000.0, c, 0), "n_elements"),
        (lambda c: cb.axial_threshold_length(-4.0, c), "wave_period"),
        (lambda c: cb.lumped_frequencies(np.eye(3), np.eye(3), 4), "n_modes"),
        (lambda c: cb.lumped_frequencies(np.eye(3), np.eye(2), 1), "K and M"),
        (lambda c: cb.lumped_frequencies(np.eye(3), np.eye(3), 1, method="qr"), "method"),
        (lambda c: cb.axial_natural_frequencies(4000.0, "steel"), "cable"),
    ],
)
def test_bad_input_names_the_parameter(cable, call, name):
    with pytest.raises(ValueError, match=name):
        call(cable)


def test_direct_construction_is_checked_like_cable_properties():
    direct = cb.CableProperties(diameter=0.03, modulus=100e9, density=5000)
    assert direct == cb.cable_properties(0.03, 100e9, 5000.0)
    assert isinstance(direct.density, float)
    bad = dict(diameter=0.03, modulus=100e9, density=5000.0)
    for field, value in [("diameter", 0.0), ("modulus", math.nan), ("density", -1.0),
                         ("rho_water", math.inf), ("g", "9.81"), ("rho_water", None),
                         ("added_mass_coefficient", -0.5)]:  # fmt: skip
        with pytest.raises(ValueError, match=rf"\b{field}\b"):
            cb.CableProperties(**{**bad, field: value})
    assert cb.CableProperties(**bad, added_mass_coefficient=0.0).added_mass_per_length == 0.0


def test_lumped_forced_tension_at_resonance_warns_and_is_infinite() -> None:
    cable = cb.cable_properties(diameter=0.02, modulus=1e11, density=5000.0)
    K, M = cb.axial_lumped_model(1000.0, cable, 50, 100.0)
    w1 = float(cb.lumped_frequencies(K, M, 1)[0])
    with pytest.warns(cb.ResonanceWarning, match="natural frequency of the lumped model"):
        _, T = cb.axial_lumped_forced_tension(cb.HeavingCable(cable, 1e3, w1, 1.0, 100.0), 50)
    assert np.all(np.isinf(T))
    # just off resonance: finite and large, no warning
    off = cb.HeavingCable(cable, 1000.0, w1 * (1 + 1e-3), 1.0, 100.0)
    _, T = cb.axial_lumped_forced_tension(off, 50)
    assert np.all(np.isfinite(T))


def test_lumped_frequencies_solvers_agree_only_on_symmetric_input() -> None:
    K = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    M = np.diag([1.0, 2.0, 0.5])
    dense = cb.lumped_frequencies(K, M, 3, method="dense")
    tri = cb.lumped_frequencies(K, M, 3, method="tridiagonal")
    ref = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    assert np.allclose(dense, ref) and np.allclose(tri, ref)
    bad = K.copy()
    bad[0, 1] = -0.5
    for method in ("dense", "tridiagonal", "auto"):
        with pytest.raises(ValueError, match=r"\bK must be symmetric"):
            cb.lumped_frequencies(bad, M, 1, method=method)


def test_one_gravity_constant_for_the_package() -> None:
    from course_lib import constants, navigation, submarine

    assert cb.GRAVITY is constants.GRAVITY and navigation.STANDARD_GRAVITY == constants.GRAVITY
    assert inspect.signature(submarine.hydrostatic_BG).parameters["g"].default == constants.GRAVITY
