"""Keys and claims of notebook 02_hydrodynamic_coefficients for any variant (instructor only).

``key(tables)`` computes every ``[P8]``, ``[P14]``, ``[P15]``, ``[P17]`` and ``[P19]`` entry
of ``data/answers.toml`` from the data tables of ``data/hydro_problems.toml`` (as
:func:`course_lib.data.load_data` returns them, under any variant): closed forms typed
from the derivations (the second ways of ``tests/key/test_02_*``), Lamb's coefficients
from course_lib, root finding where the notebook uses closed forms. Hoerner's digitised
coefficients (``data/hoerner.toml``) never vary. ``CLAIMS`` are the statements of the
notebook's prose that depend on the data. Not in the student wheel.

Examples
--------
>>> from course_lib.data import load_data
>>> k = key(load_data("hydro_problems"))
>>> round(k["P14"]["x_ac_flat"], 4), k["P14"]["stable_flat"], round(k["P19"]["x_ac_net"], 4)
(18.0625, False, 8.0473)
>>> failed_claims(load_data("hydro_problems"), k)
[]
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import brentq

from course_lib import hydro
from course_lib.data import load_data, values

from . import claims

STEM = "02_hydrodynamic_coefficients"


def _helmbold(A: float) -> float:
    """pi A / (1 + sqrt(1 + (A/2)^2)): Helmbold's 2 pi A / (2 + sqrt(A^2 + 4)), rearranged."""
    return math.pi * A / (1 + math.sqrt(1 + (A / 2) ** 2))


# --- P8: the synthetic force curves, slopes in closed form ------------------------------------


def _classify(slope: float, largest: float, small: float) -> str:
    if abs(slope) <= 1e-9 * largest:
        return "zero"
    if abs(slope) < small * largest:
        return "small"
    return "finite positive" if slope > 0 else "finite negative"


def key_p8(t: dict[str, Any]) -> dict[str, Any]:
    """``[P8]``: each curve's analytic slope at O and A, and its class against the largest
    slope magnitude on the plotted range (the analytic slope on a dense grid)."""
    p = values(t["P8"])
    c, a, s = p["drag_coefficient"], p["lift_slope"], p["stall_angle"]
    e, k3, M0 = p["cubic_linear"], p["cubic_cubic"], p["munk_amplitude"]
    slopes: dict[str, Callable[[np.ndarray], np.ndarray]] = {
        "drag": lambda u: -2 * c * np.abs(u),
        "lift": lambda x: -a * np.exp(-(x**2) / (2 * s * s)) * (1 - x**2 / s**2),
        "restoring": lambda x: -e - 3 * k3 * x**2,
        "Munk": lambda x: M0 * np.cos(2 * x),
    }
    spans = {"drag": 1.5, "lift": 0.6, "restoring": 1.5, "Munk": math.pi / 2}
    points = {
        "drag": p["drag_point_A"],
        "lift": s,
        "restoring": p["cubic_point_A"],
        "Munk": p["munk_point_A"],
    }
    out: dict[str, Any] = {}
    for name, slope in slopes.items():
        largest = float(np.max(np.abs(slope(np.linspace(-spans[name], spans[name], 200001)))))
        for label, x0 in (("O", 0.0), ("A", points[name])):
            value = float(slope(np.array(x0)))
            out[f"{name}_slope_{label}"] = value + 0.0
            out[f"{name}_class_{label}"] = _classify(value, largest, p["small_fraction"])
    return out


# --- P14: the cylinder hull --------------------------------------------------------------------


def key_p14(t: dict[str, Any]) -> dict[str, Any]:
    """``[P14]``: slender-body derivatives of the cylinder, pointed and with the flat tail."""
    p, rho = values(t["P14"]), values(t["common"])["rho"]
    a, L, U, rt = p["radius"], p["length"], p["U"], p["tail_radius"]
    m_a, m_b, x_t = rho * math.pi * a**2, rho * math.pi * rt**2, -L / 2
    M_w_flat = U * m_a * L + U * x_t * m_b
    Z_w_flat = -U * m_b
    fin_moment_per_area = 0.5 * rho * U * p["fin_lift_slope"] * p["x_fin"]  # < 0 aft
    return {
        "Z_wdot": -m_a * L,
        "M_qdot": -m_a * L**3 / 12,
        "M_w_pointed": U * m_a * L,
        "Z_w_pointed": 0.0,
        "Z_w_flat": Z_w_flat,
        "M_w_flat": M_w_flat,
        "x_ac_flat": -M_w_flat / Z_w_flat,
        "stable_flat": M_w_flat < 0,
        "fin_area": brentq(lambda S: M_w_flat + S * fin_moment_per_area, 0.0, 1e3, xtol=1e-14),
        "M_wdot": 0.0,  # int x m_a dx over a fore-aft symmetric cylinder
        "M_q_pointed": 0.0,
        "M_q_flat": -U * x_t**2 * m_b,
    }


# --- P15: the sail -----------------------------------------------------------------------------


