"""Which of numba's threading layers the kernels run on: GNU OpenMP, asked for before it is chosen.

numba picks its layer once per process, at the first parallel loop anything runs: asking for
OpenMP when this package is imported is enough unless a parallel numba function ran before.

It mattered while a step started two or three parallel regions: on this project's 2-core
machines a 2-thread step of the 2,400-bead column took 116-163 us with GNU OpenMP and 584-591 us
(best block) with TBB, whose every region cost more there, and a simulator warned when its
request came too late. Since a call of the step kernel starts one region (its phases meet at the
step's own barrier, :mod:`.atomics`), the layers run alike: in alternating processes, two threads
took 98-139 us per step on TBB against 98-150 us on OpenMP (best blocks; BENCHMARKS.md). The
request stays (OpenMP is what the engine is measured on); the warning is gone.
"""

from __future__ import annotations

import os

import numba

PREFERRED = "omp"


def user_chose_layer() -> bool:
    """Whether the process's environment names numba's threading layer (then it is left alone)."""
    return "NUMBA_THREADING_LAYER" in os.environ or "NUMBA_THREADING_LAYER_PRIORITY" in os.environ


def prefer_openmp() -> None:
    """Ask numba for GNU OpenMP first (then TBB, then its own workqueue), unless the user chose.

    GNU OpenMP is not fork-safe, so granfail's own process pools use the "forkserver" start method."""
    if not user_chose_layer():
        numba.config.THREADING_LAYER_PRIORITY = [PREFERRED, "tbb", "workqueue"]

