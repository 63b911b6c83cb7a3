"""Hydrodynamic coefficients of slender underwater bodies and their lifting surfaces.

Only what numpy, scipy and sympy do not already provide:

* :class:`AxisymmetricProfile` and its constructors :func:`cylinder_profile`,
  :func:`ellipsoid_profile`, :func:`profile_from_callable`, :func:`profile_from_points`
  - a body of revolution described by its radius r(x) and the radius of a flat base;
* :func:`added_mass_per_length`, :func:`slender_body_derivatives` - strip (slender-body)
  theory for the heave/pitch derivatives about any reference point, including the base
  (flat-tail) term; integrals by :func:`scipy.integrate.quad`;
* :func:`spheroid_lamb_coefficients`, :func:`spheroid_added_mass` - the exact
  potential-flow added mass of a prolate spheroid from Lamb's alpha0, beta0;
* :func:`munk_moment`, :func:`munk_moment_derivative` - the destabilising Munk moment;
* :func:`lift_slope_helmbold`, :func:`lift_slope_lifting_line`,
  :func:`lift_slope_slender_wing` - three-dimensional lift slopes of a wing;
* :func:`fin_derivatives`, :func:`neutral_fin_area`, :func:`sail_sway_derivatives` -
  heave/pitch derivatives of fins and the sway/roll/yaw derivatives of a sail;
* :func:`jorgensen_coefficients`, :func:`jorgensen_derivatives` - Jorgensen's
  normal-force and moment formulas for bodies of revolution and their linearisation;
* :func:`hoerner_derivatives`, :func:`aerodynamic_centre`,
  :func:`flat_stern_diameter`.

Conventions (used throughout)
-----------------------------
Body axes: x forward, y to starboard, z down; the origin of x is arbitrary and every
derivative is taken about the reference station ``x_ref``. Heave velocity w > 0 is
downward, pitch rate q > 0 is bow-up, so that the downward velocity of the section at
station x is ``w - (x - x_ref) q``. A pitch moment M > 0 is bow-up. With these signs a
body is statically stable in pitch (with respect to a disturbance in w, i.e. angle of
attack w/U) when ``M_w < 0``; ``M_w > 0`` is destabilising. The aerodynamic centre is
the station ``x_ac = x_ref - M_w / Z_w`` where the lift Z_w w acts.

Examples
--------
>>> body = ellipsoid_profile(10.0, 1.0)          # L = 10 m, D = 1 m
>>> d = slender_body_derivatives(body, U=2.0)    # about the midpoint, sea water
>>> round(d.Z_wdot, 1), round(d.M_w, 1)          # kg, N s/m
(-5366.9, 10733.8)
>>> c = spheroid_lamb_coefficients(10.0, 1.0)    # the exact potential-flow values
>>> round(c.k1, 5), round(c.k2, 5)
(0.02071, 0.96023)
"""

from __future__ import annotations

from . import hydro_lifting, hydro_profiles, hydro_slender, hydro_spheroid
from .hydro_lifting import *  # noqa: F403
from .hydro_profiles import *  # noqa: F403
from .hydro_slender import *  # noqa: F403
from .hydro_spheroid import *  # noqa: F403
from .hydro_spheroid import _lamb_series  # noqa: F401  (the tests reach it here)

__all__: list[str] = []
__all__ += hydro_profiles.__all__
__all__ += hydro_slender.__all__
__all__ += hydro_spheroid.__all__
__all__ += hydro_lifting.__all__
