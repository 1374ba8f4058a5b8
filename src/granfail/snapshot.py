"""Backend-independent snapshot of a simulation: bodies, contacts, wall loads.

A :class:`Snapshot` is plain NumPy data. Everything downstream (protocol, measures, networks,
persistent homology) reads snapshots only, so it works the same for every backend and can be fed
synthetic snapshots in tests.

Conventions
-----------
- SI units throughout.
- ``kinds`` holds integer codes; ``KIND_NAMES[code]`` is the name (``"bead"``, ``"intruder"``).
- A body-body contact ``(i, j)`` stores the force exerted **on body i by body j**; the force on
  ``j`` is its negative. Pairs are listed once, with ``i < j``.
- A body-wall contact ``(i, w)`` stores the force exerted **on body i by wall w**; ``w`` indexes
  ``wall_names``.
- ``wall_forces[w]`` is the total force the bodies exert **on** wall ``w`` (minus the sum of the
  wall's contact forces on the bodies).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

KIND_BEAD = 0
KIND_INTRUDER = 1
KIND_NAMES: tuple[str, ...] = ("bead", "intruder")


def kind_code(name: str) -> int:
    """Integer code of a body kind name; raises ``ValueError`` listing the allowed names."""
    try:
        return KIND_NAMES.index(name)
    except ValueError:
        raise ValueError(f"unknown body kind {name!r}; allowed: {', '.join(KIND_NAMES)}") from None


@dataclass(frozen=True, eq=False)
class ContactSet:
    """A table of contacts (body-body or body-wall), one row per touching pair.

    Attributes
    ----------
    i, j : ndarray of int64, shape (M,)
        First body; second body (body-body) or wall index (body-wall).
    normal_force, tangential_force : ndarray, shape (M, 3)
        Normal and tangential parts of the force on body ``i``.
    overlap : ndarray, shape (M,)
        Normal overlap (positive while touching).
    sliding : ndarray of bool, shape (M,)
        True where the contact is at the Coulomb limit.
    """

    i: np.ndarray
    j: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    overlap: np.ndarray
    sliding: np.ndarray

    @classmethod
    def empty(cls) -> "ContactSet":
        """A table with no contacts."""
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)),
                   np.zeros((0, 3)), z, np.zeros(0, bool))

    def __len__(self) -> int:
        return int(self.i.shape[0])

    @property
    def normal_magnitude(self) -> np.ndarray:
        """Signed normal force magnitude (positive = repulsive), shape (M,)."""
        return np.linalg.norm(self.normal_force, axis=1)

    @property
    def tangential_magnitude(self) -> np.ndarray:
        """Magnitude of the tangential force, shape (M,)."""
        return np.linalg.norm(self.tangential_force, axis=1)

    @property
    def total_force(self) -> np.ndarray:
        """Normal plus tangential force on body ``i``, shape (M, 3)."""
        return self.normal_force + self.tangential_force

    def select(self, mask: np.ndarray) -> "ContactSet":
        """The rows where ``mask`` is true."""
        return ContactSet(self.i[mask], self.j[mask], self.normal_force[mask],
                          self.tangential_force[mask], self.overlap[mask], self.sliding[mask])


@dataclass(frozen=True, eq=False)
class Snapshot:
    """State of a simulation at one instant (see the module docstring for conventions).

    Attributes
    ----------
    time : float
        Simulated time in s.
    step : int
        Number of time steps taken since the simulator was created.
    positions, velocities, angular_velocities : ndarray, shape (N, 3)
    radii, masses : ndarray, shape (N,)
    kinds : ndarray of int8, shape (N,)
        Body kind codes (see ``KIND_NAMES``).
    names : mapping of str to int
        Named bodies (e.g. ``{"intruder": 0}``).
    contacts : ContactSet
        Body-body contacts.
    wall_contacts : ContactSet
        Body-wall contacts; ``j`` indexes ``wall_names``.
    wall_names : tuple of str
    wall_forces : ndarray, shape (n_walls, 3)
        Total force exerted by the bodies on each wall.
    external_forces : ndarray, shape (N, 3)
        External (non-gravity) force applied to each body at this time.
    gravity : ndarray, shape (3,)
    """

    time: float
    step: int
    positions: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    radii: np.ndarray
    masses: np.ndarray
    kinds: np.ndarray
    names: Mapping[str, int]
    contacts: ContactSet
    wall_contacts: ContactSet
    wall_names: tuple[str, ...]
    wall_forces: np.ndarray
    external_forces: np.ndarray
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))

    @property
    def n_bodies(self) -> int:
        """Number of bodies."""
        return int(self.radii.shape[0])

    def index_of(self, name: str) -> int:
        """Index of a named body; raises ``KeyError`` listing the known names."""
        try:
            return int(self.names[name])
        except KeyError:
            raise KeyError(f"no body named {name!r}; named bodies: {sorted(self.names)}") from None

    def kind_mask(self, kind: str) -> np.ndarray:
        """Boolean mask of the bodies of one kind (``"bead"`` or ``"intruder"``)."""
        return self.kinds == kind_code(kind)

    def wall_index(self, name: str) -> int:
        """Index of a wall by name."""
        try:
            return self.wall_names.index(name)
        except ValueError:
            raise KeyError(f"no wall named {name!r}; walls: {list(self.wall_names)}") from None

    def translational_kinetic_energy(self, mask: np.ndarray | None = None) -> float:
        """Sum of ``m v^2 / 2`` over the selected bodies (all by default)."""
        m, v = self.masses, self.velocities
        if mask is not None:
            m, v = m[mask], v[mask]
        return float(0.5 * np.sum(m * np.einsum("ij,ij->i", v, v)))

    def potential_energy(self, mask: np.ndarray | None = None, z_ref: float = 0.0) -> float:
        """Gravitational potential energy ``sum m |g| (z - z_ref)`` of the selected bodies."""
        m, z = self.masses, self.positions[:, 2]
        if mask is not None:
            m, z = m[mask], z[mask]
        return float(np.sum(m * np.linalg.norm(self.gravity) * (z - z_ref)))
