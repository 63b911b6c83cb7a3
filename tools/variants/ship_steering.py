"""Keys and claims of notebook 05_ship_steering for any variant of its data (instructor only).

``key(tables)`` computes every ``[P12]``, ``[P22]`` and ``[P26]`` entry of
``data/answers.toml`` from the data tables of ``data/container_ship.toml`` (as
:func:`course_lib.data.load_data` returns them, under any variant), with
``course_lib.steering`` and state-space routes of ``tests/key/test_05_ship_steering.py``
(eigenvalues of the closed loop, Hurwitz determinants, a quasi-static spiral trial);
``CLAIMS`` are the statements of the notebook's prose that depend on the data, each a
check of the data and the key. What varies: the ship's length and speed (the real time
scale), the autopilot's derivative and integral times and loopshaping crossover, and the
illustration ships of P12. The printed model ``A``, ``B`` and the coefficient list stay
variant 0: the notebook's section 1 shows that the list reproduces the printed two-digit
matrices, which a varied list would not, and notebook 01 reads the same list.

Examples
--------
>>> from course_lib.data import load_data
>>> k = key(load_data("container_ship"))
>>> round(k["P26"]["kp"], 4), k["P12"]["trial_points_against_rudder"]
(1.5308, 12)
>>> failed_claims(load_data("container_ship"), k)
[]
"""

from __future__ import annotations

import copy
import functools
import math
import warnings
from typing import Any

import control as ct
import numpy as np
from scipy.optimize import brentq, minimize_scalar

from course_lib import steering
from course_lib.data import values

from . import claims

STEM = "05_ship_steering"
ZEROS_PROPOSED = (0.02, 0.1)  # the notebook's design choices (code, not data)
ZEROS_FAST = (0.1, 0.3)
T_STEP = np.linspace(0.0, 40.0, 20001)  # 10x the notebook's step grid
KP_SCAN = np.linspace(0.05, 20.0, 400)  # the notebook's scan of P26.1a
KP_SLIDER = (0.05, 3.0)  # the explorer's kp slider (cells of section 6)
TRIAL = np.linspace(0.6, -0.6, 61)  # the rudder angles of P12.2's trial (one sweep)


