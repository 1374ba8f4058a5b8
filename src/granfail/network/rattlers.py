"""The rattler rule: which beads are taken out of the force network.

A rattler is a bead that is not mechanically held by its neighbours. The stated rule (option
``rattlers="remove"``) is the usual iterative one: a bead with fewer than ``min_contacts``
contacts carrying a positive normal force is removed with its contacts, and the count is repeated
until no such bead is left (removing a rattler can make a neighbour one). Wall contacts count,
because a wall holds a bead as well as a neighbour does. The default 4 is ``d + 1`` in three
dimensions, the smallest number of frictional contacts that can hold a sphere under load in
every direction. The intruder is never removed.

The default of the network is ``rattlers="keep"``: SPEC section 6 defines the network from all
contacts, and a bead with a single contact adds no point to any diagram (it enters and joins its
neighbour at the same weight), so keeping rattlers changes only contact counts.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..snapshot import KIND_BEAD

RATTLER_RULES: tuple[str, ...] = ("keep", "remove")


def rattler_mask(n_bodies: int, kinds: np.ndarray, i: np.ndarray, j: np.ndarray, loaded: np.ndarray,
                 wall_i: np.ndarray, wall_loaded: np.ndarray, min_contacts: int = 4) -> np.ndarray:
    """Boolean mask of the rattler beads under the iterative rule of this module.

    Parameters
    ----------
    n_bodies : int
    kinds : ndarray, shape (n_bodies,)
        Body kind codes; only beads can be rattlers.
    i, j : ndarray of int, shape (M,)
        Body-body contacts.
    loaded : ndarray of bool, shape (M,)
        Contacts that count (positive normal force).
    wall_i : ndarray of int, shape (W,)
        Bodies of the body-wall contacts.
    wall_loaded : ndarray of bool, shape (W,)
    min_contacts : int
        A bead with fewer counted contacts is a rattler.

    Returns
    -------
    ndarray of bool, shape (n_bodies,)
    """
    if int(min_contacts) != min_contacts or min_contacts < 1:
        raise ConfigError(f"min_contacts = {min_contacts!r}; must be a positive integer")
    i = np.asarray(i)[loaded]
    j = np.asarray(j)[loaded]
    wall_count = np.bincount(np.asarray(wall_i)[wall_loaded], minlength=n_bodies)
    removed = np.zeros(n_bodies, dtype=bool)
    candidates = np.asarray(kinds) == KIND_BEAD
    while True:
        alive = ~(removed[i] | removed[j])
        count = (np.bincount(i[alive], minlength=n_bodies) + np.bincount(j[alive], minlength=n_bodies)
                 + wall_count)
        new = candidates & ~removed & (count < min_contacts)
        if not new.any():
            return removed
        removed |= new
