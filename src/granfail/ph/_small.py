"""A small matching problem solved in one compiled call (numba): every positive-gain pair, a cold
Hungarian solve (:mod:`granfail.ph._hungarian`) and the cost summed from the coordinates.

At the sizes of slab beta_0 diagrams (tens of points) a solve takes microseconds and the Python
between kernels (array set-up, one dispatch per kernel) was most of the time; here there is one
dispatch. The graph holds every pair that can be in an optimal matching, so the solve is the proof.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ._hungarian import solve_pairs
from ._pairs import all_gain_pairs, matching_cost


@nb.njit(cache=True)
def small_matching(a, b, q, min_line):
    """Optimal ``sum cost^q`` and ``mate_r`` (partner in ``b`` of each point of ``a``, -1:
    diagonal), when either side has fewer than ``min_line`` points on ``D = 0``.

    The sum is compensated (Neumaier), term by term from the coordinates of the matching.

    Returns
    -------
    total : float
    mate_r : ndarray of int64
    solved : bool
        False (and nothing solved) when both sides have ``min_line`` points on ``D = 0``: the
        caller's line warm start applies.
    """
    n, m = a.shape[0], b.shape[0]
    on_a = 0
    for i in range(n):
        on_a += a[i, 1] == 0.0
    on_b = 0
    for j in range(m):
        on_b += b[j, 1] == 0.0
    if min(on_a, on_b) >= min_line:
        return np.nan, np.empty(0, np.int64), False
    da_q = np.empty(n)
    db_q = np.empty(m)
    for i in range(n):
        da_q[i] = (0.5 * abs(a[i, 0] - a[i, 1])) ** q
    for j in range(m):
        db_q[j] = (0.5 * abs(b[j, 0] - b[j, 1])) ** q
    ia, ib, g = all_gain_pairs(a, b, da_q, db_q, q)
    # Cold rows (y = da^q) and reduced columns (z_j = max_i g_ij - y_i, at least 0): feasible,
    # and each column starts tight with its best row, which saves a third of the search work
    # of the fully cold start (z = db^q) on the real slab beta_0 pairs.
    y = da_q.copy()
    z = np.zeros(m)
    for e in range(ia.size):
        r = g[e] - y[ia[e]]
        if r > z[ib[e]]:
            z[ib[e]] = r
    mate_r = np.full(n, -1, np.int64)
    mate_c = np.full(m, -1, np.int64)
    # Rows by index, then columns: on these diagrams fewer search units than by birth.
    no_keys = np.empty(0)
    solve_pairs(n, m, ia, ib, g, y, z, mate_r, mate_c, 1 << 62, no_keys, no_keys)
    return matching_cost(a, b, da_q, db_q, q, mate_r), mate_r, True
