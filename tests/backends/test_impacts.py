"""Analytical impact tests (SPEC section 2), run on every available backend."""

from __future__ import annotations

import numpy as np
import pytest

from granfail import ConfigError
from granfail import physics as P
from tests.helpers import NU_GLASS, R, RHO, Y_GLASS, make, sphere_on_floor, two_spheres

SPEED = 0.5
DT = 1e-8


def _collide(backend: str, restitution: float, sample: int = 20):
    """Run a head-on impact; return (velocities after, peak overlap, contact duration)."""
    sim = make(backend, two_spheres(SPEED, restitution), dt=DT, impact_velocity=2 * SPEED)
    y = P.effective_youngs_modulus(Y_GLASS, NU_GLASS, Y_GLASS, NU_GLASS)
    m = P.sphere_mass(R, RHO)
    t_c = P.hertz_contact_time(y, R / 2, m / 2, 2 * SPEED)
    t_approach = 1e-4 / (2 * SPEED)
    sim.step(int(0.9 * t_approach / DT))
    peak, t_in, t_out = 0.0, None, None
    while t_out is None and sim.time < t_approach + 4 * t_c:
        sim.step(sample)
        snap = sim.snapshot()
        if len(snap.contacts):
            peak = max(peak, float(snap.contacts.overlap.max()))
            if t_in is None:
                t_in = sim.time
        elif t_in is not None:
            t_out = sim.time
    assert t_out is not None, "the spheres did not separate"
    sim.step(100)
    return sim.snapshot(), peak, t_out - t_in


@pytest.mark.parametrize("restitution", [0.05, 0.3, 0.6, 0.9])
def test_head_on_restitution(backend, restitution):
    if backend == "liggghts" and restitution <= 0.05:
        # LIGGGHTS 3.8 refuses e <= 0.05; the backend says so before starting the program
        with pytest.raises(ConfigError, match="0.05"):
            make(backend, two_spheres(SPEED, restitution), dt=DT, impact_velocity=2 * SPEED)
        return
    snap, _, _ = _collide(backend, restitution, sample=200)
    v = snap.velocities[:, 0]
    measured = (v[1] - v[0]) / (2 * SPEED)
    assert measured == pytest.approx(restitution, rel=0.01)
    # momentum is conserved exactly by the pair forces
    assert abs(v[0] + v[1]) < 1e-12


def test_elastic_impact_energy_duration_overlap(backend):
    snap, peak, duration = _collide(backend, 1.0)
    m = snap.masses
    ke = 0.5 * np.sum(m * np.sum(snap.velocities ** 2, axis=1))
    ke0 = 0.5 * np.sum(m) * SPEED ** 2
    assert abs(ke - ke0) / ke0 < 1e-6
    y = P.effective_youngs_modulus(Y_GLASS, NU_GLASS, Y_GLASS, NU_GLASS)
    mass = P.sphere_mass(R, RHO)
    assert peak == pytest.approx(P.hertz_peak_overlap(y, R / 2, mass / 2, 2 * SPEED), rel=0.02)
    assert duration == pytest.approx(P.hertz_contact_time(y, R / 2, mass / 2, 2 * SPEED), rel=0.02)


def test_sphere_at_rest_on_plane(backend):
    scene = sphere_on_floor(restitution=0.3)
    sim = make(backend, scene, dt=2e-7)
    sim.step(20000)  # 4 ms: dozens of contact periods, damped out
    snap = sim.snapshot()
    weight = float(snap.masses[0] * 9.81)
    assert len(snap.wall_contacts) == 1
    fn = snap.wall_contacts.normal_force[0]
    assert fn[2] == pytest.approx(weight, rel=1e-4)
    assert snap.wall_forces[0, 2] == pytest.approx(-weight, rel=1e-4)
    y = P.effective_youngs_modulus(Y_GLASS, NU_GLASS, 2e11, 0.3)
    assert snap.wall_contacts.overlap[0] == pytest.approx(P.hertz_static_overlap(y, R, weight), rel=0.01)


def test_sliding_to_rolling(backend):
    v0 = 0.5
    mu = 0.3
    sim = make(backend, sphere_on_floor(friction=mu, restitution=0.3, velocity=(v0, 0.0, 0.0)), dt=2e-7)
    # rigid-body theory: rolling after t = 2 v0 / (7 mu g); run 1.5 x that
    t_roll = 2 * v0 / (7 * mu * 9.81)
    sim.step(int(1.5 * t_roll / 2e-7))
    snap = sim.snapshot()
    vx = snap.velocities[0, 0]
    wy = snap.angular_velocities[0, 1]
    assert vx == pytest.approx(5.0 / 7.0 * v0, rel=0.01)
    assert wy * R == pytest.approx(vx, rel=0.01)  # rolling without slip: v = omega R


@pytest.mark.parametrize("ratio", [4.0, 8.0])
def test_oblique_impact_gross_sliding(backend, ratio):
    """Chung & Ooi (2011) tests 4-5 in the gross-sliding regime, where rigid-body theory is exact:
    the tangential impulse is mu times the normal impulse.

    Elastic (e = 1) on purpose: with damping the normal force turns slightly tensile at the end of
    the contact and the Coulomb cap ``mu |F_n|`` (LIGGGHTS semantics) then adds ~2 % more tangential
    impulse than the rigid-body theory, which assumes a compressive normal force throughout.
    """
    vn, mu, e = 0.2, 0.1, 1.0
    vt = ratio * vn  # above 3.5 mu (1 + e) vn = 0.7 vn: sliding throughout
    scene = sphere_on_floor(friction=mu, restitution=e, velocity=(vt, 0.0, -vn), height=R + 1e-5, gravity=0.0)
    sim = make(backend, scene, dt=1e-8, impact_velocity=vn * ratio)
    sim.step(int(1e-5 / vn / 1e-8) + 20000)
    snap = sim.snapshot()
    assert len(snap.wall_contacts) == 0
    v = snap.velocities[0]
    assert v[2] == pytest.approx(e * vn, rel=0.01)
    assert v[0] == pytest.approx(vt - mu * (1 + e) * vn, rel=0.003)
    assert snap.angular_velocities[0, 1] * R == pytest.approx(2.5 * mu * (1 + e) * vn, rel=0.003)


@pytest.mark.parametrize("ratio", [0.1, 0.3, 0.6, 1.0, 2.0, 4.0])
def test_oblique_impact_energy_never_grows(backend, ratio):
    vn, mu = 0.2, 0.3
    scene = sphere_on_floor(friction=mu, restitution=0.9, velocity=(ratio * vn, 0.0, -vn), height=R + 1e-5,
                            gravity=0.0)
    sim = make(backend, scene, dt=1e-8, impact_velocity=vn * max(ratio, 1.0) * 1.5)
    m = P.sphere_mass(R, RHO)
    inertia = 0.4 * m * R * R

    def energy(s):
        return 0.5 * m * np.sum(s.velocities[0] ** 2) + 0.5 * inertia * np.sum(s.angular_velocities[0] ** 2)

    e0 = energy(sim.snapshot())
    sim.step(int(1e-5 / vn / 1e-8) + 20000)
    after = sim.snapshot()
    assert len(after.wall_contacts) == 0
    assert energy(after) <= e0 * (1 + 1e-9)
    # rebound spin is consistent with the tangential impulse (angular momentum about the contact point)
    lhs = m * after.velocities[0, 0] * R + inertia * after.angular_velocities[0, 1]
    assert lhs == pytest.approx(m * ratio * vn * R, rel=1e-3)
