"""Pair gains of two diagrams (compiled with numba): every positive-gain pair of a small problem;
and the cost of a matching.

The gain of ``(a_i, b_j)`` is ``da_i^q + db_j^q - |a_i - b_j|^q`` (L-infinity distance): what
matching the pair saves over sending both points to the diagonal. A pair without a positive gain
is never needed in an optimal matching.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _dq(d, q):
    return d * d if q == 2.0 else (d if q == 1.0 else d**q)


@nb.njit(cache=True)
def _grow(x, cap):
    y = np.empty(cap, x.dtype)
    y[:x.size] = x
    return y


@nb.njit(cache=True)
def all_gain_pairs(a, b, da_q, db_q, q):
    """Every pair ``(i, j)`` with a positive gain, and the gains (``(ia, ib, g)``, by row)."""
    n, m = a.shape[0], b.shape[0]
    square = q == 2.0
    b0 = b[:, 0].copy()
    b1 = b[:, 1].copy()
    cap = max(1024, 4 * (n + m))
    ia = np.empty(cap, np.int64)
    ib = np.empty(cap, np.int64)
    g = np.empty(cap)
    row_g = np.empty(m)
    k = 0
    for i in range(n):
        a0, a1, dai = a[i, 0], a[i, 1], da_q[i]
        # A row's gains first (a loop without branches or stores at moving places, which the
        # compiler vectorises), then the positive ones kept without a branch; growth checked
        # once per row. 20 % faster than one loop doing both.
        if square:
            for j in range(m):
                d = max(abs(a0 - b0[j]), abs(a1 - b1[j]))
                row_g[j] = dai + db_q[j] - d * d
        else:
            for j in range(m):
                d = max(abs(a0 - b0[j]), abs(a1 - b1[j]))
                row_g[j] = dai + db_q[j] - d**q
        if k + m > cap:
            cap = max(2 * cap, k + m)
            ia, ib, g = _grow(ia, cap), _grow(ib, cap), _grow(g, cap)
        for j in range(m):
            w = row_g[j]
            ia[k] = i
            ib[k] = j
            g[k] = w
            k += 1 if w > 0.0 else 0
    return ia[:k], ib[:k], g[:k]


@nb.njit(cache=True)
def matching_cost(a, b, da_q, db_q, q, mate_r):
    """``sum cost^q`` of the matching ``mate_r`` (partner in ``b`` of each point of ``a``, -1:
    diagonal; the points of ``b`` left over go to the diagonal), term by term from the
    coordinates, compensated (Neumaier)."""
    n, m = a.shape[0], b.shape[0]
    free_b = np.ones(m, np.bool_)
    for i in range(n):
        if mate_r[i] >= 0:
            free_b[mate_r[i]] = False
    s = 0.0
    c = 0.0
    for t in range(n + m):
        if t < n:
            j = mate_r[t]
            if j >= 0:
                d0 = abs(a[t, 0] - b[j, 0])
                d1 = abs(a[t, 1] - b[j, 1])
                d = _dq(d0 if d0 > d1 else d1, q)
            else:
                d = da_q[t]
        else:
            if not free_b[t - n]:
                continue
            d = db_q[t - n]
        u = s + d
        c += (s - u) + d if abs(s) >= abs(d) else (d - u) + s
        s = u
    return s + c
