"""Process pools that are safe next to Numba's OpenMP threading layer."""

from __future__ import annotations

import multiprocessing
from multiprocessing.context import BaseContext


def process_context() -> BaseContext:
    """The start method for granfail's worker processes: "forkserver" where available, else "spawn".

    A plain fork of a process whose Numba kernels already ran under GNU OpenMP can hang the child
    (GNU OpenMP is not fork-safe), and the fork server is started before any kernel runs.
    """
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
