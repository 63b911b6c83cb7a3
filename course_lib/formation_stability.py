"""Stability of a vehicle formation: the per-eigenvalue test and its cross-checks.

The formation loop is ``u = K(s)(Z_ref - (L kron I) Y)`` with ``Y = P(s) u``; by the
theorem of Fax and Murray it is stable iff every loop ``det[I + lambda_i P(s) K(s)]``,
one per nonzero eigenvalue ``lambda_i`` of L, is stable. This module builds the vehicle
loop ``G = P K`` (:func:`loop_transfer`), runs the determinant Nyquist test per
eigenvalue and checks it against the closed-loop poles (:func:`verdicts`), against the
whole interconnected loop (:func:`brute_force_poles`), and gives the margins: the
largest gain (:func:`max_stable_gain`) and the largest sensing delay
(:func:`delay_margin`).

Examples
--------
>>> import control as ct
>>> import numpy as np
>>> g = ct.ss(ct.tf([2.0], [1.0, 1.0]))           # |g(jw)| = 1 at w = sqrt(3)
>>> bool(np.isclose(delay_margin(g, 1.0), (np.pi - np.arctan(np.sqrt(3))) / np.sqrt(3)))
True
>>> [r.stable for r in verdicts(g, [0.5, 2.0])]
[True, True]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypeAlias

import control as ct
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ._crossings import (
    balanced,
    components,
    doubtful_poles,
    gain_scale,
    minimal,
    polish_poles,
    real_gain_crossings,
    restrict,
    unit_gain_crossings,
)
from ._validate import LTI, Array, Gain, Instance, Integer, Positive, checked
from .graphs import check_laplacian
from .nyquist import (
    StateSpaceLike,
    det_nyquist_many,
    scaled_closed_loop,
    state_space_matrices,
)
from .nyquist_poles import _closed_loop_poles
from .pid import PID

__all__ = [
    "loop_transfer",
    "lambda_loop_poles",
    "Verdict",
    "verdicts",
    "brute_force_poles",
    "brute_force_stable",
    "delay_margin",
    "max_stable_gain",
    "UnresolvedLoop",
    "max_real_per_eigenvalue",
    "ring_verdict",
]

Matrices: TypeAlias = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
LOOP = LTI(to="ss", square=True, tuple4=True)  # the rule of every ``loop`` parameter
GAINS = Array(ndim=1, complex=True)  # the rule of every ``lams`` parameter (1-D gains)


class ScalarGain(Gain):
    """:class:`~course_lib._validate.Gain`, also taking a one-element array."""

    def check(self, name: str, value: Any) -> complex:
        if isinstance(value, np.ndarray) and value.size == 1 and value.dtype != object:
            value = value.reshape(()).item()
        if isinstance(value, np.ndarray):
            raise ValueError(f"{name} must be a single (scalar) gain, got shape {value.shape}")
        return super().check(name, value)

    def coerce(self, value: Any) -> Any:
        return complex(np.asarray(value).reshape(()).item())


@checked(plant=LOOP, k=Instance(types=(PID,)))
def loop_transfer(plant: StateSpaceLike, k: PID) -> ct.StateSpace:
    """State-space realisation of the loop ``G(s) = P(s) K(s)`` for a scalar PID ``K = k(s) I``.

    Since K is a scalar times the identity, ``P K = K P``: the PID acts on the plant
    outputs ``y_p = C x``: ``xi' = y_p`` (integral) and, for the derivative,
    ``y_p' = C A x + C B u`` (pure, ``tau = 0``) or a first-order filter state
    (``tau > 0``).

    Parameters
    ----------
    plant : control.StateSpace or (A, B, C, D)
        Square plant P(s), here the LQR-stabilised Kelly vehicle.
    k : PID

    Returns
    -------
    control.StateSpace
        States ``[x, xi (if Ti), q (if Td and tau)]``.

    Raises
    ------
    ValueError
        A pure derivative (``tau = 0``) on a plant with a feedthrough D != 0: the loop
        would be improper.
    """
    a, b, c, d = (np.real_if_close(mat) for mat in state_space_matrices(plant))
    n, m = b.shape
    c_out: np.ndarray = c.copy()
    d_out: np.ndarray = d.copy()
    if k.Td > 0 and k.tau == 0:
        if np.any(d != 0):
            raise ValueError(
                "k: a pure derivative (tau = 0) on a plant with feedthrough D != 0 makes the "
                "loop improper; use tau > 0"
            )
        c_out, d_out = c + k.Td * c @ a, d + k.Td * c @ b
    # extra states: (from x, own dynamics, from u, into the output)
    extra: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    if k.Ti is not None:  # xi' = y_p
        extra.append((c, np.zeros((m, m)), d, np.eye(m) / k.Ti))
    if k.Td > 0 and k.tau > 0:  # q' = (y_p - q) / tau, term Td/tau (y_p - q)
        extra.append((c / k.tau, -np.eye(m) / k.tau, d / k.tau, -k.Td / k.tau * np.eye(m)))
        c_out, d_out = c_out + k.Td / k.tau * c, d_out + k.Td / k.tau * d
    nx_ = n + m * len(extra)
    a_all, b_all, c_all = np.zeros((nx_, nx_)), np.zeros((nx_, m)), np.zeros((m, nx_))
    a_all[:n, :n], b_all[:n], c_all[:, :n] = a, b, c_out
    for i, (from_x, self_a, from_u, out_c) in enumerate(extra):
        sl = slice(n + i * m, n + (i + 1) * m)
        a_all[sl, :n], a_all[sl, sl], b_all[sl], c_all[:, sl] = from_x, self_a, from_u, out_c
    return ct.ss(a_all, b_all, k.Kp * c_all, k.Kp * d_out)


@checked(loop=LOOP, lam=ScalarGain())
def lambda_loop_poles(loop: StateSpaceLike, lam: complex) -> np.ndarray:
    """Closed-loop poles of ``u = -lam y`` around G: eig(A - lam B (I + lam D)^{-1} C).

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
    lam : complex
        The gain (a Laplacian eigenvalue): one finite real or complex number.

    Returns
    -------
    poles : array of complex
    """
    return np.linalg.eigvals(scaled_closed_loop(loop, lam))


@dataclass(frozen=True)
class Verdict:
    """The per-eigenvalue test for one gain lambda.

    Attributes
    ----------
    lam : complex
    count : int
        Clockwise encirclements of the origin by det[I + lam G(jw)] (N).
    open_loop_rhp : int
        P, the RHP poles of G.
    nyquist_rhp : int
        Z = N + P from the Nyquist count.
    pole_rhp : int
        RHP poles of the lambda-scaled closed loop, counted directly.
    max_real : float
        Largest real part of those poles.
    stable : bool
        Both agree on zero RHP poles (and no pole sits on the axis).
    """

    lam: complex
    count: int
    open_loop_rhp: int
    nyquist_rhp: int
    pole_rhp: int
    max_real: float
    stable: bool

    @property
    def agree(self) -> bool:
        """True when the Nyquist count and the closed-loop poles give the same Z."""
        return self.nyquist_rhp == self.pole_rhp


def _gains(lams: np.ndarray) -> np.ndarray:
    """The nonzero gains of :func:`verdicts` as a 1-D complex array."""
    lams_arr = np.atleast_1d(lams)
    if np.any(np.abs(lams_arr) < 1e-12):
        raise ValueError(
            "lams must be the nonzero eigenvalues (lambda = 0 is the uncontrolled common "
            "mode): use distinct_eigenvalues(eig, include_zero=False)"
        )
    return lams_arr


@checked(loop=LOOP, lams=GAINS)
def verdicts(loop: StateSpaceLike, lams: ArrayLike, **nyquist_kwargs: Any) -> list[Verdict]:
    """Per-eigenvalue stability of the formation: Nyquist count and closed-loop poles.

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
        ``G = P K`` for one vehicle (see :func:`loop_transfer`).
    lams : 1-D array
        The distinct nonzero Laplacian eigenvalues (real or complex), e.g.
        ``distinct_eigenvalues(eig, include_zero=False)[0]``.
    **nyquist_kwargs
        Passed to :func:`course_lib.nyquist.det_nyquist_many`.

    Returns
    -------
    list of Verdict, one per lambda.
    """
    lams_arr = _gains(np.asarray(lams))
    return [
        Verdict(
            lam=res.lam,
            count=res.count,
            open_loop_rhp=res.open_loop_rhp,
            nyquist_rhp=res.closed_loop_rhp,
            pole_rhp=res.eig_rhp,
            max_real=float(np.max(res.closed_loop_poles.real, initial=-np.inf)),
            stable=res.stable,
        )
        for res in det_nyquist_many(loop, lams_arr, **nyquist_kwargs)
    ]


@checked(loop=LOOP)
def brute_force_poles(loop: StateSpaceLike, lap: ArrayLike) -> np.ndarray:
    """Poles of the whole interconnected loop ``u = -(L kron I) y``, ``y = (I kron G) u``,
    restricted to the disagreement subspace (the common mode, lambda = 0, is left out).

    No eigen-decomposition of L is used: L is projected on an orthonormal basis Q of
    the complement of the ones vector (``L 1 = 0`` makes that quotient exact) and the
    dense ``(N-1) n`` state matrix is formed and its eigenvalues computed.

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
    lap : (N, N) array
        Interconnection matrix (validated with :func:`check_laplacian`).

    Returns
    -------
    poles : array of complex, length (N - 1) n
    """
    a, b, c, d = state_space_matrices(loop)
    lap = check_laplacian(lap)
    q = scipy.linalg.null_space(np.ones((1, lap.shape[0])))  # orthogonal to the ones vector
    lred = q.T @ lap @ q
    eye = np.eye(lred.shape[0])  # u = -(Lred kron I) y: unit gain around (Lred kron) C, D
    big = (np.kron(eye, a), np.kron(eye, b), np.kron(lred, c), np.kron(lred, d))
    return np.linalg.eigvals(scaled_closed_loop(big, 1.0))


@checked(loop=LOOP)
def brute_force_stable(loop: StateSpaceLike, lap: ArrayLike) -> bool:
    """True when every pole of :func:`brute_force_poles` has a negative real part.

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
    lap : (N, N) array

    Returns
    -------
    bool
    """
    poles = brute_force_poles(loop, lap)
    return bool(np.all(poles.real < -1e-9 * (1 + np.abs(poles))))


def _delay(w: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Smallest delay h > 0 with ``g e^{-j w h} = -1``: ``((arg g - pi) sign w mod 2 pi) / |w|``."""
    return np.asarray(np.mod(np.sign(w) * (np.angle(g) - np.pi), 2 * np.pi) / np.abs(w))


