"""Dynamics fundamentals: rigid-body imbalance, dead reckoning, the weather vane and
the second-order system ``A x'' + B x' + C x = u``.

Only what numpy, scipy, sympy and python-control do not already provide:

* :func:`imbalance_force` - the bearing force of a rotor whose centre of mass is off
  its spin axis (the body-frame centripetal term of the rigid-body equations);
* :func:`heading_profile`, :func:`dead_reckoning_track` - a trapezoidal heading
  profile and the track it gives at constant speed without sideslip, in closed form;
* :func:`vane_derivatives`, :func:`weather_vane_coefficients` - the linear yaw model
  of a weather vane about its fixed pivot;
* :func:`second_order_roots`, :func:`second_order_parameters`,
  :func:`classify_second_order`, :func:`second_order_free`,
  :func:`second_order_impulse`, :func:`second_order_step` - roots, regimes and
  closed-form responses of ``A x'' + B x' + C x = u`` for any signs of the
  coefficients (``A != 0``).

Examples
--------
>>> second_order_roots(1.0, 0.4, 4.0)              # x'' + 0.4 x' + 4 x = 0
array([-0.2+1.98997487j, -0.2-1.98997487j])
>>> classify_second_order(1.0, 0.4, 4.0).regime
'stable oscillatory'
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import (
    Array,
    Compare,
    NonNegative,
    Positive,
    Real,
    Rule,
    checked,
)

__all__ = [
    "imbalance_force",
    "heading_profile",
    "dead_reckoning_track",
    "vane_derivatives",
    "weather_vane_coefficients",
    "state_matrix",
    "second_order_roots",
    "second_order_parameters",
    "SecondOrderClass",
    "classify_second_order",
    "second_order_free",
    "second_order_impulse",
    "second_order_step",
]


# --------------------------------------------------------------------------- P1
@checked(mass=Positive(), offset=NonNegative(), rpm=NonNegative())
def imbalance_force(mass: float, offset: float, rpm: float) -> float:
    """Radial bearing force of a rotor spinning with its centre of mass off the axis.

    With the body origin on the spin axis, a constant spin rate ``p`` about ``x``,
    no translation and the centre of mass at ``(0, y_G, 0)``, the rigid-body sway
    equation reduces to ``Y = -m y_G p**2``: the bearings must supply the centripetal
    force ``m y_G p**2``, which turns with the rotor.

    Parameters
    ----------
    mass : float
        Rotor mass m in kg, > 0.
    offset : float
        Distance y_G of the centre of mass from the spin axis in m, >= 0.
    rpm : float
        Spin rate in revolutions per minute, >= 0.

    Returns
    -------
    float
        Magnitude of the net radial bearing force, N.

    Examples
    --------
    >>> round(imbalance_force(200.0, 1e-3, 10_000.0))
    219325
    """
    m = mass
    y_g = offset
    n = rpm
    p = n * 2.0 * np.pi / 60.0
    return float(m * y_g * p**2)


# --------------------------------------------------------------------------- P2
# The trapezoid's corners, in order: 0 < t_up <= t_hold_end < t_end.
_PROFILE = dict(
    psi_max=Real(),
    t_up=Positive(),
    t_hold_end=Real(),
    t_end=Real(),
)
_PROFILE_ORDER = [Compare("t_hold_end", ">=", "t_up"), Compare("t_end", ">", "t_hold_end")]


@checked(t=Array(), **_PROFILE, relations=_PROFILE_ORDER)
def heading_profile(
    t: ArrayLike,
    psi_max: float = np.pi / 4,
    t_up: float = 60.0,
    t_hold_end: float = 240.0,
    t_end: float = 300.0,
) -> np.ndarray:
    """Trapezoidal heading profile psi(t).

    Zero at t = 0, a linear ramp to ``psi_max`` at ``t_up``, held until
    ``t_hold_end``, a linear ramp back to zero at ``t_end``, zero afterwards (and
    before 0).

    Parameters
    ----------
    t : array_like
        Times in s (finite).
    psi_max : float
        Heading held on the middle segment, rad.
    t_up : float
        End of the first ramp, s, > 0.
    t_hold_end : float
        End of the hold, s, >= t_up.
    t_end : float
        End of the second ramp, s, > t_hold_end.

    Returns
    -------
    ndarray
        Heading in rad, same shape as ``t``.
    """
    psi, t1, t2, t3 = psi_max, t_up, t_hold_end, t_end
    tt = np.asarray(t)
    # fraction of psi_max: the smallest of the rising ramp, 1 and the falling ramp
    frac = np.minimum(np.minimum(tt / t1, 1.0), (t3 - tt) / (t3 - t2))
    return psi * np.clip(frac, 0.0, None)


def _ramp_integrals(rate: float, t_a: ArrayLike, psi0: float) -> tuple[np.ndarray, np.ndarray]:
    """Integrals over [0, tau] of cos and sin of psi0 + rate*s (closed form)."""
    tau = np.asarray(t_a, dtype=float)
    if rate == 0.0:
        return tau * np.cos(psi0), tau * np.sin(psi0)
    psi = psi0 + rate * tau
    return (np.sin(psi) - np.sin(psi0)) / rate, (np.cos(psi0) - np.cos(psi)) / rate


@checked(t=Array(), speed=NonNegative(), **_PROFILE, relations=_PROFILE_ORDER)
def dead_reckoning_track(
    t: ArrayLike,
    speed: float = 1.0,
    psi_max: float = np.pi / 4,
    t_up: float = 60.0,
    t_hold_end: float = 240.0,
    t_end: float = 300.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Dead-reckoned position for :func:`heading_profile` at constant speed.

    With no sideslip, ``X' = U cos(psi)``, ``Y' = U sin(psi)``. On a ramp
    ``psi = psi0 + c s``, so ``X = U (sin(psi) - sin(psi0)) / c`` and
    ``Y = U (cos(psi0) - cos(psi)) / c``; on the hold the heading is constant. The
    three segments are added, each evaluated at the part of ``[0, t]`` it covers.
    Before 0 the position is the origin; after ``t_end`` the vessel runs straight
    on at heading zero.

    Parameters
    ----------
    t : array_like
        Times in s (finite).
    speed : float
        Forward speed U in m/s, >= 0.
    psi_max, t_up, t_hold_end, t_end : float
        The heading profile, as in :func:`heading_profile`.

    Returns
    -------
    X, Y : ndarray
        North (X) and east (Y) position in m, same shape as ``t``.
    """
    u = speed
    psi, t1, t2, t3 = psi_max, t_up, t_hold_end, t_end
    tt = np.clip(np.asarray(t), 0.0, None)
    x1, y1 = _ramp_integrals(psi / t1, np.minimum(tt, t1), 0.0)
    hold = np.clip(tt, t1, t2) - t1
    x2, y2 = hold * np.cos(psi), hold * np.sin(psi)
    x3, y3 = _ramp_integrals(-psi / (t3 - t2), np.clip(tt, t2, t3) - t2, psi)
    x4 = np.clip(tt, t3, None) - t3  # straight on at heading zero
    return u * (x1 + x2 + x3 + x4), u * (y1 + y2 + y3)


