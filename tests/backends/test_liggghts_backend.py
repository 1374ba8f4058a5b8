"""The LIGGGHTS backend against closed-form values and its own contracts (needs the binary)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granfail import Bodies, ConfigError, ExternalForce, SimulatorOptions, Sphere, physics as P
from granfail.backends.liggghts import LiggghtsConfig, LiggghtsCrashError, LiggghtsError, LiggghtsSimulator
from tests.backends.liggghts_helpers import HAVE_MPIRUN, R, make, needs_liggghts, small_column, sphere_on_floor

pytestmark = needs_liggghts

Y_GLASS, NU_GLASS, Y_STEEL, NU_STEEL = 1e8, 0.2, 2e9, 0.3


def _lig(scene, dt, **config):
    return LiggghtsSimulator(scene, SimulatorOptions(dt=dt, stability="warn"), config=LiggghtsConfig(**config))


def test_bead_resting_on_floor_matches_hertz():
    with make("liggghts", sphere_on_floor(), dt=1e-6) as sim:
        sim.step(100_000)
        snap = sim.snapshot()
    weight = snap.masses[0] * 9.81
    assert snap.masses[0] == pytest.approx(P.sphere_mass(R, 2500.0), rel=1e-14)
    y = P.effective_youngs_modulus(Y_GLASS, NU_GLASS, Y_STEEL, NU_STEEL)
    assert len(snap.wall_contacts) == 1 and snap.wall_contacts.j[0] == 0
    assert snap.wall_contacts.overlap[0] == pytest.approx(P.hertz_static_overlap(y, R, weight), rel=1e-6)
    assert snap.wall_forces[0, 2] == pytest.approx(-weight, rel=1e-9)
    assert snap.wall_contacts.normal_force[0, 2] == pytest.approx(weight, rel=1e-9)


def _hertz_wall_rebound(e: float, speed: float) -> float:
    """Rebound speed of a bead hitting the floor head-on, from the SPEC's force law (scipy ODE)."""
    y = P.effective_youngs_modulus(Y_GLASS, NU_GLASS, Y_STEEL, NU_STEEL)
    m = P.sphere_mass(R, 2500.0)
    beta = P.damping_beta(e)

    def rhs(t, s):
        dn, v = s  # overlap and approach speed
        if dn <= 0.0:
            return [v, 0.0]
        # elastic repulsion plus damping against the approach (LIGGGHTS does not clip F_n at 0)
        f = P.hertz_normal_force(y, R, dn) + P.normal_damping_coefficient(beta, y, R, m, dn) * v
        return [v, -f / m]

    def leave(t, s):
        return s[0] + 1e-15

    leave.terminal, leave.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1.0), [1e-15, speed], events=leave, rtol=1e-12, atol=1e-18, max_step=1e-7)
    return -float(sol.y_events[0][0][1])


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_wall_impact_rebound_matches_the_force_law(e):
    speed = 0.5
    scene = sphere_on_floor(z=R + 1e-5, velocity=(0.0, 0.0, -speed), gravity=(0.0, 0.0, 0.0), restitution=e)
    with make("liggghts", scene, dt=1e-8) as sim:
        sim.step(1_000 + 40_000)  # 20 ns approach, then well past the contact (about 200 us)
        snap = sim.snapshot()
    assert len(snap.wall_contacts) == 0
    assert snap.velocities[0, 2] == pytest.approx(_hertz_wall_rebound(e, speed), rel=1e-3)


@pytest.fixture(scope="module")
def packed():
    """A small softened column, settled for 0.2 s by LIGGGHTS (beads in contact)."""
    scene, _ = small_column(height=1.1, velocity_scale=0.05)
    with make("liggghts", scene, dt=2e-5) as sim:
        sim.step(10_000)
        return sim.current_scene()


