"""Optimal matching of diagram points that lie on one line ``D = 0`` (compiled with numba).

In a contact network most beta_1 classes never die (few triangles), so with ``essential =
"finite"`` most beta_1 points are ``(B, 0)``. Between two such points the cost is ``|B - B'|^q``,
to the diagonal ``(B / 2)^q``: a matching on a line with a convex cost of the difference, for
which crossing pairs can always be uncrossed, so an optimal matching is monotone and is an
alignment of the two sorted birth lists, found by dynamic programming. Between snapshots of a
pull the births drift together (the force scale moves), so the partners are many ranks away and
a nearest-neighbour candidate set misses them; the alignment finds them. It only proposes
candidate pairs: optimality on the whole diagram is proven by the dual certificate.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def align_line(x, y, q):
    """Optimal monotone partial matching of sorted ``x`` to sorted ``y`` (all ``>= 0``).

    Pair cost ``|x_i - y_j|^q``, unmatched cost ``(x_i / 2)^q`` and ``(y_j / 2)^q``.

    Returns
    -------
    ndarray of int64, shape (len(x),)
        The partner in ``y`` of each ``x_i``, ``-1`` for the diagonal.
    """
    n, m = x.size, y.size
    dx = np.empty(n)
    dy = np.empty(m)
    for i in range(n):
        dx[i] = (0.5 * x[i]) ** q
    for j in range(m):
        dy[j] = (0.5 * y[j]) ** q
    prev = np.empty(m + 1)
    cur = np.empty(m + 1)
    # Choice per cell: 0 pair, 1 x to the diagonal, 2 y to the diagonal.
    choice = np.empty((n + 1, m + 1), np.uint8)
    prev[0] = 0.0
    choice[0, 0] = 0
    for j in range(1, m + 1):
        prev[j] = prev[j - 1] + dy[j - 1]
        choice[0, j] = 2
    square = q == 2.0
    for i in range(1, n + 1):
        xi = x[i - 1]
        dxi = dx[i - 1]
        cur[0] = prev[0] + dxi
        choice[i, 0] = 1
        for j in range(1, m + 1):
            d = abs(xi - y[j - 1])
            best = prev[j - 1] + (d * d if square else d**q)
            c = 0
            t = prev[j] + dxi
            if t < best:
                best, c = t, 1
            t = cur[j - 1] + dy[j - 1]
            if t < best:
                best, c = t, 2
            cur[j] = best
            choice[i, j] = c
        prev, cur = cur, prev
    partner = np.full(n, -1, np.int64)
    i, j = n, m
    while i > 0 or j > 0:
        c = choice[i, j]
        if c == 0:
            partner[i - 1] = j - 1
            i -= 1
            j -= 1
        elif c == 1:
            i -= 1
        else:
            j -= 1
    return partner


@nb.njit(cache=True)
def line_alignment(a, b, q, width, min_line, max_cells):
    """The optimal alignment of the points of ``a`` and ``b`` on ``D = 0`` and its band of pairs.

    Parameters
    ----------
    a, b : ndarray, shape (n, 2) and (m, 2)
    q : float
    width : int
        The band: each aligned row with the columns within ``width`` ranks of its partner.
    min_line, max_cells : int
        No alignment with fewer line points than ``min_line`` on either side, or more than
        ``max_cells`` table cells.

    Returns
    -------
    mate_r : ndarray of int64, shape (n,)
        The partner of each aligned row, -1 elsewhere (all -1 without an alignment).
    rows : ndarray of int64
        The aligned rows by birth.
    band_i, band_j : ndarray of int64
        The band's pairs.
    """
    n, m = a.shape[0], b.shape[0]
    mate_r = np.full(n, -1, np.int64)
    la = np.flatnonzero(a[:, 1] == 0.0)
    lb = np.flatnonzero(b[:, 1] == 0.0)
    if min(la.size, lb.size) < min_line or la.size * lb.size > max_cells:
        empty = np.empty(0, np.int64)
        return mate_r, empty, empty, empty
    xa = a[la, 0]
    xb = b[lb, 0]
    sa = np.argsort(xa, kind="mergesort")
    sb = np.argsort(xb, kind="mergesort")
    oa = la[sa]
    ob = lb[sb]
    partner = align_line(xa[sa], xb[sb], q)
    na = 0
    for r in range(partner.size):
        if partner[r] >= 0:
            na += 1
    rows = np.empty(na, np.int64)
    w = 2 * width + 1
    band_i = np.empty(na * w, np.int64)
    band_j = np.empty(na * w, np.int64)
    top = ob.size - 1
    c = 0
    for r in range(partner.size):
        p = partner[r]
        if p < 0:
            continue
        i = oa[r]
        mate_r[i] = ob[p]
        rows[c] = i
        for s in range(-width, width + 1):
            band_i[c * w + s + width] = i
            band_j[c * w + s + width] = ob[min(max(p + s, 0), top)]
        c += 1
    return mate_r, rows, band_i, band_j
