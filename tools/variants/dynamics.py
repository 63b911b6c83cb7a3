"""Keys and claims of notebook 01_dynamics_fundamentals for any variant (instructor only).

``key(tables)`` computes every ``[P1]``, ``[P2]``, ``[P6]``, ``[P10]`` and ``[P67]`` entry
of ``data/answers.toml`` from the data tables of ``data/dynamics_problems.toml`` (as
:func:`course_lib.data.load_data` returns them, under any variant) with course_lib and
closed forms, not with the notebook's cells; P6.5's container ship is read from
``data/container_ship.toml``, which stays variant 0 in this notebook. ``CLAIMS`` are the
statements of the notebook's prose that depend on the data, each a check of the data and
the key. Not in the student wheel: a student who could call :func:`key` would read it.

Examples
--------
>>> from course_lib.data import load_data
>>> k = key(load_data("dynamics_problems"))
>>> round(k["P1"]["F_bearing"]), k["P6"]["stable"], round(k["P67"]["pitch_deg"], 4)
(219325, [True, False, False, False], -5.2639)
>>> failed_claims(load_data("dynamics_problems"), k)
[]
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from scipy.linalg import expm

from course_lib import dynamics as dyn
from course_lib import navigation as nav
from course_lib.data import load_data, values

from . import claims

STEM = "01_dynamics_fundamentals"
T10 = np.linspace(0.0, 8.0, 801)  # the notebook's t10: the sampled step response of P10.4
T_INFO = np.linspace(0.0, 20.0, 20001)  # the notebook's python-control step_info grid
SAMPLED_RTOL = 2e-3  # the rule of the sampled step_overshoot, step_peak_time


def _complex(z: np.ndarray) -> dict[str, list[float]]:
    """A complex array as the key stores it."""
    return {"re": np.real(z).tolist(), "im": np.imag(z).tolist()}


def key_p1(t: dict[str, Any]) -> dict[str, Any]:
    """``[P1]``: the bearing force m |y_G| p^2 (the centripetal force of the offset mass)."""
    p1 = values(t["P1"])
    omega = np.array([p1["rpm"] * 2 * math.pi / 60, 0.0, 0.0])
    r_g = np.array([p1["x_G"], p1["y_G"], p1["z_G"]])
    force = p1["mass"] * np.cross(omega, np.cross(omega, r_g))  # m w x (w x r_G)
    return {"F_bearing": float(np.linalg.norm(force))}


def key_p2(t: dict[str, Any]) -> dict[str, Any]:
    """``[P2]``: the track at the profile's corners (course_lib's closed form)."""
    p2 = values(t["P2"])
    prof = {k: p2[k] for k in ("psi_max", "t_up", "t_hold_end", "t_end")}
    corners = [0.0, p2["t_up"], p2["t_hold_end"], p2["t_end"]]
    X, Y = dyn.dead_reckoning_track(np.array(corners), p2["speed"], **prof)
    return {
        "X_total": float(X[-1]),
        "Y_total": float(Y[-1]),
        "X_segments": np.diff(X).tolist(),
        "Y_segments": np.diff(Y).tolist(),
    }


def cases_p6(p6: dict[str, float]) -> list[tuple[float, float, float]]:
    """P6.4's four sign cases (A, +-|B|, +-|C|), in the notebook's order."""
    return [(p6["A"], sb * p6["B_abs"], sc * p6["C_abs"]) for sb in (1, -1) for sc in (1, -1)]


def _container_ship() -> dict[str, Any]:
    """P6.5: the container ship's sway-yaw M, F (prime) from ``container_ship.toml``."""
    c = values(load_data("container_ship")["coefficients"])
    M = np.array([[c["m"] - c["Yvdot"], c["m"] * c["xG"] - c["Yrdot"]],
                  [c["m"] * c["xG"] - c["Nvdot"], c["Iz"] - c["Nrdot"]]])  # fmt: skip
    F = np.array([[c["Yv"], c["Yr"] - c["m"]], [c["Nv"], c["Nr"] - c["m"] * c["xG"]]])
    C = float(np.linalg.det(F))
    return {
        "C_ship": C,
        "straight_line_stable_ship": C > 0,
        "det_A_ship": C / float(np.linalg.det(M)),
        "eig_ship": np.sort(np.linalg.eigvals(np.linalg.solve(M, F)).real).tolist(),
        "x_cp_ship": c["Nv"] / c["Yv"],
    }


