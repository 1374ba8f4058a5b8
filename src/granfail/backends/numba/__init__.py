"""Native DEM backend compiled with Numba (registered as ``"numba"``)."""

import os

import numba

# OpenMP first: on this project's 2-core machines a 2-thread step of the 2,400-bead column took
# 163 us with GNU OpenMP and 623 us with TBB (1 thread: 272 us; BENCHMARKS.md). GNU OpenMP is not
# fork-safe, so granfail's own process pools use the "forkserver" start method. A user's
# NUMBA_THREADING_LAYER or NUMBA_THREADING_LAYER_PRIORITY still wins.
if "NUMBA_THREADING_LAYER" not in os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

from pathlib import Path  # noqa: E402

from ._cache_guard import clear_stale_cache  # noqa: E402

clear_stale_cache(Path(__file__).resolve().parent)  # before any kernel module is imported

from .simulator import NumbaSimulator  # noqa: E402

__all__ = ["NumbaSimulator"]
