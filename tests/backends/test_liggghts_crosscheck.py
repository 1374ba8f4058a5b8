"""Cross-checks: the same scenes on LIGGGHTS and on the Numba backend (needs both).

Tolerances are those of the LIGGGHTS issue: per-contact forces at step 0 within 1e-9 relative;
rebound velocities and spins within 0.1 %; a relaxed column's wall load equal to its weight and
mean contact force within 1 % between backends, contact count within 2 %; the first-motion pull
force of a short pull-out within 2 % (reasons for a gap: see docs/liggghts.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from granfail import ExternalForce
from tests.backends.liggghts_helpers import (make, needs_liggghts, numba_or_skip, small_column, sphere_on_floor,
                                             two_spheres, with_random_motion)

pytestmark = needs_liggghts

DT_COLUMN = 2e-5


@pytest.fixture(scope="module")
def packed():
    """A small softened column (about 230 beads and the intruder) settled by LIGGGHTS for 0.2 s."""
    scene, _ = small_column(height=1.1, velocity_scale=0.05)
    with make("liggghts", scene, dt=DT_COLUMN) as sim:
        sim.step(10_000)
        return sim.current_scene()


def _by_pair(contacts):
    order = np.lexsort((contacts.j, contacts.i))
    return contacts.select(order)


def _assert_close_rows(a: np.ndarray, b: np.ndarray, rtol: float, what: str) -> None:
    """Every row of ``a`` equals that of ``b`` within ``rtol`` of the row's magnitude."""
    scale = np.maximum(np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1))
    err = np.linalg.norm(a - b, axis=1)
    worst = int(np.argmax(err / np.where(scale > 0, scale, 1.0)))
    assert np.all(err <= rtol * scale), (f"{what}: row {worst} differs by {err[worst]:.3e} "
                                         f"of {scale[worst]:.3e}: {a[worst]} vs {b[worst]}")


def test_step_zero_forces_agree_per_contact(packed):
    numba_or_skip()
    scene = packed.replace(bodies=with_random_motion(packed.bodies, seed=7, speed=0.05, spin=20.0))
    snaps = {}
    for name in ("liggghts", "numba"):
        with make(name, scene, dt=DT_COLUMN) as sim:
            snaps[name] = sim.snapshot()
    lig, num = _by_pair(snaps["liggghts"].contacts), _by_pair(snaps["numba"].contacts)
    assert len(lig) > 300
    assert np.array_equal(lig.i, num.i) and np.array_equal(lig.j, num.j)
    _assert_close_rows(lig.normal_force, num.normal_force, 1e-9, "pair normal force")
    _assert_close_rows(lig.tangential_force, num.tangential_force, 1e-9, "pair tangential force")
    assert np.abs(lig.tangential_force).max() > 0  # damping of the random motion, so a real check
    lw, nw = _by_pair(snaps["liggghts"].wall_contacts), _by_pair(snaps["numba"].wall_contacts)
    assert len(lw) > 20
    assert np.array_equal(lw.i, nw.i) and np.array_equal(lw.j, nw.j)
    _assert_close_rows(lw.normal_force, nw.normal_force, 1e-9, "wall normal force")
    _assert_close_rows(lw.tangential_force, nw.tangential_force, 1e-9, "wall tangential force")


IMPACTS = {
    "head-on": (two_spheres(restitution=0.7), 5_000),
    "oblique": (two_spheres(offset_y=0.002, spin=(0.0, 0.0, 40.0), restitution=0.7), 5_000),
    "wall-oblique": (sphere_on_floor(z=0.0025 + 1e-5, velocity=(0.3, 0.1, -0.5), spin=(10.0, -30.0, 5.0),
                                     gravity=(0.0, 0.0, 0.0), friction=0.3, restitution=0.6), 5_000),
    "wall-sliding": (sphere_on_floor(z=0.0025 + 1e-5, velocity=(1.0, 0.0, -0.3), gravity=(0.0, 0.0, 0.0),
                                     friction=0.1, restitution=0.9), 5_000),
}