def printed_model(tables: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The printed ``A`` (2x2) and ``B`` (2x1) of P22 and P26."""
    printed = values(tables["printed_model"])
    return np.array(printed["A"], dtype=float), np.array(printed["B"], dtype=float).reshape(2, 1)


def heading_state_space(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x = [v, r, psi]`` with ``psi' = r``: the heading plant's ``(A_h, B_h)``."""
    Ah = np.zeros((3, 3))
    Ah[:2, :2] = A
    Ah[2, 1] = 1.0
    return Ah, np.vstack([B, [[0.0]]])


def pid_closed_loop(A: np.ndarray, B: np.ndarray, kp: float, tau_d: float, tau_i: float):
    """The closed loop of the heading plant and the ideal PID as ``(A_cl, B_cl, C_cl)``
    (states ``[v, r, psi, xi]``, ``xi' = psi_ref - psi``; its step needs the impulse of
    the derivative on the reference, see :func:`step_overshoot_and_settling`)."""
    Ah, Bh = heading_state_space(A, B)
    K = np.array([[0.0, kp * tau_d, kp, -kp / tau_i]])
    Acl = np.zeros((4, 4))
    Acl[:3, :3] = Ah
    Acl[3, 2] = -1.0
    Acl[:3, :] -= Bh @ K
    Bcl = np.zeros((4, 1))
    Bcl[:3] += Bh * kp
    Bcl[3, 0] = 1.0
    return Acl, Bcl, np.array([[0.0, 0.0, 1.0, 0.0]])


def hurwitz_min(poly: np.ndarray) -> float:
    """The smallest leading principal minor of the Hurwitz matrix of ``poly`` (highest
    power first): all minors are positive, this one too, iff ``poly`` is stable.

    Examples
    --------
    >>> hurwitz_min([1.0, 3.0, 3.0, 1.0]) > 0, hurwitz_min([1.0, 1.0, 1.0, 2.0]) > 0
    (True, False)
    """
    a = np.asarray(poly, float) / poly[0]
    n = len(a) - 1
    H = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            k = 2 * (j + 1) - (i + 1)
            if 0 <= k <= n:
                H[i, j] = a[k]
    return float(min(np.linalg.det(H[:m, :m]) for m in range(1, n + 1)))


def hurwitz_stable(poly: np.ndarray) -> bool:
    """All leading principal minors of the Hurwitz matrix positive (a stable polynomial)."""
    return hurwitz_min(poly) > 0


def critical_gain(A: np.ndarray, B: np.ndarray, zero_pair: tuple[float, float]) -> float:
    """Largest gain below which ``P k (s+a)(s+b)/s`` is unstable (0: stable for every k),
    from the Hurwitz test of its characteristic polynomial (scan, then ``brentq`` on the
    largest real part of its roots)."""
    f = steering.rate_transfer_factors(A, B)
    den = np.poly([0.0, 0.0, -f.p1, -f.p2])
    num = f.K * np.poly([-f.z1, -zero_pair[0], -zero_pair[1]])
    char = lambda k: np.polyadd(den, k * num)
    ks = np.logspace(-5, 3, 400)
    unstable = np.array([not hurwitz_stable(char(k)) for k in ks])
    if not unstable.any():
        return 0.0
    i = np.flatnonzero(unstable)[-1]
    worst = lambda k: float(np.max(np.roots(char(k)).real))
    return float(brentq(worst, ks[i], ks[i + 1], xtol=1e-14))


def key_p22(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P22]`` key: the factors of ``r'/delta``, the heading plant, critical gains."""
    A, B = printed_model(tables)
    return copy.deepcopy(_key_p22(tuple(A.ravel()), tuple(B.ravel())))


@functools.lru_cache(maxsize=16)  # the printed model does not vary: computed once
def _key_p22(A_flat: tuple[float, ...], B_flat: tuple[float, ...]) -> dict[str, Any]:
    A, B = np.reshape(A_flat, (2, 2)), np.reshape(B_flat, (2, 1))
    f = steering.rate_transfer_factors(A, B)
    Ah, _ = heading_state_space(A, B)
    eig = np.sort(np.linalg.eigvals(A).real)
    return {
        "K": float(f.K),
        "z1": float(f.z1),
        "p1": float(-eig[1]),
        "p2": float(-eig[0]),
        "poles_stable": bool(np.all(np.linalg.eigvals(A).real < 0)),
        "k_crit_proposed_zeros": critical_gain(A, B, ZEROS_PROPOSED),
        "k_crit_fast_zeros": critical_gain(A, B, ZEROS_FAST),
        "heading_poles": np.sort(np.linalg.eigvals(Ah).real).tolist(),
        "heading_zeros": [float(-f.z1)],
    }


def _sector(tables: dict[str, Any]) -> tuple[float, float, float]:
    pilot = values(tables["autopilot"])
    return pilot["wn_min"], pilot["wn_max"], pilot["zeta_min"]


def _design(
    A: tuple[float, ...], B: tuple[float, ...], td: float, ti: float, sector: tuple
) -> tuple[float, float, float] | None:
    """``(kp_lo, kp_hi, kp)``: the sector's gain interval and the gain farthest inside
    it, or ``None`` if no gain meets the sector."""
    P = steering.heading_transfer_function(np.reshape(A, (2, 2)), np.reshape(B, (2, 1)))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", steering.SectorSearchWarning)
            lo, hi = steering.sector_gain_interval(P, td, ti, sector)
    except (ValueError, steering.SectorSearchWarning):
        return None
    best = minimize_scalar(
        lambda k: -steering.sector_excess(P, td, ti, k, sector),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-10},
    )
    return float(lo), float(hi), float(best.x)


def step_overshoot_and_settling(Acl: np.ndarray, Bcl: np.ndarray, Ccl: np.ndarray, x0):
    """Overshoot (%) and 2 % settling time of the closed loop's unit step, exactly: the
    state-space step response from ``x(0+) = x0`` by the matrix exponential on
    :data:`T_STEP` (``x(t) = e^{At}(x0 + A^-1 B) - A^-1 B``)."""
    xs = -np.linalg.solve(Acl, Bcl[:, 0])  # the steady state
    lam, V = np.linalg.eig(Acl)
    c = np.linalg.solve(V, x0 - xs)
    y = (Ccl @ V @ (c[:, None] * np.exp(np.outer(lam, T_STEP)))).real.ravel() + Ccl @ xs
    outside = np.flatnonzero(np.abs(y - 1) > 0.02)
    return float((y.max() - 1) * 100), float(T_STEP[outside[-1] + 1])


