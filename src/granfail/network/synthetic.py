"""Synthetic snapshots: random bead packings with realistic contact-force distributions.

For tests and benchmarks until real runs exist. The packing is not mechanically balanced: it is
a random (Poisson) set of bead centres in a cylinder with a flat bottom, the intruder resting on
the bottom on the axis, and contacts between centres closer than a cut-off chosen to give a
stated mean coordination. What matters for the analysis is realistic *structure* (a few thousand
beads, coordination about 5, many triangles and loops, contacts at the walls and the intruder)
and realistic *forces*: magnitudes are exponential around the mean (the familiar tail of DEM
force distributions) with a stated fraction drawn log-uniformly over ``[1e-6, 1e2]`` times the
mean, so that the filtration is exercised over eight decades.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..snapshot import KIND_BEAD, KIND_INTRUDER, ContactSet, Snapshot

_BEAD_D = 0.005
_INTRUDER_D = 0.0349
_PACKING_FRACTION = 0.6


def force_magnitudes(rng: np.random.Generator, m: int, mean: float = 1.0,
                     wide_fraction: float = 0.1) -> np.ndarray:
    """Contact force magnitudes: exponential, plus a log-uniform share over eight decades.

    Parameters
    ----------
    rng : numpy.random.Generator
    m : int
        Number of contacts.
    mean : float
        Scale of the exponential part (N).
    wide_fraction : float
        Share of the contacts drawn log-uniformly in ``[1e-6, 1e2] * mean``.

    Returns
    -------
    ndarray, shape (m,)
    """
    f = rng.exponential(mean, m)
    wide = rng.random(m) < wide_fraction
    f[wide] = mean * 10.0 ** rng.uniform(-6.0, 2.0, int(wide.sum()))
    return f


def _perpendicular(rng: np.random.Generator, n: np.ndarray) -> np.ndarray:
    # A random unit vector in each contact plane: project a random vector off the normal.
    v = rng.normal(size=n.shape)
    v -= np.einsum("ij,ij->i", v, n)[:, None] * n
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def synthetic_snapshot(n_beads: int = 2500, *, seed: int = 0, fill_height: float = 4.18,
                       coordination: float = 6.0, keep: float = 0.6, mean_force: float = 0.01, wide_fraction: float = 0.1,
                       friction: float = 0.4, sliding_fraction: float = 0.1,
                       bead_diameter: float = _BEAD_D, intruder_diameter: float = _INTRUDER_D) -> Snapshot:
    """A random column of beads around an intruder, with contacts and forces.

    Parameters
    ----------
    n_beads : int
        Number of beads (the intruder comes in addition, as body 0).
    seed : int
        Seed of the random generator (the same seed gives the same snapshot).
    fill_height : float
        Bed height in intruder diameters; the column diameter follows from the bead count at a
        packing fraction of 0.6 (about 1.4 ``D_i`` for 2,500 beads, the reference case).
    coordination : float
        Mean number of bead-bead contacts per bead.
    keep : float
        Contacts are a random share ``keep`` of the pairs within a cut-off that would give
        ``coordination / keep`` neighbours; thinning a denser neighbour graph leaves fewer
        triangles (each survives with probability ``keep**3``), closer to a real packing, whose
        contacts are far from all its near neighbours.
    mean_force : float
        Scale of the force magnitudes (N).
    wide_fraction : float
        Share of contacts with log-uniform magnitudes over ``[1e-6, 1e2] * mean_force``.
    friction : float
        Tangential magnitudes are uniform in ``[0, friction * F_n]``; a ``sliding_fraction``
        of contacts sit exactly at the cap and are flagged sliding.
    bead_diameter, intruder_diameter : float
        In metres.

    Returns
    -------
    Snapshot
        Walls ``("floor", "side")``; bodies: intruder (index 0, named ``"intruder"``), then beads.
    """
    rng = np.random.default_rng(seed)
    d, di = bead_diameter, intruder_diameter
    h = fill_height * di
    bead_volume = math.pi / 6.0 * d**3
    dc = math.sqrt(4.0 * (n_beads * bead_volume / _PACKING_FRACTION + math.pi / 6.0 * di**3) / (math.pi * h))
    dc = max(dc, di + 2.5 * d)  # small bead counts: keep room for beads beside the intruder
    rc = 0.5 * dc
    # Bead centres uniformly in the cylinder, outside the intruder; drawn in excess, then cut.
    pts = np.zeros((0, 3))
    while pts.shape[0] < n_beads:
        k = 2 * n_beads
        r = (rc - 0.5 * d) * np.sqrt(rng.random(k))
        a = rng.uniform(0, 2 * math.pi, k)
        z = rng.uniform(0.5 * d, h, k)
        new = np.stack([r * np.cos(a), r * np.sin(a), z], axis=1)
        far = np.linalg.norm(new - [0.0, 0.0, 0.5 * di], axis=1) > 0.5 * (di + d) * 0.98
        pts = np.concatenate([pts, new[far]])
    pts = pts[:n_beads]
    positions = np.concatenate([[[0.0, 0.0, 0.5 * di]], pts])
    n = n_beads + 1
    radii = np.concatenate([[0.5 * di], np.full(n_beads, 0.5 * d)])
    kinds = np.concatenate([[KIND_INTRUDER], np.full(n_beads, KIND_BEAD)]).astype(np.int8)
    volume = math.pi * rc**2 * h - math.pi / 6.0 * di**3
    if not 0.0 < keep <= 1.0:
        raise ValueError(f"keep = {keep!r}; must be in (0, 1]")
    # Mean neighbour count in a ball of radius r is density * 4/3 pi r^3 (x 1/2 per pair).
    cutoff = (3.0 * coordination / keep * volume / (4.0 * math.pi * n_beads)) ** (1.0 / 3.0)
    tree = cKDTree(pts)
    pairs = tree.query_pairs(cutoff, output_type="ndarray")
    pairs = pairs[rng.random(pairs.shape[0]) < keep] + 1
    dist_i = np.linalg.norm(pts - positions[0], axis=1)
    touching = np.flatnonzero(dist_i < 0.5 * (di + d) + 0.2 * cutoff) + 1
    pairs = np.concatenate([np.stack([np.zeros_like(touching), touching], axis=1), pairs])
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    contacts = _contact_set(rng, positions[pairs[:, 0]] - positions[pairs[:, 1]], pairs[:, 0], pairs[:, 1],
                            mean_force, wide_fraction, friction, sliding_fraction)
    # Wall contacts: beads within a tenth of a bead of the floor or the side wall.
    floor = np.flatnonzero(pts[:, 2] < 0.6 * d) + 1
    rad = np.hypot(pts[:, 0], pts[:, 1])
    side = np.flatnonzero(rad > rc - 0.6 * d) + 1
    wi = np.concatenate([floor, side])
    wj = np.concatenate([np.zeros(floor.size, np.int64), np.ones(side.size, np.int64)])
    to_body = np.concatenate([np.tile([0.0, 0.0, 1.0], (floor.size, 1)),
                              -np.stack([pts[side - 1, 0], pts[side - 1, 1], np.zeros(side.size)], axis=1)])
    walls = _contact_set(rng, to_body, wi, wj, mean_force, wide_fraction, friction, sliding_fraction)
    wall_forces = np.stack([-walls.total_force[wj == w].sum(axis=0) for w in (0, 1)])
    zeros = np.zeros((n, 3))
    masses = np.concatenate([[0.172], np.full(n_beads, 2500.0 * bead_volume)])
    return Snapshot(time=0.0, step=0, positions=positions, velocities=zeros, angular_velocities=zeros.copy(),
                    radii=radii, masses=masses, kinds=kinds, names={"intruder": 0}, contacts=contacts,
                    wall_contacts=walls, wall_names=("floor", "side"), wall_forces=wall_forces,
                    external_forces=zeros.copy())


def _contact_set(rng, towards_i, i, j, mean_force, wide_fraction, friction, sliding_fraction) -> ContactSet:
    nrm = towards_i / np.linalg.norm(towards_i, axis=1, keepdims=True)
    fn = force_magnitudes(rng, i.size, mean_force, wide_fraction)
    slide = rng.random(i.size) < sliding_fraction
    ft = friction * fn * np.where(slide, 1.0, rng.random(i.size))
    # Hertz: F = (4/3) Y* sqrt(R*) overlap^(3/2) with nominal glass values.
    overlap = (fn / (4.0 / 3.0 * 5e9 * math.sqrt(0.00125))) ** (2.0 / 3.0)
    return ContactSet(i.astype(np.int64), j.astype(np.int64), fn[:, None] * nrm,
                      ft[:, None] * _perpendicular(rng, nrm), overlap, slide)


def evolve(snapshot: Snapshot, *, seed: int = 0, drift: float = 0.05, time_step: float = 0.01) -> Snapshot:
    """The next snapshot of a synthetic run: every contact force multiplied by a log-normal factor.

    Consecutive snapshots are then close (most diagram points move little), as in a quasi-static
    pull-out.

    Parameters
    ----------
    snapshot : Snapshot
    seed : int
    drift : float
        Standard deviation of the log of the factor.
    time_step : float
        Added to the snapshot time (s).

    Returns
    -------
    Snapshot
    """
    rng = np.random.default_rng(seed)

    def scaled(c: ContactSet) -> ContactSet:
        f = np.exp(drift * rng.normal(size=len(c)))[:, None]
        return ContactSet(c.i, c.j, c.normal_force * f, c.tangential_force * f, c.overlap * f[:, 0] ** (2 / 3),
                          c.sliding)

    from dataclasses import replace
    return replace(snapshot, time=snapshot.time + time_step, step=snapshot.step + 1,
                   contacts=scaled(snapshot.contacts), wall_contacts=scaled(snapshot.wall_contacts))


def synthetic_run(n_snapshots: int, n_beads: int = 2500, *, seed: int = 0, drift: float = 0.05,
                  **kwargs) -> list[Snapshot]:
    """A sequence of slowly evolving synthetic snapshots (see :func:`evolve`).

    Parameters
    ----------
    n_snapshots : int
    n_beads : int
    seed : int
    drift : float
    **kwargs
        Passed to :func:`synthetic_snapshot`.

    Returns
    -------
    list of Snapshot
    """
    snaps = [synthetic_snapshot(n_beads, seed=seed, **kwargs)]
    for k in range(1, n_snapshots):
        snaps.append(evolve(snaps[-1], seed=seed * 100003 + k, drift=drift))
    return snaps
