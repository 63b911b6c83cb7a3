"""Sensing graphs of a vehicle formation: Laplacians, their eigenvalues, the targets.

Conventions follow the formation thesis: vehicle ``i`` senses vehicle ``j`` when the
adjacency entry ``adj[i, j]`` is nonzero (an arc directed *towards* ``i``). The
interconnection matrix of the thesis is the row-normalised Laplacian
``L = I - D^{-1} adj``, so that ``z_i = y_i - mean of the sensed y_j`` (for the ring of
six this is the thesis's H); ``normalise=False`` gives the plain ``L = D - adj``.

Examples
--------
>>> import numpy as np
>>> lap = laplacian(ring_adjacency(6), normalise=True)
>>> lap[0, :3].tolist()
[1.0, -0.5, 0.0]
>>> vals, counts = distinct_eigenvalues(np.linalg.eigvalsh(lap))
>>> (np.round(vals, 12) + 0.0).tolist(), counts.tolist()
([0.0, 0.5, 1.5, 2.0], [1, 2, 2, 1])
>>> distinct_eigenvalues(ring_eigenvalues(6), include_zero=False)[1].tolist()
[2, 2, 1]
"""

from __future__ import annotations

from collections.abc import Hashable

import networkx as nx
import numpy as np
from numpy.typing import ArrayLike

from . import _validate as v
from ._validate import Array, Boolean, Integer, OneOf, Positive, Real, checked

__all__ = [
    "laplacian",
    "check_laplacian",
    "ring_adjacency",
    "ring_eigenvalues",
    "interconnection",
    "distinct_eigenvalues",
    "formation_offsets",
    "hexagon_target",
    "clock_hand_target",
]


def _edge_weight(a: Hashable, b: Hashable, data: dict) -> float:
    """The ``weight`` of the edge a-b (1 if absent) as a float, or ValueError naming it."""
    w = data.get("weight", 1.0)
    try:
        return v.finite_scalar("graph", w)
    except ValueError as exc:
        raise ValueError(
            f"graph: the weight of edge {a!r}-{b!r} must be a finite number >= 0, got {w!r}"
        ) from exc


def _adjacency_from(graph: ArrayLike | nx.Graph) -> np.ndarray:
    """The adjacency matrix of a networkx graph (an arc a -> b: b senses a) or an array."""
    if not isinstance(graph, nx.Graph):
        return v.square_matrix("adjacency", graph)
    nodes = list(graph.nodes)
    adj = np.zeros((len(nodes), len(nodes)))
    index = {node: k for k, node in enumerate(nodes)}
    for a, b, data in graph.edges(data=True):
        w = _edge_weight(a, b, data)
        adj[index[b], index[a]] = w
        if not graph.is_directed():
            adj[index[a], index[b]] = w
    return adj


def _require_spanning_tree(adj: np.ndarray, name: str) -> None:
    """Information flows j -> i along adj[i, j] != 0; a spanning tree exists iff the
    condensation of that flow graph has exactly one source. ValueError naming ``name``
    if there is none (the formation cannot be reached)."""
    g = nx.DiGraph()
    g.add_nodes_from(range(adj.shape[0]))
    ii, jj = np.nonzero(adj)
    g.add_edges_from(zip(jj.tolist(), ii.tolist(), strict=True))
    cond = nx.condensation(g)
    if sum(1 for c in cond.nodes if cond.in_degree(c) == 0) != 1:
        raise ValueError(f"{name}: the sensing graph is disconnected (it has no spanning tree)")


