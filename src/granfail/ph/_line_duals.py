"""Duals that prove a matching of the points on ``D = 0`` optimal (compiled with numba).

The optimal alignment of :mod:`granfail.ph._align` is a matching ``M`` of the line points; a warm
start of :mod:`granfail.ph._hungarian` needs duals ``y, z >= 0`` with ``y_i + z_j = g_ij`` on
``M``, ``y_i + z_j >= g_ij`` on the other pairs, 0 on unmatched points. With ``z`` of a matched
column fixed by its row (``z_k = g_{i'k} - y_{i'}``), every pair ``(i, k)`` becomes a difference
constraint between rows, ``y_{i'} <= y_i + g_{i'k} - g_ik``, or a bound on one row; the largest
solution is a shortest-path problem (Bellman-Ford, in sweeps along the line), which has one exactly when
``M`` is optimal on the pairs given. Anything else (a negative cycle from rounding, too much work)
reports failure and the caller starts cold.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def line_duals(ia, ib, g, mate_r, mate_c, mgain_r, order, max_relax):
    """Largest row duals ``y`` (and the column duals they fix) certifying ``mate_r`` on pairs ``(ia, ib)``.

    Parameters
    ----------
    ia, ib, g : ndarray
        Pairs and their gains (``g > 0``).
    mate_r, mate_c : ndarray of int64
        The matching (``-1``: unmatched); rows or columns with no pair here must be unmatched.
    mgain_r : ndarray
        Gain of each matched row's pair (``>= 0``).
    order : ndarray of int64
        The matched rows by birth.
    max_relax : int
        Work bound in arcs scanned.

    Returns
    -------
    y, z : ndarray
    ok : bool
    """
    n, m = mate_r.size, mate_c.size
    inf = np.inf
    upper = np.full(n, inf)
    lower = np.zeros(n)
    for i in range(n):
        if mate_r[i] >= 0:
            upper[i] = mgain_r[i]
    # Arcs i -> i' (i' the mate of k) with weight g_{i'k} - g_ik, grouped by i.
    cnt = np.zeros(n + 1, np.int64)
    for e in range(ia.size):
        i, k = ia[e], ib[e]
        r = mate_c[k]
        if mate_r[i] >= 0 and r >= 0 and r != i:
            cnt[i + 1] += 1
    for i in range(n):
        cnt[i + 1] += cnt[i]
    fill = cnt[:n].copy()
    dst = np.empty(cnt[n], np.int64)
    w = np.empty(cnt[n])
    for e in range(ia.size):
        i, k = ia[e], ib[e]
        r = mate_c[k]
        if r == i:
            continue
        if mate_r[i] >= 0:
            if r >= 0:
                dst[fill[i]] = r
                w[fill[i]] = mgain_r[r] - g[e]
                fill[i] += 1
            elif g[e] > lower[i]:
                lower[i] = g[e]
        elif r >= 0:
            if mgain_r[r] - g[e] < upper[r]:
                upper[r] = mgain_r[r] - g[e]
        else:
            return np.zeros(n), np.zeros(m), False  # both unmatched with a positive gain: M not optimal
    y = np.where(upper == inf, 0.0, upper)
    # Gauss-Seidel sweeps in birth order, up then down: in an alignment the shortest paths run
    # along the line, one way or the other, so few sweeps settle them.
    relax = 0
    changed = True
    while changed:
        changed = False
        for s in range(2 * order.size):
            i = order[s] if s < order.size else order[2 * order.size - 1 - s]
            yi = y[i]
            for t in range(cnt[i], cnt[i + 1]):
                r = dst[t]
                nv = yi + w[t]
                if nv < y[r]:
                    y[r] = nv
                    changed = True
            relax += cnt[i + 1] - cnt[i]
        if relax > max_relax:
            return y, np.zeros(m), False
    for i in range(n):
        if mate_r[i] >= 0 and y[i] < lower[i]:
            return y, np.zeros(m), False
    z = np.zeros(m)
    for k in range(m):
        r = mate_c[k]
        if r >= 0:
            z[k] = max(mgain_r[r] - y[r], 0.0)
    return y, z, True


@nb.njit(cache=True)
def make_feasible(ia, ib, g, y, z, mate_r, mate_c):
    """Raise duals until ``y_i + z_j >= g_ij`` on every pair: the dual of an unmatched point where
    there is one (it is searched from anyway), else the row's, which is then unmatched."""
    for e in range(ia.size):
        i, j = ia[e], ib[e]
        if y[i] + z[j] >= g[e]:
            continue
        if mate_c[j] < 0:
            z[j] = g[e] - y[i]
        elif mate_r[i] < 0:
            y[i] = g[e] - z[j]
        else:
            y[i] = g[e] - z[j]
            c = mate_r[i]
            mate_r[i] = -1
            mate_c[c] = -1


@nb.njit(cache=True)
def warm_start(a, b, da_q, db_q, q, ia, ib, g, line_mate, rows):
    """Feasible duals and matching for the pairs ``(ia, ib, g)``: the line alignment with its
    proving duals when they exist, else cold (``y = da^q``, ``z = db^q``, nothing matched), then
    :func:`make_feasible` on every pair.

    Parameters
    ----------
    a, b, da_q, db_q, q : the diagrams, their diagonal costs and the degree.
    ia, ib, g : ndarray
        The pairs of the graph and their gains (``g > 0``).
    line_mate, rows : ndarray of int64
        The alignment of :func:`granfail.ph._align.line_alignment` (partner or -1) and its rows
        by birth (empty: no alignment).

    Returns
    -------
    y, z : ndarray
    mate_r, mate_c : ndarray of int64
    """
    n, m = a.shape[0], b.shape[0]
    mr = np.full(n, -1, np.int64)
    mc = np.full(m, -1, np.int64)
    y, z = da_q.copy(), db_q.copy()
    if rows.size:
        mgain = np.zeros(n)
        keep = np.empty(rows.size, np.int64)
        nk = 0
        for t in range(rows.size):
            i = rows[t]
            j = line_mate[i]
            d0 = abs(a[i, 0] - b[j, 0])
            d1 = abs(a[i, 1] - b[j, 1])
            d = d0 if d0 > d1 else d1
            w = da_q[i] + db_q[j] - (d * d if q == 2.0 else d**q)
            # A pair without a positive gain is not in the graph: both points stay unmatched
            # (no loss).
            if w > 0.0:
                mr[i] = j
                mc[j] = i
                mgain[i] = w
                keep[nk] = i
                nk += 1
        on = np.empty(ia.size, np.bool_)
        n_on = 0
        for e in range(ia.size):
            on[e] = a[ia[e], 1] == 0.0 and b[ib[e], 1] == 0.0
            n_on += on[e]
        ly, lz, ok = line_duals(ia[on], ib[on], g[on], mr, mc, mgain, keep[:nk], 50 * n_on + 1000)
        if ok:
            # Points off the line start at dual 0, unmatched; make_feasible raises what the
            # pairs need.
            y, z = ly, lz
        else:
            mr[:] = -1
            mc[:] = -1
    make_feasible(ia, ib, g, y, z, mr, mc)
    return y, z, mr, mc
