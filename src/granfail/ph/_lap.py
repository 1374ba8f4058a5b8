"""Sparse linear assignment (minimum-cost perfect matching), compiled with numba.

Shortest augmenting paths (Hungarian method with Dijkstra, as in Jonker-Volgenant): column
reduction gives a dual-feasible start that already assigns most rows when the two diagrams are
close (each point's nearest partner is usually its match), then each free row is assigned along a
shortest path in reduced costs found with a binary heap, which for close diagrams stops after a
few steps. The column potentials ``v`` and the implied row potentials
``u_i = c(i, x_i) - v(x_i)`` are returned: they are the dual certificate the caller checks.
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
def sparse_lap(indptr, indices, cost, n, warm, col_init, v_init):
    """Minimum-cost perfect matching of an ``n x n`` sparse bipartite graph given in CSR form.

    Parameters
    ----------
    indptr, indices, cost : CSR arrays (rows -> columns).
    n : int
    warm : bool
        Start from ``col_init`` and ``v_init`` (a previous solution on a subgraph): rows that
        keep a non-negative reduced cost on all their edges stay assigned, the others are freed
        and re-augmented, so adding a few edges costs a few augmentations.
    col_init, v_init : ndarray, shape (n,)
        Ignored unless ``warm``.

    Returns
    -------
    col_of_row : ndarray of int64, shape (n,)
    v : ndarray, shape (n,)
        Column potentials; reduced costs ``c(i, j) - u_i - v_j`` are >= 0 on every edge and 0 on
        the matched ones.
    ok : bool
        False if some row could not be matched (the graph has no perfect matching).
    """
    inf = np.inf
    col_of_row = np.full(n, -1, np.int64)
    row_of_col = np.full(n, -1, np.int64)
    if warm:
        v = v_init.copy()
        for i in range(n):
            j = col_init[i]
            ui = inf
            for k in range(indptr[i], indptr[i + 1]):
                if indices[k] == j:
                    ui = cost[k] - v[j]
            ok_row = ui < inf
            if ok_row:
                for k in range(indptr[i], indptr[i + 1]):
                    if cost[k] - ui - v[indices[k]] < -1e-15 * (abs(cost[k]) + abs(v[indices[k]])):
                        ok_row = False
                        break
            if ok_row:
                col_of_row[i] = j
                row_of_col[j] = i
    else:
        v = np.full(n, inf)
        best_row = np.full(n, -1, np.int64)
        for i in range(n):
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if cost[k] < v[j]:
                    v[j] = cost[k]
                    best_row[j] = i
        for j in range(n):
            if v[j] == inf:
                return col_of_row, v, False
            i = best_row[j]
            if col_of_row[i] < 0:
                col_of_row[i] = j
                row_of_col[j] = i
    # Cost of each row's current edge, for the implied row potentials.
    row_cost = np.zeros(n)
    for i in range(n):
        j = col_of_row[i]
        if j >= 0:
            for k in range(indptr[i], indptr[i + 1]):
                if indices[k] == j:
                    row_cost[i] = cost[k]
    dist = np.full(n, inf)
    pred = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    touched = np.empty(n, np.int64)
    cap = indices.size + n
    hk = np.empty(cap)
    hv = np.empty(cap, np.int64)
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
        if end < 0:
            return col_of_row, v, False
        # Potentials of the settled columns move so that the new path is tight (JV update).
        for t in range(nt):
            c = touched[t]
            if done[c]:
                v[c] += dist[c] - dend
        # Augment along the predecessor chain.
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
    return col_of_row, v, True


@nb.njit(cache=True)
def diagram_csr(n, m, ia, ib, dist_q, da_q, db_q, dpi, dpj):
    """CSR arrays of the square diagram-matching problem, rows' columns in increasing order.

    Rows ``0..n-1`` (points of ``a``) hold the pairs ``(ia, ib)`` (sorted by ``(ia, ib)``) at
    ``dist_q``, then their diagonal column ``m + i`` at ``da_q[i]``; rows ``n + j`` (diagonal
    copies of ``b``) hold column ``j`` at ``db_q[j]``, then the columns ``m + dpi`` of the
    diagonal pairs with ``dpj == j`` (``(dpi, dpj)`` sorted by ``(dpi, dpj)``) at cost 0. The
    same arrays as a global sort of all entries, built with counting sorts.
    """
    N = n + m
    E = ia.size
    F = dpi.size
    indptr = np.zeros(N + 1, np.int64)
    for e in range(E):
        indptr[ia[e] + 1] += 1
    for i in range(n):
        indptr[i + 1] += 1
    for j in range(m):
        indptr[n + j + 1] += 1
    for f in range(F):
        indptr[n + dpj[f] + 1] += 1
    for r in range(N):
        indptr[r + 1] += indptr[r]
    fill = indptr[:N].copy()
    indices = np.empty(indptr[N], np.int64)
    cost = np.empty(indptr[N])
    for e in range(E):
        r = ia[e]
        indices[fill[r]] = ib[e]
        cost[fill[r]] = dist_q[e]
        fill[r] += 1
    for i in range(n):
        indices[fill[i]] = m + i
        cost[fill[i]] = da_q[i]
        fill[i] += 1
    for j in range(m):
        r = n + j
        indices[fill[r]] = j
        cost[fill[r]] = db_q[j]
        fill[r] += 1
    for f in range(F):
        r = n + dpj[f]
        indices[fill[r]] = m + dpi[f]
        cost[fill[r]] = 0.0
        fill[r] += 1
    return indptr, indices, cost


@nb.njit(cache=True)
def row_duals(indptr, indices, cost, col_of_row, v):
    """Implied row potentials ``u_i = c(i, x_i) - v(x_i)`` of an assignment (matched edges tight)."""
    n = col_of_row.size
    u = np.empty(n)
    for i in range(n):
        j = col_of_row[i]
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] == j:
                u[i] = cost[k] - v[j]
                break
    return u
