"""Delay margins and largest stable gains (issue 23, items 2, 3 and 5): the wrong answers
of round 2 as regression tests, then metamorphic property tests, each answer checked
against closed-loop roots computed here (Padé delays, eigenvalues), not by the library."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck

from course_lib import formation_stability as fs

SETTINGS = dict(
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


# ---- independent closed-loop roots ----------------------------------------------------


def _series(g1: tuple, g2: tuple) -> tuple:
    """(A, B, C, D) of g2 after g1 (y = g2 g1 u), shapes compatible."""
    a1, b1, c1, d1 = g1
    a2, b2, c2, d2 = g2
    a = np.block([[a1, np.zeros((a1.shape[0], a2.shape[0]))], [b2 @ c1, a2]])
    return a, np.vstack([b1, b2 @ d1]), np.hstack([d2 @ c1, c2]), d2 @ d1


def _closed_loop_max_real(mats: tuple, lam: complex) -> float:
    """Largest real part of the poles of u = -lam y, written out here."""
    a, b, c, d = (np.asarray(x, dtype=complex) for x in mats)
    gain = np.linalg.solve(np.eye(d.shape[0]) + lam * d, c)
    return float(np.max(np.linalg.eigvals(a - lam * b @ gain).real))


def _pade_mats(h: float, order: int, m: int) -> tuple:
    """A Padé approximant of e^{-sh} on each of m channels."""
    num, den = ct.pade(h, order)
    p = ct.ss(ct.tf(num, den))
    eye = np.eye(m)
    return (np.kron(eye, p.A), np.kron(eye, p.B), np.kron(eye, p.C), np.kron(eye, p.D))


def _rhp_with_delay(mats: tuple, lam: complex, h: float, order: int = 10) -> int:
    """Right-half-plane roots of det[I + lam e^{-sh} G(s)], e^{-sh} by a Padé approximant."""
    delayed = _series(mats, _pade_mats(h, order, np.shape(mats[1])[1]))
    a, b, c, d = (np.asarray(x, dtype=complex) for x in delayed)
    gain = np.linalg.solve(np.eye(d.shape[0]) + lam * d, c)
    poles = np.linalg.eigvals(a - lam * b @ gain)
    return int(np.sum(poles.real > 0))


def _mats(sys: ct.StateSpace) -> tuple:
    return sys.A, sys.B, sys.C, sys.D


# ---- the wrong answers of round 2 -----------------------------------------------------


def test_feedthrough_above_one_gives_a_zero_delay_margin() -> None:
    """(2s + 1)/(s + 3): lam D = 2, stable without delay (root -4/3), unstable with any."""
    g = ct.ss(ct.tf([2.0, 1.0], [1.0, 3.0]))
    assert _closed_loop_max_real(_mats(g), 1.0) < 0
    assert fs.delay_margin(g, 1.0) == 0.0
    for h in (1e-3, 1e-2, 0.1):  # the chain of roots Re s = ln 2 / h of the exact loop
        assert _rhp_with_delay(_mats(g), 1.0, h, order=6) > 0


def test_feedthrough_of_exactly_one_counts_as_no_margin() -> None:
    g = ct.ss(ct.tf([1.0, 1.0], [1.0, 3.0]))  # |lam D| = 1: roots accumulate on the axis
    assert fs.delay_margin(g, 1.0) == 0.0
    assert fs.delay_margin(g, 0.999) > 0  # just below 1: a finite margin or inf
    assert fs.delay_margin(g, -1j) == 0.0  # the modulus counts, not the phase


def _narrow_resonance(gain: float = 3e-4, zeta: float = 1e-4, w0: float = 10.0) -> ct.StateSpace:
    return ct.ss(ct.tf([gain, 0.0], [1.0, 1.0]) * ct.tf([w0**2], [1.0, 2 * zeta * w0, w0**2]))


def test_a_narrow_resonance_crossing_is_not_stepped_over() -> None:
    """|L| > 1 only in a band of relative width ~1e-4 around 10 rad/s (the grid of round 2
    stepped 1.2 % and answered inf); Padé roots just below and above the margin agree."""
    g = _narrow_resonance()
    h = fs.delay_margin(g, 1.0)
    assert np.isfinite(h) and 0.01 < h < 0.2
    assert _rhp_with_delay(_mats(g), 1.0, h * (1 - 1e-4)) == 0
    assert _rhp_with_delay(_mats(g), 1.0, h * (1 + 1e-4)) > 0
    w = np.linspace(9.99, 10.01, 200_001)  # a dense sweep sees the band
    s = 1j * w
    mag = np.abs(3e-4 * s / (s + 1) * 100 / (s**2 + 2e-3 * s + 100))
    assert mag.max() > 1 > mag[0]
    assert np.ptp(w[mag > 1]) < 0.01  # narrower than one step of a 200-per-decade grid


def test_largest_stable_gain_of_a_plant_with_a_large_dc_gain() -> None:
    """1e6 / (s + 1)^3: Routh bound k < 8e-6 (round 2 answered 0)."""
    g = ct.ss(ct.tf([1e6], [1.0, 3.0, 3.0, 1.0]))
    got = fs.max_stable_gain(g)
    assert got == pytest.approx(8e-6, rel=1e-9)
    assert _closed_loop_max_real(_mats(g), got * (1 - 1e-6)) < 0
    assert _closed_loop_max_real(_mats(g), got * (1 + 1e-6)) > 0


def test_largest_stable_gain_of_a_tiny_dc_gain_and_of_an_unstable_start() -> None:
    g = ct.ss(ct.tf([1e-7], [1.0, 3.0, 3.0, 1.0]))
    assert fs.max_stable_gain(g) == pytest.approx(8e7, rel=1e-9)
    assert fs.max_stable_gain(g, g_max=1e7) == np.inf  # stable up to the given bound
    unstable = ct.ss(ct.tf([1.0], [1.0, -1.0]))  # 1/(s - 1): stable only for k > 1
    assert fs.max_stable_gain(unstable) == 0.0
    nmp = ct.ss(ct.tf([-1.0, 1.0], [1.0, 2.0, 1.0]))  # (1 - s)/(s + 1)^2: k < 2 ... Routh
    assert fs.max_stable_gain(nmp) == pytest.approx(2.0, rel=1e-9)


def test_a_pole_through_infinity_is_a_gain_crossing() -> None:
    """Closed-loop characteristic polynomials by hand: (s - 2)/(s + 1) gives
    s (1 + k) + 1 - 2 k (a root through 0 at k = 1/2); (-s - 3)/(s + 1) gives
    s (1 - k) + 1 - 3 k (through 0 at k = 1/3); (-s + 1/2)/(s + 1) gives s (1 - k) + 1 + k/2,
    whose root leaves through infinity at k = 1 (1 + k D = 0), not through the axis."""
    g = ct.ss(ct.tf([1.0, -2.0], [1.0, 1.0]))
    assert fs.max_stable_gain(g) == pytest.approx(0.5, rel=1e-9)
    g2 = ct.ss(ct.tf([-1.0, -3.0], [1.0, 1.0]))  # s (1 - k) + (1 - 3 k): k < 1/3
    assert fs.max_stable_gain(g2) == pytest.approx(1 / 3, rel=1e-9)
    g3 = ct.ss(ct.tf([-1.0, 0.5], [1.0, 1.0]))  # s (1 - k) + (1 + k/2): stable for k < 1
    assert fs.max_stable_gain(g3) == pytest.approx(1.0, rel=1e-6)
