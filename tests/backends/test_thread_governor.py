"""The fallback from several threads to one on a busy machine (backends/numba/thread_governor)."""

from __future__ import annotations

import multiprocessing as mp
import os
import time

import numpy as np
import pytest

from granfail.backends.numba import simulator as numba_simulator
from granfail.backends.numba.thread_governor import (FIRST_PROBE_INTERVAL_S, MAX_PROBE_INTERVAL_S, PROBE_STEPS,
                                                     ThreadGovernor)
from tests.helpers import make, small_column, soft_dt


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _drive(g: ThreadGovernor, clock: FakeClock, per_step: dict[int, float], wall_s: float, chunk: int = 1000):
    """Run chunks for ``wall_s`` fake seconds; per-step costs by thread count. Returns the
    seconds spent at each count."""
    spent = {1: 0.0, g.asked: 0.0}
    end = clock.now + wall_s
    while clock.now < end:
        threads, steps = g.plan(chunk)
        cost = steps * per_step[threads]
        clock.now += cost
        spent[threads] += cost
        g.record(threads, steps, cost)
    return spent


def test_a_busy_machine_falls_back_to_one_thread_and_probing_costs_under_one_per_cent():
    clock = FakeClock()
    g = ThreadGovernor(2, clock=clock)
    busy = {1: 3e-4, 2: 3e-2}  # two spinning threads 100x slower than one (as measured)
    _drive(g, clock, busy, 2.0)
    assert g.current == 1 and g.switches == 1
    spent = _drive(g, clock, busy, 3600.0)
    assert g.current == 1
    # Each losing probe doubles the wait: a few steps at 3e-2 s every 5, 10, ..., 300 s.
    assert spent[2] / (spent[1] + spent[2]) < 0.01
    assert g._interval == MAX_PROBE_INTERVAL_S


def test_a_quiet_machine_keeps_the_threads_asked_for():
    clock = FakeClock()
    g = ThreadGovernor(2, clock=clock)
    quiet = {1: 3e-4, 2: 1.7e-4}
    spent = _drive(g, clock, quiet, 600.0)
    assert g.current == 2 and g.switches == 0 and g.probes >= 3
    assert spent[1] / (spent[1] + spent[2]) < 0.01


def test_a_machine_that_gets_busy_is_noticed_at_once_and_a_quiet_one_again_by_the_next_probe():
    clock = FakeClock()
    g = ThreadGovernor(2, clock=clock)
    _drive(g, clock, {1: 3e-4, 2: 1.7e-4}, 1000.0)
    assert g.current == 2
    # The machine gets busy: the first slow chunk triggers a probe at once (no 300 s wait).
    threads, steps = g.plan(1000)
    g.record(threads, steps, steps * 3e-2)
    clock.now += steps * 3e-2
    assert g.plan(1000) == (1, PROBE_STEPS)
    _drive(g, clock, {1: 3e-4, 2: 3e-2}, 5.0)
    assert g.current == 1
    # On one thread a slow chunk (the machine busier still) does not bring a probe forward.
    nxt = g._next_probe
    g.record(1, 1000, 1000 * 3e-3)  # ten times its best
    assert g.current == 1 and g._next_probe == nxt
    # Quiet again: the next probe of two threads wins (within the back-off interval).
    _drive(g, clock, {1: 3e-4, 2: 1.7e-4}, 2 * FIRST_PROBE_INTERVAL_S + 1.0)
    assert g.current == 2 and g.switches == 2


