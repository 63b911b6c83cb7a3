"""Exact imaginary-axis crossings of a gain-scaled or delayed loop: eigenvalue problems.

A closed-loop pole of ``det[I + k G(s)] = 0`` sits on the imaginary axis at ``j w``
exactly when ``jw`` is an eigenvalue of ``A_cl(k) = A - k B (I + k D)^-1 C``. Two
questions of that kind give the margins of :mod:`course_lib.formation_stability`, and
both are solved here as finite eigenvalue problems, never by stepping a grid:

* **Unit-gain crossings** (the delay margin): frequencies ``w`` where an eigenvalue ``g``
  of ``lam G(jw)`` has ``|g| = 1``. For a SISO loop they are the imaginary eigenvalues
  of the Hamiltonian matrix of ``1 - L~(s) L(s)``, ``L = lam G``, ``L~(s) = L(-s*)^H``
  (its zeros; complex ``lam`` and complex coefficients are allowed). For a MIMO loop,
  ``z = e^{-jwh}`` on the unit circle makes ``A_cl(lam z)`` and ``conj(A_cl(lam z))``
  share the eigenvalues ``jw`` and ``-jw``, so their Kronecker sum is singular: ``z`` is
  an eigenvalue of a linear pencil of size ``n^2 + 2 n m`` (Chen, Gu and Nett, 1995,
  extended here to a feedthrough D), and ``w`` an imaginary eigenvalue of ``A_cl(lam z)``.
* **Real-gain crossings** (the largest stable gain): real ``k > 0`` with ``A_cl(k)``
  singular on the axis. SISO: the imaginary zeros of ``G - G~`` (where ``G(jw)`` is real)
  give ``k = -1 / G(jw)``; MIMO: the same Kronecker sum, now with ``k`` real, is a pencil
  in ``k``. Gains where a pole passes through infinity (``I + k D`` singular) are added.

The eigenvalues are computed on a diagonally balanced realisation (a similarity, so the
crossings do not change) and every candidate is checked on ``G(jw)`` itself.

Examples
--------
>>> import numpy as np
>>> mats = (np.array([[-1.0]]), np.array([[1.0]]), np.array([[2.0]]), np.array([[0.0]]))
>>> w, g = unit_gain_crossings(mats, 1.0)       # |2 / (jw + 1)| = 1 at w = +-sqrt(3)
>>> bool(np.allclose(np.sort(np.abs(w)), np.sqrt(3.0)))
True
>>> real_gain_crossings((np.diag([-1.0, -2.0, -3.0]), np.ones((3, 1)),
...                      np.array([[1.0, -4.0, 3.0]]), np.zeros((1, 1))))
array([...])
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.csgraph

from .nyquist import scaled_closed_loop

Matrices = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: ``| |g| - 1 |`` (unit-gain) or ``|Im G| / |G|`` (real gain) accepted for a candidate.
CHECK_TOL = 1e-6
#: off-axis (or off-circle, off-real-line) distance, relative, searched around.
WINDOW_TOL = 0.05


def balanced(mats: Matrices) -> Matrices:
    """(A, B, C, D) after a diagonal similarity that balances ``[[A, B], [C, D]]`` (gebal).

    The state scaling leaves G(s) unchanged; the input/output scaling ``T_u`` replaces
    G by ``T_u^-1 G T_u``, with the same eigenvalues at every s, so the poles of
    ``det[I + k G]`` and every crossing stay where they are. Balancing makes the
    eigenvalues of a companion-form or badly scaled realisation accurate.
    """
    a, b, c, d = mats
    n = a.shape[0]
    if n == 0:
        return a, b, c, d
    system = np.block([[a, b], [c, d]])
    _, (scale, _) = scipy.linalg.matrix_balance(system, permute=False, separate=True)
    out = system * (1.0 / scale)[:, None] * scale[None, :]
    return out[:n, :n], out[:n, n:], out[n:, :n], out[n:, n:]


#: rank decisions of the staircase: singular values below ``RANK_TOL n^2 eps`` times the
#: norm of a part's scale-free ``[[A, B], [C, D]]`` (:func:`minimal`) are zero. 100 times
#: the staircase's own round-off: at 1 (SLICOT TB01PD's default), an unobservable mode in
#: random 5-state coordinates left a singular value of 2.3826e-13 against a tolerance
#: of 2.3819e-13 and was kept (a minimal order of 4 for 3). A reduction that the check
#: on G refuses (a near-repeated pole 1e-10 from an exactly repeated one, removed with
#: it) is tried again at 1.
RANK_TOL = 100.0
#: a reduction is kept only if it leaves ``G`` unchanged to this (relative) on the check set.
REDUCTION_TOL = 1e-8
#: real-gain candidates beyond this factor from the gain scale are round-off (``gain_scale``).
GAIN_RANGE = 1e12


def _reachable_basis(a: np.ndarray, b: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases (V, W) of the reachable subspace of (A, B) and of its orthogonal
    complement, by the staircase algorithm: each block of new directions is the part of
    ``A V_last`` (first ``B``) outside V, its rank decided by singular values above ``tol``."""
    n = a.shape[0]
    v, w, block = np.zeros((n, 0), dtype=a.dtype), np.eye(n, dtype=a.dtype), b
    while w.shape[1] and block.shape[1]:
        u, sv, _ = np.linalg.svd(w.conj().T @ block)
        rank = int(np.sum(sv > tol))
        if rank == 0:
            break
        block = w @ u[:, :rank]
        v, w = np.hstack([v, block]), w @ u[:, rank:]
        block = a @ block
    return v, w


