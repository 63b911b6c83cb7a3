"""Submarine models: linear pitch/heave from nondimensional coefficients, and roll with fins.

Pitch/heave (vertical plane)
----------------------------
Nondimensional quantities carry a prime in the course notes (``m'``, ``Z'_w``); here they
are plain arguments. Forces and moments are scaled with ``rho/2 U^2 L^2`` and
``rho/2 U^2 L^3``, masses with ``rho/2 L^3``, time with ``L/U``. The state is::

    x' = [w', q', theta, z']      w' = w/U, q' = q L/U, z' = z/L

with ``w`` the heave velocity (body z axis, positive *down*), ``q`` the pitch rate (positive
nose up), ``theta`` the pitch angle and ``z`` the *elevation* of the vehicle (positive up),
so that ``dz/dt = U theta - w`` for small angles. The input is the plane angle ``delta``
(rad). Dimensional time is ``t = t' L / U``.

Roll (P11)
----------
A submerged body has no waterplane, so its roll stiffness is ``W * BG`` with ``BG`` the
height of the centre of buoyancy above the centre of gravity; with ``G`` above ``B`` it is
negative (statically unstable). Fins give a moment ``K_delta delta`` whose derivative scales
with ``U**2``; with the law ``delta = k phi`` the closed-loop stiffness is
``W BG - K_delta k``.

Examples
--------
>>> dimensional_time([1.0, 2.0], U=2.0, L=15.0)   # t = t' L / U, s
array([ 7.5, 15. ])
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from ._validate import Array, Coefficients, Compare, NonNegative, Positive, Real, States, checked
from .constants import GRAVITY
from .dynamics import second_order_roots

__all__ = [
    "PITCH_HEAVE_KEYS",
    "STATE_NAMES",
    "pitch_heave_matrices",
    "pitch_heave_from_mapping",
    "vertical_stability_parameter",
    "hydrostatic_BG",
    "state_scale",
    "to_dimensional",
    "to_nondimensional",
    "dimensional_time",
    "nondimensional_time",
    "dimensional_states",
    "nondimensional_states",
    "dimensional_gain",
    "nondimensional_gain",
    "roll_restoring_stiffness",
    "fin_derivative_at_speed",
    "roll_gain_range",
    "roll_closed_loop_poles",
    "settling_time",
]

STATE_NAMES = ("w", "q", "theta", "z")

PITCH_HEAVE_KEYS = (
    "m",
    "I_y",
    "x_G",
    "Z_wdot",
    "Z_qdot",
    "M_wdot",
    "M_qdot",
    "Z_w",
    "Z_q",
    "M_w",
    "M_q",
    "M_theta",
    "Z_delta",
    "M_delta",
)

# the coefficients, by name (a mapping) or one by one; m and I_y are > 0
_COEFFS = Coefficients(keys=PITCH_HEAVE_KEYS, positive=("m", "I_y"))
_EACH = {k: Positive() if k in _COEFFS.positive else Real() for k in PITCH_HEAVE_KEYS}
_SPEED = dict(U=Positive(), L=Positive())  # forward speed (m/s) and length (m)


def _mass_and_force(c: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m, xG = c["m"], c["x_G"]
    mass = np.array(
        [
            [m - c["Z_wdot"], -(m * xG + c["Z_qdot"]), 0.0, 0.0],
            [-(m * xG + c["M_wdot"]), c["I_y"] - c["M_qdot"], 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    force = np.array(
        [
            [c["Z_w"], c["Z_q"] + m, 0.0, 0.0],
            [c["M_w"], c["M_q"] - m * xG, c["M_theta"], 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [-1.0, 0.0, 1.0, 0.0],
        ]
    )
    control = np.array([c["Z_delta"], c["M_delta"], 0.0, 0.0])
    return mass, force, control


@checked(**_EACH)
def pitch_heave_matrices(
    m: float,
    I_y: float,
    x_G: float,
    Z_wdot: float,
    Z_qdot: float,
    M_wdot: float,
    M_qdot: float,
    Z_w: float,
    Z_q: float,
    M_w: float,
    M_q: float,
    M_theta: float,
    Z_delta: float,
    M_delta: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Linear nondimensional pitch/heave model ``dx'/dt' = A x' + B delta``.

    The state is ``x' = [w', q', theta, z']`` (``z'`` the elevation). From the linearised
    equations at nondimensional forward speed 1::

        (m - Z_wdot) w' - (m x_G + Z_qdot) q' = Z_w w + (Z_q + m) q + Z_delta delta
        -(m x_G + M_wdot) w' + (I_y - M_qdot) q' = M_w w + (M_q - m x_G) q
                                                    + M_theta theta + M_delta delta
        theta' = q,      z' = theta - w

    (dots on the left are derivatives with respect to ``t'``).

    Parameters
    ----------
    m, I_y : float
        Nondimensional mass and pitch moment of inertia (> 0).
    x_G : float
        Longitudinal position of the centre of mass (nondimensional, + forward).
    Z_wdot, Z_qdot, M_wdot, M_qdot : float
        Added-mass derivatives (nondimensional).
    Z_w, Z_q, M_w, M_q : float
        Damping (and Munk) derivatives (nondimensional).
    M_theta : float
        Hydrostatic pitch stiffness ``-W BG / (rho/2 U^2 L^3)`` (negative when G is below B).
    Z_delta, M_delta : float
        Control derivatives of the planes (nondimensional, per rad).

    Returns
    -------
    A : (4, 4) ndarray
    B : (4, 1) ndarray

    Raises
    ------
    ValueError
        If a coefficient is not finite, ``m`` or ``I_y`` is not positive, or the
        generalised mass matrix is not positive definite.

    Examples
    --------
    >>> A, B = pitch_heave_matrices(1, 1, 0, 0, 0, 0, 0, -1, -1, 0, -1, -1, 0, 1)
    >>> A[3].tolist(), B[:, 0].tolist()
    ([-1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0])
    """
    coeffs = dict(
        zip(
            PITCH_HEAVE_KEYS,
            (
                m,
                I_y,
                x_G,
                Z_wdot,
                Z_qdot,
                M_wdot,
                M_qdot,
                Z_w,
                Z_q,
                M_w,
                M_q,
                M_theta,
                Z_delta,
                M_delta,
            ),
            strict=True,
        )
    )
    return pitch_heave_from_mapping(coeffs)


