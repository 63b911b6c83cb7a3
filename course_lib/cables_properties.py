"""The towing cable and its load case: per-unit-length properties, the heaving cable,
and the rules of their parameters.

The ground floor of the cable modules: :mod:`course_lib.cables` (the analytic results)
and :mod:`course_lib.cables_lumped` (the lumped-mass check) both build on it, and
neither imports the other's way back (``cables`` re-exports every name of both).

Examples
--------
>>> cable = cable_properties(diameter=0.02, modulus=1e11, density=5000.0)
>>> round(cable.EA / 1e6, 3), round(cable.mass_per_length, 4)   # N, kg/m
(31.416, 1.5708)
>>> HeavingCable(cable, length=-1.0, omega=1.0, amplitude=1.0)
Traceback (most recent call last):
...
ValueError: length must be > 0, got -1.0
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from . import _validate as v
from .constants import GRAVITY, SEAWATER_DENSITY

__all__ = [
    "ResonanceWarning",
    "CableProperties",
    "cable_properties",
    "HeavingCable",
]


class ResonanceWarning(RuntimeWarning):
    """The forcing frequency sits on an undamped natural frequency of the cable."""


def _warn_resonance(omega: float, where: str) -> None:
    """Warn (at the caller of the public function) that ``omega`` sits on ``where``."""
    warnings.warn(
        f"omega = {omega:.6g} rad/s is at {where}: the undamped dynamic tension is unbounded",
        ResonanceWarning,
        stacklevel=4,
    )


_FIELDS = dict(
    diameter=v.Positive(), modulus=v.Positive(), density=v.Positive(), rho_water=v.Positive(),
    g=v.Positive(), added_mass_coefficient=v.NonNegative(),
)  # fmt: skip


@v.checked(**_FIELDS)
@dataclass(frozen=True)
class CableProperties:
    """Per-unit-length properties of a uniform circular cable.

    Every field is checked on construction (``diameter``, ``modulus``, ``density``,
    ``rho_water`` and ``g`` finite and > 0, ``added_mass_coefficient`` finite and >= 0)
    and stored as a float; :func:`cable_properties` is the documented way to build one.

    Attributes
    ----------
    diameter : float
        Outer diameter ``d`` (m).
    modulus : float
        Effective Young's modulus ``E`` (Pa).
    density : float
        Mean material density ``rho_c`` (kg/m^3).
    rho_water : float
        Density of the surrounding water (kg/m^3).
    g : float
        Gravitational acceleration (m/s^2).
    added_mass_coefficient : float
        Lateral added-mass coefficient ``C_a``: ``m_a = C_a rho_water A`` (1 for a circle).
    """

    diameter: float
    modulus: float
    density: float
    rho_water: float = SEAWATER_DENSITY
    g: float = GRAVITY
    added_mass_coefficient: float = 1.0

    @property
    def area(self) -> float:
        """Cross-sectional area ``A = pi d^2 / 4`` (m^2)."""
        return math.pi * self.diameter**2 / 4.0

    @property
    def EA(self) -> float:  # noqa: N802 - the field's name for the axial stiffness
        """Axial stiffness ``EA`` (N)."""
        return self.modulus * self.area

    @property
    def mass_per_length(self) -> float:
        """Material mass per unit length ``m = rho_c A`` (kg/m)."""
        return self.density * self.area

    @property
    def added_mass_per_length(self) -> float:
        """Lateral added mass per unit length ``m_a = C_a rho_water A`` (kg/m)."""
        return self.added_mass_coefficient * self.rho_water * self.area

    @property
    def wet_weight_per_length(self) -> float:
        """In-water weight per unit length ``w = (rho_c - rho_water) g A`` (N/m)."""
        return (self.density - self.rho_water) * self.g * self.area

    @property
    def axial_wave_speed(self) -> float:
        """Speed of axial (longitudinal) waves ``c = sqrt(EA/m) = sqrt(E/rho_c)`` (m/s)."""
        return math.sqrt(self.EA / self.mass_per_length)


@v.checked(**_FIELDS)
def cable_properties(
    diameter: float,
    modulus: float,
    density: float,
    rho_water: float = SEAWATER_DENSITY,
    g: float = GRAVITY,
    added_mass_coefficient: float = 1.0,
) -> CableProperties:
    """Build the per-unit-length properties of a uniform circular cable.

    Parameters
    ----------
    diameter : float
        Outer diameter (m), > 0.
    modulus : float
        Effective Young's modulus (Pa), > 0.
    density : float
        Mean material density (kg/m^3), > 0.
    rho_water : float, optional
        Water density (kg/m^3), > 0; seawater 1025 by default.
    g : float, optional
        Gravitational acceleration (m/s^2), > 0.
    added_mass_coefficient : float, optional
        Lateral added-mass coefficient, >= 0 (1 for a circular section).

    Returns
    -------
    CableProperties
        With ``area``, ``EA``, ``mass_per_length``, ``added_mass_per_length``,
        ``wet_weight_per_length`` and ``axial_wave_speed``.

    Examples
    --------
    >>> c = cable_properties(0.03, 100e9, 5000.0)
    >>> round(c.EA / 1e6, 3)
    70.686
    """
    return CableProperties(diameter, modulus, density, rho_water, g, added_mass_coefficient)


CABLE: v.Rule = v.Instance(types=(CableProperties,), hint="from cable_properties")
"""The rule of every ``cable`` parameter."""


def _heavy(cable: CableProperties) -> float:
    w = cable.wet_weight_per_length
    if w <= 0.0:
        raise ValueError(
            "cable must be heavier than water (density > rho_water) for this result, "
            f"got in-water weight {w:.4g} N/m"
        )
    return w


MODES: v.Rule = v.Integer(minimum=1)
"""The rule of every number of modes or elements."""


@v.checked(
    cable=CABLE, length=v.Positive(), omega=v.Positive(), amplitude=v.Positive(),
    end_mass=v.NonNegative(),
)  # fmt: skip
@dataclass(frozen=True)
class HeavingCable:
    """A cable hanging from a ship whose heave moves the cable's top as ``P cos(omega t)``.

    The forced axial problem that :func:`dynamic_tension` solves analytically and
    :func:`axial_lumped_forced_tension` with a lumped-mass model: the cable is fixed to
    the ship at its top (``s = length``) and carries the vehicle at its lower end
    (``s = 0``). Every field is checked on construction (``length``, ``omega`` and
    ``amplitude`` finite and > 0, ``end_mass`` finite and >= 0).

    Attributes
    ----------
    cable : CableProperties
        The cable.
    length : float
        Deployed length ``L`` (m).
    omega : float
        Heave frequency (rad/s).
    amplitude : float
        Heave amplitude ``P`` of the top (m).
    end_mass : float
        Vehicle mass (material plus added) at the lower end (kg), 0 for a free end.

    Examples
    --------
    >>> import numpy as np
    >>> from course_lib.cables import axial_lumped_forced_tension, dynamic_tension
    >>> cable = cable_properties(diameter=0.03, modulus=100e9, density=5000.0)
    >>> heaving = HeavingCable(cable, length=4000.0, omega=1.4, amplitude=2.0, end_mass=100.0)
    >>> s_mid, T_lumped = axial_lumped_forced_tension(heaving, n_elements=400)
    >>> T = dynamic_tension(s_mid, heaving)        # the analytic tension at the same points
    >>> round(float(T[-1]) / 1e3, 2)               # kN, in the top element
    138.21
    >>> bool(np.allclose(T_lumped, T, atol=1e-5 * np.max(np.abs(T))))
    True
    """

    cable: CableProperties
    length: float
    omega: float
    amplitude: float
    end_mass: float = 0.0


HEAVING: v.Rule = v.Instance(types=(HeavingCable,), hint="from HeavingCable(cable, length, ...)")
"""The rule of every ``heaving`` parameter (the heaving cable)."""
RESONANCE_TOL: v.Rule = v.Real(low=0.0, high=1.0, low_open=True, high_open=True)
"""The rule of every ``resonance_tol``: how near a natural frequency is at resonance."""
