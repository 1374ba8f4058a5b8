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
