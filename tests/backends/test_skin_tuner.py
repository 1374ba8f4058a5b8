"""The neighbour skin chosen at run time (backends/numba/skin_tuner.py): the cost model's
decisions, and that a tuned run is the same run as one at a fixed skin."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from granfail import NumericalBlowUpError
from granfail.backends.numba import skin_tuner
from granfail.backends.numba.skin_tuner import SkinTuner
from tests.helpers import R, make, small_column, soft_dt, two_spheres


def _tuner(rebuild_s=0.005, listed=8000, within_half=6000):
    t = SkinTuner(R)
    t.record_rebuild(rebuild_s, listed, within_half)  # shell share: PAIR_WORK_SHARE x 0.5
    return t


def test_frequent_rebuilds_widen_the_skin_and_rare_ones_narrow_it():
    shell = skin_tuner.PAIR_WORK_SHARE * 0.5
    skin = 0.1 * R
    # rebuild share equal to the shell share: the skin is at its optimum
    t = _tuner()
    t.record_steps(100, 0.005 / shell)
    assert t.optimum(skin) == pytest.approx(skin)
    # a rebuild every 10 steps of 250 us: rebuilds cost 2 steps in each 10, the skin doubles (capped)
    t = _tuner()
    t.record_steps(10, 10 * 250e-6)
    assert t.optimum(skin) == pytest.approx(2 * skin)
    # 4x the rebuild share: 2x the skin; a quarter: half of it
    for factor, expect in ((4.0, 2.0), (0.25, 0.5), (1.5, math.sqrt(1.5))):
        t = _tuner()
        t.record_steps(100, 0.005 / (factor * shell))
        assert t.optimum(skin) == pytest.approx(expect * skin)


def test_a_chunk_slowed_by_a_busy_machine_does_not_make_rebuilds_look_cheap():
    # 10 steps on spinning threads of a busy machine took 100x their time, then the governor fell
    # back to one thread: the interval is costed at the fast chunks' rate
    t = _tuner()
    t.record_steps(1000, 0.25)
    slow = _tuner()
    slow.record_steps(10, 10 * 250e-6 * 100)
    slow.record_steps(990, 990 * 250e-6)
    assert slow.step_s == pytest.approx(t.step_s)
    assert slow.optimum(0.1 * R) == pytest.approx(t.optimum(0.1 * R))
    cut = _tuner()
    cut.record_steps(1, 1.0)  # a chunk cut short by a rebuild: not timed
    assert cut.optimum(0.1 * R) == 0.1 * R and cut.shrink_now(0.1 * R) is None


def test_the_skin_stays_in_its_range():
    t = _tuner()
    t.record_steps(1, 1e-6)  # rebuilds far dearer than steps
    assert t.optimum(t.max_skin) == pytest.approx(t.max_skin)
    assert t.max_skin == pytest.approx(0.2 * R)  # never wider than the fixed default of before
    t = _tuner()
    t.record_steps(10 ** 7, 2500.0)
    assert t.optimum(t.min_skin) == pytest.approx(t.min_skin)
    assert t.optimum(1.5 * t.min_skin) == pytest.approx(t.min_skin)
    assert t.widen(t.max_skin) is None
    assert t.widen(0.05 * R) == pytest.approx(0.1 * R)
    assert t.widen(0.15 * R) == pytest.approx(0.2 * R)


def test_a_long_interval_asks_for_an_early_rebuild_at_a_narrower_skin():
    skin = 0.2 * R
    t = _tuner()
    t.record_steps(skin_tuner.MIN_STEPS - 1, 1.0)  # long in time, but too few steps to judge
    assert t.shrink_now(skin) is None
    t = _tuner()
    shell = skin_tuner.PAIR_WORK_SHARE * 0.5
    # rebuild share just above a quarter of the shell share: not yet
    t.record_steps(1000, 0.005 / (0.26 * shell))
    assert t.shrink_now(skin) is None
    t.record_steps(1000, 0.005 / (0.26 * shell))  # twice as long: now
    assert t.shrink_now(skin) == pytest.approx(0.5 * skin)
    assert t.shrink_now(t.min_skin) is None
    # before any rebuild was timed, one is taken to cost GUESS_REBUILD_STEPS steps
    t = SkinTuner(R)
    t.record_rebuild(100.0, 8000, 6000, timed=False)  # (a first rebuild that compiled)
    t.record_steps(int(4.1 * skin_tuner.GUESS_REBUILD_STEPS / shell), 1.0)
    assert t.shrink_now(skin) == pytest.approx(0.5 * skin)


def _settled(**kw):
    return make("numba", small_column(), dt=soft_dt(), **kw)


def test_a_tuned_skin_narrows_at_rest_and_changes_no_number():
    """A packing coming to rest: the tuned skin ends narrower than where it started, with early
    rebuilds to get there, and the trajectory is the one at a fixed skin, to the bit."""
    fixed = _settled(skin=0.2 * R)
    tuned = _settled()
    assert tuned._skin_tuner is not None and fixed._skin_tuner is None
    start = tuned._skin
    for _ in range(15):
        fixed.step(2000)
        tuned.step(2000)
    # (measured: 0.2 R -> 0.05-0.07 R after 20,000-30,000 steps of this 126-bead bed settling)
    assert tuned._skin < 0.6 * start
    assert len(tuned.pi) < len(fixed.pi)
    a, b = fixed.snapshot(), tuned.snapshot()
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    np.testing.assert_array_equal(a.contacts.normal_force, b.contacts.normal_force)
    np.testing.assert_array_equal(a.wall_forces, b.wall_forces)


def _fast_pair(**kw):
    """Two beads closing at 30 m/s with dt 1e-5: each moves 0.15 mm a step, more than half a
    0.05 R skin and less than half the 0.2 R one; 1 cm apart."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (dt far above the stable limit, on purpose)
        return make("numba", two_spheres(15.0, 0.5, gap=0.01), dt=1e-5, stability="warn", **kw)