@pytest.mark.parametrize("case", list(IMPACTS))
def test_impact_rebounds_agree(case):
    numba_or_skip()
    scene, steps = IMPACTS[case]
    snaps = {}
    for name in ("liggghts", "numba"):
        with make(name, scene, dt=1e-7) as sim:
            sim.step(steps)  # approach, contact (about 240 us) and separation, in one run
            snaps[name] = sim.snapshot()
    lig, num = snaps["liggghts"], snaps["numba"]
    assert len(lig.contacts) == len(lig.wall_contacts) == 0, "the bodies are still touching"
    _assert_close_rows(lig.velocities, num.velocities, 1e-3, "velocity")
    _assert_close_rows(lig.angular_velocities, num.angular_velocities, 1e-3, "spin")
    # the impact did something measurable: the velocities changed
    assert np.abs(lig.velocities - scene.bodies.velocities).max() > 0.05


def test_relaxed_column_agrees(packed):
    numba_or_skip()
    still = packed.replace(bodies=with_random_motion(packed.bodies, seed=1, speed=0.0, spin=0.0))
    snaps = {}
    for name in ("liggghts", "numba"):
        with make(name, still, dt=DT_COLUMN) as sim:
            sim.step(10_000)  # 0.2 s more
            snaps[name] = sim.snapshot()
    weight = float(np.sum(snaps["liggghts"].masses) * 9.81)
    for name, snap in snaps.items():
        assert snap.translational_kinetic_energy() < 1e-7 * weight, name
        assert -snap.wall_forces[:, 2].sum() == pytest.approx(weight, rel=1e-2), name  # walls carry the weight
    lig, num = snaps["liggghts"], snaps["numba"]
    assert lig.contacts.normal_magnitude.mean() == pytest.approx(num.contacts.normal_magnitude.mean(), rel=1e-2)
    assert len(lig.contacts) == pytest.approx(len(num.contacts), rel=2e-2)


def _first_motion_force(name: str, scene, rate: float, rise: float) -> float:
    """Pull force (weight excluded) when the intruder has risen by ``rise`` m."""
    with make(name, scene, dt=DT_COLUMN) as sim:
        k = sim.current_scene().index_of("intruder")
        mass = sim.current_scene().body_mass("intruder")
        z0 = sim.snapshot(contacts=False).positions[k, 2]
        t0 = sim.time
        sim.set_external_force(ExternalForce("intruder", (0.0, 0.0, mass * 9.81), (0.0, 0.0, rate), t0))
        while sim.time - t0 < 20.0 / rate:
            sim.step(50)
            if sim.snapshot(contacts=False).positions[k, 2] - z0 > rise:
                return rate * (sim.time - t0)
    raise AssertionError(f"{name}: the intruder did not move")


def test_pull_out_first_motion_force_agrees(packed):
    numba_or_skip()
    still = packed.replace(bodies=with_random_motion(packed.bodies, seed=1, speed=0.0, spin=0.0))
    di = 2 * still.bodies.radii[still.index_of("intruder")]
    forces = {name: _first_motion_force(name, still, rate=40.0, rise=0.01 * di) for name in ("liggghts", "numba")}
    assert forces["liggghts"] > 0.05
    assert forces["liggghts"] == pytest.approx(forces["numba"], rel=2e-2)


def test_state_exchange_numba_to_liggghts_and_back(packed):
    numba_or_skip()
    with make("numba", packed, dt=DT_COLUMN) as num:
        num.step(500)
        exchanged = num.current_scene()
        ref = num.snapshot()
    with make("liggghts", exchanged, dt=DT_COLUMN) as lig:
        back = lig.current_scene()
        assert np.array_equal(back.bodies.positions, ref.positions)
        assert np.array_equal(back.bodies.velocities, ref.velocities)
        assert np.array_equal(back.bodies.angular_velocities, ref.angular_velocities)
        assert back.bodies.names == ref.names
    with make("numba", back, dt=DT_COLUMN) as again:
        assert np.array_equal(again.snapshot().positions, ref.positions)


def test_numba_state_restores_into_liggghts(packed):
    numba_or_skip()
    with make("numba", packed, dt=DT_COLUMN) as num:
        num.step(300)
        num.set_external_force(ExternalForce("intruder", (0.0, 0.0, 1.0), (0.0, 0.0, 2.0), num.time))
        state = num.save_state()
        ref = num.snapshot()
    with make("liggghts", packed, dt=DT_COLUMN) as lig:
        with pytest.warns(RuntimeWarning, match="contact histories start from zero"):
            lig.restore_state(state)
        got = lig.snapshot()
        assert lig.step_count == 300
    assert np.array_equal(got.positions, ref.positions)
    assert np.array_equal(got.angular_velocities, ref.angular_velocities)
    assert got.names == ref.names
    assert np.array_equal(got.external_forces, ref.external_forces)