def _sail(p: dict[str, float], rho: float, c: float, h: float, z_root: float) -> tuple:
    """(C_La, Y_v, z_cp, K_v) of a sail (the hull a reflection plane: A = 2h/c)."""
    cla = _helmbold(2 * h / c)
    Y_v = -0.5 * rho * p["U"] * c * h * cla
    z_cp = z_root - p["cp_fraction"] * h
    return cla, Y_v, z_cp, -z_cp * Y_v


def key_p15(t: dict[str, Any]) -> dict[str, Any]:
    """``[P15]``: the homework's sail, the former substitute, the ratio and its factors."""
    p, rho = values(t["P15"]), values(t["common"])["rho"]
    c, h = p["chord"], p["height"]
    cla, Y_v, z_cp, K_v = _sail(p, rho, c, h, p["z_tip"] + h)
    cs, hs = p["substitute_chord"], p["substitute_height"]
    cla_s, _, z_s, K_s = _sail(p, rho, cs, hs, p["substitute_z_root"])
    return {
        "lift_slope": cla,
        "Y_v": Y_v,
        "z_cp": z_cp,
        "K_v": K_v,
        "N_v": p["x_sail"] * Y_v,
        "K_v_substitute": K_s,
        "K_v_ratio": K_v / K_s,
        "K_v_ratio_area": c * h / (cs * hs),
        "K_v_ratio_lift_slope": cla / cla_s,
        "K_v_ratio_lever_arm": z_cp / z_s,
        "K_v_slender_limit": -math.pi / 2 * rho * p["U"] * h**2 * abs(z_cp),
    }


# --- P17: the ellipsoid ------------------------------------------------------------------------


def key_p17(t: dict[str, Any]) -> dict[str, Any]:
    """``[P17]``: Lamb's k1, k2, k' (course_lib) and slender-body theory's k2 = 1."""
    lamb = hydro.spheroid_lamb_coefficients(values(t["P17"])["L_over_D"], 1.0)
    sphere = hydro.spheroid_lamb_coefficients(1.0, 1.0)
    return {
        "k2": lamb.k2,
        "k1": lamb.k1,
        "k_rot": lamb.k_rot,
        "sbt_over_exact": 1.0 / lamb.k2,  # int rho pi r^2 dx = rho V for any ellipsoid
        "k2_sphere": sphere.k2,
        "k1_sphere": sphere.k1,
        "sbt_over_exact_sphere": 1.0 / sphere.k2,
    }


# --- P19: the small submarine ------------------------------------------------------------------


def _finned_circle_carryover(a: float, s: float) -> float:
    """(1 + a/s)^2 from the cross-flow added mass of a circle with two flat fins
    (slender body): fins and hull's lift due to the fins over the exposed fins' lift."""
    return (s**2 * (1 - a**2 / s**2 + a**4 / s**4) - a**2) / (s - a) ** 2


