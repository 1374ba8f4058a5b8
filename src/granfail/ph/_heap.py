"""Indexed binary min-heap on parallel arrays (keys, int64 values, slot of each value), compiled
with numba.

Each value is in the heap at most once and its key is lowered in place (``pos`` holds its slot,
-1 when absent): a Hungarian search relaxes a node many times but pops it once. With a lazy heap
(a push per relaxation, stale entries skipped) the real-run searches popped 4-5 times as often.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True)
def iheap_update(hk, hv, pos, size, key, val):
    """Insert ``val`` (an int in ``0..pos.size-1``) with ``key``, or lower its key if it is in the
    heap (``pos[val]`` its slot, -1 when absent); returns the new size."""
    k = pos[val]
    if k < 0:
        k = size
        size += 1
    elif hk[k] <= key:
        return size
    hk[k] = key
    hv[k] = val
    while k > 0:
        p = (k - 1) // 2
        if hk[p] <= key:
            break
        hk[k] = hk[p]
        hv[k] = hv[p]
        pos[hv[k]] = k
        k = p
    hk[k] = key
    hv[k] = val
    pos[val] = k
    return size


@nb.njit(cache=True)
def iheap_pop(hk, hv, pos, size):
    """Pop the smallest entry of the indexed heap (its ``pos`` set to -1); ``(key, val, size)``."""
    key, val = hk[0], hv[0]
    pos[val] = -1
    size -= 1
    if size == 0:
        return key, val, size
    lk, lv = hk[size], hv[size]
    k = 0
    while True:
        c = 2 * k + 1
        if c >= size:
            break
        if c + 1 < size and hk[c + 1] < hk[c]:
            c += 1
        if lk <= hk[c]:
            break
        hk[k] = hk[c]
        hv[k] = hv[c]
        pos[hv[k]] = k
        k = c
    hk[k] = lk
    hv[k] = lv
    pos[lv] = k
    return key, val, size