def test_a_body_outrunning_a_narrowed_list_widens_it_back():
    with pytest.raises(NumericalBlowUpError, match="half the neighbour skin"):
        _fast_pair(skin=0.05 * R).step(3)
    sim = _fast_pair()
    sim._skin = sim._skin_tuner.min_skin  # as the tuner leaves a packing at rest
    sim._rebuild()
    sim.step(3)
    # doubled from the floor until half of it holds a step's 0.15 mm: 0.02 -> 0.04 -> 0.08 -> 0.16 R
    assert sim._skin == pytest.approx(8 * sim._skin_tuner.min_skin) and sim.step_count == 3
    assert 0.5 * sim._skin > 0.15e-3 > 0.25 * sim._skin
    # the blow-up guard is the fixed default's: faster than half of 0.2 R a step still stops
    with pytest.raises(NumericalBlowUpError, match="half the neighbour skin"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fast = make("numba", two_spheres(30.0, 0.5, gap=0.01), dt=1e-5, stability="warn")
        fast.step(3)


def test_a_restored_packing_at_rest_narrows_the_skin_without_waiting_for_a_rebuild():
    """A state restored into a tuned simulator (a resumed run, a fork of a packing, the pull's own
    time step) comes with its pair list, built for the state's skin: the tuner must weigh that
    list at once. It used to learn of a list only at a rebuild, so a packing at rest stayed at the
    0.2 R of its state until a body happened to reach the skin (27,000 steps on a reference
    packing)."""
    settled = _settled(skin=0.2 * R)
    settled.step(26000)  # (a rattler still reaches the skin every 10,000 steps or so: none in the next 4,000)
    state = settled.save_state()
    rebuilds = settled.rebuilds
    settled.step(4000)
    assert settled.rebuilds == rebuilds  # at rest: no body reaches the 0.2 R skin in these steps
    tuned = _settled()
    tuned.restore_state(state)
    assert tuned._skin == pytest.approx(0.2 * R)
    tuned.step(4000)
    assert tuned._skin < 0.6 * 0.2 * R
    np.testing.assert_array_equal(tuned.x, settled.x)  # (and the same run)


def test_a_restored_state_keeps_a_tuned_skin_and_yields_to_a_given_one():
    """A state saved by a tuned run goes on at its skin in a tuned simulator, and at the skin of
    the options in one given a skin (with a list built for it: the state's was built for a
    narrower one); both continue the run to the bit."""
    tuned = _settled()
    tuned.step(24000)
    assert tuned._skin < 0.6 * tuned._skin_tuner.start_skin
    state = tuned.save_state()
    again = _settled()
    again.restore_state(state)
    assert again._skin == tuned._skin
    wide = _settled(skin=0.2 * R)
    wide.restore_state(state)
    assert wide._skin == 0.2 * R and len(wide.pi) > len(tuned.pi)
    for sim in (tuned, again, wide):
        sim.step(3000)
    for other in (again, wide):
        np.testing.assert_array_equal(other.x, tuned.x)
        np.testing.assert_array_equal(other.w, tuned.w)
