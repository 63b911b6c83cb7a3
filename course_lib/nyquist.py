"""Nyquist test for MIMO loops: the winding number of det[I + lambda G(s)].

python-control's Nyquist is SISO only and rejects complex gains, so this module maps
its own D-contour: up the imaginary axis from -jR to +jR, with small semicircles of
radius ``indent`` to the *right* of every pole of G on the axis (so those poles are
outside the contour), and back along the big semicircle through +R. The contour is
traversed clockwise, so the number of clockwise encirclements of the origin by
det[I + lambda G(s)] is ``N = Z - P``: Z closed-loop poles and P open-loop poles of G in
the right half plane. For a state-space G = (A, B, C, D) Sylvester's determinant
identity gives det[I + lambda G(s)] = det(I + lambda D) det(sI - A_cl) / det(sI - A),
A_cl = A - lambda B (I + lambda D)^{-1} C, so ``Z = N + P`` holds for any realisation.

The winding number is the total change of the argument along the contour divided by
2 pi; points are inserted wherever one step turns the argument by more than
``max_step`` rad, so the small semicircles (where det behaves like J / s^k) are mapped
in full instead of being drawn by hand.

Nothing depends on the realisation (:mod:`course_lib.nyquist_poles`). The matrices are
balanced first (an exact diagonal similarity), every open- and closed-loop pole carries
a bound on its own rounding error, "on the axis" means ``|Re p| <= axis_tol |p|`` plus
that bound, and poles merge into one cluster only when they are indistinguishable within
their bounds (a repeated pole split by rounding), never because they are close relative
to a norm. A closed-loop pole that ``eig(A_cl)`` cannot place (a modal realisation of a
high-gain loop) is taken from the loop's pencil instead. An axis cluster is one indented
point, with a radius between its uncertainty and the distance to every other open- or
closed-loop pole. Points are added to the axis around every pole close to it (a lightly
damped resonance), so that no turn of the argument falls between two points. Every
verdict is then checked against the closed-loop poles; a closed-loop pole on the axis or
inside an indentation is reported as not stable with a warning (the count is ill-posed
there), and a disagreement between the two counts is reported in the result
(``agrees``) with a warning.

Examples
--------
>>> import control as ct
>>> G = ct.tf([1.0], [1.0, 2.0, 1.0, 0.0])        # 1/(s (s+1)^2): integrator on the axis
>>> res = det_nyquist(G, 3.0)                      # critical gain 2
>>> res.count, res.open_loop_rhp, res.closed_loop_rhp, res.stable, res.agrees
(2, 0, 2, False, True)
>>> det_nyquist(G, 1.0).stable
True
>>> bool(abs(res.indent_poles[0]) < 1e-12)
True
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import TypeAlias, TypedDict, Unpack

import control as ct
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import ArrayLike

from . import _validate as v
from ._validate import LTI, Array, Gain, Integer, Positive, Real, Relation, checked
from .nyquist_poles import (
    _axis_clusters,
    _balanced,
    _closed_loop_on_axis,
    _closed_loop_poles,
    _default_radius,
    _indent_radii,
    eig_uncertain,
)

__all__ = [
    "DetNyquistResult",
    "NyquistAccuracyWarning",
    "state_space_matrices",
    "scaled_closed_loop",
    "axis_poles",
    "d_contour",
    "evaluate",
    "det_nyquist",
    "det_nyquist_many",
]

StateSpaceLike: TypeAlias = (
    "ct.StateSpace | ct.TransferFunction | tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]"
)
Matrices = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
_SYS = LTI(to="ss", square=True, tuple4=True)  # a square loop G, (A, B, C, D) too


class NyquistAccuracyWarning(RuntimeWarning):
    """The contour was not refined to ``max_step`` within ``max_iter`` passes, the winding
    count disagrees with the closed-loop eigenvalues, or a closed-loop pole lies on the
    imaginary axis to within rounding (the verdict is then ill-posed: not stable)."""


@dataclass
class DetNyquistResult:
    """Result of :func:`det_nyquist`.

    Attributes
    ----------
    count : int
        Clockwise encirclements of the origin by det[I + lambda G(s)] (``N``).
    open_loop_rhp : int
        Poles of G inside the contour, i.e. in the open right half plane (``P``).
    closed_loop_rhp : int
        ``Z = N + P``, the closed-loop poles inside the contour.
    stable : bool
        ``Z == 0``, no closed-loop eigenvalue in the right half plane, none on the axis or
        inside an indentation, and the curve clear of the origin (``min_abs > tol``).
    lam : complex
        The gain.
    contour : ndarray of complex
        Points s of the contour, in order (closed: last point equals the first).
    values : ndarray of complex
        det[I + lambda G(s)] at those points.
    segment : ndarray of int
        0 on the imaginary axis, 1 on a small semicircle, 2 on the big semicircle.
    indent_poles : ndarray of complex
        The imaginary-axis poles (cluster centres) that were indented around.
    min_abs : float
        Smallest |det| on the contour (near 0: a closed-loop pole on the contour).
    indent_radii : ndarray of float
        Radius of the semicircle around each of ``indent_poles``.
    closed_loop_poles : ndarray of complex
        Eigenvalues of A - lambda B (I + lambda D)^-1 C (the independent check), from the
        loop's pencil where those eigenvalues are too uncertain.
    eig_rhp : int
        Closed-loop eigenvalues with positive real part (beyond the axis tolerance).
    on_axis : bool
        A closed-loop pole on the imaginary axis (within ``axis_tol`` of its magnitude
        plus its rounding error) or inside an indentation: the count is ill-posed, the
        loop reported not stable (with a :class:`NyquistAccuracyWarning`).
    agrees : bool
        ``closed_loop_rhp`` equals the closed-loop eigenvalues inside the contour.
    """

    count: int
    open_loop_rhp: int
    closed_loop_rhp: int
    stable: bool
    lam: complex
    contour: np.ndarray = field(repr=False)
    values: np.ndarray = field(repr=False)
    segment: np.ndarray = field(repr=False)
    indent_poles: np.ndarray = field(repr=False)
    min_abs: float = 0.0
    indent_radii: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    closed_loop_poles: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    eig_rhp: int = 0
    on_axis: bool = False
    agrees: bool = True

    def plot(self, ax: Axes | None = None) -> Axes:
        """Draw det[I + lambda G] on the contour, radially log-compressed
        (w / |w| log(1 + |w|), which keeps the winding about 0), coloured by segment."""
        if ax is None:
            import matplotlib.pyplot as plt

            ax = plt.figure().add_subplot()
        w = self.values / np.maximum(np.abs(self.values), 1e-300) * np.log1p(np.abs(self.values))
        for kind, colour, name in ((0, "C0", "axis"), (1, "C3", "indent"), (2, "C2", "big arc")):
            sel = np.where(self.segment == kind, 1.0, np.nan)
            ax.plot((w * sel).real, (w * sel).imag, color=colour, lw=1.0, label=name)
        ax.plot([0], [0], "k+", ms=10, mew=2)
        ax.set_title(f"lambda = {self.lam:.3g}: N = {self.count}, Z = {self.closed_loop_rhp}")
        ax.set_aspect("equal", adjustable="datalim")
        return ax


@checked(sys=_SYS)
def state_space_matrices(sys: StateSpaceLike) -> Matrices:
    """(A, B, C, D) of a square loop, complex allowed.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or tuple (A, B, C, D)
        A MIMO TransferFunction is realised entry by entry (not minimal).

    Returns
    -------
    A, B, C, D : ndarray
        Shapes (n, n), (n, m), (m, n), (m, m).
    """
    mats = (sys.A, sys.B, sys.C, sys.D) if isinstance(sys, ct.StateSpace) else sys
    a, b, c, d = (np.asarray(x) for x in mats)  # checked by the LTI rule
    return a, b, c, d


def _closed_loop(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, lams: np.ndarray
) -> np.ndarray:
    """A - lam B (I + lam D)^-1 C for every lam: shape (k, n, n)."""
    lams = np.asarray(lams, dtype=complex).reshape(-1)
    if not np.any(d):
        out = a[None] - lams[:, None, None] * (b @ c)[None]
    else:
        core = np.eye(d.shape[0])[None] + lams[:, None, None] * d[None]
        if np.any(np.abs(np.linalg.det(core)) < 1e-12):
            raise ValueError("lam makes I + lam D singular: the loop is not well posed")
        gain = np.linalg.solve(core, np.broadcast_to(c, (lams.size,) + c.shape))
        out = a[None] - lams[:, None, None] * (b[None] @ gain)
    if not (np.iscomplexobj(a) or np.iscomplexobj(b) or np.iscomplexobj(c) or np.iscomplexobj(d)):
        if np.all(lams.imag == 0):
            out = out.real
    return np.asarray(out)


@checked(sys=_SYS, lam=Array(complex=True))
def scaled_closed_loop(sys: StateSpaceLike, lam: ArrayLike) -> np.ndarray:
    """State matrix of the loop closed through the gain lambda: u = -lam y.

    The closed-loop poles are the zeros of det[I + lam G(s)]:
    ``A_cl = A - lam B (I + lam D)^-1 C``.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or tuple (A, B, C, D)
        The square loop G.
    lam : complex or array of complex
        One gain, or several (any shape, flattened).

    Returns
    -------
    ndarray
        ``A_cl``, shape (n, n) for a scalar ``lam``, (k, n, n) for k gains.

    Examples
    --------
    >>> import control as ct
    >>> scaled_closed_loop(ct.ss(-1.0, 1.0, 1.0, 0.0), 2.0)
    array([[-3.]])
    """
    a, b, c, d = state_space_matrices(sys)
    out = _closed_loop(a, b, c, d, np.asarray(lam))
    return out[0] if np.ndim(lam) == 0 else out


@checked(A=v.Square(complex=True), tol=Positive())
def axis_poles(A: ArrayLike, tol: float = 1e-7) -> np.ndarray:
    """The imaginary-axis poles of A: centres of eigenvalue clusters on the axis.

    A is balanced first (an exact diagonal similarity), each eigenvalue's rounding error
    is bounded (:func:`course_lib.nyquist_poles.eig_uncertain`), eigenvalues
    indistinguishable within those bounds form one cluster (a repeated pole split by
    rounding), and a cluster is on the axis
    when ``|Re c| <= tol |c|`` plus its uncertainty. So the answer does not depend on the
    realisation (a companion matrix of norm 1e20 gives the poles of its modal form).

    Parameters
    ----------
    A : (n, n) array_like
        Finite square matrix (complex allowed).
    tol : float
        Tolerance for "on the axis", relative to each pole's own magnitude; > 0.

    Returns
    -------
    ndarray of complex
        ``1j * w`` for each distinct axis frequency ``w``, increasing.

    Examples
    --------
    >>> import control as ct
    >>> w = axis_poles(ct.ss(ct.tf([1.0], [1.0, 0.0, 4.0, 0.0])).A).imag  # s (s^2 + 4)
    >>> [round(float(x), 9) + 0.0 for x in w]
    [-2.0, 0.0, 2.0]
    """
    arr = np.asarray(A)
    if arr.size:
        arr = _balanced((arr, np.zeros((arr.shape[0], 0)), np.zeros((0, arr.shape[0])),
                        np.zeros((0, 0))))[0]  # fmt: skip
    eig, unc = eig_uncertain(arr[None])
    return _axis_clusters(eig[0], unc[0], tol)[0]


def _axis_segment(w0: float, w1: float, scale: float, n: int) -> np.ndarray:
    """Points j w from w0 to w1 (w0 < w1), log-like spacing about 0 (asinh map)."""
    u = np.linspace(np.arcsinh(w0 / scale), np.arcsinh(w1 / scale), n)
    return 1j * scale * np.sinh(u)


def _axis_points(poles_on_axis: np.ndarray, indent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The frequencies of the axis poles, increasing, and one indentation radius each."""
    ws = np.sort(poles_on_axis.imag)
    return ws, np.broadcast_to(np.asarray(indent, float), ws.shape)


