"""The loop answers do not depend on the realisation (the project standard: right on any
valid input, tested on random systems against independent methods).

Random stable and unstable SISO plants (modal form, order up to 5) and coupled 2 x 2
MIMO plants, some with fixed (uncontrollable or unobservable) modes added, are handed
to course_lib in other realisations of the same loop:

* ``(T A T^-1, T B S_in, S_out C T^-1, S_out D S_in)`` with a random well-conditioned T
  (orthogonal times a diagonal over one decade), a diagonal T over 1e-8 .. 1e8, and
  diagonal channel scalings S over 1e-100 .. 1e100 (``S_in = S_out^-1`` for the loop
  answers, which a similarity of G leaves unchanged; any two for ``minimal``'s order);
* the loop beside another channel of any scale (1e-100 .. 1e100): a positive-real
  channel (stable at every gain) or one whose response is exactly 0 (cancelling
  residues), which leaves every loop answer as it is;
* the whole loop times c, which divides the largest stable gain by c.

Each must give the same largest stable gain (``max_stable_gain``), minimal order
(``_crossings.minimal``), delay margin and unit-gain crossings (``_crossings``), and
Nyquist count and closed-loop pole count (``det_nyquist``), or refuse clearly
(``UnresolvedLoop``, or a ``NyquistAccuracyWarning``): never a different number. The
references are independent of every realisation: the closed-loop characteristic
polynomial ``den (1 + k d) + k num`` in exact rational arithmetic from the modal
form's float entries, its roots by mpmath at 50 digits (SISO), and mpmath's
eigenvalues of the modal closed-loop matrix at 40 digits (MIMO).
"""

from __future__ import annotations

import warnings
from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest
import scipy.linalg
import sympy
from hypothesis import event, given, settings
from hypothesis import strategies as st

from course_lib import _crossings
from course_lib import formation_stability as fs
from course_lib import nyquist as ny

# the hypothesis settings (derandomized, no shrinking) and strategies of the margins' tests
from tests.unit.test_margins_properties import SETTINGS, Mats, _log_uniform

Poly = list[Fraction]  # coefficients, highest power first


# ---- plants and their exact transfer functions ------------------------------------