def test_snapshot_does_not_change_the_run(packed):
    scene = packed
    with make("liggghts", scene, dt=2e-5) as a, make("liggghts", scene, dt=2e-5) as b:
        a.step(300)
        a.step(300)
        b.step(300)
        b.snapshot()
        b.current_scene()
        b.step(300)
        sa, sb = a.snapshot(), b.snapshot()
    assert len(sa.contacts) > 50
    assert np.array_equal(sa.positions, sb.positions)
    assert np.array_equal(sa.angular_velocities, sb.angular_velocities)
    assert np.array_equal(sa.contacts.tangential_force, sb.contacts.tangential_force)


def test_pair_contacts_are_consistent_with_the_geometry(packed):
    with make("liggghts", packed, dt=2e-5) as sim:
        sim.step(100)
        snap = sim.snapshot()
    c = snap.contacts
    assert len(c) > 100 and np.all(c.i < c.j)
    d = np.linalg.norm(snap.positions[c.i] - snap.positions[c.j], axis=1)
    assert np.allclose(c.overlap, snap.radii[c.i] + snap.radii[c.j] - d, rtol=0, atol=1e-15)
    n = (snap.positions[c.i] - snap.positions[c.j]) / d[:, None]   # from j to i
    fn = np.einsum("ij,ij->i", c.normal_force, n)
    # repulsive on i, except where the damping outweighs the spring at the end of a contact
    # (SPEC section 2 and LIGGGHTS both let it pull: limit_damping is off), which only a pair
    # moving apart can do
    v_apart = np.einsum("ij,ij->i", snap.velocities[c.i] - snap.velocities[c.j], n)
    assert np.mean(fn > 0) > 0.95 and np.all(v_apart[fn <= 0] > 0)
    assert np.allclose(np.einsum("ij,ij->i", c.tangential_force, n), 0.0,
                       atol=1e-9 * np.abs(c.normal_force).max())
    mu = 0.40
    beads = (snap.kinds[c.i] == 0) & (snap.kinds[c.j] == 0)
    ratio = c.tangential_magnitude[beads] / c.normal_magnitude[beads]
    assert np.all(ratio[c.sliding[beads]] >= mu * (1 - 1e-9))
    assert np.all(ratio[~c.sliding[beads]] < mu)


def test_a_save_changes_nothing_and_a_restore_continues_as_after_a_set_up(packed):
    with make("liggghts", packed, dt=2e-5) as sim:
        sim.step(1200)
        plain = sim.snapshot()
    with make("liggghts", packed, dt=2e-5) as sim:
        sim.step(800)
        state = sim.save_state()
        assert len(state["history_i"]) > 50 and np.abs(state["history_shear"]).max() > 0
        sim.step(400)
        saved = sim.snapshot()
        # the same run with a set-up at step 800 (what any change of the system causes)
        sim.restore_state(state)
        assert sim.step_count == 800 and sim.time == pytest.approx(800 * 2e-5, rel=1e-15)
        sim.step(400)
        restored = sim.snapshot()
    with make("liggghts", packed, dt=2e-5) as sim:
        sim.step(800)
        sim._changed()  # a set-up at step 800 and nothing else
        sim.step(400)
        set_up = sim.snapshot()
    # a save is free: the run goes on bit for bit as if none had been taken
    assert np.array_equal(saved.positions, plain.positions) and np.array_equal(saved.velocities, plain.velocities)
    # a restore continues bit for bit as the saved run would after a set-up at that step
    assert np.array_equal(restored.positions, set_up.positions)
    assert np.array_equal(restored.velocities, set_up.velocities)
    # and a set-up moves the run (the reason saves no longer cause one)
    assert not np.array_equal(set_up.velocities, plain.velocities)


def test_foreign_state_restores_bodies_and_warns_about_history():
    scene = sphere_on_floor(z=0.01, velocity=(0.1, 0.0, 0.0), spin=(0.0, 5.0, 0.0))
    with make("liggghts", scene, dt=1e-6) as sim:
        foreign = {"positions": [[0.0, 0.0, 0.02]], "velocities": [[0.0, 0.3, 0.0]],
                   "angular_velocities": [[1.0, 2.0, 3.0]], "radii": [R], "materials": ["glass"],
                   "kinds": [0], "names": {"bead": 0}, "time": 0.5, "step": 500_000}
        with pytest.warns(RuntimeWarning, match="contact histories start from zero"):
            sim.restore_state(foreign)
        snap = sim.snapshot()
        assert sim.step_count == 500_000 and snap.time == pytest.approx(0.5)
        assert snap.positions[0].tolist() == [0.0, 0.0, 0.02]
        assert snap.angular_velocities[0].tolist() == [1.0, 2.0, 3.0]
        with pytest.raises(ConfigError, match="'radii'"):
            sim.restore_state({k: v for k, v in foreign.items() if k != "radii"})


