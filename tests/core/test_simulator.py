"""The Simulator interface: registry, options, run_until."""

from __future__ import annotations

import pytest

from granfail import (BackendNotAvailableError, ConfigError, Simulator, SimulatorOptions,
                      available_backends)
from tests.helpers import make, sphere_on_floor


def test_unknown_backend_lists_the_available_ones():
    with pytest.raises(BackendNotAvailableError, match="unknown backend 'lammps'; available: numba"):
        Simulator.create("lammps", sphere_on_floor())
    assert "numba" in available_backends()


@pytest.mark.parametrize("kwargs, message", [
    (dict(dt=0.0), "dt = 0.0 must be > 0.0"),
    (dict(threads=0), "threads = 0 must be a positive integer"),
    (dict(stability="ignore"), "stability = 'ignore'; allowed: error, warn"),
    (dict(chunk_steps=0), "chunk_steps = 0"),
])
def test_option_validation(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        SimulatorOptions(**kwargs)


def test_unknown_option_is_named():
    with pytest.raises(ConfigError, match="unknown simulator option 'timestep'"):
        Simulator.create("numba", sphere_on_floor(), timestep=1e-7)
    with pytest.raises(ConfigError, match="unknown simulator option 'skn'"):
        SimulatorOptions.from_mapping({"skn": 1e-4})


def test_run_until_time_and_condition(backend):
    sim = make(backend, sphere_on_floor(velocity=(0.2, 0, 0)), dt=2e-7)
    assert sim.run_until(1e-3) is False
    assert sim.time == pytest.approx(1e-3, abs=2e-7)
    hit = sim.run_until(condition=lambda s: s.snapshot(contacts=False).positions[0, 0] > 1e-4, check_every=50,
                        max_steps=100000)
    assert hit is True
    assert sim.snapshot(contacts=False).positions[0, 0] > 1e-4
    with pytest.raises(ConfigError, match="needs a time"):
        sim.run_until()
