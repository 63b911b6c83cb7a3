"""Keys and claims of notebook 03_submarine_pitch for any variant of its given data
(instructor only).

``key(tables)`` computes every ``[P11]``, ``[P13]`` and ``[P23]`` entry of
``data/answers.toml`` from the data tables of ``data/dsrv.toml`` (as
:func:`course_lib.data.load_data` returns them, under any variant; the DSRV's speed ``U``
and length ``L`` vary) and of ``data/submarine_roll.toml`` (variant 0, read here), with
``course_lib.submarine``, numpy, scipy and python-control, independently of the notebook's
cells. ``CLAIMS`` are the statements of the notebook's prose that depend on the data, each
a check of the data and the key. Not in the student wheel: a student who could call
:func:`key` on their variant would read it.

Examples
--------
The key of variant 0 is ``data/answers.toml`` (tests/key/test_03_variants.py checks
every entry, and every claim; :func:`key_p23` integrates the saturated loop, tens of
seconds, so the examples show the closed forms):

>>> from course_lib.answers import expected
>>> from course_lib.data import load_data
>>> k13 = key_p13(load_data("dsrv"))
>>> [bool(np.allclose(k13[n], expected("P13", n), rtol=1e-9)) for n in ("BG", "Mw_critical")]
[True, True]
>>> k13["surge_decouples"], key_p11()["statically_unstable"]
(True, True)
"""

from __future__ import annotations

import functools
import math
from typing import Any

import control as ct
import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

from course_lib import submarine as sub
from course_lib.data import load_data, values

from . import claims

STEM = "03_submarine_pitch"
G_ACC = 9.81  # m/s^2, the notebook's gravity
# the notebook's own choices (code, not data): P11.3, P23.3 and the saturation study
FIN_STALL, PHI_DIST = math.radians(15.0), math.radians(2.0)
POLES_BASE = np.array([-0.95 + 0.31j, -0.95 - 0.31j, -0.59 + 0.81j, -0.59 - 0.81j])
X0 = np.array([0.1, 0.01, math.radians(3.0), 1.0])  # w m/s, q rad/s, theta rad, z m
G_SWEEP = np.array([0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0])
FIN_LIMIT = math.radians(25.0)
T_SAT = 600.0  # s, length of a saturated run; its amplitude is read over the last 100 s
RECOVERED = 1e-6  # m: a depth amplitude below it is a recovery (the key stores 0)


def _complex(z: Any) -> dict[str, list[float]]:
    """A complex array as the key stores it (``{re, im}``, as in ``answers.toml``)."""
    z = np.asarray(z, dtype=complex)
    return {"re": z.real.tolist(), "im": z.imag.tolist()}


def sorted_eigs(v: Any) -> np.ndarray:
    """Eigenvalues in the notebook's order: by real part (9 decimals), then imaginary part,
    round-off zeros (below 1e-12) cleaned."""
    v = np.asarray(v, dtype=complex)
    v = np.where(abs(v.real) < 1e-12, 0.0, v.real) + 1j * np.where(abs(v.imag) < 1e-12, 0.0, v.imag)
    return np.array(sorted(v, key=lambda z: (round(z.real, 9), z.imag)))


def operating_point(tables: dict[str, Any]) -> tuple[float, float]:
    """The DSRV's speed U (m/s) and length L (m)."""
    op = values(tables["operating_point"])
    return float(op["U"]), float(op["L"])


def coefficients(tables: dict[str, Any], speed: float | None = None) -> dict[str, float]:
    """The nondimensional coefficients with ``M_theta = M_theta_U2 / speed**2`` (at U)."""
    coef = values(tables["coefficients"])
    speed = operating_point(tables)[0] if speed is None else speed
    return {**coef, "M_theta": coef["M_theta_U2"] / speed**2}


