"""When is a packing at rest? The relaxation criterion and its rattler escape.

A packing is at rest when the mean translational kinetic energy per bead falls below
``ke_threshold x m_b g d`` (bead weight times bead diameter, so the threshold means the same
for every bead size). A few loose beads ("rattlers", beads touching fewer than two bodies or
walls) can keep the mean above the threshold while the load-bearing packing has stopped; so the
same mean is also computed without them, and a packing whose non-rattler mean stays below the
threshold for ``rattler_wait`` seconds is accepted with the status
``"converged_excluding_rattlers"`` and its rattler count. If neither happens within
``max_time`` the phase ends with ``"not_converged"`` and a warning in the run's events.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..snapshot import Snapshot


@dataclass(frozen=True)
class RestCheck:
    """The relaxation measures of one snapshot."""

    ke_per_bead: float
    ke_per_bead_no_rattlers: float
    n_rattlers: int


def rest_check(snap: Snapshot) -> RestCheck:
    """Mean kinetic energy per bead, with and without rattlers (needs the snapshot's contacts)."""
    beads = snap.kind_mask("bead")
    n = int(beads.sum())
    if n == 0:
        return RestCheck(0.0, 0.0, 0)
    ke = 0.5 * snap.masses * np.einsum("ij,ij->i", snap.velocities, snap.velocities)
    touching = np.bincount(snap.contacts.i, minlength=snap.n_bodies) + \
        np.bincount(snap.contacts.j, minlength=snap.n_bodies) + \
        np.bincount(snap.wall_contacts.i, minlength=snap.n_bodies)
    rattlers = beads & (touching < 2)
    held = beads & ~rattlers
    return RestCheck(float(ke[beads].mean()), float(ke[held].mean()) if held.any() else 0.0, int(rattlers.sum()))
