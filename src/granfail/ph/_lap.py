"""Sparse rectangular assignment for diagram matching (compiled with numba).

Matching diagram ``a`` (``n`` points) to diagram ``b`` (``m`` points) with the diagonal allowed is
an assignment of the rows ``a_i`` only: row ``i`` takes a point ``b_j`` at cost
``|a_i - b_j|^q - db_j^q`` (what the pair costs beyond sending ``b_j`` to the diagonal) or its own
diagonal column ``m + i`` at ``da_i^q``; columns left free cost nothing, and ``sum db^q`` is added
back. Every row is assigned, columns at most once. With ``n`` rows instead of the ``n + m`` of
the square formulation, and a private column that is always free for a free row, shortest
augmenting paths stay short.

The solver is the Hungarian method with Dijkstra (as in Jonker-Volgenant): a row-minimum start
(dual feasible with column potentials 0) assigns every row whose cheapest column nobody else took,
then each remaining row is assigned along a shortest path in reduced costs. Only settled columns,
which are matched, change potential, so free columns keep ``v = 0`` and the duals ``(u, v)``
returned (``v <= 0``, reduced costs ``>= 0``, tight on the assignment) prove optimality on the
graph given; the caller checks them against every pair.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _heap_push(hk, hv, size, key, val):
    k = size
    hk[k] = key
    hv[k] = val
    while k > 0:
        p = (k - 1) // 2
        if hk[p] <= hk[k]:
            break
        hk[p], hk[k] = hk[k], hk[p]
        hv[p], hv[k] = hv[k], hv[p]
        k = p
    return size + 1


@nb.njit(cache=True)
def _heap_pop(hk, hv, size):
    key, val = hk[0], hv[0]
    size -= 1
    hk[0] = hk[size]
    hv[0] = hv[size]
    k = 0
    while True:
        left = 2 * k + 1
        if left >= size:
            break
        c = left
        if left + 1 < size and hk[left + 1] < hk[left]:
            c = left + 1
        if hk[k] <= hk[c]:
            break
        hk[c], hk[k] = hk[k], hk[c]
        hv[c], hv[k] = hv[k], hv[c]
        k = c
    return key, val, size


@nb.njit(cache=True)
def diagram_rows(n, m, ia, ib, pair_cost, da_q):
    """CSR rows of the rectangular problem: row ``i`` holds its pairs ``(i, ib)`` at ``pair_cost``
    (``|a_i - b_j|^q - db_j^q``), then its diagonal column ``m + i`` at ``da_q[i]``."""
    indptr = np.zeros(n + 1, np.int64)
    for e in range(ia.size):
        indptr[ia[e] + 1] += 1
    for i in range(n):
        indptr[i + 1] += indptr[i] + 1
    fill = indptr[:n].copy()
    indices = np.empty(indptr[n], np.int64)
    cost = np.empty(indptr[n])
    for e in range(ia.size):
        r = ia[e]
        indices[fill[r]] = ib[e]
        cost[fill[r]] = pair_cost[e]
        fill[r] += 1
    for i in range(n):
        indices[fill[i]] = m + i
        cost[fill[i]] = da_q[i]
    return indptr, indices, cost


@nb.njit(cache=True)
def rect_lap(indptr, indices, cost, v0, max_pops):
    """Minimum-cost assignment of every row of a sparse ``n x n_cols`` problem (CSR rows).

    Parameters
    ----------
    indptr, indices, cost : CSR arrays of the rows.
    v0 : ndarray, shape (n_cols,)
        Starting column potentials; zeros for an exact rectangular solve (free columns must end
        at 0, and only settled, matched columns move).
    max_pops : int
        Work bound: the solve gives up (``ok = False``) after this many heap pops in total.

    Returns
    -------
    col_of_row : ndarray of int64, shape (n,)
    u : ndarray, shape (n,)
    v : ndarray, shape (n_cols,)
        Duals: ``cost - u_i - v_j >= 0`` on every edge, 0 on the assigned ones, ``v <= 0`` and
        ``v = 0`` on free columns.
    pops : int
        Heap pops used.
    ok : bool
        False when a row has no edge left to a free column, or ``max_pops`` was reached.
    """
    n = indptr.size - 1
    inf = np.inf
    col_of_row = np.full(n, -1, np.int64)
    n_cols = v0.size
    row_of_col = np.full(n_cols, -1, np.int64)
    v = v0.copy()
    u = np.zeros(n)
    row_cost = np.zeros(n)
    # Row-minimum start: dual feasible; a row keeps its cheapest column if it is free.
    for i in range(n):
        best, bj = inf, -1
        for k in range(indptr[i], indptr[i + 1]):
            if cost[k] - v[indices[k]] < best:
                best, bj = cost[k] - v[indices[k]], indices[k]
        if bj >= 0 and row_of_col[bj] < 0:
            col_of_row[i] = bj
            row_of_col[bj] = i
            row_cost[i] = best + v[bj]
    dist = np.full(n_cols, inf)
    pred = np.full(n_cols, -1, np.int64)
    done = np.zeros(n_cols, np.bool_)
    touched = np.empty(n_cols, np.int64)
    cap = indices.size + n_cols
    hk = np.empty(cap)
    hv = np.empty(cap, np.int64)
    pops = 0
    for f in range(n):
        if col_of_row[f] >= 0:
            continue
        nt = 0
        size = 0
        for k in range(indptr[f], indptr[f + 1]):
            j = indices[k]
            nd = cost[k] - v[j]
            if nd < dist[j]:
                if dist[j] == inf:
                    touched[nt] = j
                    nt += 1
                dist[j] = nd
                pred[j] = f
                size = _heap_push(hk, hv, size, nd, j)
        end = -1
        dend = 0.0
        while size > 0:
            dj, j, size = _heap_pop(hk, hv, size)
            pops += 1
            if done[j] or dj > dist[j]:
                continue
            if row_of_col[j] < 0:
                end = j
                dend = dj
                break
            done[j] = True
            i = row_of_col[j]
            ui = row_cost[i] - v[j]
            for k in range(indptr[i], indptr[i + 1]):
                c = indices[k]
                if done[c]:
                    continue
                nd = dj + cost[k] - ui - v[c]
                if nd < dist[c]:
                    if dist[c] == inf:
                        touched[nt] = c
                        nt += 1
                    dist[c] = nd
                    pred[c] = i
                    size = _heap_push(hk, hv, size, nd, c)
        if end < 0 or pops > max_pops:
            return col_of_row, u, v, pops, False
        # Settled (matched) columns move so that the new path is tight; free columns keep v = 0.
        for t in range(nt):
            c = touched[t]
            if done[c]:
                v[c] += dist[c] - dend
        j = end
        while True:
            i = pred[j]
            prev = col_of_row[i]
            col_of_row[i] = j
            row_of_col[j] = i
            for k in range(indptr[i], indptr[i + 1]):
                if indices[k] == j:
                    row_cost[i] = cost[k]
            if i == f:
                break
            j = prev
        for t in range(nt):
            c = touched[t]
            dist[c] = inf
            done[c] = False
            pred[c] = -1
    for i in range(n):
        u[i] = row_cost[i] - v[col_of_row[i]]
    return col_of_row, u, v, pops, True