# --------------------------------------------------------------------------- P6
@checked(rho=Positive(), speed=Positive(), area=Positive(), lift_slope=Positive(), arm=Real())
def vane_derivatives(
    rho: float, speed: float, area: float, lift_slope: float, arm: float
) -> tuple[float, float]:
    """Yaw stiffness and damping derivatives of a weather vane's tail surface.

    A thin tail of area S whose centre of pressure sits a distance ``arm`` aft of
    the pivot (``arm < 0``: ahead of it) sees the angle of attack
    ``theta + arm * theta' / U``; its lift ``0.5 rho U^2 S a alpha`` acts with the
    lever ``arm``, so

    ``N_theta = -0.5 rho U^2 S a arm``,  ``N_thetadot = -0.5 rho U S a arm**2``.

    Parameters
    ----------
    rho : float
        Fluid density, kg/m^3, > 0.
    speed : float
        Wind speed U_a, m/s, > 0.
    area : float
        Tail area S, m^2, > 0.
    lift_slope : float
        Lift-curve slope a = dC_L/dalpha, 1/rad, > 0.
    arm : float
        Distance of the tail's centre of pressure aft of the pivot, m (any sign).

    Returns
    -------
    N_theta, N_thetadot : float
        N m/rad and N m s/rad.
    """
    n_theta = -0.5 * rho * speed**2 * area * lift_slope * arm
    n_thetadot = -0.5 * rho * speed * area * lift_slope * arm**2
    return float(n_theta), float(n_thetadot)


