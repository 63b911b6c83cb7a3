"""The Kelly vehicle of the Caltech testbed: polar dynamics, linearisation, LQR and P(s).

A hovercraft-like vehicle with two fans, in polar coordinates about a fixed centre
(equation 3 of the formation thesis)::

    m (r'' - r beta'^2)        = -mu r'        + (F_R + F_L) cos(theta - beta)
    m (r beta'' + 2 r' beta')  = -mu r beta'   + (F_R + F_L) sin(theta - beta)
    J theta''                  = -psi theta'   + (F_R - F_L) r_f

State ``x = [r, beta, theta, r', beta', theta']``, input ``u = [F_R, F_L]``. The
reference is a circular orbit of radius ``rho`` and angular velocity ``xidot``, about
which the error dynamics are time invariant (they depend on ``theta - beta`` only).

Two linearisations are offered: ``model="thesis"`` is the A, B of the thesis's
ComputeA.m / ComputeB.m (and of its equation 4, read with the factor sign(xidot)/rho),
and ``model="derived"`` is the exact Jacobian of equation 3. They differ in two
entries: d(beta'')/dr = -mu xidot/(m rho) (zero in the thesis) and the sign of
d(beta'')/dF (the thesis has -sin(alpha0)/(m rho), the Jacobian +sin(alpha0)/(m rho)).

Examples
--------
>>> import numpy as np
>>> p, rho, xidot = load_params("stabiltest")
>>> alpha0, u_nom = equilibrium(p, rho, xidot)
>>> orbit = np.array([rho, 0.0, alpha0, 0.0, xidot, xidot])
>>> bool(np.allclose(polar_dynamics(orbit, u_nom, p)[3:], 0.0))  # the orbit is an equilibrium
True
>>> bool(np.allclose(closed_loop_plant(p, rho, xidot).P(0), np.eye(2)))  # T gives P(0) = I
True
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import control as ct
import numpy as np
from numpy.typing import ArrayLike

from . import lqg
from ._validate import (
    Array,
    Compare,
    Instance,
    OneOf,
    Positive,
    Real,
    Relation,
    Square,
    States,
    Weight,
    checked,
)
from .data import load_data, values

__all__ = [
    "KellyParams",
    "load_params",
    "polar_dynamics",
    "equilibrium",
    "linearise",
    "numerical_jacobian",
    "output_matrix",
    "lqr_weights",
    "lqr_gain",
    "precompensator",
    "closed_loop_plant",
]

MODELS = ("thesis", "derived")


@checked(m=Positive(), mu=Positive(), J=Positive(), psi=Positive(), r_f=Positive())
@dataclass(frozen=True)
class KellyParams:
    """Physical parameters of one Kelly vehicle (SI units).

    Attributes
    ----------
    m : float
        Mass, kg.
    mu : float
        Linear viscous friction coefficient, kg/s.
    J : float
        Moment of inertia about the vertical axis, kg m^2.
    psi : float
        Rotational viscous friction coefficient, kg m^2/s (``mu * r_c**2``).
    r_f : float
        Lateral distance from the centre of mass to each fan axis, m.
    """

    m: float
    mu: float
    J: float
    psi: float
    r_f: float


PARAMS = Instance(types=(KellyParams,))  # the rule of every ``p`` parameter
# the orbit (rho, xidot); a circular orbit needs angular velocity: xidot != 0
ORBIT: dict[str, Any] = dict(
    p=PARAMS, rho=Positive(), xidot=Real(), relations=[Compare("xidot", "!=", 0.0)]
)


def _states_and_forces(x: np.ndarray, u: np.ndarray) -> None:
    if u.shape[1:] != x.shape[1:]:
        raise ValueError(f"u must hold one force pair per state of x, got {u.shape}, {x.shape}")
    if np.any(x[0] <= 0):
        raise ValueError("x[0] (the radius r) must be > 0")


@checked(which=OneOf(choices=("stabiltest", "compute")))
def load_params(which: str = "stabiltest") -> tuple[KellyParams, float, float]:
    """One of the thesis's parameter sets from ``data/kelly_vehicle.toml``.

    Parameters
    ----------
    which : {"stabiltest", "compute"}
        ``"stabiltest"``: StabilTest.m (m = 5.05, mu = 4.4, psi = 0.0565, xidot = +0.2);
        ``"compute"``: ComputeA/B/Klqr.m (m = 5.158, mu = 4.5, psi = mu r_c^2,
        xidot = -0.2).

    Returns
    -------
    params : KellyParams
    rho : float
        Design radius of the set, m.
    xidot : float
        Design angular velocity of the set, rad/s.
    """
    tab = values(load_data("kelly_vehicle")[which])
    p = KellyParams(m=tab["m"], mu=tab["mu"], J=tab["J"], psi=tab["psi"], r_f=tab["r_f"])
    return p, float(tab["rho"]), float(tab["xidot"])


@checked(
    x=States(n=6),
    u=States(n=2),
    p=PARAMS,
    relations=[Relation(_states_and_forces, ("u", np.ones((2, 3))))],
)
def polar_dynamics(x: np.ndarray, u: np.ndarray, p: KellyParams) -> np.ndarray:
    """Right-hand side of equation 3, vectorised over vehicles.

    Parameters
    ----------
    x : array, shape (6,) or (6, n)
        ``[r, beta, theta, r', beta', theta']`` of one or ``n`` vehicles; finite, ``r > 0``.
    u : array, shape (2,) or (2, n)
        Fan forces ``[F_R, F_L]``, N; finite.
    p : KellyParams

    Returns
    -------
    xdot : array, the shape of ``x``.
    """
    return _polar_rhs(x, u, p)


def _polar_rhs(x: np.ndarray, u: np.ndarray, p: KellyParams) -> np.ndarray:
    """Equation 3 for states (6, ...) and forces (2, ...), unchecked (the simulator's loop)."""
    r, beta, theta, rd, bd, thd = x
    f = u[0] + u[1]
    a = theta - beta
    damp = -p.mu / p.m
    out = np.empty((6, *r.shape))
    out[:3] = x[3:]
    out[3] = r * bd * bd + damp * rd + f * np.cos(a) / p.m
    out[4] = damp * bd - 2.0 * rd * bd / r + f * np.sin(a) / (p.m * r)
    out[5] = (-p.psi * thd + (u[0] - u[1]) * p.r_f) / p.J
    return out


@checked(**ORBIT)
def equilibrium(p: KellyParams, rho: float, xidot: float) -> tuple[float, np.ndarray]:
    """Thrust angle and nominal fan forces of the circular orbit (rho, xidot).

    Solves equation 3 with ``r = rho``, ``r' = 0``, ``beta' = theta' = xidot``.

    Parameters
    ----------
    p : KellyParams
    rho : float
        Orbit radius, m (> 0).
    xidot : float
        Angular velocity, rad/s (nonzero).

    Returns
    -------
    alpha0 : float
        ``theta - beta`` on the orbit, rad (the thrust direction from the radial one).
    u_nom : array, shape (2,)
        ``[F_R, F_L]`` on the orbit, N.
    """
    fc = -p.m * rho * xidot**2  # F cos(alpha0)
    fs = p.mu * rho * xidot  # F sin(alpha0)
    alpha0 = float(np.arctan2(fs, fc))
    f = float(np.hypot(fc, fs))
    d = p.psi * xidot / p.r_f  # F_R - F_L
    return alpha0, np.array([(f + d) / 2.0, (f - d) / 2.0])


def output_matrix() -> np.ndarray:
    """C of equation 4: the outputs are ``[r_e, beta_e]``.

    Returns
    -------
    (2, 6) array
    """
    c = np.zeros((2, 6))
    c[0, 0] = c[1, 1] = 1.0
    return c


@checked(**ORBIT, model=OneOf(choices=MODELS))
def linearise(
    p: KellyParams, rho: float, xidot: float, model: str = "thesis"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A, B, C of the error dynamics about the orbit (equation 4).

    Parameters
    ----------
    p : KellyParams
    rho, xidot : float
        The orbit: radius, m (> 0), and angular velocity, rad/s (nonzero).
    model : {"thesis", "derived"}
        ``"thesis"``: ComputeA.m / ComputeB.m; ``"derived"``: the exact Jacobian of
        equation 3 (see the module docstring for the two entries that differ).

    Returns
    -------
    A : (6, 6) array
    B : (6, 2) array
    C : (2, 6) array
    """
    return _linearise(p, rho, xidot, model)


def _linearise(
    p: KellyParams, rho: float, xidot: float, model: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`linearise` on checked arguments (the gain table's, thousands a run)."""
    m, mu = p.m, p.mu
    a = np.zeros((6, 6))
    a[:3, 3:] = np.eye(3)
    a[3] = [xidot**2, mu * rho * xidot / m, -mu * rho * xidot / m, -mu / m, 2 * rho * xidot, 0]
    a[4] = [0, xidot**2, -(xidot**2), -2 * xidot / rho, -mu / m, 0]
    a[5, 5] = -p.psi / p.J
    b = np.zeros((6, 2))
    b[5] = [p.r_f / p.J, -p.r_f / p.J]
    if model == "thesis":
        a0 = np.arctan(m * xidot / mu)
        s = np.sign(xidot)
        b[3] = -s * np.sin(a0) / m
        b[4] = -s * np.cos(a0) / rho / m
    else:
        alpha0, _ = equilibrium(p, rho, xidot)
        a[4, 0] = -mu * xidot / (m * rho)
        b[3] = np.cos(alpha0) / m
        b[4] = np.sin(alpha0) / (m * rho)
    return a, b, output_matrix()


@checked(**ORBIT, step=Positive())
def numerical_jacobian(
    p: KellyParams, rho: float, xidot: float, step: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobian of equation 3 at the orbit (rho, xidot).

    Parameters
    ----------
    p : KellyParams
    rho, xidot : float
        The orbit (rho > 0, xidot nonzero).
    step : float
        Difference step (> 0).

    Returns
    -------
    A : (6, 6) array
    B : (6, 2) array
    """
    alpha0, u0 = equilibrium(p, rho, xidot)
    x0 = np.array([rho, 0.0, alpha0, 0.0, xidot, xidot])
    a = np.empty((6, 6))
    b = np.empty((6, 2))
    for k in range(6):
        e = np.zeros(6)
        e[k] = step
        a[:, k] = (polar_dynamics(x0 + e, u0, p) - polar_dynamics(x0 - e, u0, p)) / (2 * step)
    for k in range(2):
        e = np.zeros(2)
        e[k] = step
        b[:, k] = (polar_dynamics(x0, u0 + e, p) - polar_dynamics(x0, u0 - e, p)) / (2 * step)
    return a, b


def lqr_weights() -> tuple[np.ndarray, np.ndarray]:
    """Q = diag(10, 10, 3, 4, 4, 2) and R = I of the thesis (``data/kelly_vehicle.toml``).

    Returns
    -------
    Q : (6, 6) array
    R : (2, 2) array
    """
    q, r = _weights()
    return np.diag(q), np.diag(r)


@lru_cache(maxsize=1)
def _weights() -> tuple[tuple[float, ...], tuple[float, ...]]:
    tab = values(load_data("kelly_vehicle")["lqr"])
    return tuple(tab["Q_diag"]), tuple(tab["R_diag"])


def _thesis_weights_fit(A: np.ndarray, B: np.ndarray, Q: Any, R: Any) -> None:
    """The default weights (the thesis's, for 6 states and 2 inputs) must fit the plant."""
    sizes = (len(A), B.shape[1])
    for name, given, default, k in zip("QR", (Q, R), lqr_weights(), sizes, strict=True):
        if given is None and len(default) != k:
            raise ValueError(f"{name} must be given: the default (the thesis's) is {len(default)}"
                             f" x {len(default)}, the plant needs {k} x {k}")  # fmt: skip


@checked(
    A=Square(n="n"),
    B=Array(shape=("n", "m"), vector="column"),
    Q=Weight(n="n", optional=True),
    R=Weight(definite=True, n="m", optional=True),
    relations=[Relation(_thesis_weights_fit, ("Q", None))],
)
def lqr_gain(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike | None = None, R: ArrayLike | None = None
) -> np.ndarray:
    """LQR state feedback ``u = -K e`` with the thesis weights by default.

    The same design as :func:`course_lib.lqg.lqr_gain` (one implementation, with its
    checks: weights, stabilizability, detectability, a solvable Riccati equation);
    only the defaults differ.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    Q, R : arrays, optional
        Weights: ``Q`` (n, n) symmetric positive semidefinite, ``R`` (m, m) symmetric
        positive definite (a scalar means ``R I``); default :func:`lqr_weights`.

    Returns
    -------
    K : (m, n) array
    """
    if Q is None or R is None:
        Q0, R0 = lqr_weights()
        Q = Q0 if Q is None else Q
        R = R0 if R is None else R
    return lqg._lqr_gain(A, B, Q, R)


@checked(
    A=Square(n="n"), B=Array(shape=("n", "m")), C=Array(shape=("m", "n")), K=Array(shape=("m", "n"))
)
def precompensator(A: np.ndarray, B: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Static pre-compensator T = (C (-A + B K)^{-1} B)^{-1}, so that P(0) = I.

    Parameters
    ----------
    A, B, C, K : arrays
        Plant (n x n, n x m, m x n) and LQR gain (m x n) with A - B K stable.

    Returns
    -------
    T : (m, m) array
    """
    acl = A - B @ K
    if np.max(np.linalg.eigvals(acl).real) >= 0:
        raise ValueError("K must make A - B K stable (T needs a stable closed loop)")
    return _precompensator(acl, B, C)


def _precompensator(acl: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """:func:`precompensator` of a closed loop ``acl = A - B K`` known to be stable."""
    dc_gain = C @ np.linalg.solve(-acl, B)
    if np.linalg.cond(dc_gain) > 1e12:
        raise ValueError(
            "C: C (B K - A)^{-1} B is singular, so no pre-compensator T gives P(0) = I "
            "(the outputs cannot all be held by the inputs)"
        )
    return np.asarray(np.linalg.inv(dc_gain))


@dataclass(frozen=True)
class ClosedLoopPlant:
    """The LQR-stabilised vehicle seen by the formation controller (figure 8).

    Attributes
    ----------
    A, B, C : arrays
        The linearisation used.
    K : (2, 6) array
        LQR gain.
    T : (2, 2) array
        Pre-compensator.
    P : control.StateSpace
        ``ss(A - B K, B T, C, 0)``: from the formation command u to ``[r_e, beta_e]``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K: np.ndarray
    T: np.ndarray
    P: ct.StateSpace


@checked(**ORBIT, model=OneOf(choices=MODELS))
def closed_loop_plant(
    p: KellyParams, rho: float, xidot: float, model: str = "thesis"
) -> ClosedLoopPlant:
    """Linearise, design the LQR (thesis weights), the pre-compensator T, and P(s).

    Parameters
    ----------
    p : KellyParams
    rho, xidot : float
        The orbit (rho > 0 m, xidot nonzero rad/s).
    model : {"thesis", "derived"}
        Which linearisation (see :func:`linearise`).

    Returns
    -------
    ClosedLoopPlant
    """
    a, b, c, k, t = _closed_loop_design(p, rho, xidot, model)
    return ClosedLoopPlant(a, b, c, k, t, ct.ss(a - b @ k, b @ t, c, np.zeros((2, 2))))


def _closed_loop_design(
    p: KellyParams, rho: float, xidot: float, model: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A, B, C, K, T of :func:`closed_loop_plant` on checked arguments, without P(s) (the
    gain schedule's designs, thousands a run): the same linearisation, LQR (with its
    checks) and pre-compensator, whose stability check the LQR's own makes already."""
    a, b, c = linearise(p, rho, xidot, model)
    Q, R = lqr_weights()
    k = lqg._lqr_gain(a, b, Q, R)
    return a, b, c, k, _precompensator(a - b @ k, b, c)


def _closed_loop_designs(
    p: KellyParams, rhos: np.ndarray, xidot: float, model: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A, B, K, T of :func:`_closed_loop_design` at each radius of ``rhos`` (stacked on a
    first axis), the Riccati equations solved together (:func:`_lqr_gains`, about 30 times
    cheaper a design than one ``control.lqr`` each). A radius whose batched solution fails
    a check is designed one by one (``control.lqr``, whose checks name what is wrong)."""
    pairs = [_linearise(p, float(r), xidot, model)[:2] for r in rhos]
    a, b = (np.array(x) for x in zip(*pairs, strict=True))
    Q, R = lqr_weights()
    k, ok = _lqr_gains(a, b, Q, R)
    c = output_matrix()
    acl = a - b @ k
    dc_gain = c @ np.linalg.solve(-acl, b)
    ok &= np.linalg.cond(dc_gain) <= 1e12
    t = np.linalg.inv(np.where(ok[:, None, None], dc_gain, np.eye(2)))
    for j in np.flatnonzero(~ok):
        a[j], b[j], _, k[j], t[j] = _closed_loop_design(p, float(rhos[j]), xidot, model)
    return a, b, k, t


#: largest CARE residual, relative to ``|Q| + |A^T X| + |X G X|``, of a batched solution
CARE_RTOL = 1e-12


def _lqr_gains(
    a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """LQR gains of a stack of plants ``a`` (n, 6, 6), ``b`` (n, 6, 2) with the weights
    ``q``, ``r``: the stable invariant subspace of each Hamiltonian (eigenvectors, one
    batched LAPACK call), then one Newton (Kleinman) step, a Lyapunov equation solved as
    its Kronecker system, which takes the solution to round-off. Returns the gains and,
    per plant, whether the solution passed every check: n stable and n unstable
    Hamiltonian eigenvalues, a finite stabilising X, a relative residual below
    :data:`CARE_RTOL` (a plant that fails is the caller's to design one by one)."""
    n = a.shape[-1]
    at = np.swapaxes(a, -1, -2)
    rinv_bt = np.linalg.solve(r, np.swapaxes(b, -1, -2))
    g = b @ rinv_bt
    ham = np.block([[a, -g], [np.broadcast_to(-q, a.shape), -at]])
    w, v = np.linalg.eig(ham)
    order = np.argsort(w.real, axis=-1)
    ws = np.take_along_axis(w.real, order, axis=-1)
    ok = (ws[:, n - 1] < 0) & (ws[:, n] > 0)
    vs = np.take_along_axis(v, order[:, None, :n], axis=-1)
    v1, v2 = vs[:, :n], vs[:, n:]
    ok &= np.linalg.cond(v1) < 1e10
    v1 = np.where(ok[:, None, None], v1, np.eye(n))
    x = np.swapaxes(np.linalg.solve(np.swapaxes(v1, -1, -2), np.swapaxes(v2, -1, -2)), -1, -2).real
    x = _kleinman_step(a, g, q, 0.5 * (x + np.swapaxes(x, -1, -2)))
    k = rinv_bt @ x
    residual = at @ x + x @ a - x @ g @ x + q
    scale = np.abs(q).max() + np.abs(at @ x).max(axis=(1, 2)) + np.abs(x @ g @ x).max(axis=(1, 2))
    ok &= np.all(np.isfinite(x), axis=(1, 2))
    ok &= np.abs(residual).max(axis=(1, 2)) <= CARE_RTOL * scale
    ok &= np.max(np.linalg.eigvals(a - b @ k).real, axis=-1) < 0
    return k, ok


def _kleinman_step(a: np.ndarray, g: np.ndarray, q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """One Newton step of the Riccati equation ``A^T X + X A - X G X + Q = 0`` from ``x``:
    the Lyapunov equation ``Acl^T X' + X' Acl = -(Q + X G X)``, ``Acl = A - G X``,
    solved as its (n^2 x n^2) Kronecker system for the whole stack."""
    n = a.shape[-1]
    acl_t = np.swapaxes(a - g @ x, -1, -2)
    eye = np.eye(n)
    # vec (row-major) of Acl^T X + X Acl: (Acl^T kron I + I kron Acl^T) vec(X)
    lyap = np.einsum("kij,ab->kiajb", acl_t, eye) + np.einsum("ij,kab->kiajb", eye, acl_t)
    rhs = -(q + x @ g @ x)
    sol = np.linalg.solve(lyap.reshape(-1, n * n, n * n), rhs.reshape(-1, n * n, 1))
    x_new = sol.reshape(-1, n, n)
    return 0.5 * (x_new + np.swapaxes(x_new, -1, -2))
