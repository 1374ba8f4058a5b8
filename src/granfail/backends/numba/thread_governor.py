"""Fall back from several threads to one when the machine is busy, and come back when it is not.

Threads that wait for each other spin. When other processes keep the cores busy, a thread of
ours that waits loses its time slice to a spinning partner: with GNU OpenMP's waits, a step of
the 2,400-bead column with two threads ran 100 times slower than with one (BENCHMARKS.md,
"threads on a busy machine"); with the step's own barrier (:mod:`.atomics`: it spins, then
yields its time slice) still 2.4-2.8 times slower. Asking OpenMP not to spin
(``OMP_WAIT_POLICY=PASSIVE``) removed the cliff but took most of the gain of the second thread
on a quiet machine, since every parallel region then waited for a sleeping thread to wake.

So the engine keeps spinning threads and measures instead: the :class:`ThreadGovernor` times
every chunk of steps, and now and then runs a short chunk with the other thread count. The
results do not depend on the thread count (the engine sums every force in the same order for any
thread count), so switching costs nothing but the probe. A probe that loses doubles the wait
before the next one, so a long run on a busy machine spends well under one per cent of its time
probing; a chunk with several threads that suddenly runs much slower than before asks for a
probe of one thread at once.
"""

from __future__ import annotations

import time
from typing import Callable

#: Steps of a probe chunk: long enough to time (a step of the 2,500-bead column takes 0.1-0.7 ms), short
#: enough that a probe with spinning threads on a busy machine costs well under a second (each
#: of a step's barriers can wait a scheduler time slice there, milliseconds).
PROBE_STEPS = 4
#: The first chunk (untimed: first touches of the engine's scratch memory).
WARMUP_STEPS = 1
#: A chunk cut shorter than this (by a neighbour-list rebuild) is not timed.
MIN_TIMED_STEPS = 2
#: Wait (wall seconds) before the first probe of the other count after a switch or a won probe;
#: it doubles each time a probe loses, up to ``MAX_PROBE_INTERVAL_S``.
FIRST_PROBE_INTERVAL_S = 5.0
MAX_PROBE_INTERVAL_S = 300.0
#: The other count must be this much faster per step to be taken (noise between chunks).
SWITCH_MARGIN = 0.9
#: A chunk this many times slower per step than the best chunk seen at the same count means the
#: machine changed: probe the other count at once.
SLOWDOWN_ALARM = 3.0
#: Once the asked count is taken (at the start, or when a probe of it wins), its chunks grow from
#: ``PROBE_STEPS`` steps by this factor per timed chunk up to the caller's chunk: a probe of a
#: few steps can win by luck on a busy machine (both threads inside one time slice), and a whole
#: chunk on spinning threads there would cost 100x its time before the alarm could act (seen
#: once: 1,000 steps of a small column in 2.5 s instead of 0.03 s).
RAMP_FACTOR = 2


class ThreadGovernor:
    """Chooses, chunk by chunk, between ``threads`` and one thread, from measured time per step.

    Parameters
    ----------
    threads : int
        The thread count asked for (more than one).
    clock : callable, optional
        Wall clock in seconds (tests pass a fake one).

    Use: ``threads, steps = g.plan(steps)`` before a chunk, ``g.record(threads, steps, wall)``
    after it.
    """

    def __init__(self, threads: int, clock: Callable[[], float] = time.perf_counter) -> None:
        if threads < 2:
            raise ValueError(f"a governor needs more than one thread to choose from, got {threads}")
        self.asked = threads
        self.current = threads
        self._clock = clock
        self._per_step: dict[int, float] = {}   # last measured wall seconds per step, by count
        self._best: dict[int, float] = {}
        self._interval = FIRST_PROBE_INTERVAL_S
        self._next_probe = -float("inf")         # measure both counts first, with short chunks
        self._probing: int | None = None
        self._warm = False
        self._ramp = PROBE_STEPS                 # the most steps of the next chunk at the asked count
        self.switches = 0
        self.probes = 0

    @property
    def other(self) -> int:
        return 1 if self.current == self.asked else self.asked

    def plan(self, steps: int) -> tuple[int, int]:
        """The thread count and the number of steps (at most ``steps``) of the next chunk."""
        if not self._warm:
            return self.current, min(steps, WARMUP_STEPS)
        if self.current not in self._per_step:
            # a short timed chunk first: on a busy machine a full chunk with spinning threads
            # could take a minute
            return self.current, min(steps, PROBE_STEPS)
        if self._clock() >= self._next_probe:
            self._probing = self.other
            self.probes += 1
            return self._probing, min(steps, PROBE_STEPS)
        if self.current == self.asked:
            return self.current, min(steps, self._ramp)
        return self.current, steps

    def record(self, threads: int, steps: int, wall_s: float) -> None:
        """Take the timing of a chunk just run; decide whether to switch."""
        if not self._warm:
            self._warm = True
            return
        if steps < MIN_TIMED_STEPS or wall_s <= 0.0:
            return  # cut short by a neighbour-list rebuild: too short to time; a probe is retried
        per_step = wall_s / steps
        self._per_step[threads] = per_step
        best = self._best.get(threads)
        self._best[threads] = per_step if best is None else min(best, per_step)
        now = self._clock()
        if self._probing is not None:
            self._probing = None
            if per_step < SWITCH_MARGIN * self._per_step[self.current]:
                self.current = threads
                self.switches += 1
                self._ramp = RAMP_FACTOR * PROBE_STEPS
                self._interval = FIRST_PROBE_INTERVAL_S
            else:
                self._interval = min(2.0 * self._interval, MAX_PROBE_INTERVAL_S)
            self._next_probe = now + self._interval
        elif threads == self.current == self.asked:
            if best is not None and per_step > SLOWDOWN_ALARM * best:
                # The machine got busier: try one thread now. Not the other way round: a probe of
                # several threads is what costs on a busy machine, so it waits for its schedule.
                self._next_probe = now
                self._ramp = PROBE_STEPS
            else:
                self._ramp = RAMP_FACTOR * max(self._ramp, steps)
