"""Margins of non-minimal loops: fixed (uncontrollable or unobservable) modes (issue 23).

A fixed mode is an eigenvalue of the closed loop at every gain and delay. The margins
split such modes off (``_crossings.minimal``) and judge them once; these tests check the
answers against closed-loop eigenvalues on gain sweeps computed here, and check that
notebook 08's PI loop (a double integrator, where a rotated realisation once gave
``g* = 0``) keeps its ``g* = 1.588``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from course_lib import _crossings, kelly
from course_lib import formation as fm
from course_lib import formation_stability as fs
from course_lib.answers import expected

Mats = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _max_real(mats: Mats, k: float) -> float:
    """Largest real part of the poles of u = -k y (D = 0 here), written out."""
    a, b, c, _ = mats
    return float(np.max(np.linalg.eigvals(a - k * b @ c).real))


def _sweep_g_star(mats: Mats, gains: np.ndarray) -> float:
    """The first gain of a fine sweep where the closed loop is unstable, refined by
    Brent on the largest real part (inf if stable over the whole sweep)."""
    unstable = np.flatnonzero([_max_real(mats, k) >= 0 for k in gains])
    if unstable.size == 0:
        return np.inf
    i = int(unstable[0])
    if i == 0:
        return 0.0
    return float(
        scipy.optimize.brentq(lambda k: _max_real(mats, k), gains[i - 1], gains[i], xtol=1e-14)
    )


def _similar(mats: Mats, seed: int) -> Mats:
    a, b, c, d = mats
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal(a.shape))
    t = q @ np.diag(10.0 ** rng.uniform(-0.5, 0.5, a.shape[0]))
    ti = np.linalg.inv(t)
    return ti @ a @ t, ti @ b, c @ t, d


def _pi1_loop() -> Mats:
    """Notebook 08's PI loop (Ti = 1): the Kelly vehicle's P(s) (parameter set
    'stabiltest', the thesis's model) times PID(1, 1), states [x, integrators]."""
    params, rho, xidot = kelly.load_params("stabiltest")
    plant = kelly.closed_loop_plant(params, rho, xidot, "thesis").P
    loop = fm.loop_transfer(plant, fm.PID(1.0, 1.0))
    return loop.A, loop.B, loop.C, loop.D


def test_notebook_08_pi_loop_keeps_its_largest_stable_gain() -> None:
    mats = _pi1_loop()
    assert np.sum(np.abs(np.linalg.eigvals(mats[0])) < 1e-12) == 2  # the two integrators
    g_sweep = _sweep_g_star(mats, np.geomspace(1e-4, 1e3, 3000))
    assert g_sweep == pytest.approx(expected("formation", "g_star_PI1"), rel=1e-5)
    assert fs.max_stable_gain(mats) == pytest.approx(g_sweep, rel=1e-7)
    # in random coordinates the integrators' zeros are round-off: the same g*
    for seed in range(3):
        assert fs.max_stable_gain(_similar(mats, seed)) == pytest.approx(g_sweep, rel=1e-6)


def test_notebook_08_pi_loop_with_fixed_modes_added() -> None:
    """The PI loop with a stable uncontrollable mode at -0.5 (seen at the output) and an
    unobservable double mode at -2 (driven by the input), in random coordinates."""
    a, b, c, d = _pi1_loop()
    n = a.shape[0]
    rng = np.random.default_rng(7)
    fixed_u, fixed_o = np.array([[-0.5]]), np.array([[0.0, 1.0], [-4.0, -4.0]])
    big_a = np.zeros((n + 3, n + 3))
    big_a[:n, :n], big_a[n : n + 1, n : n + 1], big_a[n + 1 :, n + 1 :] = a, fixed_u, fixed_o
    big_a[:n, n] = rng.standard_normal(n)  # the uncontrollable mode drives the plant
    big_a[n + 1 :, :n] = rng.standard_normal((2, n))  # the plant drives the unobservable one
    big_b = np.vstack([b, np.zeros((1, 2)), rng.standard_normal((2, 2))])
    big_c = np.hstack([c, rng.standard_normal((2, 1)), np.zeros((2, 2))])
    aug = _similar((big_a, big_b, big_c, d), 3)
    g_sweep = _sweep_g_star(aug, np.geomspace(1e-4, 1e3, 3000))
    assert g_sweep == pytest.approx(expected("formation", "g_star_PI1"), rel=1e-5)
    assert fs.max_stable_gain(aug) == pytest.approx(g_sweep, rel=1e-6)
    assert fs.delay_margin(aug, 1.0) == pytest.approx(fs.delay_margin(_pi1_loop(), 1.0), rel=1e-8)


def _four_copies() -> Mats:
    """Four identical modes s / (s + 1)^2 in parallel: G = 2 s / (s + 1)^2, six of the
    eight states uncontrollable (a repeated, defective fixed pole at -1)."""
    blk = np.array([[0.0, 1.0], [-1.0, -2.0]])
    a = np.kron(np.eye(4), blk)
    b, c = np.tile([[0.0], [1.0]], (4, 1)), np.tile([[0.0, 0.5]], (1, 4))
    return a, b, c, np.zeros((1, 1))


def test_repeated_uncontrollable_poles_do_not_fake_a_crossing() -> None:
    """Closed loop s^2 + (2 + 2k) s + 1 times (s + 1)^6: stable for every k > 0."""
    mats = _four_copies()
    gains = np.geomspace(1e-6, 1e6, 49)
    for seed in range(4):
        similar = _similar(mats, seed)
        assert all(_max_real(similar, k) < 0 for k in gains)  # the truth, on a sweep
        assert fs.max_stable_gain(similar) == np.inf
        assert fs.delay_margin(similar, 3.0) == pytest.approx(fs.delay_margin(mats, 3.0))
    assert fs.max_stable_gain(mats) == np.inf
    # the crossing of |3 G(jw)| = 1, from the minimal part 2 s / (s + 1)^2 by hand:
    # 6 w = 1 + w^2 at w = 3 -+ 2 sqrt 2, phase of G there pi/2 - 2 atan(w)
    w = 3 + 2 * np.sqrt(2)
    want = min(
        (np.mod(np.pi / 2 - 2 * np.arctan(x) - np.pi, 2 * np.pi)) / x
        for x in (w, 3 - 2 * np.sqrt(2))
    )
    assert fs.delay_margin(mats, 3.0) == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("where", ["uncontrollable", "unobservable"])
def test_an_unstable_fixed_mode_gives_zero(where: str) -> None:
    """A mode at +1 that the input cannot reach (or the output cannot see) is unstable at
    every gain: g* = 0 and no delay margin, whatever the stable part does."""
    a = np.diag([-1.0, 1.0])
    b, c = np.array([[1.0], [0.0]]), np.array([[1.0, 1.0]])
    if where == "unobservable":
        b, c = np.array([[1.0], [1.0]]), np.array([[1.0, 0.0]])
    mats = _similar((a, b, c, np.zeros((1, 1))), 5)
    assert all(_max_real(mats, k) > 0.5 for k in np.geomspace(1e-6, 1e6, 25))
    assert fs.max_stable_gain(mats) == 0.0
    assert fs.delay_margin(mats, 1.0) == 0.0


def test_an_uncontrollable_integrator_gives_zero() -> None:
    """An uncontrollable pole at exactly 0 stays there at every gain: never asymptotically
    stable, so g* = 0 (in random coordinates it is +-1e-16, judged within round-off)."""
    a, b = np.diag([-1.0, 0.0]), np.array([[1.0], [0.0]])
    mats = (a, b, np.array([[1.0, 1.0]]), np.zeros((1, 1)))
    assert fs.max_stable_gain(mats) == 0.0
    assert fs.max_stable_gain(_similar(mats, 2)) == 0.0


def test_a_reduction_that_changes_the_response_is_refused() -> None:
    """Unbalanced on purpose (B ~ 1e-16, C ~ 1e16 on the second mode), the staircase's
    rank test calls everything uncontrollable; the check on G refuses that reduction."""
    a = np.diag([-1.0, -2.0])
    mats = (a, np.array([[1.0], [1e-16]]), np.array([[1.0, 1e16]]), np.zeros((1, 1)))
    reduced, fixed = _crossings.minimal(mats)
    assert fixed.size == 0 and reduced is mats
    # a near cancellation (zero 1e-6 from a pole) is kept too: it is part of G
    # (1e-6 / (s + 1) + (1 - 1e-6) / (s + 2) = (s + 1 + 1e-6) / ((s + 1) (s + 2)))
    g = (a, np.array([[1.0], [1.0]]), np.array([[1e-6, 1.0 - 1e-6]]), np.zeros((1, 1)))
    assert _crossings.minimal(g)[0][0].shape == (2, 2)


def test_nothing_to_remove_leaves_the_realisation_as_it_is() -> None:
    mats = _pi1_loop()
    reduced, fixed = _crossings.minimal(mats)
    assert reduced is mats and fixed.size == 0