def _contour_fits(poles_on_axis: np.ndarray, radius: float, indent: np.ndarray) -> None:
    """The semicircles must fit: one radius or one per pole, inside the big semicircle
    and not overlapping."""
    if indent.size not in (1, poles_on_axis.size):
        raise ValueError(f"indent must be one radius or one per pole, got {indent.size}")
    ws, radii = _axis_points(poles_on_axis, indent)
    if ws.size and np.max(np.abs(ws) + radii) >= radius:
        raise ValueError(
            "radius must exceed every imaginary-axis pole by more than indent: poles_on_axis "
            f"reach |Im p| = {np.max(np.abs(ws))!r}, radius = {radius!r}, indent = {indent!r}"
        )
    if np.any(np.diff(ws) <= radii[1:] + radii[:-1]):
        raise ValueError("indent must be smaller than half the gap between imaginary-axis poles")


@checked(
    poles_on_axis=Array(complex=True, ndim=1),
    radius=Positive(),
    indent=Array(positive=True),
    n=Integer(minimum=8),
    relations=[Relation(_contour_fits, ("poles_on_axis", np.array([20j])))],
)
def d_contour(
    poles_on_axis: ArrayLike, radius: float, indent: ArrayLike, n: int = 400
) -> tuple[list[np.ndarray], list[int]]:
    """The clockwise D-contour as a list of pieces, each a 1-D array of points s.

    Parameters
    ----------
    poles_on_axis : array of complex
        Imaginary-axis poles to indent around (to the right), e.g. from :func:`axis_poles`;
        finite, 1-D, only the imaginary parts are used.
    radius : float
        Radius R of the big semicircle (> every |pole| + indent).
    indent : float or array of float
        Radius of the small semicircles (> 0), one for all poles or one per pole (in the
        order of increasing Im); neighbouring semicircles must not overlap.
    n : int
        Points per piece before refinement (>= 8).

    Returns
    -------
    pieces : list of arrays
        Consecutive pieces; each piece starts where the previous one ended.
    kinds : list of int
        0 axis, 1 small semicircle, 2 big semicircle, per piece.
    """
    ws, radii = _axis_points(np.asarray(poles_on_axis), np.asarray(indent))
    scale = float(np.min(radii)) if ws.size else float(np.asarray(indent).min(initial=1.0))
    pieces: list[np.ndarray] = []
    kinds: list[int] = []
    start = -radius
    for w, r in zip(ws, radii, strict=True):
        pieces.append(_axis_segment(start, w - r, scale, n))
        kinds.append(0)
        pieces.append(1j * w + r * np.exp(1j * np.linspace(-np.pi / 2, np.pi / 2, n)))
        kinds.append(1)
        start = w + r
    pieces.append(_axis_segment(start, radius, scale, n))
    kinds.append(0)
    pieces.append(radius * np.exp(1j * np.linspace(np.pi / 2, -np.pi / 2, n)))
    kinds.append(2)
    return pieces, kinds