@checked(inertia=Positive(), n_theta=Real(), n_thetadot=Real(), n_thetaddot=Real())
def weather_vane_coefficients(
    inertia: float, n_theta: float, n_thetadot: float, n_thetaddot: float = 0.0
) -> tuple[float, float, float]:
    """Coefficients A, B, C of the vane's linear yaw equation ``A th'' + B th' + C th = 0``.

    The yaw moment about the pivot, linearised in theta and its derivatives, is
    ``N = N_theta th + N_thetadot th' + N_thetaddot th''``; with ``I th'' = N``:
    ``A = I - N_thetaddot``, ``B = -N_thetadot``, ``C = -N_theta``.

    Parameters
    ----------
    inertia : float
        Rotational inertia I about the pivot, kg m^2, > 0.
    n_theta, n_thetadot, n_thetaddot : float
        Stiffness, damping and (added-)inertia derivatives of the moment.

    Returns
    -------
    A, B, C : float
    """
    big_a = inertia - n_thetaddot
    if big_a == 0.0:
        raise ValueError("inertia - n_thetaddot must be nonzero (A = 0 is not second order)")
    return float(big_a), float(-n_thetadot), float(-n_theta)


# The coefficients of ``A y'' + B y' + C y``: finite, A nonzero (second order).
_ABC: dict[str, Rule | list[Compare]] = dict(
    A=Real(), B=Real(), C=Real(), relations=[Compare("A", "!=", 0.0)]
)


@checked(**_ABC)
def state_matrix(A: float, B: float, C: float) -> np.ndarray:
    """State matrix of ``A y'' + B y' + C y = 0`` for the state ``[y', y]``.

    ``[[-B/A, -C/A], [1, 0]]``, the first-order form in the problem statement.

    Parameters
    ----------
    A, B, C : float
        The coefficients of ``A y'' + B y' + C y``: finite, ``A`` nonzero (the equation
        is of second order). The other functions of this section take them alike.

    Returns
    -------
    (2, 2) ndarray
    """
    return np.array([[-B / A, -C / A], [1.0, 0.0]])


# --------------------------------------------------------------------------- P10
@checked(**_ABC)
def second_order_roots(A: float, B: float, C: float) -> np.ndarray:
    """Roots of ``A s^2 + B s + C = 0`` by the quadratic formula.

    ``s = (-B +- sqrt(B^2 - 4 A C)) / (2 A)``; complex array, the root with the larger
    real part (then the larger imaginary part) first. Real roots are taken as
    ``q / A`` and ``C / q`` with ``q = -(B + sign(B) sqrt(B^2 - 4 A C)) / 2``, the same
    roots without the cancellation that loses the small one when ``B^2 >> 4 A C``
    (``A = 1, B = 1e8, C = 1``: -1e-8, not -7.45e-9).

    Examples
    --------
    >>> [complex(r) for r in second_order_roots(1.0, 1e8, 1.0)]
    [(-1e-08+0j), (-100000000+0j)]

    Parameters
    ----------
    A, B, C : float
        The coefficients, as in :func:`state_matrix`.

    Returns
    -------
    (2,) ndarray of complex
    """
    a, b, c = A, B, C
    disc = b * b - 4.0 * a * c
    if disc > 0:  # real roots: the one of larger magnitude, then the other from r1 r2 = C/A
        q = -0.5 * (b + np.copysign(np.sqrt(disc), b))  # (-B -+ sqrt) without cancellation
        r = np.array([q / a, c / q], dtype=complex)
    else:
        sq = np.sqrt(complex(disc))
        r = np.array([(-b + sq) / (2 * a), (-b - sq) / (2 * a)], dtype=complex)
    order = np.lexsort((-r.imag, -r.real))
    return r[order]