_NO_DESIGN: dict[str, Any] = {  # the P26 key of a variant whose sector no gain meets
    name: math.nan
    for name in ("kp_min_sector", "kp_max_sector", "kp", "pid_overshoot_percent",
                 "pid_settling_time", "gain_margin", "phase_margin_deg", "crossover_frequency")
} | {"slow_in_sector": False, "nyquist_encirclements": -1}  # fmt: skip


def key_p26(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P26]`` key: the coefficient model, the root-locus PID and its loop, the
    loopshaping controller, its PID equivalent and the real-time gains."""
    A, B = printed_model(tables)
    pilot, ship = values(tables["autopilot"]), values(tables["ship"])
    A_c, B_c = steering.sway_yaw_matrices(**values(tables["coefficients"]))
    built = {"A_from_coefficients": np.asarray(A_c).tolist(),
             "B_from_coefficients": np.ravel(B_c).tolist()}  # fmt: skip
    try:
        loop = pid_loop_key(tables)
    except ValueError:  # no gain meets the sector
        return {**_NO_DESIGN, **built}
    f = steering.rate_transfer_factors(A, B)
    k_equiv = pilot["wc"] / (f.K * f.z1)  # C = k_equiv (s + p1)(s + p2) / s
    kp_equiv = k_equiv * (f.p1 + f.p2)
    kp, td, ti = loop["kp"], pilot["tau_d"], pilot["tau_i"]
    gains = steering.dimensional_pid_gains(kp, td, ti, ship["L"], ship["U"])
    return {
        **built,
        **loop,
        "loopshaping_C_zeros": np.sort(np.linalg.eigvals(A).real).tolist(),
        "loopshaping_C_poles": [float(-f.z1)],
        "loopshaping_phase_margin_deg": 90.0,  # L = wc/s: -90 deg at every frequency
        "pid_equivalent_of_loopshaping": [
            kp_equiv,
            k_equiv / kp_equiv,
            kp_equiv / (k_equiv * f.p1 * f.p2),
        ],
        "dimensional_gains": [gains["Kp"], gains["Ki"], gains["Kd"]],
    }


def pid_loop_key(tables: dict[str, Any]) -> dict[str, Any]:
    """The entries of P26.1-P26.3: the gain interval, the design gain, its slow poles,
    its step and its loop's Nyquist count and margins (ValueError if no gain meets the
    sector). They depend only on the plant, the PID times and the sector: cached."""
    A, B = printed_model(tables)
    pilot = values(tables["autopilot"])
    flat = (tuple(A.ravel()), tuple(B.ravel()))
    loop = _pid_loop(*flat, pilot["tau_d"], pilot["tau_i"], _sector(tables))
    if loop is None:
        raise ValueError(f"no gain meets the sector with tau_d, tau_i = {pilot['tau_d']}, "
                         f"{pilot['tau_i']}")  # fmt: skip
    return copy.deepcopy(dict(loop))


@functools.lru_cache(maxsize=256)  # a few dozen (tau_d, tau_i) pairs: sampling is cheap
def _pid_loop(
    A_flat: tuple[float, ...], B_flat: tuple[float, ...], td: float, ti: float, sector: tuple
) -> tuple[tuple[str, Any], ...] | None:
    A, B = np.reshape(A_flat, (2, 2)), np.reshape(B_flat, (2, 1))
    design = _design(A_flat, B_flat, td, ti, sector)
    if design is None:
        return None
    lo, hi, kp = design
    Acl, Bcl, Ccl = pid_closed_loop(A, B, kp, td, ti)
    slow = np.sort_complex(steering.slow_poles(np.linalg.eigvals(Acl), 3))
    x0 = np.zeros(4)
    x0[:3] = (heading_state_space(A, B)[1] * kp * td).ravel()  # the derivative's impulse
    overshoot, settling = step_overshoot_and_settling(Acl, Bcl, Ccl, x0)
    loop = steering.heading_transfer_function(A, B) * steering.pid_controller(kp, td, ti)
    gm, pm, _, _, wgc, _ = ct.stability_margins(loop)
    return tuple({
        "kp_min_sector": lo,
        "kp_max_sector": hi,
        "kp": kp,
        "slow_poles": {"re": slow.real.tolist(), "im": slow.imag.tolist()},
        "slow_in_sector": bool(steering.sector_check(slow, sector)[0]),
        "pid_overshoot_percent": overshoot,
        "pid_settling_time": settling,
        "nyquist_encirclements": int(np.sum(np.linalg.eigvals(Acl).real > 0)),  # Z - P, P = 0
        "gain_margin": float(gm),
        "phase_margin_deg": float(pm),
        "crossover_frequency": float(wgc),
    }.items())  # fmt: skip


def quasi_static_trial(curve: steering.SpiralCurve) -> tuple[np.ndarray, np.ndarray]:
    """The spiral trial of P12.2 (+0.6 -> -0.6 -> +0.6 rad in steps of 0.02), quasi-static:
    at each rudder angle the ship settles on the stable steady turn of the branch it was
    on (the root of ``n3 r^3 + n1 r = K delta`` with ``n1 + 3 n3 r^2 > 0`` and the sign of
    the previous rate), or jumps to the only stable one left."""
    sweep = np.concatenate([TRIAL, TRIAL[::-1][1:]])
    r_prev, rates = 1.0, []
    for d in sweep:
        roots = np.roots([curve.n3, 0.0, curve.n1, -curve.K * d])
        real = roots[np.abs(roots.imag) < 1e-9].real
        stable = real[curve.n1 + 3 * curve.n3 * real**2 > 0]
        same = stable[np.sign(stable) == np.sign(r_prev)]
        r_prev = float(same[0] if same.size else stable[0])
        rates.append(r_prev)
    return sweep, np.array(rates)


def unstable_ship(tables: dict[str, Any]) -> steering.SpiralCurve:
    """The unstable illustration ship of P12."""
    sp = values(tables["spiral"])
    return steering.SpiralCurve(K=sp["K"], n1=sp["n1_unstable"], n3=sp["n3"], T=sp["T"])


def key_p12(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P12]`` key: the unstable ship's zero crossing, fold and loop, and the trial."""
    c = unstable_ship(tables)
    crossings = np.roots([c.n3, 0.0, c.n1, 0.0]).real  # delta(r) = 0
    r_fold = math.sqrt(-c.n1 / (3 * c.n3))  # d delta / dr = 0
    d, r = quasi_static_trial(c)
    return {
        "r_against_rudder": float(crossings.max()),
        "delta_loop_half_width": float(-c.rudder(np.array([r_fold]))[0]),
        "r_fold": r_fold,
        "trial_points_against_rudder": int(np.sum(np.sign(d) * np.sign(r) < 0)),
        "trial_points_on_unstable_branch": int(np.sum(np.abs(r) < r_fold)),
    }


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 05 for the data ``tables`` (``load_data("container_ship")``)."""
    return {"P12": key_p12(tables), "P22": key_p22(tables), "P26": key_p26(tables)}


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _reading_reproduces_printed(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§1: the coefficient reading reproduces the printed A and B to their two digits, and
    its slow eigenvalue is (by a hair) positive while the printed A is stable."""
    A, B = printed_model(t)
    A_c, B_c = np.array(k["P26"]["A_from_coefficients"]), np.array(k["P26"]["B_from_coefficients"])
    close = np.all(np.abs(A_c - A) < 0.03) and np.all(np.abs(B_c - B.ravel()) < 0.03)
    return bool(close and np.max(np.linalg.eigvals(A_c).real) > 0 > -k["P22"]["p1"])