@checked(
    A=v.Square(complex=True, n="n"),
    B=Array(shape=("n", "m"), complex=True),
    C=Array(shape=("p", "n"), complex=True),
    D=Array(shape=("p", "m"), complex=True),
    s=Array(complex=True),
)
def evaluate(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, s: ArrayLike) -> np.ndarray:
    """G(s) = C (sI - A)^{-1} B + D at the points ``s``; shape (len(s), p, m).

    Parameters
    ----------
    A, B, C, D : array_like
        Finite state-space matrices, shapes (n, n), (n, m), (p, n) and (p, m); complex
        allowed.
    s : array of complex
        Finite points (any shape, flattened), none of them an eigenvalue of ``A``.

    Returns
    -------
    ndarray of complex, shape (s.size, p, m)
    """
    try:
        return _evaluate(np.asarray(A), np.asarray(B), np.asarray(C), np.asarray(D), np.asarray(s))
    except np.linalg.LinAlgError as exc:
        raise ValueError("s must not contain an eigenvalue of A (a pole of G)") from exc


def _evaluate(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, s: np.ndarray
) -> np.ndarray:
    s = np.asarray(s, dtype=complex).ravel()
    n = a.shape[0]
    m_ = s[:, None, None] * np.eye(n)[None] - a[None]
    x = np.linalg.solve(m_, np.broadcast_to(b, (s.size,) + b.shape))
    return np.asarray(c[None] @ x + d[None])


