"""The balance of the chunks of bodies between threads (backends/numba/thread_balance.py)."""

from __future__ import annotations

import numpy as np
import pytest

from granfail.backends.numba import neighbours
from granfail.backends.numba import simulator as numba_simulator
from granfail.backends.numba.cycles import HAS_CYCLE_COUNTER
from granfail.backends.numba.thread_balance import MIN_SAVING, MIN_SHARE_OF_EVEN, MIN_STEPS, ChunkBalancer
from granfail.errors import ConfigError
from tests.helpers import make, small_column, soft_dt


def _feed(b: ChunkBalancer, cycles_per_share: np.ndarray, calls: int, steps: int = 1000) -> int:
    """Feed ``calls`` calls in which chunk t costs ``cycles_per_share[t]`` cycles per unit share."""
    changes = 0
    for _ in range(calls):
        changes += b.record(b.shares * cycles_per_share * steps, steps)
    return changes


def test_a_thread_twice_as_slow_gets_a_third_of_the_pairs_within_a_few_calls():
    b = ChunkBalancer(2)
    _feed(b, np.array([1.0, 2.0]), calls=8)
    # balanced to within the dead band: the slower thread's time at most MIN_SAVING above balance
    slowest = max(b.shares[0] * 1.0, b.shares[1] * 2.0)
    assert slowest <= (2 / 3) / (1.0 - MIN_SAVING)
    np.testing.assert_allclose(b.shares, [2 / 3, 1 / 3], atol=0.02)
    # then it stays put: balanced threads ask for no further split
    assert _feed(b, np.array([1.0, 2.0]), calls=5) == 0


def test_equal_threads_keep_the_even_split_and_a_change_of_speed_is_followed():
    b = ChunkBalancer(3)
    assert _feed(b, np.ones(3), calls=5) == 0
    np.testing.assert_allclose(b.shares, 1 / 3)
    assert _feed(b, np.array([1.0, 1.0, 1.02]), calls=5) == 0  # within the dead band: noise
    _feed(b, np.array([1.0, 1.0, 1.5]), calls=10)
    np.testing.assert_allclose(b.shares, np.array([1.5, 1.5, 1.0]) / 4.0, atol=0.02)
    _feed(b, np.ones(3), calls=10)  # the slow core is fast again
    np.testing.assert_allclose(b.shares, 1 / 3, atol=0.02)


def test_short_calls_calls_without_a_cycle_counter_and_a_hopeless_thread_are_handled():
    b = ChunkBalancer(2)
    assert not b.record(np.array([1e6, 3e6]), MIN_STEPS - 1)   # a probe or a chunk cut short
    assert not b.record(np.array([0, 0], np.uint64), 1000)      # no cycle counter (reads 0)
    np.testing.assert_allclose(b.shares, 0.5)
    _feed(b, np.array([1.0, 100.0]), calls=20)                  # one thread nearly stopped
    assert b.shares[1] == pytest.approx(MIN_SHARE_OF_EVEN / 2, rel=0.05)
    with pytest.raises(ValueError, match="two chunks"):
        ChunkBalancer(1)


def test_partition_by_shares_gives_each_chunk_its_fraction_of_the_pairs():
    rng = np.random.default_rng(3)
    n = 400
    pi = np.sort(rng.integers(0, n - 1, 5000))
    pj = pi + 1 + rng.integers(0, 5, pi.shape[0]) % (n - 1 - pi)
    chunk_body, chunk_pair, cross, *_ = neighbours.partition(pi, pj, n, 3, np.array([0.5, 0.3, 0.2]))
    counts = np.diff(chunk_pair) / pi.shape[0]
    np.testing.assert_allclose(counts, [0.5, 0.3, 0.2], atol=0.01)
    assert chunk_body[0] == 0 and chunk_body[-1] == n and np.all(np.diff(chunk_body) > 0)
    owner = np.searchsorted(chunk_body, np.arange(n), side="right") - 1
    np.testing.assert_array_equal(cross, np.flatnonzero(owner[pi] != owner[pj]))


class _Recording(ChunkBalancer):
    """Keeps what the simulator feeds it."""

    def __init__(self, nchunks: int) -> None:
        super().__init__(nchunks)
        self.calls: list[tuple[np.ndarray, int]] = []

    def record(self, chunk_cycles, steps) -> bool:
        self.calls.append((np.array(chunk_cycles), steps))
        return super().record(chunk_cycles, steps)


@pytest.mark.skipif(not HAS_CYCLE_COUNTER, reason="no cycle counter on this processor")
def test_the_kernels_count_each_threads_cycles_for_every_call(monkeypatch):
    monkeypatch.setattr(numba_simulator, "ChunkBalancer", _Recording)
    sim = make("numba", small_column(n_side=4, layers=3), dt=soft_dt(), threads=2, thread_fallback=False,
               chunk_steps=100, thread_balance=True)
    sim.step(300)
    calls = sim._chunk_balancer.calls
    assert sum(steps for _, steps in calls) == 300
    assert all(c.shape == (2,) and np.all(c > 0) for c, steps in calls if steps > 0)
    assert np.all(sim._chunk_cycles == 0)  # reset after each call


class _Jumpy(ChunkBalancer):
    """Moves the split to random shares after every call (a stress test of re-splitting)."""

    def __init__(self, nchunks: int) -> None:
        super().__init__(nchunks)
        self._rng = np.random.default_rng(11)

    def record(self, chunk_cycles, steps) -> bool:
        self.shares = self._rng.dirichlet(np.full(self.nchunks, 2.0))
        self.rebalances += 1
        return True


def test_moving_the_split_every_call_leaves_the_trajectory_bit_identical(monkeypatch):
    one = make("numba", small_column(n_side=4, layers=3, seed=7), dt=soft_dt(), threads=1)
    one.step(1500)
    monkeypatch.setattr(numba_simulator, "ChunkBalancer", _Jumpy)
    two = make("numba", small_column(n_side=4, layers=3, seed=7), dt=soft_dt(), threads=2,
               thread_fallback=False, chunk_steps=37, thread_balance=True)
    seen = set()
    for _ in range(30):
        two.step(50)
        seen.add(int(two._chunks[0][1]))
    assert two._chunk_balancer.rebalances > 30 and len(seen) > 10  # the boundary really moved
    a, b = one.snapshot(), two.snapshot()
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    np.testing.assert_array_equal(a.contacts.normal_force, b.contacts.normal_force)
    np.testing.assert_array_equal(a.contacts.tangential_force, b.contacts.tangential_force)


@pytest.mark.parametrize("asked", [{}, {"thread_balance": False}], ids=["default", "off"])
def test_thread_balance_off_keeps_the_even_split_and_the_option_is_checked(monkeypatch, asked):
    # off by default (BENCHMARKS.md, "The balance over 25 minutes"): no balancer is made, even one
    # that would move the split at every call
    monkeypatch.setattr(numba_simulator, "ChunkBalancer", _Jumpy)
    sim = make("numba", small_column(n_side=4, layers=3), dt=soft_dt(), threads=2, thread_fallback=False,
               chunk_steps=50, **asked)
    sim.step(300)
    assert sim._balancer(2) is None and getattr(sim, "_chunk_balancer", None) is None
    expected = neighbours.partition(sim.pi, sim.pj, sim.n_bodies, 2)[0]
    np.testing.assert_array_equal(sim._chunks[0], expected)
    with pytest.raises(ConfigError, match="thread_balance = 'yes'"):
        make("numba", small_column(n_side=4, layers=3), dt=soft_dt(), thread_balance="yes")