@checked(coeffs=_COEFFS)
def pitch_heave_from_mapping(coeffs: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pitch_heave_matrices` from a mapping with the keys :data:`PITCH_HEAVE_KEYS`.

    Extra keys are ignored, so a table read from ``data/dsrv.toml`` (after
    :func:`course_lib.data.values`, with ``M_theta`` computed for the speed) can be passed.

    Parameters
    ----------
    coeffs : mapping of str to float
        Nondimensional coefficients named as in :data:`PITCH_HEAVE_KEYS`.

    Returns
    -------
    A : (4, 4) ndarray
    B : (4, 1) ndarray
    """
    mass, force, control = _mass_and_force(coeffs)
    top = mass[:2, :2]
    if not (top[0, 0] > 0 and np.linalg.det(top) > 0):
        raise ValueError(
            "coeffs: the mass matrix [[m - Z_wdot, -(m x_G + Z_qdot)], "
            "[-(m x_G + M_wdot), I_y - M_qdot]] must be positive definite"
        )
    A = np.linalg.solve(mass, force)
    B = np.linalg.solve(mass, control).reshape(4, 1)
    return A, B


@checked(coeffs=_COEFFS)
def vertical_stability_parameter(coeffs: Mapping[str, float]) -> float:
    """Dynamic stability parameter of the heave/pitch pair without hydrostatics.

    ``C_h = Z_w (M_q - m x_G) - M_w (Z_q + m)``: the determinant of the damping matrix of
    ``[w', q']``. With positive added masses and damping, ``C_h > 0`` means the vehicle is
    dynamically stable in the vertical plane even when ``M_theta = 0`` (the analogue of
    the sway/yaw criterion ``C = Y_v (N_r - m x_G) - N_v (Y_r - m)``).

    Parameters
    ----------
    coeffs : mapping of str to float
        Nondimensional coefficients (see :data:`PITCH_HEAVE_KEYS`).

    Returns
    -------
    float
    """
    c = coeffs
    return c["Z_w"] * (c["M_q"] - c["m"] * c["x_G"]) - c["M_w"] * (c["Z_q"] + c["m"])


@checked(M_theta=Real(), m=Positive(), U=Positive(), g=Positive())
def hydrostatic_BG(M_theta: float, m: float, U: float, g: float = GRAVITY) -> float:
    """Height of the centre of buoyancy above the centre of gravity implied by ``M'_theta``.

    ``M_theta = -W BG`` dimensionally, ``W = m' rho/2 L^3 g`` for a neutrally buoyant body,
    so ``BG = -M'_theta U^2 / (m' g)``: independent of ``L`` and ``rho``.

    Parameters
    ----------
    M_theta : float
        Nondimensional hydrostatic pitch stiffness at speed ``U``.
    m : float
        Nondimensional mass (> 0).
    U : float
        Forward speed in m/s (> 0).
    g : float
        Gravity in m/s^2 (> 0).

    Returns
    -------
    float
        ``BG`` in metres (positive when G is below B).
    """
    return -M_theta * U**2 / (m * g)


@checked(**_SPEED)
def state_scale(U: float, L: float) -> np.ndarray:
    """The diagonal ``T`` with ``x = T x'`` for ``x = [w, q, theta, z]``: diag(U, U/L, 1, L).

    Parameters
    ----------
    U : float
        Forward speed in m/s (> 0).
    L : float
        Reference length in m (> 0).

    Returns
    -------
    (4, 4) ndarray
    """
    return np.diag([U, U / L, 1.0, L])


_B4 = Array(shape=(4, 1), vector="column")


@checked(A=Array(shape=(4, 4)), B=_B4, **_SPEED)
def to_dimensional(
    A: np.ndarray, B: np.ndarray, U: float, L: float
) -> tuple[np.ndarray, np.ndarray]:
    """Dimensional ``dx/dt = A_d x + B_d delta`` from the nondimensional model.

    ``A_d = (U/L) T A T^-1`` and ``B_d = (U/L) T B`` with ``T`` from :func:`state_scale`
    (``delta`` is in rad in both).

    Parameters
    ----------
    A : (4, 4) array_like
    B : (4, 1) or (4,) array_like
    U, L : float
        Speed (m/s) and length (m), both > 0.

    Returns
    -------
    A_d : (4, 4) ndarray
    B_d : (4, 1) ndarray
    """
    T = state_scale(U, L)
    return (U / L) * T @ np.asarray(A) @ np.linalg.inv(T), (U / L) * T @ np.asarray(B)


@checked(A_d=Array(shape=(4, 4)), B_d=_B4, **_SPEED)
def to_nondimensional(
    A_d: np.ndarray, B_d: np.ndarray, U: float, L: float
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`to_dimensional`: ``A = (L/U) T^-1 A_d T``, ``B = (L/U) T^-1 B_d``.

    Parameters
    ----------
    A_d, B_d, U, L
        The dimensional model (shapes as ``A``, ``B`` of :func:`to_dimensional`), the
        speed and the length.

    Returns
    -------
    A, B : ndarray
        The nondimensional model, shapes (4, 4) and (4, 1).
    """
    Ti = np.linalg.inv(T := state_scale(U, L))
    return (L / U) * Ti @ np.asarray(A_d) @ T, (L / U) * Ti @ np.asarray(B_d)


@checked(t_prime=Array(), **_SPEED)
def dimensional_time(t_prime: ArrayLike, U: float, L: float) -> np.ndarray:
    """``t = t' L / U`` (seconds) for nondimensional times ``t'`` (>= 0 not required).

    Parameters
    ----------
    t_prime : float or array_like
    U, L : float
        Speed (m/s) and length (m), both > 0.

    Returns
    -------
    ndarray
    """
    return np.asarray(t_prime) * L / U


@checked(t=Array(), **_SPEED)
def nondimensional_time(t: ArrayLike, U: float, L: float) -> np.ndarray:
    """Inverse of :func:`dimensional_time`: ``t' = t U / L`` for times ``t`` in seconds.

    Parameters
    ----------
    t, U, L
        Times (s, a number or an array), speed and length as in :func:`dimensional_time`.

    Returns
    -------
    ndarray
    """
    return np.asarray(t) * U / L


def _scaled_states(x: np.ndarray, U: float, L: float, power: int) -> np.ndarray:
    """``diag(T)**power * x`` for a state (4,) or states by columns (4, n)."""
    d = np.diag(state_scale(U, L)) ** power
    return (d if x.ndim == 1 else d[:, None]) * x


@checked(x_prime=States(n=4), **_SPEED)
def dimensional_states(x_prime: ArrayLike, U: float, L: float) -> np.ndarray:
    """``[w, q, theta, z] = [w' U, q' U/L, theta, z' L]``; shape (4,) or (4, n).

    Parameters
    ----------
    x_prime : array_like, shape (4,) or (4, n)
    U, L : float
        Speed (m/s) and length (m), both > 0.

    Returns
    -------
    ndarray, same shape
    """
    return _scaled_states(np.asarray(x_prime), U, L, 1)


@checked(x=States(n=4), **_SPEED)
def nondimensional_states(x: ArrayLike, U: float, L: float) -> np.ndarray:
    """Inverse of :func:`dimensional_states`: ``[w', q', theta, z'] = [w/U, q L/U, theta,
    z/L]``.

    Parameters
    ----------
    x, U, L
        Dimensional states (shapes as ``x_prime`` of :func:`dimensional_states`), speed
        and length.

    Returns
    -------
    ndarray, the shape of ``x``
    """
    return _scaled_states(np.asarray(x), U, L, -1)


_GAIN = Array(shape=(1, 4), vector="row")  # a gain on the four states


@checked(K_prime=_GAIN, **_SPEED)
def dimensional_gain(K_prime: ArrayLike, U: float, L: float) -> np.ndarray:
    """Gain on dimensional states, ``K = K' T^-1``, so that ``K x = K' x'``.

    Parameters
    ----------
    K_prime : array_like, shape (4,) or (1, 4)
    U, L : float
        Speed (m/s) and length (m), both > 0.

    Returns
    -------
    (1, 4) ndarray
    """
    return np.asarray(K_prime) @ np.linalg.inv(state_scale(U, L))


@checked(K=_GAIN, **_SPEED)
def nondimensional_gain(K: ArrayLike, U: float, L: float) -> np.ndarray:
    """Inverse of :func:`dimensional_gain`: the gain on nondimensional states, ``K' = K T``.

    Parameters
    ----------
    K, U, L
        Gain on the dimensional states (shapes as ``K_prime`` of :func:`dimensional_gain`),
        speed and length.

    Returns
    -------
    (1, 4) ndarray
    """
    return np.asarray(K) @ state_scale(U, L)


# ---------------------------------------------------------------- roll (P11)


@checked(weight=Positive(), g_above_b=Real())
def roll_restoring_stiffness(weight: float, g_above_b: float) -> float:
    """Hydrostatic roll stiffness ``W BG = -W * (height of G above B)`` of a submerged body.

    The righting moment is ``-W BG sin(phi)``; for small angles the stiffness (moment per
    rad) is ``W BG``. A fully submerged body has no waterplane, so its metacentre is ``B``.

    Parameters
    ----------
    weight : float
        Weight ``W`` (> 0), in any force unit.
    g_above_b : float
        Height of the centre of gravity above the centre of buoyancy (length unit;
        positive when G is above B, i.e. statically unstable).

    Returns
    -------
    float
        Stiffness in (force unit) x (length unit) per rad; negative means unstable.
    """
    return -weight * g_above_b


@checked(K_delta_ref=Real(), U_ref=Positive(), U=NonNegative())
def fin_derivative_at_speed(K_delta_ref: float, U_ref: float, U: float) -> float:
    """Control derivative at speed ``U`` from its value at ``U_ref``: ``K (U/U_ref)^2``.

    Parameters
    ----------
    K_delta_ref : float
        Control derivative at the reference speed (any unit).
    U_ref : float
        Reference speed (> 0).
    U : float
        Speed (>= 0, same unit as ``U_ref``).

    Returns
    -------
    float
    """
    return K_delta_ref * (U / U_ref) ** 2


@checked(stiffness=Real(), K_delta=Real(), relations=[Compare("K_delta", "!=", 0.0)])
def roll_gain_range(stiffness: float, K_delta: float) -> tuple[float, float]:
    """The gains ``k`` of ``delta = k phi`` that make the roll stiffness positive.

    Closed loop: ``I phi'' + b phi' + (stiffness - K_delta k) phi = 0`` with ``I, b > 0``,
    stable exactly when ``stiffness - K_delta k > 0``. The open ends are returned as
    ``-inf`` / ``+inf``.

    Parameters
    ----------
    stiffness : float
        Hydrostatic roll stiffness ``W BG`` (moment per rad; negative if unstable).
    K_delta : float
        Fin control derivative (moment per rad of fin, same unit; nonzero).

    Returns
    -------
    (k_low, k_high) : tuple of float
        Open interval of stabilising gains (fin rad per rad of roll).

    Raises
    ------
    ValueError
        If ``K_delta`` is zero (the fins then have no effect).
    """
    edge = stiffness / K_delta
    return (edge, float("inf")) if K_delta < 0 else (float("-inf"), edge)


@checked(k=Real(), inertia=Positive(), damping=NonNegative(), stiffness=Real(), K_delta=Real())
def roll_closed_loop_poles(
    k: float, inertia: float, damping: float, stiffness: float, K_delta: float
) -> np.ndarray:
    """Roots of ``inertia s^2 + damping s + (stiffness - K_delta k) = 0``.

    Parameters
    ----------
    k : float
        Fin gain of ``delta = k phi`` (rad per rad).
    inertia : float
        Roll inertia including added inertia (> 0).
    damping : float
        Linear roll damping ``-K_p`` (>= 0).
    stiffness : float
        Hydrostatic roll stiffness ``W BG`` (may be negative).
    K_delta : float
        Fin control derivative (moment per rad of fin).

    Returns
    -------
    (2,) complex ndarray
        By :func:`course_lib.dynamics.second_order_roots` (the larger real part first;
        a small real root without cancellation when the damping dominates).
    """
    return second_order_roots(inertia, damping, stiffness - K_delta * k)


# ---------------------------------------------------------------- responses


@checked(
    y=Array(shape=("n",)),
    t=Array(shape=("n",), min_size=2, increasing=True),
    threshold=Real(low=0.0, high=1.0, low_open=True, high_open=True),
)
def settling_time(t: ArrayLike, y: ArrayLike, threshold: float = 0.02) -> float:
    """Time after which ``|y|`` stays within ``threshold * max|y|`` (a decay towards zero).

    The last upward crossing of the band edge is located by linear interpolation
    between samples. ``python-control``'s ``step_info`` measures settling relative to the
    final value, which is zero for a response to initial conditions, hence this helper.

    Parameters
    ----------
    t : (n,) array_like
        Increasing sample times (n >= 2).
    y : (n,) array_like
        Response samples.
    threshold : float
        Band half-width as a fraction of ``max|y|``, in (0, 1).

    Returns
    -------
    float
        Settling time (``t[0]`` if the response starts inside the band and stays there;
        ``inf`` if it has not settled by ``t[-1]``).
    """
    t = np.asarray(t)
    a = np.abs(np.asarray(y))
    band = threshold * float(a.max())
    outside = np.nonzero(a > band)[0]
    if outside.size == 0:
        return float(t[0])
    i = int(outside[-1])
    if i == t.size - 1:
        return float("inf")
    # crossing between samples i (outside) and i+1 (inside)
    frac = (a[i] - band) / (a[i] - a[i + 1])
    return float(t[i] + frac * (t[i + 1] - t[i]))
