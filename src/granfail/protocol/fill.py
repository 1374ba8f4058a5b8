"""Pouring beads into the column: how many, where, and what happens to beads above ``H``.

Rules (stated once, see docs/protocol.md):

- **How many.** ``fill.n_beads`` if set, else the number whose volume is ``fill.pour_fraction``
  of the column volume below ``H`` minus the intruder's volume. The default pour fraction
  (0.60) is above the packing a pour reaches (about 0.555), so the pour slightly overfills.
- **Where.** Each batch goes at uniformly random, non-overlapping positions in a cylindrical
  insertion region above the bed: radius ``R_c - r_b`` (the beads touch the wall at most),
  from ``H + insert_gap`` to ``H + insert_gap + insert_height``, at a downward speed
  ``insert_speed``. Positions that would overlap a body already present (or a bead of the same
  batch) are drawn again; a batch that does not fit after a bounded number of draws inserts
  what fitted and the remainder waits for the next batch.
- **How fast.** Batches every ``batch_interval`` s, holding the mass ``mass_flow_rate x
  batch_interval`` (the fractional remainder carries over, so the mean flow rate is exact).
- **Beads above ``H``.** After the poured beads have settled, every bead whose centre is above
  ``H`` is removed (a scraper level with the rim); the bed then relaxes again.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..scene import Bodies
from ..snapshot import KIND_BEAD

#: Draws per wanted bead before a batch gives up on the rest.
MAX_DRAWS_PER_BEAD = 60


def target_count(column_radius: float, height: float, bead_radius: float, intruder_radius: float,
                 pour_fraction: float) -> int:
    """Number of beads whose volume is ``pour_fraction`` of the free column volume below ``height``."""
    space = math.pi * column_radius ** 2 * height - 4.0 / 3.0 * math.pi * intruder_radius ** 3
    return int(round(pour_fraction * space / (4.0 / 3.0 * math.pi * bead_radius ** 3)))


def insertion_positions(rng: np.random.Generator, n: int, *, existing: np.ndarray, existing_radii: np.ndarray,
                        bead_radius: float, region_radius: float, z_low: float, z_high: float) -> np.ndarray:
    """Up to ``n`` random non-overlapping bead centres in the insertion cylinder.

    Parameters
    ----------
    rng : Generator
        The fill's random generator (its state advances by a number of draws that depends only
        on the state and the inputs, so a restored generator repeats the pour exactly).
    existing, existing_radii : ndarray
        Centres and radii of the bodies already in the column.

    Returns
    -------
    ndarray, shape (m, 3), m <= n
    """
    if n <= 0:
        return np.zeros((0, 3))
    near = np.ones(len(existing), bool)
    if len(existing):
        # Only bodies that can reach into the region matter.
        near = existing[:, 2] + existing_radii + bead_radius > z_low
    tree = cKDTree(existing[near]) if near.any() else None
    ex_r = existing_radii[near]
    r_max = float(ex_r.max()) if ex_r.size else bead_radius
    accepted: list[np.ndarray] = []
    draws = 0
    while len(accepted) < n and draws < MAX_DRAWS_PER_BEAD * n:
        # Draw in blocks to keep the loop short; the number drawn is fixed so the stream of
        # random numbers does not depend on timing.
        block = 64
        draws += block
        rad = region_radius * np.sqrt(rng.random(block))
        ang = 2.0 * math.pi * rng.random(block)
        z = z_low + (z_high - z_low) * rng.random(block)
        cand = np.column_stack([rad * np.cos(ang), rad * np.sin(ang), z])
        for p in cand:
            if len(accepted) >= n:
                break
            if tree is not None:
                idx = tree.query_ball_point(p, bead_radius + r_max)
                if idx and np.any(np.linalg.norm(tree.data[idx] - p, axis=1) < ex_r[idx] + bead_radius):
                    continue
            if accepted and np.any(np.linalg.norm(np.asarray(accepted) - p, axis=1) < 2.0 * bead_radius):
                continue
            accepted.append(p)
    return np.asarray(accepted, float).reshape(-1, 3)


def bead_bodies(positions: np.ndarray, radius: float, material: str, speed: float) -> Bodies:
    """Beads at ``positions`` moving down at ``speed``."""
    n = len(positions)
    vel = np.zeros((n, 3))
    vel[:, 2] = -speed
    return Bodies(np.asarray(positions, float), np.full(n, radius), (material,) * n, vel, np.zeros((n, 3)),
                  np.full(n, KIND_BEAD, np.int8), {})


def beads_above(positions: np.ndarray, kinds: np.ndarray, height: float) -> np.ndarray:
    """Indices of the beads whose centre is above ``height`` (the trim rule)."""
    return np.flatnonzero((kinds == KIND_BEAD) & (positions[:, 2] > height))
