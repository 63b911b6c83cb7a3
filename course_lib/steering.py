"""Surface-ship steering: sway/yaw models, heading autopilots and the spiral curve.

Nondimensional quantities carry a prime in the course notes (``m'``, ``Y'_v``); here
they are plain arguments. Time is nondimensionalised by ``L/U`` (``t' = t U / L``), so
``s' = s L / U``. Every plant ``P`` may be a python-control TransferFunction or
StateSpace (SISO). The pole regions the autopilots are designed against
(:func:`~course_lib.poles.slow_poles`, :class:`~course_lib.poles.Sector`,
:func:`~course_lib.poles.sector_check`) are control concepts and live in
:mod:`course_lib.poles`; they are importable from here too (the same objects).

Examples
--------
An illustrative ship (not the course's container ship, whose numbers are the exercises'):

>>> A, B = sway_yaw_matrices(m=0.01, Iz=0.0006, xG=0.0, Yvdot=-0.008, Yrdot=0.0,
...     Yv=-0.012, Yr=0.003, Ydelta=-0.003, Nvdot=0.0, Nrdot=-0.0005,
...     Nv=-0.004, Nr=-0.0025, Ndelta=0.0015)
>>> f = rate_transfer_factors(A, B)
>>> round(f.K, 3), round(f.z1, 3), round(f.p2, 3)
(1.364, 1.111, 2.905)
>>> P = heading_transfer_function(A, B)
>>> lo, hi = sector_gain_interval(P, 2.0, 6.0, Sector(0.3, 0.5, 0.7))
>>> round(lo, 4), round(hi, 4)
(1.2045, 2.0136)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from . import _validate as v
from .dynamics import second_order_roots
from .poles import SECTOR, Sector, SectorLike, _margins, sector_check, slow_poles  # noqa: F401  (steering.Sector: notebook 05, tests)

__all__ = [
    "sway_yaw_matrices",
    "RateFactors",
    "rate_transfer_factors",
    "heading_transfer_function",
    "pid_controller",
    "sector_excess",
    "GainInterval",
    "SectorSearchWarning",
    "sector_gain_interval",
    "loopshaping_controller",
    "PIDGains",
    "dimensional_pid_gains",
    "SpiralCurve",
    "spiral_test_simulation",
]

SWAY_YAW_KEYS = (
    "m", "Iz", "xG", "Yvdot", "Yrdot", "Yv", "Yr", "Ydelta", "Nvdot", "Nrdot", "Nv", "Nr",
    "Ndelta",
)  # fmt: skip


#: the rule of the 13 coefficients, however they are given (checked once, merged)
SWAY_YAW_COEFFICIENTS = v.Coefficients(keys=SWAY_YAW_KEYS, positive=("m", "Iz"), extra=False)


def _merged(values: tuple[Any, ...], named: dict[str, Any]) -> dict[str, Any]:
    """One mapping of the coefficients from the positional values (one mapping, or numbers
    in the order of SWAY_YAW_KEYS) and the keywords (``m=`` may hold the mapping; a None
    keyword is unset); a coefficient given twice is an error."""
    if values and isinstance(values[0], Mapping):
        merged, values = dict(values[0]), values[1:]
    else:
        merged = dict(named.pop("m")) if isinstance(named.get("m"), Mapping) else {}
    if len(values) > len(SWAY_YAW_KEYS):
        raise TypeError(f"coefficients: at most {len(SWAY_YAW_KEYS)} positional values")
    for key, val in [*zip(SWAY_YAW_KEYS, values, strict=False), *named.items()]:
        if val is None:
            continue  # an unset keyword
        if key in merged:
            raise ValueError(f"{key} is given twice (in coefficients and as a keyword)")
        merged[key] = val
    return merged


@v.checked(convention=v.OneOf(choices=("course", "fossen")))
def sway_yaw_matrices(
    *values: float | Mapping[str, float],
    convention: str = "course",
    **named: float | Mapping[str, float] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Linear nondimensional sway/yaw model ``x' = A x + B delta`` with ``x = [v', r']``.

    With ``convention="course"`` (the problem set's), from the linearised equations
    (forward speed 1 in nondimensional units)::

        (m - Yvdot) v' + (m xG - Yrdot) r' = Yv v + (Yr - m) r + Ydelta delta
        (m xG - Nvdot) v' + (Iz - Nrdot) r' = Nv v + (Nr - m xG) r + Ndelta delta

    With ``convention="fossen"`` (the MSS / Fossen data sets) ``Yr`` and ``Nr`` already
    hold the rigid-body terms (they are the course's ``Yr - m`` and ``Nr - m xG``) and the
    rudder angle has the opposite sign, so ``Ydelta`` and ``Ndelta`` change sign.

    The 13 coefficients (:data:`SWAY_YAW_KEYS`) are given by name, in that order
    positionally, or as one mapping (positional or ``m=``), which keywords may complete.

    Parameters
    ----------
    *values : float or mapping
        The coefficients ``m, Iz, xG, Yvdot, Yrdot, Yv, Yr, Ydelta, Nvdot, Nrdot, Nv, Nr,
        Ndelta`` in this order, or one mapping holding them by name.
    convention : {"course", "fossen"}
        How ``Yr``, ``Nr`` and the rudder sign are defined (see above).
    **named : float
        The coefficients by name: ``m`` (nondimensional mass, > 0; or the mapping),
        ``Iz`` (yaw moment of inertia, > 0), ``xG`` (centre of mass, + forward) and the
        hydrodynamic derivatives ``Yvdot, Yrdot, Yv, Yr, Ydelta, Nvdot, Nrdot, Nv, Nr,
        Ndelta`` (all nondimensional).

    Returns
    -------
    A : (2, 2) ndarray
    B : (2, 1) ndarray
        In the course's convention (positive ``delta`` as in the problem set).

    Examples
    --------
    >>> A, B = sway_yaw_matrices(0.00792, 0.000456, -0.05, -0.00705, 0, -0.0116,
    ...     0.00242, -0.00258, 0, -0.000419, -0.00385, -0.00222, 0.00126)
    >>> A.round(2).tolist()
    [[-0.9, -0.43], [-4.81, -2.28]]
    >>> mss = dict(m=0.00792, Iz=0.000456, xG=-0.05, Yvdot=-0.00705, Yrdot=0.0,
    ...     Yv=-0.0116, Yr=0.00242 - 0.00792, Ydelta=0.00258, Nvdot=0.0, Nrdot=-0.000419,
    ...     Nv=-0.00385, Nr=-0.00222 + 0.05 * 0.00792, Ndelta=-0.00126)
    >>> bool(np.allclose(sway_yaw_matrices(mss, convention="fossen")[0], A))
    True
    """
    c = SWAY_YAW_COEFFICIENTS("coefficients", _merged(values, named))
    mass, mx = c["m"], c["m"] * c["xG"]
    M = np.array([[mass - c["Yvdot"], mx - c["Yrdot"]], [mx - c["Nvdot"], c["Iz"] - c["Nrdot"]]])
    # The rigid-body plus added mass matrix must be positive definite (added mass of a
    # hull makes Yvdot, Nrdot negative).
    if np.any(np.linalg.eigvalsh(0.5 * (M + M.T)) <= 0):
        raise ValueError(
            "mass matrix [[m - Yvdot, m xG - Yrdot], [m xG - Nvdot, Iz - Nrdot]] is not "
            "positive definite: check m, Iz, xG and the added-mass derivatives Yvdot, Nrdot"
        )
    fossen = convention == "fossen"
    F = np.array([[c["Yv"], c["Yr"] - (0 if fossen else mass)],
                  [c["Nv"], c["Nr"] - (0 if fossen else mx)]])  # fmt: skip
    G = (-1.0 if fossen else 1.0) * np.array([[c["Ydelta"]], [c["Ndelta"]]])
    return np.linalg.solve(M, F), np.linalg.solve(M, G)


