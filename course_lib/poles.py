"""Pole regions of a control design: the slow (dominant) poles and the design sector.

A pole-placement specification names a region of the s-plane; the design sector of the
course is ``wn_min <= |p| <= wn_max`` with damping ``zeta = -Re(p)/|p| >= zeta_min``.
The vehicle modules (:mod:`course_lib.steering`, whose autopilot of problem P26 is
designed against one) and the plotting helpers (:func:`course_lib.plotting.draw_sector`)
both take it from here.

Examples
--------
>>> poles = [-0.4 + 0.2j, -0.4 - 0.2j, -0.35, -5.0]
>>> slow = slow_poles(poles, 3)                  # the three of smallest magnitude
>>> ok, wn, zeta = sector_check(slow, Sector(0.3, 0.5, 0.7))
>>> ok, [round(float(x), 3) for x in wn]
(True, [0.35, 0.447, 0.447])
>>> sector_check(poles, (0.3, 0.5, 0.7))[0]      # -5 is outside the frequency band
False
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as v

__all__ = ["slow_poles", "Sector", "sector_check"]


@v.checked(poles=v.Array(ndim=1, complex=True), n=v.Integer(minimum=1))
def slow_poles(poles: ArrayLike, n: int = 3) -> np.ndarray:
    """The ``n`` poles of smallest magnitude, sorted by magnitude then imaginary part.

    Parameters
    ----------
    poles : 1-D array of complex
    n : int
        How many (1 <= n <= len(poles)).

    Returns
    -------
    ndarray of complex
    """
    p = np.asarray(poles, dtype=complex)
    if n > p.size:
        raise ValueError(f"n must be <= the number of poles ({p.size}), got {n}")
    order = np.lexsort((np.round(p.imag, 12), np.round(np.abs(p), 12)))
    return p[order[:n]]


@v.checked(
    wn_min=v.Positive(), wn_max=v.Positive(), zeta_min=v.Real(low=-1.0, high=1.0),
    relations=[v.Compare("wn_max", ">", "wn_min")],
)  # fmt: skip
@dataclass(frozen=True)
class Sector:
    """A pole-placement design sector: ``wn_min <= |p| <= wn_max`` and damping
    ``zeta = -Re(p)/|p| >= zeta_min``. Unpacks like the tuple ``(wn_min, wn_max,
    zeta_min)``; wherever a ``sector`` is asked for, that tuple is accepted too.

    Attributes
    ----------
    wn_min, wn_max : float
        Natural-frequency band, 0 < wn_min < wn_max.
    zeta_min : float
        Smallest damping ratio, in [-1, 1].
    """

    wn_min: float
    wn_max: float
    zeta_min: float

    def __iter__(self) -> Iterator[float]:
        return iter((self.wn_min, self.wn_max, self.zeta_min))

    def margins(self, poles: ArrayLike) -> np.ndarray:
        """``wn - wn_min``, ``wn_max - wn`` and ``zeta - zeta_min`` of every pole (a
        (3, n) array: all >= 0 inside the sector)."""
        return _margins(poles, self)


SectorLike = Sector | tuple[float, float, float]
"""A :class:`Sector` or its three numbers ``(wn_min, wn_max, zeta_min)``."""


def _margins(poles: ArrayLike, sector: SectorLike) -> np.ndarray:
    wn_min, wn_max, zeta_min = sector
    p = np.asarray(poles, dtype=complex).reshape(-1)
    wn = np.abs(p)
    zeta = -p.real / np.where(wn > 0, wn, 1.0)
    return np.array([wn - wn_min, wn_max - wn, zeta - zeta_min])


SECTOR = v.Record(of=Sector)
"""The rule of every ``sector`` parameter: a :class:`Sector` or its three numbers."""


@v.checked(poles=v.Array(ndim=1, complex=True), sector=SECTOR)
def sector_check(poles: ArrayLike, sector: SectorLike) -> tuple[bool, np.ndarray, np.ndarray]:
    """Are all ``poles`` in the sector?

    Parameters
    ----------
    poles : 1-D array of complex
    sector : Sector or (wn_min, wn_max, zeta_min)
        The design sector.

    Returns
    -------
    ok : bool
    wn, zeta : ndarray
        ``wn = |p|`` and ``zeta = -Re(p)/|p|``.
    """
    p = np.asarray(poles, dtype=complex)
    wn = np.abs(p)
    zeta = -p.real / np.where(wn > 0, wn, 1.0)
    return bool(np.all(_margins(p, sector) >= 0)), wn, zeta
