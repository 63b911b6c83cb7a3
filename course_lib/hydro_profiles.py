"""Bodies of revolution for slender-body theory: :class:`AxisymmetricProfile` and its
constructors (part of :mod:`course_lib.hydro`, where every name is importable).

Examples
--------
>>> body = ellipsoid_profile(10.0, 2.0)            # L = 10 m, D = 2 m
>>> body.length, round(float(body.r(0.0)), 6)
(10.0, 1.0)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from scipy import optimize

from . import _validate as v
from ._validate import finite_scalar
from .constants import SEAWATER_DENSITY

__all__ = [
    "AxisymmetricProfile",
    "profile_from_callable",
    "profile_from_points",
    "cylinder_profile",
    "ellipsoid_profile",
    "RHO_SEAWATER",
]

RHO_SEAWATER = SEAWATER_DENSITY
"""Density of sea water in kg/m^3 (the default wherever the problems do not state it)."""

_N_SCAN = 2049  # stations of the scan of a user-supplied radius function

FLOW = dict(U=v.Positive(), rho=v.Positive())
"""The rules of the speed ``U`` (m/s) and the density ``rho`` (kg/m^3) of every formula of
:mod:`course_lib.hydro`."""


# --------------------------------------------------------------------------- relations
def _positive_length(x_tail: float, x_nose: float) -> None:
    if not x_nose > x_tail:
        raise ValueError(f"length = x_nose - x_tail must be > 0, got {x_nose - x_tail!r}")


def _inside(breakpoints: Any, x_tail: float, x_nose: float) -> None:
    bps = np.asarray(breakpoints, dtype=float)
    if np.any(bps <= x_tail) or np.any(bps >= x_nose):
        raise ValueError(f"breakpoints must lie strictly inside ({x_tail}, {x_nose}), got {bps}")


def _radius(fn: Callable[[float], float], x: float) -> float:
    """r(x) at one station: a finite real number >= 0, else ValueError naming radius."""
    try:
        val = fn(x)
    except Exception as exc:
        raise ValueError(f"radius(x) failed at x = {x:.4g}: {exc}") from exc
    if type(val) is float and 0.0 <= val < math.inf:  # the common case, in one comparison
        return val
    r = finite_scalar("radius", val)
    if r < 0.0:
        raise ValueError(f"radius must be >= 0 on [x_tail, x_nose], got {r!r} at x = {x:.6g}")
    return r


def _nonnegative_radius(radius: Callable[[float], float], x_tail: float, x_nose: float) -> None:
    """r(x) >= 0 between the stations of a dense scan too: the lowest local minima of the
    scan are refined by bounded minimisation (a dip narrower than the spacing can escape)."""
    xs = np.linspace(x_tail, x_nose, _N_SCAN)
    rs = np.array([_radius(radius, float(x)) for x in xs])
    inner = np.flatnonzero((rs[1:-1] <= rs[:-2]) & (rs[1:-1] <= rs[2:])) + 1
    for i in inner[np.argsort(rs[inner])][:5]:
        res = optimize.minimize_scalar(
            lambda x: float(radius(float(x))), bounds=(xs[i - 1], xs[i + 1]), method="bounded",
            options={"xatol": 1e-12 * (x_nose - x_tail)},
        )  # fmt: skip
        _radius(radius, float(res.x))


_RADIUS = v.Instance(
    types=(cast(type, Callable),), hint="a function r(x) giving one radius per station"
)
# a smooth body has no breakpoints: an empty array is valid here (min_size=0)
_PROFILE = dict(radius=_RADIUS, x_tail=v.Real(), x_nose=v.Real(), name=v.Instance(types=(str,)),
                breakpoints=v.Array(ndim=1, min_size=0))  # fmt: skip
"""The rules of the fields of a profile (base_radius apart: optional in a constructor)."""
_ON_PROFILE = [v.Relation(_positive_length, ("x_nose", -1e300)),
               v.Relation(_inside, ("breakpoints", [1e300])),
               v.Relation(_nonnegative_radius, ("radius", lambda x: -1.0))]  # fmt: skip
"""x_nose > x_tail, the breakpoints inside and r(x) >= 0 on the body."""


# --------------------------------------------------------------------------- profiles
@v.checked(**_PROFILE, base_radius=v.NonNegative(), relations=_ON_PROFILE)
@dataclass(frozen=True)
class AxisymmetricProfile:
    """A body of revolution: radius r(x) on [x_tail, x_nose] and a flat base radius.

    Build one with :func:`cylinder_profile`, :func:`ellipsoid_profile`,
    :func:`profile_from_callable` or :func:`profile_from_points`; a directly built
    profile is checked like theirs (the radius function scanned as by
    :func:`profile_from_callable`). The fields are:

    Attributes
    ----------
    radius : callable
        r(x) in m for x_tail <= x <= x_nose, finite and >= 0.
    x_tail, x_nose : float
        Stations of the stern and the bow in m (x forward), x_nose > x_tail.
    base_radius : float
        Radius of the flat base at the tail, m (0 for a pointed tail). Slender-body
        theory sheds the cross-flow momentum of this section into the wake; the hull's
        volume is that of r(x), whatever the base radius (the lecture's flat-tail
        correction).
    breakpoints : tuple of float
        Interior stations where r(x) has a kink or a jump (help for the quadrature),
        strictly inside (x_tail, x_nose); stored sorted.
    name : str
        A label for printing.
    """

    radius: Callable[[float], float]
    x_tail: float
    x_nose: float
    base_radius: float = 0.0
    breakpoints: tuple[float, ...] = ()
    name: str = "profile"

    @property
    def length(self) -> float:
        """Overall length x_nose - x_tail in m."""
        return self.x_nose - self.x_tail

    def __post_init__(self) -> None:
        """The breakpoints as a sorted tuple of floats (the checks give an array)."""
        object.__setattr__(self, "breakpoints", tuple(float(b) for b in np.sort(self.breakpoints)))

    def radius_at(self, x: float) -> float:
        """r(x) at one station, checked: a negative or non-finite radius anywhere the
        library evaluates the profile (between the stations of the scan too) raises
        ValueError."""
        return _radius(self.radius, x)

    def r(self, x: float | np.ndarray) -> np.ndarray:
        """Radius at the station(s) x (vectorised by a loop for generality)."""
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        return np.array([self.radius_at(float(xi)) for xi in xs]).reshape(np.shape(x))

    def shifted(self, dx: float) -> AxisymmetricProfile:
        """The same body moved ``dx`` metres along x (e.g. to put its midpoint at a
        reference station): ``r'(x) = r(x - dx)``.

        Parameters
        ----------
        dx : float
            Shift, m (finite).

        Returns
        -------
        AxisymmetricProfile
        """
        shift = finite_scalar("dx", dx)
        fn = self.radius
        return AxisymmetricProfile(
            lambda x: fn(x - shift), self.x_tail + shift, self.x_nose + shift,
            self.base_radius, tuple(b + shift for b in self.breakpoints), self.name,
        )  # fmt: skip


PROFILE = v.Instance(
    types=(AxisymmetricProfile,),
    hint="see cylinder_profile, ellipsoid_profile, profile_from_callable",
)
"""The rule of every ``profile`` parameter."""


@v.checked(**_PROFILE, base_radius=v.NonNegative(optional=True), relations=_ON_PROFILE)
def profile_from_callable(
    radius: Callable[[float], float],
    x_tail: float,
    x_nose: float,
    base_radius: float | None = None,
    breakpoints: Sequence[float] = (),
    name: str = "user profile",
) -> AxisymmetricProfile:
    """A body of revolution from any radius function r(x).

    Parameters
    ----------
    radius : callable
        ``radius(x) -> float``: one finite radius >= 0 (m) per station; checked at 2049
        stations, with the lowest dips between them refined by minimisation (a callable
        returning arrays or several values is not a function of x and raises).
    x_tail, x_nose : float
        Stern and bow stations (m), x_nose > x_tail.
    base_radius : float, optional
        Radius of the flat base at the tail (m, >= 0); default ``radius(x_tail)``.
    breakpoints : sequence of float
        Interior stations with kinks or jumps, each strictly inside (x_tail, x_nose).
    name : str
        Label.

    Returns
    -------
    AxisymmetricProfile

    Raises
    ------
    ValueError
        If radius is not callable or not a real non-negative function of x, the length
        is not positive, the base radius is negative or a breakpoint is outside the body.
    """
    rb = float(radius(x_tail)) if base_radius is None else base_radius
    return AxisymmetricProfile(radius, x_tail, x_nose, rb, tuple(breakpoints), name)


@v.checked(
    x=v.Array(shape=("n",), min_size=2, increasing=True,
              note=": the radius must be a function of x"),
    r=v.Array(shape=("n",), nonnegative=True),
    base_radius=v.NonNegative(optional=True),
    name=v.Instance(types=(str,)),
)  # fmt: skip
def profile_from_points(
    x: Sequence[float], r: Sequence[float], base_radius: float | None = None, name: str = "table"
) -> AxisymmetricProfile:
    """A body of revolution from tabulated stations, linearly interpolated.

    Parameters
    ----------
    x : sequence of float
        Stations (m), strictly increasing (a table whose x doubles back is not a
        function of x), at least two.
    r : sequence of float
        Radii (m) at those stations, each >= 0.
    base_radius : float, optional
        Flat-base radius at the tail; default ``r[0]``.
    name : str
        Label.

    Returns
    -------
    AxisymmetricProfile
    """
    xs = np.asarray(x)
    rs = np.asarray(r)
    rb = float(rs[0]) if base_radius is None else base_radius

    def fn(xx: float) -> float:
        return float(np.interp(xx, xs, rs))

    return AxisymmetricProfile(fn, float(xs[0]), float(xs[-1]), rb, tuple(xs[1:-1]), name)


@v.checked(
    radius=v.Positive(),
    tail_radius=v.NonNegative(),
    taper=v.NonNegative(),
    length=v.Positive(),
    relations=[v.Compare("tail_radius", "<=", "radius"), v.Compare("taper", "<", "length", 0.5)],
)
def cylinder_profile(
    radius: float,
    length: float,
    tail_radius: float = 0.0,
    taper: float = 0.0,
) -> AxisymmetricProfile:
    """A circular cylinder that tapers (linearly, over ``taper``) to its end radii.

    The bow always tapers to a point; the stern tapers to ``tail_radius`` and ends in
    a flat base of that radius (0: a point). ``taper = 0`` is the ideal limit of
    "rapidly tapering" ends: r = radius over the whole length, base radius
    ``tail_radius``.

    Parameters
    ----------
    radius : float
        Radius of the parallel middle body, m, > 0.
    length : float
        Overall length, m, > 0.
    tail_radius : float
        Radius of the flat tail, m, in [0, radius].
    taper : float
        Length of each tapered end, m, in [0, length/2).

    Returns
    -------
    AxisymmetricProfile
    """
    a = radius
    L = length
    rt = tail_radius
    ell = taper
    xt, xn = -L / 2, L / 2  # the midpoint at x = 0 (AxisymmetricProfile.shifted moves it)

    def fn(x: float) -> float:
        if ell > 0.0:
            if x > xn - ell:
                return a * max(xn - x, 0.0) / ell
            if x < xt + ell:
                return rt + (a - rt) * max(x - xt, 0.0) / ell
        return a

    bps = (xt + ell, xn - ell) if ell > 0 else ()
    kind = "flat tail" if rt > 0 else "pointed ends"
    return AxisymmetricProfile(fn, xt, xn, rt, bps, f"cylinder ({kind})")


@v.checked(
    diameter=v.Positive(),
    base_radius=v.NonNegative(),
    length=v.Positive(),
    relations=[v.Compare("base_radius", "<=", "diameter", 0.5)],
)
def ellipsoid_profile(
    length: float, diameter: float, base_radius: float = 0.0
) -> AxisymmetricProfile:
    """A prolate ellipsoid of revolution r(x) = (D/2) sqrt(1 - (2 x / L)^2), its midpoint at
    x = 0 (:meth:`AxisymmetricProfile.shifted` moves it).

    Parameters
    ----------
    length, diameter : float
        Length L and maximum diameter D, m, > 0.
    base_radius : float
        Radius of a flat base added at the stern (m, in [0, D/2]); the volume stays the
        ellipsoid's (the flat-tail correction of slender-body theory).

    Returns
    -------
    AxisymmetricProfile
    """
    L = length
    D = diameter
    rb = base_radius
    a, b = L / 2, D / 2

    def fn(x: float) -> float:
        s = x / a
        return b * math.sqrt(max(1.0 - s * s, 0.0))

    return AxisymmetricProfile(fn, -a, a, rb, (), f"ellipsoid L/D = {L / D:.4g}")
