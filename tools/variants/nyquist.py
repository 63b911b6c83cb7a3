"""Keys and claims of notebook 06_nyquist_stability for any variant of its data (instructor only).

``key(tables)`` computes every ``[P25]`` entry of ``data/answers.toml`` from the data tables
of ``data/lqg_problems.toml`` (as :func:`course_lib.data.load_data` returns them, under any
variant) by polynomial algebra: the loop's numerator and denominator, the argument
principle for the encirclements, the roots of the characteristic polynomial, root finding
on ``|L(j omega)| = 1`` for the phase margin and on the closed loop's largest real part for
the lower gain margin (the second ways of ``tests/key/test_06_nyquist_stability.py``, not
the notebook's python-control calls). ``CLAIMS`` are the statements of the notebook's
prose that depend on the data, each a check of the data and the key.

Examples
--------
>>> from course_lib.data import load_data
>>> k = key(load_data("lqg_problems"))
>>> k["P25"]["N_clockwise"], k["P25"]["Z"], round(k["P25"]["phase_margin_deg"], 4)
(-1, 0, 28.9734)
>>> failed_claims(load_data("lqg_problems"), k)
[]
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from scipy.optimize import brentq

from course_lib.data import values
from course_lib.pendulum import pendulum_on_cart

from . import claims

STEM = "06_nyquist_stability"
W_SWEEP = np.logspace(-4, 3, 14001)  # rad per unit time, for crossings and quadrants


def loop_polynomials(tables: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """``L(s) = P(s) C(s)`` as numerator and denominator coefficients (highest power first)."""
    p25 = values(tables["P25"])
    g, arm = p25["g"], p25["l"]
    p_num, p_den = np.array([-1.0 / arm]), np.array([1.0, 0.0, -g / arm])
    c_num = p25["controller_gain"] * np.asarray(p25["controller_zero_coeff"], dtype=float)
    c_den = np.asarray(p25["controller_den"], dtype=float)
    return np.polymul(p_num, c_num), np.polymul(p_den, c_den)


def _loop(num: np.ndarray, den: np.ndarray, s: Any, k: float = 1.0) -> Any:
    return k * np.polyval(num, s) / np.polyval(den, s)


def _closed_loop_roots(num: np.ndarray, den: np.ndarray, k: float = 1.0) -> np.ndarray:
    """Roots of den + k num (negative unity feedback of k L)."""
    return np.roots(np.polyadd(den, k * num))


def _clockwise_encirclements(num: np.ndarray, den: np.ndarray, k: float = 1.0) -> int:
    """Clockwise encirclements of -1 by k L along the D-contour (argument principle)."""
    w = np.concatenate([-W_SWEEP[::-1], [0.0], W_SWEEP])  # no open-loop pole on the axis
    arc = W_SWEEP[-1] * np.exp(1j * np.linspace(np.pi / 2, -np.pi / 2, 201))
    phase = np.unwrap(np.angle(1.0 + _loop(num, den, np.concatenate([1j * w, arc]), k)))
    return -round((phase[-1] - phase[0]) / (2 * np.pi))


def _complex(z: Any) -> dict[str, Any]:
    """A complex value or array as a key entry ``{re, im}`` (as ``answers.toml`` holds it)."""
    arr = np.asarray(z, dtype=complex)
    if arr.ndim == 0:
        return {"re": float(arr.real), "im": float(arr.imag)}
    return {"re": arr.real.tolist(), "im": arr.imag.tolist()}


def gain_crossovers(num: np.ndarray, den: np.ndarray) -> list[float]:
    """Every frequency where ``|L(j omega)| = 1`` on the sweep, refined by brentq."""
    f = lambda w: abs(_loop(num, den, 1j * w)) - 1.0  # noqa: E731
    mag = np.abs(_loop(num, den, 1j * W_SWEEP)) - 1.0
    where = np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]
    return [float(brentq(f, W_SWEEP[i], W_SWEEP[i + 1], xtol=1e-14)) for i in where]


def key_p25(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[P25]`` key: the model, the loop's values, the Nyquist count, the margins."""
    p25 = values(tables["P25"])
    model = pendulum_on_cart(p25["g"], p25["l"])
    A, B, C = (np.asarray(m, dtype=float) for m in (model.A, model.B, model.C))
    num, den = loop_polynomials(tables)
    p_den = np.array([1.0, 0.0, -p25["g"] / p25["l"]])
    roots = _closed_loop_roots(num, den)
    roots = roots[np.lexsort((roots.imag, roots.real))]
    (w_c,) = gain_crossovers(num, den)[:1]
    pm = 180.0 + math.degrees(float(np.angle(_loop(num, den, 1j * w_c))))
    largest = lambda k: float(np.max(_closed_loop_roots(num, den, k).real))  # noqa: E731
    pair = roots[np.argmax(roots.imag)]
    return {
        "A": A.tolist(),
        "B": B.tolist(),
        "C": C.tolist(),
        "controllable": bool(abs(np.linalg.det(np.hstack([B, A @ B]))) > 1e-9),
        "observable": bool(abs(np.linalg.det(np.vstack([C, C @ A]))) > 1e-9),
        "P_num": [-1.0 / p25["l"]],
        "P_den": p_den.tolist(),
        "plant_poles": np.sort(np.roots(p_den).real).tolist(),
        "n_zeros": len(np.trim_zeros(np.array([-1.0 / p25["l"]]), "f")) - 1,
        "L_2p2": _complex(_loop(num, den, 1j * p25["omega_mid"])),
        "L_0": float(_loop(num, den, 0.0)),
        "N_clockwise": _clockwise_encirclements(num, den),
        "Z": int(np.sum(roots.real > 0)),
        "closed_loop_poles": _complex(roots),
        "phase_margin_deg": pm,
        "crossover_frequency": w_c,
        "gain_margin_lower": float(brentq(largest, 1e-3, 1.0, xtol=1e-14)),
        "damping_ratio_pair": float(-pair.real / abs(pair)),
        "delay_tolerable": math.radians(pm) / w_c,
    }


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 06 for the data ``tables`` (``load_data("lqg_problems")``)."""
    return {"P25": key_p25(tables)}


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _stable_by_one_counter_clockwise_turn(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§5: 'it goes round -1 once counter-clockwise: N = -1 and with P = 1, Z = 0', and
    the closed-loop poles agree (all three in the left half-plane)."""
    p, poles = k["P25"], np.asarray(k["P25"]["closed_loop_poles"]["re"])
    open_rhp = int(np.sum(np.asarray(p["plant_poles"]) > 0))
    return p["N_clockwise"] == -1 and open_rhp == 1 and p["Z"] == 0 and bool(np.all(poles < 0))


