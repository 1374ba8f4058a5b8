"""Save/restore, snapshots and seeds: reproducibility to the last bit."""

from __future__ import annotations

import numpy as np
import pytest

from granfail import ExternalForce, scenes
from tests.helpers import R, make, small_column, soft_dt


def _scene():
    return small_column(n_side=4, layers=3)


def test_save_restore_continues_bit_for_bit(backend):
    sim = make(backend, _scene(), dt=soft_dt())
    sim.step(1500)
    state = sim.save_state()
    sim.step(2500)
    reference = sim.snapshot()
    other = make(backend, _scene(), dt=soft_dt())
    other.restore_state(state)
    assert other.step_count == 1500
    other.step(2500)
    again = other.snapshot()
    if backend == "liggghts":
        # a restart holds no forces: a restored LIGGGHTS run starts with a set-up and continues
        # as the saved run would after one (docs/liggghts.md, "Run boundaries"), the same way in
        # a new simulator as in the saved one restored in place
        sim.restore_state(state)
        sim.step(2500)
        reference = sim.snapshot()
    np.testing.assert_array_equal(reference.positions, again.positions)
    np.testing.assert_array_equal(reference.velocities, again.velocities)
    np.testing.assert_array_equal(reference.angular_velocities, again.angular_velocities)
    np.testing.assert_array_equal(reference.contacts.tangential_force, again.contacts.tangential_force)


def test_snapshots_do_not_change_the_trajectory(backend):
    a = make(backend, _scene(), dt=soft_dt())
    a.step(3000)
    b = make(backend, _scene(), dt=soft_dt())
    for _ in range(30):
        b.step(100)
        b.snapshot()
    np.testing.assert_array_equal(a.snapshot().positions, b.snapshot().positions)


def test_same_seed_same_run_and_thread_count_does_not_matter():
    # Two threads split the bodies into two chunks; the pairs that cross between them are added
    # at their place in pair order: the same sums in the same order as one thread, so
    # trajectories and every stored contact result agree to the last bit.
    finals = []
    for seed, threads in ((3, 1), (3, 2), (4, 1)):
        sim = make("numba", small_column(n_side=4, layers=3, seed=seed), dt=soft_dt(), threads=threads)
        sim.step(2000)
        finals.append(sim.snapshot())
        if threads == 2:
            crossing = sim._chunks[2]  # pairs computed ahead because they cross the chunks
            assert len(crossing) > 0 and np.any(sim.pdelta[crossing] > 0)
    a, b = finals[0], finals[1]
    assert len(a.contacts) > 20 and len(a.wall_contacts) > 10
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    for name in ("normal_force", "tangential_force", "overlap", "sliding"):
        np.testing.assert_array_equal(getattr(a.contacts, name), getattr(b.contacts, name))
        np.testing.assert_array_equal(getattr(a.wall_contacts, name), getattr(b.wall_contacts, name))
    np.testing.assert_array_equal(a.wall_forces, b.wall_forces)
    assert not np.array_equal(a.positions, finals[2].positions)


def test_any_number_of_chunks_gives_the_one_thread_result():
    # Machines with more cores split the bodies into more chunks (more crossing pairs); force the
    # splits of 3 and 5 chunks here and compare with one chunk, to the last bit.
    finals = []
    for chunks in (1, 3, 5):
        sim = make("numba", small_column(n_side=4, layers=3, seed=5), dt=soft_dt(), threads=1)
        crossing = 0
        for _ in range(4):
            sim._split_between_threads(chunks)
            crossing += int(np.sum(sim.pdelta[sim._chunks[2]] > 0))  # touching crossing pairs
            sim.step(500)  # a rebuild inside re-splits for one thread; split again every block
        finals.append(sim.snapshot())
        assert (crossing > 0) == (chunks > 1)
    for other in finals[1:]:
        np.testing.assert_array_equal(finals[0].positions, other.positions)
        np.testing.assert_array_equal(finals[0].contacts.tangential_force, other.contacts.tangential_force)


def test_partition_covers_every_body_and_pair_once():
    from granfail.backends.numba import neighbours, stores

    sim = make("numba", small_column(n_side=4, layers=3, seed=5), dt=soft_dt(), threads=1)
    n, pi, pj = sim.n_bodies, sim.pi, sim.pj
    for chunks in (1, 2, 3, 7, n + 3):
        body, pair, cross, off, recv, cross_chunk, lanes, cross_blocks, events = neighbours.partition(pi, pj, n, chunks)
        assert body[0] == 0 and body[-1] == n and np.all(np.diff(body) >= 0)
        assert pair[0] == 0 and pair[-1] == len(pi) and np.all(np.diff(pair) >= 0)
        owner = np.searchsorted(body, np.arange(n), side="right") - 1
        for t in range(chunks):  # a chunk's pairs are those whose first body it owns
            assert np.all(owner[pi[pair[t]:pair[t + 1]]] == t)
        assert set(cross) == set(np.flatnonzero(owner[pi] != owner[pj]))
        assert np.all(owner[pj[cross]] > owner[pi[cross]])
        for k in range(n):  # body k receives exactly its crossing pairs, in pair order
            got = recv[off[k]:off[k + 1]]
            assert np.all(pj[got] == k) and np.all(np.diff(got) > 0)
        assert off[-1] == len(cross)
        # the crossing pairs are shared out evenly between the chunks to be computed ahead
        assert cross_chunk[0] == 0 and cross_chunk[-1] == len(cross)
        assert np.all(np.diff(cross_chunk) >= 0) and np.ptp(np.diff(cross_chunk)) <= 1
        assert lanes.shape[0] == cross_blocks.shape[0] == events.shape[0] == chunks


