"""Keys and claims of notebook 04_cables for any variant of its given data (instructor only).

``key(tables)`` computes every ``[P20]`` and ``[P21]`` entry of ``data/answers.toml`` from
the data tables of ``data/cable.toml`` (as :func:`course_lib.data.load_data` returns them,
under any variant), with ``course_lib.cables``; ``CLAIMS`` are the statements of the
notebook's prose that depend on the data, each a check of the data and the key. Not in
the student wheel: a student who could call :func:`key` on their variant would read it.

Examples
--------
>>> from course_lib.data import load_data
>>> k = key(load_data("cable"))
>>> round(k["P20"]["T_dyn_top"]), k["P20"]["unloads"], k["P21"]["n_modes_below_U_max"]
(132331, True, 581)
>>> failed_claims(load_data("cable"), k)
[]
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from course_lib import cables as cb
from course_lib.data import values

from . import claims

STEM = "04_cables"
N_STRUM_MODES = 5000  # the notebook's U_all


def cable_of(tables: dict[str, Any]) -> cb.CableProperties:
    """The cable of the notebook's first cells, from the data tables."""
    cab, assumed = values(tables["cable"]), values(tables["assumed"])
    return cb.cable_properties(
        cab["diameter"],
        cab["modulus"],
        cab["density"],
        rho_water=assumed["rho_water"],
        g=assumed["g"],
        added_mass_coefficient=assumed["added_mass_coefficient"],
    )


def key_p20(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P20]`` key: weight, axial frequency, dynamic and static tension, slack."""
    cable, p20 = cable_of(tables), values(tables["P20"])
    w_vehicle = values(tables["assumed"])["vehicle_wet_weight"]
    L, P = p20["length"], p20["heave_amplitude"]
    omega = 2 * math.pi / p20["heave_period"]
    omega1 = float(cb.axial_natural_frequencies(L, cable, p20["vehicle_mass"])[0])
    heaving = cb.HeavingCable(cable, L, omega, P, p20["vehicle_mass"])
    T_signed = float(cb.dynamic_tension(L, heaving))  # the top tension is -T_signed cos wt
    T_static = float(cb.static_tension(L, cable, w_vehicle))
    kL = omega * L / cable.axial_wave_speed
    inertial = cable.mass_per_length * L * omega**2 * P
    slack = math.acos(T_static / abs(T_signed)) / math.pi if abs(T_signed) > T_static else 0.0
    return {
        "w": cable.wet_weight_per_length,
        "omega1": omega1,
        "period1": 2 * math.pi / omega1,
        "T_dyn_top": abs(T_signed),
        "T_static_top": T_static,
        "unloads": abs(T_signed) > T_static,
        "tension_phase_deg": 180.0 if T_signed > 0 else 0.0,
        "slack_fraction_top": slack,
        "tension_amplification": math.tan(kL) / kL,
        "inertial_over_static_top": inertial / T_static,
    }


def key_p21(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P21]`` key: towing speed, axial frequency and threshold, lateral modes."""
    cable, p21 = cable_of(tables), values(tables["P21"])
    L, M = values(tables["P20"])["length"], p21["vehicle_mass"]  # the notebook's L
    phi_c = math.radians(90.0 - p21["angle_limit_from_vertical"])
    U_max = cb.towing_speed_at_critical_angle(phi_c, cable, p21["normal_drag_coefficient"])
    U_all = cb.strumming_speeds(L, cable, N_STRUM_MODES, strouhal=p21["strouhal"])
    return {
        "U_max": U_max,
        "omega1_axial": float(cb.axial_natural_frequencies(L, cable, M)[0]),
        "L_threshold": cb.axial_threshold_length(p21["wave_period"], cable, M),
        "omega_lateral": cb.lateral_natural_frequencies(L, cable, 3).tolist(),
        "U_strum": U_all[:3].tolist(),
        "n_modes_below_U_max": int(np.count_nonzero(U_all < U_max)),
    }


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 04 for the data ``tables`` (``load_data("cable")``)."""
    return {"P20": key_p20(tables), "P21": key_p21(tables)}


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _heave_below_resonance(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P20.3/§2 'What it means': the heave period is a little longer than the first axial
    period (near resonance, below it: kL < pi/2), so the tension is in antiphase (180 deg)."""
    ratio = values(t["P20"])["heave_period"] / k["P20"]["period1"]
    return 1.0 < ratio < 1.6 and k["P20"]["tension_phase_deg"] == 180.0


def _unloads_at_the_top(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P20.2: the cable goes slack at the surface (the graded ``unloads`` is True)."""
    return bool(k["P20"]["unloads"])


def _rigid_cable_cannot_unload(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§2: the rigid-cable force alone 'is only about half the static tension' (< 1) and
    'could never unload the cable'; the amplification does (amplification x ratio > 1)."""
    r = k["P20"]["inertial_over_static_top"]
    return 0.3 < r < 0.8 and r * k["P20"]["tension_amplification"] > 1.0


def _vehicle_barely_moves_threshold(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P21.1: 'the cable mass ... is far above the vehicle's': M/(mL) under 5 %."""
    cable = cable_of(t)
    M, L = values(t["P21"])["vehicle_mass"], values(t["P20"])["length"]
    return M / (cable.mass_per_length * L) < 0.05


def _several_hundred_modes(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P21.4: 'the shedding frequency sits between two of several hundred modes' (and
    within the notebook's 5000 computed modes)."""
    return 200 <= k["P21"]["n_modes_below_U_max"] < 1000


def _tenth_mode_with_metres_of_cable(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P21.4: 'a tow at the maximum speed is past its tenth mode with a cable only metres
    long': the length centring mode 10 on U_max is under 100 m."""
    cable, p21 = cable_of(t), values(t["P21"])
    L = values(t["P20"])["length"]
    U10 = cb.strumming_speeds(L, cable, 10, strouhal=p21["strouhal"])[9]
    return L * (U10 / k["P21"]["U_max"]) ** 2 < 100.0


def _lateral_periods_minutes(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§3 'For a deep tow the lowest [lateral] periods are minutes long' (over 60 s)."""
    return 2 * math.pi / k["P21"]["omega_lateral"][0] > 60.0


CLAIMS: dict[str, claims.Claim] = {
    "heave below resonance, tension in antiphase": _heave_below_resonance,
    "the cable unloads at the top": _unloads_at_the_top,
    "the rigid-cable force alone cannot unload it": _rigid_cable_cannot_unload,
    "the vehicle barely moves the threshold": _vehicle_barely_moves_threshold,
    "several hundred modes strum below U_max": _several_hundred_modes,
    "mode 10 at U_max with metres of cable": _tenth_mode_with_metres_of_cable,
    "lateral periods are minutes long": _lateral_periods_minutes,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