def components(mats: Matrices) -> list[tuple[np.ndarray, np.ndarray]]:
    """The independent parts of (A, B, C, D): (states, channels) index arrays, one per
    connected component of the graph whose nodes are the states and the channels (loop
    inputs = outputs) and whose edges are the nonzero entries of ``[[A, B], [C, D]]``.

    The loop of a block-diagonal G is the product of its blocks' loops
    (``det[I + k G] = prod det[I + k G_i]``), so every answer (crossings, margins,
    poles) is the blocks' answers combined. The split is exact (a test on zeros, no
    tolerance): no block's scale, however large, enters another block's arithmetic. A
    component without channels is a set of modes no feedback reaches (fixed modes).

    Examples
    --------
    >>> mats = (np.diag([-1.0, -2.0, -3.0]), np.array([[1.0, 0], [0, 0], [0, 1]]),
    ...         np.array([[1e100, 0, 0], [0, 0, 1]]), np.zeros((2, 2)))
    >>> [(x.tolist(), u.tolist()) for x, u in components(mats)]
    [([0], [0]), ([1], []), ([2], [1])]
    """
    a, b, c, d = mats
    n, m = b.shape
    system = np.block([[a, b], [c, d]]) if n + m else np.zeros((0, 0))
    links = scipy.sparse.csr_matrix(system != 0)
    k, labels = scipy.sparse.csgraph.connected_components(links, directed=False)
    parts = [np.flatnonzero(labels == i) for i in range(k)]
    parts.sort(key=lambda idx: int(idx[0]))
    return [(idx[idx < n], idx[idx >= n] - n) for idx in parts]


def restrict(mats: Matrices, states: np.ndarray, channels: np.ndarray) -> Matrices:
    """The part of (A, B, C, D) on the given states and channels (a component)."""
    a, b, c, d = mats
    return (
        a[np.ix_(states, states)],
        b[np.ix_(states, channels)],
        c[np.ix_(channels, states)],
        d[np.ix_(channels, channels)],
    )


def loops(mats: Matrices) -> list[Matrices]:
    """The independent loops of (A, B, C, D) (:func:`components` with a channel)."""
    return [restrict(mats, x, u) for x, u in components(mats) if u.size]


def _norms(x: np.ndarray, axis: int) -> np.ndarray:
    """2-norms of the columns (axis 0) or rows (axis 1) of x, without overflow (entries
    of 1e300 square to inf): each scaled by its largest entry first."""
    top = np.max(np.abs(x), axis=axis, initial=0.0)
    safe = np.where(top > 0, top, 1.0)
    scaled = x / (safe[None] if axis == 0 else safe[:, None])
    return np.asarray(top * np.linalg.norm(scaled, axis=axis))


def _pow2(x: np.ndarray) -> np.ndarray:
    """The power of 2 nearest each positive x (1 where x is 0): an exact scaling."""
    safe = np.where(x > 0, x, 1.0)
    return np.asarray(np.exp2(np.round(np.log2(safe))))


def _scaled_for_rank(mats: Matrices) -> tuple[Matrices, np.ndarray, np.ndarray]:
    """(A, B, C, D) in coordinates where the rank decisions are scale-free: each B
    column and each C row of unit norm (independent input and output scalings, which
    leave the reachable and the unobservable subspaces as they are), then the states
    balanced against them (``gebal`` on ``[[A - diag(A), B], [C, 0]]``, a diagonal
    similarity),
    and the channels normalised again; every factor a power of 2, so the scaling is
    exact. Returns the scaled matrices and the input and output factors ``su``, ``sy``
    (``B_s = T^-1 B diag(su)``, ``C_s = diag(sy) C T``)."""
    a, b, c, d = mats
    n, m = b.shape
    su = 1.0 / _pow2(_norms(b, 0))
    sy = 1.0 / _pow2(_norms(c, 1))
    b, c = b * su[None], c * sy[:, None]
    # balanced on the off-diagonal entries only (a diagonal similarity leaves the
    # diagonal as it is, and gebal's norms count it: a diagonal A with B = [1, 1e-16],
    # C = [1, 1e16] was left unbalanced)
    system = np.block([[a - np.diag(np.diag(a)), b], [c, np.zeros((c.shape[0], m))]])
    _, (scale, _) = scipy.linalg.matrix_balance(system, permute=False, separate=True)
    tx = scale[:n]
    a, b, c = a / tx[:, None] * tx[None], b / tx[:, None], c * tx[None]
    fu = 1.0 / _pow2(_norms(b, 0))
    fy = 1.0 / _pow2(_norms(c, 1))
    b, c = b * fu[None], c * fy[:, None]
    su, sy = su * fu, sy * fy
    return (a, b, c, sy[:, None] * d * su[None]), su, sy


def _kalman_split(mats: Matrices, tol: float) -> tuple[Matrices, np.ndarray]:
    """The controllable and observable part of (A, B, C, D), and the eigenvalues of the
    modes split off (A on the unobservable subspace, A on the quotient by the reachable
    one), by two orthogonal staircase reductions."""
    a, b, c, d = mats
    fixed = [np.zeros(0, dtype=complex)]
    v, w = _reachable_basis(a, b, tol)
    if w.shape[1]:
        fixed.append(np.linalg.eigvals(w.conj().T @ a @ w))
        a, b, c = v.conj().T @ a @ v, v.conj().T @ b, c @ v
    v, w = _reachable_basis(a.conj().T, c.conj().T, tol)
    if w.shape[1]:
        fixed.append(np.linalg.eigvals(w.conj().T @ a @ w))
        a, b, c = v.conj().T @ a @ v, v.conj().T @ b, c @ v
    return (a, b, c, d), np.concatenate(fixed)


