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

from .nyquist import evaluate, scaled_closed_loop

Matrices = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: ``| |g| - 1 |`` (unit-gain) or ``|Im G| / |G|`` (real gain) accepted for a candidate.
CHECK_TOL = 1e-6
#: off-axis (or off-circle, off-real-line) distance, relative, kept as a candidate.
CANDIDATE_TOL = 1e-4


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


def _eigvals(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Finite (generalized) eigenvalues, infinite ones dropped."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        eig = scipy.linalg.eigvals(a, b) if b is not None else np.linalg.eigvals(a)
    return np.asarray(eig[np.isfinite(eig)])


def _near_axis(eig: np.ndarray, scale: float) -> np.ndarray:
    """The imaginary parts w of the eigenvalues within CANDIDATE_TOL |.| of the axis (an
    eigenvalue below 1e-10 ``scale`` in modulus counts as on the axis, at w = 0)."""
    keep = np.abs(eig.real) <= CANDIDATE_TOL * np.abs(eig) + 1e-10 * scale
    return np.where(np.abs(eig[keep]) <= 1e-10 * scale, 0.0, eig[keep].imag)


def _scale(a: np.ndarray) -> float:
    """The frequency scale ||A|| of a realisation (1 for A = 0)."""
    nrm = float(np.linalg.norm(a, 1)) if a.size else 0.0
    return nrm if nrm > 0 else 1.0


def _polish(f: Callable[[float], float], w: float) -> float:
    """A sign change of ``f`` within a relative 1e-8 .. 1e-4 of ``w`` solved to round-off
    (Brent); ``w`` unchanged where there is none (a tangency, or w = 0)."""
    if w == 0:
        return w
    for rel in (1e-8, 1e-6, 1e-4):
        lo, hi = w - rel * abs(w), w + rel * abs(w)
        f_lo, f_hi = f(lo), f(hi)
        if np.isfinite(f_lo) and np.isfinite(f_hi) and f_lo * f_hi < 0:
            return float(scipy.optimize.brentq(f, lo, hi, xtol=1e-15 * abs(w), rtol=1e-15))
    return w


def _response(mats: Matrices, w: float) -> np.ndarray:
    """G(jw) (m x m); all-nan at a pole of G."""
    try:
        return np.asarray(evaluate(*mats, np.array([1j * w]))[0])
    except ValueError:
        return np.full(mats[3].shape, np.nan, dtype=complex)


def _siso_unit_candidates(mats: Matrices, lam: complex) -> np.ndarray:
    """w with |lam G(jw)| = 1: imaginary eigenvalues of the Hamiltonian of 1 - L~L."""
    a, b, c, d = mats
    b, d = lam * b, lam * d  # L = lam G
    n = a.shape[0]
    at, bt, ct_, dt = -a.conj().T, c.conj().T, -b.conj().T, d.conj().T  # L~
    ap = np.block([[a, np.zeros((n, n))], [bt @ c, at]])  # L~ L in series
    bp, cp, dp = np.vstack([b, bt @ d]), np.hstack([dt @ c, ct_]), (dt @ d)[0, 0]
    return _near_axis(_eigvals(ap + bp @ cp / (1.0 - dp)), _scale(a))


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


def _mimo_unit_candidates(mats: Matrices, lam: complex) -> np.ndarray:
    """w where A_cl(lam z), |z| = 1, has the eigenvalue jw (Kronecker pencil in z)."""
    k0, bk, bc, ck, cc, dk, dc, i_nm, z_xw, z_wx, z_ww, _ = _kron_parts(mats)
    lc = np.conj(lam)
    p0 = np.block([[k0, z_xw, -lc * bc], [-ck, i_nm, z_ww], [-cc, z_ww, lc * dc]])
    p1 = np.block([[np.zeros_like(k0), -lam * bk, z_xw], [z_wx, lam * dk, z_ww], [z_wx, z_ww, i_nm]])
    zs = _eigvals(p0, -p1)
    zs = zs[np.abs(np.abs(zs) - 1.0) <= CANDIDATE_TOL]
    scale = _scale(mats[0])
    out = [_near_axis(np.linalg.eigvals(scaled_closed_loop(mats, lam * z / abs(z))), scale) for z in zs]
    return np.concatenate([np.zeros(0), *out])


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
    """
    mats = balanced(mats)
    siso = mats[1].shape[1] == 1
    if mats[0].size == 0:  # a static gain: |lam D| is constant, no crossing
        return np.zeros(0), np.zeros(0, dtype=complex)
    cand = _siso_unit_candidates(mats, lam) if siso else _mimo_unit_candidates(mats, lam)
    ws, gs = [], []
    for w0 in np.unique(cand[cand != 0]):
        eig0 = _unit_eigs(mats, lam, w0)
        for g0 in eig0[np.abs(np.abs(eig0) - 1.0) <= 1e3 * CHECK_TOL]:  # polished, then checked

            def log_mag(x: float, g0: complex = g0) -> float:
                eig = _unit_eigs(mats, lam, x)  # the branch through g0, log |g| on it
                return float(np.log(np.abs(eig[np.argmin(np.abs(eig - g0))])))

            w = _polish(log_mag, float(w0))
            eig = _unit_eigs(mats, lam, w)
            g = complex(eig[np.argmin(np.abs(eig - g0))])
            if abs(abs(g) - 1.0) <= CHECK_TOL:
                ws.append(w)
                gs.append(g)
    return np.array(ws), np.array(gs, dtype=complex)


def _unit_eigs(mats: Matrices, lam: complex, w: float) -> np.ndarray:
    """Eigenvalues of lam G(jw) (nan at a pole: |G| is infinite there)."""
    resp = _response(mats, w)
    if not np.all(np.isfinite(resp)):
        return np.full(resp.shape[0], np.nan, dtype=complex)
    return np.asarray(np.linalg.eigvals(lam * resp))


def _siso_real_candidates(mats: Matrices) -> np.ndarray:
    """k > 0 with a pole of 1 + k G on the axis: G(jw) real negative, w a zero of G - G~."""
    a, b, c, d = mats
    n = a.shape[0]
    aq = np.block([[a, np.zeros((n, n))], [np.zeros((n, n)), -a.conj().T]])
    bq, cq, dq = np.vstack([b, c.conj().T]), np.hstack([c, b.conj().T]), d - d.conj().T
    system = np.block([[aq, bq], [cq, dq]])
    descriptor = np.zeros_like(system, dtype=float)
    descriptor[: 2 * n, : 2 * n] = np.eye(2 * n)
    ks = []
    for w0 in np.unique(_near_axis(_eigvals(system, descriptor), _scale(a))):
        w = _polish(lambda x: float(_response(mats, x)[0, 0].imag), float(w0))
        gw = complex(_response(mats, w)[0, 0])
        if gw.real < 0 and abs(gw.imag) <= CHECK_TOL * abs(gw):
            ks.append(-1.0 / gw.real)
    return np.array(ks)


def _mimo_real_candidates(mats: Matrices) -> np.ndarray:
    """Real k > 0 where A_cl(k) and conj(A_cl(k)) have eigenvalues jw, -jw (pencil in k)."""
    k0, bk, bc, ck, cc, dk, dc, i_nm, z_xw, z_wx, z_ww, _ = _kron_parts(mats)
    p0 = np.block([[k0, z_xw, z_xw], [-ck, i_nm, z_ww], [-cc, z_ww, i_nm]])
    p1 = np.block([[np.zeros_like(k0), -bk, -bc], [z_wx, dk, z_ww], [z_wx, z_ww, dc]])
    ks = _eigvals(p0, -p1)
    keep = (ks.real > 0) & (np.abs(ks.imag) <= CANDIDATE_TOL * np.abs(ks))
    return np.asarray(ks[keep].real)


def real_gain_crossings(mats: Matrices) -> np.ndarray:
    """Sorted real gains k > 0 at which a closed-loop pole of ``u = -k y`` may change sides.

    Every gain where a pole of ``A - k B (I + k D)^-1 C`` reaches the imaginary axis, or
    passes through infinity (``I + k D`` singular), is in the list; a few extra gains
    (numerical candidates) may be too: between two consecutive entries the number of
    right-half-plane poles is constant, which is all a caller may rely on.

    Parameters
    ----------
    mats : (A, B, C, D)
        A square loop G.

    Returns
    -------
    ndarray of float, increasing.
    """
    mats = balanced(mats)
    a, b, c, d = mats
    if a.size == 0:
        ks = np.zeros(0)
    else:
        ks = _siso_real_candidates(mats) if b.shape[1] == 1 else _mimo_real_candidates(mats)
    de = np.linalg.eigvals(d) if d.size else np.zeros(0)
    de = de[(de.real < 0) & (np.abs(de.imag) <= CANDIDATE_TOL * np.abs(de))]
    ks = np.concatenate([ks, -1.0 / de.real])
    return np.unique(ks[np.isfinite(ks) & (ks > 0)])
