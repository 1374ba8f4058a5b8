"""Spatial regions of a force network: the SPEC section 6 z-slabs and arbitrary predicates.

A region is a boolean mask over the nodes of a network. A sub-network of a region keeps the
nodes inside it and the contacts whose *both* ends are inside it (the induced sub-graph), so a
slab's network is the network "inside" the slab; contacts that cross a slab boundary belong to
neither slab.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..errors import ConfigError

#: Slab edges of SPEC section 6, in units of the intruder diameter ``D_i``, measured from the
#: column bottom (z = 0). The last slab is closed on both sides: [3.16, 4.18].
SPEC_SLAB_EDGES: tuple[float, ...] = (0.0, 1.0, 1.72, 2.44, 3.16, 4.18)

#: A node predicate: receives positions (N, 3), radii (N,), kinds (N,) and returns a mask (N,).
NodePredicate = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def check_slab_edges(edges: Sequence[float]) -> np.ndarray:
    """Validate slab edges: at least two finite, strictly increasing values.

    Parameters
    ----------
    edges : sequence of float
        Slab boundaries, in whatever length unit the caller uses.

    Returns
    -------
    ndarray of float64
    """
    e = np.asarray(edges, dtype=np.float64)
    if e.ndim != 1 or e.size < 2:
        raise ConfigError(f"slab edges {list(np.ravel(e))} must be a 1-D sequence of at least two values")
    if not np.all(np.isfinite(e)):
        raise ConfigError(f"slab edges {e.tolist()} must be finite")
    if np.any(np.diff(e) <= 0):
        raise ConfigError(f"slab edges {e.tolist()} must be strictly increasing")
    return e


def slab_masks(z: np.ndarray, edges: Sequence[float], length_scale: float = 1.0) -> list[np.ndarray]:
    """Masks of the nodes whose centre height lies in each slab.

    Slab ``k`` is ``[edges[k], edges[k+1])`` scaled by ``length_scale``; the last slab is closed
    on the right as well (SPEC: ``[3.16, 4.18]``). Nodes outside every slab (NaN heights, or
    above the last edge) belong to none.

    Parameters
    ----------
    z : ndarray, shape (N,)
        Centre heights (m).
    edges : sequence of float
        Slab edges in units of ``length_scale``.
    length_scale : float
        Multiplies ``edges`` (e.g. ``INTRUDER_DIAMETER`` for edges in ``D_i``).

    Returns
    -------
    list of ndarray of bool, one per slab
    """
    if not (np.isfinite(length_scale) and length_scale > 0):
        raise ConfigError(f"length_scale = {length_scale!r}; must be a positive finite number")
    e = check_slab_edges(edges) * length_scale
    z = np.asarray(z, dtype=np.float64)
    masks = []
    for k in range(e.size - 1):
        upper = (z <= e[k + 1]) if k == e.size - 2 else (z < e[k + 1])
        masks.append((z >= e[k]) & upper)
    return masks
