"""Edges whose loop provably never dies, split off before ripser (compiled with numba).

An edge ``e`` that lies in no triangle and closes a cycle when it enters (its ends are already
joined by stronger edges) creates a beta_1 class that is never killed: no triangle's boundary
contains ``e``. Removing such edges leaves a subcomplex with the same components at every
threshold (the spanning forest is kept) and the same higher simplices, so, as persistence modules,
``H_1(K) = H_1(K') + one interval [w(e), end) per removed edge`` (the quotient is free, so the
sequence splits) and every other dimension is unchanged. Each removed edge is then an essential
beta_1 point born at its weight, and ripser is left with the edges that can matter. In a packing
these are a large share of the loops (a real contact network has few triangles), and ripser's
cost is dominated by columns that reduce to zero, exactly these.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _find(parent, x):
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@nb.njit(cache=True)
def free_positive_edges(n, lo, hi, order):
    """Mask of the edges that are in no triangle and positive in the filtration order.

    Parameters
    ----------
    n : int
        Number of nodes (edges index ``0..n-1``).
    lo, hi : ndarray of int64, shape (M,)
        Edge ends.
    order : ndarray of int64, shape (M,)
        Edge indices sorted by decreasing weight (any order among ties).

    Returns
    -------
    ndarray of bool, shape (M,)
    """
    m = lo.size
    deg = np.zeros(n + 1, np.int64)
    for e in range(m):
        deg[lo[e] + 1] += 1
        deg[hi[e] + 1] += 1
    for v in range(n):
        deg[v + 1] += deg[v]
    fill = deg[:-1].copy()
    nbr = np.empty(2 * m, np.int64)
    for e in range(m):
        nbr[fill[lo[e]]] = hi[e]
        fill[lo[e]] += 1
        nbr[fill[hi[e]]] = lo[e]
        fill[hi[e]] += 1
    mark = np.full(n, -1, np.int64)
    in_triangle = np.zeros(m, np.bool_)
    for e in range(m):
        u, v = lo[e], hi[e]
        # Scan the smaller neighbourhood against marks on the other.
        if deg[u + 1] - deg[u] > deg[v + 1] - deg[v]:
            u, v = v, u
        for k in range(deg[v], deg[v + 1]):
            mark[nbr[k]] = e
        for k in range(deg[u], deg[u + 1]):
            if mark[nbr[k]] == e:
                in_triangle[e] = True
                break
    parent = np.arange(n)
    free = np.zeros(m, np.bool_)
    for t in range(m):
        e = order[t]
        ru, rv = _find(parent, lo[e]), _find(parent, hi[e])
        if ru == rv:
            free[e] = not in_triangle[e]
        else:
            parent[ru] = rv
    return free