@dataclass(frozen=True)
class RateFactors:
    """``r/delta = K (s + z1) / ((s + p1)(s + p2))``.

    ``p1``, ``p2`` are real, or a complex-conjugate pair for a ship with oscillatory
    sway-yaw modes; ordered by magnitude, ``|p1| <= |p2|`` (a negative ``p`` is an
    unstable pole ``-p > 0``).
    """

    K: float
    z1: float
    p1: complex | float
    p2: complex | float

    def tf(self) -> ct.TransferFunction:
        """The factored form as a python-control TransferFunction (real coefficients)."""
        den = [1.0, float(np.real(self.p1 + self.p2)), float(np.real(self.p1 * self.p2))]
        return ct.tf([self.K, self.K * self.z1], den)


_TWO_STATE = dict(
    A=v.Array(shape=(2, 2)),
    B=v.Array(shape=(2, 1), vector="column"),  # (2,) or (2, 1)
    C=v.Array(shape=(1, 2), vector="row", optional=True),  # (2,) or (1, 2)
)


@v.checked(**_TWO_STATE)
def rate_transfer_factors(A: ArrayLike, B: ArrayLike, C: ArrayLike | None = None) -> RateFactors:
    """Factor the yaw-rate transfer function of a 2-state model as ``K (s+z1)/((s+p1)(s+p2))``.

    Uses ``C (sI - A)^{-1} B`` written out for a 2x2 ``A`` (the matrix inversion the
    problem asks for), then the quadratic formula for the poles.

    Parameters
    ----------
    A : (2, 2) array_like
    B : (2,) or (2, 1) array_like
    C : (2,) or (1, 2) array_like, default ``[0, 1]`` (yaw rate)

    Returns
    -------
    RateFactors
        Real ``p1``, ``p2`` (or a complex pair), ordered so that ``|p1| <= |p2|``: ``-p1``
        is the pole of smaller magnitude (the slower one when both are stable).
    """
    A = np.asarray(A)
    B = np.asarray(B).reshape(-1)
    C = np.array([0.0, 1.0]) if C is None else np.asarray(C).reshape(-1)
    (a11, a12), (a21, a22) = A
    # C adj(sI - A) B = s (C.B) + (c1 (-a22 b1 + a12 b2) + c2 (a21 b1 - a11 b2))
    num1 = C @ B
    num0 = C[0] * (-a22 * B[0] + a12 * B[1]) + C[1] * (a21 * B[0] - a11 * B[1])
    if num1 == 0:
        raise ValueError("C B = 0: the transfer function has no zero, K (s+z1) form does not apply")
    tr, det = a11 + a22, a11 * a22 - a12 * a21
    # the factors p of (s + p1)(s + p2) = s^2 - tr s + det solve p^2 + tr p + det = 0
    poles = sorted(second_order_roots(1.0, tr, det), key=lambda p: (abs(p), p.imag))
    if all(p.imag == 0 for p in poles):
        p1, p2 = (float(p.real) for p in poles)
        return RateFactors(K=float(num1), z1=float(num0 / num1), p1=p1, p2=p2)
    return RateFactors(K=float(num1), z1=float(num0 / num1), p1=complex(poles[0]),
                       p2=complex(poles[1]))  # fmt: skip