def _charpoly_coeffs(g: np.ndarray) -> np.ndarray:
    """e_k(G(s)), k = 0..m, so that det(I + lam G) = sum_k lam^k e_k; shape (m+1, N)."""
    m = g.shape[-1]
    if m == 1:
        return np.stack([np.ones(g.shape[0], complex), g[:, 0, 0]])
    if m == 2:
        tr = g[:, 0, 0] + g[:, 1, 1]
        dt = g[:, 0, 0] * g[:, 1, 1] - g[:, 0, 1] * g[:, 1, 0]
        return np.stack([np.ones(g.shape[0], complex), tr, dt])
    eig = np.linalg.eigvals(g)  # (N, m): elementary symmetric polynomials of the eigenvalues
    poly = np.zeros((g.shape[0], m + 1), complex)
    poly[:, 0] = 1.0
    for j in range(m):
        poly[:, 1:] = poly[:, 1:] + eig[:, j : j + 1] * poly[:, :-1]
    return np.asarray(poly.T)


def _det_values(coeffs: np.ndarray, lams: np.ndarray) -> np.ndarray:
    """det[I + lam G(s)] for every lam (rows) and s (columns)."""
    out = np.zeros((lams.size, coeffs.shape[1]), complex)
    for k in range(coeffs.shape[0] - 1, -1, -1):  # Horner in lam
        out = out * lams[:, None] + coeffs[k][None]
    return out