def test_add_remove_bodies_and_ramp_force():
    scene = sphere_on_floor(z=R)
    with make("liggghts", scene, dt=1e-6) as sim:
        new = Bodies.from_spheres([Sphere((0.0, 0.0, 0.30), R, "glass", name="high"),   # outside the box
                                   Sphere((0.01, 0.0, 0.05), R, "glass")])
        assert sim.add_bodies(new).tolist() == [1, 2]
        sim.set_external_force(ExternalForce("high", (0.0, 0.0, 0.0), (0.0, 0.0, 2.0), start_time=sim.time))
        sim.step(1000)
        snap = sim.snapshot()
        assert snap.external_forces[1].tolist() == pytest.approx([0.0, 0.0, 2.0 * 1e-3], rel=1e-12)
        # dz = -g t^2/2 + (r/m) t^3/6 for the ramped bead
        m = snap.masses[1]
        t = 1e-3
        assert snap.positions[1, 2] - 0.30 == pytest.approx(-9.81 * t * t / 2 + 2.0 / m * t ** 3 / 6, rel=1e-4)
        sim.remove_bodies(np.array([0]))
        assert sim.n_bodies == 2 and sim.snapshot().names == {"high": 0}
        sim.set_external_force(ExternalForce("high", (0.0, 0.0, 5.0)))  # re-issued: replaces the ramp
        assert sim.snapshot().external_forces[0].tolist() == [0.0, 0.0, 5.0]
        with pytest.raises(ConfigError, match="no body has that name"):
            sim.set_external_force(ExternalForce("bead"))
        with pytest.raises(ConfigError, match="outside wall 'floor'"):
            sim.add_bodies(Bodies.from_spheres([Sphere((0.0, 0.0, -0.01), R, "glass")]))
        with pytest.raises(ConfigError, match="index 5 is outside"):
            sim.remove_bodies(np.array([5]))
        assert sim.current_scene().n_bodies == 2


def test_liggghts_error_is_surfaced_verbatim_with_the_input_line():
    with make("liggghts", sphere_on_floor(), dt=1e-6) as sim:
        state = sim.save_state()
        # a restart whose version header is intact and whose next header flag is invalid
        good = bytes(state["restart"])
        head = 8 + int(np.frombuffer(good[4:8], np.int32)[0])
        state["restart"] = np.frombuffer(good[:head] + np.int32(9999).tobytes() + bytes(64), np.uint8)
        with pytest.raises(LiggghtsError) as info:
            sim.restore_state(state)
    err = info.value
    assert err.message.startswith("ERROR")
    assert err.message in str(err)
    assert err.input_line.startswith("read_restart restore_")
    assert err.input_line in str(err)
    # bytes that are not a restart file at all are refused before LIGGGHTS sees them (LIGGGHTS
    # 3.8 loops for ever on a file of zeros)
    with make("liggghts", sphere_on_floor(), dt=1e-6) as sim:
        state = sim.save_state()
        state["restart"] = np.zeros(64, np.uint8)
        with pytest.raises(ConfigError, match="is not a LIGGGHTS restart file"):
            sim.restore_state(state)
        sim.step(10)  # and the simulator is untouched
    # the process-level path, for a command LIGGGHTS does not know
    with make("liggghts", sphere_on_floor(), dt=1e-6) as sim:
        with pytest.raises(LiggghtsError, match=r"ERROR: Unknown command: bogus_command 1") as info:
            sim.process.execute(["run 10", "bogus_command 1", "run 10"])
        assert info.value.input_line == "bogus_command 1"
        with pytest.raises(LiggghtsCrashError, match="no longer running"):
            sim.step(1)