@st.composite
def siso_plant(draw: st.DrawFn, max_order: int = 5) -> Mats:
    """A real SISO plant in modal form: real poles r / (s - p) and pairs
    (c0 + c1 s) / (s^2 + p s + q), stable or (some draws) with unstable poles."""
    unstable = draw(st.booleans())
    n_pairs = draw(st.integers(0, max_order // 2))
    n_real = draw(st.integers(1 if n_pairs == 0 else 0, max_order - 2 * n_pairs))
    blocks, bs, cs = [], [], []
    for _ in range(n_real):
        p = -draw(_log_uniform(0.1, 10.0)) * (draw(st.sampled_from([1, 1, -1])) if unstable else 1)
        blocks.append(np.array([[p]]))
        bs.append([1.0])
        cs.append([draw(_log_uniform(0.1, 10.0)) * draw(st.sampled_from([1, -1]))])
    for _ in range(n_pairs):
        w0, zeta = draw(_log_uniform(0.3, 5.0)), draw(_log_uniform(0.02, 0.8))
        if unstable and draw(st.booleans()):
            zeta = -zeta
        blocks.append(np.array([[0.0, 1.0], [-(w0**2), -2 * zeta * w0]]))
        bs.append([0.0, 1.0])
        cs.append([draw(st.floats(-3, 3)), draw(_log_uniform(0.1, 3.0))])
    a = scipy.linalg.block_diag(*blocks)
    b, c = np.concatenate(bs)[:, None], np.concatenate(cs)[None, :]
    d = np.array([[draw(st.sampled_from([0.0, 0.0, 0.2, -0.3]))]])
    return a, b, c, d


def _padd(p: Poly, q: Poly) -> Poly:
    n = max(len(p), len(q))
    p, q = [Fraction(0)] * (n - len(p)) + p, [Fraction(0)] * (n - len(q)) + q
    return [x + y for x, y in zip(p, q, strict=True)]


def _pmul(p: Poly, q: Poly) -> Poly:
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, x in enumerate(p):
        for j, y in enumerate(q):
            out[i + j] += x * y
    return out


def _exact_tf(mats: Mats) -> tuple[Poly, Poly, Fraction]:
    """num, den and d of a modal plant of :func:`siso_plant`, exactly from its floats."""
    a, b, c, d = mats
    parts: list[tuple[Poly, Poly]] = []
    i = 0
    while i < a.shape[0]:
        if i + 1 < a.shape[0] and a[i, i + 1] != 0:  # [[0, 1], [-q, -p]], B = [0, 1]
            q, p = Fraction(-a[i + 1, i]), Fraction(-a[i + 1, i + 1])
            parts.append(([Fraction(c[0, i + 1]), Fraction(c[0, i])], [Fraction(1), p, q]))
            i += 2
        else:
            parts.append(
                ([Fraction(c[0, i]) * Fraction(b[i, 0])], [Fraction(1), -Fraction(a[i, i])])
            )
            i += 1
    num, den = [Fraction(0)], [Fraction(1)]
    for pn, pd in parts:
        num, den = _padd(_pmul(num, pd), _pmul(pn, den)), _pmul(den, pd)
    return num, den, Fraction(d[0, 0])


def _exact_rhp(mats: Mats, k: float) -> int | None:
    """Closed-loop roots of ``u = -k y`` in the open right half plane, from the exact
    characteristic polynomial ``den (1 + k d) + k num`` (mpmath, 50 digits); None when a
    root is within 1e-12 of its magnitude (plus 1e-30) of the axis (ill-posed)."""
    num, den, d = _exact_tf(mats)
    kk = Fraction(k)
    poly = _padd([x * (1 + kk * d) for x in den], [kk * x for x in num])
    with mp.workdps(50):
        roots = mp.polyroots([mp.mpf(x.numerator) / x.denominator for x in poly],
                             maxsteps=400, extraprec=400)  # fmt: skip
        roots = [complex(r) for r in (roots if isinstance(roots, list) else [roots])]
    if any(abs(r.real) <= 1e-12 * abs(r) + 1e-30 for r in roots):
        return None
    return sum(r.real > 0 for r in roots)


def _mp_rhp(mats: Mats, k: float) -> int | None:
    """RHP eigenvalues of the closed-loop matrix ``A - k B (I + k D)^-1 C`` at 40 digits
    (mpmath): an independent reference for a small MIMO loop; None near the axis."""
    a, b, c, d = mats
    with mp.workdps(40):
        am, bm, cm, dm = (mp.matrix(x.tolist()) for x in (a, b, c, d))
        core = mp.eye(d.shape[0]) + k * dm
        acl = am - k * bm * (core**-1 * cm)
        eig = [complex(x) for x in mp.eig(acl, left=False, right=False)]
    if any(abs(z.real) <= 1e-12 * abs(z) + 1e-30 for z in eig):
        return None
    return sum(z.real > 0 for z in eig)


@st.composite
def mimo_plant(draw: st.DrawFn) -> Mats:
    """A coupled 2 x 2 loop: two SISO plants side by side, the input matrix perturbed
    (one connected loop, not two)."""
    m1, m2 = draw(siso_plant(max_order=3)), draw(siso_plant(max_order=3))
    diag = tuple(scipy.linalg.block_diag(x, y) for x, y in zip(m1, m2, strict=True))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    b = diag[1] + 0.3 * rng.standard_normal(diag[1].shape)
    return diag[0], b, diag[2], diag[3]


def _exact_order(mats: Mats) -> int:
    """The minimal order of the float plant, exactly: the rank of ``O K`` (observability
    times controllability matrix) in rational arithmetic (sympy)."""
    a, b, c, _ = (sympy.Matrix([[sympy.Rational(Fraction(x)) for x in row] for row in m])
                  for m in (mats[0], mats[1], mats[2], mats[3]))  # fmt: skip
    n = a.shape[0]
    k = sympy.Matrix.hstack(*[a**i * b for i in range(n)])
    o = sympy.Matrix.vstack(*[c * a**i for i in range(n)])
    return int((o * k).rank())


def _with_fixed(mats: Mats, seed: int, unstable: bool) -> Mats:
    """The loop with one uncontrollable and one unobservable mode (at -0.7 and -1.3, or
    +0.7 for ``unstable``), coupled to the plant (Kalman form): G is unchanged."""
    a, b, c, d = mats
    rng = np.random.default_rng(seed)
    n, m = b.shape
    big = scipy.linalg.block_diag(a, [[0.7 if unstable else -0.7]], [[-1.3]])
    big[:n, n] = rng.standard_normal(n)  # the uncontrollable mode drives the plant
    big[n + 1, : n + 1] = rng.standard_normal(n + 1)  # the unobservable one is driven
    bb = np.vstack([b, np.zeros((1, m)), rng.standard_normal((1, m))])
    cc = np.hstack([c, rng.standard_normal((m, 1)), np.zeros((m, 1))])
    return big, bb, cc, d


# ---- the realisations ---------------------------------------------------------------


def _transformed(mats: Mats, t: np.ndarray, s_in: np.ndarray, s_out: np.ndarray) -> Mats:
    """``(T A T^-1, T B S_in, S_out C T^-1, S_out D S_in)`` (S diagonal, as vectors)."""
    a, b, c, d = mats
    ti = np.linalg.inv(t)
    return (
        t @ a @ ti,
        t @ b * s_in[None],
        s_out[:, None] * (c @ ti),
        s_out[:, None] * d * s_in[None],
    )


def _dense_t(n: int, rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return q @ np.diag(10.0 ** rng.uniform(-0.5, 0.5, n))


def _realisations(mats: Mats, seed: int) -> dict[str, Mats]:
    """Other realisations of the same loop (G -> S^-1 G S: the same loop answers)."""
    rng = np.random.default_rng(seed)
    n, m = mats[1].shape
    s = 10.0 ** rng.uniform(-100, 100, m)
    wide = 10.0 ** rng.uniform(-8, 8, n)
    return {
        "dense T": _transformed(mats, _dense_t(n, rng), np.ones(m), np.ones(m)),
        "diagonal T 1e-8..1e8": _transformed(mats, np.diag(wide), np.ones(m), np.ones(m)),
        "channels scaled S^-1 G S": _transformed(mats, np.eye(n), s, 1.0 / s),
        "dense T and S^-1 G S": _transformed(mats, _dense_t(n, rng), s, 1.0 / s),
    }


def _beside(mats: Mats, other: Mats) -> Mats:
    return tuple(scipy.linalg.block_diag(x, y) for x, y in zip(mats, other, strict=True))  # type: ignore[return-value]


def _passive(scale: float) -> Mats:
    """``scale (s + 3) / ((s + 1)(s + 2))`` (2 / (s + 1) - 1 / (s + 2)), positive real:
    its loop is stable at every positive gain."""
    return (
        np.diag([-1.0, -2.0]),
        np.ones((2, 1)),
        np.array([[2.0 * scale, -scale]]),
        np.zeros((1, 1)),
    )


def _zero(scale: float) -> Mats:
    """G = 0 exactly, from residues -+scale on one pole (the frozen example's channel)."""
    return -np.eye(2), np.ones((2, 1)), np.array([[-scale, scale]]), np.zeros((1, 1))


# ---- the answers ------------------------------------------------------------------


def _g_star(mats: Mats) -> float | None:
    """max_stable_gain, or None for a refusal (UnresolvedLoop)."""
    try:
        return fs.max_stable_gain(mats)
    except fs.UnresolvedLoop:
        event("max_stable_gain refused")
        return None


def _same_gain(got: float | None, want: float | None, rel: float = 1e-5) -> None:
    if got is None or want is None:
        return
    if np.isinf(want) or want == 0:
        assert got == want
    else:
        assert got == pytest.approx(want, rel=rel)


def _check_g_star_exact(mats: Mats, g: float, rhp) -> None:  # type: ignore[no-untyped-def]
    """g* against the independent RHP counts ``rhp(mats, k)``: stable on (0, g*),
    unstable just above it (counts None near the axis are skipped)."""
    probes = (
        [g * (1 - 1e-4), g * 0.5, g * 1e-3] if np.isfinite(g) else list(np.geomspace(1e-4, 1e4, 9))
    )
    if g == 0:
        probes = []
        got = rhp(mats, 1e-6)
        assert got is None or got > 0
    for k in probes:
        got = rhp(mats, float(k))
        assert got is None or got == 0, k
    if np.isfinite(g) and g > 0:
        got = rhp(mats, g * (1 + 1e-4))
        assert got is None or got > 0


@settings(max_examples=15, **SETTINGS)
@given(mats=siso_plant(), seed=st.integers(0, 2**16), scale=_log_uniform(1e-100, 1e100))
def test_siso_max_stable_gain_in_every_realisation(mats, seed, scale) -> None:
    g = fs.max_stable_gain(mats)  # the modal form: well conditioned, never refused here
    event(f"g* {'0' if g == 0 else 'inf' if np.isinf(g) else 'finite'}")
    _check_g_star_exact(mats, g, _exact_rhp)
    for other in _realisations(mats, seed).values():
        _same_gain(_g_star(other), g)
    c_ = 10.0 ** np.random.default_rng(seed).uniform(-6, 6)
    got = _g_star((mats[0], mats[1], c_ * mats[2], c_ * mats[3]))
    _same_gain(None if got is None else got * c_, g)
    for other in (_passive(scale), _zero(scale)):
        _same_gain(_g_star(_beside(mats, other)), g)
        _same_gain(_g_star(_beside(other, mats)), g)


@settings(max_examples=8, **SETTINGS)
@given(mats=mimo_plant(), seed=st.integers(0, 2**16), scale=_log_uniform(1e-100, 1e100))
def test_mimo_max_stable_gain_in_every_realisation(mats, seed, scale) -> None:
    g = _g_star(mats)
    if g is None:
        return
    event(f"g* {'0' if g == 0 else 'inf' if np.isinf(g) else 'finite'}")
    _check_g_star_exact(mats, g, _mp_rhp)
    for other in _realisations(mats, seed).values():
        _same_gain(_g_star(other), g)
    _same_gain(_g_star(_beside(mats, _zero(scale))), g)
    _same_gain(_g_star(_beside(_passive(scale), mats)), g)


@settings(max_examples=15, **SETTINGS)
@given(
    mats=st.one_of(siso_plant(), mimo_plant()),
    seed=st.integers(0, 2**16),
    unstable=st.booleans(),
    scale=_log_uniform(1e-100, 1e100),
)
def test_minimal_order_in_every_realisation_and_channel_scaling(
    mats, seed, unstable, scale
) -> None:
    """The minimal order is the plant's (exact: :func:`_exact_order`), whatever the
    coordinates and the scale of each input and output, and the removed modes include
    the two added ones; or nothing is removed (the reduction refused by the check on
    G, which the hypothesis statistics count): never another order."""
    n, m = mats[1].shape
    order = _exact_order(mats)
    event(f"plant minimal: {order == n}")
    aug = _with_fixed(mats, seed, unstable)
    rng = np.random.default_rng(seed + 1)
    s_in, s_out = 10.0 ** rng.uniform(-100, 100, m), 10.0 ** rng.uniform(-100, 100, m)
    cases = {
        "as built": aug,
        "dense T": _transformed(aug, _dense_t(n + 2, rng), np.ones(m), np.ones(m)),
        # over 1e-8 .. 1e8 the fixed modes' couplings reach 1e13 and their structure
        # (reducible) defeats the balancing: see the strict xfail below
        "diagonal T 1e-3..1e3": _transformed(
            aug, np.diag(10.0 ** rng.uniform(-3, 3, n + 2)), np.ones(m), np.ones(m)
        ),
        "S_out G S_in": _transformed(aug, np.eye(n + 2), s_in, s_out),
        "dense T, S_out G S_in": _transformed(aug, _dense_t(n + 2, rng), s_in, s_out),
    }
    added = np.array([0.7 if unstable else -0.7, -1.3])
    for name, other in cases.items():
        reduced, fixed = _crossings.minimal(other)
        if reduced is other and fixed.size == 0:
            # the check on G refused the staircase's reduction (near-repeated poles, or a
            # scaling the balancing cannot undo): a refusal, never a wrong order
            event(f"reduction refused ({name})")
            continue
        assert reduced[0].shape[0] == order, name
        assert fixed.size == n + 2 - order, name
        for p in added:  # the added modes are among the removed ones
            assert np.min(np.abs(fixed - p)) <= 1e-6, name
    # the plant alone (no fixed modes) over 1e-8 .. 1e8
    plain = _transformed(mats, np.diag(10.0 ** rng.uniform(-8, 8, n)), s_in, s_out)
    reduced, fixed = _crossings.minimal(plain)
    assert reduced[0].shape[0] == order or (reduced is plain and fixed.size == 0)
    # beside a channel of any scale: that channel's minimal order (2 or 0) is added
    for other, extra in ((_passive(scale), 2), (_zero(scale), 0)):
        both = _beside(aug, other)
        reduced, fixed = _crossings.minimal(both)
        if reduced is both:
            continue  # nothing removed anywhere (refused in the plant's part)
        assert reduced[0].shape[0] in (order + extra, n + 2 + extra)  # the part refused


def test_minimal_order_of_an_unobservable_mode_at_the_edge_of_the_rank_tolerance() -> None:
    """Found by the property test above (frozen, rounded to 8 digits): in random 5-state
    coordinates the unobservable mode's last singular value in the staircase was
    2.3826e-13 against a tolerance (RANK_TOL = 1, TB01PD's n^2 eps) of 2.3819e-13, so it
    was kept: order 4 for 3. RANK_TOL = 100 removes it."""
    mats = (
        np.array([[0.0, 1.0, 0.0], [-19.86605229, -0.89037343, 0.0], [0.0, 0.0, -0.1]]),
        np.array([[0.28607836, 0.09407705], [1.52478875, 0.19139135], [-0.05255496, 1.67029249]]),
        np.array([[-1.78116548, 0.24047075, 0.0], [0.0, 0.0, -0.24110056]]),
        np.diag([0.0, -0.3]),
    )
    assert _exact_order(mats) == 3
    aug = _with_fixed(mats, 292, False)
    rng = np.random.default_rng(293)
    rng.uniform(-100, 100, 2), rng.uniform(-100, 100, 2)  # the test's draws before T
    other = _transformed(aug, _dense_t(5, rng), np.ones(2), np.ones(2))
    (a_r, *_), fixed = _crossings.minimal(other)
    assert a_r.shape[0] == 3
    np.testing.assert_allclose(np.sort(fixed.real), [-1.3, -0.7], rtol=1e-8)


def test_minimal_never_removes_a_mode_that_g_needs_under_a_wide_state_scaling() -> None:
    """The frozen example of the strict xfail below: in its scale-free coordinates D
    dominated G by 1e11, and the check on G, relative to ||G||, accepted removing all five
    modes (order 0, the plant's three among the "fixed" ones). The check now compares the
    strictly proper part: the reduction is refused, nothing is removed."""
    mats = (
        np.array([[4.19376637, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -2.66573237, -0.32654141]]),
        np.array([[0.69294045, -0.16276696], [0.16825763, 0.40009671], [-0.0867679, 1.20112265]]),
        np.array([[-0.12227172, 0.0, 0.0], [0.0, -2.78267381, 1.39146264]]),
        np.diag([-0.3, -0.3]),
    )
    t = np.diag([9.19227049e-08, 1.26912323e06, 4.19374864e05, 5.63502199e-07, 3.85464552e07])
    other = _transformed(_with_fixed(mats, 65536, True), t, np.ones(2), np.ones(2))
    reduced, fixed = _crossings.minimal(other)
    assert reduced[0].shape[0] >= 3
    assert not np.any(np.abs(fixed - 4.19376637) < 1e-6)  # the plant's own unstable pole


@pytest.mark.xfail(
    strict=True,
    reason="MINIMAL ORDER NOT FOUND, not fixed: a diagonal state scaling over "
    "1e-8 .. 1e8 of a plant with an uncontrollable and an unobservable mode leaves "
    "couplings of 5.8e13 beside B rows of 1e-7 that gebal cannot balance (the Kalman "
    "structure is reducible), so the scale-free rank test sees nothing; the check on G "
    "refuses the reduction (order 5 for 3: nothing removed, no loop answer changed)",
)
def test_minimal_order_under_a_wide_diagonal_state_scaling_with_fixed_modes() -> None:
    """Found by the property test above with T over 1e-8 .. 1e8 (frozen, rounded)."""
    mats = (
        np.array([[4.19376637, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -2.66573237, -0.32654141]]),
        np.array([[0.69294045, -0.16276696], [0.16825763, 0.40009671], [-0.0867679, 1.20112265]]),
        np.array([[-0.12227172, 0.0, 0.0], [0.0, -2.78267381, 1.39146264]]),
        np.diag([-0.3, -0.3]),
    )
    aug = _with_fixed(mats, 65536, True)
    t = np.diag([9.19227049e-08, 1.26912323e06, 4.19374864e05, 5.63502199e-07, 3.85464552e07])
    other = _transformed(aug, t, np.ones(2), np.ones(2))
    assert fs.max_stable_gain(other) == fs.max_stable_gain(aug) == 0.0  # 0.7 is fixed
    assert _crossings.minimal(aug)[0][0].shape[0] == 3
    assert _crossings.minimal(other)[0][0].shape[0] == 3


def _lam(seed: int, g: float) -> float:
    """A gain where the loop is stable (below g*), for the delay margin."""
    return float(min(g, 10.0) * np.random.default_rng(seed).uniform(0.2, 0.8))


@settings(max_examples=8, **SETTINGS)
@given(mats=st.one_of(siso_plant(max_order=4), mimo_plant()), seed=st.integers(0, 2**16),
       scale=_log_uniform(1e-100, 1e-3))  # fmt: skip
def test_delay_margin_and_unit_crossings_in_every_realisation(mats, seed, scale) -> None:
    """The delay margin at a stable gain, and the unit-gain crossing frequencies, are
    the same in every realisation, and beside a channel whose loop gain stays below 1
    (a passive one of scale <= 1e-3) or is 0 (any scale)."""
    g = _g_star(mats)
    if g is None or g == 0:
        return
    lam = _lam(seed, g)
    h = fs.delay_margin(mats, lam)
    w = np.sort(np.abs(_crossings.unit_gain_crossings(mats, lam)[0]))
    event(f"margin {'finite' if np.isfinite(h) else 'inf'}")
    others = dict(_realisations(mats, seed))
    others["beside a zero channel of scale 1e100"] = _beside(mats, _zero(1e100))
    others["beside a small passive channel"] = _beside(_passive(scale), mats)
    for name, other in others.items():
        got = fs.delay_margin(other, lam)
        if np.isinf(h):
            assert np.isinf(got), name
        else:
            assert got == pytest.approx(h, rel=1e-6), name
        w_o = np.sort(np.abs(_crossings.unit_gain_crossings(other, lam)[0]))
        np.testing.assert_allclose(w_o, w, rtol=1e-6, err_msg=name)


def _nyquist(mats: Mats, lam: float) -> tuple[int, int] | None:
    """(N, Z) of det_nyquist, or None when it warns (its clear refusal: a pole on the
    axis to rounding, an unrefined contour, or N + P against the eigenvalues)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", ny.NyquistAccuracyWarning)
        try:
            res = ny.det_nyquist(mats, lam)
        except ny.NyquistAccuracyWarning:
            event("det_nyquist warned")
            return None
    return res.count, res.closed_loop_rhp


@settings(max_examples=5, **SETTINGS)
@given(mats=siso_plant(max_order=3), seed=st.integers(0, 2**16), k=_log_uniform(0.05, 20.0))
def test_nyquist_count_in_every_realisation_against_exact_roots(mats, seed, k) -> None:
    """N and Z = N + P of the determinant Nyquist test: Z equals the exact count of
    closed-loop roots in the right half plane, and N is the same in every realisation."""
    want = _exact_rhp(mats, k)
    if want is None:
        return
    base = _nyquist(mats, k)
    assert base is not None
    assert base[1] == want
    others = _realisations(mats, seed)
    for name in ("dense T", "channels scaled S^-1 G S"):
        got = _nyquist(others[name], k)
        if got is not None:
            assert got[0] == base[0], name


@pytest.mark.xfail(
    strict=True,
    raises=ValueError,
    reason="NOT A CLEAR REFUSAL, not fixed: det_nyquist of a loop beside a channel whose "
    "response is exactly 0 at scale 1e50 dies inside eig_uncertain (ValueError from "
    "linear_sum_assignment: the closed-loop matrix -I + k big [[1, -1], [1, -1]] is a "
    "Jordan block, its eigenvalues and their probes overflow); det[I + k G] is the loop's",
)
def test_nyquist_beside_a_zero_channel_of_huge_scale() -> None:
    """G = 3 / (s + 1) - 1 / (s + 2) (stable at k = 2: N = Z = 0) beside the frozen
    example's channel (residues -+1e50 on one pole: G1 = 0 exactly). The count of
    det[I + 2 G] is the same function's; the closed-loop poles are G's and -1, -1."""
    mats = (np.diag([-1.0, -2.0]), np.ones((2, 1)), np.array([[3.0, -1.0]]), np.zeros((1, 1)))
    assert _nyquist(mats, 2.0) == (0, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ny.NyquistAccuracyWarning)
        res = ny.det_nyquist(_beside(mats, _zero(1e50)), 2.0)
    assert (res.count, res.closed_loop_rhp, res.stable) == (0, 0, True)
