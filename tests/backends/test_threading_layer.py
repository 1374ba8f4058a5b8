"""numba's threading layer: GNU OpenMP asked for in time, and another layer chosen before that
runs the step as well (backends/numba/threading_layer.py). Each case runs in a fresh process:
numba picks its layer once per process, and this one has picked it already."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

_SCENE = """
import json, os, warnings
import numpy as np
from numba import njit, prange

@njit(parallel=True)
def users_own_parallel_code(a):
    for i in prange(a.shape[0]):
        a[i] += 1.0

def made(threads):
    from granfail import Simulator, scenes
    s, g = scenes.pullout_column(youngs_scale=1e-3)
    scene = s.with_bodies(scenes.lattice_beads(s, g, 0.04))
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        sim = Simulator.create("numba", scene, dt=1.5e-5, threads=threads, thread_fallback=False)
    return sim, [str(w.message) for w in seen if issubclass(w.category, RuntimeWarning)]
"""


def _run(body: str, **extra_env: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")} | extra_env
    res = subprocess.run([sys.executable, "-c", _SCENE + textwrap.dedent(body)], capture_output=True, text=True,
                         env=env, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_a_layer_chosen_before_the_backend_was_imported_runs_two_threads_to_the_same_bits():
    """The step's one parallel region runs on any layer (its barrier is its own): no warning,
    two threads in use, and the state of one thread."""
    out = _run("""
        import numba
        numba.config.THREADING_LAYER = "workqueue"   # what the user's code ran on first
        users_own_parallel_code(np.zeros(4))
        (two, warned), (one, _) = made(2), made(1)
        for sim in (two, one):
            sim.step(600)
        print(json.dumps({"layer": numba.threading_layer(), "warned": warned, "threads": two.threads_in_use,
                          "same": bool(np.array_equal(two.x, one.x) and np.array_equal(two.w, one.w))}))
    """)
    assert out == {"layer": "workqueue", "warned": [], "threads": 2, "same": True}


def test_the_backend_imported_first_gets_openmp_and_no_warning_even_after_other_parallel_code():
    out = _run("""
        import numba
        import granfail.backends.numba  # noqa: F401
        users_own_parallel_code(np.zeros(4))
        _, two = made(2)
        try:
            from numba.np.ufunc import omppool  # noqa: F401
            has_omp = True
        except ImportError:
            has_omp = False
        print(json.dumps({"layer": numba.threading_layer(), "two": two, "has_omp": has_omp}))
    """)
    if not out["has_omp"]:
        pytest.skip("numba has no GNU OpenMP layer on this machine")
    assert out == {"layer": "omp", "two": [], "has_omp": True}


def test_a_region_given_fewer_threads_than_asked_is_run_by_one_worker_to_the_same_state():
    """OpenMP may give a parallel region fewer threads than asked (here OMP_THREAD_LIMIT=1) and run
    its iterations one after the other: the worker left waiting at the region's gate does all the
    chunks (backends/numba/atomics.py, region_gate) instead of waiting forever at a barrier."""
    out = _run("""
        import numba
        import granfail.backends.numba  # noqa: F401
        (two, _), (one, _) = made(2), made(1)
        for sim in (two, one):
            sim.step(300)
        print(json.dumps({"layer": numba.threading_layer(), "chunks": int(two._chunks[0].shape[0] - 1),
                          "same": bool(np.array_equal(two.x, one.x) and np.array_equal(two.w, one.w))}))
    """, OMP_THREAD_LIMIT="1")
    if out["layer"] != "omp":
        pytest.skip("numba has no GNU OpenMP layer on this machine")
    assert out == {"layer": "omp", "chunks": 2, "same": True}
