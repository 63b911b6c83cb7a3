"""Strip (slender-body) theory for the heave/pitch derivatives of a body of revolution
(part of :mod:`course_lib.hydro`, where every name is importable; sign conventions there).

Examples
--------
>>> from course_lib.hydro_profiles import cylinder_profile
>>> d = slender_body_derivatives(cylinder_profile(0.5, 10.0), 1.0, 1000.0)
>>> d.Z_w == 0.0                                   # pointed ends: no lift
True
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import integrate

from . import _validate as v
from .hydro_profiles import FLOW, PROFILE, RHO_SEAWATER, AxisymmetricProfile

__all__ = [
    "added_mass_per_length",
    "SlenderBodyDerivatives",
    "slender_body_derivatives",
    "aerodynamic_centre",
]


_N_SCALE = 65  # stations where the largest radius is sampled for the quadrature's tolerance


# --------------------------------------------------------------------------- slender body
def _on_the_body(profile: AxisymmetricProfile, x: np.ndarray) -> None:
    if np.any(x < profile.x_tail) or np.any(x > profile.x_nose):
        raise ValueError(f"x must be in [x_tail, x_nose] = [{profile.x_tail}, {profile.x_nose}]")


@v.checked(profile=PROFILE, x=v.Array(), rho=FLOW["rho"], relations=[v.Relation(_on_the_body)])
def added_mass_per_length(
    profile: AxisymmetricProfile, x: float | np.ndarray, rho: float = RHO_SEAWATER
) -> np.ndarray:
    """Two-dimensional added mass of the circular section at station x.

    ``m_a(x) = rho pi r(x)^2`` (kg/m): the added mass of a circle of radius r moving
    across its axis.

    Parameters
    ----------
    profile : AxisymmetricProfile
    x : float or array
        Stations in [x_tail, x_nose].
    rho : float
        Fluid density, kg/m^3, > 0.

    Returns
    -------
    ndarray of the shape of x.
    """
    return rho * math.pi * profile.r(x) ** 2


@dataclass(frozen=True)
class SlenderBodyDerivatives:
    """Linear heave/pitch derivatives of a body of revolution (SI units).

    Added-mass terms (kg, kg m, kg m^2) and velocity terms (kg/s, kg m/s, kg m^2/s),
    about ``x_ref``; signs as in the module docstring.
    """

    Z_wdot: float
    Z_qdot: float
    M_wdot: float
    M_qdot: float
    Z_w: float
    Z_q: float
    M_w: float
    M_q: float
    x_ref: float
    U: float
    rho: float

    @property
    def aerodynamic_centre(self) -> float:
        """Station x_ac = x_ref - M_w/Z_w of the lift (inf for a body without lift).

        Unlike :func:`aerodynamic_centre`, which rejects ``Z_w = 0``, the property of a
        computed result reports a pure couple (a body with pointed ends) as ``inf``
        signed like M_w (nan if M_w is 0 too).
        """
        if self.Z_w == 0.0:
            return math.copysign(math.inf, self.M_w) if self.M_w != 0.0 else math.nan
        return aerodynamic_centre(self.Z_w, self.M_w, self.x_ref)


def _quad(fn: Callable[[float], float], p: AxisymmetricProfile, scale: float) -> float:
    """quad over the body; ``scale`` sets the absolute tolerance (moments may vanish)."""
    val, _err = integrate.quad(
        fn,
        p.x_tail,
        p.x_nose,
        points=p.breakpoints or None,
        limit=200,
        epsabs=1e-12 * scale,
        epsrel=1e-10,
    )
    return float(val)


@v.checked(profile=PROFILE, **FLOW, x_ref=v.Real())
def slender_body_derivatives(
    profile: AxisymmetricProfile, U: float, rho: float = RHO_SEAWATER, x_ref: float = 0.0
) -> SlenderBodyDerivatives:
    """Heave and pitch derivatives of a body of revolution by slender-body theory.

    Each section carries the added mass ``m_a(x) = rho pi r^2`` and feels the force
    ``dZ/dx = -(d/dt - U d/dx)[m_a (w - xi q)]``, xi = x - x_ref, as the fluid slices
    pass from bow to stern. Integrating over the length, with a pointed bow and a flat
    base of radius r_b at the tail (``m_b = rho pi r_b^2``, station xi_t):

    ====================================  ==========================================
    ``Z_wdot = -int m_a``                 ``Z_w = -U m_b``
    ``Z_qdot = M_wdot = int xi m_a``      ``Z_q = U xi_t m_b``
    ``M_qdot = -int xi^2 m_a``            ``M_w = U int m_a + U xi_t m_b``
    \\                                     ``M_q = -U int xi m_a - U xi_t^2 m_b``
    ====================================  ==========================================

    For pointed ends (m_b = 0) the lift vanishes and M_w = U int m_a is the linearised
    Munk moment with m22 = int m_a and m11 neglected. Integrals by scipy's quad.

    Parameters
    ----------
    profile : AxisymmetricProfile
    U : float
        Forward speed, m/s, > 0.
    rho : float
        Density, kg/m^3, > 0.
    x_ref : float
        Reference station (body origin) for the moments, m.

    Returns
    -------
    SlenderBodyDerivatives
    """
    p = profile
    xr = x_ref
    k = rho * math.pi

    def r2(x: float) -> float:
        return p.radius_at(x) ** 2

    r2max = max(float(v) for v in p.r(np.linspace(p.x_tail, p.x_nose, _N_SCALE)) ** 2)
    lx = max(abs(p.x_tail - xr), abs(p.x_nose - xr), p.length)
    scale = max(r2max, p.base_radius**2, 1e-300) * p.length
    m0 = k * _quad(r2, p, scale)
    m1 = k * _quad(lambda x: (x - xr) * r2(x), p, scale * lx)
    m2 = k * _quad(lambda x: (x - xr) ** 2 * r2(x), p, scale * lx * lx)
    mb = k * p.base_radius**2
    xt = p.x_tail - xr
    # "+ 0.0" turns a negative zero (pointed tail) into 0.0 for clean printing
    return SlenderBodyDerivatives(
        Z_wdot=-m0 + 0.0,
        Z_qdot=m1 + 0.0,
        M_wdot=m1 + 0.0,
        M_qdot=-m2 + 0.0,
        Z_w=-U * mb + 0.0,
        Z_q=U * xt * mb + 0.0,
        M_w=U * m0 + U * xt * mb + 0.0,
        M_q=-U * m1 - U * xt**2 * mb + 0.0,
        x_ref=xr,
        U=U,
        rho=rho,
    )


@v.checked(Z_w=v.Real(), M_w=v.Real(), x_ref=v.Real(), relations=[v.Compare("Z_w", "!=", 0.0)])
def aerodynamic_centre(Z_w: float, M_w: float, x_ref: float = 0.0) -> float:
    """Station where the lift ``Z_w w`` acts to give the moment ``M_w w``.

    From ``M = -(x_ac - x_ref) Z``: ``x_ac = x_ref - M_w / Z_w``. Forward of the centre
    of gravity (taken as x_ref) means unstable in pitch.

    Parameters
    ----------
    Z_w : float
        Heave force derivative with respect to w, finite and nonzero: with Z_w = 0 there
        is no lift and so no aerodynamic centre (the moment is a pure couple, as for a
        body with pointed ends; :attr:`SlenderBodyDerivatives.aerodynamic_centre`
        reports that case as ``inf``).
    M_w : float
        Pitch moment derivative with respect to w (same reference), finite.
    x_ref : float
        Station about which M_w is taken, finite.

    Returns
    -------
    float
        x_ac, in the units of x_ref.
    """
    return x_ref - M_w / Z_w