def models(tables: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A, B`` (nondimensional, B of shape (4, 1)) and ``A_d, B_d`` (dimensional)."""
    U, L = operating_point(tables)
    A, B = sub.pitch_heave_from_mapping(coefficients(tables))
    B = np.reshape(B, (4, 1))
    A_d, B_d = sub.to_dimensional(A, B, U, L)
    return A, B, A_d, B_d


def key_p11() -> dict[str, Any]:
    """The ``[P11]`` key, from ``data/submarine_roll.toml`` (the same for every variant)."""
    roll = values(load_data("submarine_roll")["roll"])
    tonne_force = 1000.0 * G_ACC
    stiff = sub.roll_restoring_stiffness(roll["weight"] * tonne_force, roll["g_above_b"])
    K_ref = roll["K_delta"] * tonne_force * 180.0 / math.pi  # N m per rad of fin

    def k_min(speed: float) -> float:
        K_d = sub.fin_derivative_at_speed(K_ref, roll["U_ref"], speed)
        return float(sub.roll_gain_range(stiff, K_d)[0])

    k5, k_low = k_min(roll["U_ref"]), k_min(roll["U_low"])
    return {
        "statically_unstable": bool(stiff < 0),
        "k_min_5": k5,
        "k_min_2p5": k_low,
        "k_min_ratio": k_low / k5,
        "U_stall": roll["U_ref"] * math.sqrt(k5 * PHI_DIST / FIN_STALL),
    }


def char_poly_wqtheta(c: dict[str, float]) -> np.ndarray:
    """a3..a0 of det(s M3 - F3) for [w', q', theta]: det(M3) times the monic charpoly."""
    A, _ = sub.pitch_heave_from_mapping(c)
    m11, m12 = c["m"] - c["Z_wdot"], -(c["m"] * c["x_G"] + c["Z_qdot"])
    m21, m22 = -(c["m"] * c["x_G"] + c["M_wdot"]), c["I_y"] - c["M_qdot"]
    return (m11 * m22 - m12 * m21) * np.real(np.poly(A[:3, :3]))


def key_p13(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P13]`` key: the DSRV's pitch cubic, its Routh bounds, M'_w critical, BG."""
    U, _ = operating_point(tables)
    c = coefficients(tables)
    a = char_poly_wqtheta(c)

    def a1(Mth: float) -> float:
        return float(char_poly_wqtheta({**c, "M_theta": Mth})[2])

    def hurwitz(Mth: float) -> float:
        p = char_poly_wqtheta({**c, "M_theta": Mth})
        return float(p[1] * p[2] - p[0] * p[3])

    # both are affine in M'_theta (it enters F once): the root of the line through 0 and 1
    bound_a1 = -a1(0.0) / (a1(1.0) - a1(0.0))
    bound_hurwitz = -hurwitz(0.0) / (hurwitz(1.0) - hurwitz(0.0))
    depth = np.roots(np.polymul(a, [1.0, 0.0]))  # the four-state polynomial, s times a
    return {
        "surge_decouples": True,  # the only link is m z_G, zero with the origin level with G
        "pitch_stable_open_loop": bool(np.all(a > 0) and a[1] * a[2] > a[0] * a[3]),
        "char_poly_wqtheta": a.tolist(),
        "Mtheta_bound_a1": bound_a1,
        "Mtheta_bound_hurwitz": bound_hurwitz,
        "Mw_critical": c["Z_w"] * (c["M_q"] - c["m"] * c["x_G"]) / (c["Z_q"] + c["m"]),
        "BG": sub.hydrostatic_BG(c["M_theta"], c["m"], U, G_ACC),
        "depth_eigenvalue": float(depth[np.argmin(abs(depth))].real),
        "depth_stable_open_loop": bool(np.all(depth.real < 0)),
    }


def closed_loop(g: float, A_d: np.ndarray, B_d: np.ndarray, n: int = 4001) -> tuple:
    """(t, x (4, n), delta (n,)) of the linear closed loop under placement at g POLES_BASE,
    from X0 over 40/g s, by the matrix exponential of one step, repeated."""
    K = ct.place(A_d, B_d, g * POLES_BASE)
    t = np.linspace(0.0, 40.0 / g, n)
    step = expm((A_d - B_d @ K) * (t[1] - t[0]))
    x = np.empty((4, n))
    x[:, 0] = X0
    for i in range(1, n):
        x[:, i] = step @ x[:, i - 1]
    return t, x, -(K @ x).ravel()


def peak_and_settling(g: float, A_d: np.ndarray, B_d: np.ndarray) -> tuple[float, float]:
    """Peak |delta| (rad) and the 2 % settling time of z (s) from X0, for pole scale g."""
    t, x, fin = closed_loop(g, A_d, B_d)
    return float(np.max(abs(fin))), sub.settling_time(t, x[3])


def saturated_run(g: float, A_d: np.ndarray, B_d: np.ndarray, t_end: float = T_SAT) -> Any:
    """The closed loop with the planes clipped at FIN_LIMIT, from X0, with the upward zero
    crossings of z as events (LSODA, dense: the notebook's RK45 run to about 1e-8)."""
    minus_K = -ct.place(A_d, B_d, g * POLES_BASE).ravel()
    b = B_d[:, 0]

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return A_d @ x + b * min(max(float(minus_K @ x), -FIN_LIMIT), FIN_LIMIT)

    def up(_t: float, x: np.ndarray) -> float:
        return float(x[3])

    up.direction = 1.0  # type: ignore[attr-defined]
    options: dict[str, Any] = dict(method="LSODA", rtol=1e-10, atol=1e-12, dense_output=True)
    return solve_ivp(rhs, (0.0, t_end), X0, events=up, **options)


def key_p23(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P23]`` key: matrices, open loop, step, reversal, placement, the g sweep and
    the saturated planes."""
    U, L = operating_point(tables)
    c = coefficients(tables)
    A, B, A_d, B_d = models(tables)
    eig = sorted_eigs(np.linalg.eigvals(A))
    nonzero = abs(eig) > 1e-9
    ss3 = -np.linalg.solve(A_d[:3, :3], B_d[:3, 0])  # steady w, q, theta per rad of plane
    coef = values(tables["coefficients"])
    U2_rev = (
        coef["M_theta_U2"]
        * coef["Z_delta"]
        / (coef["M_delta"] * coef["Z_w"] - coef["M_w"] * coef["Z_delta"])
    )  # steady state Z_w w + Z_d d = 0, M_w w + M_th th + M_d d = 0, th = w', climb 0
    K_d = ct.place(A_d, B_d, POLES_BASE)
    sweep = [peak_and_settling(g, A_d, B_d) for g in G_SWEEP]

    def over_limit(g: float) -> float:
        return peak_and_settling(g, A_d, B_d)[0] - FIN_LIMIT

    # nan if the limit is not reached inside (0.1, 1), where the notebook searches (a claim)
    bracketed = over_limit(0.1) < 0 < over_limit(1.0)
    g_limit = brentq(over_limit, 0.1, 1.0, xtol=1e-10) if bracketed else math.nan
    tail = np.linspace(T_SAT - 100.0, T_SAT, 20001)
    runs = {float(g): saturated_run(float(g), A_d, B_d) for g in G_SWEEP}
    amps = [float(np.max(abs(runs[float(g)].sol(tail)[3]))) for g in G_SWEEP]
    ups = runs[1.0].t_events[0]
    ups = ups[ups > T_SAT - 100.0]
    return {
        "A": A.tolist(),
        "B": B.ravel().tolist(),
        "eig_open_loop": _complex(eig),
        "C_h": sub.vertical_stability_parameter(c),
        "open_loop_asymptotically_stable": bool(np.all(eig.real < 0)),
        "pitch_heave_modes_stable": bool(np.all(eig[nonzero].real < 0)),
        "step_steady_w": float(ss3[0]),
        "step_steady_theta": float(ss3[2]),
        "step_climb_rate": float(A_d[3, :3] @ ss3),
        "reversal_speed": math.sqrt(U2_rev),
        "K_dimensional": K_d.ravel().tolist(),
        "K_nondimensional": sub.nondimensional_gain(K_d, U, L).ravel().tolist(),
        "closed_loop_poles": _complex(sorted_eigs(np.linalg.eigvals(A_d - B_d @ K_d))),
        "peak_fin_g1": sweep[8][0],
        "settling_time_g1": sweep[8][1],
        "g_sweep": G_SWEEP.tolist(),
        "peak_fin_sweep": [p for p, _ in sweep],
        "settling_sweep": [s for _, s in sweep],
        "g_fin_limit": float(g_limit),
        "saturated_depth_amplitude_sweep": [a if a >= RECOVERED else 0.0 for a in amps],
        "limit_cycle_period_g1": float(np.mean(np.diff(ups))) if ups.size > 1 else math.nan,
    }


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 03 for the data ``tables`` (``load_data("dsrv")``)."""
    return {"P11": key_p11(), "P13": key_p13(tables), "P23": key_p23(tables)}


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _reversal_just_above(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P23.2 and the discussion: the DSRV 'sits just below its stern-plane reversal speed':
    a plane step pitches the nose down (theta_ss < 0) and yet the vehicle rises (dz/dt > 0)."""
    U, _ = operating_point(t)
    p = k["P23"]
    return 0.7 < U / p["reversal_speed"] < 1.0 and (
        p["step_steady_theta"] < 0 < p["step_climb_rate"]
    )


def _modes(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P23.1: 'an oscillatory pitch/heave pair and a real heave mode' in the left
    half-plane, and one zero eigenvalue (the depth integrator); pitch is stable (P13)."""
    eig = np.asarray(k["P23"]["eig_open_loop"]["re"]) + 1j * np.asarray(
        k["P23"]["eig_open_loop"]["im"]
    )
    pair = eig[abs(eig.imag) > 1e-9]
    real = eig[(abs(eig.imag) <= 1e-9) & (abs(eig) > 1e-9)]
    zero = eig[abs(eig) <= 1e-9]
    shape = (pair.size, real.size, zero.size) == (2, 1, 1)
    return (
        shape
        and bool(np.all(pair.real < 0) and np.all(real < 0))
        and bool(k["P13"]["pitch_stable_open_loop"] and k["P23"]["C_h"] > 0)
    )


def _poles_faster_than_the_vehicle(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """Discussion: 'the requested poles, of order 1 rad/s, are faster than the vehicle's own
    modes': every open-loop eigenvalue (1/s) is under 2/3 of the smallest requested pole."""
    U, L = operating_point(t)
    eig = (np.asarray(k["P23"]["eig_open_loop"]["re"]) + 1j * np.asarray(
        k["P23"]["eig_open_loop"]["im"]
    )) * U / L  # fmt: skip
    return bool(np.max(abs(eig)) < 2 / 3 * np.min(abs(POLES_BASE)))


def _fin_far_beyond_range(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """Discussion: at g = 1 'plane angles far beyond any hydroplane's range' (over four
    times the 25 deg limit), and MSS's L = 5 m asks for 'much' less (under a tenth)."""
    _, _, A_d, B_d = models(t)
    U, _ = operating_point(t)
    mss = values(t["mss"])
    A_m, B_m = sub.pitch_heave_from_mapping({**coefficients(t), "Z_delta": mss["Z_delta"]})
    A_md, B_md = sub.to_dimensional(A_m, np.reshape(B_m, (4, 1)), U, mss["L"])
    peak_mss = peak_and_settling(1.0, A_md, B_md)[0]
    peak = k["P23"]["peak_fin_g1"]
    return peak > 4 * FIN_LIMIT and peak_mss < peak / 10


def _limit_cycle_at_g1_and_faster(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """Saturation: 'the g = 1 design (and the faster ones) falls into a sustained bang-bang
    oscillation ... while the slower designs of the sweep still recover'."""
    amps = np.asarray(k["P23"]["saturated_depth_amplitude_sweep"])
    fast = G_SWEEP >= 1.0
    return bool(np.all(amps[fast] > 0.01) and np.all(amps[~fast] == 0.0)) and math.isfinite(
        k["P23"]["limit_cycle_period_g1"]
    )


def _price_of_speed(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """Discussion: 'settling time about proportional to 1/g' (g t_s within 30 % of its
    median), the fin demand falls steeply with g (it grows with g from g = 0.2 on), 'about
    proportional to g^4 at large g' (peak(2)/peak(1) within [0.6, 1.6] x 16) and 'levelling
    off at small g' (peak(0.15)/peak(0.1) under 1.5^4 / 2), and the 25 deg fin limit is
    reached between g = 0.1 and 1 (where P23.3 searches for it)."""
    p = k["P23"]
    gt = G_SWEEP * np.asarray(p["settling_sweep"])
    peaks = np.asarray(p["peak_fin_sweep"])
    return (
        bool(np.all(abs(gt / np.median(gt) - 1) < 0.3))
        and bool(np.all(np.diff(peaks[2:]) > 0))
        and 0.6 * 16 < peaks[-1] / peaks[-3] < 1.6 * 16
        and peaks[1] / peaks[0] < 1.5**4 / 2
        and 0.1 < p["g_fin_limit"] < 1.0
    )


CLAIMS: dict[str, claims.Claim] = {
    "just below the reversal speed: nose down, yet it rises": _reversal_just_above,
    "an oscillatory pair, a real heave mode and the depth integrator": _modes,
    "the requested poles are faster than the vehicle's modes": _poles_faster_than_the_vehicle,
    "plane angles far beyond range at g = 1 (MSS's L much less)": _fin_far_beyond_range,
    "a limit cycle at g >= 1, recovery below": _limit_cycle_at_g1_and_faster,
    "settling ~ 1/g, fin demand ~ g^4, the 25 deg limit inside (0.1, 1)": _price_of_speed,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
