"""Compiled assembly of the sparse path's candidate pairs (:mod:`granfail.ph._exact`): the ``k``
nearest neighbours both ways plus given extra pairs (the line band), each pair once, with its gain,
positive gains only."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def candidate_pairs(a, b, da_q, db_q, q, k, extra_i, extra_j):
    """Distinct pairs ``(i, j)`` with ``j`` among the ``k`` nearest neighbours of ``a_i``, ``i``
    among those of ``b_j``, or ``(i, j)`` among the extra pairs, kept if the gain
    ``da_i^q + db_j^q - |a_i - b_j|^q`` is positive; grouped by ``i``.

    One call instead of two searches, a merge, a sort of pair keys and a gain pass (their Python
    glue was a third of the slab set-up).

    Returns
    -------
    ia, ib : ndarray of int64
    g : ndarray
        The gains.
    """
    n, m = a.shape[0], b.shape[0]
    idx_ab = knn_linf(a, b, k)
    idx_ba = knn_linf(b, a, k)
    ka, kb = idx_ab.shape[1], idx_ba.shape[1]
    # Candidates grouped by row (counting sort): own neighbours, reverse neighbours, extras.
    cnt = np.zeros(n + 1, np.int64)
    for i in range(n):
        cnt[i + 1] += ka
    for j in range(m):
        for t in range(kb):
            cnt[idx_ba[j, t] + 1] += 1
    for e in range(extra_i.size):
        cnt[extra_i[e] + 1] += 1
    for i in range(n):
        cnt[i + 1] += cnt[i]
    fill = cnt[:n].copy()
    cols = np.empty(cnt[n], np.int64)
    for i in range(n):
        for t in range(ka):
            cols[fill[i]] = idx_ab[i, t]
            fill[i] += 1
    for j in range(m):
        for t in range(kb):
            i = idx_ba[j, t]
            cols[fill[i]] = j
            fill[i] += 1
    for e in range(extra_i.size):
        i = extra_i[e]
        cols[fill[i]] = extra_j[e]
        fill[i] += 1
    square = q == 2.0
    seen = np.full(m, -1, np.int64)  # row that last took column j (duplicates dropped)
    out_i = np.empty(cnt[n], np.int64)
    out_j = np.empty(cnt[n], np.int64)
    out_g = np.empty(cnt[n])
    c = 0
    for i in range(n):
        a0, a1, dai = a[i, 0], a[i, 1], da_q[i]
        for s in range(cnt[i], cnt[i + 1]):
            j = cols[s]
            if seen[j] == i:
                continue
            seen[j] = i
            d0 = abs(a0 - b[j, 0])
            d1 = abs(a1 - b[j, 1])
            d = d0 if d0 > d1 else d1
            w = dai + db_q[j] - (d * d if square else d**q)
            if w > 0.0:
                out_i[c] = i
                out_j[c] = j
                out_g[c] = w
                c += 1
    return out_i[:c], out_j[:c], out_g[:c]


@nb.njit(cache=True)
def knn_linf(x, y, k):
    """Indices of the ``k`` nearest points of ``y`` (L-infinity) to each point of ``x``.

    A sweep along the births: ``y`` sorted by birth, two pointers leave the position of ``x_i``
    and stop once the birth gap alone exceeds the ``k``-th best distance. Diagram points crowd
    the line ``D = 0``, where this takes about ``k`` steps each side (cheaper than a k-d tree's
    build and queries at these sizes). Ties are broken arbitrarily: the pairs are candidates
    only, optimality is proven elsewhere.

    Returns
    -------
    ndarray of int64, shape (len(x), min(k, len(y)))
    """
    n, m = x.shape[0], y.shape[0]
    kk = min(k, m)
    order = np.argsort(y[:, 0])
    yb = np.empty(m)
    yd = np.empty(m)
    for r in range(m):
        yb[r] = y[order[r], 0]
        yd[r] = y[order[r], 1]
    out = np.empty((n, kk), np.int64)
    best = np.empty(kk)
    best_r = np.empty(kk, np.int64)
    for i in range(n):
        xb, xd = x[i, 0], x[i, 1]
        cnt = 0
        hi = np.searchsorted(yb, xb)
        lo = hi - 1
        while lo >= 0 or hi < m:
            # The nearer side in birth goes next; stop when neither can beat the k-th best.
            gl = xb - yb[lo] if lo >= 0 else np.inf
            gh = yb[hi] - xb if hi < m else np.inf
            if gl <= gh:
                r, gap = lo, gl
                lo -= 1
            else:
                r, gap = hi, gh
                hi += 1
            if cnt == kk and gap >= best[kk - 1]:
                break
            dd = abs(xd - yd[r])
            d = gap if gap > dd else dd
            if cnt < kk:
                u = cnt
                cnt += 1
            elif d < best[kk - 1]:
                u = kk - 1
            else:
                continue
            while u > 0 and best[u - 1] > d:
                best[u] = best[u - 1]
                best_r[u] = best_r[u - 1]
                u -= 1
            best[u] = d
            best_r[u] = r
        for t in range(kk):
            out[i, t] = order[best_r[t]]
    return out
