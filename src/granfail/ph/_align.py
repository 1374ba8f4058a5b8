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
