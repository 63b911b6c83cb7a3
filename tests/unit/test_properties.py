"""Property-based tests (hypothesis) of course_lib's invariants.

Each property is checked on random draws against an independent computation:

* determinant Nyquist: winding count N of det[I + lam G] with Z = N + P, where Z and P
  are counted from eigenvalues of a state-space (or polynomial) closed loop;
* LQR / Kalman: the gains solve the algebraic Riccati equation and stabilise;
* spheroid added mass: sphere and slender limits and monotonicity in L/D;
* cable modes: strictly increasing with mode number;
* formation ring eigenvalues, Laplacian spectra and rate-transfer factors.

Draws are derandomised so that every run sees the same examples.
"""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from course_lib import cables, formation, hydro, lqg, nyquist, steering

SETTINGS = dict(
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

# Draws closer than this to the imaginary axis are rejected (except exact integrators,
# which det_nyquist indents around).
AXIS_GAP = 0.05


def _finite(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _rhp(values: np.ndarray) -> int:
    return int(np.sum(np.real(values) > 0.0))


def _clear_of_axis(values: np.ndarray, gap: float = AXIS_GAP) -> bool:
    return bool(np.all(np.abs(np.real(values)) > gap * (1.0 + np.abs(values))))


# ---------------------------------------------------------------------------
# random rational loops
# ---------------------------------------------------------------------------


@st.composite
def siso_loop(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int]:
    """(num, den, n_integrators): a proper real-coefficient rational function.

    Poles are real or complex pairs in either half plane (clear of the axis) plus up to
    two exact integrators; zeros anywhere; gain of either sign.
    """
    n_real = draw(st.integers(0, 3))
    n_pair = draw(st.integers(0, 1))
    n_int = draw(st.integers(0, 2))
    assume(n_real + 2 * n_pair + n_int >= 1)
    re_pole = st.one_of(_finite(-4.0, -AXIS_GAP), _finite(AXIS_GAP, 3.0))
    poles = [draw(re_pole) for _ in range(n_real)]
    for _ in range(n_pair):
        sigma = draw(re_pole)
        omega = draw(_finite(0.3, 3.0))
        poles += [complex(sigma, omega), complex(sigma, -omega)]
    order = len(poles) + n_int
    n_zero = draw(st.integers(0, order))  # n_zero == order: biproper, D != 0
    zeros = [draw(_finite(-4.0, 4.0)) for _ in range(n_zero)]
    gain = draw(st.one_of(_finite(-20.0, -0.05), _finite(0.05, 20.0)))
    den = np.real(np.poly(poles + [0.0] * n_int)) if order else np.ones(1)
    num = gain * np.real(np.poly(zeros)) if zeros else np.array([gain])
    return num, den, n_int


def _siso_closed_loop_roots(num: np.ndarray, den: np.ndarray, lam: complex) -> np.ndarray:
    """Roots of den + lam num: the closed-loop poles of 1 + lam n/d = 0."""
    padded = np.zeros(den.size, complex)
    padded[den.size - num.size :] = num
    return np.roots(den + lam * padded)


@settings(max_examples=100, **SETTINGS)
@given(loop=siso_loop(), lam=_finite(0.1, 5.0))
def test_siso_winding_count_is_closed_minus_open_rhp(loop, lam) -> None:
    num, den, n_int = loop
    d_gain = num[0] / den[0] if num.size == den.size else 0.0
    assume(abs(1.0 + lam * d_gain) > 0.1)
    cl = _siso_closed_loop_roots(num, den, lam)
    assume(_clear_of_axis(cl))
    sys = ct.ss(ct.tf(num, den))
    res = nyquist.det_nyquist(sys, lam)
    p = _rhp(np.roots(den)[np.abs(np.roots(den)) > 1e-9]) if den.size > 1 else 0
    event(f"P > 0: {p > 0}, Z > 0: {_rhp(cl) > 0}, integrators: {n_int}")
    assert res.open_loop_rhp == p
    assert res.count == _rhp(cl) - p
    assert res.closed_loop_rhp == _rhp(cl)
    assert res.stable == (_rhp(cl) == 0)
    if n_int:
        assert res.indent_poles.size >= 1


def _block_diag_ss(parts: list[ct.StateSpace]) -> tuple[np.ndarray, ...]:
    a = sla.block_diag(*[np.asarray(p.A) for p in parts])
    b = sla.block_diag(*[np.asarray(p.B) for p in parts])
    c = sla.block_diag(*[np.asarray(p.C) for p in parts])
    d = sla.block_diag(*[np.asarray(p.D) for p in parts])
    return a, b, c, d


def _mimo_closed_loop_poles(a, b, c, d, lam: complex) -> np.ndarray:
    """Eigenvalues of A - lam B (I + lam D)^-1 C: the loop closed with u = -lam y."""
    core = np.eye(d.shape[0]) + lam * d
    return np.linalg.eigvals(a - lam * b @ np.linalg.solve(core, c))


def _complex_gain() -> st.SearchStrategy[complex]:
    """A Laplacian-like eigenvalue: real part in (0.1, 2.5), small imaginary part."""
    return st.builds(complex, _finite(0.1, 2.5), _finite(-1.0, 1.0))


@settings(max_examples=40, **SETTINGS)
@given(g11=siso_loop(), g22=siso_loop(), g12=siso_loop(), upper=st.booleans(), lam=_complex_gain())
def test_triangular_mimo_winding_count(g11, g22, g12, upper, lam) -> None:
    """2x2 diagonal-plus-one-coupling loop, complex gain: Z = N + P on eigenvalues."""
    parts = [ct.ss(ct.tf(n, dd)) for n, dd, _ in (g11, g22)]
    a, b, c, d = _block_diag_ss(parts)
    if upper:  # add the coupling g12 from input 2 to output 1 as extra states
        cpl = ct.ss(ct.tf(g12[0], g12[1]))
        k = np.asarray(cpl.A).shape[0]
        n = a.shape[0]
        a = sla.block_diag(a, np.asarray(cpl.A))
        b = np.vstack([b, np.hstack([np.zeros((k, 1)), np.asarray(cpl.B)])])
        c = np.hstack([c, np.vstack([np.asarray(cpl.C), np.zeros((1, k))])])
        d = d + np.array([[0.0, 1.0], [0.0, 0.0]]) * float(np.asarray(cpl.D)[0, 0])
        assert a.shape == (n + k, n + k)
    assume(abs(np.linalg.det(np.eye(2) + lam * d)) > 0.1)
    cl = _mimo_closed_loop_poles(a, b, c, d, lam)
    assume(_clear_of_axis(cl))
    eig = np.linalg.eigvals(a)
    res = nyquist.det_nyquist((a, b, c, d), lam)
    p = _rhp(eig[np.abs(eig) > 1e-9])
    event(f"P > 0: {p > 0}, Z > 0: {_rhp(cl) > 0}, coupled: {upper}")
    assert res.open_loop_rhp == p
    assert res.count == _rhp(cl) - p
    assert res.closed_loop_rhp == _rhp(cl)


@st.composite
def dense_mimo(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random 2-input 2-output strictly proper (A, B, C), some unstable, clear of the axis."""
    n = draw(st.integers(2, 5))
    entries = st.lists(_finite(-2.0, 2.0), min_size=n * n + 4 * n, max_size=n * n + 4 * n)
    vals = np.array(draw(entries))
    a = vals[: n * n].reshape(n, n)
    shift = draw(_finite(-2.0, 1.5))
    a = a - (np.max(np.linalg.eigvals(a).real) + shift) * np.eye(n)
    b = vals[n * n : n * n + 2 * n].reshape(n, 2)
    c = vals[n * n + 2 * n :].reshape(2, n)
    return a, b, c


@settings(max_examples=80, **SETTINGS)
@given(plant=dense_mimo(), lam=st.one_of(_finite(0.1, 5.0), _complex_gain()))
def test_dense_mimo_winding_count_with_lambda(plant, lam) -> None:
    a, b, c = plant
    d = np.zeros((2, 2))
    eig = np.linalg.eigvals(a)
    assume(_clear_of_axis(eig))
    cl = np.linalg.eigvals(a - lam * b @ c)
    assume(_clear_of_axis(cl))
    res = nyquist.det_nyquist(ct.ss(a, b, c, d), lam)
    event(f"P > 0: {_rhp(eig) > 0}, Z > 0: {_rhp(cl) > 0}, complex lam: {complex(lam).imag != 0}")
    assert res.open_loop_rhp == _rhp(eig)
    assert res.count == _rhp(cl) - _rhp(eig)
    assert res.stable == (_rhp(cl) == 0)


@settings(max_examples=15, **SETTINGS)
@given(plant=dense_mimo(), lams=st.lists(_complex_gain(), min_size=2, max_size=5))
def test_det_nyquist_many_equals_one_at_a_time(plant, lams) -> None:
    """Sharing one contour between gains changes no count."""
    a, b, c = plant
    assume(_clear_of_axis(np.linalg.eigvals(a)))
    for lam in lams:
        assume(_clear_of_axis(np.linalg.eigvals(a - lam * b @ c)))
    sys = (a, b, c, np.zeros((2, 2)))
    many = nyquist.det_nyquist_many(sys, np.array(lams))
    for lam, r in zip(lams, many, strict=True):
        assert r.count == nyquist.det_nyquist(sys, lam).count
        assert r.closed_loop_rhp == _rhp(np.linalg.eigvals(a - lam * b @ c))


@st.composite
def sensing_graph(draw: st.DrawFn) -> np.ndarray:
    """A random weighted directed sensing graph on 3-6 vehicles with a spanning tree."""
    n = draw(st.integers(3, 6))
    w = np.array(draw(st.lists(_finite(0.0, 2.0), min_size=n * n, max_size=n * n)))
    adj = w.reshape(n, n)
    adj[adj < 1.0] = 0.0
    np.fill_diagonal(adj, 0.0)
    adj[np.arange(1, n), np.arange(n - 1)] += 1.0  # the path 0 -> 1 -> ... -> n-1
    return formation.laplacian(adj, normalise=draw(st.booleans()))


@st.composite
def vehicle_loop(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int]:
    """A PI-like vehicle loop k (s + z) / (s^2 (s + p)) or k / (s (s + p1)(s + p2))."""
    k = draw(_finite(0.05, 3.0))
    p1, p2, z = draw(_finite(0.2, 4.0)), draw(_finite(0.2, 4.0)), draw(_finite(0.05, 2.0))
    if draw(st.booleans()):
        return k * np.array([1.0, z]), np.real(np.poly([0.0, 0.0, -p1])), 2
    return np.array([k]), np.real(np.poly([0.0, -p1, -p2])), 1


@settings(max_examples=50, **SETTINGS)
@given(loop=st.one_of(siso_loop(), vehicle_loop()), lap=sensing_graph())
def test_formation_nyquist_per_eigenvalue_counts_the_whole_formation(loop, lap) -> None:
    """Sum over the nonzero Laplacian eigenvalues of Z(lambda) from the determinant
    Nyquist test = RHP poles of the full interconnected loop (formed without eigenvalues)."""
    num, den, _ = loop
    assume(num.size < den.size)  # strictly proper: the interconnection is well posed
    sys = ct.ss(ct.tf(num, den))
    whole = formation.brute_force_poles(sys, lap)
    assume(_clear_of_axis(whole))
    eig = np.linalg.eigvals(lap)
    lams = eig[np.argsort(np.abs(eig))][1:]  # drop the single zero (the common mode)
    for lam in lams:
        assume(_clear_of_axis(formation.lambda_loop_poles(sys, lam)))
    counts = nyquist.det_nyquist_many(sys, lams)
    event(f"formation unstable: {_rhp(whole) > 0}")
    assert sum(r.closed_loop_rhp for r in counts) == _rhp(whole)
    assert formation.brute_force_stable(sys, lap) == all(r.stable for r in counts)


# ---------------------------------------------------------------------------
# LQR and Kalman gains
# ---------------------------------------------------------------------------


@st.composite
def stabilisable_pair(draw: st.DrawFn):
    """(A, B, Q, R): random A (possibly unstable), B with a well-conditioned PBH test,
    Q = M M^T + q I > 0 and R = N N^T + r I > 0."""
    n = draw(st.integers(1, 4))
    m = draw(st.integers(1, 2))
    size = n * n + n * m + n * n + m * m
    vals = np.array(draw(st.lists(_finite(-2.0, 2.0), min_size=size, max_size=size)))
    vals = np.round(vals, 3)  # no subnormal entries (1e-275 trips a cast warning in scipy)
    a = vals[: n * n].reshape(n, n)
    b = vals[n * n : n * n + n * m].reshape(n, m)
    mq = vals[n * n + n * m : 2 * n * n + n * m].reshape(n, n)
    nr = vals[2 * n * n + n * m :].reshape(m, m)
    q = mq @ mq.T + draw(_finite(0.05, 2.0)) * np.eye(n)
    r = nr @ nr.T + draw(_finite(0.05, 2.0)) * np.eye(m)
    for lam in np.linalg.eigvals(a):
        if lam.real >= -0.05:
            sv = np.linalg.svd(np.hstack([a - lam * np.eye(n), b]), compute_uv=False)
            assume(sv[-1] > 1e-2 * max(1.0, sv[0]))
    return a, b, q, r


def _care_residual(a, b, q, r, p) -> float:
    res = a.T @ p + p @ a - p @ b @ np.linalg.solve(r, b.T @ p) + q
    return float(np.linalg.norm(res) / (1.0 + np.linalg.norm(q) + np.linalg.norm(p)))


@settings(max_examples=60, **SETTINGS)
@given(data=stabilisable_pair())
def test_lqr_gain_solves_riccati_and_stabilises(data) -> None:
    a, b, q, r = data
    k = lqg.lqr_gain(a, b, q, r)
    acl = a - b @ k
    assert np.max(np.linalg.eigvals(acl).real) < 0.0
    # P from the gain alone: (A-BK)^T P + P (A-BK) + Q + K^T R K = 0 (A - BK Hurwitz)
    p = sla.solve_continuous_lyapunov(acl.T, -(q + k.T @ r @ k))
    p = 0.5 * (p + p.T)
    assert np.min(np.linalg.eigvalsh(p)) > 0.0
    assert _care_residual(a, b, q, r, p) < 1e-8
    np.testing.assert_allclose(k, np.linalg.solve(r, b.T @ p), rtol=1e-6, atol=1e-8)
    # python-control's own P: same gain, same residual
    k_ct, p_ct, e_ct = ct.lqr(a, b, q, r)
    np.testing.assert_allclose(k, k_ct, rtol=1e-9, atol=1e-12)
    assert _care_residual(a, b, q, r, np.asarray(p_ct)) < 1e-8
    np.testing.assert_allclose(
        np.sort_complex(np.asarray(e_ct)), np.sort_complex(np.linalg.eigvals(acl)), atol=1e-6
    )


@settings(max_examples=40, **SETTINGS)
@given(data=stabilisable_pair())
def test_lqr_loop_nyquist_encircles_minus_p(data) -> None:
    """The LQR loop K (sI - A)^-1 B closes stably, so its determinant curve winds N = -P."""
    a, b, q, r = data
    k = lqg.lqr_gain(a, b, q, r)
    eig = np.linalg.eigvals(a)
    assume(_clear_of_axis(eig, 0.02))
    assume(_clear_of_axis(np.linalg.eigvals(a - b @ k), 0.02))
    m = b.shape[1]
    res = nyquist.det_nyquist((a, b, k, np.zeros((m, m))), 1.0)
    assert res.open_loop_rhp == _rhp(eig)
    assert res.count == -_rhp(eig)
    assert res.stable


@settings(max_examples=40, **SETTINGS)
@given(data=stabilisable_pair())
def test_kalman_gain_is_the_dual_lqr(data) -> None:
    """H of (A, C) equals K^T of the dual pair (A^T, C^T) and makes A - H C Hurwitz.

    (A, C) = (a^T, b^T) of a stabilisable pair (a, b): detectable by duality. (Using
    (a, b^T) instead is not detectable in general: the double integrator measured by
    its velocity.)"""
    a, b, v1, v2 = data
    a, c = a.T, b.T
    h = lqg.kalman_gain(a, c, v1, v2)
    assert np.max(np.linalg.eigvals(a - h @ c).real) < 0.0
    acl = (a - h @ c).T
    p = sla.solve_continuous_lyapunov(acl.T, -(v1 + h @ v2 @ h.T))
    assert _care_residual(a.T, c.T, v1, v2, 0.5 * (p + p.T)) < 1e-8
    np.testing.assert_allclose(h, lqg.lqr_gain(a.T, c.T, v1, v2).T, rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------------------
# spheroid added mass
# ---------------------------------------------------------------------------


@settings(max_examples=40, **SETTINGS)
@given(eps=st.floats(1e-9, 1e-3), diameter=_finite(0.01, 100.0))
def test_spheroid_tends_to_sphere(eps, diameter) -> None:
    c = hydro.spheroid_lamb_coefficients(diameter * (1.0 + eps), diameter)
    assert c.k1 == pytest.approx(0.5, abs=2.0 * eps)
    assert c.k2 == pytest.approx(0.5, abs=2.0 * eps)
    assert c.k_rot == pytest.approx(0.0, abs=4.0 * eps)
    assert c.k1 <= 0.5 + 1e-12 and c.k2 >= 0.5 - 1e-12


@settings(max_examples=40, **SETTINGS)
@given(ratio=st.floats(50.0, 1e4), diameter=_finite(0.01, 10.0), rho=_finite(900.0, 1100.0))
def test_spheroid_slender_limits(ratio, diameter, rho) -> None:
    """L/D large: k1 ~ (D/L)^2 (ln(2 L/D) - 1), k2 and k' -> 1, m22 -> rho V (strip theory)."""
    length = ratio * diameter
    c = hydro.spheroid_lamb_coefficients(length, diameter)
    slender_k1 = (np.log(2.0 * ratio) - 1.0) / ratio**2
    assert c.k1 == pytest.approx(slender_k1, rel=5.0 / ratio)
    assert 1.0 - c.k2 < 10.0 * np.log(ratio) / ratio**2
    assert 1.0 - c.k_rot < 10.0 * np.log(ratio) / ratio**2
    am = hydro.spheroid_added_mass(length, diameter, rho)
    volume = math.pi / 6.0 * length * diameter**2
    assert am.displaced_mass == pytest.approx(rho * volume, rel=1e-12)
    assert am.m11 == pytest.approx(c.k1 * rho * volume, rel=1e-12)
    # 2-D strip theory: the cross-flow added mass per length is rho pi r(x)^2
    assert am.m22 == pytest.approx(rho * volume, rel=10.0 / ratio)


@settings(max_examples=60, **SETTINGS)
@given(r1=st.floats(1.0, 200.0), factor=st.floats(1.001, 20.0))
def test_spheroid_coefficients_monotone_in_slenderness(r1, factor) -> None:
    lo = hydro.spheroid_lamb_coefficients(r1, 1.0)
    hi = hydro.spheroid_lamb_coefficients(r1 * factor, 1.0)
    assert hi.k1 < lo.k1
    assert hi.k2 > lo.k2
    assert hi.k_rot > lo.k_rot
    for k in (lo, hi):
        assert 0.0 < k.k1 <= 0.5 + 1e-12 and 0.5 - 1e-12 <= k.k2 < 1.0
        assert 0.0 <= k.k_rot < 1.0


@settings(max_examples=30, **SETTINGS)
@given(ratio=st.floats(4.0, 30.0), diameter=_finite(0.1, 2.0))
def test_strip_added_mass_of_ellipsoid_is_rho_volume(ratio, diameter) -> None:
    """Integral of the sectional added mass along an ellipsoid profile = rho V."""
    length = ratio * diameter
    prof = hydro.ellipsoid_profile(length, diameter)
    x = np.linspace(prof.x_tail, prof.x_nose, 2001)
    strip = np.trapezoid(hydro.added_mass_per_length(prof, x, rho=1000.0), x)
    volume = math.pi / 6.0 * length * diameter**2
    assert strip == pytest.approx(1000.0 * volume, rel=1e-4)
    # the exact cross-flow added mass is below strip theory, by the end effect
    assert hydro.spheroid_added_mass(length, diameter, 1000.0).m22 < strip


# ---------------------------------------------------------------------------
# cable modes
# ---------------------------------------------------------------------------


@st.composite
def physical_cable(draw: st.DrawFn) -> cables.CableProperties:
    return cables.cable_properties(
        diameter=draw(_finite(0.003, 0.08)),
        modulus=draw(_finite(1e9, 2.1e11)),
        density=draw(_finite(1100.0, 8000.0)),
        rho_water=draw(_finite(1000.0, 1030.0)),
        added_mass_coefficient=draw(_finite(0.0, 1.5)),
    )


@settings(max_examples=50, **SETTINGS)
@given(
    cable=physical_cable(),
    length=_finite(10.0, 8000.0),
    end_mass=st.one_of(st.just(0.0), _finite(1.0, 1e5)),
    n_modes=st.integers(2, 12),
)
def test_cable_modes_increase_with_mode_number(cable, length, end_mass, n_modes) -> None:
    w_ax = cables.axial_natural_frequencies(length, cable, end_mass, n_modes)
    w_lat = cables.lateral_natural_frequencies(length, cable, n_modes)
    for w in (w_ax, w_lat):
        assert w.shape == (n_modes,)
        assert np.all(np.isfinite(w)) and np.all(w > 0)
        assert np.all(np.diff(w) > 0)
    # the axial roots lie one per bracket [(n-1) pi, (n-1/2) pi]
    beta = w_ax * length / cable.axial_wave_speed
    idx = np.arange(n_modes)
    assert np.all(beta >= idx * np.pi - 1e-9) and np.all(beta <= (idx + 0.5) * np.pi + 1e-9)
    # a heavier end mass lowers every axial mode
    heavier = cables.axial_natural_frequencies(length, cable, 2.0 * end_mass + 1.0, n_modes)
    assert np.all(heavier < w_ax)
    # the first n roots are the same whatever the number asked for
    np.testing.assert_allclose(
        cables.axial_natural_frequencies(length, cable, end_mass, 1), w_ax[:1], rtol=1e-12
    )


@settings(max_examples=30, **SETTINGS)
@given(mass_ratio=st.floats(1e-4, 1e3), n_modes=st.integers(1, 10))
def test_axial_eigenvalues_solve_frequency_equation(mass_ratio, n_modes) -> None:
    beta = cables.axial_eigenvalues(mass_ratio, n_modes)
    assert np.all(np.diff(beta) > 0)
    resid = mass_ratio * beta * np.sin(beta) - np.cos(beta)
    assert np.max(np.abs(resid)) < 1e-9 * (1.0 + mass_ratio * np.max(beta))


# ---------------------------------------------------------------------------
# formation graphs and steering
# ---------------------------------------------------------------------------


@settings(max_examples=30, **SETTINGS)
@given(n=st.integers(3, 40))
def test_ring_eigenvalues_closed_form_equals_numpy(n) -> None:
    lap = formation.laplacian(formation.ring_adjacency(n), normalise=True)
    num = np.sort(np.linalg.eigvals(lap).real)
    np.testing.assert_allclose(np.sort(formation.ring_eigenvalues(n)), num, atol=1e-10)


@settings(max_examples=40, **SETTINGS)
@given(
    n=st.integers(2, 7),
    data=st.data(),
    normalise=st.booleans(),
)
def test_laplacian_of_random_digraph(n, data, normalise) -> None:
    """Rows sum to 0; one zero eigenvalue; the rest in the open right half plane
    (normalised: inside the Gershgorin disc |lambda - 1| <= 1)."""
    w = data.draw(st.lists(_finite(0.0, 3.0), min_size=n * n, max_size=n * n))
    adj = np.array(w).reshape(n, n)
    adj[adj < 0.5] = 0.0
    np.fill_diagonal(adj, 0.0)
    adj[np.arange(1, n), np.arange(n - 1)] += 1.0  # a path 0 -> 1 -> ... : a spanning tree
    lap = formation.laplacian(adj, normalise=normalise)
    np.testing.assert_allclose(lap.sum(axis=1), 0.0, atol=1e-12)
    eig = np.linalg.eigvals(lap)
    assert np.sum(np.abs(eig) < 1e-9) == 1
    rest = eig[np.abs(eig) >= 1e-9]
    assert np.all(rest.real > 0.0)
    if normalise:
        assert np.all(np.abs(eig - 1.0) <= 1.0 + 1e-9)
    assert formation.check_laplacian(lap) is not None


@st.composite
def real_pole_plant(draw: st.DrawFn):
    """Random 2x2 A with real eigenvalues, B, C with C B != 0."""
    vals = np.array(draw(st.lists(_finite(-3.0, 3.0), min_size=8, max_size=8)))
    a = vals[:4].reshape(2, 2)
    tr, det = np.trace(a), np.linalg.det(a)
    assume(tr**2 - 4 * det > 1e-3)
    b, c = vals[4:6], vals[6:8]
    assume(abs(c @ b) > 1e-2)
    return a, b, c


@settings(max_examples=60, **SETTINGS)
@given(plant=real_pole_plant())
def test_rate_transfer_factors_equal_ss2tf(plant) -> None:
    a, b, c = plant
    f = steering.rate_transfer_factors(a, b, c)
    num, den = ct.ss2tf(a, b.reshape(2, 1), c.reshape(1, 2), np.zeros((1, 1))).num[0][0], None
    den = ct.ss2tf(a, b.reshape(2, 1), c.reshape(1, 2), np.zeros((1, 1))).den[0][0]
    num = np.trim_zeros(np.asarray(num, float), "f")
    scale = 1.0 + np.max(np.abs(a))
    np.testing.assert_allclose(f.K * np.array([1.0, f.z1]), num, atol=1e-9 * scale**2)
    np.testing.assert_allclose(np.real(np.poly([-f.p1, -f.p2])), den / den[0], atol=1e-8 * scale**2)
    assert abs(f.p1) <= abs(f.p2)


# ---------------------------------------------------------------------------
# determinant Nyquist on repeated imaginary-axis poles in random state coordinates
# ---------------------------------------------------------------------------


def _axis_block(omega: float, jordan: int) -> np.ndarray:
    """A real block whose eigenvalues are +-j omega (or 0), each ``jordan``-fold, in one
    Jordan chain (the worst case for rounding)."""
    if omega == 0.0:
        return np.eye(jordan, k=1)
    rot = np.array([[0.0, omega], [-omega, 0.0]])
    out = np.kron(np.eye(jordan), rot)
    if jordan > 1:
        out += np.kron(np.eye(jordan, k=1), np.eye(2))
    return out


@st.composite
def repeated_axis_loop(draw: st.DrawFn) -> tuple[ct.StateSpace, float]:
    """A SISO or 2x2 loop with repeated poles on the imaginary axis (double integrator,
    double oscillator, two copies of one oscillator), a stable or unstable remainder, in
    random well-conditioned state coordinates T; and a gain lambda."""
    blocks = []
    for _ in range(draw(st.integers(1, 2))):
        omega = draw(st.sampled_from([0.0, 1.0, 2.5]))
        blocks.append(_axis_block(omega, draw(st.integers(1, 2))))
    n_rest = draw(st.integers(0, 2))
    rest = [draw(st.one_of(_finite(-3.0, -0.2), _finite(0.2, 2.0))) for _ in range(n_rest)]
    a = sla.block_diag(*blocks, np.diag(rest)) if rest else sla.block_diag(*blocks)
    n = a.shape[0]
    m = draw(st.sampled_from([1, 2]))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    b, c = rng.normal(size=(n, m)), rng.normal(size=(m, n))
    t = rng.normal(size=(n, n)) + 2.0 * np.eye(n)
    assume(np.linalg.cond(t) < 1e3)
    ti = np.linalg.inv(t)
    sys = ct.ss(t @ a @ ti, t @ b, c @ ti, np.zeros((m, m)))
    lam = draw(st.one_of(_finite(-3.0, -0.05), _finite(0.05, 3.0)))
    return sys, lam


@settings(max_examples=80, **SETTINGS)
@given(case=repeated_axis_loop())
def test_repeated_axis_poles_in_random_coordinates_match_feedback(case) -> None:
    """Z = N + P equals the RHP poles of control.feedback(lam G, I), and stable matches."""
    sys, lam = case
    m = sys.ninputs
    cl = ct.feedback(lam * sys, np.eye(m)).poles()
    assume(np.all(np.abs(cl.real) > 1e-3))
    res = nyquist.det_nyquist(sys, lam)
    event(f"m = {m}, axis poles {res.indent_poles.size}, Z = {_rhp(cl)}")
    assert res.agrees
    assert res.closed_loop_rhp == _rhp(cl)
    assert res.stable == (_rhp(cl) == 0)


@settings(max_examples=40, **SETTINGS)
@given(case=repeated_axis_loop(), imag=_finite(-1.0, 1.0))
def test_repeated_axis_poles_complex_gain_against_eigenvalues(case, imag) -> None:
    """Complex lambda (a directed graph's Laplacian eigenvalue): against eig(A_cl) built
    from the matrices directly, not from the library."""
    sys, lam = case
    lam_c = complex(lam, imag)
    a, b, c = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    cl = np.linalg.eigvals(a - lam_c * b @ c)
    assume(np.all(np.abs(cl.real) > 1e-3))
    res = nyquist.det_nyquist(sys, lam_c)
    assert res.closed_loop_rhp == _rhp(cl)
    assert res.stable == (_rhp(cl) == 0)


@settings(max_examples=30, **SETTINGS)
@given(case=repeated_axis_loop())
def test_closed_loop_pole_on_the_axis_is_never_stable(case) -> None:
    """A pole-zero cancellation on the axis (G times a copy of an axis mode that is not
    controllable) leaves a closed-loop pole on the axis: never reported stable."""
    sys, lam = case
    n = sys.nstates
    a = sla.block_diag(np.asarray(sys.A), np.zeros((1, 1)))
    b = np.vstack([np.asarray(sys.B), np.zeros((1, sys.ninputs))])
    c = np.hstack([np.asarray(sys.C), np.ones((sys.noutputs, 1))])
    res = nyquist.det_nyquist(ct.ss(a, b, c, np.asarray(sys.D)), lam)
    assert n + 1 == res.closed_loop_poles.size
    assert not res.stable and res.on_axis


def test_double_integrator_split_by_rounding_is_one_axis_pole() -> None:
    """A case the hunt found (random seeds, 5x the examples): a double integrator, a double
    oscillator at +-j and a pole at -2.63, in random coordinates (seed 148). Rounding
    splits the integrator pair to +-3.0e-8; a single probe measured only 1.1e-8 of
    uncertainty, so the halves stayed apart, one counted as an open-loop RHP pole with no
    indentation at 0 (P = 1, Z = 3, against 2 closed-loop RHP eigenvalues). Truth: P = 0
    (every axis pole is exactly on the axis by construction) and Z from the eigenvalues
    of A - lam B C in 50 digits."""
    import mpmath as mp

    a = sla.block_diag(_axis_block(0.0, 2), _axis_block(1.0, 2), np.diag([-2.63]))
    rng = np.random.default_rng(148 + 10**6)
    b, c = rng.normal(size=(7, 2)), rng.normal(size=(2, 7))
    t = rng.normal(size=(7, 7)) + 2.0 * np.eye(7)
    ti = np.linalg.inv(t)
    sys = (t @ a @ ti, t @ b, c @ ti, np.zeros((2, 2)))
    lam = 0.35
    with mp.workdps(50):
        acl = mp.matrix((sys[0] - lam * sys[1] @ sys[2]).tolist())
        z = sum(1 for x in mp.eig(acl)[0] if mp.re(x) > 0)
    assert z == 2
    res = nyquist.det_nyquist(sys, lam)
    assert res.open_loop_rhp == 0
    np.testing.assert_allclose(np.sort(res.indent_poles.imag), [-1.0, 0.0, 1.0], atol=1e-6)
    assert (res.count, res.closed_loop_rhp, res.eig_rhp, res.agrees) == (z, z, z, True)


def _jordan_axis_matrix(seed: int) -> tuple[np.ndarray | None, np.ndarray]:
    """Double poles on the axis (at 0, +-j or +-2.5j, one or two of them, each a 2x2 or
    4x4 Jordan block) and up to two real poles, in random coordinates T (cond < 1e3):
    the matrix (None if T is ill-conditioned) and the axis frequencies it must give."""
    rng = np.random.default_rng(seed)
    ws = rng.choice([0.0, 1.0, 2.5], size=rng.integers(1, 3), replace=False)
    rest = list(rng.uniform(-3.0, 2.0, rng.integers(0, 3)))
    a = sla.block_diag(*[_axis_block(float(w), 2) for w in ws], np.diag(rest))
    t = rng.normal(size=a.shape) + 2.0 * np.eye(a.shape[0])
    want = np.sort(np.concatenate([[0.0] if w == 0 else [-w, w] for w in ws]))
    if np.linalg.cond(t) >= 1e3:
        return None, want
    return t @ a @ np.linalg.inv(t), want


def _check_axis_poles(seeds: list[int] | range) -> int:
    checked = 0
    for seed in seeds:
        a, want = _jordan_axis_matrix(seed)
        if a is None:
            continue
        got = nyquist.axis_poles(a).imag
        assert got.size == want.size, (seed, got, want)
        np.testing.assert_allclose(got, want, atol=1e-6, err_msg=f"seed {seed}")
        checked += 1
    return checked


def test_axis_poles_merge_every_repeated_axis_pole_split_by_rounding() -> None:
    """Each double axis pole in random coordinates is one axis pole at its frequency.
    Seeds 86, 91, 547 and 741 are the ones (of 991 realisations) where the single-probe
    error bound left a split pair apart; the slow twin runs 5000 seeds."""
    assert _check_axis_poles([86, 91, 547, 741, *range(40)]) > 40


@pytest.mark.slow
def test_axis_poles_merge_every_repeated_axis_pole_split_by_rounding_5000_seeds() -> None:
    assert _check_axis_poles(range(5000)) > 4900


# lib-arch: delay margins and gain schedules of the formation (issue 14, answers 3 and 5)
# ---------------------------------------------------------------------------


def _polynomial_delay_margin(num: np.ndarray, den: np.ndarray, lam: complex) -> float:
    """Delay margin of 1 + lam e^{-sh} n/d from the crossover polynomial, no grid:
    |lam n(jw)|^2 = |d(jw)|^2 is a real polynomial in w; each real root w (either sign)
    gives h = arg(-1 / (lam G(jw))) / w (mod 2 pi / |w|)."""
    jw = np.poly1d([1j, 0.0])
    n_jw, d_jw = np.poly1d(num)(jw), np.poly1d(den)(jw)
    # for real w, p(w)^* is the polynomial with conjugated coefficients
    poly = abs(lam) ** 2 * n_jw * np.poly1d(np.conj(n_jw.coeffs)) - d_jw * np.poly1d(
        np.conj(d_jw.coeffs)
    )
    best = np.inf
    for w in np.roots(np.real_if_close(poly.coeffs, tol=1e6)):
        if abs(w.imag) > 1e-7 * (1 + abs(w)) or abs(w.real) < 1e-12:
            continue
        w = w.real
        g = lam * np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
        best = min(best, float(np.mod(np.sign(w) * (np.angle(g) - np.pi), 2 * np.pi) / abs(w)))
    return best


@settings(max_examples=60, **SETTINGS)
@given(
    loop=siso_loop(),
    lam=st.one_of(_finite(0.1, 5.0), st.builds(complex, _finite(0.1, 3.0), _finite(-2.0, 2.0))),
    decades=st.integers(-4, 4),
)
def test_delay_margin_equals_the_crossover_polynomial(loop, lam, decades) -> None:
    """delay_margin on loops time-scaled far outside 1e-3 .. 1e3 rad/s, real and complex
    gains, against the roots of the crossover polynomial (and python-control's phase
    margins for a real gain)."""
    num, den, _ = loop
    scale = 10.0**decades
    # G(s / scale): the coefficient of s^k is divided by scale^k
    num_s = num / scale ** np.arange(num.size)[::-1]
    den_s = den / scale ** np.arange(den.size)[::-1]
    d_gain = num_s[0] / den_s[0] if num.size == den.size else 0.0
    # |lam D| >= 1: every positive delay destabilises (a neutral chain of roots), margin 0
    # (test_margins.py); the crossover polynomial knows nothing of it, so it is left out here
    assume(abs(1.0 + lam * d_gain) > 0.1 and abs(lam * d_gain) < 1.0 - 1e-3)
    assume(_clear_of_axis(_siso_closed_loop_roots(num_s, den_s, lam) / scale))
    assume(_rhp(_siso_closed_loop_roots(num_s, den_s, lam)) == 0)
    sys = ct.ss(ct.tf(num_s, den_s))
    got = formation.delay_margin(sys, lam)
    want = _polynomial_delay_margin(num_s, den_s, complex(lam))
    event(f"finite margin: {np.isfinite(want)}")
    if np.isfinite(want):
        assert got == pytest.approx(want, rel=1e-6)
    else:
        assert got == np.inf
    if isinstance(lam, float):
        _, pm, _, _, wc, _ = ct.stability_margins(lam * ct.tf(num_s, den_s), returnall=True)
        h = [np.mod(np.radians(p), 2 * np.pi) / w for p, w in zip(pm, wc, strict=True) if w > 0]
        if h:
            assert got == pytest.approx(min(h), rel=1e-6)


@settings(max_examples=25, **SETTINGS)
@given(rho=_finite(0.6, 20.0), omega=st.sampled_from([-0.2, 0.2, 0.5]))
def test_gain_schedule_matches_a_direct_design(rho, omega) -> None:
    """The scheduled K, T (table + growth) against the LQR designed at the radius itself,
    to the interpolation error of a 0.05 rho_ref table (1 % of the largest entry)."""
    from course_lib import kelly
    from course_lib.formation_sim import GainSchedule, default_rho_grid

    p, _, _ = kelly.load_params("stabiltest")
    table = GainSchedule(p, default_rho_grid(2.0), omega, "thesis")
    i, w = table.locate(np.array([rho]))
    direct = kelly.closed_loop_plant(p, rho, omega)
    for name, want in (("K", direct.K), ("T", direct.T)):
        got = table.at(name, i, w)[0]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-2 * np.abs(want).max())
    assert not table.held


# ---------------------------------------------------------------------------
# lumped cable models and the autopilot's sector interval
# ---------------------------------------------------------------------------


@settings(max_examples=60, **SETTINGS)
@given(n=st.integers(2, 30), seed=st.integers(0, 2**31 - 1))
def test_lumped_frequencies_both_solvers_equal_dense_eigenvalues(n, seed) -> None:
    """A random spring chain (SPD tridiagonal K, diagonal M > 0): both solvers against
    numpy's eigenvalues of M^-1/2 K M^-1/2; a non-symmetric K is refused by both."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(0.5, 5.0, n)
    K = np.diag(k + np.append(k[1:], 0.0)) - np.diag(k[1:], 1) - np.diag(k[1:], -1)
    m = rng.uniform(0.1, 3.0, n)
    M = np.diag(m)
    r = 1 / np.sqrt(m)
    ref = np.sqrt(np.clip(np.linalg.eigvalsh(r[:, None] * K * r[None, :]), 0, None))
    for method in ("dense", "tridiagonal"):
        got = cables.lumped_frequencies(K, M, n, method=method)
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    bad = K.copy()
    bad[0, 1] *= 1.5
    for method in ("dense", "tridiagonal"):
        with pytest.raises(ValueError, match="K must be symmetric"):
            cables.lumped_frequencies(bad, M, 1, method=method)


@settings(max_examples=25, **SETTINGS)
@given(
    a11=_finite(-1.5, -0.2), a22=_finite(-3.0, -0.5), a12=_finite(-1.0, 1.0),
    a21=_finite(-5.0, 5.0), b1=_finite(-0.5, 0.5), b2=_finite(0.5, 2.0),
)  # fmt: skip
def test_sector_gain_interval_edges_are_sector_edges(a11, a22, a12, a21, b1, b2) -> None:
    """Random ships (real or complex sway-yaw poles): each end of the interval is either a
    root of the excess computed from control.feedback's poles or a flagged search limit."""
    A, B = np.array([[a11, a12], [a21, a22]]), np.array([b1, b2])
    P = steering.heading_transfer_function(A, B)
    sector = (0.1, 0.6, 0.5)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", steering.SectorSearchWarning)
            iv = steering.sector_gain_interval(P, 2.0, 6.0, sector, kp_max=20.0)
    except ValueError:
        assume(False)
        return

    def excess(kp: float) -> float:
        poles = ct.feedback(P * steering.pid_controller(kp, 2.0, 6.0), 1).poles()
        _, wn, zeta = steering.sector_check(steering.slow_poles(poles, 3), sector)
        return float(min(np.min(wn - sector[0]), np.min(sector[1] - wn), np.min(zeta - sector[2])))

    event(f"limits: {iv.at_low_limit}, {iv.at_high_limit}")
    assert excess(0.5 * (iv.low + iv.high)) >= -1e-9
    if not iv.at_low_limit:
        assert excess(iv.low * (1 - 1e-4)) < 0 <= excess(iv.low * (1 + 1e-4)) + 1e-9
    if not iv.at_high_limit:
        assert excess(iv.high * (1 + 1e-4)) < 0 <= excess(iv.high * (1 - 1e-4)) + 1e-9