@checked(
    loop=LOOP,
    lam=ScalarGain(),
    w=Array(ndim=1, positive=True, increasing=True, optional=True),
)
def delay_margin(loop: StateSpaceLike, lam: complex, w: ArrayLike | None = None) -> float:
    """Largest sensing delay h for which the lambda loop ``det[I + lam e^{-sh} G(s)]`` stays stable.

    A delay multiplies the whole loop by ``e^{-s h}``, so a closed-loop pole crosses the
    imaginary axis at ``j w`` when an eigenvalue g of ``lam G(jw)`` has ``|g| = 1`` and
    ``w h = arg(g) - pi (mod 2 pi)``. The margin is the smallest such h over all
    crossings, at positive and (for a complex ``lam``) negative frequencies. The
    crossings are the exact solutions of an eigenvalue problem (a Hamiltonian matrix for
    a SISO loop, a Kronecker-sum pencil for a MIMO one, see
    :mod:`course_lib._crossings`), so no crossover can fall between grid points, however
    lightly damped the loop.

    With direct feedthrough, if an eigenvalue of ``lam D`` has modulus >= 1 the margin
    is 0: at high frequency ``det[I + lam D e^{-sh}] = 0`` has an infinite chain of roots
    with ``Re s = ln|g| / h`` (g the eigenvalue), in the right half plane for every
    ``h > 0`` when ``|g| > 1`` and accumulating on the imaginary axis when ``|g| = 1``,
    where the loop is then not stable for any delay with a margin to spare (the
    boundary case is counted as unstable).

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
        ``G = P K`` of one vehicle, stable in the lambda loop without delay (0 is
        returned otherwise).
    lam : complex
        Laplacian eigenvalue (nonzero).
    w : 1-D array, optional
        Band of interest, rad/s (> 0, increasing): only crossovers with
        ``w[0] <= |w_c| <= w[-1]`` count. Default: every frequency.

    Returns
    -------
    float
        Delay margin, s (``inf`` when no ``|lam g|`` crosses 1).
    """
    mats = state_space_matrices(loop)
    if lam == 0:
        raise ValueError("lam must be nonzero")
    d = mats[3]
    if d.size and np.max(np.abs(np.linalg.eigvals(lam * d))) >= 1.0 - 1e-12:
        return 0.0
    # independent loops one by one (det[I + lam e^{-sh} G] is the product of theirs),
    # so that no loop's scale enters another's arithmetic
    return min(
        (_part_delay_margin(restrict(mats, x, u), lam, w) for x, u in components(mats)),
        default=np.inf,
    )


