"""The eigenvalue round-off bound ``nyquist_poles.eig_uncertain`` against independent methods.

The one bound the Nyquist test and the margins of ``formation_stability`` judge poles by
must cover the true error of every eigenvalue on any valid input, and must not be
absurdly loose. "True" is independent of LAPACK: the eigenvalues of the same float matrix
by ``mpmath.eig`` at 60 digits, or sympy's exact roots of the characteristic polynomial
of an integer matrix. The families: random dense matrices, companion (transfer-function)
realisations with lightly damped poles, modal forms with a near-multiple pole, a
defective (Jordan) pole and lightly damped pairs in random coordinates, and the same with
the states scaled by up to 1e6; draws are seeded (aggregate statistics are asserted, so
the draws are a fixed sample, not hypothesis examples).
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import scipy.optimize
import sympy

from course_lib import nyquist_poles as npo

EPS = np.finfo(float).eps
# draws a family in make test, and in its costlier twin (make test-slow): each draw is
# one mpmath eigenvalue solve at 60 digits, about 0.16 s of CPU for a 9 x 9 matrix
DRAWS = 12
DRAWS_SLOW = 150
FAMILIES = ("dense", "companion", "modal", "scaled")


def _true_eig(a: np.ndarray) -> np.ndarray:
    """The eigenvalues of the float matrix ``a`` by mpmath at 60 digits."""
    with mpmath.workdps(60):
        ev = mpmath.eig(mpmath.matrix(a.tolist()), left=False, right=False)
        return np.array([complex(x) for x in ev])


def _errors(eig: np.ndarray, true: np.ndarray) -> np.ndarray:
    """|eig - true|, the two paired one to one by least total distance."""
    dist = np.abs(eig[:, None] - true[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(dist)
    out = np.empty(eig.size)
    out[rows] = dist[rows, cols]
    return out


def _companion(roots: np.ndarray) -> np.ndarray:
    """The (controllable) companion matrix of the monic polynomial with these roots."""
    coeffs = np.real(np.poly(roots))
    n = roots.size
    a = np.zeros((n, n))
    a[0] = -coeffs[1:]
    a[1:, :-1] = np.eye(n - 1)
    return a


def _damped(rng: np.random.Generator, k: int) -> np.ndarray:
    """k lightly damped pole pairs (damping 1e-4 to 1e-1, 0.5 to 20 rad/s)."""
    w, z = rng.uniform(0.5, 20.0, k), 10.0 ** rng.uniform(-4, -1, k)
    p = -z * w + 1j * w * np.sqrt(1 - z**2)
    return np.concatenate([p, p.conj()])


def _modal(rng: np.random.Generator, n: int) -> np.ndarray:
    """A modal form in random coordinates (a similarity of condition 1e2 - 1e3): a pole
    p, p (1 + 1e-9..1e-5) and p again (near-multiple, three-fold), a 2 x 2 Jordan block,
    lightly damped pairs."""
    d = np.zeros((n, n))
    p = -rng.uniform(0.1, 3.0)
    d[0, 0], d[1, 1], d[2, 2] = p, p * (1 + 10.0 ** rng.uniform(-9, -5)), p
    d[3, 3] = d[4, 4] = -rng.uniform(0.1, 3.0)
    d[3, 4] = 1.0
    for i in range(5, n - 1, 2):
        w, z = rng.uniform(0.5, 10.0), 10.0 ** rng.uniform(-5, -2)
        d[i : i + 2, i : i + 2] = [[-z * w, w], [-w, -z * w]]
    if n % 2 == 0:
        d[n - 1, n - 1] = -rng.uniform(0.1, 3.0)
    q1, _ = np.linalg.qr(rng.standard_normal((n, n)))
    q2, _ = np.linalg.qr(rng.standard_normal((n, n)))
    t = q1 @ np.diag(10.0 ** rng.uniform(-1.5, 1.5, n)) @ q2
    return np.linalg.solve(t, d @ t)


def _draw(family: str, seed: int) -> np.ndarray:
    rng = np.random.default_rng((seed, FAMILIES.index(family)))
    n = int(rng.integers(6, 10))
    if family == "dense":
        return rng.standard_normal((n, n))
    if family == "companion":
        roots = _damped(rng, n // 2)
        return _companion(np.append(roots, -rng.uniform(0.1, 5.0)) if n % 2 else roots)
    a = _modal(rng, n)
    if family == "scaled":
        s = 10.0 ** rng.uniform(-6, 6, n)
        a = a / s[:, None] * s[None, :]
    return a


def _ratios(family: str, seeds: range) -> tuple[int, int, np.ndarray]:
    """Over the draws: eigenvalues whose true error exceeds the bound, eigenvalues, and
    bound / error where the error is above eps ||A||_F (balanced)."""
    missed, total, ratios = 0, 0, []
    for seed in seeds:
        a = _draw(family, seed)
        eig, err = npo.eig_uncertain(a)
        true_err = _errors(eig, _true_eig(a))
        missed += int(np.sum(true_err > err))
        total += eig.size
        nrm = float(np.linalg.norm(npo._balance_stack(a[None])[0]))
        big = true_err > EPS * nrm
        ratios.extend((err[big] / true_err[big]).tolist())
    return missed, total, np.array(ratios)


def _assert_covers_and_not_loose(family: str, seeds: range) -> None:
    missed, total, ratios = _ratios(family, seeds)
    assert missed == 0, f"{missed} of {total} eigenvalues outside their bound"
    assert ratios.size > total // 4  # the looseness is measured on most of them
    assert 3.0 <= np.median(ratios) <= 100.0
    assert np.quantile(ratios, 0.99) <= 1e4
    assert ratios.min() >= 1.0


@pytest.mark.parametrize("family", FAMILIES)
def test_the_bound_covers_the_mpmath_error_and_is_not_loose(family: str) -> None:
    """Every eigenvalue within its bound of its 60-digit value; the bound a median
    3 - 100 and (99 %) at most 1e4 times the error, where the error exceeds
    eps ||A||. (Single outliers are looser: a defective pair whose split LAPACK happened
    to get right to 1e-10 while its sensitivity is 1e-5 gave 1.1e5 in 150 draws.)"""
    _assert_covers_and_not_loose(family, range(DRAWS))


@pytest.mark.slow
@pytest.mark.parametrize("family", FAMILIES)
def test_the_bound_covers_the_mpmath_error_over_many_draws(family: str) -> None:
    """The test above's costlier twin: 150 further draws a family."""
    _assert_covers_and_not_loose(family, range(DRAWS, DRAWS + DRAWS_SLOW))


