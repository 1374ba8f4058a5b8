"""The public dump reader on real LIGGGHTS dumps: the same contacts and forces as the backend's
own snapshot of that step."""

from __future__ import annotations

import numpy as np

from granfail.dump_snapshot import snapshot_from_dump
from tests.backends.liggghts_helpers import make, needs_liggghts, small_column

pytestmark = needs_liggghts


def test_reader_gives_the_backends_snapshot(tmp_path):
    scene, _ = small_column(height=1.0, velocity_scale=0.05)
    with make("liggghts", scene, dt=2e-5, backend_options={"config": {"workdir": str(tmp_path),
                                                                       "keep_workdir": True}}) as sim:
        sim.step(2000)
        own = sim.snapshot()
        step = sim.step_count
        workdir = sim.workdir
    atoms = next(workdir.glob(f"snap_atoms.{step}"))
    pairs = next(workdir.glob(f"snap_pairs.{step}"))
    snap = snapshot_from_dump(atoms, pairs, dt=2e-5, friction=None)
    assert snap.n_bodies == own.n_bodies and snap.step == own.step
    np.testing.assert_array_equal(snap.positions, own.positions)
    np.testing.assert_array_equal(snap.radii, own.radii)
    assert snap.index_of("intruder") == own.index_of("intruder")
    a = np.lexsort((own.contacts.j, own.contacts.i))
    b = np.lexsort((snap.contacts.j, snap.contacts.i))
    assert len(a) > 30  # beads still settling: enough contacts to compare
    np.testing.assert_array_equal(snap.contacts.i[b], own.contacts.i[a])
    np.testing.assert_array_equal(snap.contacts.j[b], own.contacts.j[a])
    np.testing.assert_array_equal(snap.contacts.normal_force[b], own.contacts.normal_force[a])
    np.testing.assert_array_equal(snap.contacts.tangential_force[b], own.contacts.tangential_force[a])
