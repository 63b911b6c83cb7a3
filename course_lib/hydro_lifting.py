"""Lift slopes, fins, sails and the Jorgensen / Hoerner body formulas (part of
:mod:`course_lib.hydro`, where every name is importable; sign conventions there).

Examples
--------
>>> round(lift_slope_lifting_line(6.0), 4)         # 2 pi A / (A + 2), per radian
4.7124
>>> Z_w, M_w = hoerner_derivatives(1.2, 0.53, 10.0, 1.0, 2.0, 1000.0)
>>> round(Z_w, 1), round(M_w, 1)
(-1200.0, 5300.0)
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import astuple, dataclass
from typing import NamedTuple

import numpy as np

from . import _validate as v
from .hydro_profiles import FLOW, RHO_SEAWATER

__all__ = [
    "lift_slope_helmbold",
    "lift_slope_lifting_line",
    "lift_slope_slender_wing",
    "FinDerivatives",
    "fin_derivatives",
    "neutral_fin_area",
    "SailDerivatives",
    "sail_sway_derivatives",
    "jorgensen_coefficients",
    "HeaveDerivatives",
    "jorgensen_derivatives",
    "hoerner_derivatives",
    "flat_stern_diameter",
]


# --------------------------------------------------------------------------- lift slopes
@v.checked(aspect_ratio=v.Positive(), section_slope=v.Positive())
def lift_slope_helmbold(aspect_ratio: float, section_slope: float = 2.0 * math.pi) -> float:
    """Helmbold's lift slope of an unswept wing (per radian).

    ``C_L_alpha = a0 A / (a0/pi + sqrt(A^2 + (a0/pi)^2))`` with the section slope a0
    (2 pi for a thin section). It joins Jones' slender-wing value pi A/2 (A -> 0) to
    the two-dimensional a0 (A -> inf), and is close to lifting-line theory
    2 pi A/(A + 2) at large A.

    Parameters
    ----------
    aspect_ratio : float
        Effective aspect ratio span^2/area, > 0 (double the geometric value of a
        surface mounted on a wall or a large hull).
    section_slope : float
        Two-dimensional lift slope a0 per radian, > 0.

    Returns
    -------
    float
        Three-dimensional lift slope per radian.
    """
    A = aspect_ratio
    a0 = section_slope
    k = a0 / math.pi
    return a0 * A / (k + math.sqrt(A * A + k * k))


@v.checked(aspect_ratio=v.Positive())
def lift_slope_lifting_line(aspect_ratio: float) -> float:
    """Prandtl's lifting-line lift slope ``2 pi A/(A + 2)`` (elliptic loading), per rad.

    Parameters
    ----------
    aspect_ratio : float
        Effective aspect ratio, > 0 (meant for A of about 4 and more).

    Returns
    -------
    float
        Lift slope per radian.
    """
    A = aspect_ratio
    return 2.0 * math.pi * A / (A + 2.0)


@v.checked(aspect_ratio=v.Positive())
def lift_slope_slender_wing(aspect_ratio: float) -> float:
    """Jones' slender-wing (low aspect ratio) lift slope ``pi A / 2``, per radian.

    Parameters
    ----------
    aspect_ratio : float
        Effective aspect ratio, > 0 (meant for A below about 1).

    Returns
    -------
    float
        Lift slope per radian.
    """
    return math.pi * aspect_ratio / 2.0


# --------------------------------------------------------------------------- fins, sail
class FinDerivatives(NamedTuple):
    """Heave/pitch derivatives of a lifting surface at station x_fin (SI units)."""

    Z_w: float
    M_w: float
    Z_q: float
    M_q: float


@v.checked(area=v.NonNegative(), lift_slope=v.Positive(), x_fin=v.Real(), **FLOW, x_ref=v.Real())
def fin_derivatives(
    area: float,
    lift_slope: float,
    x_fin: float,
    U: float,
    rho: float = RHO_SEAWATER,
    x_ref: float = 0.0,
) -> FinDerivatives:
    """Heave and pitch derivatives of horizontal fins (total planform area ``area``).

    The fins see the angle of attack ``(w - xi q)/U``, xi = x_fin - x_ref, and give the
    lift ``-0.5 rho U^2 S C_L_alpha (w - xi q)/U`` (upward for w > 0), so::

        Z_w = -0.5 rho U S C_L_alpha    M_w = -xi Z_w
        Z_q = -xi Z_w                   M_q = -xi^2 (-Z_w)

    Fins aft of x_ref (xi < 0) give M_w < 0 (stabilising) and M_q < 0 (damping).

    Parameters
    ----------
    area : float
        Total planform area of the fins, m^2, >= 0.
    lift_slope : float
        Lift slope C_L_alpha per radian, referred to ``area``, > 0.
    x_fin : float
        Station of the fins' centre of action, m.
    U : float
        Speed, m/s, > 0.
    rho : float
        Density, kg/m^3, > 0.
    x_ref : float
        Reference station.

    Returns
    -------
    FinDerivatives
        The fins' heave and pitch derivatives about ``x_ref``.
    """
    S = area
    cla = lift_slope
    xi = x_fin - x_ref
    zw = -0.5 * rho * U * S * cla
    return FinDerivatives(Z_w=zw, M_w=-xi * zw, Z_q=-xi * zw, M_q=xi * xi * zw)


@v.checked(
    M_w_body=v.NonNegative(),
    unit_fin=v.Instance(types=(FinDerivatives,), hint="from fin_derivatives(1.0, ...)"),
    relations=[v.Compare("unit_fin.M_w", "<", 0.0)],
)
def neutral_fin_area(M_w_body: float, unit_fin: FinDerivatives) -> float:
    """Fin area that makes the net M_w zero (neutral pitch stability about x_ref).

    The fins' derivatives are proportional to their area, so the area is the body's M_w
    over the M_w of one square metre of the fin, ``S = -M_w_body / M_w(1 m^2)`` (from
    :func:`fin_derivatives`, ``S = M_w_body / (0.5 rho U C_L_alpha (x_ref - x_fin))``).

    Parameters
    ----------
    M_w_body : float
        M_w of the body without the fins (kg m/s), >= 0 (a destabilising body).
    unit_fin : FinDerivatives
        The derivatives of 1 m^2 of the fin about x_ref,
        ``fin_derivatives(1.0, lift_slope, x_fin, U, rho, x_ref)``; its M_w must be < 0
        (a fin aft of x_ref, x_fin < x_ref, which stabilises).

    Returns
    -------
    float
        Fin planform area (m^2) that makes the total M_w zero.

    Examples
    --------
    >>> unit_fin = fin_derivatives(1.0, lift_slope=3.0, x_fin=-4.0, U=2.0, rho=1000.0)
    >>> unit_fin.M_w                      # per m^2 of fin: -4 (0.5 rho U C_L_alpha)
    -12000.0
    >>> neutral_fin_area(6000.0, unit_fin)
    0.5
    """
    return -M_w_body / unit_fin.M_w


class SailDerivatives(NamedTuple):
    """Sway-velocity derivatives of a sail (kg/s, kg m/s) and its lift slope."""

    lift_slope: float
    Y_v: float
    K_v: float
    N_v: float
    z_cp: float  # station of the centre of pressure (z down, so < 0 above the axis)


@v.checked(
    chord=v.Positive(),
    height=v.Positive(),
    x_sail=v.Real(),
    z_root=v.Real(high=0.0),
    **FLOW,
    cp_fraction=v.Real(low=0.0, high=1.0, low_open=True, high_open=True),
    x_ref=v.Real(),
)
def sail_sway_derivatives(
    chord: float,
    height: float,
    x_sail: float,
    z_root: float,
    U: float,
    rho: float = RHO_SEAWATER,
    cp_fraction: float = 4.0 / (3.0 * math.pi),
    x_ref: float = 0.0,
) -> SailDerivatives:
    """Sway, roll and yaw derivatives with respect to v of a submarine sail.

    The sail is a rectangular lifting surface of chord c and height h standing on the
    hull, which acts as a reflection plane: effective aspect ratio ``2 h / c`` and
    Helmbold's lift slope (:func:`lift_slope_helmbold`). A sway velocity v > 0 (to
    starboard) is an angle of attack v/U and gives the side force
    ``Y = -0.5 rho U^2 (c h) C_L_alpha v/U``, acting at the height
    ``z_cp = z_root - cp_fraction * h`` (z down; the default fraction 4/(3 pi) is the
    centroid of an elliptic spanwise load) and at the station x_sail::

        Y_v = -0.5 rho U c h C_L_alpha,  K_v = -z_cp Y_v,  N_v = (x_sail - x_ref) Y_v

    Parameters
    ----------
    chord, height : float
        Sail chord and height above the hull, m, > 0.
    x_sail : float
        Station of the sail's centre of pressure, m.
    z_root : float
        z of the sail's root (top of the hull), m, <= 0 (z down: above the axis).
    U : float
        Speed, m/s, > 0.
    rho : float
        Density, > 0.
    cp_fraction : float
        Height of the centre of pressure as a fraction of h, in (0, 1).
    x_ref : float
        Reference station for N_v.

    Returns
    -------
    SailDerivatives
        The sail's sway, roll and yaw derivatives.
    """
    c = chord
    h = height
    xs = x_sail - x_ref
    zr = z_root
    f = cp_fraction
    cla = lift_slope_helmbold(2.0 * h / c)
    yv = -0.5 * rho * U * c * h * cla
    zcp = zr - f * h
    return SailDerivatives(cla, yv, -zcp * yv, xs * yv, zcp)


# --------------------------------------------------------------------------- Jorgensen
BODY = dict(
    length=v.Positive(), volume=v.Positive(), base_area=v.NonNegative(), x_moment=v.NonNegative()
)
"""The rules of a body's length, volume, base area and moment centre (aft of the nose)."""
AFT = v.Compare("x_moment", "<=", "length")
"""The moment centre lies on the body."""


