"""Poles for the determinant Nyquist test, independent of the realisation.

A companion realisation of a high-order transfer function has a norm of 1e7 - 1e24 and
eigenvalues whose absolute errors scale with it; a modal realisation of a high-gain loop
has a ``B C`` so large that ``eig(A - lam B C)`` loses every digit. This module gives the
poles with an error bound each, so that "on the imaginary axis" is judged relative to a
pole's own magnitude and its own rounding error, never to a norm of the realisation:

* :func:`_balanced`: an exact diagonal similarity (powers of 2) that balances A;
* :func:`_eig_uncertain`: eigenvalues of a stack of matrices, each with a bound on its
  rounding error, measured by probing perturbations in balanced coordinates;
* :func:`_closed_loop_poles`: the closed-loop poles, from the pencil of the loop (which
  never forms ``lam B C``) wherever ``eig(A_cl)`` is too uncertain to place a pole;
* :func:`_axis_clusters`: open-loop poles indistinguishable within their error bounds
  are one pole (a repeated pole split by rounding); poles farther apart never merge;
* :func:`_indent_radii` and :func:`_default_radius`: the contour's small and big radii.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.linalg
from scipy.sparse.csgraph import connected_components

Matrices = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

EIG_PROBE = 100 * np.finfo(float).eps
"""Relative size of the perturbation with which :func:`_eig_uncertain` probes how far
each eigenvalue can move under rounding."""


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
"""How many independent probes :func:`_eig_uncertain` and :func:`_pencil_poles` take the
largest movement over. One fixed direction can be nearly blind to the rounding of a
split repeated pole (its component along the pole's sensitive direction small by
chance): a double integrator in random 7-state coordinates, split to +-3.0e-8 by
rounding, moved by only 1.1e-8 under the first probe, so the two halves did not merge and
one was counted in the right half plane (in 10 of 2978 such random realisations; none
with two or more probes)."""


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


def _eig_uncertain(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of a stack of matrices (k, n, n) and a bound on each one's rounding error.

    Each matrix is balanced (:func:`_balance_stack`) and perturbed by ``EIG_PROBE x
    ||A||_F`` (well above the backward error of the eigenvalue solver) in each of
    ``EIG_PROBES`` fixed random directions; how far each eigenvalue moves, to the nearest
    perturbed one, the largest over the directions, bounds its error: first order
    (``eps ||A|| cond``) for a simple eigenvalue, the ``k``-th root for a ``k``-fold one
    split by rounding. The bound is never below ``16 eps ||A||_F``.
    """
    a = _balance_stack(np.asarray(a))
    eig = np.linalg.eigvals(a)
    if a.shape[-1] == 0:
        return eig, np.zeros(eig.shape)
    nrm = np.linalg.norm(a, axis=(-2, -1))
    unc = np.zeros(eig.shape)
    for k in range(EIG_PROBES):
        probe = _probe(a.shape[-1], bool(np.iscomplexobj(a)), k)
        moved = np.linalg.eigvals(a + (EIG_PROBE * nrm)[:, None, None] * probe)
        unc = np.maximum(unc, np.min(np.abs(eig[..., :, None] - moved[..., None, :]), axis=-1))
    return eig, np.maximum(unc, 16 * np.finfo(float).eps * nrm[:, None])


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
    size = EIG_PROBE * float(np.linalg.norm(pencil))
    unc = np.zeros(poles.shape)
    for k in range(EIG_PROBES):
        moved = _finite_eigvals(pencil + size * _probe(n + m, True, k), ident, n)
        unc = np.maximum(unc, np.min(np.abs(poles[:, None] - moved[None, :]), axis=1))
    return poles, np.maximum(unc, 16 * np.finfo(float).eps * float(np.linalg.norm(pencil)))


def _closed_loop_poles(mats: Matrices, lams: np.ndarray, acl: np.ndarray,
                       axis_tol: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Closed-loop poles (rows = lams) and their error bounds: eig(A_cl), and for a gain
    where one of them is not clear of the axis by its bound, the pencil's
    (:func:`_pencil_poles`) when they are sharper."""
    cl, unc = _eig_uncertain(acl)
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
