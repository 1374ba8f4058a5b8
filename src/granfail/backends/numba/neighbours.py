"""Neighbour lists of the Numba backend: the pairs within reach (cell grid) and their split between threads."""

from __future__ import annotations

import numpy as np
from numba import njit

from .stores import BATCH, LANE_FIELDS, PAIR_FIELDS


@njit(cache=True, error_model="numpy")
def build_pairs(x, rad, large, skin):
    """Candidate pairs (i < j, sorted) with centre distance below ``r_i + r_j + skin``.

    Small bodies are binned in a cell grid sized by the largest small body; large bodies (the
    intruder) are tested against every body directly, so they do not inflate the cells.
    """
    n = x.shape[0]
    nsmall = 0
    rmax = 0.0
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for k in range(n):
        if not large[k]:
            nsmall += 1
            rmax = max(rmax, rad[k])
            for c in range(3):
                lo[c] = min(lo[c], x[k, c])
                hi[c] = max(hi[c], x[k, c])
    ci = np.empty(64, np.int64)
    cj = np.empty(64, np.int64)
    count = 0
    if nsmall > 1:
        cell = 2.0 * rmax + skin
        dims = np.empty(3, np.int64)
        for c in range(3):
            dims[c] = int((hi[c] - lo[c]) / cell) + 1
        # keep the grid no larger than a few cells per body (a stray body must not explode it)
        while dims[0] * dims[1] * dims[2] > 8 * nsmall + 64:
            cell *= 1.5
            for c in range(3):
                dims[c] = int((hi[c] - lo[c]) / cell) + 1
        ncell = dims[0] * dims[1] * dims[2]
        cid = np.full(n, -1, np.int64)
        cstart = np.zeros(ncell + 1, np.int64)
        for k in range(n):
            if not large[k]:
                ix = min(int((x[k, 0] - lo[0]) / cell), dims[0] - 1)
                iy = min(int((x[k, 1] - lo[1]) / cell), dims[1] - 1)
                iz = min(int((x[k, 2] - lo[2]) / cell), dims[2] - 1)
                cid[k] = (ix * dims[1] + iy) * dims[2] + iz
                cstart[cid[k] + 1] += 1
        for c in range(ncell):
            cstart[c + 1] += cstart[c]
        fill = cstart[:-1].copy()
        order = np.empty(nsmall, np.int64)
        for k in range(n):
            if cid[k] >= 0:
                order[fill[cid[k]]] = k
                fill[cid[k]] += 1
        # the bodies' centres and radii in cell order, so that a cell's bodies are adjacent in
        # memory; each pair of cells is visited once: a cell with itself and with the 13 of its
        # neighbours that come after it (half the stencil). The same pairs as every body against
        # its 27 cells, 2.2x faster (settled column: 1.1 against 2.4 ms)
        xs = np.empty((nsmall, 3))
        rs = np.empty(nsmall)
        for e in range(nsmall):
            for c in range(3):
                xs[e, c] = x[order[e], c]
            rs[e] = rad[order[e]]
        for c0 in range(ncell):
            a0 = cstart[c0]
            a1 = cstart[c0 + 1]
            if a0 == a1:
                continue
            iz = c0 % dims[2]
            iy = (c0 // dims[2]) % dims[1]
            ix = c0 // (dims[1] * dims[2])
            for a in range(a0, a1):
                for b in range(a + 1, a1):
                    if _within(xs, rs, a, b, skin):
                        ci, cj, count = _append(ci, cj, count, order[a], order[b])
            for off in range(13):
                # the offsets after (0, 0, 0) in (dx, dy, dz) order: 14..26 of the 27
                dx = (14 + off) // 9 - 1
                dy = ((14 + off) // 3) % 3 - 1
                dz = (14 + off) % 3 - 1
                ax = ix + dx
                ay = iy + dy
                az = iz + dz
                if ax < 0 or ax >= dims[0] or ay < 0 or ay >= dims[1] or az < 0 or az >= dims[2]:
                    continue
                cc = (ax * dims[1] + ay) * dims[2] + az
                for a in range(a0, a1):
                    for b in range(cstart[cc], cstart[cc + 1]):
                        if _within(xs, rs, a, b, skin):
                            ci, cj, count = _append(ci, cj, count, order[a], order[b])
    for k in range(n):
        if not large[k]:
            continue
        for m in range(n):
            if m == k or (large[m] and m < k):
                continue
            if _within(x, rad, k, m, skin):
                ci, cj, count = _append(ci, cj, count, k, m)
    return _sorted_pairs(ci, cj, count, n)


@njit(cache=True, error_model="numpy")
def _sorted_pairs(ci, cj, count, n):
    """The first ``count`` pairs sorted by first body, then second: a counting sort on the first
    body and an insertion sort of each body's few partners (no general sort: compiling
    ``np.argsort`` cost seconds of cold JIT)."""
    start = np.zeros(n + 1, np.int64)
    for e in range(count):
        start[ci[e] + 1] += 1
    for k in range(n):
        start[k + 1] += start[k]
    fill = np.empty(n, np.int64)
    for k in range(n):
        fill[k] = start[k]
    pi = np.empty(count, np.int64)
    pj = np.empty(count, np.int64)
    for e in range(count):
        k = ci[e]
        pi[fill[k]] = k
        pj[fill[k]] = cj[e]
        fill[k] += 1
    for k in range(n):
        for a in range(start[k] + 1, start[k + 1]):
            m = pj[a]
            b = a - 1
            while b >= start[k] and pj[b] > m:
                pj[b + 1] = pj[b]
                b -= 1
            pj[b + 1] = m
    return pi, pj


@njit(cache=True, error_model="numpy")
def count_within(x, rad, pi, pj, gap):
    """How many of the pairs (pi, pj) have surfaces less than ``gap`` apart (the skin tuner's
    measure of the shell, see :mod:`.skin_tuner`; 25x faster than the same in NumPy)."""
    count = 0
    for p in range(pi.shape[0]):
        if _within(x, rad, pi[p], pj[p], gap):
            count += 1
    return count


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _within(x, rad, k, m, skin):
    """Are bodies k and m closer than the neighbour cut-off ``r_k + r_m + skin``?"""
    cut = rad[k] + rad[m] + skin
    d2 = 0.0
    for c in range(3):
        d = x[k, c] - x[m, c]
        d2 += d * d
    return d2 < cut * cut


@njit(cache=True, error_model="numpy")
def _append(ci, cj, count, a, b):
    """Append the pair of bodies a and b (as ``(min, max)``), doubling the arrays when full."""
    if count == ci.shape[0]:
        grown_i = np.empty(2 * count, np.int64)
        grown_j = np.empty(2 * count, np.int64)
        for e in range(count):  # (a loop, not slices: their shape checks cost seconds of cold JIT)
            grown_i[e] = ci[e]
            grown_j[e] = cj[e]
        ci, cj = grown_i, grown_j
    ci[count] = min(a, b)
    cj[count] = max(a, b)
    return ci, cj, count + 1


def partition(pi, pj, n, nchunks, shares=None):
    """Split bodies into ``nchunks`` contiguous chunks with about equal numbers of pairs, or
    about the fractions ``shares`` of the pairs (one per chunk, summing to 1).

    Returns what :func:`split_at` returns for those chunks.
    """
    npairs = pi.shape[0]
    first = np.searchsorted(pi, np.arange(n + 1))  # first pair whose first body is >= k
    if shares is None:
        cut = np.arange(nchunks + 1) / max(nchunks, 1)
    else:
        cut = np.concatenate(([0.0], np.cumsum(shares)))
    bounds = np.searchsorted(first, cut * npairs)
    bounds[0], bounds[-1] = 0, n
    return split_at(pi, pj, n, np.maximum.accumulate(np.minimum(bounds, n)), first)


def split_at(pi, pj, n, chunk_body, first=None):
    """The chunks whose bodies start at ``chunk_body`` (``chunk_body[0] = 0``, last ``n``);
    ``first[k]``, the first pair whose first body is >= k, is computed when not given.

    Returns ``(chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes,
    cross_blocks, events)``: chunk t owns bodies ``chunk_body[t]:chunk_body[t+1]`` and pairs
    ``chunk_pair[t]:chunk_pair[t+1]`` (the pairs are sorted by their first body); ``cross`` lists
    the pairs whose second body lies in a later chunk (chunk t's are
    ``cross[cross_chunk[t]:cross_chunk[t+1]]``, an even share), and body k receives
    ``cross_pair[cross_off[k]:cross_off[k+1]]`` (in pair order); ``lanes``, ``cross_blocks``
    and ``events`` are each chunk's scratch rows for :func:`.step.run_steps`. Mark the crossing
    pairs in the pair store with :func:`mark_own_pairs`.
    """
    chunk_body = np.asarray(chunk_body, np.int64)
    nchunks = chunk_body.shape[0] - 1
    if first is None:
        first = np.searchsorted(pi, np.arange(n + 1))
    chunk_pair = first[chunk_body].astype(np.int64)
    owner = np.searchsorted(chunk_body, np.arange(n), side="right") - 1
    cross = np.flatnonzero(owner[pi] != owner[pj]).astype(np.int64)
    cross_pair = cross[np.argsort(pj[cross], kind="stable")]
    cross_off = np.searchsorted(pj[cross_pair], np.arange(n + 1)).astype(np.int64)
    # any thread may compute any crossing pair (each writes only its own slot and row): share
    # them out evenly
    cross_chunk = (np.arange(nchunks + 1) * cross.shape[0]) // max(nchunks, 1)
    lanes = np.zeros((nchunks, LANE_FIELDS * BATCH))
    cross_blocks = np.zeros((nchunks, PAIR_FIELDS * BATCH))
    events = np.zeros((nchunks, BATCH), np.uint64)
    return chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes, cross_blocks, events
