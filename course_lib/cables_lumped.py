"""Lumped-mass models of a towing cable: the independent numerical check of the analytic
results of :mod:`course_lib.cables` (where every name here is importable too). It builds
on :mod:`course_lib.cables_properties` only, never on the results it checks.

Examples
--------
>>> from course_lib.cables import cable_properties, axial_natural_frequencies
>>> cable = cable_properties(diameter=0.02, modulus=1e11, density=5000.0)
>>> K, M = axial_lumped_model(1000.0, cable, 400)
>>> w = lumped_frequencies(K, M, 2)
>>> bool(np.allclose(w, axial_natural_frequencies(1000.0, cable, n_modes=2), rtol=1e-4))
True
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from . import _validate as v
from .cables_properties import (
    CABLE,
    HEAVING,
    MODES,
    RESONANCE_TOL,
    CableProperties,
    HeavingCable,
    _heavy,
    _warn_resonance,
)

__all__ = [
    "axial_lumped_model",
    "lateral_lumped_model",
    "lumped_frequencies",
    "axial_lumped_forced_tension",
]


# ---------------------------------------------------------------------------------------
# Lumped-mass models (the independent numerical check)
# ---------------------------------------------------------------------------------------


def _chain(n: int, element_stiffness: np.ndarray) -> np.ndarray:
    """Stiffness of a chain of springs, nodes 0..n, with node n (the top) removed."""
    K = np.zeros((n + 1, n + 1))
    i = np.arange(n)
    np.add.at(K, (i, i), element_stiffness)
    np.add.at(K, (i + 1, i + 1), element_stiffness)
    np.add.at(K, (i, i + 1), -element_stiffness)
    np.add.at(K, (i + 1, i), -element_stiffness)
    return K[:n, :n]


@v.checked(length=v.Positive(), cable=CABLE, n_elements=MODES, end_mass=v.NonNegative())
def axial_lumped_model(
    length: float, cable: CableProperties, n_elements: int, end_mass: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and (diagonal) mass matrices of a lumped-mass model of axial motion.

    ``n_elements`` equal springs ``EA/h`` (``h = L / n_elements``) join nodes
    ``s_i = i h``; each node carries the mass of half of each adjacent element, node 0 also
    the vehicle's. The top node ``i = n_elements`` is fixed (ship) and removed, so the
    matrices are ``n_elements x n_elements`` over nodes 0 .. n_elements - 1.

    Parameters
    ----------
    length : float
        Deployed length (m), > 0.
    cable : CableProperties
        The cable.
    n_elements : int
        Number of elements, >= 1.
    end_mass : float, optional
        Vehicle mass at node 0 (kg), >= 0.

    Returns
    -------
    K, M : numpy.ndarray
        Symmetric stiffness (N/m) and diagonal mass (kg) matrices.
    """
    c = cable
    n = n_elements
    Mv = end_mass
    h = length / n
    K = _chain(n, np.full(n, c.EA / h))
    m = np.full(n, c.mass_per_length * h)
    m[0] = 0.5 * c.mass_per_length * h + Mv
    return K, np.diag(m)


