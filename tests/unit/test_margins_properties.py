"""Property tests of the delay margin and the largest stable gain (issue 23, item 5).

Random plants of order up to 20 (real poles, resonances with damping down to 1e-4), some
behind a Padé delay of order up to 10, real and complex gains over the unit circle and
over twelve decades. Each answer is checked two ways:

* against closed-loop roots computed here: the loop with a Padé approximant of the
  delay just below and just above the margin (no right-half-plane root below, a new one
  above), the closed-loop eigenvalues just below and above the largest stable gain;
* metamorphically: the same plant as a modal, similarity-transformed, balanced and
  companion (TransferFunction) realisation gives the same answer; time scaling
  ``s -> s / a`` divides the delay margin by ``a``; a gain ``c`` divides ``g*`` by ``c``.
"""

from __future__ import annotations

import json
from pathlib import Path

import control as ct
import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, Phase, assume, event, example, given, settings
from hypothesis import strategies as st

from course_lib import _crossings
from course_lib import formation_stability as fs

SETTINGS = dict(
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    phases=(Phase.explicit, Phase.reuse, Phase.generate),  # no shrinking: bounded time
)
Mats = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda x: float(10.0**x))


@st.composite
def modal_plant(
    draw: st.DrawFn, max_order: int = 20, passive: bool | None = None, max_pade: int = 10
) -> Mats:
    """A stable real SISO plant in modal form: real poles and lightly damped pairs.

    ``passive`` (collocated, positive residues: stable for every positive gain) or
    random residues; with a Padé delay of order 0..10 in series when there is room.
    """
    n_pairs = draw(st.integers(0, max_order // 2))
    n_real = draw(st.integers(1 if n_pairs == 0 else 0, max_order - 2 * n_pairs))
    passive = draw(st.booleans()) if passive is None else passive
    blocks, bs, cs = [], [], []
    for _ in range(n_real):
        p = draw(_log_uniform(0.05, 20.0))
        r = draw(_log_uniform(0.01, 10.0)) * (1 if passive else draw(st.sampled_from([1, -1])))
        blocks.append(np.array([[-p]]))
        bs.append([1.0])
        cs.append([r])
    for _ in range(n_pairs):
        w0, zeta = draw(_log_uniform(0.1, 10.0)), draw(_log_uniform(1e-4, 1.0))
        r = draw(_log_uniform(1e-4, 1.0))
        blocks.append(np.array([[0.0, 1.0], [-(w0**2), -2 * zeta * w0]]))
        bs.append([0.0, 1.0])  # r s / (s^2 + 2 zeta w0 s + w0^2): collocated velocity
        cs.append([0.0, r] if passive else [r * w0 * draw(st.floats(-1, 1)), r])
    a = scipy.linalg.block_diag(*blocks)
    b, c = np.concatenate(bs)[:, None], np.concatenate(cs)[None, :]
    d = np.array([[draw(st.sampled_from([0.0, 0.0, 0.3, -0.5]))]])
    # scale the output to a peak |G| (on a sweep) of 0.3 .. 5: crossings are likely
    w = np.geomspace(1e-3, 1e3, 600)
    resp = np.abs(_freq((a, b, c, d), 1j * w))
    # not G = 0 to round-off (residues that cancel): scaled to a peak of 1, C was 1e300
    assume(float(resp.max()) > 1e-9 * float(np.abs(c).max()))
    c = c * draw(_log_uniform(0.3, 5.0)) / max(float(resp.max()), 1e-300)
    mats: Mats = (a, b, c, d)
    order = draw(st.integers(0, min(max_pade, max_order + 10 - a.shape[0])))
    if order and not passive:
        num, den = ct.pade(draw(_log_uniform(0.01, 1.0)), order)
        mats = _series(mats, _pade_ss(num, den))
    return mats


def _freq(mats: Mats, s: np.ndarray) -> np.ndarray:
    """G(s) of a SISO plant at the points s, by batched LU solves (written out here;
    python-control's own evaluation is ~20 times slower on a 600-point sweep)."""
    a, b, c, d = mats
    eye = np.eye(a.shape[0])
    x = np.linalg.solve(s[:, None, None] * eye - a, np.broadcast_to(b, (s.size, *b.shape)))
    return np.asarray((c @ x)[:, 0, 0] + d[0, 0])


def _pade_ss(num: np.ndarray, den: np.ndarray) -> Mats:
    """The companion realisation of a Padé approximant, diagonally balanced (entries of
    1e10 otherwise, which a random similarity would mix into every state)."""
    p = ct.ss(ct.tf(num, den))
    system = np.block([[p.A, p.B], [p.C, p.D]])
    _, (scale, _) = scipy.linalg.matrix_balance(system, permute=False, separate=True)
    sx, su = scale[:-1], scale[-1]  # states, and the input = output (SISO: G unchanged)
    return p.A / sx[:, None] * sx[None], p.B / sx[:, None] * su, p.C * sx[None] / su, p.D


def _series(g1: Mats, g2: Mats) -> Mats:
    a1, b1, c1, d1 = g1
    a2, b2, c2, d2 = g2
    a = np.block([[a1, np.zeros((a1.shape[0], a2.shape[0]))], [b2 @ c1, a2]])
    return a, np.vstack([b1, b2 @ d1]), np.hstack([d2 @ c1, c2]), d2 @ d1


def _max_real(mats: Mats, lam: complex) -> float:
    """Largest real part of the poles of u = -lam y, written out here."""
    a, b, c, d = (np.asarray(x, dtype=complex) for x in mats)
    gain = np.linalg.solve(np.eye(d.shape[0]) + lam * d, c)
    return float(np.max(np.linalg.eigvals(a - lam * b @ gain).real))


def _closed_loop_norm(mats: Mats, lam: complex) -> float:
    """Norm of the closed-loop matrix of u = -lam y (the scale of its round-off)."""
    a, b, c, d = (np.asarray(x, dtype=complex) for x in mats)
    return float(np.linalg.norm(a - lam * b @ np.linalg.solve(np.eye(d.shape[0]) + lam * d, c)))


def _rhp_with_pade(mats: Mats, lam: complex, h: float, order: int = 10) -> int:
    """RHP roots of det[I + lam e^{-sh} G(s)], the delay by a Padé approximant."""
    m = mats[1].shape[1]
    delay = tuple(np.kron(np.eye(m), x) for x in _pade_ss(*ct.pade(h, order)))
    a, b, c, d = (np.asarray(x, dtype=complex) for x in _series(mats, delay))
    gain = np.linalg.solve(np.eye(m) + lam * d, c)
    return int(np.sum(np.linalg.eigvals(a - lam * b @ gain).real > 0))


def _similar(mats: Mats, seed: int, spread: float = 0.5) -> Mats:
    """A random similarity: orthogonal times a diagonal over ``2 spread`` decades."""
    a, b, c, d = mats
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal(a.shape))
    t = q @ np.diag(10.0 ** rng.uniform(-spread, spread, a.shape[0]))
    ti = np.linalg.inv(t)
    return ti @ a @ t, ti @ b, c @ t, d


def _factor(gram: np.ndarray) -> np.ndarray:
    """L with L L^T = the (symmetrised, clipped) Gramian."""
    val, vec = np.linalg.eigh(0.5 * (gram + gram.T))
    return np.asarray(vec * np.sqrt(np.clip(val, 0, None)))


def _balanced(mats: Mats) -> Mats:
    """The balanced realisation (equal, diagonal Gramians), by square-root balancing;
    states with Hankel singular values below 1e-13 of the largest (uncontrollable or
    unobservable to round-off) are dropped."""
    a, b, c, d = mats
    lc = _factor(scipy.linalg.solve_continuous_lyapunov(a, -b @ b.T))
    lo = _factor(scipy.linalg.solve_continuous_lyapunov(a.T, -c.T @ c))
    u, sv, vt = np.linalg.svd(lo.T @ lc)
    r = int(np.sum(sv > 1e-13 * sv[0]))
    t = lc @ vt[:r].T / np.sqrt(sv[:r])
    ti = (u[:, :r] / np.sqrt(sv[:r])).T @ lo.T
    return ti @ a @ t, ti @ b, c @ t, d


def _transfer_function(mats: Mats) -> ct.TransferFunction:
    return ct.tf(ct.ss(*mats))


def _same_response(mats: Mats, tf: ct.TransferFunction, w: np.ndarray) -> bool:
    """The TF's coefficients give the modal response to 1e-10 at the frequencies w and on
    a sweep (else the TF, rounded, is another plant: the TF legs are skipped)."""
    freqs = np.concatenate([np.abs(w), np.geomspace(1e-3, 1e3, 400)])
    s = 1j * freqs[freqs > 0]
    modal = _freq(mats, s)
    poly = np.polyval(tf.num[0][0], s) / np.polyval(tf.den[0][0], s)
    return bool(np.all(np.abs(poly - modal) <= 1e-10 * np.abs(modal) + 1e-300))


def _same_poles(other: Mats, mats: Mats, lam: complex) -> bool:
    """The closed-loop poles of two realisations agree to 1e-9 of their scale (else the
    similarity is too ill-conditioned for any eigenvalue solver, and its leg is skipped)."""
    p1, p2 = (
        (
            np.sort_complex(np.linalg.eigvals(m[0] - lam * m[1] @ m[2] / (1 + lam * m[3][0, 0])))
            for m in (other, mats)
        )
        if other[1].shape[1] == 1
        else (np.zeros(0), np.zeros(0))
    )
    scale = 1.0 + np.max(np.abs(p2), initial=0.0)
    return bool(np.all(np.abs(p1 - p2) <= 1e-9 * scale))


def _similar_close(mats: Mats, seed: int, lam: complex) -> Mats | None:
    """A random similarity whose closed-loop poles agree with the plant's (``_same_poles``):
    the diagonal's spread is narrowed (a decade, a half, none: orthogonal) until they do,
    so the leg is run, not skipped; None only when even an orthogonal one cannot."""
    for spread in (0.5, 0.25, 0.0):
        other = _similar(mats, seed, spread)
        if _same_poles(other, mats, lam):
            event(f"similar realisation compared (spread {spread})")
            return other
    event("similar realisation skipped")
    return None


def _blurred(mats: Mats, other: Mats, gain: float) -> bool:
    """The closed-loop poles of ``other`` at ``gain`` miss those of ``mats`` (the modal,
    accurate ones) by more than the nearest of those lies from the imaginary axis: no
    realisation-based method could decide its side."""
    true = np.linalg.eigvals(mats[0] - gain * mats[1] @ mats[2] / (1 + gain * mats[3][0, 0]))
    got = np.linalg.eigvals(other[0] - gain * other[1] @ other[2] / (1 + gain * other[3][0, 0]))
    miss = max(float(np.min(np.abs(got - p))) for p in true)
    return miss > float(np.min(np.abs(true.real)))


def _clear(mats: Mats, lam: complex) -> bool:
    """The undelayed loop is stable with a margin and |lam D| is not near 1."""
    a = np.linalg.eigvals(mats[0])
    if np.max(np.abs(np.linalg.eigvals(lam * mats[3])), initial=0.0) >= 0.999:
        return False
    return _max_real(mats, lam) < -1e-6 * max(1.0, float(np.max(np.abs(a))))


def _made_clear(mats: Mats, lam: complex) -> Mats:
    """The loop with its output (C, D) scaled by 1, 1/2, 1/4, ... until it is clear at
    lam and ``|eig(lam D)| < 0.999``: the first such, so a case is generated near its
    stability boundary instead of being filtered out. The plant is stable, so a small
    enough scale is clear unless an open-loop pole is within 1e-6 of the axis (then, and
    only then, the case is rejected)."""
    a, b, c, d = mats
    for i in range(40):
        f = 0.5**i
        scaled = (a, b, f * c, f * d)
        if np.max(np.abs(np.linalg.eigvals(lam * scaled[3]))) < 0.999 and _clear(scaled, lam):
            event(f"output scaled {'down' if i else 'by 1'} to a clear loop")
            return scaled
    assume(False)  # an open-loop pole within 1e-6 of the axis
    raise AssertionError  # not reached


# ---- the delay margin ----------------------------------------------------------------


@settings(max_examples=12, **SETTINGS)
@given(
    mats=modal_plant(),
    lam=st.one_of(
        _log_uniform(0.1, 10.0),
        st.floats(0, 2 * np.pi).map(lambda t: complex(np.exp(1j * t))),
    ),
    seed=st.integers(0, 2**16),
)
def test_delay_margin_against_pade_roots_and_other_realisations(mats, lam, seed) -> None:
    mats = _made_clear(mats, lam)
    h = fs.delay_margin(mats, lam)
    event(f"margin {'finite' if np.isfinite(h) else 'inf'}")
    if np.isfinite(h):
        assert h > 0
        below, above = (
            _rhp_with_pade(mats, lam, h * (1 - 1e-3)),
            _rhp_with_pade(mats, lam, h * (1 + 1e-3)),
        )
        assert above > below == 0
    else:  # no crossing: |lam G(jw)| < 1 wherever a dense sweep looks (and at w = 0)
        w = np.geomspace(1e-4, 1e4, 4000)
        assert np.all(np.abs(lam * _freq(mats, 1j * w)) < 1 + 1e-9)
    similar = _similar_close(mats, seed, lam)
    if similar is not None:
        assert fs.delay_margin(similar, lam) == pytest.approx(h, rel=1e-6)
    # balancing here loses ~1e-8 of the closed-loop poles (ill-conditioned Gramians)
    assert fs.delay_margin(_balanced(mats), lam) == pytest.approx(h, rel=1e-5)
    tf = _transfer_function(mats)
    if _same_response(mats, tf, _crossings.unit_gain_crossings(mats, lam)[0]):
        event("TF leg")
        assert fs.delay_margin(tf, lam) == pytest.approx(h, rel=1e-5)


@settings(max_examples=8, **SETTINGS)
@given(
    mats=modal_plant(max_order=12),
    lam=st.floats(0, 2 * np.pi).map(lambda t: complex(2 * np.exp(1j * t))),
    decades=st.integers(-6, 6),
)
def test_time_scaling_divides_the_delay_margin(mats, lam, decades) -> None:
    """G(s / a) = (a A, a B, C, D): crossovers at a w_c, delay margin h / a."""
    mats = _made_clear(mats, lam)
    a_ = 10.0**decades
    h = fs.delay_margin(mats, lam)
    scaled = (a_ * mats[0], a_ * mats[1], mats[2], mats[3])
    assert fs.delay_margin(scaled, lam) * a_ == pytest.approx(h, rel=1e-6)
    w, _ = _crossings.unit_gain_crossings(mats, lam)
    w_s, _ = _crossings.unit_gain_crossings(scaled, lam)
    np.testing.assert_allclose(np.sort(w_s) / a_, np.sort(w), rtol=1e-6)


@settings(max_examples=6, **SETTINGS)
@given(
    m1=modal_plant(max_order=4, passive=False, max_pade=3),
    m2=modal_plant(max_order=4, passive=False, max_pade=3),
    lam=st.floats(0, 2 * np.pi).map(lambda t: complex(1.5 * np.exp(1j * t))),
    seed=st.integers(0, 2**16),
)
def test_mimo_delay_margin_against_pade_roots(m1, m2, lam, seed) -> None:
    """A coupled 2 x 2 loop (a random similarity mixes the channels) against Padé roots;
    the uncoupled one against the smaller of the two SISO margins."""
    m1, m2 = _made_clear(m1, lam), _made_clear(m2, lam)  # then so is the diagonal loop
    diag = tuple(scipy.linalg.block_diag(x, y) for x, y in zip(m1, m2, strict=True))
    want = min(fs.delay_margin(m1, lam), fs.delay_margin(m2, lam))
    assert fs.delay_margin(diag, lam) == pytest.approx(want, rel=1e-6)
    rng = np.random.default_rng(seed)
    mix = np.eye(2) + 0.3 * rng.standard_normal((2, 2))  # y -> mix y, u -> mix^-1 u ...
    coupled = (diag[0], diag[1] + 0.2 * rng.standard_normal(diag[1].shape), mix @ diag[2], diag[3])
    coupled = _made_clear(coupled, lam)
    h = fs.delay_margin(coupled, lam)
    event(f"coupled margin {'finite' if np.isfinite(h) else 'inf'}")
    if np.isfinite(h):
        below, above = (
            _rhp_with_pade(coupled, lam, h * (1 - 1e-3)),
            _rhp_with_pade(coupled, lam, h * (1 + 1e-3)),
        )
        assert above > below == 0
    assert fs.delay_margin(_similar(coupled, seed), lam) == pytest.approx(h, rel=1e-6)


# ---- the largest stable gain ------------------------------------------------------


@settings(max_examples=40, **SETTINGS)
@given(mats=modal_plant(passive=False), decades=st.integers(-6, 6), seed=st.integers(0, 2**16))
def test_max_stable_gain_against_closed_loop_eigenvalues(mats, decades, seed) -> None:
    c_ = 10.0**decades  # the plant's gain over twelve decades
    scaled = (mats[0], mats[1], c_ * mats[2], c_ * mats[3])
    g = fs.max_stable_gain(scaled)
    event(f"g* {'0' if g == 0 else 'inf' if np.isinf(g) else 'finite'}")
    if np.isfinite(g) and g > 0:
        below = g * np.geomspace(1e-6, 1 - 1e-6, 60)  # stable on all of (0, g*]
        assert all(_max_real(scaled, k) < 0 for k in below)
        assert _max_real(scaled, g * (1 + 1e-6)) > 0
    elif g == 0:
        assert _max_real(scaled, 1e-9 / c_) >= 0
    else:
        # stable at every gain, to the round-off of the closed-loop matrix (k ||B C||)
        gains = np.geomspace(1e-9, 1e9, 200) / c_
        norm = np.linalg.norm(scaled[1] @ scaled[2]) + np.linalg.norm(scaled[0])
        assert all(_max_real(scaled, k) < 1e-13 * k * norm for k in gains)
    assert fs.max_stable_gain(mats) == pytest.approx(g * c_, rel=1e-7)
    # a similar realisation moves a crossing by its conditioning times eps: 1.2e-6 seen
    for other, rel in ((_similar(scaled, seed), 1e-5), (_balanced(scaled), 1e-5)):
        got = fs.max_stable_gain(other)
        assert got == pytest.approx(g, rel=rel)
    tf = _transfer_function(scaled)
    if _same_response(scaled, tf, np.zeros(0)):
        try:
            assert fs.max_stable_gain(tf) == pytest.approx(g, rel=1e-5)
        except fs.UnresolvedLoop as refused:  # a refusal must be the realisation's fault
            event("TF leg refused: companion form blurs the poles")
            assert _blurred(scaled, fs.state_space_matrices(tf), refused.gain)


@settings(max_examples=15, **SETTINGS)
@given(
    m1=modal_plant(max_order=4, passive=False, max_pade=3),
    m2=modal_plant(max_order=4, passive=False, max_pade=3),
    seed=st.integers(0, 2**16),
)
def test_mimo_max_stable_gain_against_closed_loop_eigenvalues(m1, m2, seed) -> None:
    diag = tuple(scipy.linalg.block_diag(x, y) for x, y in zip(m1, m2, strict=True))
    assert fs.max_stable_gain(diag) == pytest.approx(
        min(fs.max_stable_gain(m1), fs.max_stable_gain(m2)), rel=1e-6
    )
    rng = np.random.default_rng(seed)
    coupled = (diag[0], diag[1] + 0.2 * rng.standard_normal(diag[1].shape), diag[2], diag[3])
    g = fs.max_stable_gain(coupled)
    event(f"g* {'0' if g == 0 else 'inf' if np.isinf(g) else 'finite'}")
    if np.isfinite(g) and g > 0:
        assert all(_max_real(coupled, k) < 0 for k in g * np.geomspace(1e-6, 1 - 1e-6, 60))
        assert _max_real(coupled, g * (1 + 1e-6)) > 0
    assert fs.max_stable_gain(_similar(coupled, seed)) == pytest.approx(g, rel=1e-6)


@pytest.mark.parametrize("z", [1e-3, 1e-6, 1e-8])
def test_max_stable_gain_with_a_zero_near_the_origin(z) -> None:
    """G = 2.4 (s - z) / ((s + 1)(s + 2)(s + 3)): a real pole passes through s = 0 at
    g* = -1 / G(0) = 2.5 / z exactly (Routh: the cubic is stable below it). The search for
    sign changes of Im G(jw) missed that crossing when G(0) is tiny (its complex round-off
    looked like a phase): the modal form then gave g* = inf at z = 1e-8 and was 1.3e-5 off
    at 1e-6. The modal realisation's own G(0) is computed exactly from its float entries."""
    from fractions import Fraction

    tf = ct.tf([2.4, -2.4 * z], np.poly([-1.0, -2.0, -3.0]))
    want = 2.5 / z
    for realisation in (tf, ct.ss(tf)):
        assert fs.max_stable_gain(realisation) == pytest.approx(want, rel=1e-6)
    poles = np.array([-1.0, -2.0, -3.0])
    residues = [2.4 * (p - z) / np.prod([p - q for q in poles if q != p]) for p in poles]
    modal = (np.diag(poles), np.ones((3, 1)), np.array([residues]), np.zeros((1, 1)))
    g0 = sum(Fraction(r) / Fraction(-p) for r, p in zip(residues, poles, strict=True))
    assert fs.max_stable_gain(modal) == pytest.approx(float(-1 / g0), rel=1e-6)


_TF_CASES = json.loads((Path(__file__).parent / "cases" / "max_stable_gain_tf.json").read_text())
_MORE = json.loads(
    (Path(__file__).parent / "cases" / "max_stable_gain_more_examples.json").read_text()
)


def _case_mats(entry: dict) -> Mats:
    return tuple(np.array(entry[k], dtype=float) for k in "ABCD")  # type: ignore[return-value]


@pytest.mark.parametrize("case", _TF_CASES["cases"], ids=lambda c: c["name"])
def test_max_stable_gain_of_high_order_transfer_functions(case) -> None:
    """Plants on which the transfer-function leg of the property test above failed (see
    the file's provenance): the same g* from the modal form, checked against the
    closed-loop eigenvalues there, and from its TransferFunction."""
    c_ = 10.0 ** case["decades"]
    mats = tuple(np.array(case[k], dtype=float) for k in "ABCD")
    scaled = (mats[0], mats[1], c_ * mats[2], c_ * mats[3])
    g = fs.max_stable_gain(scaled)
    assert all(_max_real(scaled, k) < 0 for k in g * np.geomspace(1e-6, 1 - 1e-6, 60))
    assert _max_real(scaled, g * (1 + 1e-6)) > 0
    tf = _transfer_function(scaled)
    assert _same_response(scaled, tf, np.zeros(0))
    assert fs.max_stable_gain(tf) == pytest.approx(g, rel=1e-6)


def test_max_stable_gain_at_a_dc_crossing_near_the_top_of_the_gain_range() -> None:
    """The MIMO example found at 200 examples (see the case file's provenance): a real pole
    of m1 crosses s = 0 at k0 = -1 / G(0) = 1.0111915e12, G(0) computed here in exact
    rational arithmetic from the float entries. Before the fix the diagonal 2 x 2 loop was
    refused (UnresolvedLoop: a pole at -4.9e-13, eigenvalue round-off 4e-3 at gain 5e11),
    and m1's own g* was 1.5e-4 off (a spurious crossing from G(0) by complex Schur)."""
    from fractions import Fraction

    case = _MORE["mimo"]
    m1, m2 = _case_mats(case["m1"]), _case_mats(case["m2"])
    # A is block diagonal with companion blocks [[0, 1], [-q, -p]]: A^-1 b block by block
    x: list[Fraction] = []
    for i in (0, 2):
        q, p = Fraction(-m1[0][i + 1, i]), Fraction(-m1[0][i + 1, i + 1])
        b0, b1 = Fraction(m1[1][i, 0]), Fraction(m1[1][i + 1, 0])
        x += [-(b1 + p * b0) / q, b0]
    assert np.count_nonzero(m1[0]) == 6  # no coupling between the blocks
    g0 = Fraction(m1[3][0, 0]) - sum(Fraction(ci) * xi for ci, xi in zip(m1[2][0], x, strict=True))
    k0 = float(-1 / g0)
    assert k0 == pytest.approx(case["k0"], rel=1e-15)
    assert fs.max_stable_gain(m1) == pytest.approx(k0, rel=1e-9)
    diag = tuple(scipy.linalg.block_diag(x_, y) for x_, y in zip(m1, m2, strict=True))
    assert fs.max_stable_gain(diag) == pytest.approx(k0, rel=1e-9)
    assert np.isinf(fs.max_stable_gain(m2))


@pytest.mark.parametrize("big", [1e10, 1e30, 1e100, 1e300])
def test_max_stable_gain_beside_a_channel_of_huge_scale(big) -> None:
    """Found at 200 examples of the MIMO test (frozen): m1 = (-I, [1, 1], [-big, big], 0),
    G1 = 0 exactly (the generator had scaled cancelling residues up to a peak of 1, C by
    1e300; now it rejects such a draw), beside m2 with g* = -1 / G2(0) = 1 / 1.0000005
    (a real pole through s = 0 exactly there). The diagonal loop's g* is m2's; it gave
    inf at big = 1e100 and 1e300 (at 1e10 and 1e30: UnresolvedLoop, a refusal) while
    ``minimal`` decided ranks relative to the norm of the whole ``[[A, B], [C, D]]``
    (m1's scale swamped m2's modes, removed as fixed); now the independent loops are
    solved one by one and the ranks decided in scale-free coordinates."""
    m1 = (-np.eye(2), np.ones((2, 1)), np.array([[-big, big]]), np.zeros((1, 1)))
    m2 = (-np.eye(2), np.ones((2, 1)), np.full((1, 2), -0.50000025), np.zeros((1, 1)))
    assert fs.max_stable_gain(m2) == pytest.approx(1 / 1.0000005, rel=1e-9)
    diag = tuple(scipy.linalg.block_diag(x, y) for x, y in zip(m1, m2, strict=True))
    assert fs.max_stable_gain(diag) == pytest.approx(1 / 1.0000005, rel=1e-6)


# ---- fixed (uncontrollable, unobservable) modes ---------------------------------------


@st.composite
def fixed_block(draw: st.DrawFn, plant: np.ndarray) -> np.ndarray:
    """A block of modes to add: 1 to 3 copies of one real pole, of a double pole (a
    companion block: defective), of a damped pair, or of the plant's own first block
    (the repeated-mode case); mirrored into the right half plane when ``unstable``."""
    kind = draw(st.sampled_from(["real", "double", "pair", "plant"]))
    p = draw(_log_uniform(0.05, 20.0))
    blk = {
        "real": np.array([[-p]]),
        "double": np.array([[0.0, 1.0], [-(p**2), -2 * p]]),
        "pair": np.array([[0.0, 1.0], [-(p**2), -2 * draw(st.floats(0.05, 0.9)) * p]]),
        "plant": plant[:2, :2] if plant.shape[0] > 1 and plant[0, 1] != 0 else plant[:1, :1],
    }[kind]
    return np.kron(np.eye(draw(st.integers(1, 3))), blk)


def _copies(plant: Mats, k: int) -> Mats:
    """k copies of the plant in parallel (G -> k G): k - 1 copies of every mode are
    uncontrollable and unobservable, each pole repeated k times (the gap of issue 23)."""
    a, b, c, d = plant
    return np.kron(np.eye(k), a), np.tile(b, (k, 1)), np.tile(c, (1, k)), k * d


def _kalman_form(plant: Mats, au: np.ndarray, ao: np.ndarray, rng: np.random.Generator) -> Mats:
    """States [plant, uncontrollable, unobservable]: the uncontrollable block drives the
    plant and is seen at the output, the plant and the input drive the unobservable
    block, so G is the plant's and the added eigenvalues are the closed loop's at every
    gain."""
    a, b, c, d = plant
    n, nu, no = a.shape[0], au.shape[0], ao.shape[0]
    big = scipy.linalg.block_diag(a, au, ao)
    big[:n, n : n + nu] = rng.standard_normal((n, nu))
    big[n + nu :, : n + nu] = rng.standard_normal((no, n + nu))
    big_b = np.vstack([b, np.zeros((nu, 1)), rng.standard_normal((no, 1))])
    big_c = np.hstack([c, rng.standard_normal((1, nu)), np.zeros((1, no))])
    return big, big_b, big_c, d


@st.composite
def with_fixed_modes(draw: st.DrawFn) -> tuple[Mats, Mats, bool]:
    """(the minimal part, the plant with fixed modes in random coordinates, a fixed mode
    is unstable): fixed blocks added in Kalman form, or parallel copies of the plant."""
    plant = draw(modal_plant(max_order=10, max_pade=4))
    where = draw(st.sampled_from(["uncontrollable", "unobservable", "both", "copies"]))
    seed = draw(st.integers(0, 2**16))
    if where == "copies":
        k = draw(st.integers(2, 4))
        a, b, c, d = plant
        return (a, b, k * c, k * d), _similar(_copies(plant, k), seed), False
    unstable = draw(st.booleans())
    blocks = [
        draw(fixed_block(plant[0])) if where in (w, "both") else np.zeros((0, 0))
        for w in ("uncontrollable", "unobservable")
    ]
    if unstable:  # one of the added blocks mirrored into the right half plane
        i = 0 if blocks[0].size else 1
        blocks[i] = -blocks[i]
    aug = _kalman_form(plant, *blocks, np.random.default_rng(seed))
    return plant, _similar(aug, seed), unstable


@settings(max_examples=20, **SETTINGS)
@given(case=with_fixed_modes())
@example(  # found at 200 examples: |lam D| = 22.7, the test divided by a margin of 0
    case=(
        _case_mats(_MORE["fixed_modes"]["plant"]),
        _case_mats(_MORE["fixed_modes"]["aug"]),
        _MORE["fixed_modes"]["unstable"],
    )
)
def test_fixed_modes_against_closed_loop_eigenvalues(case) -> None:
    """g* of the augmented loop against its own closed-loop eigenvalues on a gain sweep
    (0 with an unstable fixed mode: it never moves); the same g* and delay margin as the
    plant without the added modes when they are stable."""
    plant, aug, unstable = case  # plant: the minimal part of aug
    g = fs.max_stable_gain(aug)
    scale = _crossings.gain_scale(_crossings.balanced(plant))
    event(f"g* {'0' if g == 0 else 'inf' if np.isinf(g) else 'finite'}, unstable {unstable}")
    if unstable:
        assert g == 0.0
        assert all(_max_real(aug, k) > 0 for k in scale * np.geomspace(1e-6, 1e6, 25))
        assert fs.delay_margin(aug, 1.0) == 0.0
        return
    assert g == pytest.approx(fs.max_stable_gain(plant), rel=1e-6)
    if g == 0:
        assert _max_real(aug, 1e-9 * scale) >= 0
    elif np.isfinite(g):
        below = g * np.geomspace(1e-6, 1 - 1e-4, 30)  # stable on all of (0, g*)
        assert all(_max_real(aug, k) < 0 for k in below)
        assert _max_real(aug, g * (1 + 1e-4)) > 0
    else:
        # stable over twelve decades of gain, to the sweep's own accuracy: at 1e6 times the
        # gain scale an eigenvalue of A - k B C that tends to a zero at the origin sits at
        # round-off of the matrix's norm, which went either way in one run of make test
        for k in scale * np.geomspace(1e-6, 1e6, 49):
            assert _max_real(aug, k) < 1e-10 * _closed_loop_norm(aug, k), k
    lam = 0.5 * min(g, 2 * scale) if g > 0 else None
    if lam is not None and abs(lam * plant[3][0, 0]) >= 1:
        # a chain of roots at high frequency, in the right half plane for every delay
        event("delay margin 0: |lam D| >= 1")
        assert fs.delay_margin(aug, lam) == fs.delay_margin(plant, lam) == 0.0
    elif lam is not None and _clear(plant, lam):
        # compared as 1 / delay margin (a frequency, continuous where the margin is not):
        # where |lam G(0)| = 1 to round-off the loop crosses 1 at a frequency near 0 or not
        # at all, a margin of 4.6e8 s against inf for 1.0000005 / (s + 1) at lam = 1 / 1.0000005
        def rate(mats: Mats) -> float:
            return 1.0 / fs.delay_margin(mats, lam)

        size = max(1.0, float(np.linalg.norm(plant[0])))
        assert rate(aug) == pytest.approx(rate(plant), rel=1e-6, abs=1e-6 * size)
