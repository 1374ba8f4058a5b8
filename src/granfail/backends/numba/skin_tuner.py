"""Choose the neighbour skin at run time from what rebuilds and listed pairs cost.

The skin trades two costs. Every listed pair is gathered and computed each step, touching or not
(the lanes of :mod:`.pair_lanes`), so a wider skin lists more pairs that do nothing; a narrower
skin lets the bodies reach it sooner, and each rebuild of the list costs a dozen steps or
more. On the settled 2,400-bead column a skin of 0.2 x the bead radius lists 8,149 pairs for
4,553 contacts, 0.04 x the radius 6,304, 0.02 x the radius 5,901. What is best depends on how fast the bodies move:
pouring a column wants the wide skin, the slow pull that follows rebuilds once in thousands of
steps and wants the narrow one. Results do not depend on the skin or on when the list is rebuilt
(pairs apart add nothing, and the history moves with its pair), so the tuner changes no number,
only the time.

Model: per step, the skin shell's pairs cost ``A s`` and rebuilds ``B / s`` (the interval
between rebuilds grows in proportion to the skin), so the cost is least where the two are equal,
at ``s* = s sqrt(rebuild share / shell share)`` from the shares measured at skin ``s``
(between :data:`MIN_SKIN` and :data:`MAX_SKIN`):

- rebuild share: the wall time of a rebuild over the wall time of the steps since the last one
  (at the rate of the fastest chunk among them, see :meth:`SkinTuner.record_steps`);
- shell share: the part of a step's time that the last bit of skin costs, ``d(cost)/ds x s``:
  :data:`PAIR_WORK_SHARE` x the local slope of the listed pairs against the skin, times ``s``,
  over the listed pairs; the slope is measured at each rebuild from the listed pairs whose gap
  is below half the skin, ``2 (listed - within half) / listed``. (The touching pairs are no
  measure of it: a packing has many near-contacts, and a flowing bed few contacts and many
  pairs in the shell; counting the shell as ``listed - touching`` put the skin 1.3x too narrow
  at rest and 3x too narrow for an intruder on its way out, measured on a real run.)
"""

from __future__ import annotations

import math

#: Fraction of a step's time that grows with the number of listed pairs: their gather and the
#: lane arithmetic (18 % + 35 % of the step in a sampling profile of the settled column, AMD EPYC
#: Zen 3, ``benchmarks/profile_step.py``; adding the results scales with the contacts instead).
PAIR_WORK_SHARE = 0.55
#: Skin range, in units of the smallest (non-large) body radius. The widest is the fixed default
#: of before, 0.2: the list is rebuilt when a body would move half the skin, and a body that
#: would move that far in one step right after a rebuild stops the run as a blow-up
#: ("displacement per step"), so a wider skin would loosen that guard; pouring a column, the
#: fastest phase of a run, has its optimum near 0.2 anyway (measured rebuild cost and speeds).
#: The narrowest, 0.02, is where a packing at rest goes: 0.05 of before listed 9-10 % more pairs
#: and was 2-4 % slower per step than 0.02 on the settled column and on the pull start of two
#: full-fidelity reference packings, rebuilds included (0.01: no faster than 0.02).
MIN_SKIN = 0.02
MAX_SKIN = 0.2
START_SKIN = 0.2
#: A skin changes at most by this factor per rebuild (the measured shares are noisy).
MAX_FACTOR = 2.0
#: Rebuild before the list runs out when the skin is this many times too wide: the shell then
#: costs more per step than rebuilds did, and a settled packing might not rebuild for millions
#: of steps.
SHRINK_AT = 2.0
#: Intervals shorter than this (steps) say too little about the bodies' speed to shrink on.
MIN_STEPS = 200
#: Until a rebuild has been timed, one is taken to cost this many steps (measured: 12-20 on the
#: settled column; the first rebuild of a simulator may include compiling and is not timed).
GUESS_REBUILD_STEPS = 50