def test_without_the_safety_factor_the_bound_misses(monkeypatch: pytest.MonkeyPatch) -> None:
    """The test above can fail: the movement scaled back to eps but not multiplied by
    EIG_SAFETY leaves true errors outside."""
    monkeypatch.setattr(npo, "EIG_SAFETY", 1.0)
    missed = sum(_ratios(family, range(10))[0] for family in ("companion", "modal"))
    assert missed > 0


def _exact_roots(a: np.ndarray) -> np.ndarray:
    """The roots of the characteristic polynomial of an integer matrix: sympy's exact
    factorisation over the integers (so each multiplicity is exact), each irreducible
    factor's simple roots to 30 digits (``nroots``; ``all_roots``' exact root isolation
    gives the same values at 1-3 s of CPU a quartic)."""
    s = sympy.symbols("s")
    poly = sympy.Matrix(a.astype(int).tolist()).charpoly(s)
    roots = []
    for factor, mult in sympy.factor_list(poly)[1]:
        roots += [complex(r) for r in factor.nroots(n=30, maxsteps=200)] * mult
    return np.array(roots)


def test_without_cluster_scaling_a_defective_pole_is_missed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A k-fold cluster responds as size^(1/k): scaling its movement back linearly (as a
    simple eigenvalue's) under-covers it by 16^(1 - 1/k): the six-fold root of (s + 1)^6
    (and 2 of 297 eigenvalues of the scaled family) fall outside."""
    a = _companion(-np.ones(6))
    exact = _exact_roots(a)
    eig, err = npo.eig_uncertain(a)
    assert np.all(_errors(eig, exact) <= err)
    monkeypatch.setattr(
        npo, "connected_components", lambda g, directed: (len(g), np.arange(len(g)))
    )
    eig, err = npo.eig_uncertain(a)
    assert np.any(_errors(eig, exact) > err)


@pytest.mark.parametrize(
    "roots",
    [[-1, -1, -1, -2], [-1, -1, -3, -3], [0, 0, -1, -4], [-2, -2, -2, -2, -1], [-1] * 6],
)
def test_integer_companion_matrices_against_sympy_exact_roots(roots: list[int]) -> None:
    """Repeated integer roots (triple, two doubles, a double integrator, four-fold): the
    companion matrix is exact in floats, its eigenvalues are sympy's exact roots."""
    a = _companion(np.array(roots, dtype=float))
    exact = _exact_roots(a)
    eig, err = npo.eig_uncertain(a)
    true_err = _errors(eig, exact)
    assert np.all(true_err <= err)
    # a k-fold root is split by about eps^(1/k) ||A|| (here LAPACK may even get it
    # exactly): the bound is of that order, not looser
    k = max(roots.count(r) for r in roots)
    scale = float(np.linalg.norm(npo._balance_stack(a[None])[0]))
    assert np.max(err) <= 100.0 * scale * EPS ** (1.0 / k)


def test_random_integer_matrices_against_sympy_exact_roots() -> None:
    rng = np.random.default_rng(3)
    for _ in range(15):
        a = rng.integers(-3, 4, size=(4, 4)).astype(float)
        eig, err = npo.eig_uncertain(a)
        assert np.all(_errors(eig, _exact_roots(a)) <= err)


def test_a_stack_is_each_matrix_alone() -> None:
    """Vectorised over a stack (as the Nyquist test calls it): the same eigenvalues and
    bounds as one matrix at a time, real and complex."""
    mats = [_draw(f, 0)[:6, :6] for f in FAMILIES]
    for stack in (np.stack(mats), np.stack(mats) * (1 + 0.5j)):
        eig, err = npo.eig_uncertain(stack)
        assert eig.shape == err.shape == (4, 6)
        for i, m in enumerate(stack):
            e1, u1 = npo.eig_uncertain(m)
            np.testing.assert_array_equal(e1, eig[i])
            np.testing.assert_array_equal(u1, err[i])


def test_similar_and_scaled_realisations_agree_within_their_bounds() -> None:
    """The eigenvalues of one system in random coordinates and with scaled states are
    each within the sum of the two bounds of those of its modal form (well conditioned,
    its bounds near eps)."""
    rng = np.random.default_rng(11)
    d = np.diag([-1.0, -2.0, -0.5, -3.0])
    d[1, 0] = 0.3
    base, base_err = npo.eig_uncertain(d)
    for _ in range(20):
        t = rng.standard_normal((4, 4)) @ np.diag(10.0 ** rng.uniform(-4, 4, 4))
        a = np.linalg.solve(t, d @ t)
        eig, err = npo.eig_uncertain(a)
        true_err = _errors(eig, _true_eig(a))
        assert np.all(true_err <= err)
        # the similarity itself is rounded: compare against the float matrix's own values
        assert np.all(_errors(_true_eig(a), base) <= 1e-6 * np.linalg.cond(t))


def test_pencil_poles_cover_the_mpmath_closed_loop_poles() -> None:
    """The closed-loop poles of a high-gain loop from the pencil (which never forms
    k B C) lie within their bounds of the 60-digit eigenvalues of A - k B C."""
    rng = np.random.default_rng(5)
    for _ in range(10):
        n, m = 5, 2
        a, b, c = (
            rng.standard_normal((n, n)),
            rng.standard_normal((n, m)),
            rng.standard_normal((m, n)),
        )
        k = 10.0 ** rng.uniform(0, 6)
        poles, err = npo._pencil_poles((a, b, c, np.zeros((m, m))), k)
        with mpmath.workdps(60):
            acl = mpmath.matrix(a.tolist()) - k * mpmath.matrix(b.tolist()) * mpmath.matrix(
                c.tolist()
            )
            true = np.array([complex(x) for x in mpmath.eig(acl, left=False, right=False)])
        assert np.all(_errors(poles, true) <= err)


def test_empty_matrix() -> None:
    eig, err = npo.eig_uncertain(np.zeros((0, 0)))
    assert eig.shape == err.shape == (0,)