def test_pair_store_round_trip_and_crossing_marks():
    # The kernels keep each pair's constants and history in blocks of lanes; what goes in comes
    # out unchanged, and only the pairs computed ahead are marked as not computed in the walk.
    from granfail.backends.numba import neighbours, stores

    # (a fixed skin: a tuned one lists fewer pairs, how many depending on timing)
    sim = make("numba", small_column(n_side=4, layers=3, seed=5), dt=soft_dt(), threads=1, skin=0.2 * R)
    sim.step(300)
    npairs = len(sim.pi)
    assert npairs > stores.BATCH  # several blocks, the last one partly filled
    rng = np.random.default_rng(0)
    xi, delta = rng.normal(size=(npairs, 3)), rng.random(npairs)
    store = stores.pair_store(sim.pi, sim.pj, sim.rad, sim.mass, sim.mat, sim._coef, sim._mu, xi, delta)
    assert store.shape == (-(-npairs // stores.BATCH), stores.PAIR_FIELDS * stores.BATCH)
    back_xi, back_delta = stores.unpack_history(store, npairs)
    np.testing.assert_array_equal(back_xi, xi)
    np.testing.assert_array_equal(back_delta, delta)
    # each constant as NumPy computes it from the bodies, to the bit
    field = store.reshape(-1, stores.PAIR_FIELDS, stores.BATCH).transpose(1, 0, 2).reshape(stores.PAIR_FIELDS, -1)
    ri, rj, mi, mj = sim.rad[sim.pi], sim.rad[sim.pj], sim.mass[sim.pi], sim.mass[sim.pj]
    mats = (sim.mat[sim.pi], sim.mat[sim.pj])
    expected = {stores.P_RADSUM: ri + rj, stores.P_REFF: ri * rj / (ri + rj), stores.P_MEFF: mi * mj / (mi + mj),
                stores.P_C0: sim._coef[mats][:, 0], stores.P_C1: sim._coef[mats][:, 1],
                stores.P_C2: sim._coef[mats][:, 2], stores.P_C3: sim._coef[mats][:, 3], stores.P_MU: sim._mu[mats],
                stores.P_RI: ri, stores.P_RJ: rj, stores.P_INV_RMIN: 1.0 / np.minimum(ri, rj),
                stores.P_OWN: np.ones(npairs)}
    for f, values in expected.items():
        np.testing.assert_array_equal(field[f, :npairs], values)
    assert not field[:, npairs:].any()  # the padding of the last block
    cross = neighbours.partition(sim.pi, sim.pj, sim.n_bodies, 3)[2]
    stores.mark_own_pairs(store, cross)
    own = store.reshape(-1, stores.PAIR_FIELDS, stores.BATCH)[:, stores.P_OWN, :].ravel()[:npairs]
    assert len(cross) > 0
    assert np.array_equal(np.flatnonzero(own == 0.0), cross)


def test_add_and_remove_bodies_keep_history_and_names():
    scene, geom = scenes.pullout_column(youngs_scale=1e-3)
    beads = scenes.lattice_beads(scene, geom, 0.05, seed=1)
    sim = make("numba", scene, dt=soft_dt(1e7), impact_velocity=1.0)
    idx = sim.add_bodies(beads)
    assert list(idx) == list(range(1, 1 + len(beads)))
    sim.step(2000)
    snap = sim.snapshot()
    assert snap.index_of("intruder") == 0
    top = np.argsort(snap.positions[:, 2])[-5:]
    sim.remove_bodies(top)
    assert sim.n_bodies == snap.n_bodies - 5
    assert sim.snapshot().index_of("intruder") == 0
    m = scene.body_mass("intruder")
    sim.set_external_force(ExternalForce("intruder", constant=(0, 0, m * 9.81), rate=(0, 0, 1.0),
                                         start_time=sim.time))
    t0 = sim.time
    sim.step(100)
    assert sim.snapshot().external_forces[0, 2] == pytest.approx(m * 9.81 + 1.0 * (sim.time - t0), rel=1e-12)


def test_reapplying_the_same_external_force_changes_nothing():
    scene, geom = scenes.pullout_column(youngs_scale=1e-3)
    scene = scene.with_bodies(scenes.lattice_beads(scene, geom, 0.05, seed=1))
    m = scene.body_mass("intruder")
    force = ExternalForce("intruder", constant=(0, 0, m * 9.81), rate=(0, 0, 2.0), start_time=0.0)
    runs = []
    for reapply in (False, True):
        sim = make("numba", scene, dt=soft_dt(1e7), impact_velocity=1.0)
        sim.set_external_force(force)
        sim.step(500)
        if reapply:
            sim.restore_state(sim.save_state())
            sim.set_external_force(force)
        sim.step(500)
        runs.append(sim.snapshot().positions)
    np.testing.assert_array_equal(runs[0], runs[1])


def test_blow_up_error_pickles():
    import pickle

    from granfail import NumericalBlowUpError

    err = NumericalBlowUpError("boom", step=3, body=1, quantity="overlap", value=0.3, state={"step": 2})
    again = pickle.loads(pickle.dumps(err))
    assert (str(again), again.step, again.body, again.quantity, again.state) == ("boom", 3, 1, "overlap", {"step": 2})