def key_p6(t: dict[str, Any]) -> dict[str, Any]:
    """``[P6]``: the vane's derivatives and damping, the four cases, the container ship."""
    p6 = values(t["P6"])
    n_th, n_thd = dyn.vane_derivatives(
        p6["rho_air"], p6["U_a"], p6["tail_area"], p6["lift_slope"], p6["tail_arm"]
    )
    A, B, C = p6["inertia"] + p6["added_inertia"], -n_thd, -n_th
    max_real, theta_T = [], []
    for a, b, c in cases_p6(p6):
        max_real.append(float(np.roots([a, b, c]).real.max()))
        m = np.array([[-b / a, -c / a], [1.0, 0.0]])  # state [theta', theta]
        theta_T.append(float((expm(m * p6["t_final"]) @ [p6["thetadot0"], p6["theta0"]])[1]))
    return {
        "N_theta_vane": n_th,
        "N_thetadot_vane": n_thd,
        "zeta_vane": B / (2 * math.sqrt(A * C)),
        "stable": [bool(min(a, b, c) > 0 or max(a, b, c) < 0) for a, b, c in cases_p6(p6)],
        "max_real_eigenvalue": max_real,
        "theta_T": theta_T,
        **_container_ship(),
    }


def key_p10(t: dict[str, Any]) -> dict[str, Any]:
    """``[P10]``: critical damping, roots, and the step and impulse peaks in closed form."""
    p10 = values(t["P10"])
    m, k, bu, bo = p10["m"], p10["k"], p10["b_under"], p10["b_over"]
    b_crit = 2 * math.sqrt(m * k)
    wn, zeta = math.sqrt(k / m), bu / b_crit
    wd = wn * math.sqrt(1 - zeta**2)
    root = math.sqrt(bo**2 - 4 * m * k)
    slow, fast = (-bo + root) / (2 * m), (-bo - root) / (2 * m)
    return {
        "b_crit": b_crit,
        "roots_under": _complex(np.array([-zeta * wn + 1j * wd, -zeta * wn - 1j * wd])),
        "roots_over": [slow, fast],
        "omega_d_under": wd,
        "step_overshoot": math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)),
        "step_peak_time": math.pi / wd,
        "impulse_peak_time_over": math.log(fast / slow) / (slow - fast),
    }


def key_p67(t: dict[str, Any]) -> dict[str, Any]:
    """``[P67]``: f_z rebuilt from |f| = g, roll and pitch, the reading rebuilt."""
    p67 = values(t["P67"])
    g, fx, fy = p67["g"], p67["f_x"], p67["f_y"]
    fz = math.sqrt(g**2 - fx**2 - fy**2)
    est = nav.roll_pitch_from_gravity([fx, fy, fz], g=g, tolerance=p67["tolerance"])
    rebuilt = nav.specific_force_at_rest(est.roll, est.pitch, g=g)
    return {
        "f_z_rebuilt": fz,
        "roll_deg": math.degrees(est.roll),
        "pitch_deg": math.degrees(est.pitch),
        "pitch_small_deg": math.degrees(fx / g),
        "magnitude": float(est.magnitude),
        "f_rebuilt": (np.asarray(rebuilt, dtype=float) + 0.0).tolist(),
    }


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 01 for ``tables`` (``load_data("dynamics_problems")``)."""
    return {
        "P1": key_p1(tables),
        "P2": key_p2(tables),
        "P6": key_p6(tables),
        "P10": key_p10(tables),
        "P67": key_p67(tables),
    }


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _force_many_weights(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P1 'What it means': the force is 'many times the rotor's weight' (over 10) and the
    rotor must be 'balanced to micrometres' (the offset of a weight-sized force, 1-100 um)."""
    p1 = values(t["P1"])
    p = p1["rpm"] * 2 * math.pi / 60
    return k["P1"]["F_bearing"] > 10 * p1["mass"] * nav.STANDARD_GRAVITY and (
        1e-6 < nav.STANDARD_GRAVITY / p**2 < 1e-4
    )