@v.checked(
    alpha=v.Array(),
    **BODY,
    planform_area=v.NonNegative(),
    x_planform=v.NonNegative(),
    reference_area=v.Positive(),
    crossflow_drag=v.NonNegative(),
    eta=v.Real(low=0.0, high=1.0),
    relations=[v.Compare("x_planform", "<=", "length"), AFT],
)
def jorgensen_coefficients(
    alpha: float | np.ndarray,
    length: float,
    volume: float,
    base_area: float,
    planform_area: float,
    x_planform: float,
    x_moment: float,
    reference_area: float,
    crossflow_drag: float = 1.2,
    eta: float = 0.65,
) -> tuple[np.ndarray, np.ndarray]:
    """Jorgensen's normal-force and pitch-moment coefficients of a body of revolution.

    (Jorgensen, NASA TR R-474, 1977)::

        C_N = (A_b/A) sin(2a) cos(a/2) + eta C_dn (A_p/A) sin^2 a
        C_m = (V - A_b (L - x_m))/(A L) sin(2a) cos(a/2)
              + eta C_dn (A_p/A) (x_m - x_p)/L sin^2 a

    with stations x_m (moment centre) and x_p (centroid of the planform area) measured
    aft from the nose; N is normal to the axis (upward for a > 0, i.e. Z = -N) and
    C_m > 0 bow-up; N = 0.5 rho U^2 A C_N, M = 0.5 rho U^2 A L C_m. The first terms are
    slender-body (potential) theory, the second the viscous cross-flow.

    Parameters
    ----------
    alpha : float or array
        Angle of attack, rad.
    length : float
        Body length L, m, > 0.
    volume : float
        Body volume V, m^3, > 0.
    base_area : float
        Area of the flat base A_b, m^2, >= 0.
    planform_area : float
        Planform (side-view) area A_p, m^2, >= 0.
    x_planform, x_moment : float
        Centroid of the planform and moment centre, m aft of the nose, in [0, L].
    reference_area : float
        Reference area A, m^2, > 0.
    crossflow_drag : float
        Cross-flow drag coefficient of a circular cylinder C_dn, >= 0.
    eta : float
        Ratio of the drag of a finite to an infinite cylinder, in [0, 1].

    Returns
    -------
    (C_N, C_m) : arrays of the shape of alpha.
    """
    al = np.asarray(alpha)
    L = length
    V = volume
    Ab = base_area
    Ap = planform_area
    xp = x_planform
    xm = x_moment
    A, cdn, et = reference_area, crossflow_drag, eta
    pot = np.sin(2.0 * al) * np.cos(al / 2.0)
    visc = et * cdn * (Ap / A) * np.sin(al) ** 2
    cn = (Ab / A) * pot + visc
    cm = (V - Ab * (L - xm)) / (A * L) * pot + visc * (xm - xp) / L
    return cn, cm