@checked(normalise=Boolean())
def laplacian(graph: ArrayLike | nx.Graph, *, normalise: bool) -> np.ndarray:
    """Interconnection (Laplacian) matrix of a sensing graph, row-normalised or plain.

    Parameters
    ----------
    graph : (N, N) array or networkx.Graph / DiGraph
        Adjacency: ``adj[i, j] > 0`` when vehicle i senses vehicle j (weights allowed,
        diagonal must be zero). For a DiGraph an arc ``j -> i`` means i senses j; an
        undirected Graph senses both ways. Edge weights are the ``weight`` attribute.
    normalise : bool, keyword only (no default: the two conventions differ)
        True (the thesis's interconnection matrix): ``L = I - D^{-1} adj`` with D the
        row sums, so each row is an average; False: the plain graph Laplacian
        ``L = D - adj`` (networkx's ``laplacian_matrix``).

    Returns
    -------
    L : (N, N) array
        Rows sum to zero.

    Raises
    ------
    ValueError
        Non-square or negative adjacency, a non-numeric edge weight, or a graph
        without a spanning tree (the formation cannot be reached). A single leader that
        senses nobody is allowed (its row is zero).
    """
    adj = _adjacency_from(graph)
    n = adj.shape[0]
    if n < 2:
        raise ValueError(f"adjacency must describe at least 2 vehicles, got {n}")
    if np.any(adj < 0):
        raise ValueError("adjacency must have nonnegative weights")
    if np.any(np.diag(adj) != 0):
        raise ValueError("adjacency must have a zero diagonal (a vehicle does not sense itself)")
    _require_spanning_tree(adj, "adjacency")
    deg = adj.sum(axis=1)
    if not normalise:
        return np.diag(deg) - adj
    safe = np.where(deg > 0, deg, 1.0)  # a leader that senses nobody gets a zero row
    return np.diag((deg > 0).astype(float)) - adj / safe[:, None]


@checked(tol=Positive())
def check_laplacian(lap: ArrayLike, tol: float = 1e-9) -> np.ndarray:
    """Validate an interconnection matrix: square, real, rows summing to zero,
    nonpositive off-diagonal entries, connected (a spanning tree).

    Parameters
    ----------
    lap : (N, N) array
    tol : float
        Tolerance on the row sums, relative to ``1 + max |L|`` (> 0).

    Returns
    -------
    L : (N, N) float array

    Raises
    ------
    ValueError
        Naming the failed property.
    """
    lap = v.square_matrix("L", lap)
    rows = lap.sum(axis=1)
    scale = 1.0 + np.max(np.abs(lap))
    if np.any(np.abs(rows) > tol * scale):
        raise ValueError(
            "L must be a Laplacian: its rows must sum to zero, "
            f"worst row sum {np.max(np.abs(rows)):.3g}"
        )
    off = lap - np.diag(np.diag(lap))
    if np.any(off > tol * scale):
        raise ValueError("L must be a Laplacian: off-diagonal entries must be <= 0")
    _require_spanning_tree(-off, "L")
    return lap


@checked(n=Integer(minimum=3))
def ring_adjacency(n: int) -> np.ndarray:
    """Each of ``n`` vehicles senses its two index-wise neighbours.

    Parameters
    ----------
    n : int
        Number of vehicles (>= 3).

    Returns
    -------
    adj : (n, n) array of 0 and 1
    """
    adj = np.zeros((n, n))
    k = np.arange(n)
    adj[k, (k + 1) % n] = 1.0
    adj[k, (k - 1) % n] = 1.0
    return adj


@checked(n=Integer(minimum=3))
def ring_eigenvalues(n: int) -> np.ndarray:
    """Closed-form eigenvalues ``1 - cos(2 pi k / n)``, k = 0 .. n-1, of the normalised
    Laplacian of :func:`ring_adjacency` (n >= 3); the first is the zero eigenvalue.

    Parameters
    ----------
    n : int
        Number of vehicles on the ring, >= 3.

    Returns
    -------
    (n,) array
    """
    return 1.0 - np.cos(2.0 * np.pi * np.arange(n) / n)


@checked(k=Integer(minimum=1))
def interconnection(lap: ArrayLike, k: int = 2) -> np.ndarray:
    """``L kron I_k``: the interconnection acting on k outputs per vehicle.

    Parameters
    ----------
    lap : (N, N) array
        Interconnection matrix (checked by :func:`check_laplacian`).
    k : int
        Outputs per vehicle (>= 1).

    Returns
    -------
    (N k, N k) array
    """
    lap = check_laplacian(lap)
    return np.kron(lap, np.eye(k))