def _mostly_northward(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P2 'What it means': 'most is made good northward and less eastward' (X > Y), and
    the ramps contribute less than their path to X (the rise-time sweep is inside the
    profile: the sweep's longest rise, 200 s, ends before the hold does)."""
    p2 = values(t["P2"])
    ramp_path = p2["speed"] * p2["t_up"]
    return (
        k["P2"]["X_total"] > k["P2"]["Y_total"]
        and k["P2"]["X_segments"][0] < ramp_path
        and p2["t_hold_end"] >= 200.0
    )


def _vane_oscillates(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P6.3: the illustrative vane is stable and oscillatory (0 < zeta < 1), and the same
    tail ahead of the pivot diverges (C < 0)."""
    return 0.0 < k["P6"]["zeta_vane"] < 1.0 and k["P6"]["N_theta_vane"] < 0


def _four_regimes(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P6.4 'What it means': only B, C > 0 decays (the simulation's late |theta| under 5 %
    of theta(0)); C < 0 diverges monotonically; B < 0 with C > 0 oscillates with growing
    amplitude (complex roots: B^2 < 4 A C)."""
    p6 = values(t["P6"])
    a, b, c = cases_p6(p6)[0]
    regimes = [dyn.classify_second_order(*abc).regime for abc in cases_p6(p6)]
    late = np.abs(dyn.second_order_free(
        np.linspace(p6["t_final"] - 1.0, p6["t_final"], 101), a, b, c, p6["theta0"], p6["thetadot0"]
    )).max()  # fmt: skip
    return (
        regimes == ["stable oscillatory", "divergent", "oscillatory growth", "divergent"]
        and late < 0.05 * p6["theta0"]
    )


def _light_and_heavy_damping(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P10: b_under is sub-critical with a large overshoot ('light damping means overshoot
    and ringing', zeta < 0.6), b_over super-critical with roots far apart (zeta > 1.5); the
    slider's omega_n = 1 rad/s is not P10's own."""
    p10 = values(t["P10"])
    b_crit, wn = k["P10"]["b_crit"], math.sqrt(p10["k"] / p10["m"])
    return (
        p10["b_under"] / b_crit < 0.6
        and p10["b_over"] / b_crit > 1.5
        and not math.isclose(wn, 1.0, rel_tol=1e-3)
    )


def _sampled_peaks_within_rule(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P10.4-P10.5: the sampled step peaks (the notebook's 10 ms grid over 8 s, and
    python-control's step_info on 1 ms over 20 s) meet the 0.2 % rule of the key;
    tests/key/test_01_variants.py checks this against step_info itself."""
    p10 = values(t["P10"])
    m, b, kk = p10["m"], p10["b_under"], p10["k"]
    os_key, tp_key = k["P10"]["step_overshoot"], k["P10"]["step_peak_time"]
    sampled = dyn.second_order_step(T10, m, b, kk).max() * kk - 1
    # what python-control's step_info reads off its exact samples: the largest sample
    # and its time (the closed-form step at the same samples; step_info itself costs 0.8 s)
    fine = dyn.second_order_step(T_INFO, m, b, kk)
    return (
        abs(sampled - os_key) <= SAMPLED_RTOL * os_key
        and abs(fine.max() * kk - 1 - os_key) <= SAMPLED_RTOL * os_key
        and abs(T_INFO[np.argmax(fine)] - tp_key) <= SAMPLED_RTOL * tp_key
    )


def _nose_down_and_braking_passes(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P67: the reading is 'nose-down by a few degrees' (1-10 deg), and a level vehicle
    braking at |f_x| passes the magnitude check (so the check cannot tell them apart)."""
    p67 = values(t["P67"])
    braking = nav.roll_pitch_from_gravity(
        [p67["f_x"], 0.0, p67["g"]], g=p67["g"], tolerance=p67["tolerance"]
    )
    return -10.0 < k["P67"]["pitch_deg"] < -1.0 and bool(braking.plausible)


CLAIMS: dict[str, claims.Claim] = {
    "the imbalance force is many weights, balance to micrometres": _force_many_weights,
    "the track is made good mostly northward": _mostly_northward,
    "the vane is stable and oscillatory, ahead it diverges": _vane_oscillates,
    "the four sign cases are the four regimes": _four_regimes,
    "b_under is light, b_over heavy damping": _light_and_heavy_damping,
    "the sampled step peaks meet the 0.2 % rule": _sampled_peaks_within_rule,
    "nose down a few degrees, braking passes the check": _nose_down_and_braking_passes,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