def _part_delay_margin(mats: Matrices, lam: complex, w: ArrayLike | None) -> float:
    """:func:`delay_margin` of one component: 0 if a fixed mode (:func:`_fixed_unstable`)
    or a pole of the minimal part's closed loop is not in the open left half plane,
    else the smallest delay over its crossings."""
    reduced, fixed = minimal(balanced(mats))
    if _fixed_unstable(reduced, fixed):
        return 0.0
    if mats[1].shape[1] == 0:  # no channel: modes no feedback or delay moves
        return float("inf")
    if (
        reduced[0].size
        and np.max(np.linalg.eigvals(scaled_closed_loop(reduced, lam)).real, initial=-np.inf) >= 0
    ):
        return 0.0
    wc, g = unit_gain_crossings(reduced, lam)
    if w is not None:
        band = np.asarray(w)
        keep = (np.abs(wc) >= band[0]) & (np.abs(wc) <= band[-1])
        wc, g = wc[keep], g[keep]
    return float(np.min(_delay(wc, g), initial=np.inf))


def _stable_gain(mats: Matrices, gain: float) -> bool:
    """All poles of u = -gain y in the open left half plane (a pole at infinity: no)."""
    try:
        poles = np.linalg.eigvals(scaled_closed_loop(mats, gain))
    except ValueError:  # I + gain D singular
        return False
    return bool(np.max(poles.real, initial=-np.inf) < 0)


