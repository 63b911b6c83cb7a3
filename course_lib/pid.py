"""One PID controller type for the whole course: ``K(s) = Kp (1 + 1/(Ti s) + Td s/(tau s + 1))``.

The ship autopilots (:func:`course_lib.steering.pid_controller`) and the formation
controller (:class:`course_lib.formation.PID`) are this one type: a frozen dataclass
with the transfer function :meth:`PID.tf`, a state-space realisation :meth:`PID.ss`
(proper controllers only) and the scalar response ``k(s)`` by calling it.

Examples
--------
>>> import numpy as np
>>> k = PID(2.0, Ti=4.0, Td=3.0)
>>> k.label()
'PID (Kp=2, Ti=4, Td=3)'
>>> complex(k(1j)) == 2 * (1 + 1 / 4j + 3j)
True
>>> filtered = PID(2.0, Ti=4.0, Td=3.0, tau=0.1)
>>> bool(np.allclose(filtered.ss()(1j), filtered(1j)))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import ArrayLike

from ._validate import NonNegative, Positive, checked

__all__ = ["PID"]


@checked(Kp=Positive(), Ti=Positive(optional=True, allow_inf=True), Td=NonNegative(),
         tau=NonNegative())  # fmt: skip
@dataclass(frozen=True)
class PID:
    """PID controller ``K(s) = Kp (1 + 1/(Ti s) + Td s / (tau s + 1))``.

    Attributes
    ----------
    Kp : float
        Proportional gain (> 0; a sign or a zero gain is applied by the caller).
    Ti : float or None
        Integral time, s (> 0); None or ``inf`` for no integral action (stored as None).
    Td : float
        Derivative time, s (>= 0).
    tau : float
        Derivative filter time constant, s (>= 0). ``tau = 0`` is the pure (improper)
        derivative of the course notes and of the thesis's StabilTest.m: a loop ``P K``
        with a plant of relative degree >= 2 is still proper
        (:func:`course_lib.formation.loop_transfer` realises it).
    """

    Kp: float = 1.0
    Ti: float | None = None
    Td: float = 0.0
    tau: float = 0.0

    def __post_init__(self) -> None:
        if self.Ti is not None and math.isinf(self.Ti):  # no integral action
            object.__setattr__(self, "Ti", None)

    @property
    def proper(self) -> bool:
        """False for a pure derivative (``Td > 0`` with ``tau = 0``)."""
        return self.Td == 0 or self.tau > 0

    def label(self) -> str:
        """A short name such as ``PI (Kp=1, Ti=2)``."""
        kind = "P" + ("I" if self.Ti is not None else "") + ("D" if self.Td > 0 else "")
        parts = [f"Kp={self.Kp:g}"]
        if self.Ti is not None:
            parts.append(f"Ti={self.Ti:g}")
        if self.Td > 0:
            parts.append(f"Td={self.Td:g}")
            if self.tau > 0:
                parts.append(f"tau={self.tau:g}")
        return f"{kind} ({', '.join(parts)})"

    def __call__(self, s: ArrayLike) -> np.ndarray:
        """The scalar ``k(s)`` at complex points ``s`` (any shape)."""
        s = np.asarray(s, dtype=complex)
        out = np.ones_like(s)
        if self.Ti is not None:
            out = out + 1.0 / (self.Ti * s)
        if self.Td > 0:
            out = out + self.Td * s / (self.tau * s + 1.0)
        return self.Kp * out

    def tf(self) -> ct.TransferFunction:
        """The transfer function ``K(s)`` (minimal; improper when ``tau = 0 < Td``).

        Returns
        -------
        control.TransferFunction
        """
        s = ct.tf("s")
        shape = ct.tf([1.0], [1.0]) + self.Td * s / (self.tau * s + 1)
        if self.Ti is not None:
            shape = shape + 1 / (self.Ti * s)
        return ct.minreal(self.Kp * shape, verbose=False)

    def ss(self) -> ct.StateSpace:
        """A state-space realisation of ``K(s)``.

        Returns
        -------
        control.StateSpace
            States: the integral (if ``Ti``) and the derivative filter (if ``Td``).

        Raises
        ------
        ValueError
            For a pure derivative (``tau = 0 < Td``): ``K`` is improper; use ``tau > 0``
            or realise the loop ``P K`` (:func:`course_lib.formation.loop_transfer`).
        """
        if not self.proper:
            raise ValueError(
                "tau must be > 0 for a state-space PID: a pure derivative (tau = 0) is improper"
            )
        return ct.ss(self.tf())
