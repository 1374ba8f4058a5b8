"""Angle-averaged (r, z) maps of the inter-particle contact forces (SPEC section 5).

Choices (stated once):

- Only bead-bead contacts enter ("inter-particle" forces); bead-intruder and wall contacts do not.
- A contact sits at its contact point, ``x_i + (r_i - overlap / 2) n`` on the line of centres.
- Its normal and tangential forces are split into the radial component (along the horizontal
  unit vector from the column axis to the contact point) and the vertical component. A contact
  exerts equal and opposite forces on its two beads, so the maps hold the **magnitudes** of the
  components, which do not depend on which bead is looked at.
- Each cell holds the mean over the contacts whose point falls in it (NaN for empty cells), and
  the contact count; the angle average is implicit in binning by ``r`` only.
- ``r`` and ``z`` edges are given in units of ``D_i`` (the caller's length scale).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..snapshot import Snapshot


@dataclass(frozen=True, eq=False)
class ForceMaps:
    """Mean force components (N) per (r, z) cell; arrays of shape ``(len(r_edges)-1, len(z_edges)-1)``."""

    r_edges: np.ndarray
    z_edges: np.ndarray
    count: np.ndarray
    normal_r: np.ndarray
    normal_z: np.ndarray
    tangential_r: np.ndarray
    tangential_z: np.ndarray

    def as_dict(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in ("r_edges", "z_edges", "count", "normal_r", "normal_z",
                                               "tangential_r", "tangential_z")}


def default_edges(column_radius: float, height: float, length_scale: float, cell: float = 0.1
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Edges of a grid of square cells of side ``cell`` (in ``D_i``) covering the column."""
    r_max = column_radius / length_scale
    z_max = height / length_scale
    return (np.linspace(0.0, r_max, max(int(np.ceil(r_max / cell)), 1) + 1),
            np.linspace(0.0, z_max, max(int(np.ceil(z_max / cell)), 1) + 1))


def force_maps(snap: Snapshot, r_edges: np.ndarray, z_edges: np.ndarray, length_scale: float) -> ForceMaps:
    """Maps of the bead-bead contact forces of one snapshot (module docstring for the rules)."""
    r_edges = np.asarray(r_edges, float)
    z_edges = np.asarray(z_edges, float)
    shape = (r_edges.size - 1, z_edges.size - 1)
    beads = snap.kind_mask("bead")
    c = snap.contacts
    keep = beads[c.i] & beads[c.j]
    i, j = c.i[keep], c.j[keep]
    d = snap.positions[j] - snap.positions[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / np.maximum(dist, 1e-300)[:, None]
    point = snap.positions[i] + n * (snap.radii[i] - 0.5 * c.overlap[keep])[:, None]
    rho = np.hypot(point[:, 0], point[:, 1])
    # On the axis the radial direction is undefined; any horizontal unit vector will do there.
    e_r = np.where(rho[:, None] > 0, np.stack([point[:, 0], point[:, 1]], 1) / np.maximum(rho, 1e-300)[:, None],
                   np.array([1.0, 0.0]))
    fn, ft = c.normal_force[keep], c.tangential_force[keep]
    comps = {"normal_r": np.abs(np.einsum("ij,ij->i", fn[:, :2], e_r)), "normal_z": np.abs(fn[:, 2]),
             "tangential_r": np.abs(np.einsum("ij,ij->i", ft[:, :2], e_r)), "tangential_z": np.abs(ft[:, 2])}
    rr, zz = rho / length_scale, point[:, 2] / length_scale
    count, _, _ = np.histogram2d(rr, zz, bins=(r_edges, z_edges))
    out = {}
    for key, value in comps.items():
        total, _, _ = np.histogram2d(rr, zz, bins=(r_edges, z_edges), weights=value)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[key] = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    assert count.shape == shape
    return ForceMaps(r_edges, z_edges, count.astype(np.int64), **out)
