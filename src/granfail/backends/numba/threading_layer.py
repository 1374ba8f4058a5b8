"""Which of numba's threading layers the kernels run on: GNU OpenMP, asked for before it is chosen.

On this project's 2-core machines a 2-thread step of the 2,400-bead column took 116-163 us with
GNU OpenMP and 584-591 us (best block; 1.1-1.2 ms in the median) with TBB, whose every parallel
region costs more there (BENCHMARKS.md, "numba's threading layer, chosen too early"); one thread
ran alike on both.

numba picks its layer once per process, at the first parallel loop anything runs: asking for
OpenMP when this package is imported is enough unless a parallel numba function ran before. That
case is warned about when a simulator that would use several threads is made.
"""

from __future__ import annotations

import os
import warnings

import numba

PREFERRED = "omp"
#: Whether numba had chosen its layer before :func:`prefer_openmp` asked (set by it).
_asked_too_late = False


def user_chose_layer() -> bool:
    """Whether the process's environment names numba's threading layer (then it is left alone)."""
    return "NUMBA_THREADING_LAYER" in os.environ or "NUMBA_THREADING_LAYER_PRIORITY" in os.environ


def prefer_openmp() -> None:
    """Ask numba for GNU OpenMP first (then TBB, then its own workqueue), unless the user chose.

    GNU OpenMP is not fork-safe, so granfail's own process pools use the "forkserver" start method."""
    global _asked_too_late
    if not user_chose_layer():
        _asked_too_late = chosen_layer() is not None
        numba.config.THREADING_LAYER_PRIORITY = [PREFERRED, "tbb", "workqueue"]


def chosen_layer() -> str | None:
    """The layer numba already runs parallel loops on in this process, or None if none ran yet."""
    try:
        return numba.threading_layer()
    except ValueError:  # ("Threading layer is not initialized."): our preference will apply
        return None


def warn_if_not_preferred(threads: int) -> None:
    """Warn when a simulator with ``threads`` > 1 will run on a layer other than GNU OpenMP that was
    chosen before this package could ask for OpenMP (not when the user chose it, nor where numba
    fell back from OpenMP itself, on a machine without it). A user's choice of layer leaves
    ``_asked_too_late`` false (see :func:`prefer_openmp`)."""
    layer = chosen_layer()
    if threads < 2 or not _asked_too_late or layer in (None, PREFERRED):
        return
    warnings.warn(
        f"numba's threading layer in this process is {layer!r}: a parallel numba function ran before "
        f"granfail's numba backend was imported, so its request for GNU OpenMP ('omp') came too late. "
        f"Steps on {threads} threads ran 4-9x slower on {layer!r} than on 'omp' on a 2-core machine "
        f"(BENCHMARKS.md); results are the same. Import granfail.backends.numba before any parallel "
        f"numba code, or set NUMBA_THREADING_LAYER=omp (or =tbb to keep it and silence this).",
        RuntimeWarning, stacklevel=4)
