"""Bad values given through the Python API: every one a GranfailError naming the value, raised
before any step is taken."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granfail.errors import ConfigError, GranfailError
from tests.helpers import R, make, sphere_on_floor, two_spheres


@pytest.mark.parametrize("time, message", [(math.nan, "time = nan"), (-math.inf, "time = -inf"),
                                           (math.inf, "would never end"), ("1", "must be a number")])
def test_run_until_refuses_times_that_cannot_end(backend, time, message):
    sim = make(backend, sphere_on_floor(), dt=1e-6)
    with pytest.raises(ConfigError, match=message):
        sim.run_until(time)
    assert sim.step_count == 0


def test_run_until_inf_with_a_step_budget_runs_the_budget(backend):
    sim = make(backend, sphere_on_floor(), dt=1e-6)
    assert sim.run_until(math.inf, max_steps=10) is False
    assert sim.step_count == 10
    with pytest.raises(ConfigError, match="max_steps = -1"):
        sim.run_until(1.0, max_steps=-1)


@pytest.mark.parametrize("indices", [[1.5], [0.0], [True], ["0"]])
def test_remove_bodies_wants_integer_indices(backend, indices):
    sim = make(backend, two_spheres(0.1, 0.5), dt=1e-7)
    with pytest.raises(ConfigError, match="body indices must be integers"):
        sim.remove_bodies(indices)
    assert sim.n_bodies == 2


def test_remove_bodies_out_of_range(backend):
    sim = make(backend, two_spheres(0.1, 0.5), dt=1e-7)
    with pytest.raises(ConfigError, match="body index 2 is outside 0..1"):
        sim.remove_bodies([2])


def test_bodies_overlapping_at_the_start_are_refused(backend):
    # half a radius of overlap: the first step would fling them apart
    with pytest.raises(ConfigError, match=r"bodies 0 and 1 overlap by .* of the smaller radius\) at the start"):
        make(backend, two_spheres(0.0, 0.5, gap=-R), dt=1e-7)


def test_sphere_deep_in_the_floor_is_refused(backend):
    with pytest.raises(ConfigError, match="into wall 'floor' at the start"):
        make(backend, sphere_on_floor(height=0.1 * R), dt=1e-7)   # 90 % of the radius below the floor


def test_small_start_overlaps_are_fine(backend):
    sim = make(backend, two_spheres(0.0, 0.5, gap=-0.01 * R), dt=1e-7)
    sim.step(5)
    assert np.all(np.isfinite(sim.snapshot().positions))


def test_every_user_error_is_a_granfail_error(backend):
    sim = make(backend, sphere_on_floor(), dt=1e-6)
    for bad in (lambda: sim.run_until(math.nan), lambda: sim.remove_bodies([0.5]), lambda: sim.step(-1)):
        with pytest.raises(GranfailError):
            bad()


@pytest.mark.parametrize("option, value", [("chunk_steps", True), ("threads", True), ("dt", math.nan),
                                           ("chunk_steps", 0), ("max_overlap_fraction", 2.0)])
def test_simulator_options_refuse_flags_and_nonsense(option, value):
    from granfail import SimulatorOptions

    with pytest.raises(ConfigError, match=option):
        SimulatorOptions(**{"dt": 1e-6, option: value})
