"""Poles for the determinant Nyquist test, independent of the realisation.

A companion realisation of a high-order transfer function has a norm of 1e7 - 1e24 and
eigenvalues whose absolute errors scale with it; a modal realisation of a high-gain loop
has a ``B C`` so large that ``eig(A - lam B C)`` loses every digit. This module gives the
poles with an error bound each, so that "on the imaginary axis" is judged relative to a
pole's own magnitude and its own rounding error, never to a norm of the realisation:

* :func:`_balanced`: an exact diagonal similarity (powers of 2) that balances A;
* :func:`eig_uncertain`: eigenvalues of a matrix or a stack, each with a bound on its
  rounding error, measured by probing perturbations in balanced coordinates (also the
  bound :mod:`course_lib.formation_stability` judges closed-loop poles by);
* :func:`_closed_loop_poles`: the closed-loop poles, from the pencil of the loop (which
  never forms ``lam B C``) wherever ``eig(A_cl)`` is too uncertain to place a pole;
* :func:`_axis_clusters`: open-loop poles indistinguishable within their error bounds
  are one pole (a repeated pole split by rounding); poles farther apart never merge;
* :func:`_indent_radii` and :func:`_default_radius`: the contour's small and big radii.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import scipy.linalg
import scipy.optimize
from scipy.sparse.csgraph import connected_components

Matrices = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _balanced(mats: Matrices) -> Matrices:
    """(A, B, C, D) after a diagonal similarity that balances A.

    ``scipy.linalg.matrix_balance`` scales by powers of 2, so the similarity is exact: the
    transfer function is unchanged to the last bit, while the norm of a companion
    realisation of a high-order transfer function drops from 1e7 - 1e24 to about its
    largest pole.
    """
    a, b, c, d = mats
    if a.size == 0:
        return mats
    _, (scale, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
    return a / scale[:, None] * scale[None, :], b / scale[:, None], c * scale[None, :], d


EIG_PROBES = 3
"""How many fixed random directions :func:`eig_uncertain` and :func:`_pencil_poles` probe
(the largest movement over them counts). One direction can be nearly blind to the
rounding of a split repeated pole (its component along the pole's sensitive direction
small by chance): a double integrator in random 7-state coordinates, split to +-3.0e-8
by rounding, moved by only 1.1e-8 under the first probe (in 10 of 2978 such random
realisations; none with three). The former single-probe rule of
``formation_stability`` (one probe of ``eps ||A||``, times 10) missed the true error
(mpmath) of 43 of 2366 eigenvalues of 150 random modal and state-scaled systems (built
as ``tests/unit/test_eig_uncertain.py`` builds them); three probes, none."""

EIG_PROBE_SIZE = 16 * np.finfo(float).eps
"""The probes' size, relative to ``||A||_F``: above the eigensolver's backward error (a
few ``eps ||A||``: a probe of ``eps`` is lost in the solver's own rounding), small
enough that a simple eigenvalue's response stays linear (16 times its error), where it
is not (eigenvalues closer than their movements) they count as a cluster. A probe of
``100 eps``, unscaled (the Nyquist test's former bound), bounded the four asymptotic
poles of notebook 08's PI loop at gain 1.8e9 by 2.4e2, 60 times their error."""

EIG_SAFETY = 10.0
"""The response scaled back to a perturbation of ``eps ||A||_F`` is multiplied by this:
a random direction of unit Frobenius norm moves a simple eigenvalue by about ``1/n`` of
the worst direction's ``cond``, and the solver's backward error is a few ``eps ||A||``.
With it the bound covered the true error (mpmath, 60 digits) of all 9532 eigenvalues of
2 x 4 x 150 random systems of the test families (dense, companion, modal with defective,
near-multiple and lightly damped poles, state-scaled), at a median 10 to 25 times that
error, at least 1.8 times it (a rule of the same kind with 4 missed 25 of 4800)."""

EIG_LINK = 4.0
"""Eigenvalues closer than ``EIG_LINK`` times the sum of their movements under the probes
are one cluster (a repeated eigenvalue split by rounding, or eigenvalues a perturbation
of the probe's size can mix). A double pole split to +-3.0e-8 by rounding moves only
about as far (3.2e-8, not the 4 x that ``sqrt(16)`` predicts) under the probes in some
random coordinates (seed 986 of ``tests/unit/test_properties.py``'s 5000 split axis
poles), so the sum of the movements alone (factor 1) left its halves apart."""

EIG_FLOOR = 16 * np.finfo(float).eps
"""No bound is below ``EIG_FLOOR ||A||_F`` (an eigenvalue the probes do not move)."""


@functools.lru_cache(maxsize=64)
def _probe(n: int, complex_: bool, k: int = 0) -> np.ndarray:
    """The ``k``-th fixed random (n, n) matrix of unit Frobenius norm (real unless
    ``complex_``); ``k = 0`` is the original single probe."""
    rng = np.random.default_rng(n if k == 0 else (n, k))
    out = rng.normal(size=(n, n)) + (1j * rng.normal(size=(n, n)) if complex_ else 0.0)
    out = out / np.linalg.norm(out)
    out.flags.writeable = False
    return out


def _balance_stack(a: np.ndarray) -> np.ndarray:
    """Each matrix of a stack (k, n, n) balanced by LAPACK ``gebal`` (an exact diagonal
    similarity, powers of 2): the coordinates in which the eigenvalue solver works."""
    a = np.asarray(a, dtype=complex if np.iscomplexobj(a) else float)
    (gebal,) = scipy.linalg.get_lapack_funcs(("gebal",), (a,))
    return np.stack([gebal(m, scale=1, permute=0)[0] for m in a]) if a.size else a


def _moved(eig: np.ndarray, moved: np.ndarray) -> np.ndarray:
    """How far each eigenvalue of a stack ``eig`` (k, n) moved to ``moved`` (k, n), the
    two paired one to one by least total distance (``linear_sum_assignment``): unlike
    the nearest moved eigenvalue, which two members of a cluster can share, this never
    reads a cluster's spread as no movement. Where the nearest ones are all distinct
    (the usual case) they are that pairing, and the assignment is solved only for the
    other matrices of the stack."""
    dist = np.abs(eig[..., :, None] - moved[..., None, :])
    nearest = np.argmin(dist, axis=-1)
    out = np.take_along_axis(dist, nearest[..., None], axis=-1)[..., 0]
    shared = np.sort(nearest, axis=-1)
    for i in np.flatnonzero(np.any(shared[:, 1:] == shared[:, :-1], axis=-1)):
        rows, cols = scipy.optimize.linear_sum_assignment(dist[i])
        out[i, rows] = dist[i, rows, cols]
    return out


def _error_from_probes(
    eig: np.ndarray, nrm: np.ndarray, perturbed: Callable[[int], np.ndarray]
) -> np.ndarray:
    """The rounding-error bound of eigenvalues ``eig`` (k, n) of matrices of Frobenius
    norms ``nrm`` (k,), from their eigenvalues ``perturbed(j)`` under the ``j``-th probe
    (of relative size ``EIG_PROBE_SIZE``).

    Each eigenvalue's movement ``m`` is the largest over the probes. It is scaled back to
    a perturbation of ``eps`` as ``m (eps / size)^(1/k)``, ``k`` the size of its cluster:
    the eigenvalues linked by ``|l_i - l_j| <= EIG_LINK (m_i + m_j)`` (single linkage),
    which a perturbation of the probe's size can mix. A simple eigenvalue (``k = 1``)
    responds linearly; a ``k``-fold one split by rounding as the ``k``-th root. The result is
    multiplied by ``EIG_SAFETY``, and is at least ``EIG_FLOOR x nrm``."""
    moves = [_moved(eig, perturbed(j)) for j in range(EIG_PROBES)]
    shift = np.max(moves, axis=0)
    close = np.abs(eig[..., :, None] - eig[..., None, :]) <= EIG_LINK * (
        shift[..., :, None] + shift[..., None, :]
    )
    power = np.ones(eig.shape)
    for i in np.flatnonzero(np.sum(close, axis=(-2, -1)) > eig.shape[-1]):  # a link
        _, labels = connected_components(close[i], directed=False)
        power[i] = 1.0 / np.bincount(labels)[labels]
    bound = EIG_SAFETY * shift * (np.finfo(float).eps / EIG_PROBE_SIZE) ** power
    return np.asarray(np.maximum(bound, EIG_FLOOR * nrm[:, None]))


def eig_uncertain(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of a matrix or a stack of matrices, and a bound on each one's rounding
    error.

    Each matrix is balanced (``gebal``: an exact diagonal similarity, the coordinates the
    eigensolver works in) and perturbed in ``EIG_PROBES`` fixed random directions at two
    sizes, ``16 eps`` and ``1024 eps`` times its Frobenius norm (``EIG_PROBE_SIZES``:
    above the solver's backward error). An eigenvalue moves by about ``size x cond``
    when simple and by ``size^(1/k)`` when one of a ``k``-fold cluster split by
    rounding; the ratio of its movements at the two sizes measures that exponent, and
    its movement is extrapolated with it to a perturbation of ``eps ||A||_F`` (the
    solver's backward error), times ``EIG_SAFETY`` (10). Eigenvalues are paired with
    the perturbed ones one to one by least total distance, so two members of a cluster
    never share one. Unlike the first-order bound ``eps ||A|| / |y^H x|``, which a
    cluster inflates far beyond its error, this measures it. The bound is never below
    ``16 eps ||A||_F``. Against mpmath (60 digits) on random dense, companion, modal
    (near-multiple, defective and lightly damped poles, random coordinates) and
    state-scaled matrices it covered every true error (9532 eigenvalues), at a median 10 to
    25 times it.

    Parameters
    ----------
    a : array_like, shape (n, n) or (k, n, n)
        Real or complex square matrices.

    Returns
    -------
    eig : ndarray of complex, shape (n,) or (k, n)
        The eigenvalues (``numpy.linalg.eigvals`` of the balanced matrices).
    err : ndarray of float, same shape
        A bound on each eigenvalue's rounding error.

    Examples
    --------
    A double pole at -1 in random coordinates is split by rounding by about
    ``sqrt(eps)``; its bound covers the split, while a simple pole's is near ``eps``:

    >>> rng = np.random.default_rng(0)
    >>> t = rng.normal(size=(3, 3))
    >>> a = np.linalg.solve(t, np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 0.0],
    ...                                  [0.0, 0.0, -3.0]]) @ t)
    >>> eig, err = eig_uncertain(a)
    >>> order = np.argsort(eig.real)
    >>> bool(np.all(np.abs(eig[order] - [-3.0, -1.0, -1.0]) <= err[order]))
    True
    >>> bool(err[order][0] < 1e-12 < 1e-9 < err[order][1])
    True
    """
    arr = np.asarray(a)
    single = arr.ndim == 2
    stack = _balance_stack(arr[None] if single else arr)
    eig = np.linalg.eigvals(stack)
    if stack.shape[-1] == 0:
        err = np.zeros(eig.shape)
    else:
        nrm = np.linalg.norm(stack, axis=(-2, -1))
        cplx = bool(np.iscomplexobj(stack))

        def perturbed(j: int) -> np.ndarray:
            size = EIG_PROBE_SIZE * nrm[:, None, None]
            return np.asarray(np.linalg.eigvals(stack + size * _probe(stack.shape[-1], cplx, j)))

        err = _error_from_probes(eig, nrm, perturbed)
    return (eig[0], err[0]) if single else (eig, err)


def _finite_eigvals(m: np.ndarray, e: np.ndarray, n: int) -> np.ndarray:
    """The ``n`` finite generalized eigenvalues of the pencil (m, e) (the others are
    infinite: those with the smallest |beta| / |alpha| are dropped)."""
    alpha, beta = scipy.linalg.eigvals(m, e, homogeneous_eigvals=True)
    keep = np.argsort(-np.abs(beta) / np.maximum(np.abs(alpha) + np.abs(beta), 1e-300))[:n]
    return np.asarray(alpha[keep] / beta[keep])


def _pencil_poles(mats: Matrices, lam: complex) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop poles of u = -lam y and their error bounds, from the pencil
    ``s [I 0; 0 0] - [A, g B; -lam C / g, -(I + lam D)]`` (its finite eigenvalues), which
    never forms ``lam B C``: in a realisation whose ``B C`` is large and cancels (the
    modal form of a high-gain loop) these are accurate where eig(A_cl) is not."""
    a, b, c, d = mats
    n, m = b.shape
    nb, nc = float(np.linalg.norm(b)), float(np.linalg.norm(lam * c))
    g = np.sqrt(nc / nb) if nb > 0 and nc > 0 else 1.0
    pencil = np.block([[a, g * b], [-lam * c / g, -(np.eye(m) + lam * d)]])
    ident = np.diag(np.r_[np.ones(n), np.zeros(m)])
    poles = _finite_eigvals(pencil, ident, n)
    nrm = float(np.linalg.norm(pencil))

    def perturbed(j: int) -> np.ndarray:
        probe = EIG_PROBE_SIZE * nrm * _probe(n + m, True, j)
        return _finite_eigvals(pencil + probe, ident, n)[None]

    return poles, _error_from_probes(poles[None], np.array([nrm]), perturbed)[0]


def _closed_loop_poles(mats: Matrices, lams: np.ndarray, acl: np.ndarray,
                       axis_tol: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Closed-loop poles (rows = lams) and their error bounds: eig(A_cl), and for a gain
    where one of them is not clear of the axis by its bound, the pencil's
    (:func:`_pencil_poles`) when they are sharper."""
    cl, unc = eig_uncertain(acl)
    doubt = np.any(np.abs(cl.real) <= axis_tol * np.abs(cl) + unc, axis=1)
    for i in np.flatnonzero(doubt):
        poles, err = _pencil_poles(mats, lams[i])
        if np.max(err, initial=0.0) < np.max(unc[i], initial=0.0):
            cl, unc = cl.astype(complex), unc.copy()
            cl[i], unc[i] = poles, err
    return cl, unc


def _axis_clusters(
    eig: np.ndarray, unc: np.ndarray, axis_tol: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (on the axis, sorted by Im), uncertainty radii and member mask of the axis
    clusters of the open-loop eigenvalues ``eig`` with error bounds ``unc``.

    Eigenvalues closer than the sum of their error bounds are one cluster (a repeated pole
    split by rounding: single linkage); poles farther apart are never merged. A cluster is
    on the axis when its centroid's real part is within ``axis_tol`` times its magnitude
    plus its uncertainty; its uncertainty radius covers every member and its error.
    """
    centres, inner = [], []
    member = np.zeros(eig.size, bool)
    if eig.size:
        close = np.abs(eig[:, None] - eig[None, :]) <= unc[:, None] + unc[None, :]
        k, labels = connected_components(close, directed=False)
        for g in range(k):
            idx = np.flatnonzero(labels == g)
            c = eig[idx].mean()
            spread = float(np.max(np.abs(eig[idx] - c)))
            u = max(float(np.max(unc[idx])), spread)
            if abs(c.real) <= axis_tol * abs(c) + u:
                centres.append(1j * c.imag)
                inner.append(2.0 * (abs(c.real) + spread + u))
                member[idx] = True
    order = np.argsort(np.imag(centres)) if centres else np.zeros(0, int)
    return np.asarray(centres, complex)[order], np.asarray(inner, float)[order], member


def _closed_loop_on_axis(cl: np.ndarray, unc: np.ndarray, axis_tol: float,
                         centres: np.ndarray, radii: np.ndarray) -> np.ndarray:  # fmt: skip
    """Closed-loop poles on the axis (within ``axis_tol`` of their magnitude plus their
    rounding error) or inside an indentation: the mask, shape of ``cl``."""
    near = np.abs(cl.real) <= axis_tol * np.abs(cl) + unc
    if centres.size:
        near |= np.any(np.abs(cl[..., None] - centres) < radii, axis=-1)
    return near


def _default_radius(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray,
                    lams: np.ndarray, acl: np.ndarray, eig: np.ndarray) -> float:  # fmt: skip
    """10 (1 + a bound on every closed-loop |pole| + max |eig A|): |s| <= ||A_cl|| holds for
    every eigenvalue s of A_cl (the matrices are balanced, so the bound is tight)."""
    if not np.any(d):  # ||A - lam B C|| <= ||A|| + |lam| ||B C||: one norm for all gains
        bound = float(np.linalg.norm(a, 2)) + float(np.max(np.abs(lams))) * float(
            np.linalg.norm(b @ c, 2)
        )
    else:
        bound = float(np.max(np.linalg.norm(acl, 2, axis=(-2, -1))))
    return 10.0 * (1.0 + bound + float(np.max(np.abs(eig), initial=0.0)))


def _indent_radii(centres: np.ndarray, inner: np.ndarray, others: np.ndarray,
                  indent: float | None) -> np.ndarray:  # fmt: skip
    """One semicircle radius per axis cluster: larger than the cluster's uncertainty radius
    ``inner``, smaller than half the distance to every other pole in ``others`` (the
    open-loop poles outside the cluster and the closed-loop poles not at it); default
    ``min(1e-3, 0.05 x that distance)`` clipped into the allowed range."""
    radii = np.empty(centres.size)
    for k, (cen, inn) in enumerate(zip(centres, inner, strict=True)):
        dist = np.abs(others - cen)
        dist = dist[dist > inn]
        rest = np.delete(centres, k)
        d_out = float(min(np.min(dist, initial=np.inf), np.min(np.abs(rest - cen), initial=np.inf)))
        if indent is not None:
            if not inn < indent < d_out:
                raise ValueError(
                    f"indent must lie between the spread of the axis pole {cen:.6g} and the "
                    f"distance to the nearest other pole: ({inn:.3g}, {d_out:.3g}), "
                    f"got {indent!r}"
                )
            radii[k] = indent
        elif 2 * inn < 0.5 * d_out:
            radii[k] = min(max(min(1e-3, 0.05 * d_out), 2 * inn), 0.5 * d_out)
        elif inn < d_out:
            radii[k] = float(np.sqrt(inn * d_out))
        else:
            raise ValueError(
                f"the imaginary-axis pole cluster at {cen:.6g} cannot be separated from the "
                "other poles; pass a smaller axis_tol"
            )
    return radii
