"""Binary min-heap on two parallel arrays (keys, int64 values), compiled with numba.

Lazy deletion: a caller pushes a key again instead of decreasing it and skips stale entries.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True)
def heap_push(hk, hv, size, key, val):
    """Push ``(key, val)`` onto the heap of ``size`` entries; returns the new size."""
    k = size
    hk[k] = key
    hv[k] = val
    while k > 0:
        p = (k - 1) // 2
        if hk[p] <= hk[k]:
            break
        hk[p], hk[k] = hk[k], hk[p]
        hv[p], hv[k] = hv[k], hv[p]
        k = p
    return size + 1


@nb.njit(cache=True)
def heap_pop(hk, hv, size):
    """Pop the smallest entry; returns ``(key, val, new size)``."""
    key, val = hk[0], hv[0]
    size -= 1
    hk[0] = hk[size]
    hv[0] = hv[size]
    k = 0
    while True:
        left = 2 * k + 1
        if left >= size:
            break
        c = left
        if left + 1 < size and hk[left + 1] < hk[left]:
            c = left + 1
        if hk[k] <= hk[c]:
            break
        hk[c], hk[k] = hk[k], hk[c]
        hv[c], hv[k] = hv[k], hv[c]
        k = c
    return key, val, size


@nb.njit(cache=True)
def iheap_update(hk, hv, pos, size, key, val):
    """Insert ``val`` (an int in ``0..pos.size-1``) with ``key``, or lower its key if it is in the
    heap (``pos[val]`` its slot, -1 when absent); returns the new size. An indexed heap holds each
    value once: a search that relaxes a node many times pops it once."""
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
