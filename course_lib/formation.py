"""Vehicle formations: sensing graphs, the per-eigenvalue stability test, simulation.

One import for the notebooks: every name lives in a module of its own and is
re-exported here.

* :mod:`course_lib.graphs` - interconnection (Laplacian) matrices and their eigenvalues;
* :mod:`course_lib.pid` - the PID controller ``K(s) = k(s) I`` of every vehicle;
* :mod:`course_lib.formation_stability` - the vehicle loop ``G = P K``, the per-eigenvalue
  test (theorem of Fax and Murray) with its brute-force check, gain and delay margins;
* :mod:`course_lib.formation_sim` - targets, gusts and the simulation of N Kelly vehicles;
* :func:`course_lib.notebook.offline_jshtml` - the animation player of the handouts.

Conventions follow the formation thesis: vehicle ``i`` senses vehicle ``j`` when
``adj[i, j]`` is nonzero; the interconnection matrix is the row-normalised Laplacian
``L = I - D^{-1} adj``; the formation loop is ``u = K(s)(Z_ref - (L kron I) Y)`` with
``Y = P(s) u``, stable iff every loop ``det[I + lambda_i P(s) K(s)]``, one per nonzero
eigenvalue ``lambda_i`` of L, is stable.

Examples
--------
>>> import control as ct
>>> lap = laplacian(ring_adjacency(6), normalise=True)
>>> lams = distinct_eigenvalues(ring_eigenvalues(6), include_zero=False)[0]
>>> loop = loop_transfer(ct.ss(ct.tf([1.0], [1.0, 2.0, 1.0])), PID(1.0, 2.0))
>>> all(r.stable for r in verdicts(loop, lams)) == brute_force_stable(loop, lap)
True
"""

from __future__ import annotations

from . import formation_sim, formation_stability, graphs, pid
from .formation_sim import *  # noqa: F403
from .formation_stability import *  # noqa: F403
from .graphs import *  # noqa: F403
from .notebook import offline_jshtml
from .pid import *  # noqa: F403

__all__ = [
    *graphs.__all__,
    *pid.__all__,
    *formation_stability.__all__,
    *formation_sim.__all__,
    "offline_jshtml",
]