@dataclass(frozen=True)
class HeaveDerivatives:
    """Linear heave force and pitch moment derivatives ``(Z_w, M_w)`` of a body.

    The result of :func:`jorgensen_derivatives` and :func:`hoerner_derivatives`; it
    unpacks and indexes like the tuple ``(Z_w, M_w)``.

    Attributes
    ----------
    Z_w : float
        Heave force per heave speed, kg/s.
    M_w : float
        Pitch moment per heave speed, kg m/s (> 0 destabilising).
    """

    Z_w: float
    M_w: float

    def __iter__(self) -> Iterator[float]:
        return iter(astuple(self))

    def __getitem__(self, index: int) -> float:
        return astuple(self)[index]

    def __len__(self) -> int:
        return 2


@v.checked(**BODY, **FLOW, relations=[AFT])
def jorgensen_derivatives(
    length: float,
    volume: float,
    base_area: float,
    x_moment: float,
    U: float,
    rho: float = RHO_SEAWATER,
) -> HeaveDerivatives:
    """Linearised Jorgensen formulas: (Z_w, M_w) about the station x_m aft of the nose.

    At small a the cross-flow term is of second order and sin(2a) cos(a/2) ~ 2a, a = w/U:
    ``Z_w = -rho U A_b`` and ``M_w = rho U (V - A_b (L - x_m))`` - the same as
    slender-body theory with a flat base (whatever reference area is used).

    Parameters
    ----------
    length, volume : float
        L (m) and V (m^3), > 0.
    base_area : float
        Flat base area A_b, m^2, >= 0.
    x_moment : float
        Moment centre, m aft of the nose, in [0, L].
    U, rho : float
        Speed and density, > 0.

    Returns
    -------
    HeaveDerivatives
        ``(Z_w, M_w)`` linearised at small angle of attack, kg/s and kg m/s.
    """
    L = length
    V = volume
    Ab = base_area
    xm = x_moment
    return HeaveDerivatives(-rho * U * Ab, rho * U * (V - Ab * (L - xm)))