def _third_quadrant(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§5: the plot 'starts at L(0) for omega = 0, runs through the third quadrant to the
    origin'; §6: it meets the negative real axis only at omega = 0 (L(0) < -1)."""
    num, den = loop_polynomials(t)
    curve = _loop(num, den, 1j * W_SWEEP)
    return bool(np.all(curve.real < 0) and np.all(curve.imag < 0)) and k["P25"]["L_0"] < -1.0


def _one_crossover(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6: the phase margin is read at 'the' crossover, where |L| = 1 (there is one)."""
    return len(gain_crossovers(*loop_polynomials(t))) == 1


def _phase_margin_uncomfortable(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6: 'The phase margin printed above is well below the usual 45 to 60 degrees'."""
    return 0.0 < k["P25"]["phase_margin_deg"] < 40.0


def _closed_loop_rings(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6: 'the closed loop rings' (a complex pair, lightly damped: zeta under 0.5)."""
    im = np.asarray(k["P25"]["closed_loop_poles"]["im"])
    return bool(np.any(im != 0.0)) and k["P25"]["damping_ratio_pair"] < 0.5


def _delay_a_fraction_of_the_time_constant(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6: the tolerable delay is 'a fraction of the pendulum's own time constant'."""
    return 0.0 < k["P25"]["delay_tolerable"] < 1.0


def _gains_tried_straddle_the_margin(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§5b, §6b and §8: 'at k = 0.4, below the lower gain margin' (unstable there) while
    the design gain k = 1 and the tried k = 2 are stable."""
    return 0.4 < k["P25"]["gain_margin_lower"] < 1.0


CLAIMS: dict[str, claims.Claim] = {
    "stable: one counter-clockwise turn, N = -1, P = 1, Z = 0": (
        _stable_by_one_counter_clockwise_turn
    ),
    "the curve runs through the third quadrant, L(0) < -1": _third_quadrant,
    "a single gain crossover": _one_crossover,
    "the phase margin is well below 45 deg": _phase_margin_uncomfortable,
    "the closed loop rings (complex pair, zeta < 0.5)": _closed_loop_rings,
    "the tolerable delay is a fraction of sqrt(l/g)": _delay_a_fraction_of_the_time_constant,
    "k = 0.4 below the lower gain margin, k = 1 above": _gains_tried_straddle_the_margin,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
