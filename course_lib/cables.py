"""Towing cables: properties, axial (heave) and lateral dynamics, critical angle, strumming.

Coordinates and conventions used throughout
-------------------------------------------
* ``s`` is the arc length measured **from the vehicle (bottom) end up** to the ship, so that
  ``s = 0`` is the vehicle and ``s = L`` the top of the cable, where the ship imposes its
  motion. With this ``s`` the static tension of a cable hanging from the ship is
  ``T(s) = W_v + w s`` and the source's dynamic tension ``EA P k sin(ks)/cos(kL)`` vanishes at
  the free lower end (``s = 0``), as it must.
* Axial displacement ``u(s, t)`` is positive in the direction of increasing ``s``; the
  dynamic tension is ``EA du/ds``.
* Cable angles ``phi`` are measured **from the horizontal** (``phi = 90 deg`` is a vertical
  cable), as in the course's lateral equation where ``sin(phi) ~ 1`` means "nearly vertical".
* Frequencies are circular (rad/s) unless a name says ``_hz``.

Analytic results sit next to an independent lumped-mass discretisation of the same cable
(:func:`axial_lumped_model`, :func:`lateral_lumped_model`), whose eigenfrequencies converge to
the analytic ones as the mesh is refined. The cable and its load case
(:class:`CableProperties`, :class:`HeavingCable`) live in :mod:`course_lib.cables_properties`
and the lumped models in :mod:`course_lib.cables_lumped`, which builds on the properties
only; this module imports both and re-exports every name.

Examples
--------
>>> cable = cable_properties(diameter=0.02, modulus=1e11, density=5000.0)
>>> round(cable.wet_weight_per_length, 4)        # N/m in sea water, g = 9.80665
12.2464
>>> round(cable.axial_wave_speed, 1)             # m/s, sqrt(E / rho)
4472.1
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq
from scipy.special import jn_zeros, jv

from . import _validate as v
from .cables_lumped import (
    axial_lumped_forced_tension,
    axial_lumped_model,
    lateral_lumped_model,
    lumped_frequencies,
)
from .cables_properties import (
    CABLE,
    HEAVING,
    MODES,
    RESONANCE_TOL,
    CableProperties,
    HeavingCable,
    ResonanceWarning,
    _heavy,
    _warn_resonance,
    cable_properties,
)
from .constants import GRAVITY, SEAWATER_DENSITY

__all__ = [
    "SEAWATER_DENSITY",
    "GRAVITY",
    "ResonanceWarning",
    "CableProperties",
    "cable_properties",
    "axial_eigenvalues",
    "axial_natural_frequencies",
    "axial_threshold_length",
    "HeavingCable",
    "dynamic_tension",
    "static_tension",
    "critical_angle",
    "towing_speed_at_critical_angle",
    "lateral_natural_frequencies",
    "lateral_mode_shape",
    "strumming_speeds",
    "axial_lumped_model",
    "lateral_lumped_model",
    "lumped_frequencies",
    "axial_lumped_forced_tension",
]


# ---------------------------------------------------------------------------------------
# Axial (heave) dynamics: m u_tt = EA u_ss, u(L) = 0 (ship), M u_tt(0) = EA u_s(0) (vehicle)
# ---------------------------------------------------------------------------------------


@v.checked(mass_ratio=v.NonNegative(), n_modes=MODES)
def axial_eigenvalues(mass_ratio: float, n_modes: int = 1) -> np.ndarray:
    """Roots ``beta_n = k_n L`` of the axial frequency equation ``beta tan(beta) = 1/mass_ratio``.

    The cable is fixed at the top and carries an end mass ``M`` at the bottom;
    ``mass_ratio = M / (m L)``. The n-th root lies in ``((n-1) pi, (n-1) pi + pi/2)``.
    It is found by Brent's method, to a relative tolerance of a few ulps, as the offset
    from the end of that interval it tends to, so that no ratio loses digits; at the
    extremes (``mass_ratio (n - 1/2) pi < 1e-8``, ``mass_ratio > 1e16``) the asymptotic
    forms below, whose next terms are then below the rounding error, give it:

    * ``mass_ratio <= 1``: ``beta = (n - 1/2) pi - eps`` with
      ``sin(eps) = mass_ratio beta cos(eps)``; as ``mass_ratio -> 0`` this is the
      fixed-free string, ``beta_n = (2n - 1) pi / 2``, with the first correction
      ``eps ~ mass_ratio (n - 1/2) pi``;
    * ``mass_ratio > 1``: ``beta = (n - 1) pi + delta`` with
      ``mass_ratio beta sin(delta) = cos(delta)``; as ``mass_ratio -> inf`` the first
      mode is the lumped spring and mass, ``beta_1 ~ 1 / sqrt(mass_ratio)``
      (``omega_1 = sqrt(EA / (M L))``), and the others ``delta ~ 1 / (mass_ratio
      (n - 1) pi)``: the cable between a fixed top and a nearly fixed mass.

    Either equation changes sign exactly at the ends of its bracket ``[0, pi/2]``.

    Parameters
    ----------
    mass_ratio : float
        End mass over cable mass, ``M / (m L)``, >= 0.
    n_modes : int, optional
        Number of roots wanted, >= 1.

    Returns
    -------
    numpy.ndarray
        ``beta_1 < beta_2 < ...`` (dimensionless), shape ``(n_modes,)``.

    Examples
    --------
    >>> axial_eigenvalues(0.0, 2) / np.pi                # the free end: (2n - 1) / 2
    array([0.5, 1.5])
    >>> float(axial_eigenvalues(1e-20)[0] / (np.pi / 2))  # the string, 1 - 1e-20
    1.0
    >>> float(axial_eigenvalues(1e20)[0] * 1e10)         # the spring and mass, 1/sqrt(1e20)
    1.0
    """
    return np.array([_axial_root(mass_ratio, i) for i in range(1, n_modes + 1)])


def _axial_root(mu: float, n: int) -> float:
    """The n-th root of ``mu beta sin(beta) = cos(beta)`` (see :func:`axial_eigenvalues`)."""
    rtol = 4 * np.finfo(float).eps
    if mu <= 1.0:
        top = (n - 0.5) * math.pi
        if mu * top < 1e-8:  # the string and its first correction, exact to rounding
            return top - mu * top / (1.0 + mu)

        def string(eps: float) -> float:
            return math.sin(eps) - mu * (top - eps) * math.cos(eps)

        return top - brentq(string, 0.0, math.pi / 2, xtol=1e-300, rtol=rtol, maxiter=400)
    base = (n - 1) * math.pi
    if mu > 1e16:  # the spring and mass (n = 1), the nearly fixed mass (n > 1)
        return 1.0 / math.sqrt(mu) if n == 1 else base + 1.0 / (mu * base)

    def mass(delta: float) -> float:
        return (base + delta) * math.sin(delta) - math.cos(delta) / mu

    return base + brentq(mass, 0.0, math.pi / 2, xtol=1e-300, rtol=rtol, maxiter=400)


@v.checked(length=v.Positive(), cable=CABLE, end_mass=v.NonNegative(), n_modes=MODES)
def axial_natural_frequencies(
    length: float, cable: CableProperties, end_mass: float = 0.0, n_modes: int = 1
) -> np.ndarray:
    """Undamped axial natural frequencies of a cable fixed at the top (ship).

    ``omega_n = beta_n c / L`` with ``c = sqrt(EA/m)`` and ``beta_n`` from
    :func:`axial_eigenvalues` for ``mass_ratio = end_mass / (m L)``.

    Parameters
    ----------
    length : float
        Deployed length ``L`` (m), > 0.
    cable : CableProperties
        The cable.
    end_mass : float, optional
        Vehicle mass (material plus added) at the lower end (kg), >= 0.
    n_modes : int, optional
        Number of modes, >= 1.

    Returns
    -------
    numpy.ndarray
        Natural frequencies (rad/s), ascending, shape ``(n_modes,)``.
    """
    beta = axial_eigenvalues(end_mass / (cable.mass_per_length * length), n_modes)
    return beta * cable.axial_wave_speed / length


@v.checked(wave_period=v.Positive(), cable=CABLE, end_mass=v.NonNegative())
def axial_threshold_length(
    wave_period: float, cable: CableProperties, end_mass: float = 0.0
) -> float:
    """Deployed length at which the first axial natural frequency equals ``2 pi / wave_period``.

    The first natural frequency falls monotonically with length; shorter cables have their
    first axial mode above (faster than) the fastest waves, longer ones below. With
    ``k = omega / c`` the frequency equation ``beta tan(beta) = m L / M`` at ``beta = k L``
    reads ``tan(k L) = m / (M k)``, so the length is explicit:
    ``L = arctan(m / (M k)) / k`` -- the free end's quarter wave ``pi / (2 k)`` when
    ``M = 0``, the spring and mass ``EA / (M omega^2)`` when ``M >> m / k``.

    Parameters
    ----------
    wave_period : float
        Period of the fastest waves the ship responds to (s), > 0.
    cable : CableProperties
        The cable.
    end_mass : float, optional
        Vehicle mass at the lower end (kg), >= 0.

    Returns
    -------
    float
        Threshold length (m).

    Examples
    --------
    >>> cable = cable_properties(diameter=0.02, modulus=1e11, density=5000.0)
    >>> L = axial_threshold_length(8.0, cable, end_mass=500.0)
    >>> round(L, 1)
    8626.3
    >>> w1 = axial_natural_frequencies(L, cable, 500.0)[0]   # the first mode at L
    >>> bool(abs(w1 * 8.0 / (2 * np.pi) - 1.0) < 1e-12)
    True
    """
    k = 2.0 * math.pi / (wave_period * cable.axial_wave_speed)
    return math.atan2(cable.mass_per_length, end_mass * k) / k


def _along(s: np.ndarray, length: float) -> None:
    if s.size and (s.min() < 0.0 or s.max() > length * (1 + 1e-12)):
        raise ValueError(f"s must lie in [0, length] = [0, {length:g}] m")


ALONG: dict[str, Any] = dict(
    s=v.Array(), length=v.Positive(), relations=[v.Relation(_along, ("s", -1.0))]
)
"""Positions ``s`` on a cable of a given length, 0 <= s <= length."""


def _on_cable(s: np.ndarray, heaving: HeavingCable) -> None:
    _along(s, heaving.length)


@v.checked(
    s=v.Array(), heaving=HEAVING, resonance_tol=RESONANCE_TOL,
    relations=[v.Relation(_on_cable, ("s", -1.0))],
)  # fmt: skip
def dynamic_tension(s: ArrayLike, heaving: HeavingCable, resonance_tol: float = 1e-6) -> np.ndarray:
    """Dynamic tension along a cable whose top heaves harmonically (undamped).

    With ``s`` measured up from the vehicle, ``k = omega sqrt(m/EA)`` and
    ``mu = end_mass k / m``, the steady harmonic solution has tension amplitude ::

        T(s) = EA P k (sin(ks) + mu cos(ks)) / (cos(kL) - mu sin(kL)),

    which for a massless vehicle (``mu = 0``) is the course's ``EA P k sin(ks)/cos(kL)``.
    The sign is that of the source formula: when the top moves as ``P cos(omega t)`` the
    tension fluctuates as ``-T(s) cos(omega t)`` (for ``kL < pi/2`` the cable slackens while
    the ship is on the crest); use ``abs`` for the amplitude.

    Parameters
    ----------
    s : float or array_like
        Positions along the cable measured up from the vehicle (m), in ``[0, length]``.
    heaving : HeavingCable
        The cable, its length and end mass, and the top's heave (``omega``, ``amplitude``).
    resonance_tol : float, optional
        If the normalised denominator ``|cos(kL) - mu sin(kL)| / sqrt(1 + mu^2)`` is at or
        below this value the forcing is *at resonance*: a :class:`ResonanceWarning` is
        issued and ``inf`` (with the sign of the numerator) is returned instead of a huge
        finite number. In ``(0, 1)``.

    Returns
    -------
    numpy.ndarray
        Tension amplitude (N), the shape of ``s``.

    Warns
    -----
    ResonanceWarning
        At resonance (see ``resonance_tol``).
    """
    h = heaving
    L, P, c, M = h.length, h.amplitude, h.cable, h.end_mass
    pos = np.asarray(s)
    k = h.omega * math.sqrt(c.mass_per_length / c.EA)
    mu = M * k / c.mass_per_length
    num = c.EA * P * k * (np.sin(k * pos) + mu * np.cos(k * pos))
    den = math.cos(k * L) - mu * math.sin(k * L)
    if abs(den) / math.sqrt(1.0 + mu * mu) <= resonance_tol:
        _warn_resonance(h.omega, f"an axial natural frequency of the cable (L = {L:.6g} m)")
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(num == 0.0, 0.0, np.copysign(np.inf, num) * math.copysign(1.0, den))
    return num / den


@v.checked(s=v.Array(nonnegative=True), cable=CABLE, vehicle_wet_weight=v.NonNegative())
def static_tension(s: ArrayLike, cable: CableProperties, vehicle_wet_weight: float = 0.0) -> Any:
    """Static tension of a hanging cable, ``T(s) = W_v + w s`` (``s`` up from the vehicle).

    Parameters
    ----------
    s : float or array_like
        Positions measured up from the vehicle (m), >= 0.
    cable : CableProperties
        The cable.
    vehicle_wet_weight : float, optional
        In-water weight of the vehicle (N), >= 0.

    Returns
    -------
    numpy.ndarray
        Static tension (N), the shape of ``s``.
    """
    return vehicle_wet_weight + cable.wet_weight_per_length * np.asarray(s)


# ---------------------------------------------------------------------------------------
# Towing: the critical angle
# ---------------------------------------------------------------------------------------


def _drag_scale(cable: CableProperties, normal_drag_coefficient: float) -> float:
    return 0.5 * cable.rho_water * normal_drag_coefficient * cable.diameter


TOW: dict[str, v.Rule] = dict(cable=CABLE, normal_drag_coefficient=v.Positive())
"""The rules of a towed cable and its normal drag coefficient."""


@v.checked(speed=v.Positive(), **TOW)
def critical_angle(speed: float, cable: CableProperties, normal_drag_coefficient: float) -> float:
    """Critical angle ``phi_c`` (rad, from the horizontal) of a towed cable without tangential drag.

    Far from its ends such a cable is straight at the angle where the normal components
    balance: ``w cos(phi_c) = 1/2 rho C_n d U^2 sin^2(phi_c)``. With ``R = 1/2 rho C_n d U^2``
    this is a quadratic in ``cos(phi_c)``, whose root in ``(0, 1]`` is
    ``cos(phi_c) = (sqrt(w^2 + 4 R^2) - w) / (2 R)``.

    Parameters
    ----------
    speed : float
        Towing speed ``U`` (m/s), > 0.
    cable : CableProperties
        The cable (heavier than water).
    normal_drag_coefficient : float
        ``C_n``, > 0.

    Returns
    -------
    float
        ``phi_c`` in radians, in ``(0, pi/2)``.
    """
    U = speed
    c = cable
    w = _heavy(c)
    R = _drag_scale(c, normal_drag_coefficient) * U * U
    # (sqrt(w^2 + 4R^2) - w) / (2R), written so that it keeps its digits when R << w:
    cos_phi = 2.0 * R / (math.sqrt(w * w + 4.0 * R * R) + w)
    return math.acos(cos_phi)


@v.checked(phi_c=v.Real(low=0.0, high=math.pi / 2, low_open=True, high_open=True), **TOW)
def towing_speed_at_critical_angle(
    phi_c: float, cable: CableProperties, normal_drag_coefficient: float
) -> float:
    """Towing speed at which the critical angle is ``phi_c`` (inverse of :func:`critical_angle`).

    ``U = sqrt(2 w cos(phi_c) / (rho C_n d sin^2(phi_c)))``. Speeds above it make the cable
    flatter (smaller ``phi_c``, larger angle from the vertical).

    Parameters
    ----------
    phi_c : float
        Critical angle from the horizontal (rad), in ``(0, pi/2)``.
    cable : CableProperties
        As in :func:`critical_angle`.
    normal_drag_coefficient : float
        As in :func:`critical_angle`.

    Returns
    -------
    float
        Towing speed (m/s).
    """
    phi = phi_c
    c = cable
    w = _heavy(c)
    K = _drag_scale(c, normal_drag_coefficient)
    return math.sqrt(w * math.cos(phi) / (K * math.sin(phi) ** 2))


# ---------------------------------------------------------------------------------------
# Lateral dynamics: (m + m_a) q_tt = (w s q_s)_s  ->  q = c J0(2 sqrt(gamma s))
# ---------------------------------------------------------------------------------------


@v.checked(length=v.Positive(), cable=CABLE, n_modes=MODES)
def lateral_natural_frequencies(
    length: float, cable: CableProperties, n_modes: int = 1
) -> np.ndarray:
    """Lateral natural frequencies of a nearly vertical cable with tension ``w s``.

    The mode shapes are ``q = J0(2 sqrt(gamma s))`` with ``gamma = (m + m_a) omega^2 / w``;
    a fixed top (``q(L) = 0``) gives ``2 sqrt(gamma_n L) = j_{0,n}``, the n-th zero of
    ``J0``, so ``omega_n = (j_{0,n} / 2) sqrt(w / ((m + m_a) L))``.

    Parameters
    ----------
    length : float
        Deployed length ``L`` (m), > 0.
    cable : CableProperties
        The cable (heavier than water).
    n_modes : int, optional
        Number of modes, >= 1.

    Returns
    -------
    numpy.ndarray
        Natural frequencies (rad/s), shape ``(n_modes,)``.
    """
    L = length
    c = cable
    n = n_modes
    w = _heavy(c)
    mt = c.mass_per_length + c.added_mass_per_length
    return 0.5 * jn_zeros(0, n) * math.sqrt(w / (mt * L))


@v.checked(**ALONG, mode=MODES)
def lateral_mode_shape(s: ArrayLike, length: float, mode: int) -> np.ndarray:
    """Lateral mode shape ``J0(j_{0,n} sqrt(s/L))``, 1 at the vehicle, 0 at the top.

    Parameters
    ----------
    s : float or array_like
        Positions up from the vehicle (m), in ``[0, length]``.
    length : float
        Deployed length (m), > 0.
    mode : int
        Mode number ``n``, >= 1.

    Returns
    -------
    numpy.ndarray
        Mode shape values, the shape of ``s``.
    """
    return jv(0, jn_zeros(0, mode)[-1] * np.sqrt(np.asarray(s) / length))


@v.checked(length=v.Array(positive=True), cable=CABLE, n_modes=MODES, strouhal=v.Positive())
def strumming_speeds(
    length: ArrayLike, cable: CableProperties, n_modes: int = 3, strouhal: float = 0.2
) -> np.ndarray:
    """Towing speeds at which vortex shedding ``f = St U / d`` meets each lateral mode.

    ``U_n = f_n d / St`` with ``f_n = omega_n / (2 pi)`` from
    :func:`lateral_natural_frequencies`.

    Parameters
    ----------
    length : float or array_like
        Deployed length(s) (m), > 0.
    cable : CableProperties
        The cable (heavier than water).
    n_modes : int, optional
        Number of modes, >= 1.
    strouhal : float, optional
        Strouhal number ``St``, > 0 (0.2 in the course).

    Returns
    -------
    numpy.ndarray
        Speeds (m/s), shape ``(n_modes,) + shape(length)``.
    """
    Ls = np.asarray(length)
    c = cable
    n = n_modes
    St = strouhal
    w = _heavy(c)
    mt = c.mass_per_length + c.added_mass_per_length
    omega_unit = 0.5 * jn_zeros(0, n) * math.sqrt(w / mt)  # times 1/sqrt(L)
    f = np.multiply.outer(omega_unit, 1.0 / np.sqrt(Ls)) / (2.0 * math.pi)
    return f * c.diameter / St
