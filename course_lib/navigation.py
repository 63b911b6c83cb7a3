"""Inertial navigation basics: attitude from an accelerometer's gravity reading.

A strapdown accelerometer measures the specific force ``f = a - g`` in body axes.
At rest, or in unaccelerated motion, ``f = -g``: the sensor reports an upward
acceleration of one ``g``, and the direction of that vector in the body frame gives
roll and pitch (never heading). The package here is aligned with the vehicle's
(forward, port, up) axes, so at rest and level it reads ``(0, 0, +g)``.

Angle conventions: ``roll`` is positive port side up (starboard down), ``pitch`` is
positive nose up; both are the usual Euler angles of the (forward, starboard, down)
frame, so that ``f = g (sin(pitch), cos(pitch) sin(roll), cos(pitch) cos(roll))``
in (forward, port, up) components.

Examples
--------
>>> f = specific_force_at_rest(0.1, -0.05)         # roll, pitch in rad
>>> est = roll_pitch_from_gravity(f)
>>> round(est.roll, 12), round(est.pitch, 12), est.plausible
(0.1, -0.05, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import Array, NonNegative, Positive, Real, checked
from .constants import GRAVITY

__all__ = [
    "STANDARD_GRAVITY",
    "AttitudeEstimate",
    "roll_pitch_from_gravity",
    "small_angle_roll_pitch",
    "specific_force_at_rest",
    "gravity_magnitude_check",
]

STANDARD_GRAVITY = GRAVITY  # m/s^2, the one value of course_lib.constants


@dataclass(frozen=True)
class AttitudeEstimate:
    """Roll and pitch estimated from one accelerometer reading.

    Attributes
    ----------
    roll, pitch : float
        rad; roll positive port side up, pitch positive nose up.
    magnitude : float
        ``|f|`` of the reading, m/s^2.
    relative_error : float
        ``(|f| - g) / g``: how far the reading is from a pure gravity vector.
    plausible : bool
        ``|relative_error| <= tolerance``.
    """

    roll: float
    pitch: float
    magnitude: float
    relative_error: float
    plausible: bool


_READING = dict(f=Array(shape=(3,)), g=Positive())  # a reading f and the local gravity g


def _reading(f: ArrayLike) -> np.ndarray:
    arr = np.asarray(f, dtype=float)
    if not np.any(arr):
        raise ValueError("f must not be the zero vector (free fall gives no attitude)")
    return arr


@checked(**_READING, tolerance=NonNegative())
def gravity_magnitude_check(
    f: ArrayLike, g: float = STANDARD_GRAVITY, tolerance: float = 0.01
) -> tuple[float, float, bool]:
    """Compare the magnitude of a reading with g.

    A reading whose magnitude differs from g cannot be gravity alone; one that matches
    is *consistent* with gravity alone but may still contain an acceleration (any
    acceleration whose sum with ``-g`` keeps the length g passes).

    Parameters
    ----------
    f : array_like, shape (3,)
        Specific force in body axes, m/s^2.
    g : float
        Local gravity, m/s^2, > 0.
    tolerance : float
        Allowed relative difference, >= 0.

    Returns
    -------
    magnitude, relative_error, plausible : float, float, bool
    """
    arr = _reading(f)
    mag = float(np.linalg.norm(arr))
    rel = (mag - g) / g
    return mag, float(rel), bool(abs(rel) <= tolerance)


@checked(**_READING, tolerance=NonNegative())
def roll_pitch_from_gravity(
    f: ArrayLike, g: float = STANDARD_GRAVITY, tolerance: float = 0.01
) -> AttitudeEstimate:
    """Roll and pitch from a (forward, port, up) accelerometer reading taken as ``-g``.

    ``roll = atan2(f_y, f_z)`` and ``pitch = atan2(f_x, sqrt(f_y^2 + f_z^2))``: exact
    for a pure gravity reading, independent of its length (so a scale error of the
    sensor does not bias them), and valid for any roll and for pitch within +-90 deg.

    Parameters
    ----------
    f : array_like, shape (3,)
        Specific force (forward, port, up), m/s^2, not all zero.
    g : float
        Local gravity for the magnitude check, m/s^2, > 0.
    tolerance : float
        Relative tolerance of the magnitude check, >= 0.

    Returns
    -------
    AttitudeEstimate
    """
    arr = _reading(f)
    mag, rel, ok = gravity_magnitude_check(arr, g, tolerance)
    fx, fy, fz = arr
    roll = float(np.arctan2(fy, fz))
    pitch = float(np.arctan2(fx, np.hypot(fy, fz)))
    return AttitudeEstimate(roll=roll, pitch=pitch, magnitude=mag, relative_error=rel, plausible=ok)


@checked(**_READING)
def small_angle_roll_pitch(f: ArrayLike, g: float = STANDARD_GRAVITY) -> tuple[float, float]:
    """Small-angle estimates ``roll ~ f_y / g``, ``pitch ~ f_x / g`` (rad).

    What "ignoring the coupling of the Euler angles" gives: each tilt is read from
    one horizontal axis alone, ``sin x ~ x`` and ``cos x ~ 1``.

    Parameters
    ----------
    f : array_like, shape (3,)
        Specific force (forward, port, up), m/s^2.
    g : float
        Gravity, m/s^2, > 0.

    Returns
    -------
    roll, pitch : float
        rad.
    """
    arr = _reading(f)
    return float(arr[1] / g), float(arr[0] / g)


@checked(roll=Real(), pitch=Real(), g=Positive())
def specific_force_at_rest(roll: float, pitch: float, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """The reading ``f = -g`` of a vehicle at rest with the given roll and pitch.

    ``g (sin(pitch), cos(pitch) sin(roll), cos(pitch) cos(roll))`` in (forward, port,
    up) components: the inverse of :func:`roll_pitch_from_gravity`.

    Parameters
    ----------
    roll, pitch : float
        rad (roll positive port up, pitch positive nose up).
    g : float
        m/s^2, > 0.

    Returns
    -------
    (3,) ndarray
        m/s^2.
    """
    phi, theta = roll, pitch
    return g * np.array([np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)])