SEED_OFFSETS = np.array([-4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0])
"""Where extra axis points go around a pole close to the axis: ``Im p + |Re p| x`` these."""


def _seeded(pieces: list[np.ndarray], kinds: list[int], roots: np.ndarray) -> list[np.ndarray]:
    """The axis pieces with points added around every pole or zero of det[I + lam G] in
    ``roots`` whose distance to the axis is below the local spacing of the points: there
    the argument turns by pi within one step, and a pole-zero pair on both sides of the
    axis by 2 pi, which no step-size test could see."""
    axis = np.concatenate([p.imag for p, k in zip(pieces, kinds, strict=True) if k == 0])
    sigma, omega = np.abs(roots.real), roots.imag
    k = np.clip(np.searchsorted(axis, omega), 1, axis.size - 1)
    gap = axis[k] - axis[k - 1]
    near = (sigma < gap) & (sigma > 0) & (np.abs(omega) < axis[-1])
    if not near.any():
        return pieces
    seeds = (omega[near, None] + sigma[near, None] * SEED_OFFSETS[None, :]).ravel()
    out = []
    for piece, kind in zip(pieces, kinds, strict=True):
        if kind == 0:
            lo, hi = piece[0].imag, piece[-1].imag
            extra = seeds[(seeds > lo) & (seeds < hi)]
            piece = 1j * np.unique(np.concatenate([piece.imag, extra])) if extra.size else piece
        out.append(piece)
    return out


@dataclass
class _Contour:
    s: np.ndarray
    kinds: np.ndarray
    vals: np.ndarray
    converged: np.ndarray  # per gain
    turn: np.ndarray  # per gain: the total (signed) change of the argument


def _phase_steps(vals: np.ndarray) -> np.ndarray:
    """arg v[k+1] - arg v[k] (wrapped to [-pi, pi]) between neighbouring points, per row;
    0 at a zero."""
    unit = vals / np.where(vals == 0, 1.0, np.abs(vals))
    return np.angle(unit[:, 1:] * unit[:, :-1].conj())


