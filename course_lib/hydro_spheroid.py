"""Exact potential-flow added mass of a prolate spheroid (Lamb) and the Munk moment
(part of :mod:`course_lib.hydro`, where every name is importable).

Examples
--------
>>> k = spheroid_lamb_coefficients(10.0, 10.0)     # a sphere: k1 = k2 = 1/2
>>> [round(float(x), 6) for x in (k.k1, k.k2)]
[0.5, 0.5]
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from . import _validate as v
from .hydro_profiles import FLOW, RHO_SEAWATER

__all__ = [
    "LambCoefficients",
    "spheroid_lamb_coefficients",
    "SpheroidAddedMass",
    "spheroid_added_mass",
    "munk_moment",
    "munk_moment_derivative",
]


# --------------------------------------------------------------------------- spheroid
class LambCoefficients(NamedTuple):
    """Lamb's integrals and added-mass coefficients of a prolate spheroid."""

    eccentricity: float
    alpha0: float
    beta0: float
    k1: float  # longitudinal (in-line) added mass / displaced mass
    k2: float  # transverse (cross-body) added mass / displaced mass
    k_rot: float  # k': rotational added inertia / displaced moment of inertia


def _lamb_series(e: float) -> tuple[float, float, float]:
    """alpha0, beta0 and S = (beta0 - alpha0)/e^2 by their power series in e^2."""
    e2 = e * e
    alpha0, beta0 = 2.0 / 3.0, 2.0 / 3.0
    s = 0.0
    term = 1.0
    for n in range(1, 200):
        if n > 1:
            term *= e2
        t2 = term * e2  # e^(2n)
        alpha0 += 2.0 * t2 * (1.0 / (2 * n + 3) - 1.0 / (2 * n + 1))
        beta0 += t2 * (1.0 / (2 * n + 1) - 1.0 / (2 * n + 3))
        s += 6.0 * term / ((2 * n + 1) * (2 * n + 3))
        if term < 1e-18:
            break
    return alpha0, beta0, s


PROLATE: dict[str, Any] = dict(
    length=v.Positive(), diameter=v.Positive(), relations=[v.Compare("diameter", "<=", "length")]
)
"""The rules of a prolate spheroid's length and diameter (L >= D > 0)."""


@v.checked(**PROLATE)
def spheroid_lamb_coefficients(length: float, diameter: float) -> LambCoefficients:
    """Lamb's coefficients of a prolate spheroid (length >= diameter).

    With semi-axes a = L/2 >= b = D/2 and eccentricity ``e = sqrt(1 - (b/a)^2)``::

        alpha0 = 2 (1 - e^2)/e^3 (atanh(e) - e)
        beta0  = 1/e^2 - (1 - e^2)/e^3 atanh(e)
        k1 = alpha0/(2 - alpha0),  k2 = beta0/(2 - beta0)
        k' = e^4 (beta0 - alpha0) / ((2 - e^2)(2 e^2 - (2 - e^2)(beta0 - alpha0)))

    (Lamb, *Hydrodynamics*, section 373). Near the sphere (e < 0.2) the power series
    in e^2 is used instead of the closed forms, which cancel badly there. Limits:
    sphere ``k1 = k2 = 1/2, k' = 0``; slender body ``k1 -> 0, k2 -> 1, k' -> 1``.

    Parameters
    ----------
    length, diameter : float
        L and D in m (any consistent unit), > 0, with L >= D.

    Returns
    -------
    LambCoefficients
    """
    ratio = diameter / length
    e = math.sqrt(max(1.0 - ratio * ratio, 0.0))
    if e < 0.2:
        alpha0, beta0, s = _lamb_series(e)
    else:
        # 1 - e^2 = (D/L)^2 and atanh(e) = log((1 + e) / (D/L)) hold without rounding e
        # to 1 (atanh(1) is a math domain error at L/D >= 1e8)
        one_m_e2 = ratio * ratio
        at = math.log1p(e) - math.log(ratio)
        alpha0 = 2.0 * one_m_e2 / e**3 * (at - e)
        beta0 = 1.0 / e**2 - one_m_e2 / e**3 * at
        s = (beta0 - alpha0) / (e * e)
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    e2 = e * e
    k_rot = e2 * e2 * s / ((2.0 - e2) * (2.0 - (2.0 - e2) * s))
    return LambCoefficients(e, alpha0, beta0, k1, k2, k_rot)


class SpheroidAddedMass(NamedTuple):
    """Added masses of a prolate spheroid (kg, kg m^2) and its displaced mass."""

    m11: float  # in-line (surge)
    m22: float  # cross-body (sway, = heave m33)
    I55: float  # pitch (= yaw I66)
    displaced_mass: float


@v.checked(**PROLATE, rho=FLOW["rho"])
def spheroid_added_mass(
    length: float, diameter: float, rho: float = RHO_SEAWATER
) -> SpheroidAddedMass:
    """Exact potential-flow added mass of a prolate spheroid.

    ``m11 = k1 rho V``, ``m22 = k2 rho V``, ``I55 = k' rho V (a^2 + b^2)/5`` with
    ``V = 4/3 pi a b^2`` and Lamb's coefficients (:func:`spheroid_lamb_coefficients`).

    Parameters
    ----------
    length, diameter : float
        L >= D, m, > 0.
    rho : float
        Density, kg/m^3, > 0.

    Returns
    -------
    SpheroidAddedMass
        ``m11``, ``m22`` (kg), ``I55`` (kg m^2) and the displaced mass (kg).
    """
    c = spheroid_lamb_coefficients(length, diameter)
    a, b = length / 2.0, diameter / 2.0
    mass = rho * 4.0 / 3.0 * math.pi * a * b * b
    return SpheroidAddedMass(c.k1 * mass, c.k2 * mass, c.k_rot * mass * (a * a + b * b) / 5.0, mass)


# --------------------------------------------------------------------------- Munk moment
MUNK = dict(m11=v.NonNegative(), m22=v.NonNegative(), U=FLOW["U"])
"""The rules of the added masses and the speed of the Munk moment."""


@v.checked(**MUNK, alpha=v.Array())
def munk_moment(m11: float, m22: float, U: float, alpha: float | np.ndarray) -> np.ndarray:
    """Munk moment on a body at angle of attack alpha in potential flow.

    ``M = (m22 - m11) u w = 0.5 (m22 - m11) U^2 sin(2 alpha)`` with u = U cos alpha,
    w = U sin alpha; bow-up (destabilising) for alpha > 0 when m22 > m11.

    Parameters
    ----------
    m11, m22 : float
        In-line and cross-body added masses, kg, >= 0.
    U : float
        Speed, m/s, > 0.
    alpha : float or array
        Angle of attack, rad (w/u = tan alpha).

    Returns
    -------
    ndarray
        Pitch moment M (N m), bow-up positive, the shape of ``alpha``.
    """
    return 0.5 * (m22 - m11) * U**2 * np.sin(2.0 * alpha)


@v.checked(**MUNK)
def munk_moment_derivative(m11: float, m22: float, U: float) -> float:
    """The linearised Munk moment ``M_w = U (m22 - m11)`` (kg m/s), > 0 destabilising.

    Parameters
    ----------
    m11, m22, U : float
        The added masses (kg, >= 0) and the speed (m/s, > 0), as in :func:`munk_moment`.

    Returns
    -------
    float
        ``M_w`` in kg m/s.
    """
    return U * (m22 - m11)