def _just_stable_with_a_slow_pole(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§2, §8: both poles real and negative, the slow one two orders of magnitude slower,
    and the zero between them."""
    p1, p2, z1 = k["P22"]["p1"], k["P22"]["p2"], k["P22"]["z1"]
    return bool(k["P22"]["poles_stable"] and 50 < p2 / p1 < 500 and p1 < z1 < p2)


def _proposed_zeros_stable_fast_conditional(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P22.2: the proposed zeros are stable for every gain; the faster pair leaves a band
    of low gains unstable (a conditionally stable design)."""
    return k["P22"]["k_crit_proposed_zeros"] == 0.0 and k["P22"]["k_crit_fast_zeros"] > 0.0


def _sector_met_over_a_band(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P26.1, §8: 'the root-locus PID meets the sector over a band of gains' (at least three
    gains of the notebook's scan lie in it, so its brentq brackets exist), the design gain
    inside it and in the slow poles' sector."""
    lo, hi, kp = k["P26"]["kp_min_sector"], k["P26"]["kp_max_sector"], k["P26"]["kp"]
    n_scan = int(np.sum((KP_SCAN >= lo) & (KP_SCAN <= hi)))
    return bool(n_scan >= 3 and lo > KP_SCAN[0] and lo < kp < hi and k["P26"]["slow_in_sector"])


def _gain_on_the_explorer_slider(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6: the explorer's kp slider (0.05 to 3) holds the design gain."""
    return bool(KP_SLIDER[0] < k["P26"]["kp"] < KP_SLIDER[1])


def _fast_pole_far_left(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P26.1c: the fourth closed-loop pole is 'not in the sector, far to the left' (its
    magnitude over twice the sector's largest natural frequency)."""
    A, B = printed_model(t)
    pilot = values(t["autopilot"])
    Acl = pid_closed_loop(A, B, k["P26"]["kp"], pilot["tau_d"], pilot["tau_i"])[0]
    return bool(np.max(np.abs(np.linalg.eigvals(Acl))) > 2 * pilot["wn_max"])


def _conditional_margins(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P26.3: no encirclement (stable), the gain margin python-control reports is below
    one (a lower gain limit) and the phase margin comfortable (over 45 deg)."""
    p26 = k["P26"]
    return bool(
        p26["nyquist_encirclements"] == 0
        and 0 < p26["gain_margin"] < 1
        and p26["phase_margin_deg"] > 45
    )


def _survives_the_coefficient_model(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§1 and §5: 'the design also works on the model built from the coefficients' (its
    three slow closed-loop poles in the sector)."""
    pilot = values(t["autopilot"])
    A_c = np.array(k["P26"]["A_from_coefficients"])
    B_c = np.array(k["P26"]["B_from_coefficients"]).reshape(2, 1)
    Acl = pid_closed_loop(A_c, B_c, k["P26"]["kp"], pilot["tau_d"], pilot["tau_i"])[0]
    slow = steering.slow_poles(np.linalg.eigvals(Acl), 3)
    return bool(steering.sector_check(slow, _sector(t))[0])


def _real_time_scales(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§8: 'in real time the derivative time is tens of seconds and the integral time
    minutes' (10 s <= tau_d L/U < 100 s, tau_i L/U >= 60 s)."""
    pilot, ship = values(t["autopilot"]), values(t["ship"])
    scale = ship["L"] / ship["U"]
    return bool(10 <= pilot["tau_d"] * scale < 100 and pilot["tau_i"] * scale >= 60)


def _trial_records_the_loop(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P12.2: the trial records turns against the rudder, none on the middle branch, and
    jumps across the loop inside its rudder range; the loop edge keeps 0.002 rad from the
    trial's angles (a settled trial just past the fold would still sit near it), and the
    figure's yaw-rate range (|r| <= 1.2) holds the band against the rudder."""
    p12 = k["P12"]
    edge = float(np.min(np.abs(np.abs(TRIAL) - p12["delta_loop_half_width"])))
    return bool(
        p12["trial_points_against_rudder"] > 0
        and p12["trial_points_on_unstable_branch"] == 0
        and p12["delta_loop_half_width"] < TRIAL[0]
        and edge > 0.002
        and p12["r_against_rudder"] < 1.2
    )


def _stable_ship_has_no_band(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§7: the stable ship (n1 > 0) turns with the rudder everywhere on its curve."""
    sp = values(t["spiral"])
    curve = steering.SpiralCurve(K=sp["K"], n1=sp["n1_stable"], n3=sp["n3"], T=sp["T"])
    r = np.linspace(-1.2, 1.2, 1201)
    return bool(sp["n1_stable"] > 0 and not np.any(curve.rudder(r) * r < 0))


CLAIMS: dict[str, claims.Claim] = {
    "the coefficient list reproduces the printed A, B": _reading_reproduces_printed,
    "the ship is just stable, with a slow pole": _just_stable_with_a_slow_pole,
    "proposed zeros stable for every gain, faster pair conditional": (
        _proposed_zeros_stable_fast_conditional
    ),
    "the sector is met over a band of gains": _sector_met_over_a_band,
    "the design gain is on the explorer's slider": _gain_on_the_explorer_slider,
    "the fast closed-loop pole is far to the left": _fast_pole_far_left,
    "stable, gain margin below one, comfortable phase margin": _conditional_margins,
    "the design works on the coefficient model": _survives_the_coefficient_model,
    "tens of seconds and minutes in real time": _real_time_scales,
    "the spiral trial records the loop, not the middle branch": _trial_records_the_loop,
    "the stable ship has no band against the rudder": _stable_ship_has_no_band,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