@checked(m=Positive(), b=NonNegative(), k=Positive())
def second_order_parameters(m: float, b: float, k: float) -> tuple[float, float, float]:
    """Natural frequency, damping ratio and damped frequency of ``m x'' + b x' + k x``.

    ``omega_n = sqrt(k/m)``, ``zeta = b / (2 sqrt(k m))``,
    ``omega_d = omega_n sqrt(1 - zeta^2)`` (zero when ``zeta >= 1``).

    Parameters
    ----------
    m, k : float
        Mass and stiffness, > 0.
    b : float
        Damping, >= 0.

    Returns
    -------
    omega_n, zeta, omega_d : float
    """
    wn = np.sqrt(k / m)
    zeta = b / (2.0 * np.sqrt(k * m))
    wd = wn * np.sqrt(1.0 - zeta**2) if zeta < 1.0 else 0.0
    return float(wn), float(zeta), float(wd)


@dataclass(frozen=True)
class SecondOrderClass:
    """Verdict on ``A y'' + B y' + C y = 0``.

    Attributes
    ----------
    stable : bool
        Asymptotically stable (every solution decays to zero).
    regime : str
        ``"stable oscillatory"``, ``"stable non-oscillatory"``, ``"undamped"``,
        ``"oscillatory growth"``, ``"divergent"`` or ``"neutral"``.
    same_sign : bool
        A, B and C are all nonzero with one sign (the textbook condition).
    """

    stable: bool
    regime: str
    same_sign: bool


@checked(**_ABC)
def classify_second_order(A: float, B: float, C: float) -> SecondOrderClass:
    """Classify ``A y'' + B y' + C y = 0`` by the signs of its coefficients.

    Divide by A: ``y'' + b y' + c y = 0`` with ``b = B/A``, ``c = C/A``. It is
    asymptotically stable if and only if ``b > 0`` and ``c > 0`` (A, B, C of one
    sign). Then ``c < 0`` gives a real root of each sign (divergence, a saddle);
    ``c > 0, b < 0`` gives growth, oscillatory when ``b^2 < 4c``; ``c > 0, b = 0``
    is undamped; ``c = 0`` leaves a zero root (neutral, or divergent if ``b < 0``).

    Parameters
    ----------
    A, B, C : float
        The coefficients of the equation (see :func:`state_matrix`).

    Returns
    -------
    SecondOrderClass
    """
    a, b0, c0 = A, B, C
    b, c = b0 / a, c0 / a
    same = b > 0 and c > 0
    if same:
        regime = "stable oscillatory" if b * b < 4 * c else "stable non-oscillatory"
    elif c < 0:
        regime = "divergent"
    elif c == 0:
        regime = "divergent" if b < 0 else "neutral"
    elif b == 0:
        regime = "undamped"
    else:  # c > 0, b < 0
        regime = "oscillatory growth" if b * b < 4 * c else "divergent"
    return SecondOrderClass(stable=same, regime=regime, same_sign=same)


def _free(alpha: float, beta2: float, c_a: float, t: np.ndarray, x0: float,
          v0: float) -> np.ndarray:  # fmt: skip
    """x(t) = exp(alpha t) [x0 cosh(beta t) + (v0 - alpha x0) sinh(beta t)/beta],
    beta = sqrt(beta2) of any sign (``c_a = C/A = alpha^2 - beta2``).

    Real roots ``hi > lo`` (``hi - lo = 2 beta``) are taken as in
    :func:`second_order_roots` (the one of larger magnitude, the other from their product
    ``C/A``), and x in the modal form around the root ``dom`` that dominates at t:
    ``exp(dom t) [(v0 - other x0) sign(t) (1 - exp(-u)) / (2 beta) + x0 exp(-u)]``,
    ``u = 2 beta |t|``, with ``1 - exp(-u)`` from ``expm1``. So no 0 x inf = nan where
    the response is finite, no cancellation as beta -> 0, and none in
    ``v0 - alpha x0 + beta x0`` when the small root is much smaller than the large one.
    """
    if beta2 > 0:
        be = np.sqrt(beta2)
        if alpha < 0:  # roots alpha -+ be: the one of larger magnitude, then by Vieta
            lo = alpha - be
            hi = c_a / lo
        elif alpha > 0:
            hi = alpha + be
            lo = c_a / hi
        else:
            hi, lo = be, -be
        dom, other = np.where(t >= 0, hi, lo), np.where(t >= 0, lo, hi)
        u = 2.0 * be * np.abs(t)
        slow = (v0 - other * x0) * np.sign(t) * (-np.expm1(-u)) / (2.0 * be)
        return np.exp(dom * t) * (slow + x0 * np.exp(-u))
    ea = np.exp(alpha * t)
    if beta2 < 0:
        w = np.sqrt(-beta2)
        return ea * (x0 * np.cos(w * t) + (v0 - alpha * x0) * np.sin(w * t) / w)
    return ea * (x0 + (v0 - alpha * x0) * t)