def _check_points(a: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Points s where a reduction must leave G unchanged: the imaginary axis over every
    pole's decade and beyond, and a circle of radius 1e-3 ||A|| around each removed
    eigenvalue (where a near pole-zero cancellation wrongly removed shows: ``G`` changes
    there by ``|p - z| / r``, relative)."""
    scale = _scale(a)
    mags = np.abs(np.linalg.eigvals(a))
    mags = mags[mags > 1e-12 * scale]
    lo, hi = (mags.min(), mags.max()) if mags.size else (scale, scale)
    w = np.geomspace(1e-2 * lo, 1e2 * max(hi, scale), 60)
    circle = 1e-3 * scale * np.exp(1j * np.linspace(0.1, 2 * np.pi + 0.1, 8, endpoint=False))
    return np.concatenate([1j * w, -1j * w, (fixed[:, None] + circle[None]).ravel()])


def _same_transfer(full: Matrices, reduced: Matrices, s: np.ndarray) -> bool:
    """``||G_full(s) - G_reduced(s)|| <= REDUCTION_TOL ||G(s) - D||`` plus 1e-12 of the
    response's own scale at every point s where both are finite (relative to the
    strictly proper part: a large D would hide any change of the dynamics). That scale
    is the largest ``||G - D||`` or ``|| |C| |(sI - A)^-1 B| ||`` (entrywise moduli: the size of
    the terms that cancel in ``C x``), so a G that is 0 to round-off is compared at its
    round-off, while a state C does not see cannot inflate it."""

    d = np.asarray(full[3], dtype=complex)[None]  # D is not reduced: its size is no excuse
    g1, g2 = _Transfer(full)(s) - d, _Transfer(reduced)(s) - d
    ok = np.all(np.isfinite(g1) & np.isfinite(g2), axis=(1, 2))
    if np.count_nonzero(ok) < s.size // 2:
        return False
    diff = np.linalg.norm(g1[ok] - g2[ok], axis=(1, 2))
    size = np.linalg.norm(g1[ok], axis=(1, 2))
    floor = 1e-12 * max(float(np.max(size, initial=0.0)), _term_scale(full, s[ok]))
    return bool(np.all(diff <= REDUCTION_TOL * size + floor))


def _term_scale(mats: Matrices, s: np.ndarray) -> float:
    """The largest ``|| |C| |(sI - A)^-1 B| ||`` over the points s (0 without states)."""
    a, b, c, _ = mats
    n = a.shape[0]
    if n == 0 or s.size == 0:
        return 0.0
    with np.errstate(all="ignore"):
        x = np.linalg.solve(
            s[:, None, None] * np.eye(n) - a, np.broadcast_to(b, (s.size, *b.shape))
        )
        terms = np.linalg.norm(np.abs(c)[None] @ np.abs(x), axis=(1, 2))
    terms = terms[np.isfinite(terms)]
    return float(np.max(terms, initial=0.0))


def minimal(mats: Matrices) -> tuple[Matrices, np.ndarray]:
    """A minimal realisation of G = (A, B, C, D) and the eigenvalues of the modes removed.

    The loop is first split into its independent parts (:func:`components`, exact);
    states no channel reaches are fixed modes. In each part the uncontrollable and then
    the unobservable modes are split off by orthogonal staircase reductions (Kalman
    decomposition, as SLICOT's TB01PD). The rank decisions are made in scale-free
    coordinates (:func:`_scaled_for_rank`: every B column and C row of unit norm, the
    states balanced against them, all by powers of 2): a singular value counts when it
    exceeds ``RANK_TOL n^2 eps ||[[A_s, B_s], [C_s, D_s]]||`` of the part's scaled
    matrices (``RANK_TOL`` = 100, n the part's order). So the tolerance means the same
    in every realisation: a mode counts as uncontrollable (unobservable) when its
    coupling to the inputs (outputs), relative to the part's own scale, is below about
    ``100 n^2 eps``, whatever the scale of each input, output or state (each is
    normalised away first), and whatever other loop, of any scale, is put beside it (a
    relative tolerance on the unscaled ``[[A, B], [C, D]]`` let a channel of scale 1e100
    swamp another's modes, which were then removed as fixed). Output feedback and delays
    cannot move the removed modes (they are eigenvalues of the closed loop at every
    gain), and keeping them leaves a
    repeated fixed pole whose round-off splits it into spurious axis crossings; their
    stability is judged once, from the returned values. A reduction is kept only if it
    leaves the part's (scaled) G unchanged beyond round-off on a set of check points
    (the axis, and circles around each removed eigenvalue), so a near pole-zero
    cancellation is never removed; a system with nothing to remove is returned as it is
    (not rotated).

    Parameters
    ----------
    mats : (A, B, C, D)

    Returns
    -------
    mats : (A, B, C, D)
        The minimal part (``mats`` itself when nothing is removed): the parts'
        reductions side by side (block diagonal), in the channels' own order and scale.
    fixed : ndarray of complex
        The eigenvalues of the removed modes (empty when nothing is removed).

    Examples
    --------
    >>> a = -np.eye(3)
    >>> (am, bm, cm, dm), fixed = minimal((a, np.ones((3, 1)), np.ones((1, 3)), np.zeros((1, 1))))
    >>> am.shape, np.round(fixed.real, 12).tolist()
    ((1, 1), [-1.0, -1.0])

    The tolerance is relative to each part in its own scale: a channel whose response
    is exactly 0 at a scale of 1e300 (two cancelling residues) is removed, and the other
    channel's mode is kept:

    >>> big = (-np.eye(2), np.ones((2, 1)), np.array([[-1e300, 1e300]]), np.zeros((1, 1)))
    >>> small = (-np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    >>> both = tuple(scipy.linalg.block_diag(x, y) for x, y in zip(big, small))
    >>> (am, bm, cm, dm), fixed = minimal(both)
    >>> am.shape, (cm @ bm).round(12).tolist(), fixed.real.round(12).tolist()
    ((1, 1), [[0.0, 0.0], [0.0, 2.0]], [-1.0, -1.0, -1.0])
    """
    a, b, c, d = mats
    n = a.shape[0]
    none = np.zeros(0, dtype=complex)
    if n == 0:
        return mats, none
    parts = [(x, u, _minimal_part(restrict(mats, x, u))) for x, u in components(mats)]
    if all(part[1].size == 0 for _, _, part in parts):
        return mats, none
    m = b.shape[1]
    sizes = [part[0][0].shape[0] for _, _, part in parts]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    nr = int(offsets[-1])
    out_a, out_b = np.zeros((nr, nr), dtype=a.dtype), np.zeros((nr, m), dtype=b.dtype)
    out_c = np.zeros((m, nr), dtype=c.dtype)
    for (_, u, ((ai, bi, ci, _), _)), lo, hi in zip(parts, offsets[:-1], offsets[1:], strict=True):
        out_a[lo:hi, lo:hi] = ai
        out_b[lo:hi, u] = bi
        out_c[u, lo:hi] = ci
    fixed = np.concatenate([none, *(part[1] for _, _, part in parts)])
    return (out_a, out_b, out_c, d), fixed


def _minimal_part(mats: Matrices) -> tuple[Matrices, np.ndarray]:
    """:func:`minimal` of one component: all of it fixed when it has no channel, else the
    staircase reductions with scale-free rank decisions, kept when G does not change."""
    a, b, c, d = mats
    n = a.shape[0]
    none = np.zeros(0, dtype=complex)
    if n == 0:
        return mats, none
    if b.shape[1] == 0:  # no channel reaches these states: all fixed
        return (a[:0, :0], b[:0], c[:, :0], d), np.asarray(np.linalg.eigvals(a), complex)
    scaled, su, sy = _scaled_for_rank(mats)
    size = float(np.linalg.norm(np.block([[scaled[0], scaled[1]], [scaled[2], scaled[3]]])))
    for factor in (RANK_TOL, 1.0):  # a reduction refused by the check: retry at TB01PD's
        reduced, fixed = _kalman_split(scaled, factor * n * n * np.finfo(float).eps * size)
        if fixed.size == 0:
            return mats, none
        if _same_transfer(scaled, reduced, _check_points(scaled[0], fixed)):
            ar, br, cr, _ = reduced
            return (ar, br / su[None], cr / sy[:, None], d), fixed
    return mats, none


def gain_scale(mats: Matrices) -> float:
    """``||A|| / (||B|| ||C||)``: the gain at which ``k B C`` is as large as ``A`` (1 when
    A, B or C vanishes): the centre of the range of gains the eigenvalues resolve."""
    a, b, c, _ = mats
    nb, nc = (float(np.linalg.norm(x)) if x.size else 0.0 for x in (b, c))
    na = float(np.linalg.norm(a)) if a.size else 0.0
    return na / (nb * nc) if na > 0 and nb * nc > 0 else 1.0


def _eigvals(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Finite (generalized) eigenvalues, infinite ones dropped."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        eig = scipy.linalg.eigvals(a, b) if b is not None else np.linalg.eigvals(a)
    return np.asarray(eig[np.isfinite(eig)])


def _eig_errors(a: np.ndarray, b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Finite eigenvalues of ``a`` (or of the pencil ``(a, b)``) and first-order bounds of
    their round-off: ``eps (||A|| + |mu| ||B||) / |y^H B x|`` (unit eigenvectors x, y)."""
    eye = np.eye(a.shape[0]) if b is None else b
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        eig, left, right = scipy.linalg.eig(a, b, left=True, right=True)
    ok = np.isfinite(eig)
    eig, left, right = eig[ok], left[:, ok], right[:, ok]
    overlap = np.abs(np.einsum("ij,ik,kj->j", left.conj(), eye, right))
    nrm = np.linalg.norm(a) + np.abs(eig) * np.linalg.norm(eye)
    err = np.finfo(float).eps * nrm / np.maximum(overlap, 1e-300)
    return np.asarray(eig), np.asarray(err)


def _near_axis(
    eig: np.ndarray, scale: float, err: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Search windows (centre w0, half-width r) around the eigenvalues within WINDOW_TOL
    of the imaginary axis (or within their round-off ``err``): ``r = 4 |Re| + 10 err``,
    between 1e-8 |w0| and |w0| / 2, since an eigenvalue that should be on the axis is
    moved off it, and along it, by its round-off. An eigenvalue below 1e-10 ``scale`` in
    modulus is the point w = 0 (r = 0)."""
    err = np.zeros(eig.shape) if err is None else err
    keep = np.abs(eig.real) <= WINDOW_TOL * np.abs(eig) + 10 * err + 1e-10 * scale
    eig, err = eig[keep], err[keep]
    at_zero = np.abs(eig) <= 1e-10 * scale
    w0 = np.where(at_zero, 0.0, eig.imag)
    r = np.clip(4 * np.abs(eig.real) + 10 * err, 1e-8 * np.abs(w0), 0.5 * np.abs(w0))
    return w0, np.where(at_zero, 0.0, r)


def _scale(a: np.ndarray) -> float:
    """The frequency scale ||A|| of a realisation (1 for A = 0)."""
    nrm = float(np.linalg.norm(a, 1)) if a.size else 0.0
    return nrm if nrm > 0 else 1.0


class _Transfer:
    """G(s) = C (sI - A)^-1 B + D at many points from one complex Schur form
    ``A = U T U^H``: each point is a triangular solve (backward stable, as LU), the
    points of a grid all at once by back substitution over the rows of T. nan at a pole
    of G (no argument checks: the hot path of the crossing searches)."""

    def __init__(self, mats: Matrices) -> None:
        a, b, c, d = mats
        self.d = np.asarray(d, dtype=complex)
        if a.shape[0]:
            self.t, u = scipy.linalg.schur(np.asarray(a, dtype=complex), output="complex")
            self.b, self.c = u.conj().T @ b, c @ u
        else:
            self.t = np.zeros((0, 0), dtype=complex)

    def __call__(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=complex).ravel()
        n = self.t.shape[0]
        if n == 0:
            return np.broadcast_to(self.d, (s.size, *self.d.shape)).copy()
        if s.size == 1:  # a root polish: one LAPACK triangular solve
            m_ = s[0] * np.eye(n) - self.t
            if not np.all(np.diag(m_)):
                return np.full((1, *self.d.shape), np.nan, dtype=complex)
            x1 = scipy.linalg.solve_triangular(m_, self.b, check_finite=False)
            return np.asarray((self.c @ x1 + self.d)[None])
        out = self.c[None] @ self._states(s) + self.d[None]
        return np.where(np.isfinite(out), out, np.nan)

    def _states(self, s: np.ndarray) -> np.ndarray:
        """``x = (sI - T)^-1 U^H B`` at each point, by back substitution over T's rows."""
        n = self.t.shape[0]
        x = np.zeros((s.size, n, self.b.shape[1]), dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for i in range(n - 1, -1, -1):
                rhs = self.b[i] + np.einsum("j,kjm->km", self.t[i, i + 1 :], x[:, i + 1 :])
                x[:, i] = rhs / (s - self.t[i, i])[:, None]
        return x

    def jw(self, w: np.ndarray) -> np.ndarray:
        """G(jw) at each w, shape (len(w), p, m)."""
        return self(1j * np.asarray(w, dtype=float))

    def value_and_slope(self, s: complex) -> tuple[np.ndarray, np.ndarray]:
        """G(s) and dG/ds = -C (sI - A)^-2 B at one point, shape (p, m) each (nan at a
        pole)."""
        m_ = s * np.eye(self.t.shape[0]) - self.t
        if not np.all(np.diag(m_)):
            nan = np.full(self.d.shape, np.nan, dtype=complex)
            return nan, nan
        x1 = scipy.linalg.solve_triangular(m_, self.b, check_finite=False)
        x2 = scipy.linalg.solve_triangular(m_, x1, check_finite=False)
        return np.asarray(self.c @ x1 + self.d), np.asarray(-(self.c @ x2))


def doubtful_poles(poles: np.ndarray, err: np.ndarray) -> np.ndarray:
    """The poles whose side of the imaginary axis their round-off ``err`` leaves in doubt."""
    return np.asarray(np.abs(poles.real) <= err)


def polish_poles(
    mats: Matrices, gain: float, poles: np.ndarray, err: np.ndarray
) -> np.ndarray | None:
    """The closed-loop poles of ``u = -gain y``, the doubtful ones (:func:`doubtful_poles`)
    refined by Newton's method on ``det[I + gain G(s)]`` (``1 + gain G(s)`` when SISO).

    The eigenvalues of a companion-form (transfer-function) realisation are backward
    stable only with respect to the matrix: a lightly damped pole is moved by
    ``eps ||A|| / |y^H x|``, 1e-6 to 1e-2 on a 25- to 30-state plant, which can put it on
    the wrong side of the axis. ``G(s)`` itself, from a Schur form, is accurate at every
    point, so its zeros locate the poles to the accuracy of the transfer function. So it
    is at a high gain in any realisation: at gain 5e11 a pole of a modal 2 x 2 loop at
    -4.9e-13 (a zero of G at 4.9e-13, its crossing at 1.01e12) has an eigenvalue
    round-off of 4e-3 (``eps ||gain B C||``), which the refinement resolves.

    Returns
    -------
    ndarray or None
        The poles, refined where needed; None if a refinement does not converge, or two
        refined poles coincide (then the eigenvalues decide alone).
    """
    near = doubtful_poles(poles, err)
    if not np.any(near):
        return poles
    tf, out = _Transfer(mats), np.array(poles, dtype=complex)
    for i in np.flatnonzero(near):
        root = _newton_pole(tf, gain, complex(poles[i]), float(err[i]))
        if root is None:
            return None
        out[i] = root
    refined = out[near]
    gaps = np.abs(refined[:, None] - out[None, :])
    gaps[np.arange(refined.size), np.flatnonzero(near)] = np.inf
    if np.any(gaps <= 1e-9 * (1.0 + np.abs(refined))[:, None]):
        return None  # two estimates converged to one pole: another is lost
    return out


def _newton_pole(tf: _Transfer, gain: float, s0: complex, err: float) -> complex | None:
    """A zero of ``F(s) = det[I + gain G(s)]`` by Newton from ``s0``, within ``10 err`` of
    it, whose side of the imaginary axis the round-off of ``gain G(s)`` cannot change
    (:func:`_root_error`); None if the iteration leaves that disc, does not converge in 30
    steps, or the root is within its error of the axis. The step ``F / F'`` is
    ``1 / tr[(I + gain G)^-1 gain G']`` (Jacobi's formula): ``(1 + gain G) / (gain G')``
    for a SISO loop."""
    s = s0
    for _ in range(30):
        rate, bound = _newton_rate(tf, gain, s)
        if rate is None or rate == 0:
            return None
        step = 1.0 / rate
        s -= step
        if abs(s - s0) > 10 * err + 1e-12 * abs(s0):
            return None
        if abs(step) <= 1e-14 * max(1.0, abs(s)):
            return s if abs(s.real) > bound else None
    return None


def _newton_rate(tf: _Transfer, gain: float, s: complex) -> tuple[complex | None, float]:
    """``F'(s) / F(s)`` of ``F = det[I + gain G]`` and the error of a root near ``s`` due to
    the round-off of ``I + gain G``: ``e ||(I + gain G)^-1|| / |F' / F|`` (near a simple
    root both factors grow as ``1 / |s - root|``: their ratio is the root's condition),
    ``e = 10 (n + 1) eps gain (||C|| ||x|| + ||D||)``, ``x = (sI - A)^-1 B`` (the terms
    that cancel in ``C x``). (None, inf) at a pole of G or a singular ``I + gain G``."""
    g, dg = tf.value_and_slope(s)
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(dg))):
        return None, np.inf
    f = np.eye(g.shape[0]) + gain * g
    try:
        inv = np.linalg.inv(f)
    except np.linalg.LinAlgError:
        return None, np.inf
    rate = complex(np.trace(inv @ (gain * dg)))
    if not np.isfinite(rate) or rate == 0:
        return None, np.inf
    n = tf.t.shape[0]
    m_ = s * np.eye(n) - tf.t
    x = scipy.linalg.solve_triangular(m_, tf.b, check_finite=False)
    size = np.linalg.norm(tf.c) * np.linalg.norm(x) + np.linalg.norm(tf.d)
    e = 10 * (n + 1) * np.finfo(float).eps * gain * size
    return rate, float(e * np.linalg.norm(inv, 2) / abs(rate))


def _roots_near(f: Callable[[np.ndarray], np.ndarray], w0: float, r: float) -> list[float]:
    """Sign changes of ``f`` in [w0 - r, w0 + r], each solved by Brent, on a grid that is
    geometric in the distance from w0 (from 1e-7 r, ratio 1.2: a crossing pair anywhere
    in the window, however close to w0, falls between grid points); a point where
    |f| <= 1e-10 without a sign change (a tangency) counts too."""
    if r == 0:
        return [w0] if abs(float(f(np.array([w0]))[0])) <= CHECK_TOL else []
    steps = r * np.geomspace(1e-7, 1.0, 90)
    grid = np.concatenate([w0 - steps[::-1], [w0], w0 + steps])
    vals = f(grid)
    roots = []
    for i in np.flatnonzero(vals[:-1] * vals[1:] < 0):
        lo, hi = grid[i], grid[i + 1]
        try:
            root = scipy.optimize.brentq(
                lambda x: float(f(np.array([x]))[0]),
                lo,
                hi,
                xtol=1e-15 * max(abs(lo), abs(hi)),
                rtol=1e-15,
            )
        except ValueError:  # no sign change point by point: the grid sign was round-off,
            root = lo if abs(vals[i]) <= abs(vals[i + 1]) else hi  # a root to round-off
        roots.append(float(root))
    if not roots and np.nanmin(np.abs(vals), initial=np.inf) <= 1e-10:
        roots.append(float(grid[np.nanargmin(np.abs(vals))]))
    return roots


def _distinct(values: set[float]) -> np.ndarray:
    """The sorted values, those within 1e-12 (relative) of the previous one dropped."""
    out = np.sort(np.fromiter(values, float, len(values)))
    if out.size < 2:
        return out
    keep = np.concatenate([[True], np.diff(out) > 1e-12 * np.abs(out[1:])])
    return np.asarray(out[keep])


def _unit_distance(tf: _Transfer, lam: complex, w: np.ndarray) -> np.ndarray:
    """log |g| of the eigenvalue g of lam G(jw) nearest the unit circle (signed)."""
    resp = tf.jw(w)
    out = np.full(w.shape, np.nan)
    ok = np.all(np.isfinite(resp), axis=(1, 2))
    if np.any(ok):
        logs = np.log(np.abs(np.linalg.eigvals(lam * resp[ok])))
        out[ok] = np.take_along_axis(logs, np.argmin(np.abs(logs), axis=1)[:, None], 1)[:, 0]
    return out


def _siso_unit_candidates(mats: Matrices, lam: complex) -> tuple[np.ndarray, np.ndarray]:
    """Windows around the imaginary eigenvalues of the Hamiltonian of 1 - L~L, L = lam G."""
    a, b, c, d = mats
    b, d = lam * b, lam * d
    n = a.shape[0]
    at, bt, ct_, dt = -a.conj().T, c.conj().T, -b.conj().T, d.conj().T  # L~
    ap = np.block([[a, np.zeros((n, n))], [bt @ c, at]])  # L~ L in series
    bp, cp, dp = np.vstack([b, bt @ d]), np.hstack([dt @ c, ct_]), (dt @ d)[0, 0]
    eig, err = _eig_errors(ap + bp @ cp / (1.0 - dp))
    return _near_axis(eig, _scale(a), err)


def _kron_parts(mats: Matrices) -> tuple[np.ndarray, ...]:
    """I kron I, A kron I + I kron conj(A), B kron I, I kron conj(B), C..., D... ."""
    a, b, c, d = mats
    n, m = b.shape
    i_n, i_m = np.eye(n), np.eye(m)
    k0 = np.kron(a, i_n) + np.kron(i_n, a.conj())
    return (
        k0,
        np.kron(b, i_n),
        np.kron(i_n, b.conj()),
        np.kron(c, i_n),
        np.kron(i_n, c.conj()),
        np.kron(d, i_n),
        np.kron(i_n, d.conj()),
        np.eye(n * m),
        np.zeros((n * n, n * m)),
        np.zeros((n * m, n * n)),
        np.zeros((n * m, n * m)),
        i_m,
    )


def _mimo_unit_candidates(mats: Matrices, lam: complex) -> tuple[np.ndarray, np.ndarray]:
    """Windows around the jw where A_cl(lam z), |z| = 1, has an imaginary eigenvalue: z
    from the Kronecker pencil, w from the eigenvalues of A_cl(lam z)."""
    k0, bk, bc, ck, cc, dk, dc, i_nm, z_xw, z_wx, z_ww, _ = _kron_parts(mats)
    lc = np.conj(lam)
    p0 = np.block([[k0, z_xw, -lc * bc], [-ck, i_nm, z_ww], [-cc, z_ww, lc * dc]])
    p1 = np.block(
        [[np.zeros_like(k0), -lam * bk, z_xw], [z_wx, lam * dk, z_ww], [z_wx, z_ww, i_nm]]
    )
    zs = _eigvals(p0, -p1)
    zs = zs[np.abs(np.abs(zs) - 1.0) <= WINDOW_TOL]
    scale = _scale(mats[0])
    windows = []
    for z in zs:
        eig, err = _eig_errors(scaled_closed_loop(mats, lam * z / abs(z)))
        windows.append(_near_axis(eig, scale, err))
    return (
        np.concatenate([np.zeros(0), *(w for w, _ in windows)]),
        np.concatenate([np.zeros(0), *(r for _, r in windows)]),
    )


def unit_gain_crossings(mats: Matrices, lam: complex) -> tuple[np.ndarray, np.ndarray]:
    """Every real w (either sign) where an eigenvalue g of ``lam G(jw)`` has ``|g| = 1``.

    Parameters
    ----------
    mats : (A, B, C, D)
        A square loop G (complex allowed); ``I + lam z D`` nonsingular on ``|z| = 1``
        (spectral radius of ``lam D`` below 1).
    lam : complex
        The gain.

    Returns
    -------
    w : ndarray of float
        Crossing frequencies, rad/s (0 left out: no delay moves a crossing at w = 0).
    g : ndarray of complex
        The unit-modulus eigenvalue of ``lam G(jw)`` at each.

    Notes
    -----
    The crossings are those of the minimal part (:func:`minimal`); independent loops in
    it (:func:`components`) are solved one by one, each in its own scale.
    """
    mats = minimal(balanced(mats))[0]  # the fixed modes never cross: only G counts
    parts = loops(mats)  # independent loops: each in its own scale
    if len(parts) > 1:
        found = [unit_gain_crossings(part, lam) for part in parts]
        return np.concatenate([w for w, _ in found]), np.concatenate([g for _, g in found])
    return _unit_gain_crossings(mats, lam)


def _unit_gain_crossings(mats: Matrices, lam: complex) -> tuple[np.ndarray, np.ndarray]:
    """:func:`unit_gain_crossings` of one minimal, balanced loop (one component)."""
    if mats[0].size == 0:  # a static gain: |lam D| is constant, no crossing
        return np.zeros(0), np.zeros(0, dtype=complex)
    siso = mats[1].shape[1] == 1
    centres, radii = (_siso_unit_candidates if siso else _mimo_unit_candidates)(mats, lam)
    mirrored = _is_real(mats) and complex(lam).imag == 0  # lam G(-jw) = conj(lam G(jw))
    found = set()
    tf = _Transfer(mats)
    for w0, r in zip(centres, radii, strict=True):
        if w0 > 0 or (w0 < 0 and not mirrored):
            found.update(_roots_near(lambda w: _unit_distance(tf, lam, w), w0, r))
    ws, gs = [], []
    for w in _distinct(found):
        eig = np.linalg.eigvals(lam * tf.jw(np.array([w]))[0])
        for g in eig[np.abs(np.abs(eig) - 1.0) <= CHECK_TOL]:
            ws.extend([float(w), -float(w)] if mirrored else [float(w)])
            gs.extend([complex(g), complex(g).conjugate()] if mirrored else [complex(g)])
    return np.array(ws), np.array(gs, dtype=complex)


def _is_real(mats: Matrices) -> bool:
    """All of A, B, C, D real: G(-jw) is the conjugate of G(jw), so searching w >= 0 is
    enough (the pencils' eigenvalues come in conjugate pairs, and so do their windows)."""
    return all(not np.iscomplexobj(x) or not np.any(x.imag) for x in mats)


def _siso_real_candidates(mats: Matrices, g0: np.ndarray | None = None) -> np.ndarray:
    """k > 0 with a pole of 1 + k G on the axis: G(jw) real negative, w a zero of G - G~
    (searched around the imaginary eigenvalues of its pencil)."""
    a, b, c, d = mats
    n = a.shape[0]
    aq = np.block([[a, np.zeros((n, n))], [np.zeros((n, n)), -a.conj().T]])
    bq, cq, dq = np.vstack([b, c.conj().T]), np.hstack([c, b.conj().T]), d - d.conj().T
    system = np.block([[aq, bq], [cq, dq]])
    descriptor = np.zeros_like(system, dtype=float)
    descriptor[: 2 * n, : 2 * n] = np.eye(2 * n)

    tf = _Transfer(mats)

    def phase_sine(w: np.ndarray) -> np.ndarray:
        g = tf.jw(w)[:, 0, 0]
        with np.errstate(invalid="ignore", divide="ignore"):  # G = 0: nan, no sign change
            return np.asarray(g.imag / np.abs(g))

    found: set[float] = set()
    eig, err = _eig_errors(system, descriptor)
    # real: a window at -w0 finds the k of the one at w0, and the point w = 0 is left to
    # _dc_gain (real arithmetic, exact k = -1 / G(0)): G(0) from the complex Schur form is
    # off by round-off of the unitary mixing, 1.9e-4 of a G(0) of -9.9e-13 on a 4-state
    # modal plant, whose spurious crossing at 1.011003e12 beside the true 1.0111915e12
    # left an interval no pole computation resolves (g* came out 1.5e-4 off)
    real = _is_real(mats)
    for w0, r in zip(*_near_axis(eig, _scale(a), err), strict=True):
        if w0 > 0 or not real:
            found.update(_roots_near(phase_sine, float(w0), float(r)))
    gw = tf.jw(_distinct(found))[:, 0, 0] if found else np.zeros(0, complex)
    real_negative = (gw.real < 0) & (np.abs(gw.imag) <= CHECK_TOL * np.abs(gw))
    ks = -1.0 / gw[real_negative].real
    dc = _dc_gain(mats) if g0 is None else float(g0[0, 0])
    dc = dc if real else np.nan
    return np.append(ks, -1.0 / dc) if dc < 0 else ks


def _dc_gain(mats: Matrices) -> float:
    """G(0) = D - C A^-1 B of a real SISO loop, in real arithmetic (nan with a pole at 0).

    A real pole of ``1 + k G`` passes through s = 0 exactly at ``k = -1 / G(0)``; the
    search above can miss it when a zero of G lies near the origin (then G(0) is tiny
    and its complex round-off looks like a phase)."""
    a, b, c, d = (np.real(x) for x in mats)
    try:
        x = np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        return float("nan")
    g0 = float((d - c @ x)[0, 0])
    return g0 if np.isfinite(g0) else float("nan")


def _mimo_real_candidates(mats: Matrices, g0: np.ndarray | None = None) -> np.ndarray:
    """Real k > 0 where A_cl(k) and conj(A_cl(k)) have eigenvalues jw, -jw (pencil in k)."""
    k0, bk, bc, ck, cc, dk, dc, i_nm, z_xw, z_wx, z_ww, _ = _kron_parts(mats)
    p0 = np.block([[k0, z_xw, z_xw], [-ck, i_nm, z_ww], [-cc, z_ww, i_nm]])
    p1 = np.block([[np.zeros_like(k0), -bk, -bc], [z_wx, dk, z_ww], [z_wx, z_ww, dc]])
    ks, err = _eig_errors(p0, -p1)
    keep = (ks.real > 0) & (np.abs(ks.imag) <= WINDOW_TOL * np.abs(ks))
    ks, err = ks[keep].real, err[keep]
    if not _is_real(mats):
        return np.asarray(ks)
    # a real pole through s = 0: det[I + k G(0)] = 0, k = -1 / mu for the real negative
    # eigenvalues mu of G(0) (real arithmetic); a pencil candidate within its round-off of
    # one is that crossing (the pencil put the crossing at 1.0111915e12 of a 2 x 2 modal
    # loop at 1.0111899e12, 1.6e-6 low)
    own = _dc_crossings(mats)
    dc = own if g0 is None else _negative_inverse_eigs(g0)
    both = np.concatenate([own, dc])
    same = np.any(np.abs(ks[:, None] - both[None, :]) <= 10 * err[:, None] + 1e-9 * both, axis=1)
    return np.concatenate([ks[~same], dc])


def _dc_crossings(mats: Matrices) -> np.ndarray:
    """Gains k > 0 with ``det[I + k G(0)] = 0`` of a real loop, ``G(0) = D - C A^-1 B`` in
    real arithmetic (none with a pole at 0)."""
    g0 = _dc_matrix(mats)
    return np.zeros(0) if g0 is None else _negative_inverse_eigs(g0)


def _dc_matrix(mats: Matrices) -> np.ndarray | None:
    """``G(0) = D - C A^-1 B`` of a real loop in real arithmetic (None with a pole at 0,
    or complex matrices)."""
    if not _is_real(mats):
        return None
    a, b, c, d = (np.real(x) for x in mats)
    if a.size == 0:
        return d
    try:
        with np.errstate(all="ignore"):
            g0 = d - c @ np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        return None
    return g0 if np.all(np.isfinite(g0)) else None


def _negative_inverse_eigs(g0: np.ndarray) -> np.ndarray:
    """``-1 / mu`` for the real negative eigenvalues mu of G(0): the gains k > 0 with
    ``det[I + k G(0)] = 0``."""
    mu = np.linalg.eigvals(g0)
    mu = mu[(mu.real < 0) & (np.abs(mu.imag) <= WINDOW_TOL * np.abs(mu))]
    return np.asarray(-1.0 / mu.real)


def real_gain_crossings(
    mats: Matrices, reduced: bool = False, origin: Matrices | None = None
) -> np.ndarray:
    """Sorted real gains k > 0 at which a closed-loop pole of ``u = -k y`` may change sides.

    Every gain where a pole of ``A - k B (I + k D)^-1 C`` reaches the imaginary axis, or
    passes through infinity (``I + k D`` singular), is in the list; a few extra gains
    (numerical candidates) may be too: between two consecutive entries the number of
    right-half-plane poles is constant, which is all a caller may rely on. The crossings
    are those of the minimal part (:func:`minimal`: a fixed mode never moves), within a
    factor ``GAIN_RANGE`` (1e12) of :func:`gain_scale`: below it ``A - k B C`` is A to
    round-off (a "crossing" there is an open-loop pole on the axis, at k = 0), above it
    the closed-loop matrix is ``k B C`` to round-off (its eigenvalues cannot place a pole
    within ``||k B C|| eps`` of the axis). The gains where ``I + k D`` is singular are
    always in. Independent loops (:func:`components` of the minimal part) are solved
    one by one, each with its own gain range, and their crossings merged.

    Parameters
    ----------
    mats : (A, B, C, D)
        A square loop G.
    reduced : bool
        ``mats`` is already ``minimal(balanced(...))[0]`` (skip that step).
    origin : (A, B, C, D), optional
        With ``reduced``, the realisation ``mats`` was reduced from: the gains where a
        real pole passes through s = 0 (``det[I + k G(0)] = 0``) come from its G(0),
        in real arithmetic, unrotated (a reduction's rotations move a G(0) of 6.7e-16,
        the constant term of a companion form's numerator, to -3.7e-13: a crossing at
        2.7e12 that the given plant does not have).

    Returns
    -------
    ndarray of float, increasing.
    """
    if not reduced:  # the fixed modes never cross: only G counts
        origin = balanced(mats)
        mats = minimal(origin)[0]
    g0 = _dc_matrix(origin) if origin is not None else None
    parts = [(restrict(mats, x, u), u) for x, u in components(mats) if u.size]
    if len(parts) > 1:  # independent loops: each in its own scale and gain range
        return _distinct_gains(
            np.concatenate(
                [
                    _loop_real_crossings(p, None if g0 is None else g0[np.ix_(u, u)])
                    for p, u in parts
                ]
            )  # fmt: skip
        )
    return _loop_real_crossings(mats, g0)


def _loop_real_crossings(mats: Matrices, g0: np.ndarray | None) -> np.ndarray:
    """:func:`real_gain_crossings` of one minimal loop, its DC crossings from ``g0``
    (its G(0), None: its own)."""
    a, b, c, d = mats
    if a.size == 0:
        ks = np.zeros(0)
    else:
        siso = b.shape[1] == 1
        ks = (_siso_real_candidates if siso else _mimo_real_candidates)(mats, g0)
        scale = gain_scale(mats)  # beyond the range, A - k B C is A (or k B C) to round-off
        ks = ks[(ks >= scale / GAIN_RANGE) & (ks <= scale * GAIN_RANGE)]
    de = np.linalg.eigvals(d) if d.size else np.zeros(0)
    de = de[(de.real < 0) & (np.abs(de.imag) <= WINDOW_TOL * np.abs(de))]
    return _distinct_gains(np.concatenate([ks, -1.0 / de.real]))


def _distinct_gains(ks: np.ndarray) -> np.ndarray:
    """The finite positive gains, sorted, those within 1e-9 (relative) of the previous
    one dropped."""
    ks = np.sort(ks)
    ks = ks[np.isfinite(ks) & (ks > 0)]
    if ks.size < 2:
        return np.asarray(ks)
    distinct = np.concatenate([[True], np.diff(ks) > 1e-9 * ks[1:]])
    return np.asarray(ks[distinct])  # (gains closer than 1e-9 relative are one)