class SkinTuner:
    """The skin of the next neighbour list, from the cost of the last interval.

    Parameters
    ----------
    radius : float
        The smallest radius of the bodies in the cell grid (m); the skin range is relative to it.
    """

    def __init__(self, radius: float) -> None:
        self.radius = float(radius)
        self.min_skin = MIN_SKIN * self.radius
        self.max_skin = MAX_SKIN * self.radius
        self.start_skin = START_SKIN * self.radius
        self.rebuild_s: float | None = None  # running mean wall time of one rebuild
        self.steps = 0  # since the last rebuild
        self.fastest_step_s = math.inf  # the least wall time per step of a chunk since then
        self.listed = 0
        self.within_half = 0

    def record_rebuild(self, wall_s: float, listed: int, within_half: int, timed: bool = True) -> None:
        """A rebuild took ``wall_s`` s and listed ``listed`` pairs, ``within_half`` of them with a
        gap below half the skin. ``timed=False`` for one whose time says nothing (the first of a
        simulator: it may include compiling)."""
        if timed:
            self.rebuild_s = wall_s if self.rebuild_s is None else 0.5 * (self.rebuild_s + wall_s)
        self.steps = 0
        self.fastest_step_s = math.inf
        self.listed = int(listed)
        self.within_half = int(within_half)

    def record_steps(self, steps: int, wall_s: float) -> None:
        """A chunk of ``steps`` steps took ``wall_s`` s of wall time.

        The interval's steps are costed at the fastest chunk's rate, not the mean: on a busy
        machine a chunk on spinning threads can take 100 times its time (until the thread
        governor falls back to one thread), and a mean that counted it would make rebuilds look
        cheap and narrow the skin for nothing (chunks of fewer than 2 steps are not timed)."""
        self.steps += int(steps)
        if steps >= 2 and wall_s > 0.0:
            self.fastest_step_s = min(self.fastest_step_s, float(wall_s) / steps)

    @property
    def step_s(self) -> float:
        """The wall time of the interval's steps, at the fastest chunk's rate (inf if none was timed)."""
        return self.steps * self.fastest_step_s if self.steps else 0.0

    def _factor(self) -> float | None:
        """``sqrt(rebuild share / shell share)`` of the interval so far: the optimum skin over the
        current one (``None`` until the interval has a timed chunk and a rebuild has listed pairs)."""
        step_s = self.step_s
        if not 0.0 < step_s < math.inf or self.listed == 0:
            return None
        rebuild_s = self.rebuild_s
        if rebuild_s is None:
            rebuild_s = GUESS_REBUILD_STEPS * self.fastest_step_s
        shell = PAIR_WORK_SHARE * 2.0 * max(self.listed - self.within_half, 1) / self.listed
        return math.sqrt(rebuild_s / step_s / shell)

    def optimum(self, skin: float) -> float:
        """The skin for the next list (a rebuild is due now), from the interval that ends."""
        factor = self._factor()
        if factor is None:
            return skin
        best = skin * min(max(factor, 1.0 / MAX_FACTOR), MAX_FACTOR)
        return min(max(best, self.min_skin), self.max_skin)

    def shrink_now(self, skin: float) -> float | None:
        """A narrower skin worth an early rebuild now, or ``None``: the interval has run long
        enough that the skin is :data:`SHRINK_AT` times wider than the optimum."""
        if skin <= self.min_skin or self.steps < MIN_STEPS:
            return None
        factor = self._factor()
        if factor is None or factor * SHRINK_AT > 1.0:
            return None
        return max(skin / MAX_FACTOR, self.min_skin)

    def widen(self, skin: float) -> float | None:
        """A wider skin after a body outran the list in one step, or ``None`` at the widest (a
        blow-up, as at a fixed skin of that width)."""
        if skin >= self.max_skin:
            return None
        return min(skin * MAX_FACTOR, self.max_skin)