@v.checked(length=v.Positive(), cable=CABLE, n_elements=MODES, vehicle_wet_weight=v.NonNegative())
def lateral_lumped_model(
    length: float, cable: CableProperties, n_elements: int, vehicle_wet_weight: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Lumped-mass (finite-difference) model of the lateral string equation with tension ``w s``.

    Discretises ``(m + m_a) q_tt = d/ds (T dq/ds)`` with ``T(s) = W_v + w s`` in flux form:
    element ``e`` between nodes ``e`` and ``e + 1`` has stiffness ``T(s_{e+1/2}) / h``. The
    top node is fixed (removed); node 0 (the vehicle end) is free. For a heavy cable
    ``T dq/ds = w s dq/ds``, which is the course's ``T q_ss + w q_s``.

    Parameters
    ----------
    length : float
        Deployed length (m), > 0.
    cable : CableProperties
        The cable (heavier than water).
    n_elements : int
        Number of elements, >= 1.
    vehicle_wet_weight : float, optional
        In-water weight of the vehicle (N), >= 0 (0 gives the Bessel problem).

    Returns
    -------
    K, M : numpy.ndarray
        Symmetric stiffness (N/m) and diagonal mass (kg) matrices, ``n_elements`` square.
    """
    c = cable
    n = n_elements
    Wv = vehicle_wet_weight
    w = _heavy(c)
    h = length / n
    s_mid = (np.arange(n) + 0.5) * h
    K = _chain(n, (Wv + w * s_mid) / h)
    mt = c.mass_per_length + c.added_mass_per_length
    m = np.full(n, mt * h)
    m[0] = 0.5 * mt * h
    return K, np.diag(m)


def _sizes(K: np.ndarray, M: np.ndarray, n_modes: int) -> None:
    if K.shape != M.shape:
        raise ValueError(f"K and M must be square and of one shape, got {K.shape}, {M.shape}")
    if n_modes > K.shape[0]:
        raise ValueError(f"n_modes must be in [1, {K.shape[0]}], got {n_modes}")


@v.checked(
    K=v.Square(), M=v.Square(), n_modes=MODES,
    method=v.OneOf(choices=("auto", "dense", "tridiagonal")),
    relations=[v.Relation(_sizes, ("n_modes", 10**9))],
)  # fmt: skip
def lumped_frequencies(
    K: ArrayLike, M: ArrayLike, n_modes: int = 1, method: str = "auto"
) -> np.ndarray:
    """Lowest natural frequencies of ``K x = omega^2 M x``.

    Parameters
    ----------
    K, M : array_like
        Symmetric stiffness and positive-definite mass matrices, same square shape.
    n_modes : int, optional
        Number of modes, in ``[1, n]``.
    method : {"auto", "dense", "tridiagonal"}, optional
        ``"dense"``: ``scipy.linalg.eigh(K, M, subset_by_index=...)``, the generalized
        symmetric solver. ``"tridiagonal"``: for a diagonal ``M`` and tridiagonal ``K`` (every
        lumped model of this module), scale to ``M^-1/2 K M^-1/2`` and use
        ``scipy.linalg.eigh_tridiagonal`` with ``select="i"``, which costs O(n) per mode.
        ``"auto"`` picks ``"tridiagonal"`` when the structure allows it.

    Returns
    -------
    numpy.ndarray
        Frequencies (rad/s), ascending, shape ``(n_modes,)``.
    """
    Kc = np.asarray(K)
    Mc = np.asarray(M)
    nm = n_modes
    m = np.diag(Mc)
    structured = bool(
        np.all(m > 0.0)
        and np.array_equal(Mc, np.diag(m))
        and np.array_equal(Kc, np.triu(np.tril(Kc, 1), -1))
    )
    for name, mat in (("K", Kc), ("M", Mc)):
        if not np.allclose(mat, mat.T, rtol=1e-12, atol=1e-12 * float(np.max(np.abs(mat)))):
            raise ValueError(f"{name} must be symmetric (|{name} - {name}^T| > 1e-12 |{name}|)")
    try:
        np.linalg.cholesky(Mc)
    except np.linalg.LinAlgError as exc:
        raise ValueError("M must be positive definite (a mass matrix)") from exc
    if method == "tridiagonal" and not structured:
        raise ValueError("method 'tridiagonal' needs a diagonal M > 0 and a tridiagonal K")
    if method == "dense" or not structured:
        lam = scipy.linalg.eigh(Kc, Mc, eigvals_only=True, subset_by_index=[0, nm - 1])
    else:
        r = 1.0 / np.sqrt(m)
        diag = np.diag(Kc) * r * r
        off = np.diag(Kc, 1) * r[:-1] * r[1:]
        lam = scipy.linalg.eigh_tridiagonal(
            diag, off, eigvals_only=True, select="i", select_range=(0, nm - 1)
        )
    if lam[0] < -1e-9 * max(float(np.max(np.abs(lam))), 1e-300):
        raise ValueError("K must be positive semidefinite (a stiffness matrix)")
    return np.sqrt(np.clip(lam, 0.0, None))


@v.checked(heaving=HEAVING, n_elements=MODES, resonance_tol=RESONANCE_TOL)
def axial_lumped_forced_tension(
    heaving: HeavingCable, n_elements: int, resonance_tol: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Steady harmonic tension of the lumped-mass model with the top heaving.

    Solves ``(K_ff - omega^2 M_ff) u_f = -K_ft P`` (a banded solve) for the free nodes with
    the top node's displacement ``P`` prescribed (the model is :func:`axial_lumped_model`
    of the heaving cable), then takes the element tensions ``EA (u_{e+1} - u_e)/h``.
    The sign convention is that of :func:`dynamic_tension` (which is ``-EA du/ds``).

    Parameters
    ----------
    heaving : HeavingCable
        The cable, its length and end mass, and the top's heave (``omega``, ``amplitude``).
    n_elements : int
        Number of elements, >= 1.
    resonance_tol : float, optional
        If ``|1 - (omega / omega_k)^2|`` is at or below this value for a natural frequency
        ``omega_k`` of the lumped model, the forcing is at resonance: a
        :class:`ResonanceWarning` is issued and ``inf`` returned. In ``(0, 1)``.

    Returns
    -------
    s_mid, tension : numpy.ndarray
        Element midpoints (m, up from the vehicle) and tension amplitudes (N).

    Warns
    -----
    ResonanceWarning
        At resonance (see ``resonance_tol``), as :func:`dynamic_tension`.
    """
    w_, P, cable = heaving.omega, heaving.amplitude, heaving.cable
    K, M = axial_lumped_model(heaving.length, cable, n_elements, heaving.end_mass)
    n = K.shape[0]
    h = heaving.length / n
    wk = lumped_frequencies(K, M, n)
    if np.min(np.abs(1.0 - (w_ / wk[wk > 0]) ** 2), initial=np.inf) <= resonance_tol:
        _warn_resonance(w_, f"a natural frequency of the lumped model ({n} elements)")
        return (np.arange(n) + 0.5) * h, np.full(n, np.inf)
    rhs = np.zeros(n)
    rhs[-1] = cable.EA / h * P  # -K_ft P: the spring to the top node
    A = K - w_ * w_ * M  # tridiagonal: solve it as a banded system
    ab = np.zeros((3, n))
    ab[0, 1:] = np.diag(A, 1)
    ab[1] = np.diag(A)
    ab[2, :-1] = np.diag(A, -1)
    u = scipy.linalg.solve_banded((1, 1), ab, rhs)
    u_all = np.append(u, P)
    tension = -cable.EA * np.diff(u_all) / h
    return (np.arange(n) + 0.5) * h, tension