def _loop_poles(mats: Matrices, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """The poles of u = -gain y and a bound on each one's round-off, as the Nyquist test
    finds them (:func:`course_lib.nyquist_poles._closed_loop_poles`): the eigenvalues of
    the closed-loop matrix (:func:`course_lib.nyquist_poles.eig_uncertain`), or where one
    of them is not clear of the axis by its bound, the pencil's, which never forms
    ``gain B C`` (notebook 08's PI loop at gain 1.8e9, in random coordinates: eig puts
    a pole at Re 189, 33 from its 60-digit value, so no bound that covers its error
    clears the axis; the pencil's is Re 199.446, bound 2e-3). ValueError if
    ``I + gain D`` is singular."""
    acl = scaled_closed_loop(mats, gain)
    poles, err = _closed_loop_poles(mats, np.array([gain]), acl[None], 0.0)
    return poles[0], err[0]


def _resolved_stable(views: tuple[Matrices, ...], gain: float) -> bool | None:
    """Whether u = -gain y is stable, as far as the closed-loop poles resolve it, in the
    first of the realisations ``views`` (the balanced minimal one, then the loop as
    given) that resolves them: the poles' signs, once those in doubt (within their
    round-off of the axis, :func:`_loop_poles`: a companion form blurs a lightly damped
    pole by 1e-6 and more) are refined on ``det[I + gain G(s)]``
    (:func:`course_lib._crossings.polish_poles`); False if a pole beyond doubt is
    unstable; None if the doubt remains in every view."""
    for mats in views:
        try:
            poles, err = _loop_poles(mats, gain)
        except ValueError:  # I + gain D singular
            return False
        polished = polish_poles(mats, gain, poles, err)
        if polished is not None:  # refined on det[I + gain G(s)] where in doubt
            return bool(np.all(polished.real < 0))
        if np.any((poles.real > 0) & ~doubtful_poles(poles, err)):
            return False
    return None


class UnresolvedLoop(ValueError):
    """The loop's realisation cannot tell whether the loop is stable at ``gain``: a
    closed-loop pole lies within its round-off of the imaginary axis and cannot be
    refined (a high-order transfer function's companion form, typically)."""

    def __init__(self, gain: float, distance: float, error: float) -> None:
        self.gain = gain
        super().__init__(
            f"loop: its realisation does not resolve the closed-loop poles at gain {gain:.6g} "
            f"(a pole {distance:.2g} from the imaginary axis, eigenvalue round-off up to "
            f"{error:.2g}); give a better-conditioned realisation of the same plant, e.g. a "
            "modal or balanced control.StateSpace instead of a high-order TransferFunction"
        )


def _probe_stable(views: tuple[Matrices, ...], gain: float) -> bool:
    """Stability at a test gain inside an interval between crossings, where the poles
    are away from the axis; if even there no realisation resolves them (after
    refinement), the answer would be a guess: :class:`UnresolvedLoop` is raised."""
    verdict = _resolved_stable(views, gain)
    if verdict is None:
        poles, err = _loop_poles(views[0], gain)
        near = doubtful_poles(poles, err)
        raise UnresolvedLoop(
            gain, float(np.min(np.abs(poles.real[near]))), float(np.max(err[near]))
        )
    return verdict


def _probes(mats: Matrices, ks: np.ndarray) -> np.ndarray:
    """One test gain inside each interval (0, k1), (k1, k2), ..., (k_last, inf)."""
    first = [ks[0] / 2] if ks.size else [gain_scale(mats)]
    last = [2 * ks[-1]] if ks.size else []
    return np.concatenate([first, np.sqrt(ks[:-1] * ks[1:]), last])


def _merge_unresolved(views: tuple[Matrices, ...], ks: np.ndarray, tol: float) -> np.ndarray:
    """The crossings, two closer than ``tol`` (relative) made one (the first) when the
    closed-loop poles cannot resolve the interval between them: two candidates of one
    crossing, found apart by round-off."""
    probes = _probes(views[0], ks)
    keep = np.ones(ks.size, dtype=bool)
    for j in range(1, ks.size):  # probe j lies in (ks[j-1], ks[j])
        close = ks[j] - ks[j - 1] <= tol * ks[j]
        keep[j] = not close or _resolved_stable(views, float(probes[j])) is not None
    return np.asarray(ks[keep])


def _crossing_confirmed(
    views: tuple[Matrices, ...], ks: np.ndarray, i: int, tol: float
) -> bool | None:
    """Whether the loop is stable just below ``ks[i-1]`` and unstable just above it, at
    the smallest offset ``tol, 10 tol, 100 tol, ...`` (within half the neighbouring
    intervals) at which the closed-loop poles resolve both sides; None if none does."""
    g = float(ks[i - 1])
    lo_end = float(ks[i - 2]) if i >= 2 else 0.0
    hi_end = float(ks[i]) if i < ks.size else np.inf
    delta = tol
    while g * (1 - delta) > 0.5 * (lo_end + g) and g * (1 + delta) < 0.5 * (g + hi_end):
        below = _resolved_stable(views, g * (1 - delta))
        above = _resolved_stable(views, g * (1 + delta))
        if below is not None and above is not None:
            return below and not above
        delta *= 10
    return None


def _fixed_unstable(mats: Matrices, fixed: np.ndarray) -> bool:
    """A fixed mode (uncontrollable or unobservable) in the closed right half plane, or
    on the axis within its round-off: the loop is then unstable at every gain."""
    if fixed.size == 0:
        return False
    scale = float(np.linalg.norm(mats[0])) + float(np.max(np.abs(fixed)))
    # a repeated (defective) fixed mode is split by up to sqrt(eps) of the scale
    return bool(np.any(fixed.real >= -np.sqrt(np.finfo(float).eps) * scale))


def _bisect_gain(mats: Matrices, lo: float, hi: float, tol: float) -> float:
    """Bisection on the closed-loop poles: ``lo`` stable, ``hi`` not."""
    while hi - lo > tol * hi:
        mid = np.sqrt(lo * hi) if hi > 4 * lo else 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable_gain(mats, mid) else (lo, mid)
    return float(lo)


@checked(loop=LOOP, g_max=Positive(optional=True), tol=Positive())
def max_stable_gain(loop: StateSpaceLike, g_max: float | None = None, tol: float = 1e-6) -> float:
    """Largest real gain g such that the loop ``g G`` is stable for every g in (0, g].

    With ``K = Kp K_0`` and real Laplacian eigenvalues, the formation is stable iff
    ``Kp lambda_max <= g*`` (and ``g*`` is the same for every graph): the largest stable
    formation gain is ``Kp* = g* / lambda_max(L)``. The gains at which a closed-loop
    pole of ``u = -g y`` reaches the imaginary axis (or passes through infinity) are
    computed exactly as eigenvalues (:func:`course_lib._crossings.real_gain_crossings`),
    at whatever scale the plant puts them; between two of them the number of unstable
    poles is constant, so one closed-loop pole computation per interval tells which
    interval is the first unstable one, and ``g*`` is its left end (two crossings closer
    than ``tol`` that the poles cannot tell apart count as one). The closed-loop poles
    at ``g* (1 -+ delta)`` check it, ``delta`` the first of ``tol, 10 tol, ...`` at which
    each pole's distance from the axis exceeds its round-off bound (a companion-form
    realisation blurs a lightly damped pole by 1e-6 and more); where they disagree (a
    crossing lost to round-off), bisection on the poles between the neighbouring
    intervals decides, and where no offset resolves them the crossing stands.
    The modes that no output feedback moves (uncontrollable or unobservable ones, split
    off by :func:`course_lib._crossings.minimal`) are judged once: one in the closed
    right half plane (or on the axis, within ``sqrt(eps)`` of the scale) gives 0; the
    crossings and the pole checks are those of the minimal part. Independent loops
    (:func:`course_lib._crossings.components`: a block-diagonal G, after any permutation
    of the channels) are solved one by one, each in its own scale, and ``g*`` is the
    smallest of theirs.

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
        ``G_0 = P K_0`` (the controller at Kp = 1).
    g_max : float, optional
        Upper end of the search (> 0): ``inf`` is returned if the loop is stable up to it.
        Default: no bound (``inf`` when no crossing gain destabilises the loop).
    tol : float
        Relative tolerance (> 0) of the check and of the fallback bisection.

    Returns
    -------
    float
        ``g*`` (0 if unstable for arbitrarily small gains).

    Raises
    ------
    UnresolvedLoop
        Neither the balanced minimal realisation nor the loop as given resolves the
        closed-loop poles (even refined on ``det[I + g G(s)]``) at a gain between two
        crossings, so stable cannot be told from unstable there: a guess is never
        returned. (Balancing a 30-state companion form has been seen to blur its
        eigenvalues by 0.35, the form as given by 1e-10: both are tried.)
    """
    given = state_space_matrices(loop)
    # independent loops one by one: g* is the smallest of theirs, and no loop's scale
    # enters another's arithmetic (a channel of scale 1e100 beside one of scale 1)
    g_star = min(
        (_part_max_stable_gain(restrict(given, x, u), tol) for x, u in components(given)),
        default=np.inf,
    )
    return float("inf") if g_max is not None and g_star > g_max else g_star


def _part_max_stable_gain(given: Matrices, tol: float) -> float:
    """:func:`max_stable_gain` of one component (no ``g_max``)."""
    origin = balanced(given)
    mats, fixed = minimal(origin)
    if _fixed_unstable(mats, fixed):
        return 0.0
    if given[1].shape[1] == 0:  # no channel: stable modes that no gain moves
        return float("inf")
    views = (mats, given)  # eigenvalues: the balanced minimal realisation, else as given
    ks = _merge_unresolved(views, real_gain_crossings(mats, reduced=True, origin=origin), tol)
    probes = _probes(mats, ks)
    stable = [_probe_stable(views, g) for g in probes]
    if not stable[0]:
        return 0.0
    if all(stable):
        return float("inf")
    i = stable.index(False)  # the interval (ks[i-1], ks[i]) is the first unstable one
    g_star = float(ks[i - 1])
    if _crossing_confirmed(views, ks, i, tol) is False:
        g_star = _bisect_gain(mats, float(probes[i - 1]), float(probes[i]), tol)
    return g_star


@checked(loop=LOOP, lams=GAINS, chunk=Integer(minimum=1))
def max_real_per_eigenvalue(
    loop: StateSpaceLike, lams: ArrayLike, chunk: int = 20000
) -> np.ndarray:
    """Largest real part of the closed-loop poles of each lambda loop, vectorised.

    The fast path of the per-eigenvalue test for many eigenvalues (a ring of 100,000
    vehicles has 50,001 distinct ones): the poles of ``A - lam B (I + lam D)^{-1} C`` for
    all lambdas at once, in chunks (batched ``numpy.linalg.eigvals``).

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
    lams : 1-D array
        Eigenvalues (real or complex).
    chunk : int
        Eigenvalues per batch (>= 1), to bound memory.

    Returns
    -------
    ndarray of float, one per lambda (< 0: that loop is stable).
    """
    mats = state_space_matrices(loop)
    lams_arr = np.asarray(lams)
    out = np.empty(lams_arr.size)
    for start in range(0, lams_arr.size, chunk):
        lam = lams_arr[start : start + chunk]
        mats_cl = scaled_closed_loop(mats, lam)
        out[start : start + lam.size] = np.max(np.linalg.eigvals(mats_cl).real, axis=1)
    return out


@checked(loop=LOOP, n=Integer(minimum=3))
def ring_verdict(loop: StateSpaceLike, n: int) -> tuple[bool, float]:
    """Stability of a ring of ``n`` vehicles by the per-eigenvalue test (closed-form eigenvalues).

    Parameters
    ----------
    loop : control.StateSpace, TransferFunction or (A, B, C, D)
        ``G = P K`` of one vehicle.
    n : int
        Number of vehicles (>= 3).

    Returns
    -------
    stable : bool
    worst : float
        Largest real part over all nonzero-eigenvalue loops.
    """
    k = np.arange(1, n // 2 + 1)  # distinct nonzero eigenvalues 1 - cos(2 pi k / n)
    lams = 1.0 - np.cos(2.0 * np.pi * k / n)
    worst = float(np.max(max_real_per_eigenvalue(loop, lams)))
    return worst < 0, worst
