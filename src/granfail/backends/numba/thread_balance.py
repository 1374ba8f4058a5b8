"""Move the boundaries between the threads' chunks of bodies so that the threads finish together.

A step's parallel loop ends when its slowest thread ends. The bodies are split so that each
thread gets about the same number of pairs, but equal work is not equal time: on a shared
virtual machine one core can run the same code 1.2-1.8x slower than the other for seconds to
minutes at a time (measured on an AMD EPYC guest: two independent copies of the settled column,
one per thread, no data shared; BENCHMARKS.md, "Two threads on a shared host"), and the pairs of
one part of a column cost more than another's. The kernels count the cycles each thread spends
on its chunk (:mod:`.cycles`); after each call the :class:`ChunkBalancer` estimates each thread's
speed (its share of the pairs per cycle) and moves the shares part of the way towards the split
that would make the threads finish together.

Results do not depend on the split (every body sums the same terms in the same order for any
chunks, see :mod:`.step`), so balancing changes no number, only the time.
"""

from __future__ import annotations

import numpy as np

#: Calls of fewer steps are not used (the thread governor's short probes, cut-short chunks).
MIN_STEPS = 50
#: Fraction of the way from the current shares to the estimated balanced ones taken per call
#: (the estimate is noisy; half a step each time settles within a few calls without ringing).
GAIN = 0.5
#: Changes of every share smaller than this are not made (re-splitting costs a pass over the pairs).
MIN_CHANGE = 0.005
#: The split is left alone while the balanced split would save less than this fraction of the
#: slowest thread's time: near balance the measured difference is mostly noise (blocks of the
#: same work differ by 5-10 % here), and following it cost more than it gained.
MIN_SAVING = 0.03
#: No thread's share falls below this fraction of an even share (a thread that slow is better
#: replaced by one thread: the governor's job, see :mod:`.thread_governor`).
MIN_SHARE_OF_EVEN = 0.4


class ChunkBalancer:
    """The shares of the pairs given to each thread's chunk, updated from measured cycles.

    Parameters
    ----------
    nchunks : int
        Number of chunks (threads), at least 2.

    Use: split with ``shares``; after each call of the kernels, ``changed = b.record(cycles,
    steps)`` with the cycles each chunk's thread spent; split again when it returns True.
    """

    def __init__(self, nchunks: int) -> None:
        if nchunks < 2:
            raise ValueError(f"balancing needs at least two chunks, got {nchunks}")
        self.shares = np.full(nchunks, 1.0 / nchunks)
        self.rebalances = 0

    @property
    def nchunks(self) -> int:
        return int(self.shares.shape[0])

    def record(self, chunk_cycles: np.ndarray, steps: int) -> bool:
        """Take the cycles each chunk's thread spent over ``steps`` steps; True if the shares changed."""
        busy = np.asarray(chunk_cycles, dtype=float)
        if steps < MIN_STEPS or busy.shape != self.shares.shape or not np.all(busy > 0.0):
            return False  # too short to time, or no cycle counter on this processor
        speed = self.shares / busy
        if 1.0 - (1.0 / speed.sum()) / busy.max() < MIN_SAVING:
            return False  # (1 / sum of speeds: every thread's time on the balanced split)
        target = speed / speed.sum()
        new = self.shares + GAIN * (_floored(target, MIN_SHARE_OF_EVEN / self.nchunks) - self.shares)
        if np.max(np.abs(new - self.shares)) < MIN_CHANGE:
            return False
        self.shares = new / new.sum()
        self.rebalances += 1
        return True


def _floored(shares: np.ndarray, floor: float) -> np.ndarray:
    """``shares`` (summing to 1) with none below ``floor``, the others scaled down to pay for it."""
    out = shares.copy()
    low = np.zeros(out.shape, bool)
    for _ in range(out.shape[0]):
        low |= out < floor
        out[low] = floor
        free = 1.0 - floor * low.sum()
        out[~low] *= free / out[~low].sum()
        if not np.any(out[~low] < floor):
            break
    return out
