"""Pair gains of two diagrams (compiled with numba): every positive-gain pair of a small problem,
or the gains of given pairs.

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
def all_gain_pairs(a, b, da_q, db_q, q):
    """Every pair ``(i, j)`` with a positive gain, and the gains (``(ia, ib, g)``, by row)."""
    n, m = a.shape[0], b.shape[0]
    cap = 1024
    ia = np.empty(cap, np.int64)
    ib = np.empty(cap, np.int64)
    g = np.empty(cap)
    k = 0
    for i in range(n):
        a0, a1, dai = a[i, 0], a[i, 1], da_q[i]
        for j in range(m):
            d0 = abs(a0 - b[j, 0])
            d1 = abs(a1 - b[j, 1])
            w = dai + db_q[j] - _dq(d0 if d0 > d1 else d1, q)
            if w > 0.0:
                if k == cap:
                    cap *= 2
                    ia2 = np.empty(cap, np.int64)
                    ib2 = np.empty(cap, np.int64)
                    g2 = np.empty(cap)
                    ia2[:k] = ia[:k]
                    ib2[:k] = ib[:k]
                    g2[:k] = g[:k]
                    ia, ib, g = ia2, ib2, g2
                ia[k] = i
                ib[k] = j
                g[k] = w
                k += 1
    return ia[:k], ib[:k], g[:k]


@nb.njit(cache=True)
def pair_gains(a, b, da_q, db_q, q, ia, ib):
    """Gains of the pairs ``(ia, ib)``."""
    g = np.empty(ia.size)
    for e in range(ia.size):
        i, j = ia[e], ib[e]
        d0 = abs(a[i, 0] - b[j, 0])
        d1 = abs(a[i, 1] - b[j, 1])
        g[e] = da_q[i] + db_q[j] - _dq(d0 if d0 > d1 else d1, q)
    return g
