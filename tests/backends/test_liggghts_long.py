"""Long cross-checks: the same motion on LIGGGHTS and on the Numba backend, compared over the
whole run (every 10,000 steps of 100,000), not at step 0 only.

A bead on an incline (gravity tilted) just inside and just outside the rolling limit
``tan(theta) = 7/2 mu``: inside it rolls without slipping, its contact sticking with the
tangential spring loaded near the Coulomb limit while the contact point moves round the bead
(the history is carried and projected every step); outside it slides at the limit. Both
backends must follow the same trajectory to round-off, and the analytic rigid-body motion to the
contact's compliance.

A bead squeezed between two plates and sheared by a slowly rising tangential force: both contacts
stick (the bead creeps as the springs load) until the force reaches mu times the sum of the two
Hertz normal forces, then it slides with m dv/dt = F - mu (N_floor + N_lid) and spins up at
I dw/dt = mu R (N_floor - N_lid) = mu R m g.

A small column, relaxed, loaded slowly from below by a force on the intruder rising from zero:
many sticking contacts loaded over 50,000 steps, and a few pairs that part and meet again. The
engines agree to round-off on every bead, at a small skin and at the default one. That needs
the backend's ``contact_distance_factor``: LIGGGHTS 3.8.0 as shipped keeps the shear history of
a pair that has come apart for as long as the pair stays in its neighbour list, so the next
contact of the same two beads starts from the old spring (the two-bead test at the end; the
column's beads then differ by 1e-9 m, 1e-7 of the wall load). The Numba backend starts it from
zero, as the model says, whatever its skin (docs/liggghts.md, "Where the engines differed").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granfail import ExternalForce, PlaneWall, Scene, Sphere
from tests.backends.liggghts_helpers import (R, make, materials, needs_liggghts, numba_or_skip, pairs, small_column,
                                             sphere_on_floor, with_random_motion)

pytestmark = needs_liggghts

MU = 0.1
STEPS, EVERY, DT = 100_000, 10_000, 1e-6


def _trajectory(backend: str, theta: float) -> np.ndarray:
    g = (9.81 * math.sin(theta), 0.0, -9.81 * math.cos(theta))
    rows = []
    with make(backend, sphere_on_floor(z=R - 2e-7, gravity=g, friction=MU), dt=DT) as sim:
        for _ in range(STEPS // EVERY):
            sim.step(EVERY)
            s = sim.snapshot()
            rows.append(np.r_[s.time, s.positions[0], s.velocities[0], s.angular_velocities[0]])
    return np.array(rows)


@pytest.mark.parametrize("limit_fraction, rolls", [(0.98, True), (1.02, False)], ids=["rolls", "slides"])
def test_bead_on_an_incline_near_the_friction_limit(limit_fraction, rolls):
    numba_or_skip()
    theta = math.atan(limit_fraction * 3.5 * MU)
    lig, num = _trajectory("liggghts", theta), _trajectory("numba", theta)
    # the two engines: the same trajectory to round-off over the whole run
    for col, what in ((1, "x"), (4, "v_x"), (8, "spin_y")):
        scale = np.abs(lig[:, col]).max()
        assert np.abs(num[:, col] - lig[:, col]).max() <= 1e-11 * scale, what
    # and the rigid-body motion: rolling, a = 5/7 g sin(theta), v = omega R; sliding, a = g
    # (sin - mu cos), omega R grows at 5/2 mu g cos(theta)
    t = num[:, 0]
    g = 9.81
    if rolls:
        a, spin = 5.0 / 7.0 * g * math.sin(theta), 5.0 / 7.0 * g * math.sin(theta) / R
    else:
        a, spin = g * (math.sin(theta) - MU * math.cos(theta)), 2.5 * MU * g * math.cos(theta) / R
    # (slopes between samples: the first microseconds, while the contact settles, shift the
    # velocity by a constant that the rigid-body motion does not have)
    np.testing.assert_allclose(np.diff(num[:, 4]) / np.diff(t), a, rtol=1e-3)
    np.testing.assert_allclose(np.diff(num[:, 8]) / np.diff(t), spin, rtol=1e-3)
    np.testing.assert_allclose(num[:, 4], a * t, rtol=5e-3)
    slip = num[:, 4] - num[:, 8] * R
    if rolls:
        assert np.abs(slip).max() < 1e-3 * np.abs(num[:, 4]).max()
    else:
        # the slip grows at g cos(theta) (tan(theta) - 7/2 mu): slowly, this close to the limit
        rate = g * math.cos(theta) * (math.tan(theta) - 3.5 * MU)
        np.testing.assert_allclose(np.diff(slip) / np.diff(t), rate, rtol=0.02)


# ------------------------------------------------------------------ a bead sheared between plates
SQUEEZE = 3.6e-6  # total overlap of the bead with the floor and the lid (m)
SHEAR_RATE = 0.06  # N/s: the slide starts about half-way through the 0.1 s


def _plates_scene() -> Scene:
    """A glass bead between a steel floor (z = 0) and a steel lid pressing down, overlapping both."""
    return Scene(materials=materials(), pairs=pairs(MU, 0.5), gravity=(0.0, 0.0, -9.81),
                 bodies=[Sphere((0.0, 0.0, R - SQUEEZE / 2), R, "glass", name="bead")],
                 walls=[PlaneWall("floor", "steel"),
                        PlaneWall("lid", "steel", point=(0.0, 0.0, 2 * R - SQUEEZE), normal=(0.0, 0.0, -1.0))])


def _sheared(backend: str) -> np.ndarray:
    rows = []
    with make(backend, _plates_scene(), dt=DT) as sim:
        sim.set_external_force(ExternalForce("bead", rate=(SHEAR_RATE, 0.0, 0.0)))
        for _ in range(STEPS // 5_000):
            sim.step(5_000)
            s = sim.snapshot(contacts=False)
            rows.append(np.r_[s.time, s.positions[0], s.velocities[0], s.angular_velocities[0]])
    return np.array(rows)


def _hertz_on_steel(overlap: float) -> float:
    """Hertz force of a glass bead pressed into a steel plane (the scene's moduli, at rest)."""
    glass, steel = materials()
    ystar = 1.0 / ((1 - glass.poisson_ratio ** 2) / glass.youngs_modulus
                   + (1 - steel.poisson_ratio ** 2) / steel.youngs_modulus)
    return 4.0 / 3.0 * ystar * math.sqrt(R) * overlap ** 1.5


def test_bead_sheared_between_two_plates():
    numba_or_skip()
    lig, num = _sheared("liggghts"), _sheared("numba")
    for col, what in ((1, "x"), (3, "z"), (4, "v_x"), (8, "spin_y")):
        scale = np.abs(lig[:, col]).max()
        assert np.abs(num[:, col] - lig[:, col]).max() <= 1e-11 * scale, what
    t, z, v, spin = num[:, 0], num[:, 3], num[:, 4], num[:, 8]
    # the bead sits where the two Hertz forces differ by its weight
    n_floor, n_lid = _hertz_on_steel(R - z[0]), _hertz_on_steel(z[0] - (R - SQUEEZE))
    mass = _plates_scene().body_mass("bead")
    assert n_floor - n_lid == pytest.approx(mass * 9.81, rel=1e-3)
    onset = MU * (n_floor + n_lid) / SHEAR_RATE
    assert 0.3 * t[-1] < onset < 0.7 * t[-1]
    # sticking: a creep at the rate the two springs load, far below the sliding speeds
    assert np.abs(v[t < 0.9 * onset]).max() < 1e-5
    # sliding: the bead accelerates at (F - mu sum N) / m and spins up at 5/2 mu g / R
    late = t > onset + 0.2 * (t[-1] - onset)
    pick = late[1:] & late[:-1]
    mid = 0.5 * (t[1:] + t[:-1])
    np.testing.assert_allclose((np.diff(v) / np.diff(t))[pick], (SHEAR_RATE * (mid - onset) / mass)[pick], rtol=1e-2)
    np.testing.assert_allclose((np.diff(spin) / np.diff(t))[pick], 2.5 * MU * 9.81 / R, rtol=1e-2)


# ------------------------------------------------------- a small column loaded slowly from below
COLUMN_DT, LOAD_STEPS, LOAD_RATE = 2e-5, 50_000, 0.2  # 1 s: the force ends at a tenth of the weight
SMALL_SKIN = 2e-6  # below the gaps that bouncing beads open (the default is 0.2 R = 5e-4 m)


@pytest.fixture(scope="module")
def relaxed_column() -> Scene:
    """About 230 softened beads and the intruder, poured by LIGGGHTS, then quenched on Numba (the
    velocities zeroed every 2,000 steps, eight times: the kinetic energy falls from 2e-7 to 5e-10 J)."""
    numba_or_skip()
    scene, _ = small_column(height=1.1, velocity_scale=0.05)
    with make("liggghts", scene, dt=COLUMN_DT) as sim:
        sim.step(10_000)
        scene = sim.current_scene()
    for _ in range(8):
        scene = scene.replace(bodies=with_random_motion(scene.bodies, seed=1, speed=0.0, spin=0.0))
        with make("numba", scene, dt=COLUMN_DT) as sim:
            sim.step(2_000)
            scene = sim.current_scene()
    return scene.replace(bodies=with_random_motion(scene.bodies, seed=1, speed=0.0, spin=0.0))


def _loaded(backend: str, scene: Scene, skin: float) -> list[tuple[np.ndarray, float]]:
    rows = []
    with make(backend, scene, dt=COLUMN_DT, skin=skin) as sim:
        sim.set_external_force(ExternalForce("intruder", rate=(0.0, 0.0, LOAD_RATE), start_time=sim.time))
        for _ in range(10):
            sim.step(LOAD_STEPS // 10)
            s = sim.snapshot(contacts=False)
            rows.append((s.positions.copy(), float(s.wall_forces[:, 2].sum())))
    return rows


@pytest.mark.parametrize("skin", [SMALL_SKIN, None], ids=["small_skin", "default_skin"])
def test_small_column_loaded_slowly_from_below(relaxed_column, skin):
    scene = relaxed_column
    k = scene.index_of("intruder")
    lig, num = _loaded("liggghts", scene, skin), _loaded("numba", scene, skin)
    for (pl, wl), (pn, wn) in zip(lig, num):
        # measured 6e-16 m, 2e-17 m and 1.5e-12 N of 2 N at either skin; LIGGGHTS as shipped
        # (contact_distance_factor 1): 1.3e-9 m, 2.5e-12 m and 3.7e-7 N at the default skin
        assert np.abs(pn - pl).max() < 1e-13, "a bead moved differently"
        assert abs(pn[k, 2] - pl[k, 2]) < 1e-15  # the intruder
        assert abs(wn - wl) < 1e-10 * abs(wl)  # the walls' load
    rise = num[-1][0][k, 2] - scene.bodies.positions[k, 2]
    assert 0.0 < rise < 1e-4 * scene.bodies.radii[k]  # the column holds: a creep, no failure


# ------------------------------------------- contact history after two beads come apart (LIGGGHTS)
def _rebounding_pair() -> Scene:
    """Two beads pressed together by constant forces, sliding past each other: they bounce apart
    (to a gap of about 1e-4 m) and meet again, twice in 6,500 steps."""
    return Scene(materials=materials(), pairs=pairs(0.3, 0.7), gravity=(0.0, 0.0, 0.0),
                 bodies=[Sphere((-R + 1e-6, 0.0, 0.0), R, "glass", velocity=(0.05, 0.02, 0.0),
                                angular_velocity=(0.0, 0.0, 30.0), name="a"),
                         Sphere((R - 1e-6, 2e-4, 0.0), R, "glass", velocity=(-0.05, -0.02, 0.0), name="b")])


def _pushed_together(sim) -> None:
    sim.set_external_force(ExternalForce("a", (2e-3, 0.0, 0.0)))
    sim.set_external_force(ExternalForce("b", (-2e-3, 0.0, 0.0)))


def _after_rebounds(backend: str, skin: float | None) -> np.ndarray:
    """Velocities and spins at step 6,500, about 400 steps into the second contact."""
    with make(backend, _rebounding_pair(), dt=1e-6, skin=skin) as sim:
        _pushed_together(sim)
        sim.step(6_500)
        s = sim.snapshot(contacts=False)
        return np.r_[s.velocities.ravel(), s.angular_velocities.ravel()]


def _shear_at_second_contact(backend: str, skin: float | None) -> np.ndarray:
    """The shear history of the beads' second contact on its first step (about step 6,100)."""
    with make(backend, _rebounding_pair(), dt=1e-6, skin=skin) as sim:
        _pushed_together(sim)
        sim.step(5_000)
        assert len(sim.snapshot().contacts) == 0  # apart since about step 370
        while len(sim.snapshot().contacts) == 0 and sim.step_count < 7_000:
            sim.step(1)
        state = sim.save_state()
        return np.asarray(state["pxi"] if backend == "numba" else state["history_shear"], float).reshape(-1, 3)[0]


def test_a_pair_that_comes_apart_meets_again_without_its_old_history():
    numba_or_skip()
    default = None  # 0.2 R = 5e-4 m, more than the 1e-4 m gap the beads open
    motion = {(b, s): _after_rebounds(b, s) for b in ("numba", "liggghts") for s in (1e-6, default)}
    shear = {(b, s): _shear_at_second_contact(b, s) for b in ("numba", "liggghts") for s in (1e-6, default)}
    num = motion[("numba", 1e-6)]
    scale = np.abs(num).max()
    # Numba: the history ends with the contact, so the skin changes nothing; on its first step
    # the new contact holds one step's tangential displacement only (about 2e-8 m here)
    assert np.array_equal(num, motion[("numba", default)])
    assert np.array_equal(shear[("numba", 1e-6)], shear[("numba", default)])
    assert 0.0 < np.linalg.norm(shear[("numba", 1e-6)]) < 5e-8
    # LIGGGHTS, the pair out of its neighbour list while apart (small skin) or kept in it
    # (default skin): the same history and the same motion as Numba
    for skin in (1e-6, default):
        np.testing.assert_allclose(shear[("liggghts", skin)], shear[("numba", 1e-6)], rtol=1e-9, atol=1e-18)
        assert np.abs(motion[("liggghts", skin)] - num).max() < 1e-11 * scale


def test_liggghts_as_shipped_keeps_a_separated_pairs_history(monkeypatch):
    """What the backend's ``contact_distance_factor`` is for: without it (LIGGGHTS's default, 1)
    the pair's second contact starts from the first one's spring (6.3e-7 m: the first contact's
    last 6.1e-7 m plus one step's 2.0e-8 m) and the motion departs (0.27 m/s). If this starts to
    fail, LIGGGHTS has changed: the factor may no longer be needed (docs/liggghts.md)."""
    numba_or_skip()
    from granfail.backends.liggghts import script

    fresh = np.linalg.norm(_shear_at_second_contact("numba", None))
    num = _after_rebounds("numba", None)
    monkeypatch.setattr(script, "CONTACT_DISTANCE_FACTOR", 1.0)
    assert np.linalg.norm(_shear_at_second_contact("liggghts", None)) > 10 * fresh
    assert np.abs(_after_rebounds("liggghts", None) - num).max() > 1e-3 * np.abs(num).max()


def test_a_bead_bouncing_on_the_floor_starts_each_contact_without_history():
    """Walls were never affected: a spinning bead that bounces on the floor (its contacts stick,
    the gaps between bounces within the skin) follows the same motion on both engines, bounce
    after bounce (measured: 5e-16 of the range)."""
    numba_or_skip()
    scene = sphere_on_floor(velocity=(0.01, 0.0, -0.05), spin=(0.0, 3.0, 0.0), restitution=0.8, friction=0.4)
    rows = {}
    for backend in ("numba", "liggghts"):
        with make(backend, scene, dt=1e-6) as sim:
            out = []
            for _ in range(50):
                sim.step(500)
                s = sim.snapshot(contacts=False)
                out.append(np.r_[s.positions[0], s.velocities[0], s.angular_velocities[0]])
            rows[backend] = np.array(out)
    num, lig = rows["numba"], rows["liggghts"]
    vz = num[:, 5]
    assert np.count_nonzero((vz[:-1] < 0) & (vz[1:] > 0)) >= 2  # bounces
    assert num[:, 2].max() - R < 0.2 * R  # apart by less than the default skin: the bead stays listed
    for col in (0, 3, 5, 7):  # x, v_x, v_z, spin_y
        assert np.abs(num[:, col] - lig[:, col]).max() <= 1e-12 * np.abs(num[:, col]).max()


# ------------------------------------------------ a LIGGGHTS set-up phase in a sliding-rich state
def test_a_liggghts_set_up_kicks_sliding_contacts(relaxed_column):
    """What remains between the engines (docs/liggghts.md, "Run boundaries"): a LIGGGHTS run
    with a set-up phase (the first after an insertion, a removal or a restore) recomputes the
    forces at full-step velocities without the history update, and a sliding contact, its spring
    at the Coulomb limit to the last bit, then takes the sticking branch about half the time and
    gets its tangential damping uncapped for one half-step. Without a set-up the engines agree to
    round-off (2e-14 m/s here); after one set-up in a column of beads moving at up to 0.8 m/s and
    spinning at 50 rad/s (195 of 248 contacts sliding) the beads differ by 1.6e-3 m/s and 1.4
    rad/s one step later. If this starts to fail, LIGGGHTS's set-up has changed."""
    scene = relaxed_column.replace(bodies=with_random_motion(relaxed_column.bodies, seed=3, speed=0.3, spin=50.0))

    def one_step_after(backend: str, set_up: bool) -> tuple[np.ndarray, np.ndarray, int]:
        with make(backend, scene, dt=2e-6) as sim:
            sim.step(100)
            if set_up:
                sim.restore_state(sim.save_state())  # a restored LIGGGHTS run starts with a set-up
            sim.step(1)
            s = sim.snapshot()
            return s.velocities, s.angular_velocities, int(np.count_nonzero(s.contacts.sliding))

    vn, wn, sliding = one_step_after("numba", False)
    assert sliding > 100
    vl, wl, _ = one_step_after("liggghts", False)
    assert np.abs(vl - vn).max() < 1e-12 and np.abs(wl - wn).max() < 1e-9
    vs, ws, _ = one_step_after("liggghts", True)
    assert np.abs(vs - vn).max() > 1e-4 and np.abs(ws - wn).max() > 0.1
