"""Optimality certificate of a diagram matching (compiled with numba).

Matching two diagrams is a maximum-gain partial matching: pairing ``a_i`` with ``b_j`` instead of
sending both to the diagonal gains ``w_ij = da_i^q + db_j^q - |a_i - b_j|^q``. As a circulation,
the residual graph of a matching has a hub ``H`` (source and sink merged), arcs ``H -> a_i`` for
free ``a_i`` and ``a_i -> H`` for matched ones, ``a_i -> b_j`` at cost ``-w_ij`` for unmatched
pairs, ``b_j -> a_i`` at ``+w_ij`` for matched ones, ``b_j -> H`` for free ``b_j`` and
``H -> b_j`` for matched ones. The matching is optimal exactly when that graph has no negative
cycle, i.e. when potentials exist with every reduced cost ``>= 0``. The potentials are found on
the arcs of the sparse candidate graph, then checked against *every* pair with a positive gain;
violated arcs are added and the search repeated, so the final answer is proven optimal for the
full problem (LP duality), not only for the candidate graph.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def potentials(indptr, indices, cost, n_nodes, start, max_pops_per_node):
    """Shortest distances from a virtual source joined to node ``v`` at cost ``start[v]`` (SPFA).

    Any ``start`` gives feasible potentials when there is no negative cycle; a ``start`` that is
    already nearly feasible (the assignment's own duals) makes the search short.

    Parameters
    ----------
    indptr, indices, cost : CSR arrays of the arcs.
    n_nodes : int
    start : ndarray, shape (n_nodes,)
    max_pops_per_node : int
        The search gives up (``ok = False``) beyond this many queue pops per node, which happens
        only when the graph has a negative cycle.

    Returns
    -------
    pi : ndarray, shape (n_nodes,)
    ok : bool
    """
    pi = start.copy()
    in_queue = np.ones(n_nodes, np.bool_)
    queue = np.empty(n_nodes, np.int64)
    for k in range(n_nodes):
        queue[k] = k
    head = 0
    size = n_nodes
    pops = 0
    limit = max_pops_per_node * n_nodes
    # Improvements below this are rounding: diagram points share exact coordinates (births and
    # deaths are edge weights), so zero-cost cycles are common and would otherwise cycle forever
    # on errors of one ulp.
    scale = 0.0
    for k in range(cost.size):
        if abs(cost[k]) > scale:
            scale = abs(cost[k])
    eps = 1e-14 * scale
    while size > 0:
        x = queue[head]
        head = (head + 1) % n_nodes
        size -= 1
        in_queue[x] = False
        pops += 1
        if pops > limit:
            return pi, False
        for k in range(indptr[x], indptr[x + 1]):
            y = indices[k]
            nd = pi[x] + cost[k]
            if nd < pi[y] - eps:
                pi[y] = nd
                if not in_queue[y]:
                    in_queue[y] = True
                    queue[(head + size) % n_nodes] = y
                    size += 1
    return pi, True


@nb.njit(cache=True)
def gain_violations(a, b, da_q, db_q, q, pa, pb, tol, per_row, b_order, b_births_sorted):
    """Pairs whose residual arc ``A_i -> B_j`` has a negative reduced cost under potentials ``pa, pb``.

    The arc exists for pairs with gain ``w = da^q + db^q - |a_i - b_j|^q > 0`` and costs ``-w``;
    its reduced cost is ``-w + pa[i] - pb[j]``. Returns up to ``per_row`` most violated pairs per
    row of ``a``. A positive gain needs ``|a_i - b_j| < (da_i^q + max db^q)^(1/q)``, so only the
    points of ``b`` whose birth lies within that of ``a_i`` are scanned (``b_order`` sorts ``b``
    by birth, ``b_births_sorted`` are the sorted births).
    """
    n, m = a.shape[0], b.shape[0]
    out_i = np.empty(n * per_row, np.int64)
    out_j = np.empty(n * per_row, np.int64)
    best = np.empty(per_row)
    best_j = np.empty(per_row, np.int64)
    k = 0
    dbq_max = 0.0
    for j in range(m):
        if db_q[j] > dbq_max:
            dbq_max = db_q[j]
    for i in range(n):
        for t in range(per_row):
            best[t] = -tol
            best_j[t] = -1
        reach = (da_q[i] + dbq_max) ** (1.0 / q) * (1.0 + 1e-12)
        lo = np.searchsorted(b_births_sorted, a[i, 0] - reach, side="left")
        hi = np.searchsorted(b_births_sorted, a[i, 0] + reach, side="right")
        for s in range(lo, hi):
            j = b_order[s]
            d0 = abs(a[i, 0] - b[j, 0])
            d1 = abs(a[i, 1] - b[j, 1])
            d = d0 if d0 > d1 else d1
            w = da_q[i] + db_q[j] - (d * d if q == 2.0 else d**q)
            if w <= 0.0:
                continue
            red = -w + pa[i] - pb[j]
            if red < best[per_row - 1]:
                t = per_row - 1
                while t > 0 and best[t - 1] > red:
                    best[t] = best[t - 1]
                    best_j[t] = best_j[t - 1]
                    t -= 1
                best[t] = red
                best_j[t] = j
        for t in range(per_row):
            if best_j[t] >= 0:
                out_i[k] = i
                out_j[k] = best_j[t]
                k += 1
    return out_i[:k], out_j[:k]
