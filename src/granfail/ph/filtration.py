"""Superlevel flag-complex filtration of a weighted graph, computed with ripser.

An edge enters at its weight, a node at the largest weight of its edges, a triangle when its
weakest edge is present (SPEC section 6). Ripser computes sublevel filtrations and stores
distances in float32, which would merge forces that differ by less than one part in 1e7 and
cannot hold ``max - f`` for small ``f``. So the weights are replaced by their *rank* in
decreasing order (1 for the largest distinct weight): integers up to 2**24 are exact in float32,
the order (hence the filtration) is preserved exactly, ties stay ties, and every birth and death
ripser returns is mapped back to the exact float64 weight of its rank.

Loops that provably never die (an edge in no triangle closing a cycle) are split off before
ripser and added back as essential beta_1 points (see :mod:`granfail.ph._free_edges`).

Nodes without edges are not in the complex (they have no weight to enter at) and produce no
point; a component's essential class is born at its largest weight.
"""

from __future__ import annotations

import numpy as np
from ripser import ripser
from scipy import sparse

try:  # ripser.py's compiled core: calling it directly skips a re-sort and copies (~3 ms at 2,500 beads)
    from pyRipser import doRipsFiltrationDMSparse as _ripser_sparse
except ImportError:  # pragma: no cover - layout of other ripser.py versions
    _ripser_sparse = None

from ..errors import ConfigError
from ._free_edges import free_positive_edges
from .diagram import PersistenceDiagram

#: Largest number of distinct weights whose ranks are exact in float32.
MAX_DISTINCT_WEIGHTS = 2**24


def _check_edges(i: np.ndarray, j: np.ndarray, w: np.ndarray, n_nodes: int | None):
    i = np.asarray(i, dtype=np.int64).ravel()
    j = np.asarray(j, dtype=np.int64).ravel()
    w = np.asarray(w, dtype=np.float64).ravel()
    if not (i.size == j.size == w.size):
        raise ConfigError(f"edge arrays differ in length: {i.size}, {j.size}, {w.size} (i, j, weights)")
    bad = ~np.isfinite(w)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ConfigError(f"weight of edge {k} is {float(w[k])!r}; weights must be finite")
    if np.any(w < 0):
        k = int(np.flatnonzero(w < 0)[0])
        raise ConfigError(f"weight of edge {k} is {float(w[k])!r}; weights must be >= 0")
    if np.any(i == j):
        k = int(np.flatnonzero(i == j)[0])
        raise ConfigError(f"edge {k} joins node {int(i[k])} to itself; self-loops are not allowed")
    if i.size and min(i.min(), j.min()) < 0:
        raise ConfigError(f"negative node index {int(min(i.min(), j.min()))}")
    if n_nodes is not None and i.size and max(i.max(), j.max()) >= n_nodes:
        raise ConfigError(f"node index {int(max(i.max(), j.max()))} is out of range for n_nodes = {n_nodes}")
    return i, j, w