@v.checked(**_TWO_STATE)
def heading_transfer_function(
    A: ArrayLike, B: ArrayLike, C: ArrayLike | None = None
) -> ct.TransferFunction:
    """Heading ``psi/delta = (r/delta) / s``: the yaw-rate transfer function and one integrator.

    Parameters
    ----------
    A, B, C : array_like
        As :func:`rate_transfer_factors` (real or complex sway-yaw poles).

    Returns
    -------
    control.TransferFunction
    """
    return rate_transfer_factors(A, B, C).tf() / ct.tf("s")


_PID = dict(kp=v.Real(), tau_d=v.NonNegative(), tau_i=v.Positive(allow_inf=True))


@v.checked(**_PID, tau_f=v.NonNegative())
def pid_controller(
    kp: float, tau_d: float, tau_i: float, tau_f: float = 0.0
) -> ct.TransferFunction:
    """PID ``C(s) = kp (1 + tau_d s / (tau_f s + 1) + 1 / (tau_i s))``.

    Parameters
    ----------
    kp : float
        Proportional gain (any sign).
    tau_d : float
        Derivative time (>= 0).
    tau_i : float
        Integral time (> 0); ``inf`` removes the integral action.
    tau_f : float
        Derivative filter time (>= 0). ``0`` (default) gives the ideal, improper PID of
        the course notes; a loop ``P C`` with a strictly proper ``P`` of relative degree
        >= 2 is still proper.

    Returns
    -------
    control.TransferFunction
        The transfer function of :class:`course_lib.pid.PID` (the one PID type), with
        the sign of ``kp`` applied here.
    """
    from .pid import PID

    shape = PID(abs(kp) if kp != 0 else 1.0, tau_i, tau_d, tau_f).tf()
    return shape if kp > 0 else (-shape if kp < 0 else 0.0 * shape)