def key_p19(t: dict[str, Any]) -> dict[str, Any]:
    """``[P19]``: M'_w of the fins and the body by five methods, the net aerodynamic
    centre, the fin areas and flat-stern diameters, the lift-slope models, carry-over."""
    p = values(t["P19"])
    hoer = values(load_data("hoerner")["body_of_revolution"])
    L = p["length"]
    D = L / p["L_over_D"]
    V = math.pi * D**2 * L / 6
    xf = -L / 2 + p["fin_offset"]
    S = p["n_fins"] * p["fin_area"]
    A6 = p["fin_reflection_factor"] * p["fin_aspect_ratio"]
    cla = _helmbold(A6)
    lamb = hydro.spheroid_lamb_coefficients(p["L_over_D"], 1.0)
    mw_body = hoer["C_m"] * (D / L) ** 2
    zw_body = -hoer["C_z"] * (D / L) ** 2

    def fin_mw(area: float, slope: float) -> float:
        return area * slope * xf / L**3

    def x_ac(mw: float, zw: float) -> float:  # where mw L + x zw = 0, m forward
        return brentq(lambda x: mw * L + x * zw, -L, L, xtol=1e-13)

    def area_needed(slope: float, factor: Callable[[float], float] = lambda s: 1.0) -> float:
        return brentq(lambda s: mw_body + factor(s) * fin_mw(s, slope), 1e-6, 200.0, xtol=1e-13)

    def stern(volume: float) -> float:  # slender body with a flat base at -L/2 = Hoerner
        return brentq(lambda d: 2 * (volume - L / 2 * math.pi * d * d / 4) / L**3 - mw_body, 0.0, D)

    radius = D / 2 * math.sqrt((L / 2) ** 2 - xf**2) / (L / 2)  # hull radius at the fins

    def carry(area_each: float) -> float:
        span = math.sqrt(p["fin_aspect_ratio"] * area_each)
        return _finned_circle_carryover(radius, radius + span)

    factor = carry(p["fin_area"])
    mw_net, zw_net = mw_body + fin_mw(S, cla), zw_body - S * cla / L**2
    cla_ll, cla_nr = 2 * math.pi * A6 / (A6 + 2), _helmbold(p["fin_aspect_ratio"])
    S_needed = area_needed(cla)
    mw_co = mw_body + factor * fin_mw(S, cla)
    zw_co = zw_body - factor * S * cla / L**2
    d_sbt = stern(V)
    return {
        "fin_lift_slope": cla,
        "Mw_fins": fin_mw(S, cla),
        "Mw_slender_body": 2 * V / L**3,
        "Mw_munk": (lamb.k2 - lamb.k1) * 2 * V / L**3,
        "Mw_jorgensen": 2 * V / L**3,  # the pointed ellipsoid: the linear term is SBT's
        "Mw_hoerner": mw_body,
        "Mw_net": mw_net,
        "Zw_net": zw_net,
        "x_ac_net": x_ac(mw_net, zw_net),
        "fin_area_needed": S_needed,
        "fin_area_increase": S_needed - S,
        "d_stern_slender_body": d_sbt,
        "d_stern_jorgensen": d_sbt,  # rho U (V - A_b (L - x_m)), x_m = L/2: the same
        "d_stern_munk": stern((lamb.k2 - lamb.k1) * V),
        "Mw_munk_1mk1": (1 - lamb.k1) * 2 * V / L**3,
        "fin_lift_slope_lifting_line": cla_ll,
        "fin_area_needed_lifting_line": area_needed(cla_ll),
        "fin_lift_slope_no_reflection": cla_nr,
        "fin_area_needed_no_reflection": area_needed(cla_nr),
        "x_ac_net_no_reflection": x_ac(mw_body + fin_mw(S, cla_nr), zw_body - S * cla_nr / L**2),
        "fin_a_over_s": radius / (radius + math.sqrt(p["fin_aspect_ratio"] * p["fin_area"])),
        "fin_carryover_factor": factor,
        "x_ac_net_carryover": x_ac(mw_co, zw_co),
        "fin_area_needed_carryover": area_needed(cla, lambda s: carry(s / p["n_fins"])),
    }


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 02 for ``tables`` (``load_data("hydro_problems")``)."""
    return {
        "P8": key_p8(tables),
        "P14": key_p14(tables),
        "P15": key_p15(tables),
        "P17": key_p17(tables),
        "P19": key_p19(tables),
    }


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _hull_unstable_modest_fin(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P14 discussion: with the flat tail the aerodynamic centre 'still lies far forward
    of the bow' (x_ac > L/2) and 'a modest tail fin' (under 2 m^2) makes it neutral."""
    L = values(t["P14"])["length"]
    p14 = k["P14"]
    return not p14["stable_flat"] and p14["x_ac_flat"] > L / 2 and 0 < p14["fin_area"] < 2.0


def _sail_an_order_larger(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P15 discussion: K_v 'an order of magnitude larger than the substitute's' (over 5),
    'about three times the side area' (2.5-3.5), lift slope and lever arm 'about twice'
    (1.5-2.5), K_v < 0 and N_v < 0 (the sail forward of the midpoint)."""
    p = k["P15"]
    return (
        p["K_v_ratio"] > 5
        and 2.5 < p["K_v_ratio_area"] < 3.5
        and 1.5 < p["K_v_ratio_lift_slope"] < 2.5
        and 1.5 < p["K_v_ratio_lever_arm"] < 2.5
        and p["K_v"] < 0
        and p["N_v"] < 0
    )


def _potential_theory_twice_hoerner(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P19 discussion: every method destabilising; potential theory 'about twice' Hoerner
    (1.6-2.4); the stern diameter 'about four fifths of the diameter' (0.7-0.9)."""
    p, q = k["P19"], values(t["P19"])
    D = q["length"] / q["L_over_D"]
    return (
        min(p["Mw_slender_body"], p["Mw_munk"], p["Mw_hoerner"]) > 0
        and 1.6 < p["Mw_slender_body"] / p["Mw_hoerner"] < 2.4
        and 0.7 < p["d_stern_slender_body"] / D < 0.9
    )


def _fins_leave_it_unstable(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P19 discussion: the fins 'leave the aerodynamic centre well forward of the midpoint'
    (over 10 % of L), the fin area needed is 'several times larger' (over 2x the fitted),
    larger without reflection, smaller with the carry-over; a/s 'about a third' (0.25-0.45),
    the carry-over factor above 1."""
    p, q = k["P19"], values(t["P19"])
    fitted = q["n_fins"] * q["fin_area"]
    return (
        p["x_ac_net"] > 0.1 * q["length"]
        and p["fin_area_needed"] > 2 * fitted
        and p["fin_area_needed_no_reflection"] > p["fin_area_needed"]
        and p["fin_area_needed_carryover"] < p["fin_area_needed"]
        and 0.25 < p["fin_a_over_s"] < 0.45
        and p["fin_carryover_factor"] > 1
    )


CLAIMS: dict[str, claims.Claim] = {
    "the tailed hull is unstable, a modest fin neutralises it": _hull_unstable_modest_fin,
    "the sail's K_v is an order above the substitute's": _sail_an_order_larger,
    "potential theory gives about twice Hoerner's M_w": _potential_theory_twice_hoerner,
    "the fitted fins leave the submarine unstable": _fins_leave_it_unstable,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
