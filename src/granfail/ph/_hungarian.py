"""Maximum-gain matching of two diagrams: a primal-dual (Hungarian) method, compiled with numba.

Matching diagram ``a`` (``n`` points) to ``b`` (``m`` points), the diagonal allowed, is a maximum
weight matching with gain ``g_ij = da_i^q + db_j^q - |a_i - b_j|^q`` per pair (what the pair
saves over sending both points to the diagonal); only pairs with ``g > 0`` are ever needed. The
LP dual has ``y_i >= 0``, ``z_j >= 0`` and ``y_i + z_j >= g_ij``; a matching is optimal when its
pairs are tight (``y_i + z_j = g_ij``) and every unmatched point has dual 0. No diagonal copies
are needed: "to the diagonal" is a dual reaching 0.

A point that breaks the last condition (unmatched, dual > 0: *deficient*) starts a Dijkstra search
over alternating paths, in reduced costs ``y + z - g >= 0``; it ends at the nearest unmatched
point of the other side (augment) or where a dual of the search tree reaches 0 (that point goes
to the diagonal); the duals then move as in the Hungarian method, keeping feasibility. Each
search removes one deficient point and makes none, so from any feasible state (cold: ``y =
da^q``, ``z = db^q``, feasible for every pair; warm: a previous solution) at most ``n + m``
searches give an optimum on the graph given, with its duals as the proof.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ._heap import iheap_pop, iheap_update


@nb.njit(cache=True)
def adjacency(n, src, dst, w):
    """CSR arrays ``(ptr, idx, w)`` of the edges ``src -> dst`` grouped by ``src`` (``0..n-1``).

    Edges already grouped (``src`` non-decreasing, as the pair builders give them by row) are
    their own CSR: ``dst`` and ``w`` are returned as they are, not copied.
    """
    ptr = np.zeros(n + 1, np.int64)
    grouped = True
    for e in range(src.size):
        ptr[src[e] + 1] += 1
        if e and src[e] < src[e - 1]:
            grouped = False
    for i in range(n):
        ptr[i + 1] += ptr[i]
    if grouped:
        return ptr, dst, w
    fill = ptr[:n].copy()
    idx = np.empty(src.size, np.int64)
    ww = np.empty(src.size)
    for e in range(src.size):
        s = src[e]
        idx[fill[s]] = dst[e]
        ww[fill[s]] = w[e]
        fill[s] += 1
    return ptr, idx, ww


@nb.njit(cache=True)
def _search(f, ptr, idx, gain, pa, pb, mate_a, mate_b, dist_b, pred_b, done_b, touched_b,
            tree_a, dist_a, hk, hv, pos):
    """One Hungarian search from the deficient point ``f`` of side A; returns its work (heap
    pops plus pairs scanned).

    Heap values (an indexed heap, ``pos`` their slots): ``j < big`` is point ``j`` of side B
    reached; ``big + i`` is the event "the dual of tree point ``i`` of A reaches 0" at its
    distance plus its dual.
    """
    # A search that ends at its first pop (most searches of a cold start) needs no heap: the
    # cheapest edge out of f, or f's own dual event, decides it.
    first = pa[f]
    first_j = -1
    for k in range(ptr[f], ptr[f + 1]):
        nd = pa[f] + pb[idx[k]] - gain[k]
        if nd < first:
            first = nd
            first_j = idx[k]
    if first_j < 0:
        pa[f] = 0.0  # to the diagonal
        return 1
    if mate_b[first_j] < 0:
        pa[f] = max(pa[f] - first, 0.0)
        mate_a[f] = first_j
        mate_b[first_j] = f
        return 1
    big = pos.size // 2
    inf = np.inf
    nt = 0
    na = 1
    tree_a[0] = f
    dist_a[f] = 0.0
    size = iheap_update(hk, hv, pos, 0, pa[f], big + f)
    for k in range(ptr[f], ptr[f + 1]):
        j = idx[k]
        nd = pa[f] + pb[j] - gain[k]
        if nd < dist_b[j]:
            if dist_b[j] == inf:
                touched_b[nt] = j
                nt += 1
            dist_b[j] = nd
            pred_b[j] = f
            size = iheap_update(hk, hv, pos, size, nd, j)
    pops = 0
    end_a = -1
    end_b = -1
    big_d = 0.0
    while size > 0:
        key, code, size = iheap_pop(hk, hv, pos, size)
        pops += 1
        if code >= big:
            end_a = code - big
            big_d = key
            break
        j = code
        if done_b[j] or key > dist_b[j]:
            continue
        if mate_b[j] < 0:
            end_b = j
            big_d = key
            break
        done_b[j] = True
        i = mate_b[j]
        pops += ptr[i + 1] - ptr[i]  # work: the pairs scanned count as pops
        dist_a[i] = key
        tree_a[na] = i
        na += 1
        size = iheap_update(hk, hv, pos, size, key + pa[i], big + i)
        base = key + pa[i]
        for k in range(ptr[i], ptr[i + 1]):
            c = idx[k]
            if done_b[c]:
                continue
            nd = base + pb[c] - gain[k]
            if nd < dist_b[c]:
                if dist_b[c] == inf:
                    touched_b[nt] = c
                    nt += 1
                dist_b[c] = nd
                pred_b[c] = i
                size = iheap_update(hk, hv, pos, size, nd, c)
    for t in range(size):  # what is left in the heap: its slots cleared for the next search
        pos[hv[t]] = -1
    # Dual step: tree points of A down, settled points of B up, by what the search advanced past them.
    for t in range(na):
        i = tree_a[t]
        pa[i] -= big_d - dist_a[i]
        if pa[i] < 0.0:  # rounding only: a dual event at big_d would have ended the search
            pa[i] = 0.0
    for t in range(nt):
        j = touched_b[t]
        if done_b[j]:
            pb[j] += big_d - dist_b[j]
    # Augment: flip the alternating path back to f from its end.
    cur = -1
    if end_b >= 0:
        cur = end_b
    elif end_a != f:
        cur = mate_a[end_a]
        mate_a[end_a] = -1
        mate_b[cur] = -1
    if cur >= 0:
        while True:
            i = pred_b[cur]
            nxt = mate_a[i]
            mate_a[i] = cur
            mate_b[cur] = i
            if i == f:
                break
            cur = nxt
    for t in range(nt):
        j = touched_b[t]
        dist_b[j] = inf
        done_b[j] = False
        pred_b[j] = -1
    return pops


@nb.njit(cache=True)
def solve(rptr, ridx, rgain, cptr, cidx, cgain, y, z, mate_r, mate_c, max_pops, key_r, key_c):
    """Optimal matching on the graph given, from the feasible state ``(y, z, mate_r, mate_c)``.

    Parameters
    ----------
    rptr, ridx, rgain : the edges by row (point of ``a``): CSR arrays, gains ``g > 0``.
    cptr, cidx, cgain : the same edges by column (point of ``b``).
    y, z : ndarray
        Duals, updated in place; on entry ``y_i + z_j >= g_ij`` on every edge, ``y, z >= 0``.
    mate_r, mate_c : ndarray of int64
        The matching (``-1``: unmatched), updated in place; on entry its pairs are tight.
    max_pops : int
        Work bound (heap pops plus pairs scanned); past it the solve stops (``ok = False``).
    key_r, key_c : ndarray
        Order of the searches: the deficient points of both sides by increasing key, or (both
        empty) the rows by index, then the columns.

    Returns
    -------
    pops : int
        The work done.
    ok : bool
        True when the state is optimal on the graph (no deficient point left).
    """
    n, m = y.size, z.size
    big = max(n, m)
    dist_b = np.full(big, np.inf)
    pred_b = np.full(big, -1, np.int64)
    done_b = np.zeros(big, np.bool_)
    touched_b = np.empty(big, np.int64)
    tree_a = np.empty(big + 1, np.int64)
    dist_a = np.empty(big)
    hk = np.empty(2 * big)
    hv = np.empty(2 * big, np.int64)
    pos = np.full(2 * big, -1, np.int64)
    # The deficient points (column f as n + f); a search makes none (rounding aside).
    todo = np.empty(n + m, np.int64)
    c = 0
    for f in range(n):
        if mate_r[f] < 0 and y[f] > 0.0:
            todo[c] = f
            c += 1
    for f in range(m):
        if mate_c[f] < 0 and z[f] > 0.0:
            todo[c] = n + f
            c += 1
    todo = todo[:c]
    if key_r.size:
        keys = np.empty(c)
        for t in range(c):
            keys[t] = key_r[todo[t]] if todo[t] < n else key_c[todo[t] - n]
        todo = todo[np.argsort(keys, kind="mergesort")]
    pops = 0
    for t in range(c):
        f = todo[t]
        if f < n:
            if mate_r[f] < 0 and y[f] > 0.0:
                pops += _search(f, rptr, ridx, rgain, y, z, mate_r, mate_c, dist_b, pred_b, done_b,
                                touched_b, tree_a, dist_a, hk, hv, pos)
        else:
            f -= n
            if mate_c[f] < 0 and z[f] > 0.0:
                pops += _search(f, cptr, cidx, cgain, z, y, mate_c, mate_r, dist_b, pred_b, done_b,
                                touched_b, tree_a, dist_a, hk, hv, pos)
        if pops > max_pops:
            return pops, False
    return pops, True


@nb.njit(cache=True)
def solve_pairs(n, m, ia, ib, g, y, z, mate_r, mate_c, max_pops, key_r, key_c):
    """:func:`solve` on the pairs ``(ia, ib)`` with gains ``g`` (their adjacency built here)."""
    rptr, ridx, rg = adjacency(n, ia, ib, g)
    cptr, cidx, cg = adjacency(m, ib, ia, g)
    return solve(rptr, ridx, rg, cptr, cidx, cg, y, z, mate_r, mate_c, max_pops, key_r, key_c)