@checked(**_ABC, t=Array(), x0=Real(), v0=Real())
def second_order_free(
    t: ArrayLike, A: float, B: float, C: float, x0: float = 1.0, v0: float = 0.0
) -> np.ndarray:
    """Free response of ``A x'' + B x' + C x = 0`` from ``x(0) = x0, x'(0) = v0``.

    With ``alpha = -B/(2A)`` and ``beta^2 = alpha^2 - C/A`` (the roots are
    ``alpha +- beta``),

    ``x(t) = exp(alpha t) [x0 cosh(beta t) + (v0 - alpha x0) sinh(beta t)/beta]``,

    which covers distinct real roots, complex roots (cosh -> cos, sinh/beta ->
    sin(w t)/w) and the repeated root (sinh(beta t)/beta -> t) without the
    cancellation of ``c1 e^{a1 t} + c2 e^{a2 t}`` when the roots nearly coincide.

    Parameters
    ----------
    t : array_like
        Times (finite).
    A, B, C : float
        The coefficients (see :func:`state_matrix`).
    x0, v0 : float
        Initial position and velocity, finite.

    Returns
    -------
    ndarray
        x(t), same shape as ``t``.
    """
    a, b, c = A, B, C
    x0_, v0_ = x0, v0
    tt = np.asarray(t)
    alpha = -b / (2 * a)
    beta2 = alpha * alpha - c / a
    return _free(alpha, beta2, c / a, tt, x0_, v0_)


@checked(**_ABC, t=Array())
def second_order_impulse(t: ArrayLike, A: float, B: float, C: float) -> np.ndarray:
    """Impulse response of ``1 / (A s^2 + B s + C)`` for t >= 0 (zero before).

    The unit impulse leaves ``x(0+) = 0, x'(0+) = 1/A``, so
    ``g(t) = exp(alpha t) sinh(beta t) / (A beta)``; for ``m, b, k`` underdamped this
    is ``exp(-zeta omega_n t) sin(omega_d t) / (m omega_d)``.

    Parameters
    ----------
    t, A, B, C
        Times and coefficients, as in :func:`second_order_free`.

    Returns
    -------
    ndarray
        The impulse response at ``t``.
    """
    a, b, c = A, B, C
    tt = np.asarray(t)
    g = second_order_free(np.clip(tt, 0.0, None), a, b, c, 0.0, 1.0 / a)
    return np.where(tt < 0, 0.0, g)


@checked(
    t=Array(),
    A=Real(),
    B=Real(),
    C=Real(),
    relations=[Compare("A", "!=", 0.0), Compare("C", "!=", 0.0)],
)
def second_order_step(t: ArrayLike, A: float, B: float, C: float) -> np.ndarray:
    """Unit-step response of ``1 / (A s^2 + B s + C)`` from rest (``C != 0``).

    ``x(t) = (1 - h(t)) / C`` with h the free response from ``h(0) = 1, h'(0) = 0``;
    for ``m, b, k`` underdamped,
    ``x = [1 - exp(-zeta w_n t)(cos w_d t + zeta/sqrt(1-zeta^2) sin w_d t)] / k``.

    Parameters
    ----------
    t, A, B, C
        As in :func:`second_order_free`, and ``C`` nonzero (a static gain ``1/C``).

    Returns
    -------
    ndarray
        The step response, the shape of ``t``.
    """
    a, b, c = A, B, C
    tt = np.asarray(t)
    h = second_order_free(np.clip(tt, 0.0, None), a, b, c, 1.0, 0.0)
    return np.where(tt < 0, 0.0, (1.0 - h) / c)
