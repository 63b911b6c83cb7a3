"""Plotting helpers: the root-locus sector, marked poles, and a fast loop explorer.

The explorer draws root locus, closed-loop step response and Nyquist curve of a unity
feedback loop ``P C(params)`` and redraws by updating its artists (``set_data``) rather
than clearing the axes, so a slider stays responsive.

Examples
--------
>>> from matplotlib.figure import Figure
>>> ax = Figure().add_subplot()
>>> draw_sector(ax, (0.3, 0.5, 0.7))               # the autopilot's pole sector
>>> ax.has_data()
True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np
from numpy.typing import ArrayLike

from ._validate import LTI, Array, Instance, Integer, Positive, Record, checked
from .poles import SECTOR, Sector, SectorLike

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["draw_sector", "mark_poles", "LoopExplorer", "LoopCurves", "loop_curves"]


@checked(sector=SECTOR)
def draw_sector(ax, sector: SectorLike, **kw) -> None:
    """Shade the design sector ``wn_min <= |s| <= wn_max``, damping ``>= zeta_min``.

    Parameters
    ----------
    ax : matplotlib Axes
    sector : Sector or (wn_min, wn_max, zeta_min)
        The design sector (:class:`course_lib.poles.Sector`).
    **kw
        Passed to ``ax.fill``.
    """
    wn_min, wn_max, zeta_min = sector
    phi = np.arccos(zeta_min)  # angle from the negative real axis
    th = np.linspace(np.pi - phi, np.pi + phi, 60)
    xs = np.concatenate([wn_max * np.cos(th), wn_min * np.cos(th[::-1])])
    ys = np.concatenate([wn_max * np.sin(th), wn_min * np.sin(th[::-1])])
    style = {"color": "tab:green", "alpha": 0.15, "label": "design sector"}
    style.update(kw)
    ax.fill(xs, ys, **style)


@checked(poles=Array(ndim=1, complex=True))
def mark_poles(ax, poles: ArrayLike, **kw) -> None:
    """Mark closed-loop poles with large red squares.

    Parameters
    ----------
    ax : matplotlib Axes
    poles : array_like of complex
    **kw
        Overrides of the marker style, passed to ``ax.plot``.
    """
    p = np.asarray(poles)
    style = {"marker": "s", "ms": 8, "ls": "none", "mfc": "none", "mec": "tab:red", "mew": 2}
    style.update(kw)
    ax.plot(p.real, p.imag, **style)


@dataclass(frozen=True)
class LoopCurves:
    """The numbers behind the explorer's three panels for the loop ``L = P C``.

    The result of :func:`loop_curves`. Keys work as on a mapping (``curves["poles"]``),
    for older code; ``rhp_closed == encirclements + rhp_open`` is the Nyquist criterion.

    Attributes
    ----------
    locus : ndarray of complex, shape (n_gains, n_poles)
        Root locus of ``k L`` for ``k`` in the gains.
    poles : ndarray of complex
        Closed-loop poles at ``k = 1``.
    t, y : ndarray
        The closed-loop unit step response.
    nyquist : ndarray of complex
        ``L(j omega)``.
    encirclements : int
        Clockwise encirclements of -1 by python-control's Nyquist contour.
    rhp_open, rhp_closed : int
        Right-half-plane poles of the open and the closed loop.
    """

    locus: np.ndarray
    poles: np.ndarray
    t: np.ndarray
    y: np.ndarray
    nyquist: np.ndarray
    encirclements: int
    rhp_open: int
    rhp_closed: int

    def __getitem__(self, key: str) -> Any:
        if key not in {f.name for f in fields(self)}:
            raise KeyError(key)
        return getattr(self, key)

    def plot(self, ax: Axes | None = None) -> Axes:
        """Draw the Nyquist curve (both signs of omega) and the point -1; returns the Axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw (a new figure's Axes by default).

        Returns
        -------
        matplotlib Axes
        """
        from .notebook import axes_or_new

        ax = axes_or_new(ax)
        ax.plot(self.nyquist.real, self.nyquist.imag, color="tab:blue", label=r"$\omega > 0$")
        ax.plot(self.nyquist.real, -self.nyquist.imag, color="tab:blue", ls="--",
                label=r"$\omega < 0$")  # fmt: skip
        ax.plot([-1], [0], "r+", ms=10, mew=2)
        ax.set(xlabel="Re L (–)", ylabel="Im L (–)", title=f"Nyquist: Z = {self.rhp_closed}")
        return ax


@checked(
    P=LTI(siso=True),
    C=LTI(siso=True, scalar=True),
    gains=Array(ndim=1, min_size=1),
    t=Array(ndim=1, min_size=2, increasing=True, equal_steps=True),
    omega=Array(ndim=1, min_size=1, positive=True),
)
def loop_curves(
    P: ct.TransferFunction | ct.StateSpace,
    C: ct.TransferFunction | ct.StateSpace | float,
    gains: ArrayLike,
    t: ArrayLike,
    omega: ArrayLike,
) -> LoopCurves:
    """The numbers behind the three explorer panels for the loop ``P C``.

    Parameters
    ----------
    P : control.TransferFunction or control.StateSpace
        The SISO plant.
    C : control.TransferFunction or control.StateSpace, or float
        The SISO controller (a number is a static gain).
    gains : 1-D array
        Finite root-locus gains (non-empty).
    t : 1-D array
        Increasing, equally spaced times of the step response (at least two).
    omega : 1-D array
        Finite frequencies > 0 of the Nyquist curve, rad/s (non-empty).

    Returns
    -------
    LoopCurves
        Root locus of ``k P C`` for ``k`` in ``gains``, the closed-loop poles at
        ``k = 1``, the closed-loop unit step, ``L(j omega)``, the encirclements of -1
        and the open- and closed-loop right-half-plane pole counts.
    """
    L = P * C
    # Root locus of the loop with its gain scaled by ``gains`` (1 is the design point).
    locus = ct.root_locus_map(L, gains=gains).loci
    poles = ct.feedback(L, 1).poles()
    nyq = ct.nyquist_response(L, omega=None)
    resp = ct.step_response(ct.feedback(L, 1), t)
    return LoopCurves(
        locus=locus,
        poles=poles,
        t=resp.time,
        y=np.squeeze(resp.outputs),
        nyquist=np.asarray(L(1j * np.asarray(omega))).reshape(-1),
        encirclements=int(nyq.count),
        rhp_open=int(np.sum(np.real(L.poles()) > 0)),
        rhp_closed=int(np.sum(np.real(poles) > 0)),
    )


_LOG_RANGE = Array(shape=(2,), positive=True, increasing=True)  # (low, high), 0 < low < high


@checked(
    P=LTI(siso=True),
    controller=Instance(types=(Callable,), hint="controller(**params) -> TransferFunction"),
    t_final=Positive(),
    gain_range=_LOG_RANGE,
    n_gains=Integer(minimum=10),
    omega=_LOG_RANGE,
    sector=Record(of=Sector, optional=True),
    time_unit=Instance(types=(str,), hint='the unit of time of P, e.g. "s"'),
)
class LoopExplorer:
    """Root locus, step response and Nyquist plot of ``P C(**params)``, redrawn in place.

    Parameters
    ----------
    P : control.TransferFunction or control.StateSpace
        The SISO plant.
    controller : callable
        ``controller(**params) -> TransferFunction``.
    t_final : float
        Length of the step response (> 0).
    gain_range : (float, float)
        Root-locus scale factors relative to the current design (log-spaced),
        ``0 < low < high``.
    n_gains : int
        Number of root-locus gains (>= 10).
    omega : (float, float)
        Frequency range of the Nyquist curve, rad/s (log-spaced), ``0 < low < high``.
    xlim, ylim : (float, float)
        Limits of the root-locus axes.
    sector : Sector or (wn_min, wn_max, zeta_min), optional
        A design sector to shade on the root locus.
    figsize : (float, float)
        Figure size, inches.
    time_unit : str
        The unit of the plant's time, for the axis labels: ``"s"`` (the default) labels
        time ``(s)`` and ``s`` ``(1/s)``; ``"nondimensional"`` labels both nondimensional.
    """

    def __init__(
        self,
        P: ct.TransferFunction,
        controller: Callable[..., ct.TransferFunction],
        t_final: float = 40.0,
        gain_range: tuple[float, float] = (1e-3, 1e3),
        n_gains: int = 160,
        omega: tuple[float, float] = (1e-3, 1e2),
        xlim: tuple[float, float] = (-1.5, 0.5),
        ylim: tuple[float, float] = (-1.0, 1.0),
        sector: SectorLike | None = None,
        figsize: tuple[float, float] = (10.5, 3.4),
        time_unit: str = "s",
    ):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.P = P
        self.controller = controller
        (g_lo, g_hi), (w_lo, w_hi) = gain_range, omega
        self.t = np.linspace(0.0, t_final, 300)
        self.gains = np.logspace(np.log10(g_lo), np.log10(g_hi), n_gains)
        self.omega = np.logspace(np.log10(w_lo), np.log10(w_hi), 300)
        # A bare Figure (not pyplot): the inline backend does not show it by itself, and
        # the explorer renders it with blitting (static background drawn once).
        self.fig = Figure(figsize=figsize, dpi=72)
        self._canvas = FigureCanvasAgg(self.fig)
        self.ax_rl, self.ax_st, self.ax_ny = self.fig.subplots(1, 3)
        ax = self.ax_rl
        if sector is not None:
            draw_sector(ax, sector)
        self._locus_lines: list | None = None
        (self._poles,) = ax.plot([], [], "s", ms=7, mfc="none", mec="tab:red", mew=2,
                                 label="closed-loop poles")  # fmt: skip
        (self._ol_poles,) = ax.plot([], [], "x", color="k", ms=7, label="open-loop poles")
        (self._ol_zeros,) = ax.plot([], [], "o", mfc="none", color="k", ms=7,
                                    label="open-loop zeros")  # fmt: skip
        s_unit = time_unit if time_unit == "nondimensional" else f"1/{time_unit}"
        ax.set(xlim=xlim, ylim=ylim, title="root locus")
        ax.set(xlabel=f"Re s ({s_unit})", ylabel=f"Im s ({s_unit})")
        ax.set_aspect("equal", adjustable="box")
        ax.axhline(0, color="k", lw=0.5)
        ax.axvline(0, color="k", lw=0.5)
        (self._step,) = self.ax_st.plot([], [], color="tab:blue")
        self.ax_st.axhline(1.0, color="k", lw=0.5, ls="--")
        self.ax_st.set(xlim=(0, t_final), ylim=(-0.2, 1.8), title="closed-loop step")
        self.ax_st.set(xlabel=f"time t ({time_unit})", ylabel="output / reference (–)")
        (self._ny_pos,) = self.ax_ny.plot([], [], color="tab:blue", label=r"$\omega > 0$")
        (self._ny_neg,) = self.ax_ny.plot([], [], color="tab:blue", ls="--", label=r"$\omega < 0$")
        self.ax_ny.plot([-1], [0], "r+", ms=10, mew=2)
        self.ax_ny.set(xlim=(-3, 1), ylim=(-2, 2), title="Nyquist")
        self.ax_ny.set(xlabel="Re L (–)", ylabel="Im L (–)")
        self.ax_ny.set_aspect("equal", adjustable="box")
        self._verdict = self.ax_ny.text(0.03, 0.97, "", transform=self.ax_ny.transAxes,
                                        va="top", fontsize=8)  # fmt: skip
        self.fig.tight_layout()
        self.data: LoopCurves | None = None
        self._background: Any = None

    def _dynamic(self) -> list:
        fixed = [self._poles, self._ol_poles, self._ol_zeros, self._step, self._ny_pos,
                 self._ny_neg, self._verdict]  # fmt: skip
        return fixed + list(self._locus_lines or [])

    def png(self) -> bytes:
        """Render the current state to PNG bytes, redrawing only the changing artists."""
        import io

        from PIL import Image

        canvas = self._canvas
        if self._background is None:
            dyn = self._dynamic()
            for a in dyn:
                a.set_visible(False)
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
            for a in dyn:
                a.set_visible(True)
        canvas.restore_region(self._background)
        for a in self._dynamic():
            a.axes.draw_artist(a)
        buf = io.BytesIO()
        Image.fromarray(np.asarray(canvas.buffer_rgba())).save(buf, format="png", compress_level=1)
        return buf.getvalue()

    def update(self, **params) -> LoopCurves:
        """Recompute for ``params`` and update the artists. Returns the numbers drawn."""
        C = self.controller(**params)
        d = loop_curves(self.P, C, self.gains, self.t, self.omega)
        loc = d["locus"]
        if self._locus_lines is None or len(self._locus_lines) != loc.shape[1]:
            if self._locus_lines:
                for ln in self._locus_lines:
                    ln.remove()
            self._locus_lines = [self.ax_rl.plot([], [], color="tab:blue", lw=1.2)[0]
                                 for _ in range(loc.shape[1])]  # fmt: skip
            self._background = None
        for j, ln in enumerate(self._locus_lines or []):
            ln.set_data(loc[:, j].real, loc[:, j].imag)
        L = self.P * C
        zp, pp = L.zeros(), L.poles()
        self._ol_poles.set_data(pp.real, pp.imag)
        self._ol_zeros.set_data(zp.real, zp.imag)
        self._poles.set_data(d["poles"].real, d["poles"].imag)
        self._step.set_data(d["t"], d["y"])
        ny = d["nyquist"]
        self._ny_pos.set_data(ny.real, ny.imag)
        self._ny_neg.set_data(ny.real, -ny.imag)
        stable = d["rhp_closed"] == 0
        self._verdict.set_text(
            f"N = {d['encirclements']} (cw), P = {d['rhp_open']}\n"
            f"Z = N + P = {d['encirclements'] + d['rhp_open']}: "
            + ("stable" if stable else "UNSTABLE")
        )
        self.data = d
        return d

    def redraw(self, **params) -> bytes:
        """``update`` and render to PNG (what one slider move costs). Returns the PNG."""
        self.update(**params)
        return self.png()

    def show(self, **params):
        """For a widget callback: update, render and display the PNG."""
        from IPython.display import Image, display

        display(Image(self.redraw(**params)))
