"""The atomics and the barrier of the step's one parallel region (backends/numba/atomics.py)."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba import njit, prange

import granfail.backends.numba  # noqa: F401  (the threading layer asked for before any parallel call)
from granfail.backends.numba.atomics import (BARRIER_WORDS, atomic_add, atomic_cas, atomic_load, atomic_store,
                                             barrier, region_gate, reset_barrier)


@njit
def _ops(a):
    old = atomic_add(a, 0, 5)
    atomic_store(a, 1, 7)
    swapped = atomic_cas(a, 2, 0, 9)
    refused = atomic_cas(a, 3, 1, 9)
    return old, atomic_load(a, 0), atomic_load(a, 1), swapped, refused


def test_atomic_operations_do_what_they_say():
    a = np.array([2, 0, 0, 4], np.int64)
    assert _ops(a) == (2, 7, 7, True, False)
    assert a.tolist() == [7, 7, 9, 4]


@njit
def _gate_one_after_the_other(bar, patience):
    """Two workers of a region that the runtime runs one after the other (a nested region)."""
    reset_barrier(bar)
    first = region_gate(bar, 0, 2, patience)
    second = region_gate(bar, 1, 2, patience)
    return first, second


def test_a_worker_left_alone_at_the_gate_does_the_work_and_the_late_one_nothing():
    bar = np.zeros(BARRIER_WORDS, np.int64)
    assert _gate_one_after_the_other(bar, 100) == (1, 0)


@njit(parallel=True)
def _rounds_at_a_barrier(bar, marks, seen, rounds, patience):
    """Each worker writes its round into ``marks``, meets the other at the barrier and reads the
    other's mark: after the barrier it must be this round's."""
    reset_barrier(bar)
    for r in prange(2):
        team = region_gate(bar, r, 2, patience)
        if team != 2:
            seen[r, 0] = -team - 1  # (not run together: recorded, the test skips)
            continue
        for s in range(rounds):
            marks[r * 8] = s
            barrier(bar, 2)
            seen[r, s] = marks[(1 - r) * 8]
            barrier(bar, 2)  # (nobody writes the next round's mark before both have read)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
def test_two_workers_see_each_others_writes_after_every_barrier():
    numba.set_num_threads(2)
    try:
        rounds = 2000
        bar = np.zeros(BARRIER_WORDS, np.int64)
        marks = np.full(16, -1, np.int64)
        seen = np.full((2, rounds), -1, np.int64)
        _rounds_at_a_barrier(bar, marks, seen, rounds, 200_000)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    if seen[0, 0] < -1 or seen[1, 0] < -1:
        pytest.skip("the runtime did not run the two workers together")
    np.testing.assert_array_equal(seen, np.broadcast_to(np.arange(rounds), (2, rounds)))
