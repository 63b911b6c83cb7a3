"""Simulation of N Kelly vehicles in formation: LQR + T inner loops, a PID formation loop.

The formation command of vehicle i is ``u_i = K(s)(Zref_i - Z_i)``, ``Z = (L kron I) Y``,
``Y_i = [r_i, beta_i]``. The inner loop is the thesis's figure 8:
``F_i = F_nom - K_lqr e_i + T u_i`` with ``e_i = x_i - x_r(t)`` the error from the
reference orbit. The gains are scheduled on the vehicle's reference radius
(:class:`GainSchedule`); the steps of one run (target, command, plant, measurement with
a sensing delay, fixed-step Runge-Kutta) are the named methods of a small simulator
class behind :func:`simulate_formation`.

Examples
--------
>>> import numpy as np
>>> from course_lib import kelly
>>> from course_lib.graphs import formation_offsets, hexagon_target, laplacian, ring_adjacency
>>> from course_lib.pid import PID
>>> params, rho, xidot = kelly.load_params("stabiltest")
>>> lap = laplacian(ring_adjacency(3), normalise=True)
>>> z_ref = formation_offsets(lap, hexagon_target(3, rho))
>>> x0 = np.zeros((3, 6))
>>> x0[:, 0] = [1.5, 2.0, 2.5]
>>> sim = simulate_formation(params, lap, z_ref, x0, PID(1.0, 2.0, 1.0), t_final=2.0)
>>> sim.x.shape, sim.z.shape
((21, 3, 6), (21, 3, 2))
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from matplotlib.axes import Axes
from numpy.typing import ArrayLike

from . import _validate as v
from . import kelly
from .graphs import check_laplacian
from .notebook import axes_or_new
from .pid import PID

__all__ = [
    "FormationSim",
    "GainSchedule",
    "gust_disturbance",
    "simulate_formation",
]

Disturbance = Callable[[float], np.ndarray]


@dataclass
class FormationSim:
    """Result of :func:`simulate_formation` (arrays sampled at the output times).

    Attributes
    ----------
    t : (nt,) array
        Time, s.
    x : (nt, N, 6) array
        Vehicle states ``[r, beta, theta, r', beta', theta']`` (beta, theta unwrapped).
    z : (nt, N, 2) array
        The formation signal ``Z = (L kron I) Y`` with ``Y = [r, beta]``.
    z_ref : (N, 2) array
        The offsets the controller drives Z to.
    command : (nt, N, 2) array
        Formation controller output u (the input of P(s)).
    forces : (nt, N, 2) array
        Fan forces ``[F_R, F_L]``, N.
    min_separation : (nt,) array
        Smallest distance between two vehicle centres, m.
    rho_scheduled : (2,) array
        Smallest and largest reference radius ``rho_ref + u_r`` the gains were
        scheduled on, m (``[rho_ref, rho_ref]`` for a fixed schedule).
    schedule_held : bool
        True when a scheduled radius was outside the designable table, so the gains were
        held at its end (a RuntimeWarning was issued).
    """

    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    z_ref: np.ndarray
    command: np.ndarray
    forces: np.ndarray
    min_separation: np.ndarray
    rho_scheduled: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    schedule_held: bool = False

    def formation_error(self) -> np.ndarray:
        """``max_i |Z_i - Zref_i|`` per channel (r in m, beta in rad) at each output time."""
        return np.max(np.abs(self.z - self.z_ref[None]), axis=1)

    def positions(self) -> np.ndarray:
        """Cartesian centres (nt, N, 2), m."""
        r, b = self.x[..., 0], self.x[..., 1]
        return np.stack([r * np.cos(b), r * np.sin(b)], axis=-1)

    def plot(self, ax: Axes | None = None) -> Axes:
        """The vehicles' paths in the plane (start o, end x).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            The axes to draw the paths on; a new figure by default.

        Returns
        -------
        The Axes drawn on.
        """
        ax = axes_or_new(ax)
        xy = self.positions()
        for i in range(xy.shape[1]):
            (line,) = ax.plot(xy[:, i, 0], xy[:, i, 1], lw=1.0, label=f"vehicle {i + 1}")
            ax.plot(*xy[0, i], "o", color=line.get_color(), ms=4)
            ax.plot(*xy[-1, i], "x", color=line.get_color(), ms=6)
        ax.set_xlabel("x, m")
        ax.set_ylabel("y, m")
        ax.set_aspect("equal", adjustable="datalim")
        return ax


@v.checked(
    rng=v.Instance(types=(np.random.Generator,)),
    n=v.Integer(minimum=1),
    t_final=v.Positive(),
    sigma=v.NonNegative(),
    corr_time=v.Positive(),
    dt=v.Positive(),
)
def gust_disturbance(
    rng: np.random.Generator,
    n: int,
    t_final: float,
    sigma: float,
    corr_time: float = 2.0,
    dt: float = 0.05,
) -> Disturbance:
    """A seeded random force disturbance: a first-order (Ornstein-Uhlenbeck) gust per fan.

    Parameters
    ----------
    rng : numpy Generator
        Seeded (``course_lib.setup()`` returns one).
    n : int
        Number of vehicles.
    t_final : float
        Length of the record, s.
    sigma : float
        Stationary standard deviation of each fan's disturbance force, N (>= 0).
    corr_time : float
        Correlation time, s (> 0).
    dt : float
        Sample spacing of the record, s (> 0); values in between are interpolated.

    Returns
    -------
    callable ``d(t) -> (2, n)`` array of forces added to ``[F_R, F_L]``.
    """
    ts = np.arange(0.0, t_final + 2 * dt, dt)
    phi = np.exp(-dt / corr_time)
    w = np.empty((ts.size, 2, n))
    w[0] = sigma * rng.standard_normal((2, n))
    noise = rng.standard_normal((ts.size, 2, n)) * sigma * np.sqrt(1 - phi**2)
    for k in range(1, ts.size):
        w[k] = phi * w[k - 1] + noise[k]

    def d(t: float) -> np.ndarray:
        k = min(int(t / dt), ts.size - 2)
        a = (t - ts[k]) / dt
        return (1 - a) * w[k] + a * w[k + 1]

    return d


# ---------------------------------------------------------------------------------------
# the gain schedule
# ---------------------------------------------------------------------------------------


#: largest number of designs (radius, omega, model, params) the design cache keeps
DESIGN_CACHE_SIZE = 8192

#: a table designs its rows in aligned blocks of this many radii, one batched Riccati
#: solve a block (a run that reaches one row of a block is likely to reach its neighbours)
DESIGN_BLOCK = 16

_design_cache: OrderedDict[tuple[kelly.KellyParams, float, float, str], tuple[np.ndarray, ...]]
_design_cache = OrderedDict()


def _designs(
    params: kelly.KellyParams, rhos: np.ndarray, omega: float, model: str
) -> list[tuple[np.ndarray, ...]]:
    """K, T, A, B of the LQR design at each radius of ``rhos`` (those of
    :func:`kelly.closed_loop_plant` without its P(s)), read-only arrays.

    Cached by value (``params`` is a frozen dataclass: an equal one finds the same
    entries), least recently used dropped beyond :data:`DESIGN_CACHE_SIZE`; the radii
    not cached yet are designed in one batched Riccati solve
    (:func:`kelly._closed_loop_designs`)."""
    keys = [(params, float(r), float(omega), model) for r in rhos]
    missing = list(dict.fromkeys(key for key in keys if key not in _design_cache))
    if missing:
        radii = np.array([key[1] for key in missing])
        a, b, k, t = kelly._closed_loop_designs(params, radii, omega, model)
        for j, key in enumerate(missing):
            design = (k[j].copy(), t[j].copy(), a[j].copy(), b[j].copy())
            for arr in design:
                arr.setflags(write=False)
            _design_cache[key] = design
    out = []
    for key in keys:
        _design_cache.move_to_end(key)
        out.append(_design_cache[key])
    while len(_design_cache) > DESIGN_CACHE_SIZE:
        _design_cache.popitem(last=False)
    return out


def _design_point(
    params: kelly.KellyParams, rho: float, omega: float, model: str
) -> tuple[np.ndarray, ...]:
    """K, T, A, B of the LQR design at one radius (:func:`_designs`)."""
    return _designs(params, np.array([rho]), omega, model)[0]


def default_rho_grid(rho_ref: float) -> np.ndarray:
    """The default gain-table radii: ``rho_ref/10 .. 2 rho_ref`` in steps of ``rho_ref/20``.

    Parameters
    ----------
    rho_ref : float
        Reference radius, m (> 0).

    Returns
    -------
    (39,) array, m (0.2 .. 4 m by 0.1 m at the thesis's 2 m)
    """
    return np.round(rho_ref * np.arange(0.1, 2.00001, 0.05), 10)


#: the shape of one row of each table of a :class:`GainSchedule` (6 states, 2 fans)
_TABLE_SHAPES = {"K": (2, 6), "T": (2, 2), "M": (6, 6), "N": (6, 2), "B": (6, 2)}

#: the rule of a gain table's radii: at least two, > 0, strictly increasing
RADII = v.Array(ndim=1, min_size=2, positive=True, increasing=True, note=" (sorted, no repeats)")


class GainSchedule:
    """LQR gain K, pre-compensator T and linearisation A, B tabulated over the radius.

    Linear interpolation in a table over ``grid``, like the Simulink blocks ComputeA /
    ComputeB / ComputeKlqr of the thesis (which design at every sample). The radii of
    the table are designed when an interval next to them is first used, in aligned
    blocks of :data:`DESIGN_BLOCK` (one batched Riccati solve a block, cached by value
    across tables and runs), so a table costs about the designs a run reaches. When a
    scheduled radius rises above the table, the table grows at its end spacing to cover
    it (the radii of :meth:`radii`, designed ahead with their block), so the schedule
    is not clamped; below the first radius (towards r = 0, where no orbit exists) the
    gains are held at the first point, with a RuntimeWarning naming
    ``rho_grid``, and :attr:`held` is set.

    Parameters
    ----------
    params : KellyParams
    grid : 1-D array
        Radii, m (> 0, strictly increasing, at least two).
    omega : float
        Angular velocity of the orbit, rad/s (nonzero).
    model : {"thesis", "derived"}
    fixed : float, optional
        Design every table entry at this radius instead (``schedule="fixed"``).
    max_points : int
        Largest table after growing; beyond it the gains are held at the table's end,
        with a RuntimeWarning.
    """

    @v.checked(
        params=v.Instance(types=(kelly.KellyParams,)),
        grid=RADII,
        omega=v.Real(),
        model=v.OneOf(choices=kelly.MODELS),
        fixed=v.Positive(optional=True),
        max_points=v.Integer(minimum=2),
        relations=[v.Compare("omega", "!=", 0.0)],
    )
    def __init__(
        self,
        params: kelly.KellyParams,
        grid: np.ndarray,
        omega: float,
        model: str,
        fixed: float | None = None,
        max_points: int = 2000,
    ) -> None:
        self.params, self.model, self.omega, self.fixed = params, model, omega, fixed
        self.max_points = max_points
        self.held = False
        self._seen = (np.inf, -np.inf)
        self._build(grid)

    @property
    def seen(self) -> np.ndarray:
        """Smallest and largest radius located so far, m (``[inf, -inf]`` before any)."""
        return np.array(self._seen)

    def _build(self, grid: np.ndarray) -> None:
        """Take ``grid`` as the table's radii, no row designed yet: each is designed when
        an interval next to it is first used (:meth:`_ensure`)."""
        self.grid, self.step = grid, np.diff(grid)
        self._end = (grid.size - 1, float(grid[-1]), float(grid[-1] - grid[-2]))
        self._ready = np.zeros(grid.size, bool)
        self._dready = np.zeros(grid.size - 1, bool)
        self._rows = {n: np.full((grid.size, *sh), np.nan) for n, sh in _TABLE_SHAPES.items()}
        self._diffs = {n: np.full((grid.size - 1, *sh), np.nan) for n, sh in _TABLE_SHAPES.items()}

    def radii(self, rows: np.ndarray) -> np.ndarray:
        """The radii of the table's rows ``rows``: those of the grid, and beyond its end
        those the table will have when it grows (at the given grid's end spacing, row j
        at ``grid[-1] + (j - n + 1) step``, rounded to 1e-12 m: one formula, whatever
        steps the table grows by, so a design made ahead is the row's own)."""
        last, end, step = self._end
        beyond = np.round(end + step * (rows - last), 12)
        return np.where(
            rows < self.grid.size, self.grid[np.minimum(rows, self.grid.size - 1)], beyond
        )

    def _extend(self, above: np.ndarray) -> None:
        """Append the radii ``above`` to the grid (their rows designed when used); the
        arrays grow by doubling, so a table grown step by step costs linear time."""
        grid = np.concatenate([self.grid, above])
        self.grid, self.step = grid, np.diff(grid)
        if grid.size > self._ready.size:
            cap = max(grid.size, 2 * self._ready.size)
            self._ready = _grown(self._ready, cap, False)
            self._dready = _grown(self._dready, cap - 1, False)
            self._rows = {n: _grown(t, cap, np.nan) for n, t in self._rows.items()}
            self._diffs = {n: _grown(t, cap - 1, np.nan) for n, t in self._diffs.items()}

    def _design(self, rows: np.ndarray) -> None:
        """Design the table's rows ``rows`` (indices into the grid) not designed yet, with
        the rest of their aligned blocks of :data:`DESIGN_BLOCK` rows (one batched solve)."""
        todo = rows[~self._ready[rows]]
        if todo.size == 0:
            return
        if self.fixed is None:
            starts = np.unique(todo // DESIGN_BLOCK) * DESIGN_BLOCK
            block = (starts[:, None] + np.arange(DESIGN_BLOCK)).ravel()
            block = block[block < max(self.max_points, self.grid.size)]
            inside = block < self.grid.size
            block = block[~inside | ~self._ready[np.where(inside, block, 0)]]
            try:  # the rows beyond the grid (reached if the table grows) are cached now
                designs = _designs(self.params, self.radii(block), self.omega, self.model)
            except ValueError:  # (a row beyond the grid may not be designable: not yet used)
                block = block[block < self.grid.size]
                designs = _designs(self.params, self.grid[block], self.omega, self.model)
            keep = block < self.grid.size
            todo = block[keep]
            designs = [d for d, k in zip(designs, keep, strict=True) if k]
        else:
            designs = _designs(self.params, np.full(todo.size, self.fixed), self.omega, self.model)
        k, t, a, b = (np.array(x) for x in zip(*designs, strict=True))
        new = {"K": k, "T": t, "M": a - b @ k, "N": b @ t, "B": b}
        for name, tab in new.items():
            self._rows[name][todo] = tab
        self._ready[todo] = True

    def _ensure(self, i: np.ndarray) -> None:
        """The intervals ``i`` of the table ready to interpolate in: their end rows
        designed and their differences taken (as ``np.diff`` of the whole table)."""
        fresh = ~self._dready[i]
        if not fresh.any():  # (the common case: every interval used before)
            return
        need = np.unique(i[fresh])
        self._design(np.union1d(need, need + 1))
        for name, tab in self._rows.items():
            self._diffs[name][need] = tab[need + 1] - tab[need]
        self._dready[need] = True

    def table(self, name: str) -> np.ndarray:
        """The whole table ``name`` (K, T, M = A - B K, N = B T or B), one row per radius of
        :attr:`grid` (every row designed now; a run designs only the rows it uses)."""
        self._ensure(np.arange(self.grid.size - 1))
        return self._rows[name][: self.grid.size].copy()

    def _grow(self, low: float, high: float) -> None:
        """Extend the grid upwards at its end spacing to cover ``high``; below the first
        radius (towards r = 0, where no orbit exists) the gains are held, with a warning."""
        grid, step = self.grid, self._end[2]
        n_high = int(np.ceil((high - grid[-1]) / step - 1e-9)) if high > grid[-1] else 0
        n_high = min(n_high, self.max_points - grid.size)
        if n_high > 0:
            self._extend(self.radii(np.arange(grid.size, grid.size + n_high)))
        if (low < self.grid[0] or high > self.grid[-1]) and not self.held:
            self.held = True
            warnings.warn(
                f"rho_grid: a scheduled reference radius ({low:.4g} .. {high:.4g} m) left the "
                f"table {self.grid[0]:.4g} .. {self.grid[-1]:.4g} m; the gains are held at its "
                "end (pass a rho_grid reaching further down)",
                RuntimeWarning,
                stacklevel=2,
            )

    def locate(self, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Table interval ``i`` and weight ``w`` (shape (n, 1, 1)) of each radius."""
        grid, low, high = self.grid, float(rho.min()), float(rho.max())
        if self.fixed is None:
            self._seen = (min(self._seen[0], low), max(self._seen[1], high))
            if high > grid[-1] or (low < grid[0] and not self.held):
                self._grow(low, high)
                grid = self.grid
        rs = np.minimum(np.maximum(rho, grid[0]), grid[-1])
        i = np.minimum(np.searchsorted(grid, rs, side="right") - 1, grid.size - 2)
        self._ensure(i)
        return i, ((rs - grid[i]) / self.step[i])[:, None, None]

    def at(self, name: str, i: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The interpolated table ``name`` (K, T, M = A - B K, N = B T or B) on the
        intervals ``i`` and weights ``w`` of :meth:`locate`."""
        return self._rows[name][i] + w * self._diffs[name][i]


def _grown(arr: np.ndarray, size: int, fill: float | bool) -> np.ndarray:
    """``arr`` with its first axis lengthened to ``size``, the new entries ``fill``."""
    out = np.full((size, *arr.shape[1:]), fill, dtype=arr.dtype)
    out[: arr.shape[0]] = arr
    return out


# ---------------------------------------------------------------------------------------
# one run, in named steps
# ---------------------------------------------------------------------------------------

State = tuple[np.ndarray, np.ndarray, np.ndarray]  # vehicle states, integral, filter


def _axpy(y: State, h: float, k: State) -> State:
    return y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2]


def _rk4_step(
    f: Callable[[float, float, State], State], t: float, k: int, y: State, dt: float
) -> State:
    """One classical Runge-Kutta step of ``y' = f(t, step index, y)``."""
    k1 = f(t, k, y)
    k2 = f(t + dt / 2, k + 0.5, _axpy(y, dt / 2, k1))
    k3 = f(t + dt / 2, k + 0.5, _axpy(y, dt / 2, k2))
    k4 = f(t + dt, k + 1.0, _axpy(y, dt, k3))
    slope = tuple(b1 + 2 * b2 + 2 * b3 + b4 for b1, b2, b3, b4 in zip(k1, k2, k3, k4, strict=True))
    return _axpy(y, dt / 6, (slope[0], slope[1], slope[2]))


@dataclass
class _Options:
    """Checked arguments of :func:`simulate_formation`."""

    params: kelly.KellyParams
    lap: np.ndarray
    z_ref: np.ndarray
    x0: np.ndarray
    controller: PID
    plant: str
    rho_ref: float
    omega_ref: float
    dt: float
    delay: float
    disturbance: Disturbance | None
    beta_ref0: float
    command_limit: np.ndarray | None
    ramp_time: float


class _Simulator:
    """The steps of :func:`simulate_formation` (the arguments are already checked)."""

    def __init__(self, o: _Options, schedule: GainSchedule, n_steps: int) -> None:
        self.o, self.schedule = o, schedule
        self.filtered = o.controller.Td > 0 and o.controller.tau > 0
        self.alpha0, self.u_nom = kelly.equilibrium(o.params, o.rho_ref, o.omega_ref)
        self.z_start = o.lap @ o.x0[:, :2]
        n = o.lap.shape[0]
        self.hist_y, self.hist_yd = np.empty((n_steps + 1, n, 2)), np.empty((n_steps + 1, n, 2))
        self.top = 0
        self.still = np.zeros_like(o.z_ref)  # the rate of a target that does not move
        self.still.setflags(write=False)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The (possibly ramped) offsets and their rate at time t."""
        o = self.o
        if o.ramp_time == 0.0 or t >= o.ramp_time:
            return o.z_ref, self.still
        rate = (o.z_ref - self.z_start) / o.ramp_time
        return self.z_start + rate * t, rate

    def reference(self, t: float) -> np.ndarray:
        """The reference orbit's state at time t."""
        o = self.o
        b_r = o.beta_ref0 + o.omega_ref * t
        return np.array([o.rho_ref, b_r, b_r + self.alpha0, 0.0, o.omega_ref, o.omega_ref])

    def command(self, t: float, zm: np.ndarray, zdm: np.ndarray, y: State) -> np.ndarray:
        """The PID formation command u from the measured Z, Z' and the PID states."""
        k, lim = self.o.controller, self.o.command_limit
        z_t, zdot_t = self.target(t)
        err = z_t - zm
        out = err
        if k.Ti is not None:
            out = out + y[1] / k.Ti
        if k.Td > 0:
            out = out + (k.Td / k.tau * (err - y[2]) if self.filtered else k.Td * (zdot_t - zdm))
        out = k.Kp * out
        return out if lim is None else np.clip(out, -lim, lim)

    def measure(self, kf: float, y: State) -> tuple[np.ndarray, np.ndarray]:
        """``(L kron I) Y`` and its rate, ``delay`` s old (interpolated in the history)."""
        lap, lag = self.o.lap, self.o.delay / self.o.dt
        ys, yds = y[0][:, :2], y[0][:, 3:5]
        if lag == 0:
            return lap @ ys, lap @ yds
        kd = kf - lag
        if kd <= 0:
            return lap @ self.hist_y[0], lap @ self.hist_yd[0]
        k0 = int(np.floor(kd))
        if k0 >= self.top:
            return lap @ self.hist_y[self.top], lap @ self.hist_yd[self.top]
        a = kd - k0
        y0 = (1 - a) * self.hist_y[k0] + a * self.hist_y[k0 + 1]
        yd0 = (1 - a) * self.hist_yd[k0] + a * self.hist_yd[k0 + 1]
        return lap @ y0, lap @ yd0

    def _forces(
        self, t: float, xs: np.ndarray, u: np.ndarray, i: np.ndarray, w: np.ndarray
    ) -> np.ndarray:
        """Fan forces ``F_nom - K e + T u (+ gust)`` of the inner loops."""
        e = xs if self.o.plant == "lpv" else xs - self.reference(t)[None]
        kk, tt = self.schedule.at("K", i, w), self.schedule.at("T", i, w)
        f = self.u_nom[None] - (kk @ e[:, :, None] - tt @ u[:, :, None])[:, :, 0]
        return f if self.o.disturbance is None else f + self._gust(t)

    def _gust(self, t: float) -> np.ndarray:
        assert self.o.disturbance is not None
        return np.asarray(self.o.disturbance(t)).T

    def derivatives(self, t: float, kf: float, y: State) -> State:
        """``(x', xi', q')``: the plant (LPV or equation 3), the integral, the filter."""
        xs, _, q = y
        zm, zdm = self.measure(kf, y)
        u = self.command(t, zm, zdm, y)
        i, w = self.schedule.locate(self.o.rho_ref + u[:, 0])
        if self.o.plant == "lpv":
            mm, nn = self.schedule.at("M", i, w), self.schedule.at("N", i, w)
            xdot = (mm @ xs[:, :, None] + nn @ u[:, :, None])[:, :, 0]
            if self.o.disturbance is not None:
                xdot = xdot + (self.schedule.at("B", i, w) @ self._gust(t)[:, :, None])[:, :, 0]
        else:
            xdot = kelly._polar_rhs(xs.T, self._forces(t, xs, u, i, w).T, self.o.params).T
        err = self.target(t)[0] - zm
        err_i, lim = err, self.o.command_limit
        if lim is not None:  # conditional integration (anti-windup)
            err_i = np.where((np.abs(u) >= lim) & (np.sign(err) == np.sign(u)), 0.0, err)
        qdot = (err - q) / self.o.controller.tau if self.filtered else self.still
        return xdot, err_i, qdot

    def sample(self, t: float, k: int, y: State) -> tuple[np.ndarray, ...]:
        """The outputs at one time: state, Z, command, forces, smallest separation."""
        xs = y[0]
        xa = xs if self.o.plant == "nonlinear" else xs + self.reference(t)[None]
        zm, zdm = self.measure(k, y)
        u = self.command(t, zm, zdm, y)
        i, w = self.schedule.locate(self.o.rho_ref + u[:, 0])
        xy = np.column_stack([xa[:, 0] * np.cos(xa[:, 1]), xa[:, 0] * np.sin(xa[:, 1])])
        gaps = np.sqrt(np.sum((xy[:, None, :] - xy[None, :, :]) ** 2, axis=-1))
        np.fill_diagonal(gaps, np.inf)
        return xa.copy(), self.o.lap @ xs[:, :2], u, self._forces(t, xs, u, i, w), gaps.min()

    def initial(self) -> State:
        """Integrated state at t = 0: absolute x (nonlinear) or the error e (LPV)."""
        o = self.o
        xs = o.x0.copy() if o.plant == "nonlinear" else o.x0 - self.reference(0.0)[None]
        n = xs.shape[0]
        q = o.z_ref - o.lap @ xs[:, :2] if self.filtered else np.zeros((n, 2))
        self.hist_y[0], self.hist_yd[0] = xs[:, :2], xs[:, 3:5]
        return xs, np.zeros((n, 2)), q

    def run(self, n_steps: int, every: int) -> FormationSim:
        """Integrate ``n_steps`` steps of ``dt``, sampling every ``every`` steps."""
        o, y = self.o, self.initial()
        times, rows = [], []
        for k in range(n_steps + 1):
            t = k * o.dt
            if k % every == 0:
                times.append(t)
                rows.append(self.sample(t, k, y))
            if k == n_steps:
                break
            y = _rk4_step(self.derivatives, t, k, y, o.dt)
            radius = y[0][:, 0] if o.plant == "nonlinear" else y[0][:, 0] + o.rho_ref
            if not np.all(np.isfinite(y[0])) or (o.plant == "nonlinear" and np.any(radius <= 0)):
                raise RuntimeError(
                    "the simulation left the model's domain (r <= 0 or overflow) at "
                    f"t = {t + o.dt:.4g} s"
                )
            self.hist_y[k + 1], self.hist_yd[k + 1] = y[0][:, :2], y[0][:, 3:5]
            self.top = k + 1
        cols = [np.array(c) for c in zip(*rows, strict=True)]
        table = self.schedule
        seen = np.full(2, o.rho_ref) if table.fixed is not None else table.seen.copy()
        return FormationSim(
            np.array(times),
            cols[0],
            cols[1],
            o.z_ref,
            cols[2],
            cols[3],
            cols[4],
            rho_scheduled=seen,
            schedule_held=table.held,
        )


def _shapes_and_relations(
    lap: ArrayLike,
    z_ref: ArrayLike,
    x0: ArrayLike,
    controller: PID,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The checks of :func:`simulate_formation` that relate two arguments."""
    lap_m = check_laplacian(lap)
    n = lap_m.shape[0]
    z = v.finite_array("z_ref", z_ref, shape=(n, 2))
    x = v.finite_array("x0", x0, shape=(n, 6))
    if np.any(x[:, 0] <= 0):
        raise ValueError("x0: every initial radius x0[:, 0] must be > 0")
    if controller.Td > 0 and controller.tau > 0 and dt > controller.tau / 2:
        raise ValueError(f"dt must be <= tau/2 = {controller.tau / 2:g} s (filtered derivative)")
    return lap_m, z, x


@v.checked(
    params=v.Instance(types=(kelly.KellyParams,)),
    controller=v.Instance(types=(PID,)),
    plant=v.OneOf(choices=("lpv", "nonlinear")),
    model=v.OneOf(choices=kelly.MODELS),
    rho_ref=v.Positive(),
    omega_ref=v.Real(),
    t_final=v.Positive(),
    dt=v.Positive(),
    schedule=v.OneOf(choices=("reference", "fixed")),
    rho_grid=replace(RADII, optional=True),
    delay=v.NonNegative(),
    disturbance=v.Instance(types=(Callable,), optional=True, hint="d(t) -> (2, N) forces"),
    output_every=v.Positive(),
    beta_ref0=v.Real(),
    command_limit=v.Array(shape=(2,), positive=True, optional=True),
    ramp_time=v.NonNegative(),
    relations=[v.Compare("omega_ref", "!=", 0.0)],
)
def simulate_formation(
    params: kelly.KellyParams,
    lap: ArrayLike,
    z_ref: ArrayLike,
    x0: ArrayLike,
    controller: PID,
    *,
    plant: str = "lpv",
    model: str = "thesis",
    rho_ref: float = 2.0,
    omega_ref: float = 0.2,
    t_final: float = 60.0,
    dt: float = 0.05,
    schedule: str = "reference",
    rho_grid: ArrayLike | None = None,
    delay: float = 0.0,
    disturbance: Disturbance | None = None,
    output_every: float = 0.1,
    beta_ref0: float = 0.0,
    command_limit: ArrayLike | None = None,
    ramp_time: float = 0.0,
) -> FormationSim:
    """Simulate N Kelly vehicles with LQR + T inner loops and a PID formation loop.

    The reference orbit has radius ``rho_ref``, phase ``beta_ref0 + omega_ref t`` and
    heading phase + alpha0. K_lqr and T (and, for ``plant="lpv"``, A and B) are scheduled
    on the vehicle's *reference radius* ``rho_s = rho_ref + u_r,i`` and on ``omega_ref``
    (:class:`GainSchedule`); ``schedule="fixed"`` keeps the design at ``rho_ref``.

    Two plants: ``"lpv"``, the scheduled linearisation ``e' = A(rho_s) e + B(rho_s) F_e``
    that the thesis's Simulink model integrates, and ``"nonlinear"``, equation 3 itself.
    The derivative of the formation error is the exact ``-(L kron I) Y'`` when
    ``controller.tau == 0``, otherwise a filter state. Integration: classical fixed-step
    Runge-Kutta (step ``dt``), which also carries the sensing delay (neighbour
    information ``delay`` s old, interpolated in the history).

    Parameters
    ----------
    params : KellyParams
    lap : (N, N) array
        Interconnection matrix.
    z_ref : (N, 2) array
        Offsets ``[z_r, z_beta]`` (e.g. :func:`formation_offsets` of a target).
    x0 : (N, 6) array
        Initial states ``[r, beta, theta, r', beta', theta']`` (absolute); radii > 0.
    controller : PID
    plant : {"lpv", "nonlinear"}
    model : {"thesis", "derived"}
        Linearisation used for the LQR design (and the LPV plant).
    rho_ref : float
        Reference radius, m (> 0).
    omega_ref : float
        Reference angular velocity, rad/s (nonzero).
    t_final : float
        Duration, s (> 0).
    dt : float
        Integration step, s (> 0; <= tau / 2 when the derivative is filtered).
    schedule : {"reference", "fixed"}
    rho_grid : 1-D array, optional
        Radii of the gain table, m (> 0, strictly increasing, at least two); default
        :func:`default_rho_grid` of ``rho_ref`` (``rho_ref/10 .. 2 rho_ref`` by
        ``rho_ref/20``). The table grows at its end spacing when a scheduled radius
        rises above it; below it the gains are held, with a RuntimeWarning (see
        :class:`GainSchedule` and ``FormationSim.schedule_held``).
    delay : float
        Sensing delay of the formation signal, s (>= 0).
    disturbance : callable, optional
        ``d(t) -> (2, N)`` force added to the fan forces (e.g. :func:`gust_disturbance`).
    output_every : float
        Output sample spacing, s (> 0, rounded to a multiple of dt).
    beta_ref0 : float
        Phase of the reference orbit at t = 0, rad.
    command_limit : (2,) array, optional
        Saturation ``|u_r| <= limit[0]`` m, ``|u_beta| <= limit[1]`` rad of the formation
        command, with conditional integration (anti-windup). None: no saturation.
    ramp_time : float
        If > 0, the reference moves linearly from the initial formation signal
        ``(L kron I) Y(0)`` to ``z_ref`` over ``ramp_time`` s (>= 0).

    Returns
    -------
    FormationSim

    Raises
    ------
    ValueError
        Bad arguments (reference radius <= 0, non-Laplacian L, unsorted rho_grid, ...).
    RuntimeError
        The nonlinear plant left its domain (a radius <= 0 or an overflow).
    """
    lim = None if command_limit is None else np.asarray(command_limit, dtype=float)
    lap_m, z, x = _shapes_and_relations(lap, z_ref, x0, controller, dt)
    o = _Options(
        params,
        lap_m,
        z,
        x,
        controller,
        plant,
        rho_ref,
        omega_ref,
        dt,
        delay,
        disturbance,
        beta_ref0,
        lim,
        ramp_time,
    )
    grid = default_rho_grid(rho_ref) if rho_grid is None else np.asarray(rho_grid)
    if schedule == "fixed":
        table = GainSchedule(
            params, np.array([rho_ref, rho_ref + 1.0]), omega_ref, model, fixed=rho_ref
        )
    else:
        table = GainSchedule(params, grid, omega_ref, model)
    n_steps = int(round(t_final / o.dt))
    sim = _Simulator(o, table, n_steps)
    return sim.run(n_steps, max(1, int(round(output_every / o.dt))))
