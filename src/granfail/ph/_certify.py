"""Optimality certificate of a diagram matching (compiled with numba).

The solve of :mod:`granfail.ph._hungarian` on the sparse candidate graph returns duals
``y, z >= 0`` (0 on unmatched points) with ``y_i + z_j >= g_ij`` on its pairs, tight on the
matched ones: they prove the matching optimal on that graph. They prove it for the full problem
(LP duality) once no pair outside the graph violates ``y_i + z_j >= g_ij``. Only pairs with a
positive gain ``g_ij = da_i^q + db_j^q - |a_i - b_j|^q`` need checking (the others are never
needed in an optimal matching: both points to the diagonal is no dearer). The kernel below
finds the violated pairs (with potentials ``pa = y``, ``pb = -z``), which the caller adds to the
graph before solving again.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def gain_violations_bucketed(a, b, da_q, db_q, q, pa, pb, tol, per_row, n_groups):
    """Pairs whose residual arc ``A_i -> B_j`` has a negative reduced cost under potentials ``pa, pb``,
    found with a search pruned by the potentials.

    The reduced cost of ``A_i -> B_j`` is ``d^q - alpha_i - beta_j`` with ``alpha_i = da_i^q - pa_i``
    and ``beta_j = db_j^q + pb_j`` (``d = |a_i - b_j|``), so a violation needs
    ``d^q < alpha_i + beta_j`` as well as ``d^q < da_i^q + db_j^q`` (positive gain). The points
    of ``b`` are split into ``n_groups`` groups by ``beta`` (each sorted by birth); in a group
    with largest ``beta`` ``B`` and largest ``db^q`` ``D`` only the points within
    ``min(alpha_i + B, da_i^q + D)^(1/q)`` of ``a_i`` in both coordinates can be violated, so
    only that birth window is scanned. Each scanned pair gets the exact test (negative reduced
    cost and positive gain); the window is widened by a relative margin far above rounding.

    Returns
    -------
    vi, vj : ndarray of int64
        The violated pairs kept (the ``per_row`` most violated of each row).
    vg : ndarray
        Their gains.
    work : int
        Pairs tested plus windows searched (what the scan cost, for the caller's work bound).
    """
    n, m = a.shape[0], b.shape[0]
    out_i = np.empty(n * per_row, np.int64)
    out_j = np.empty(n * per_row, np.int64)
    out_g = np.empty(n * per_row)
    best = np.empty(per_row)
    best_g = np.empty(per_row)
    best_j = np.empty(per_row, np.int64)
    beta = np.empty(m)
    for j in range(m):
        beta[j] = db_q[j] + pb[j]
    by_beta = np.argsort(beta)
    g = max(1, min(n_groups, m))
    bounds = np.empty(g + 1, np.int64)
    for t in range(g + 1):
        bounds[t] = (t * m) // g
    # Within each group: sorted by birth.
    order = np.empty(m, np.int64)
    births = np.empty(m)
    deaths = np.empty(m)
    gbeta = np.empty(g)
    gdbq = np.empty(g)
    for t in range(g):
        s, e = bounds[t], bounds[t + 1]
        idx = by_beta[s:e]
        sub = np.argsort(b[idx, 0])
        mb = -np.inf
        md = 0.0
        for r in range(e - s):
            j = idx[sub[r]]
            order[s + r] = j
            births[s + r] = b[j, 0]
            deaths[s + r] = b[j, 1]
            if beta[j] > mb:
                mb = beta[j]
            if db_q[j] > md:
                md = db_q[j]
        gbeta[t] = mb
        gdbq[t] = md
    k = 0
    work = 0
    for i in range(n):
        for t in range(per_row):
            best[t] = -tol
            best_j[t] = -1
        alpha = da_q[i] - pa[i]
        ai0 = a[i, 0]
        ai1 = a[i, 1]
        for t in range(g):
            s, e = bounds[t], bounds[t + 1]
            if e <= s:
                continue
            bound = alpha + gbeta[t]
            bg = da_q[i] + gdbq[t]
            if bg < bound:
                bound = bg
            if not (bound > 0.0):
                continue
            reach = bound ** (1.0 / q) * (1.0 + 1e-9)
            lo = s + np.searchsorted(births[s:e], ai0 - reach, side="left")
            hi = s + np.searchsorted(births[s:e], ai0 + reach, side="right")
            work += hi - lo + 1
            for r in range(lo, hi):
                d1 = abs(ai1 - deaths[r])
                if d1 > reach:
                    continue
                j = order[r]
                d0 = abs(ai0 - births[r])
                d = d0 if d0 > d1 else d1
                w = da_q[i] + db_q[j] - (d * d if q == 2.0 else d**q)
                if w <= 0.0:
                    continue
                red = -w + pa[i] - pb[j]
                if red < best[per_row - 1]:
                    u = per_row - 1
                    while u > 0 and best[u - 1] > red:
                        best[u] = best[u - 1]
                        best_j[u] = best_j[u - 1]
                        best_g[u] = best_g[u - 1]
                        u -= 1
                    best[u] = red
                    best_j[u] = j
                    best_g[u] = w
        for t in range(per_row):
            if best_j[t] >= 0:
                out_i[k] = i
                out_j[k] = best_j[t]
                out_g[k] = best_g[t]
                k += 1
    return out_i[:k], out_j[:k], out_g[:k], work