def test_a_lucky_probe_of_two_threads_on_a_busy_machine_costs_a_few_steps_not_a_chunk():
    clock = FakeClock()
    g = ThreadGovernor(2, clock=clock)
    g.record(*g.plan(1000), 1.0)  # the untimed warm-up chunk
    threads, steps = g.plan(1000)
    assert (threads, steps) == (2, PROBE_STEPS)
    g.record(2, steps, steps * 1.7e-4)  # lucky: both threads ran inside one time slice
    threads, steps = g.plan(1000)
    assert (threads, steps) == (1, PROBE_STEPS)
    g.record(1, steps, steps * 3e-3)  # unlucky: one thread preempted for a while
    assert g.current == 2
    # Busy in truth: chunks of two threads grow from a few steps, so the first slow one is short
    # and its alarm brings the probe of one thread that wins (a whole chunk would cost 30 s).
    spent = _drive(g, clock, {1: 3e-4, 2: 3e-2}, 1.0)
    assert g.current == 1 and g.switches == 1
    assert 0.0 < spent[2] <= 2 * PROBE_STEPS * 3e-2 + 1e-12
    # On a quiet machine the chunks reach the caller's length after a few doublings.
    q = ThreadGovernor(2, clock=FakeClock())
    q.record(*q.plan(1000), 1.0)
    lengths = []
    for _ in range(12):
        threads, steps = q.plan(1000)
        if threads == 2:
            lengths.append(steps)
        q.record(threads, steps, steps * (1.7e-4 if threads == 2 else 3e-4))
    assert lengths[:3] == [PROBE_STEPS, 2 * PROBE_STEPS, 4 * PROBE_STEPS] and lengths[-1] == 1000


def test_chunks_cut_short_by_a_rebuild_are_not_timed():
    clock = FakeClock()
    g = ThreadGovernor(2, clock=clock)
    g.record(*g.plan(1000), 1.0)  # the untimed warm-up chunk
    threads, steps = g.plan(1000)
    g.record(threads, 1, 100.0)  # 1 step in 100 s: would read as a catastrophe
    assert g.plan(1000) == (2, PROBE_STEPS)  # still measuring the asked count
    with pytest.raises(ValueError, match="more than one thread"):
        ThreadGovernor(1)


class _Alternating:
    """Stands in for the governor: every chunk on the other thread count."""

    def __init__(self, threads: int) -> None:
        self.asked, self.current, self.chunks = threads, threads, 0

    def plan(self, steps: int) -> tuple[int, int]:
        self.current = 1 if self.current == self.asked else self.asked
        self.chunks += 1
        return self.current, min(steps, 37)

    def record(self, threads: int, steps: int, wall_s: float) -> None:
        pass


def test_switching_thread_count_between_chunks_leaves_the_trajectory_bit_identical(monkeypatch):
    one = make("numba", small_column(n_side=4, layers=3, seed=7), dt=soft_dt(), threads=1)
    one.step(1500)
    monkeypatch.setattr(numba_simulator, "ThreadGovernor", _Alternating)
    two = make("numba", small_column(n_side=4, layers=3, seed=7), dt=soft_dt(), threads=2)
    two.step(1500)
    assert two._thread_governor.chunks > 30
    a, b = one.snapshot(), two.snapshot()
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    np.testing.assert_array_equal(a.contacts.tangential_force, b.contacts.tangential_force)


def test_thread_fallback_off_keeps_the_asked_count():
    sim = make("numba", small_column(n_side=4, layers=3), dt=soft_dt(), threads=2, thread_fallback=False)
    sim.step(200)
    assert sim._governor() is None and sim.threads_in_use == 2


def _hog(stop) -> None:
    while not stop.is_set():
        pass


def _timed(sim, steps: int) -> float:
    t0 = time.perf_counter()
    sim.step(steps)
    return time.perf_counter() - t0


def test_two_threads_on_a_machine_kept_busy_cost_about_what_one_thread_costs():
    # Every core kept busy by a spinning process: two spinning OpenMP threads then wait for each
    # other's time slices (100x slower than one thread on the 2,400-bead column, measured); with
    # the fallback the run must cost about what one thread costs under the same load (plus its
    # first probe of two threads: a few steps, each of whose parallel regions may wait a time
    # slice).
    if numba_simulator.numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one core")
    scene = small_column(n_side=6, layers=4, seed=2)
    one = make("numba", scene, dt=soft_dt(), threads=1)
    two = make("numba", scene, dt=soft_dt(), threads=2)
    one.step(50)
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    hogs = [ctx.Process(target=_hog, args=(stop,), daemon=True) for _ in range(os.cpu_count() or 2)]
    for h in hogs:
        h.start()
    try:
        time.sleep(0.5)
        t_two = _timed(two, 12000)
        t_one = _timed(one, 12000)
    finally:
        stop.set()
        for h in hogs:
            h.join(5)
    assert two.threads_in_use == 1
    assert t_two < 3.0 * t_one + 1.0, (t_two, t_one)