# --------------------------------------------------------------------------- Hoerner
@v.checked(C_z=v.Real(), C_m=v.Real(), length=v.Positive(), diameter=v.Positive(), **FLOW)
def hoerner_derivatives(
    C_z: float, C_m: float, length: float, diameter: float, U: float, rho: float = RHO_SEAWATER
) -> HeaveDerivatives:
    """(Z_w, M_w) from Hoerner's body-of-revolution data (moments about the midpoint).

    Hoerner defines ``Z = -0.5 rho U^2 D^2 C_z tan(w/u)`` and
    ``M = 0.5 rho U^2 D^2 L C_m tan(w/u)`` (C_m > 0 destabilising); linearising
    tan(w/u) ~ w/U gives ``Z_w = -0.5 rho U D^2 C_z``, ``M_w = 0.5 rho U D^2 L C_m``.

    Parameters
    ----------
    C_z, C_m : float
        Hoerner's force and moment coefficients (finite).
    length, diameter : float
        L and D, m, > 0.
    U, rho : float
        Speed and density, > 0.

    Returns
    -------
    HeaveDerivatives
        ``(Z_w, M_w)``: heave force (kg/s) and pitch moment (kg m/s) derivatives.
    """
    cz = C_z
    cm = C_m
    L = length
    D = diameter
    q = 0.5 * rho * U
    return HeaveDerivatives(-q * D * D * cz, q * D * D * L * cm)


@v.checked(
    M_w_target=v.Real(), volume=BODY["volume"], x_tail=v.Real(high=0.0, high_open=True), **FLOW
)
def flat_stern_diameter(
    M_w_target: float, volume: float, x_tail: float, U: float, rho: float = RHO_SEAWATER
) -> float:
    """Diameter of a flat stern that makes slender-body theory give M_w_target.

    Solves ``rho U (V + xi_t pi d^2/4) = M_w_target`` (xi_t < 0 the stern station
    relative to the reference) for d.

    Parameters
    ----------
    M_w_target : float
        Wanted M_w of the body (kg m/s), in (rho U (V + ...), rho U V]: at most the
        pointed-body value rho U V.
    volume : float
        Body volume, m^3, > 0.
    x_tail : float
        Stern station relative to the reference, m, < 0.
    U, rho : float
        Speed and density, > 0.

    Returns
    -------
    float
        Diameter of the flat stern (m) that gives ``M_w_target``.
    """
    area = (M_w_target / (rho * U) - volume) / x_tail
    if area < 0.0:
        raise ValueError(
            f"M_w_target must be <= rho U V = {rho * U * volume:.6g} (no flat stern raises M_w), "
            f"got {M_w_target!r}"
        )
    return math.sqrt(4.0 * area / math.pi)