@checked(eig=Array(ndim=1, complex=True), tol=Positive(), include_zero=Boolean())
def distinct_eigenvalues(
    eig: ArrayLike, tol: float = 1e-8, *, include_zero: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Distinct values of an eigenvalue list (real or complex) and their multiplicities.

    Parameters
    ----------
    eig : 1-D array
        Eigenvalues (e.g. ``np.linalg.eigvals(L)`` or :func:`ring_eigenvalues`).
    tol : float
        Values closer than ``tol (1 + |value|)`` are one (> 0).
    include_zero : bool, keyword only
        False drops the value within ``tol`` of zero (the common mode of a Laplacian),
        which leaves the gains that
        :func:`course_lib.formation.verdicts` takes; True (default) keeps it.

    Returns
    -------
    values : array, sorted by real then imaginary part
    counts : int array
    """
    e = np.asarray(eig, dtype=complex)
    e = e[np.lexsort((np.round(e.imag / tol), np.round(e.real / tol)))]
    vals: list[complex] = []
    counts: list[int] = []
    for x in e:
        if vals and abs(x - vals[-1]) <= tol * (1 + abs(x)):
            counts[-1] += 1
        else:
            vals.append(complex(x))
            counts.append(1)
    out, num = np.array(vals), np.array(counts, dtype=int)
    if not include_zero:
        keep = np.abs(out) > tol
        out, num = out[keep], num[keep]
    if np.all(np.abs(out.imag) <= tol):
        out = out.real.copy()
    return out, num


def formation_offsets(lap: ArrayLike, y_target: ArrayLike) -> np.ndarray:
    """Z_ref = (L kron I_2) Y_target: the offsets the formation controller must reach.

    Parameters
    ----------
    lap : (N, N) array
    y_target : (N, 2) array
        Target ``[r_i, beta_i]`` of each vehicle (beta unwrapped, rad).

    Returns
    -------
    z_ref : (N, 2) array
    """
    lap = check_laplacian(lap)
    y = v.finite_array("y_target", y_target, shape=(lap.shape[0], 2))
    return lap @ y


@checked(n=Integer(minimum=2), radius=Positive(), beta0=Real(), direction=OneOf(choices=(-1, 1)))
def hexagon_target(n: int, radius: float, beta0: float = 0.0, direction: int = -1) -> np.ndarray:
    """Targets ``[r_i, beta_i]`` of n vehicles equally spaced on a circle.

    ``beta_i = beta0 + direction * 2 pi i / n`` (i = 1..n); ``direction = -1`` numbers the
    vehicles clockwise, which reproduces the signs of the thesis's Z_ref (pi for vehicle
    1, -pi for vehicle n).

    Parameters
    ----------
    n : int
        Number of vehicles (>= 2).
    radius : float
        Circle radius, m (> 0).
    beta0 : float
        Phase offset, rad (finite).
    direction : {-1, 1}

    Returns
    -------
    (n, 2) array
    """
    i = np.arange(1, n + 1)
    return np.column_stack([np.full(n, radius), beta0 + direction * 2 * np.pi * i / n])


@checked(n=Integer(minimum=2), r_first=Positive(), spacing=Real(), beta=Real())
def clock_hand_target(n: int, r_first: float, spacing: float, beta: float = 0.0) -> np.ndarray:
    """Targets of n vehicles on one ray ("hand of a clock"): ``r_i = r_first + (i-1) spacing``.

    Parameters
    ----------
    n : int
        How many vehicles (at least 2).
    r_first, spacing : float
        Radius of the first vehicle (> 0) and radial spacing (every ``r_i > 0``), m.
    beta : float
        Angle of the ray, rad (finite).

    Returns
    -------
    (n, 2) array of ``[r_i, beta]``
    """
    r = r_first + spacing * np.arange(n)
    if np.any(r <= 0):
        raise ValueError("r_first and spacing give a radius <= 0")
    return np.column_stack([r, np.full(n, float(beta))])