def _pid_loop_polynomials(
    P: ct.TransferFunction, tau_d: float, tau_i: float
) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) with the closed-loop characteristic polynomial of P C(kp) equal to a + kp b
    (C the ideal PID): the poles of feedback(P C, 1) without building it."""
    num, den = (np.atleast_1d(np.squeeze(x)) for x in ct.tfdata(P))
    if math.isfinite(tau_i):  # C / kp = (tau_d tau_i s^2 + tau_i s + 1) / (tau_i s)
        cn, cd = np.array([tau_d * tau_i, tau_i, 1.0]), np.array([tau_i, 0.0])
    else:  # C / kp = tau_d s + 1
        cn, cd = np.array([tau_d, 1.0]), np.array([1.0])
    a, b = np.polymul(den, cd), np.polymul(num, cn)
    size = max(a.size, b.size)
    a, b = (np.pad(x, (size - x.size, 0)) for x in (a, b))
    return a, b


def _excess(
    poly: tuple[np.ndarray, np.ndarray], kp: float, sector: SectorLike, n_slow: int
) -> float:
    a, b = poly
    c = np.trim_zeros(a + kp * b, "f")
    return float(np.min(_margins(slow_poles(np.roots(c), n_slow), sector)))


def _n_closed(poly: tuple[np.ndarray, np.ndarray], kp: float, n_slow: int) -> None:
    n = np.trim_zeros(poly[0] + kp * poly[1], "f").size - 1
    if n_slow > n:
        raise ValueError(f"n_slow must be <= the number of closed-loop poles ({n}), got {n_slow}")


_SECTOR_ARGS: dict[str, v.Rule | list[v.Compare]] = dict(
    P=v.LTI(to="tf", siso=True), tau_d=_PID["tau_d"], tau_i=_PID["tau_i"], sector=SECTOR,
    n_slow=v.Integer(minimum=1),
)  # fmt: skip


@v.checked(**_SECTOR_ARGS, kp=v.Real())
def sector_excess(
    P: ct.TransferFunction | ct.StateSpace,
    tau_d: float,
    tau_i: float,
    kp: float,
    sector: SectorLike,
    n_slow: int = 3,
) -> float:
    """How far inside the sector the slow closed-loop poles of ``P C(kp)`` lie.

    The smallest of ``wn - wn_min``, ``wn_max - wn`` and ``zeta - zeta_min`` over the
    ``n_slow`` slowest poles: ``>= 0`` inside the sector, negative outside. Maximising it
    over ``kp`` picks the gain farthest from every edge.

    Parameters
    ----------
    P : control.TransferFunction or control.StateSpace
        SISO plant.
    tau_d, tau_i : float
        PID times (see :func:`pid_controller`; ``tau_i = inf``: no integral action).
    kp : float
        PID gain.
    sector : Sector or (wn_min, wn_max, zeta_min)
        The design sector (problem P26's is in ``data/container_ship.toml``).
    n_slow : int
        How many of the slowest closed-loop poles must lie in the sector (default 3).

    Returns
    -------
    float
    """
    poly = _pid_loop_polynomials(P, tau_d, tau_i)
    _n_closed(poly, kp, n_slow)
    return _excess(poly, kp, sector, n_slow)


class SectorSearchWarning(UserWarning):
    """The gain interval reaches an end of the searched range: that edge is the search
    limit, not the sector's."""


class GainInterval(tuple[float, float]):
    """``(low, high)``: unpacks like a pair; ``at_low_limit`` / ``at_high_limit`` say an
    end is the search limit (the sector holds beyond it), not an edge of the sector."""

    at_low_limit: bool
    at_high_limit: bool

    def __new__(cls, low: float, high: float, at_low_limit: bool, at_high_limit: bool):  # noqa: ANN204
        obj = super().__new__(cls, (low, high))
        obj.at_low_limit = at_low_limit
        obj.at_high_limit = at_high_limit
        return obj

    @property
    def low(self) -> float:
        return self[0]

    @property
    def high(self) -> float:
        return self[1]


@v.checked(**_SECTOR_ARGS, kp_max=v.Positive(), n_grid=v.Integer(minimum=10))
def sector_gain_interval(
    P: ct.TransferFunction | ct.StateSpace,
    tau_d: float,
    tau_i: float,
    sector: SectorLike,
    *,
    n_slow: int = 3,
    kp_max: float = 20.0,
    n_grid: int = 400,
) -> GainInterval:
    """The interval of PID gains ``kp`` that puts the ``n_slow`` slowest closed-loop poles
    of ``P C`` (unity feedback) into the sector.

    The gains ``(0, kp_max]`` are scanned on a linear grid and a logarithmic one (six
    decades below ``kp_max``), so neither a small lower edge nor a narrow interval near
    ``kp_max`` hides between grid points; ``brentq`` refines each edge.

    Parameters
    ----------
    P, tau_d, tau_i, sector, n_slow
        As :func:`sector_excess`.
    kp_max : float
        Largest gain searched (> 0). An interval that reaches it is flagged
        (``at_high_limit``, with a warning): then raise ``kp_max``.
    n_grid : int
        Points of each grid (>= 10).

    Returns
    -------
    GainInterval
        ``(low, high)``; ``at_low_limit`` / ``at_high_limit`` flag an end that is the
        search limit (with a :class:`SectorSearchWarning`).

    Raises
    ------
    ValueError
        If no gain in the range meets the sector, or if it is met on disjoint pieces
        (then the answer is not one interval).
    """
    poly = _pid_loop_polynomials(P, tau_d, tau_i)
    _n_closed(poly, kp_max, n_slow)
    f = lambda k: _excess(poly, k, sector, n_slow)
    ks = np.union1d(np.linspace(kp_max / n_grid, kp_max, n_grid),
                    np.geomspace(kp_max * 1e-6, kp_max, n_grid))  # fmt: skip
    inside = np.array([f(k) >= 0 for k in ks])
    if not inside.any():
        raise ValueError(f"no gain kp in (0, {kp_max}] puts the slow poles in the sector")
    idx = np.flatnonzero(inside)
    if np.any(np.diff(idx) > 1):
        raise ValueError("the sector is met on disjoint gain intervals; narrow kp_max")
    i0, i1 = idx[0], idx[-1]
    lo = brentq(f, ks[i0 - 1], ks[i0], xtol=1e-12) if i0 > 0 else ks[0]
    hi = brentq(f, ks[i1], ks[i1 + 1], xtol=1e-12) if i1 < ks.size - 1 else ks[-1]
    out = GainInterval(float(lo), float(hi), bool(i0 == 0), bool(i1 == ks.size - 1))
    if out.at_low_limit or out.at_high_limit:
        end = f"kp_max = {kp_max:g}" if out.at_high_limit else f"the smallest gain {ks[0]:.3g}"
        warnings.warn(
            f"the gain interval reaches {end}, the end of the search: the sector's edge lies "
            "beyond it (raise kp_max)"
            if out.at_high_limit
            else f"the gain interval reaches "
            f"{end}: the sector holds down to the smallest gain searched",
            SectorSearchWarning,
            stacklevel=2,
        )
    return out


@v.checked(P=v.LTI(to="tf", siso=True), wc=v.Positive())
def loopshaping_controller(
    P: ct.TransferFunction | ct.StateSpace, wc: float
) -> ct.TransferFunction:
    """The plant-inverting compensator ``C = L / P`` for the target loop ``L = wc / s``.

    Parameters
    ----------
    P : control.TransferFunction or control.StateSpace
        SISO plant without right-half-plane zeros.
    wc : float
        Crossover frequency of the target loop (> 0).

    Returns
    -------
    control.TransferFunction
    """
    if np.any(np.real(P.zeros()) > 0):
        raise ValueError("P has right-half-plane zeros: C = L/P would be unstable")
    return ct.minreal(ct.tf([wc], [1.0, 0.0]) / P, verbose=False)


@dataclass(frozen=True)
class PIDGains:
    """A PID's gains on the real time scale (the result of :func:`dimensional_pid_gains`).

    Keys work as on a mapping (``gains["Kp"]``), for older code.

    Attributes
    ----------
    Kp : float
        Proportional gain, rad/rad.
    Ki : float
        Integral gain, 1/s (0 without integral action).
    Kd : float
        Derivative gain, s.
    time_scale : float
        L/U, s: one unit of nondimensional time.
    """

    Kp: float
    Ki: float
    Kd: float
    time_scale: float

    def __getitem__(self, key: str) -> float:
        if key not in ("Kp", "Ki", "Kd", "time_scale"):
            raise KeyError(key)
        value: float = getattr(self, key)
        return value


@v.checked(**_PID, L=v.Positive(), U=v.Positive())
def dimensional_pid_gains(kp: float, tau_d: float, tau_i: float, L: float, U: float) -> PIDGains:
    """P, I and D gains on the real time scale for a PID designed in nondimensional time.

    With ``s' = s L/U``: ``C = kp + kp tau_d (L/U) s + kp / (tau_i (L/U) s)``, so
    ``Kp = kp`` (rad/rad), ``Ki = kp U / (tau_i L)`` (1/s), ``Kd = kp tau_d L / U`` (s).

    Parameters
    ----------
    kp, tau_d, tau_i : float
        The nondimensional PID (``tau_i = inf``: no integral action, ``Ki = 0``).
    L, U : float
        Ship length (m) and speed (m/s), > 0.

    Returns
    -------
    PIDGains
        ``Kp``, ``Ki`` (1/s), ``Kd`` (s) and ``time_scale`` L/U (s).
    """
    T = L / U
    return PIDGains(Kp=kp, Ki=kp / (tau_i * T), Kd=kp * tau_d * T, time_scale=T)


@v.checked(K=v.Positive(), n1=v.Real(), n3=v.Positive(), T=v.Positive())
@dataclass(frozen=True)
class SpiralCurve:
    """Steady turning of the nonlinear Nomoto model ``T r' + n1 r + n3 r^3 = K delta``.

    The steady rudder angle is ``delta(r) = (n1 r + n3 r^3) / K``: the spiral-test curve.
    ``n1 > 0`` is a dynamically (straight-line) stable vessel; ``n1 < 0`` an unstable one,
    whose curve has a hysteresis loop: for ``0 < r < r_zero`` the steady turn runs
    *against* the rudder.
    """

    K: float
    n1: float
    n3: float
    T: float = 1.0

    @property
    def stable(self) -> bool:
        return self.n1 > 0

    @v.checked(r=v.Array())
    def rudder(self, r: ArrayLike) -> np.ndarray:
        """The steady rudder angle ``delta(r)`` of yaw rates ``r`` (any shape)."""
        x = np.asarray(r)
        return (self.n1 * x + self.n3 * x**3) / self.K

    @property
    def r_zero(self) -> float:
        """Yaw rate where the steady curve crosses delta = 0 again (0 if stable)."""
        return float(np.sqrt(-self.n1 / self.n3)) if self.n1 < 0 else 0.0

    @property
    def r_turn(self) -> float:
        """Yaw rate at the fold of the loop (d delta / d r = 0), 0 if stable."""
        return float(np.sqrt(-self.n1 / (3 * self.n3))) if self.n1 < 0 else 0.0

    @property
    def delta_loop(self) -> float:
        """Half-width of the hysteresis loop in rudder angle (0 if stable)."""
        r = self.r_turn
        return float(-(self.n1 * r + self.n3 * r**3) / self.K) if self.n1 < 0 else 0.0


@v.checked(curve=v.Instance(types=(SpiralCurve,)), delta_max=v.Positive(),
         n_steps=v.Integer(minimum=3), settle=v.Positive())  # fmt: skip
def spiral_test_simulation(
    curve: SpiralCurve, delta_max: float, n_steps: int = 41, settle: float = 60.0
) -> tuple[np.ndarray, np.ndarray]:
    """A simulated spiral test: step the rudder from +delta_max down to -delta_max and back,
    let the yaw rate settle at each step, and record the steady rates.

    Returns ``(delta, r)`` for the down- and up-sweeps concatenated.

    Parameters
    ----------
    curve : SpiralCurve
    delta_max : float
        Largest rudder angle, > 0.
    n_steps : int
        Rudder steps per sweep, >= 3.
    settle : float
        Settling time per step in units of ``curve.T``, > 0.

    Returns
    -------
    delta, r : ndarray
    """
    down = np.linspace(delta_max, -delta_max, n_steps)
    sweep = np.concatenate([down, down[::-1][1:]])
    r = float(np.max(np.roots([curve.n3, 0.0, curve.n1, -curve.K * delta_max]).real))
    rates = []
    for d in sweep:
        rhs = lambda t, y, d=d: [(curve.K * d - curve.n1 * y[0] - curve.n3 * y[0] ** 3) / curve.T]
        sol = solve_ivp(rhs, (0.0, settle * curve.T), [r], rtol=1e-9, atol=1e-12)
        r = float(sol.y[0, -1])
        rates.append(r)
    return sweep, np.array(rates)
