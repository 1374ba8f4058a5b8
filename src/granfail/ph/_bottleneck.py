"""Exact bottleneck matching of two diagrams' finite parts (compiled with numba).

``d_B = min t`` such that every point with ``delta > t`` (its L-infinity distance to the diagonal)
can be matched to a point of the other diagram within ``t``, the others going to the diagonal.
By the Mendelsohn-Dulmage theorem a matching covering both such sets exists exactly when one
covers those of ``a`` and one covers those of ``b`` (two plain maximum matchings, no diagonal
copies). The answer is one of the pair distances or diagonal distances, and the test is monotone
in ``t``, so it is found by a search over those values:

- ``lower``: every point must go somewhere, so ``t >= max_p min(delta_p, distance to p's nearest
  neighbour)``; on nearby diagrams (consecutive snapshots) the test often passes there at once;
- otherwise ``t`` doubles until the test passes, the interval is halved on the reals a fixed
  number of times, and a binary search over the distinct distances left in it (a birth-sorted
  window scan, and the diagonal distances) finds the least passing one.

The graph is never stored: near ``D = 0`` a point has thousands of partners within ``t``, and
materialising them (or the pairs within ``max(delta_a, delta_b)``, the candidates of a
``delta``-pruned formulation) was most of the time. Each test scans birth windows instead.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _sorted_by_birth(b):
    order = np.argsort(b[:, 0])
    return order, b[order, 0].copy(), b[order, 1].copy()


@nb.njit(cache=True)
def _covers(xb, xd, must, yb, yd, t):
    """Whether a matching within ``t`` covers every point of ``x`` with ``must`` (both sets
    sorted by birth: births ``xb, yb``, deaths ``xd, yd``).

    The graph is never stored (near ``D = 0`` a point has thousands of partners within ``t``):
    a point's partners are scanned in its birth window ``[b - t, b + t]``. Greedy first, in birth
    order, each point to the first free partner of its window (for points on one line, all
    windows of one width, this alone is a maximum matching; off the line it is nearly one),
    then augmenting paths (iterative depth-first search, visit stamps) from the points left.
    """
    n, m = xb.size, yb.size
    mate_x = np.full(n, -1, np.int64)
    mate_y = np.full(m, -1, np.int64)
    start = np.empty(n, np.int64)
    for i in range(n):
        start[i] = np.searchsorted(yb, xb[i] - t, side="left")
    for i in range(n):
        if not must[i]:
            continue
        r = start[i]
        while r < m and yb[r] <= xb[i] + t:
            if mate_y[r] < 0 and abs(xd[i] - yd[r]) <= t:
                mate_x[i] = r
                mate_y[r] = i
                break
            r += 1
    stamp = np.zeros(m, np.int64)
    stack_i = np.empty(n + 1, np.int64)
    stack_r = np.empty(n + 1, np.int64)
    for f in range(n):
        if not must[f] or mate_x[f] >= 0:
            continue
        top = 0
        stack_i[0] = f
        stack_r[0] = start[f]
        found = False
        while top >= 0 and not found:
            i = stack_i[top]
            r = stack_r[top]
            if r >= m or yb[r] > xb[i] + t:
                top -= 1
                continue
            stack_r[top] = r + 1
            if stamp[r] == f + 1 or abs(xd[i] - yd[r]) > t:
                continue
            stamp[r] = f + 1
            w = mate_y[r]
            if w < 0:
                # Augment along the stack: each point on it takes the partner it went through.
                for s in range(top, -1, -1):
                    ii = stack_i[s]
                    rr = stack_r[s] - 1
                    mate_x[ii] = rr
                    mate_y[rr] = ii
                found = True
            else:
                top += 1
                stack_i[top] = w
                stack_r[top] = start[w]
        if not found:
            return False
    return True


@nb.njit(cache=True)
def _feasible(ab, ad, da, bb, bd, db, t):
    return _covers(ab, ad, da > t, bb, bd, t) and _covers(bb, bd, db > t, ab, ad, t)


@nb.njit(cache=True)
def _values_in(ab, ad, da, bb, bd, db, lo, hi):
    """The distinct pair and diagonal distances in ``(lo, hi]``, sorted."""
    cap = 64
    out = np.empty(cap)
    k = 0
    for i in range(ab.size):
        r = np.searchsorted(bb, ab[i] - hi, side="left")
        while r < bb.size and bb[r] <= ab[i] + hi:
            d0 = abs(ab[i] - bb[r])
            d1 = abs(ad[i] - bd[r])
            d = d0 if d0 > d1 else d1
            if lo < d <= hi:
                if k == cap:
                    cap *= 2
                    out2 = np.empty(cap)
                    out2[:k] = out[:k]
                    out = out2
                out[k] = d
                k += 1
            r += 1
    vals = np.concatenate((out[:k], da, db))
    return np.unique(vals[(vals > lo) & (vals <= hi)])


@nb.njit(cache=True)
def _nearest_lower(xb, xd, yb, yd, dx):
    """``max_i min(dx_i, distance from x_i to its nearest point of y)`` (a lower bound of d_B)."""
    low = 0.0
    for i in range(xb.size):
        x0, x1 = xb[i], xd[i]
        best = dx[i]
        hi = np.searchsorted(yb, x0)
        lo = hi - 1
        while lo >= 0 and x0 - yb[lo] < best:
            d = max(x0 - yb[lo], abs(x1 - yd[lo]))
            if d < best:
                best = d
            lo -= 1
        while hi < yb.size and yb[hi] - x0 < best:
            d = max(yb[hi] - x0, abs(x1 - yd[hi]))
            if d < best:
                best = d
            hi += 1
        if best > low:
            low = best
    return low


@nb.njit(cache=True)
def bottleneck_finite(a, b):
    """Exact bottleneck distance of two non-empty sets of finite points (module docstring)."""
    oa, ab, ad = _sorted_by_birth(a)
    ob, bb, bd = _sorted_by_birth(b)
    da = 0.5 * np.abs(ab - ad)
    db = 0.5 * np.abs(bb - bd)
    t = max(_nearest_lower(ab, ad, bb, bd, da), _nearest_lower(bb, bd, ab, ad, db))
    if _feasible(ab, ad, da, bb, bd, db, t):
        return t  # the lower bound passes: it is the answer
    top = max(da.max(), db.max())  # everything to the diagonal: always feasible
    lo, hi = t, t
    while hi < top:
        lo, hi = hi, min(2.0 * hi if hi > 0.0 else top * 1e-6, top)
        if _feasible(ab, ad, da, bb, bd, db, hi):
            break
    # The answer is in (lo, hi]: halve the interval on the reals until few distances lie in
    # it, then a binary search over those distances.
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        if _feasible(ab, ad, da, bb, bd, db, mid):
            hi = mid
        else:
            lo = mid
    vals = _values_in(ab, ad, da, bb, bd, db, lo, hi)
    if vals.size == 0:
        return hi  # unreachable in exact arithmetic (the least passing value is in (lo, hi])
    i, j = 0, vals.size - 1  # vals[j] passes: nothing changes between it and hi
    while i < j:
        mid = (i + j) // 2
        if _feasible(ab, ad, da, bb, bd, db, vals[mid]):
            j = mid
        else:
            i = mid + 1
    return vals[i]