def flag_diagrams(i: np.ndarray, j: np.ndarray, weights: np.ndarray, *, maxdim: int = 1,
                  n_nodes: int | None = None) -> list[PersistenceDiagram]:
    """Diagrams of dimensions ``0..maxdim`` of the superlevel flag filtration of a weighted graph.

    Parameters
    ----------
    i, j : array of int, shape (M,)
        Edge end nodes (any order, each edge once).
    weights : array of float, shape (M,)
        Edge weights, finite and ``>= 0``.
    maxdim : int
        Highest homology dimension.
    n_nodes : int, optional
        Number of nodes, only to check the indices.

    Returns
    -------
    list of PersistenceDiagram
        Index ``k`` holds dimension ``k``.
    """
    if int(maxdim) != maxdim or maxdim < 0:
        raise ConfigError(f"maxdim = {maxdim!r}; must be a non-negative integer")
    maxdim = int(maxdim)
    i, j, w = _check_edges(i, j, weights, n_nodes)
    if w.size == 0:
        empty = np.zeros(0)
        return [PersistenceDiagram(k, empty, empty.copy(), np.zeros(0, bool), w) for k in range(maxdim + 1)]
    # Ranks in decreasing weight: values[r - 1] is the weight of rank r.
    neg_values, inverse = np.unique(-w, return_inverse=True)
    if neg_values.size >= MAX_DISTINCT_WEIGHTS:
        raise ConfigError(f"{neg_values.size} distinct weights; ranks are exact in ripser's float32 only "
                          f"below {MAX_DISTINCT_WEIGHTS}")
    values = -neg_values
    rank = inverse.astype(np.int64) + 1
    # Relabel the nodes that have edges to 0..n-1 (isolated nodes are not in the complex).
    nodes, local = np.unique(np.concatenate([i, j]), return_inverse=True)
    n = nodes.size
    li, lj = local[: i.size], local[i.size:]
    lo, hi = np.minimum(li, lj), np.maximum(li, lj)
    birth = np.full(n, rank.max(), dtype=np.int64)
    np.minimum.at(birth, lo, rank)
    np.minimum.at(birth, hi, rank)
    # Loops that provably never die are split off (module _free_edges); ripser gets the rest.
    free = free_positive_edges(n, lo, hi, np.argsort(rank, kind="stable"))
    free_births = values[rank[free] - 1]
    keep = ~free
    lo, hi, rank = lo[keep], hi[keep], rank[keep]
    # Upper triangle for the edges, the diagonal for the node births, in lexicographic order.
    rows = np.concatenate([lo, np.arange(n)])
    cols = np.concatenate([hi, np.arange(n)])
    data = np.concatenate([rank, birth])
    order = np.argsort(rows * n + cols, kind="stable")
    dgms = _run_ripser(rows[order], cols[order], data[order], n, maxdim)
    out = []
    for k, d in enumerate(dgms):
        d = np.asarray(d, dtype=np.float64).reshape(-1, 2)
        ess = ~np.isfinite(d[:, 1])
        b_rank = np.rint(d[:, 0]).astype(np.int64)
        d_rank = np.where(ess, 1, np.rint(np.where(ess, 1, d[:, 1]))).astype(np.int64)
        births = values[b_rank - 1]
        deaths = np.where(ess, 0.0, values[d_rank - 1])
        if k == 1:
            births = np.concatenate([births, free_births])
            deaths = np.concatenate([deaths, np.zeros(free_births.size)])
            ess = np.concatenate([ess, np.ones(free_births.size, bool)])
        out.append(PersistenceDiagram(k, births, deaths, ess, w))
    return out


def _run_ripser(rows: np.ndarray, cols: np.ndarray, data: np.ndarray, n: int, maxdim: int) -> list[np.ndarray]:
    if _ripser_sparse is not None:
        res = _ripser_sparse(rows.astype(np.int32), cols.astype(np.int32), data.astype(np.float32),
                             n, maxdim, np.inf, 2, False)
        return [np.asarray(d, dtype=np.float64).reshape(-1, 2) for d in res["births_and_deaths_by_dim"]]
    dm = sparse.coo_matrix((data.astype(np.float64), (rows, cols)), shape=(n, n))
    return ripser(dm, distance_matrix=True, maxdim=maxdim)["dgms"]


def diagrams(network, maxdim: int = 1) -> list[PersistenceDiagram]:
    """Persistence diagrams of a force network (SPEC section 6), by dimension.

    Parameters
    ----------
    network : ContactNetwork
        Or any object with edge arrays ``i``, ``j`` and ``weights``.
    maxdim : int
        Highest dimension (1: beta_0 and beta_1).

    Returns
    -------
    list of PersistenceDiagram
        ``diagrams(net)[1].births`` are the births of the loops, in the network's force units.
    """
    try:
        i, j, w = network.i, network.j, network.weights
    except AttributeError:
        raise ConfigError(f"diagrams() needs a ContactNetwork (or an object with i, j, weights); "
                          f"got {type(network).__name__}") from None
    return flag_diagrams(i, j, w, maxdim=maxdim, n_nodes=getattr(network, "n_nodes", None))


def diagrams_from_arrays(pairs: np.ndarray, weights: np.ndarray, *, maxdim: int = 1,
                         n_nodes: int | None = None) -> list[PersistenceDiagram]:
    """Persistence diagrams from plain arrays: ``pairs`` ``(M, 2)`` ints and edge ``weights`` ``(M,)``.

    The weights are used as given (no normalisation); see :func:`flag_diagrams`.
    """
    p = np.asarray(pairs)
    if p.size == 0:
        p = p.reshape(0, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ConfigError(f"pairs has shape {p.shape}; expected (M, 2)")
    return flag_diagrams(p[:, 0], p[:, 1], weights, maxdim=maxdim, n_nodes=n_nodes)