def _refined(mats: Matrices, lams: np.ndarray, pieces: list[np.ndarray], kinds: list[int],
             centres: np.ndarray, radii: np.ndarray, radius: float, max_step: float,
             max_iter: int) -> _Contour:  # fmt: skip
    """Contour points, kinds and det values (rows = lams), refined until every step of the
    argument is below ``max_step`` (only the new steps are recomputed in each pass)."""
    s = np.concatenate(pieces)
    kind_arr = np.concatenate([np.full(p.size, k) for p, k in zip(pieces, kinds, strict=True)])
    vals = _det_values(_charpoly_coeffs(_evaluate(*mats, s)), lams)
    step = _phase_steps(vals)
    joint = np.abs(s[1:] - s[:-1]) == 0  # never subdivide the joint between two pieces
    for _ in range(max_iter):
        bad = np.any(np.abs(step) > max_step, axis=0) & ~joint
        if not np.any(bad):
            return _Contour(s, kind_arr, vals, np.ones(lams.size, bool), step.sum(axis=1))
        idx = np.nonzero(bad)[0]
        mids = _midpoints(s, kind_arr, idx, centres, radii, radius)
        new = _det_values(_charpoly_coeffs(_evaluate(*mats, mids)), lams)
        both = np.stack([vals[:, idx], new, vals[:, idx + 1]], axis=2)  # (lams, bad, 3)
        halves = _phase_steps(both.reshape(-1, 3)).reshape(lams.size, idx.size, 2)
        step[:, idx] = halves[:, :, 0]
        step = np.insert(step, idx + 1, halves[:, :, 1], axis=1)
        joint = np.insert(joint, idx + 1, False)
        s = np.insert(s, idx + 1, mids)
        kind_arr = np.insert(kind_arr, idx + 1, kind_arr[idx])
        vals = np.insert(vals, idx + 1, new, axis=1)
    ok = ~np.any((np.abs(step) > max_step) & ~joint[None, :], axis=1)
    return _Contour(s, kind_arr, vals, ok, step.sum(axis=1))


def _midpoints(s: np.ndarray, kinds: np.ndarray, idx: np.ndarray, centres: np.ndarray,
               radii: np.ndarray, radius: float) -> np.ndarray:  # fmt: skip
    """Midpoints in the contour's own parameter (frequency on the axis, angle on arcs)."""
    s0, s1 = s[idx], s[idx + 1]
    out = np.empty(idx.size, complex)
    k = kinds[idx]
    axis = k == 0
    out[axis] = 0.5 * (s0[axis] + s1[axis])
    big = k == 2
    out[big] = radius * np.exp(1j * 0.5 * (np.angle(s0[big]) + np.angle(s1[big])))
    small = np.nonzero(k == 1)[0]
    if small.size:
        j = np.argmin(np.abs(centres[None, :] - 0.5 * (s0[small] + s1[small])[:, None]), axis=1)
        ph = 0.5 * (np.angle(s0[small] - centres[j]) + np.angle(s1[small] - centres[j]))
        out[small] = centres[j] + radii[j] * np.exp(1j * ph)
    return out


def _verdicts(con: _Contour, cl: np.ndarray, cl_on: np.ndarray, p_rhp: int,
              tol: float) -> dict[str, np.ndarray]:  # fmt: skip
    """Winding counts of every gain (rows of ``con.vals``) and their check against the
    closed-loop eigenvalues ``cl`` (rows), vectorised."""
    count = -np.rint(con.turn / (2 * np.pi)).astype(int)
    z = count + p_rhp
    rhp = (cl.real > 0) & ~cl_on
    z_eig = rhp.sum(axis=1)
    on_axis = cl_on.any(axis=1)
    mn = np.min(np.abs(con.vals), axis=1)
    stable = (z == 0) & (z_eig == 0) & ~on_axis & (mn > tol)
    return dict(count=count, closed_loop_rhp=z, stable=stable, min_abs=mn, eig_rhp=z_eig,
                on_axis=on_axis, agrees=z == z_eig)  # fmt: skip


