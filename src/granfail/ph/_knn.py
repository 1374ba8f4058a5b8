"""Compiled assembly of the k-nearest-neighbour candidate pairs of :mod:`granfail.ph.distances`."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def merge_knn_pairs(a, b, da, db, q, idx_ab, idx_ba):
    """Distinct pairs ``(i, j)`` with ``j`` among the neighbours of ``a_i`` (``idx_ab``, one row
    per point of ``a``) or ``i`` among those of ``b_j`` (``idx_ba``), kept if
    ``|a_i - b_j|^q <= da_i^q + db_j^q``; sorted by ``(i, j)``.
    """
    n, m = a.shape[0], b.shape[0]
    ka, kb = idx_ab.shape[1], idx_ba.shape[1]
    cnt = np.zeros(n + 1, np.int64)
    for i in range(n):
        cnt[i + 1] += ka
    for j in range(m):
        for t in range(kb):
            cnt[idx_ba[j, t] + 1] += 1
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
    out_i = np.empty(cnt[n], np.int64)
    out_j = np.empty(cnt[n], np.int64)
    k = 0
    for i in range(n):
        row = np.sort(cols[cnt[i]:cnt[i + 1]])
        last = -1
        dq = da[i] ** q
        for s in range(row.size):
            j = row[s]
            if j == last:
                continue
            last = j
            d0 = abs(a[i, 0] - b[j, 0])
            d1 = abs(a[i, 1] - b[j, 1])
            d = d0 if d0 > d1 else d1
            if d**q <= dq + db[j] ** q:
                out_i[k] = i
                out_j[k] = j
                k += 1
    return out_i[:k], out_j[:k]
