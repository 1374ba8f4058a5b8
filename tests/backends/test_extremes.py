"""Extremes that must give a clear answer, not NaN (SPEC section 2)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from granfail import (ConfigError, Material, NumericalBlowUpError, PairProperties, PlaneWall, Scene,
                      Simulator, Sphere, StabilityError)
from granfail import physics as P
from tests.helpers import NU_GLASS, R, RHO, make, sphere_on_floor, two_spheres


@pytest.mark.parametrize("restitution", [0.0, 1e-3])
def test_restitution_near_zero(backend, restitution):
    if backend == "liggghts":
        with pytest.raises(ConfigError, match="0.05"):
            make(backend, two_spheres(0.5, restitution), dt=1e-8, impact_velocity=1.0)
        return
    sim = make(backend, two_spheres(0.5, restitution), dt=1e-8, impact_velocity=1.0)
    sim.step(30000)
    v = sim.snapshot().velocities[:, 0]
    assert np.all(np.isfinite(v))
    rebound = (v[1] - v[0]) / 1.0
    assert 0.0 <= rebound < 0.02


def test_frictionless_sphere_slides_forever(backend):
    if backend == "liggghts":
        pytest.xfail("LIGGGHTS 3.8 applies uncapped tangential damping to a mu = 0 contact in the set-up "
                     "of a run (speed 0.5 -> 0.4995 m/s); see docs/liggghts.md")
    sim = make(backend, sphere_on_floor(friction=0.0, velocity=(0.5, 0.0, 0.0)), dt=2e-7)
    sim.step(20000)
    snap = sim.snapshot()
    assert snap.velocities[0, 0] == pytest.approx(0.5, rel=1e-9)
    assert np.all(snap.angular_velocities == 0.0)
    assert np.all(snap.wall_contacts.tangential_force == 0.0)


def test_huge_friction_rolls_at_once(backend):
    sim = make(backend, sphere_on_floor(friction=1e6, velocity=(0.5, 0.0, 0.0)), dt=2e-7)
    sim.step(5000)
    snap = sim.snapshot()
    vx, wy = snap.velocities[0, 0], snap.angular_velocities[0, 1]
    assert np.isfinite(vx) and np.isfinite(wy)
    assert vx == pytest.approx(5 / 7 * 0.5, rel=0.02)
    assert wy * R == pytest.approx(vx, rel=0.02)


@pytest.mark.parametrize("youngs", [1e6, 1e8, 1e10, 2e11])
def test_static_overlap_across_stiffness(backend, youngs):
    scene = sphere_on_floor(youngs=youngs, restitution=0.3)
    t_r = P.rayleigh_time_step(R, RHO, youngs, NU_GLASS)
    sim = make(backend, scene, dt=0.05 * t_r)
    sim.step(20000)
    snap = sim.snapshot()
    weight = snap.masses[0] * 9.81
    y = P.effective_youngs_modulus(youngs, NU_GLASS, 2e11, 0.3)
    assert snap.wall_contacts.overlap[0] == pytest.approx(P.hertz_static_overlap(y, R, weight), rel=0.01)


def test_time_step_above_stable_limit_is_refused_or_warned():
    scene = sphere_on_floor()
    t_r = P.rayleigh_time_step(R, RHO, 1e10, NU_GLASS)
    with pytest.raises(StabilityError, match="Rayleigh time step"):
        Simulator.create("numba", scene, dt=0.5 * t_r)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Simulator.create("numba", scene, dt=0.5 * t_r, stability="warn")
    assert any("Rayleigh" in str(w.message) for w in caught)
    report = Simulator.create("numba", scene, dt=1e-8).stability_report()
    assert report.rayleigh_time_step == pytest.approx(t_r)
    assert report.steps_per_contact > 20


def test_blow_up_stops_with_named_step_body_and_state():
    # 3 x the Rayleigh step, forced through with stability="warn": the head-on impact explodes
    scene = two_spheres(5.0, 0.9)
    t_r = P.rayleigh_time_step(R, RHO, 1e10, NU_GLASS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = Simulator.create("numba", scene, dt=3 * t_r, stability="warn")
    with pytest.raises(NumericalBlowUpError) as info:
        sim.step(100)
    err = info.value
    assert err.quantity in ("overlap", "displacement per step")
    assert err.body in (0, 1)
    assert err.step > 0 and f"step {err.step}" in str(err)
    assert err.state is not None and err.state["step"] <= err.step
    sim.restore_state(err.state)  # the saved state is usable
    assert np.all(np.isfinite(sim.snapshot().positions))


def test_non_finite_force_stops_with_the_body_named():
    # A corrupted velocity (the engine's own arrays, as a bug elsewhere would leave them) turns the
    # floor contact's force into NaN: the step stops and names the body and the quantity.
    sim = make("numba", sphere_on_floor(), dt=1e-7)
    sim.step(10)
    sim.v[0, 2] = np.nan
    with pytest.raises(NumericalBlowUpError, match="non-finite") as info:
        sim.step(10)
    assert info.value.body == 0 and info.value.quantity == "force (non-finite)"
    assert info.value.state["step"] == 10  # the state the failing chunk started from


def test_coincident_centres_are_a_clear_error():
    mats = [Material("glass", 1e10, 0.2, 2500)]
    pairs = {("glass", "glass"): PairProperties(0.3, 0.5)}
    with pytest.raises(ConfigError, match="coincident centres"):
        Scene(materials=mats, pairs=pairs, bodies=[Sphere((0, 0, 0), R, "glass"), Sphere((0, 0, 0), R, "glass")])


def test_body_outside_container_is_a_clear_error():
    with pytest.raises(ConfigError, match="outside wall 'floor'"):
        sphere_on_floor(height=-0.01)


def test_empty_scene_and_single_body(backend):
    mats = [Material("glass", 1e10, 0.2, 2500)]
    pairs = {("glass", "glass"): PairProperties(0.3, 0.5)}
    empty = make(backend, Scene(materials=mats, pairs=pairs), dt=1e-6)
    empty.step(10)
    snap = empty.snapshot()
    assert snap.n_bodies == 0 and len(snap.contacts) == 0
    # one body in free fall: velocity Verlet is exact for a constant force
    single = make(backend, Scene(materials=mats, pairs=pairs, bodies=[Sphere((0, 0, 1.0), R, "glass")]), dt=1e-6)
    single.step(1000)
    s = single.snapshot()
    t = s.time
    assert s.positions[0, 2] == pytest.approx(1.0 - 0.5 * 9.81 * t * t, rel=1e-12)
    assert s.velocities[0, 2] == pytest.approx(-9.81 * t, rel=1e-12)


def test_end_of_step_kick_reports_errors_before_rebuilds():
    """The end of a chunk's step (step._kick_chunk): an infinite force stops the run and is named
    even where the body would also leave the skin; a body leaving the skin asks for a rebuild;
    an error found earlier in the step wins over a rebuild."""
    from granfail.backends.numba import codes
    from granfail.backends.numba.step import _kick_chunk

    def run(f, err, v=None):
        n = f.shape[0]
        x = np.zeros((n, 3))
        v = np.zeros((n, 3)) if v is None else v
        out_err = np.array(err, np.int64)
        errval = np.zeros(n)
        ones = np.ones(3 * n)
        status = _kick_chunk(np.uint64(0), np.uint64(n), x.reshape(-1), v.reshape(-1), np.zeros(3 * n), f.reshape(-1),
                             np.zeros(3 * n), x.reshape(-1).copy(), ones, ones, np.empty(3 * n), f, out_err, errval,
                             1e-3, 5e-4, 1e-6)
        return status, out_err, errval

    f = np.zeros((3, 3))
    status, err, _ = run(f, [0, 0, 0])
    assert status == codes.STATUS_DONE and list(err) == [0, 0, 0]
    fast = np.zeros((3, 3))
    fast[1] = (10.0, 0.0, 0.0)  # 1 cm in the next step: more than half the skin (1 mm)
    status, err, _ = run(f, [0, 0, 0], v=fast)
    assert status == codes.STATUS_REBUILD and list(err) == [0, codes.FLAG_REBUILD, 0]
    status, err, _ = run(f, [0, 0, codes.ERR_OVERLAP], v=fast)
    assert status == codes.STATUS_ERROR and err[2] == codes.ERR_OVERLAP
    bad = np.zeros((3, 3))
    bad[1, 0] = np.inf  # would also leave the skin: the error is what is reported
    status, err, errval = run(bad, [0, 0, 0])
    assert status == codes.STATUS_ERROR and err[1] == codes.ERR_NONFINITE and errval[1] == np.inf
    assert err[0] == 0 and err[2] == 0
