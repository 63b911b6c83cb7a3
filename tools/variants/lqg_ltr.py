"""Keys and claims of notebook 07_lqr_lqg_ltr for any variant of its data (instructor only).

``key(tables)`` computes every ``[P31]``-``[P34]`` entry of ``data/answers.toml`` from the
data tables of ``data/lqg_problems.toml`` (as :func:`course_lib.data.load_data` returns
them, under any variant). P31 and P32 do not vary (no declaration): their entries come
from the closed forms of their plants (the quadratic of the scalar Riccati equation, the
symmetric root locus), and :func:`key` refuses tables whose plants differ from those.
P33's filter comes from ``course_lib.lqg.kalman_gain`` and the characteristic polynomial
of ``A - HC``; P34 from ``course_lib.steering`` and ``course_lib.lqg`` (the notebook's
hidden second ways, not its python-control cells). ``CLAIMS`` are the statements of the
notebook's prose that depend on the data, each a check of the data and the key.

Examples
--------
The Kalman filter of P33 (tests/key/test_07_variants.py checks every entry of the key of
variant 0 against ``answers.toml``, and every claim; :func:`key_p34` sweeps the LTR
weights, seconds, so the examples show P33):

>>> from course_lib.data import load_data
>>> [round(h, 4) for h in key_p33(load_data("lqg_problems"))["H"]]
[101.005, 14.213]
"""

from __future__ import annotations

import functools
import math
from typing import Any

import control
import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from course_lib import lqg, steering
from course_lib.data import values

from . import claims

STEM = "07_lqr_lqg_ltr"
RHO_CHECK = np.array([1e-4, 1e-2, 1.0, 1e2])  # the notebook's spot values of rho
RHO_SHOW = np.array([1e-2, 1e-6, 1e-10])  # P34's three designs
RHO_LTR = np.logspace(-2, -12, 11)  # P34's recovery sweep
OMEGA_LOW = 1e-2  # lower end of P34's comparison band
T_STEP = np.linspace(0.0, 8.0, 8001)  # P34's step responses
P31_PLANT = ([[0.0, -1.0], [1.0, 0.0]], [[1.0], [0.0]], [[0.0, 1.0]])
P32_PLANT = (1.0, 1.0, 1.0)


def _fixed_plants(tables: dict[str, Any]) -> None:
    """Raise ``ValueError`` if P31 or P32 is not the plant whose closed forms this uses."""
    p31, p32 = values(tables["P31"]), values(tables["P32"])
    if [p31[n] for n in ("A", "B", "C")] != [list(m) for m in P31_PLANT]:
        raise ValueError("P31: A, B, C differ from the printed plant; its closed form is its own")
    if tuple(p32[n] for n in ("A", "B", "C")) != P32_PLANT:
        raise ValueError("P32: A, B, C differ from x' = x + u, y = x; its closed form is its own")


def key_p31() -> dict[str, Any]:
    """``[P31]``: the oscillator's LQR by the symmetric root locus,
    ``det(sI - A + BK) = s^2 + K1 s + (1 + K2)`` with ``omega_n^4 = 1 + 1/rho``."""
    wn = (1.0 + 1.0 / RHO_CHECK) ** 0.25
    zeta = np.sqrt((wn**2 - 1.0) / 2.0) / wn  # K1 = 2 zeta wn = sqrt(2 K2), K2 = wn^2 - 1
    K = np.column_stack([2 * zeta * wn, wn**2 - 1.0])
    return {
        "K_at_rho_check": K.tolist(),
        "K_cheap_coeff": [math.sqrt(2.0), 1.0],  # K1 ~ sqrt(2) rho^-1/4, K2 ~ rho^-1/2
        "K_cheap_power": [-0.25, -0.5],
        "K_expensive_coeff": [1.0, 0.5],  # K2 ~ 1/(2 rho), K1 = sqrt(2 K2) ~ rho^-1/2
        "K_expensive_power": [-0.5, -1.0],
        "wn_zeta_at_rho_check": np.column_stack([wn, zeta]).tolist(),
        "zeta_cheap_limit": 1.0 / math.sqrt(2.0),
        "wn_cheap_coeff_power": [1.0, -0.25],
        "zeta_expensive_coeff_power": [0.5, -0.5],
    }


def key_p32() -> dict[str, Any]:
    """``[P32]``: ``x' = x + u``, the positive root of ``2P - P^2/rho + 1 = 0``."""
    rows = []
    for rho in RHO_CHECK:
        P = max(np.roots([-1.0 / rho, 2.0, 1.0]).real)
        rows.append([P, P / rho, 1.0 - P / rho])
    return {
        "P_K_eig_at_rho_check": rows,
        "cheap_coeff_power": [[1.0, 0.5], [1.0, -0.5], [-1.0, -0.5]],
        "expensive_coeff_power": [[2.0, 1.0], [2.0, 0.0], [-1.0, 0.0]],
        "eig_cheap_coeff": -1.0,
    }