def _warn(lams: np.ndarray, ver: dict[str, np.ndarray], cl: np.ndarray, cl_on: np.ndarray,
          converged: np.ndarray, max_iter: int, max_step: float) -> None:  # fmt: skip
    """One warning per kind of doubt, naming the gains concerned."""

    def names(mask: np.ndarray) -> str:
        return ", ".join(f"{lam:.6g}" for lam in lams[mask][:5]) + (
            " ..." if mask.sum() > 5 else ""
        )

    clear = ~ver["on_axis"]
    if np.any(ver["on_axis"]):
        where = ", ".join(f"{p:.3g}" for p in cl[cl_on][:4])
        warnings.warn(
            f"det_nyquist: lam = {names(ver['on_axis'])}: a closed-loop pole lies on the "
            f"imaginary axis to within rounding, or inside an indentation (s = {where}): the "
            "loop is at best marginally stable and its winding count is ill-posed; reported "
            "as not stable (on_axis=True)",
            NyquistAccuracyWarning, stacklevel=4,
        )  # fmt: skip
    if np.any(~converged & clear):
        warnings.warn(
            f"det_nyquist: lam = {names(~converged & clear)}: max_iter = {max_iter} refinement "
            f"passes did not bring every step of the argument below max_step = {max_step}; "
            "raise max_iter or n",
            NyquistAccuracyWarning, stacklevel=4,
        )  # fmt: skip
    if np.any(~ver["agrees"] & clear):
        bad = ~ver["agrees"] & clear
        warnings.warn(
            f"det_nyquist: lam = {names(bad)}: the winding count gives Z = "
            f"{ver['closed_loop_rhp'][bad].tolist()[:5]} but the closed loop has "
            f"{ver['eig_rhp'][bad].tolist()[:5]} eigenvalues inside the contour (see the "
            "result's 'agrees')",
            NyquistAccuracyWarning, stacklevel=4,
        )  # fmt: skip


_NYQ_RULES: dict[str, v.Rule] = dict(
    radius=Positive(optional=True), indent=Positive(optional=True), n=Integer(minimum=8),
    max_step=Real(low=0.0, high=np.pi / 2, low_open=True), max_iter=Integer(minimum=1),
    tol=Positive(), axis_tol=Positive(),
)  # fmt: skip


class _Options(TypedDict, total=False):
    """The keyword options of :func:`det_nyquist_many`, passed on by :func:`det_nyquist`."""

    radius: float | None
    indent: float | None
    n: int
    max_step: float
    max_iter: int
    tol: float
    axis_tol: float


