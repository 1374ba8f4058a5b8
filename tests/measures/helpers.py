"""Hand-built snapshots for the measures tests."""

from __future__ import annotations

import numpy as np

from granfail.snapshot import KIND_BEAD, KIND_INTRUDER, ContactSet, Snapshot


def contacts(i, j, fn, ft, overlap=None, sliding=None) -> ContactSet:
    i = np.asarray(i, np.int64)
    m = i.size
    return ContactSet(i, np.asarray(j, np.int64), np.asarray(fn, float).reshape(m, 3),
                      np.asarray(ft, float).reshape(m, 3),
                      np.zeros(m) if overlap is None else np.asarray(overlap, float),
                      np.zeros(m, bool) if sliding is None else np.asarray(sliding, bool))


def snapshot(positions, radii, kinds, *, masses=None, velocities=None, pair=None, wall=None,
             wall_forces=None, time=0.0) -> Snapshot:
    positions = np.asarray(positions, float)
    n = len(positions)
    radii = np.asarray(radii, float)
    return Snapshot(
        time=time, step=0, positions=positions,
        velocities=np.zeros((n, 3)) if velocities is None else np.asarray(velocities, float),
        angular_velocities=np.zeros((n, 3)), radii=radii,
        masses=(2500.0 * 4 / 3 * np.pi * radii ** 3) if masses is None else np.asarray(masses, float),
        kinds=np.asarray(kinds, np.int8), names={"intruder": int(np.flatnonzero(np.asarray(kinds) == KIND_INTRUDER)[0])},
        contacts=pair if pair is not None else ContactSet.empty(),
        wall_contacts=wall if wall is not None else ContactSet.empty(),
        wall_names=("floor", "side"),
        wall_forces=np.zeros((2, 3)) if wall_forces is None else np.asarray(wall_forces, float),
        external_forces=np.zeros((n, 3)))


B, I = KIND_BEAD, KIND_INTRUDER