def key_p33(tables: dict[str, Any]) -> dict[str, Any]:
    """``[P33]``: the pendulum's Kalman gain, its loop gain and characteristic polynomial."""
    p33 = values(tables["P33"])
    A, C = np.asarray(p33["A"], dtype=float), np.asarray(p33["C"], dtype=float)
    H = lqg.kalman_gain(A, C, np.asarray(p33["V1"], dtype=float), p33["V2"])
    L0 = float((C @ np.linalg.solve(-A, H))[0, 0])
    char = np.real(np.poly(A - H @ C))
    return {
        "H": H.ravel().tolist(),
        "L0": L0,
        "char_poly": char.tolist(),
        "zeta": float(char[1] / (2 * math.sqrt(char[2]))),
        "tracking_error": 1.0 / abs(1.0 + L0),
    }


def plant_p34(tables: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The substitute sway/yaw/heading plant ``(A, B, C)`` of P34.1."""
    sub, izz = values(tables["P34_substitute"]), values(tables["P34"])["Izz"]
    A2, B2 = steering.sway_yaw_matrices(Iz=izz, **sub)
    A = np.block([[A2, np.zeros((2, 1))], [np.array([[0.0, 1.0, 0.0]])]])
    return A, np.vstack([B2, [[0.0]]]), np.array([[0.0, 0.0, 1.0]])


def _step_peak(system: control.StateSpace) -> float:
    """The largest sample of the unit step response on :data:`T_STEP`."""
    return float(np.max(control.step_response(system, T=T_STEP).outputs))


def _recovery_slope(tables: dict[str, Any]) -> float:
    """The slope of log error against log rho over the four smallest ``RHO_LTR``."""
    A, B, C = plant_p34(tables)
    p34 = values(tables["P34"])
    H = lqg.kalman_gain(A, C, np.asarray(p34["V1"], float), p34["V2"], np.asarray(p34["G"], float))
    target = lqg.kf_loop(A, C, H)
    w_c = brentq(lambda w: abs(target(1j * w)) - 1.0, 1e-2, 1e3, xtol=1e-12)
    band = np.logspace(np.log10(OMEGA_LOW), np.log10(w_c), 300)
    err = lqg.ltr_sweep(A, B, C, H, RHO_LTR[-4:], band).max_error
    return float(np.polyfit(np.log10(RHO_LTR[-4:]), np.log10(err), 1)[0])


def key_p34(tables: dict[str, Any]) -> dict[str, Any]:
    """``[P34]``: the plant, its Kalman filter, the LQR gains, recovery and steps."""
    p34 = values(tables["P34"])
    A, B, C = plant_p34(tables)
    V1, V2, G = np.asarray(p34["V1"], dtype=float), p34["V2"], np.asarray(p34["G"], dtype=float)
    H = lqg.kalman_gain(A, C, V1, V2, G)
    target = lqg.kf_loop(A, C, H)
    w_c = brentq(lambda w: abs(target(1j * w)) - 1.0, 1e-2, 1e3, xtol=1e-12)
    band = np.logspace(np.log10(OMEGA_LOW), np.log10(w_c), 300)
    rosenbrock = np.block([[A, B], [C, np.zeros((1, 1))]])
    shape = np.block([[np.eye(3), np.zeros((3, 1))], [np.zeros((1, 4))]])
    z = scipy.linalg.eigvals(rosenbrock, shape)  # the transmission zero (Rosenbrock pencil)
    zeros = z[np.isfinite(z)].real
    design = lqg.lqg_ltr_design(A, B, C, RHO_SHOW, V1, V2, G, omega=band)
    sweep = lqg.ltr_sweep(A, B, C, H, RHO_LTR, band)
    peaks = [_step_peak(cl) for cl in design.closed_loops]
    return {
        "A_substitute": A.tolist(),
        "B_substitute": B.tolist(),
        "poles_substitute": np.sort(np.linalg.eigvals(A).real).tolist(),
        "zero_substitute": zeros.tolist(),
        "H_substitute": H.ravel().tolist(),
        "K_substitute": np.vstack([lqg.lqr_gain(A, B, C.T @ C, r) for r in RHO_SHOW]).tolist(),
        "ltr_max_error": design.ltr.max_error.tolist(),
        "ltr_error_decreasing": bool(np.all(np.diff(sweep.max_error) < 0)),
        "step_peak": peaks,
        "kf_step_peak": _step_peak(design.kf_system),
        "closed_loops_stable": all(
            bool(np.all(np.linalg.eigvals(cl.A).real < 0)) for cl in design.closed_loops
        ),
    }


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 07 for the data ``tables`` (``load_data("lqg_problems")``)."""
    _fixed_plants(tables)
    return {"P31": key_p31(), "P32": key_p32(), "P33": key_p33(tables), "P34": key_p34(tables)}


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _source_gain_is_ours_rounded(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P33.1/§3: 'the ordering is the same (the larger gain goes to the rate state)', and
    the source's quoted H is within a factor 2 of the variant's (same design, other noise)."""
    H, quoted = np.asarray(k["P33"]["H"]), np.asarray(values(t["P33"])["H_source"], float)
    return bool(H[0] > H[1] > 0 and np.all(np.abs(np.log(H / quoted)) < math.log(2.0)))


def _butterworth_filter(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§3: 'Its damping ratio is essentially 1/sqrt 2' (within 1 %)."""
    return abs(k["P33"]["zeta"] * math.sqrt(2.0) - 1.0) < 0.01


def _loop_gain_high(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§3: L(0) = -H1 is a high low-frequency gain (over 30 dB): a small tracking error."""
    return -k["P33"]["L0"] > 10 ** (30 / 20) and k["P33"]["tracking_error"] < 0.05


def _plant_stable_real_with_integrator(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P34.2: 'its sway/yaw poles are stable and real, and the heading adds a pole at the
    origin' (marginally stable), controllable and observable."""
    A, B, C = plant_p34(t)
    lam = np.linalg.eigvals(A)
    real = bool(np.all(np.abs(lam.imag) < 1e-12))
    poles = sorted(k["P34"]["poles_substitute"])
    ranks = (
        np.linalg.matrix_rank(control.ctrb(A, B)),
        np.linalg.matrix_rank(control.obsv(A, C)),
    )
    return real and poles[0] < poles[1] < -1e-6 and abs(poles[2]) < 1e-9 and ranks == (3, 3)


def _minimum_phase(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P34.2: 'Its single zero is in the left half-plane: the plant is minimum phase'."""
    z = k["P34"]["zero_substitute"]
    return len(z) == 1 and z[0] < 0


def _recovery_monotone(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """P34.4/§4: the error over the band shrinks as rho falls (the graded
    ltr_error_decreasing is True) and the three designs' errors fall."""
    e = k["P34"]["ltr_max_error"]
    return bool(k["P34"]["ltr_error_decreasing"]) and e[0] > e[1] > e[2]


def _error_as_rho_to_the_quarter(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§4: 'the error over the band shrinks roughly as rho^(1/4)' (slope 0.2 to 0.3)."""
    return 0.2 < _recovery_slope(t) < 0.3


def _heading_gain_as_rho_to_minus_half(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§4: 'the LQR gains grow (the heading gain as rho^(-1/2), the sway and yaw-rate gains
    more slowly)'."""
    K = np.abs(np.asarray(k["P34"]["K_substitute"]))
    heading = np.allclose(K[:, 2] * np.sqrt(RHO_SHOW), 1.0, rtol=1e-3)
    return heading and bool(np.all(K[:, 2] > K[:, 1])) and bool(np.all(np.diff(K[:, 1]) > 0))


def _ltr_step_near_kf_step(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§4: 'For the smallest rho the LQG/LTR step is close to the KF step' (peaks within
    2 %, closer than the first design's), every closed loop stable."""
    peaks, kf = k["P34"]["step_peak"], k["P34"]["kf_step_peak"]
    close = abs(peaks[-1] - kf) < 0.02 and abs(peaks[-1] - kf) < abs(peaks[0] - kf)
    return close and bool(k["P34"]["closed_loops_stable"])


CLAIMS: dict[str, claims.Claim] = {
    "the source's H: same ordering, same size": _source_gain_is_ours_rounded,
    "the filter's damping is essentially 1/sqrt(2)": _butterworth_filter,
    "the KF loop's low-frequency gain is high": _loop_gain_high,
    "the plant: stable real sway/yaw poles, a heading integrator": (
        _plant_stable_real_with_integrator
    ),
    "the plant is minimum phase": _minimum_phase,
    "the recovery error falls monotonically": _recovery_monotone,
    "the error shrinks roughly as rho^(1/4)": _error_as_rho_to_the_quarter,
    "the heading gain grows as rho^(-1/2)": _heading_gain_as_rho_to_minus_half,
    "the smallest rho's step is close to the KF step": _ltr_step_near_kf_step,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