@checked(sys=_SYS, lams=Array(complex=True, ndim=1, min_size=1), **_NYQ_RULES)
def det_nyquist_many(
    sys: StateSpaceLike,
    lams: ArrayLike,
    *,
    radius: float | None = None,
    indent: float | None = None,
    n: int = 150,
    max_step: float = 0.3,
    max_iter: int = 40,
    tol: float = 1e-9,
    axis_tol: float = 1e-7,
) -> list[DetNyquistResult]:
    """:func:`det_nyquist` for several gains on one shared contour (G is evaluated once).

    The indentation radii are chosen clear of the closed-loop poles of every gain.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or tuple (A, B, C, D)
        The square loop transfer matrix G(s) (e.g. P(s) K(s)); complex matrices allowed.
    lams : array_like
        A non-empty 1-D array of finite gains (real or complex): Laplacian eigenvalues,
        complex for a directed graph.
    radius : float, optional
        Big-semicircle radius (> 0); must exceed every open- and closed-loop pole
        magnitude. Default 10 (1 + max(||A_cl||, |eig A|)), which bounds every closed-loop
        pole.
    indent : float, optional
        Radius of the small semicircles around imaginary-axis poles of G (> 0); must lie
        between the spread of each axis-pole cluster and the distance to the nearest other
        open- or closed-loop pole. Default per cluster: min(1e-3, 0.05 x that distance),
        kept above the cluster.
    n : int
        Points per contour piece before refinement, >= 8 (default 150).
    max_step : float
        Largest argument change allowed between neighbouring points, rad, in (0, pi/2]
        (default 0.3).
    max_iter : int
        Refinement passes, >= 1 (default 40); a :class:`NyquistAccuracyWarning` says when
        they run out before ``max_step`` is met.
    tol : float
        |det| below this on the contour counts as a closed-loop pole on the contour; > 0.
    axis_tol : float
        Tolerance for "on the imaginary axis", relative to each pole's own magnitude (and
        added to the pole's rounding error bound); > 0.

    Returns
    -------
    list of DetNyquistResult
        One per gain, in the order of ``lams``.
    """
    mats = _balanced(state_space_matrices(sys))
    lams = np.asarray(lams, dtype=complex)
    eig, unc = eig_uncertain(mats[0])
    acl = _closed_loop(*mats, lams)
    cl, cl_unc = _closed_loop_poles(mats, lams, acl, axis_tol)
    biggest = float(max(np.max(np.abs(eig), initial=0.0), np.max(np.abs(cl), initial=0.0)))
    if radius is None:
        radius = _default_radius(*mats, lams, acl, eig)
    elif radius <= biggest:
        raise ValueError(
            f"radius must exceed every open- and closed-loop pole magnitude ({biggest:.6g}) so "
            f"that the contour encloses the right half plane's poles, got {radius!r}"
        )
    centres, inner, member = _axis_clusters(eig, unc, axis_tol)
    radii = _indent_radii(centres, inner, np.concatenate([eig[~member], cl.ravel()]), indent)
    cl_on = _closed_loop_on_axis(cl, cl_unc, axis_tol, centres, radii)
    pieces, kinds = d_contour(centres, radius, radii, n)
    pieces = _seeded(pieces, kinds, np.concatenate([eig[~member], cl[~cl_on]]))
    con = _refined(mats, lams, pieces, kinds, centres, radii, radius, max_step, max_iter)
    p_rhp = int(np.sum((eig.real > 0) & ~member))
    ver = _verdicts(con, cl, cl_on, p_rhp, tol)
    _warn(lams, ver, cl, cl_on, con.converged, max_iter, max_step)
    return [
        DetNyquistResult(
            count=int(ver["count"][i]), open_loop_rhp=p_rhp,
            closed_loop_rhp=int(ver["closed_loop_rhp"][i]), stable=bool(ver["stable"][i]),
            lam=complex(lam), contour=con.s, values=con.vals[i], segment=con.kinds,
            indent_poles=centres, min_abs=float(ver["min_abs"][i]), indent_radii=radii,
            closed_loop_poles=cl[i], eig_rhp=int(ver["eig_rhp"][i]),
            on_axis=bool(ver["on_axis"][i]), agrees=bool(ver["agrees"][i]),
        )
        for i, lam in enumerate(lams)
    ]  # fmt: skip


# Only lam is declared here: sys and the options are declared (and checked) once, by
# det_nyquist_many, which this passes them on to.
@checked(lam=Gain())
def det_nyquist(
    sys: StateSpaceLike, lam: complex = 1.0, **options: Unpack[_Options]
) -> DetNyquistResult:
    """Winding number of det[I + lam G(s)] about the origin on an indented D-contour.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or tuple (A, B, C, D)
        The square loop transfer matrix G(s) (e.g. P(s) K(s)); complex matrices allowed.
    lam : complex
        Gain multiplying G (a Laplacian eigenvalue; complex for a directed graph); a finite
        real or complex scalar.
    **options
        ``radius``, ``indent``, ``n``, ``max_step``, ``max_iter``, ``tol`` and
        ``axis_tol``, keyword only, as in :func:`det_nyquist_many` (the contour's big and
        small radii, its resolution and refinement, and the tolerances).

    Returns
    -------
    DetNyquistResult
        ``count`` (clockwise), ``open_loop_rhp`` (P), ``closed_loop_rhp`` (Z = N + P),
        the contour and the curve, and the check against the closed-loop eigenvalues
        (``closed_loop_poles``, ``eig_rhp``, ``on_axis``, ``agrees``).
    """
    return det_nyquist_many(sys, np.array([lam]), **options)[0]