def test_crash_mid_run_keeps_the_frames_dumped_so_far():
    scene, _ = small_column(height=1.1)
    sim = _lig(scene, 2e-5, dump_every=100)
    try:
        def killer() -> None:
            while len(sim.trajectory()) < 3:
                time.sleep(0.05)
            sim.process._proc.kill()  # a crash from outside (segfault, OOM killer)

        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        with pytest.raises(LiggghtsCrashError, match="ended unexpectedly") as info:
            sim.step(10_000_000)
        thread.join(10)
        frames = info.value.frames
        assert len(frames) >= 3
        assert [f.step for f in frames[:3]] == [0, 100, 200]
        assert frames[2].time == pytest.approx(200 * 2e-5)
        assert frames[2].n_bodies == scene.n_bodies and frames[2].names == {"intruder": 0}
        assert len(sim.trajectory()) >= len(frames)
    finally:
        sim.close()


def test_workdir_is_removed_on_close_unless_kept(tmp_path):
    sim = _lig(sphere_on_floor(), 1e-6, workdir=str(tmp_path))
    kept = _lig(sphere_on_floor(), 1e-6, workdir=str(tmp_path), keep_workdir=True)
    sim.step(10)
    kept.step(10)
    sim.close()
    kept.close()
    assert not sim.workdir.exists()
    assert (kept.workdir / "input.liggghts").read_text().count("run 10") == 1
    sim.close()  # closing twice is harmless


@pytest.mark.skipif(not HAVE_MPIRUN, reason="mpirun not on PATH")
def test_two_ranks_give_the_same_step_zero_forces(packed):
    with _lig(packed, 2e-5, ranks=2) as two:
        assert two.ranks == 2
        with _lig(packed, 2e-5, ranks=1) as single:
            a, b = single.snapshot(), two.snapshot()
    assert len(a.contacts) == len(b.contacts) > 100
    order_a = np.lexsort((a.contacts.j, a.contacts.i))
    order_b = np.lexsort((b.contacts.j, b.contacts.i))
    assert np.array_equal(a.contacts.i[order_a], b.contacts.i[order_b])
    assert np.allclose(a.contacts.normal_force[order_a], b.contacts.normal_force[order_b], rtol=1e-12, atol=0)
    assert np.allclose(a.wall_forces, b.wall_forces, rtol=1e-12, atol=1e-15)
    two.close()


def test_a_material_listed_first_but_unused_does_not_stop_liggghts():
    """LIGGGHTS refuses a run whose smallest atom or wall type is not 1; the backend numbers the
    materials in use first, so the order of ``scene.materials`` does not matter."""
    from granfail import Material, PairProperties

    scene = sphere_on_floor(velocity=(0.2, 0.0, -0.3))
    scene = scene.replace(materials=[Material("rubber", 1e7, 0.45, 1100.0), *scene.materials.values()],
                          pairs={**scene.pairs, ("glass", "rubber"): PairProperties(0.9, 0.5)})
    with make("liggghts", scene, dt=1e-6) as sim:
        sim.step(2_000)
        got = sim.snapshot(contacts=False)
    with make("liggghts", sphere_on_floor(velocity=(0.2, 0.0, -0.3)), dt=1e-6) as sim:
        sim.step(2_000)
        ref = sim.snapshot(contacts=False)
    assert np.array_equal(got.positions, ref.positions) and np.array_equal(got.velocities, ref.velocities)


def test_a_simulator_left_unclosed_stops_its_program_when_dropped():
    # the process's failure hook once held the simulator, and the finalizer holds the process:
    # an unclosed simulator and its LIGGGHTS program then lived until the interpreter exited
    import gc
    import weakref

    sim = make("liggghts", sphere_on_floor(), dt=1e-6)
    sim.step(10)
    proc, workdir, alive = sim.process, sim.workdir, weakref.ref(sim)
    assert proc.alive and workdir.exists()
    del sim
    gc.collect()
    assert alive() is None
    assert not proc.alive and not workdir.exists()
