"""Bed height, packing fraction and stress state of a packing in the column.

Definitions (the choices SPEC leaves open, stated once):

- Bead volume in a horizontal slab is computed exactly by slicing each sphere.
- The **bed height** is the equal-volume surface: ``H_bed = z_ref + V(z > z_ref) / (phi_ref A)``,
  where ``A`` is the column cross-section, ``z_ref`` lies three bead diameters below the top of
  the highest bead and ``phi_ref`` is the solid fraction of the three bead diameters below
  ``z_ref``. A rough surface then counts as the flat bed of the same volume.
- The **packing fraction** is the total bead volume divided by the column volume below ``H_bed``
  minus the intruder's volume below it (consistent with the equal-volume surface: a rough top
  layer neither raises nor lowers it).
- The **bulk packing fraction** uses the slab from one bead diameter above the intruder's top
  (or above the floor)
  to two bead diameters below ``H_bed`` (NaN if that slab is thinner than one bead diameter).
- A bed of fewer than six bead layers has no reference slab; its height is the top of its
  highest bead.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..snapshot import Snapshot


def slab_volume(z: np.ndarray, r: np.ndarray, z0: float, z1: float) -> float:
    """Total volume of the spheres (centre heights ``z``, radii ``r``) between ``z0`` and ``z1``."""
    a = np.clip(z0 - z, -r, r)
    b = np.clip(z1 - z, -r, r)
    return float(np.sum(np.pi * (r * r * (b - a) - (b ** 3 - a ** 3) / 3.0)))


def bed_height(snap: Snapshot, column_radius: float) -> float:
    """Equal-volume bed surface height in m (module docstring); 0 without beads."""
    beads = snap.kind_mask("bead")
    z, r = snap.positions[beads, 2], snap.radii[beads]
    if z.size == 0:
        return 0.0
    d = 2.0 * float(r.max())
    area = math.pi * column_radius ** 2
    top = float(np.max(z + r))
    z_ref = max(top - 3.0 * d, 0.0)
    lo = max(z_ref - 3.0 * d, 0.0)
    if z_ref <= lo:
        # Fewer than six bead layers: no reference slab, the top of the highest bead is used.
        return top
    phi_ref = _fraction(snap, column_radius, lo, z_ref)
    if phi_ref <= 0.0:
        return z_ref
    return z_ref + slab_volume(z, r, z_ref, top + d) / (phi_ref * area)


def _intruder_volume(snap: Snapshot, z0: float, z1: float) -> float:
    m = snap.kind_mask("intruder")
    return slab_volume(snap.positions[m, 2], snap.radii[m], z0, z1)


def _fraction(snap: Snapshot, column_radius: float, z0: float, z1: float) -> float:
    """Bead solid fraction of the column between z0 and z1 (intruder volume excluded)."""
    beads = snap.kind_mask("bead")
    space = math.pi * column_radius ** 2 * (z1 - z0) - _intruder_volume(snap, z0, z1)
    if space <= 0.0:
        return float("nan")
    return slab_volume(snap.positions[beads, 2], snap.radii[beads], z0, z1) / space


@dataclass(frozen=True)
class PackingReport:
    """Geometry of a packing (SI).

    Attributes
    ----------
    n_beads : int
    bed_height : float
        Equal-volume surface height in m.
    packing_fraction : float
        Over the bed below ``bed_height``.
    bulk_packing_fraction : float
        Over the slab above the intruder and below the surface layer (NaN if too thin).
    """

    n_beads: int
    bed_height: float
    packing_fraction: float
    bulk_packing_fraction: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def packing_report(snap: Snapshot, column_radius: float) -> PackingReport:
    """Bed height and packing fractions of a snapshot (definitions in the module docstring)."""
    n = int(np.sum(snap.kind_mask("bead")))
    h = bed_height(snap, column_radius)
    beads = snap.kind_mask("bead")
    space = math.pi * column_radius ** 2 * h - _intruder_volume(snap, 0.0, h)
    volume = float(np.sum(4.0 / 3.0 * np.pi * snap.radii[beads] ** 3))
    phi = volume / space if h > 0 and space > 0 else float("nan")
    d = 2.0 * float(snap.radii[snap.kind_mask("bead")].max()) if n else 0.0
    intr = snap.kind_mask("intruder")
    top_i = float(np.max(snap.positions[intr, 2] + snap.radii[intr])) if intr.any() else 0.0
    z0, z1 = max(top_i, 0.0) + d, h - 2.0 * d
    bulk = _fraction(snap, column_radius, z0, z1) if n and z1 - z0 >= d else float("nan")
    return PackingReport(n, h, phi, bulk)


def stress_state(snap: Snapshot, floor: str = "floor", side: str = "side",
                 intruder: str = "intruder", external_load: float = 0.0) -> dict[str, float]:
    """How the packing's weight is carried (N; vertical components, positive = downward load).

    Returns
    -------
    dict
        ``weight`` (beads plus intruder), ``floor_load`` (all bodies on the floor),
        ``intruder_floor_load`` (intruder on the floor), ``side_wall_load`` (bodies on the side
        wall, downward positive: Janssen support), ``beads_on_intruder`` (downward force of the
        beads on the intruder) and ``balance_error`` (``(floor + side - weight) / weight``).
    """
    g = float(np.linalg.norm(snap.gravity))
    weight = float(np.sum(snap.masses)) * g
    fl = snap.wall_index(floor)
    sd = snap.wall_index(side)
    floor_load = -float(snap.wall_forces[fl, 2])
    side_load = -float(snap.wall_forces[sd, 2])
    ii = snap.index_of(intruder)
    wc = snap.wall_contacts
    sel = (wc.i == ii) & (wc.j == fl)
    # Wall contacts store the (upward) force of the floor on the body: the load, downward positive.
    intruder_floor = float(np.sum(wc.total_force[sel, 2])) if sel.any() else 0.0
    c = snap.contacts
    on_i = float(np.sum(c.total_force[c.i == ii, 2])) - float(np.sum(c.total_force[c.j == ii, 2]))
    return {"weight": weight, "floor_load": floor_load, "intruder_floor_load": intruder_floor,
            "side_wall_load": side_load, "beads_on_intruder": -on_i, "external_load": float(external_load),
            "balance_error": ((floor_load + side_load - weight - external_load) / weight if weight > 0
                              else float("nan"))}
