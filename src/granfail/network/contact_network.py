"""The force network of one snapshot: a networkx graph plus an array view for the fast paths.

Nodes are the bodies (beads and the intruder) and, only when asked for, the walls (one node per
wall, kind ``"wall"``, appended after the bodies). Edges are contacts, listed once with
``i < j``. The filtration weight of each edge is in :attr:`ContactNetwork.weights`; the raw force
vectors, overlaps and sliding flags travel with the edges so the graph can carry them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Sequence

import networkx as nx
import numpy as np

from ..errors import ConfigError
from ..snapshot import KIND_BEAD, KIND_NAMES, Snapshot
from .rattlers import RATTLER_RULES, rattler_mask
from .regions import SPEC_SLAB_EDGES, NodePredicate, slab_masks
from .weights import check_magnitudes, check_weight, contact_magnitudes, normalisation_scale

#: Kind code of a wall node (only present when wall contacts are included).
KIND_WALL = len(KIND_NAMES)
NODE_KIND_NAMES: tuple[str, ...] = KIND_NAMES + ("wall",)


def _nan3(m: int) -> np.ndarray:
    return np.full((m, 3), np.nan)


@dataclass(frozen=True, eq=False)
class ContactNetwork:
    """Force network: nodes, weighted edges and their contact data.

    Build it with :meth:`from_snapshot` or :meth:`from_arrays` rather than directly.

    Attributes
    ----------
    i, j : ndarray of int64, shape (M,)
        Edge end nodes, ``i < j``.
    weights : ndarray of float64, shape (M,)
        Filtration weight of each edge (force magnitude divided by :attr:`scale`).
    n_nodes : int
        Number of nodes (bodies, plus walls if included).
    positions : ndarray, shape (n_nodes, 3)
        Node centres (NaN for walls, or when unknown).
    radii : ndarray, shape (n_nodes,)
        Node radii (inf for walls, NaN when unknown).
    kinds : ndarray of int8, shape (n_nodes,)
        Kind codes, names in ``NODE_KIND_NAMES`` (``"bead"``, ``"intruder"``, ``"wall"``).
    members : ndarray of bool, shape (n_nodes,)
        Nodes that belong to the network (all, or those of a region or left after rattler
        removal). Edges only join members. Node indices never change under subsetting.
    normal_force, tangential_force : ndarray, shape (M, 3)
        Force on node ``i`` (NaN where unknown, e.g. from plain arrays).
    overlap : ndarray, shape (M,)
    sliding : ndarray of bool, shape (M,)
    scale : float
        Divisor applied to the raw magnitudes (1.0 for raw forces).
    weight_kind : str
        ``"normal"``, ``"tangential"``, ``"total"`` or ``"given"`` (from plain arrays).
    normalisation : str
        How :attr:`scale` was chosen (``"mean_normal"``, ``"mean"``, ``"raw"``, ``"scale"``).
    """

    i: np.ndarray
    j: np.ndarray
    weights: np.ndarray
    n_nodes: int
    positions: np.ndarray
    radii: np.ndarray
    kinds: np.ndarray
    members: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    overlap: np.ndarray
    sliding: np.ndarray
    scale: float = 1.0
    weight_kind: str = "normal"
    normalisation: str = "raw"
    wall_names: tuple[str, ...] = field(default=())

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dump(cls, atoms, pairs, *, frame: int = -1, pair_keywords=None, intruder="largest",
                  weight: str = "normal", normalise: str | float = "mean_normal", **snapshot_options) -> "ContactNetwork":
        """Force network of a DEM run made elsewhere, from its LIGGGHTS/LAMMPS dump files.

        ``atoms`` is a ``dump custom`` (``id x y z radius`` at least), ``pairs`` a ``dump local``
        of ``compute pair/gran/local``; see :func:`granfail.dump_snapshot.snapshot_from_dump`
        for ``frame``, ``pair_keywords``, ``intruder`` and the other options, and
        :meth:`from_snapshot` for ``weight`` and ``normalise``.
        """
        from ..dump_snapshot import DEFAULT_PAIR_KEYWORDS, snapshot_from_dump

        snap = snapshot_from_dump(atoms, pairs, frame=frame, intruder=intruder,
                                  pair_keywords=pair_keywords or DEFAULT_PAIR_KEYWORDS, **snapshot_options)
        return cls.from_snapshot(snap, weight=weight, normalise=normalise)

    @classmethod
    def from_snapshot(cls, snapshot: Snapshot, *, weight: str = "normal",
                      normalise: str | float = "mean_normal", include_walls: bool = False,
                      rattlers: str = "keep", min_contacts: int = 4) -> "ContactNetwork":
        """Force network of a snapshot (SPEC section 6).

        Parameters
        ----------
        snapshot : Snapshot
        weight : {"normal", "tangential", "total"}
            Which force magnitude weighs an edge.
        normalise : "mean_normal", "raw" or float
            Divide by the snapshot's mean normal force ``F_n,a`` over body-body contacts
            (default), by nothing, or by a given force scale.
        include_walls : bool
            Add one node per wall and the body-wall contacts as edges (default: no).
        rattlers : {"keep", "remove"}
            Rattler rule (see :mod:`granfail.network.rattlers`).
        min_contacts : int
            Contacts a bead needs not to be a rattler (with ``rattlers="remove"``).

        Returns
        -------
        ContactNetwork
        """
        check_weight(weight)
        if rattlers not in RATTLER_RULES:
            raise ConfigError(f"rattlers = {rattlers!r}; allowed: {', '.join(map(repr, RATTLER_RULES))}")
        c, wc = snapshot.contacts, snapshot.wall_contacts
        n = snapshot.n_bodies
        fn_mag = check_magnitudes(c.normal_magnitude, "normal force")
        scale = normalisation_scale(normalise, fn_mag, mean_name="mean_normal")
        how = normalise if isinstance(normalise, str) else "scale"
        i = np.asarray(c.i, dtype=np.int64)
        j = np.asarray(c.j, dtype=np.int64)
        if np.any(i >= j) or (i.size and (i.min() < 0 or j.max() >= n)):
            raise ConfigError("snapshot contacts must be listed once with 0 <= i < j < n_bodies")
        nf, tf = np.asarray(c.normal_force, float), np.asarray(c.tangential_force, float)
        ov, sl = np.asarray(c.overlap, float), np.asarray(c.sliding, bool)
        mag = check_magnitudes(contact_magnitudes(nf, tf, weight), f"{weight} force")
        positions = np.asarray(snapshot.positions, float)
        radii = np.asarray(snapshot.radii, float)
        kinds = np.asarray(snapshot.kinds, np.int8)
        n_nodes = n
        if include_walls and len(wc):
            n_walls = len(snapshot.wall_names)
            wmag = check_magnitudes(contact_magnitudes(wc.normal_force, wc.tangential_force, weight),
                                    f"{weight} wall force")
            i = np.concatenate([i, np.asarray(wc.i, np.int64)])
            j = np.concatenate([j, n + np.asarray(wc.j, np.int64)])
            nf = np.concatenate([nf, wc.normal_force])
            tf = np.concatenate([tf, wc.tangential_force])
            ov = np.concatenate([ov, wc.overlap])
            sl = np.concatenate([sl, wc.sliding])
            mag = np.concatenate([mag, wmag])
            positions = np.concatenate([positions, _nan3(n_walls)])
            radii = np.concatenate([radii, np.full(n_walls, np.inf)])
            kinds = np.concatenate([kinds, np.full(n_walls, KIND_WALL, np.int8)])
            n_nodes = n + n_walls
        elif include_walls:
            n_walls = len(snapshot.wall_names)
            positions = np.concatenate([positions, _nan3(n_walls)])
            radii = np.concatenate([radii, np.full(n_walls, np.inf)])
            kinds = np.concatenate([kinds, np.full(n_walls, KIND_WALL, np.int8)])
            n_nodes = n + n_walls
        members = np.ones(n_nodes, dtype=bool)
        net = cls(i, j, mag / scale, n_nodes, positions, radii, kinds, members, nf, tf, ov, sl,
                  scale=scale, weight_kind=weight, normalisation=how,
                  wall_names=tuple(snapshot.wall_names) if include_walls else ())
        if rattlers == "remove":
            wfn = np.linalg.norm(np.asarray(wc.normal_force, float).reshape(-1, 3), axis=1)
            rat = rattler_mask(n, snapshot.kinds, c.i, c.j, fn_mag > 0, wc.i, wfn > 0, min_contacts)
            keep = np.ones(n_nodes, dtype=bool)
            keep[:n] = ~rat
            net = net.subset(keep)
        return net

    @classmethod
    def from_arrays(cls, pairs: np.ndarray, forces: np.ndarray, *, n_nodes: int | None = None,
                    positions: np.ndarray | None = None, radii: np.ndarray | None = None,
                    kinds: np.ndarray | None = None, normalise: str | float = "mean") -> "ContactNetwork":
        """Force network from plain arrays (any DEM code, a photoelastic experiment, ...).

        Parameters
        ----------
        pairs : array of int, shape (M, 2)
            Contacting nodes; each unordered pair at most once, no self-contacts.
        forces : array, shape (M,) or (M, 3)
            Force magnitudes, or force vectors whose Euclidean norm is the magnitude.
        n_nodes : int, optional
            Number of nodes (default: largest index + 1).
        positions : array, shape (n_nodes, 3), optional
            Node centres (needed for slabs); NaN when omitted.
        radii : array, shape (n_nodes,), optional
        kinds : array of int, shape (n_nodes,), optional
            Kind codes (default: all beads).
        normalise : "mean", "raw" or float
            Divide by the mean of the given magnitudes (default), by nothing, or by a scale.

        Returns
        -------
        ContactNetwork
        """
        p = np.asarray(pairs)
        if p.size == 0:
            p = p.reshape(0, 2)
        if p.ndim != 2 or p.shape[1] != 2:
            raise ConfigError(f"pairs has shape {p.shape}; expected (M, 2)")
        if p.size and not np.issubdtype(p.dtype, np.integer):
            if not np.all(np.equal(np.mod(p, 1), 0)):
                raise ConfigError("pairs must hold integer node indices")
        p = p.astype(np.int64)
        f = np.asarray(forces, dtype=np.float64)
        m = p.shape[0]
        if f.shape == (m, 3):
            vec = f
            mag = np.linalg.norm(f, axis=1)
            if np.any(~np.isfinite(f)):
                k = int(np.flatnonzero(~np.isfinite(f).all(axis=1))[0])
                raise ConfigError(f"force of contact {k} is {f[k].tolist()}; forces must be finite")
        elif f.shape == (m,):
            vec = _nan3(m)
            mag = f
        else:
            raise ConfigError(f"forces has shape {f.shape}; expected ({m},) magnitudes or ({m}, 3) vectors "
                              f"to go with pairs of shape {p.shape}")
        mag = check_magnitudes(mag)
        if m and p.min() < 0:
            raise ConfigError(f"pairs holds the negative node index {int(p.min())}")
        top = int(p.max()) + 1 if m else 0
        if n_nodes is None:
            n_nodes = top
        elif int(n_nodes) != n_nodes or n_nodes < top:
            raise ConfigError(f"n_nodes = {n_nodes!r}; must be an integer of at least {top} "
                              "(largest index in pairs + 1)")
        n_nodes = int(n_nodes)
        if np.any(p[:, 0] == p[:, 1]):
            k = int(np.flatnonzero(p[:, 0] == p[:, 1])[0])
            raise ConfigError(f"pair {k} joins node {int(p[k, 0])} to itself; self-contacts are not allowed")
        lo, hi = np.minimum(p[:, 0], p[:, 1]), np.maximum(p[:, 0], p[:, 1])
        key = lo * max(n_nodes, 1) + hi
        uniq, first, counts = np.unique(key, return_index=True, return_counts=True)
        if np.any(counts > 1):
            dup = uniq[counts > 1][0]
            raise ConfigError(f"the contact ({int(dup // n_nodes)}, {int(dup % n_nodes)}) is listed "
                              f"{int(counts[counts > 1][0])} times; list each pair once")
        swapped = p[:, 0] > p[:, 1]
        # The vector is the force on the first node of the pair; on the other node it is opposite.
        vec = np.where(swapped[:, None], -vec, vec)
        scale = normalisation_scale(normalise, mag, mean_name="mean")
        how = normalise if isinstance(normalise, str) else "scale"

        def _node_array(a, shape, default, name, dtype):
            if a is None:
                return np.full(shape, default, dtype=dtype)
            a = np.asarray(a, dtype=dtype)
            if a.shape != shape:
                raise ConfigError(f"{name} has shape {a.shape}; expected {shape}")
            return a

        pos = _node_array(positions, (n_nodes, 3), np.nan, "positions", np.float64)
        rad = _node_array(radii, (n_nodes,), np.nan, "radii", np.float64)
        kin = _node_array(kinds, (n_nodes,), KIND_BEAD, "kinds", np.int8)
        return cls(lo, hi, mag / scale, n_nodes, pos, rad, kin, np.ones(n_nodes, bool), vec, _nan3(m),
                   np.full(m, np.nan), np.zeros(m, bool), scale=scale, weight_kind="given",
                   normalisation=how)

    # ------------------------------------------------------------------ views
    @property
    def n_edges(self) -> int:
        """Number of edges (contacts)."""
        return int(self.i.shape[0])

    @property
    def edge_index(self) -> np.ndarray:
        """Edge end nodes as one ``(M, 2)`` int64 array."""
        return np.stack([self.i, self.j], axis=1)

    @property
    def n_members(self) -> int:
        """Number of member nodes (see :attr:`members`)."""
        return int(self.members.sum())

    def count(self, kind: str = "bead") -> int:
        """Number of member nodes of one kind (``"bead"``, ``"intruder"``, ``"wall"``)."""
        if kind not in NODE_KIND_NAMES:
            raise ConfigError(f"kind = {kind!r}; allowed: {', '.join(map(repr, NODE_KIND_NAMES))}")
        return int(np.sum(self.members & (self.kinds == NODE_KIND_NAMES.index(kind))))

    def degrees(self) -> np.ndarray:
        """Number of edges at each node, shape ``(n_nodes,)``."""
        return (np.bincount(self.i, minlength=self.n_nodes) + np.bincount(self.j, minlength=self.n_nodes))

    # ------------------------------------------------------------------ subsets
    def subset(self, region: np.ndarray | NodePredicate) -> "ContactNetwork":
        """The network induced on a set of nodes: edges with both ends inside.

        Parameters
        ----------
        region : ndarray of bool, shape (n_nodes,), or callable
            Node mask, or a predicate ``f(positions, radii, kinds) -> mask``. Nodes already
            outside :attr:`members` stay outside.

        Returns
        -------
        ContactNetwork
            Same node indexing and scale; only :attr:`members` and the edges change.
        """
        mask = region(self.positions, self.radii, self.kinds) if callable(region) else region
        mask = np.asarray(mask)
        if mask.shape != (self.n_nodes,) or mask.dtype != bool:
            raise ConfigError(f"a region must be a boolean mask of shape ({self.n_nodes},); "
                              f"got dtype {mask.dtype} and shape {mask.shape}")
        members = self.members & mask
        e = members[self.i] & members[self.j]
        return replace(self, i=self.i[e], j=self.j[e], weights=self.weights[e], members=members,
                       normal_force=self.normal_force[e], tangential_force=self.tangential_force[e],
                       overlap=self.overlap[e], sliding=self.sliding[e])

    def slabs(self, edges: Sequence[float] = SPEC_SLAB_EDGES,
              length_scale: float | None = None) -> list["ContactNetwork"]:
        """The sub-networks of horizontal slabs by node centre height (SPEC section 6).

        Parameters
        ----------
        edges : sequence of float
            Slab edges in units of ``length_scale`` (default: the SPEC slabs in ``D_i``).
        length_scale : float, optional
            Default ``granfail.scenes.INTRUDER_DIAMETER``.

        Returns
        -------
        list of ContactNetwork, one per slab
        """
        if length_scale is None:
            from ..scenes import INTRUDER_DIAMETER
            length_scale = INTRUDER_DIAMETER
        return [self.subset(m) for m in slab_masks(self.positions[:, 2], edges, length_scale)]

    # ------------------------------------------------------------------ networkx
    @cached_property
    def graph(self) -> nx.Graph:
        """The network as a :class:`networkx.Graph` (built on first use, then cached).

        Nodes carry ``position``, ``radius`` and ``kind`` (a name); wall nodes also ``name``.
        Edges carry ``weight``, ``normal_force``, ``tangential_force`` (vectors on the smaller
        node), ``fn``, ``ft`` (magnitudes), ``overlap`` and ``sliding``.
        """
        g = nx.Graph()
        n_bodies = self.n_nodes - len(self.wall_names)
        for k in np.flatnonzero(self.members):
            attrs = dict(position=self.positions[k], radius=float(self.radii[k]),
                         kind=NODE_KIND_NAMES[int(self.kinds[k])])
            if k >= n_bodies and self.wall_names:
                attrs["name"] = self.wall_names[k - n_bodies]
            g.add_node(int(k), **attrs)
        fn = np.linalg.norm(self.normal_force, axis=1)
        ft = np.linalg.norm(self.tangential_force, axis=1)
        for e in range(self.n_edges):
            g.add_edge(int(self.i[e]), int(self.j[e]), weight=float(self.weights[e]),
                       normal_force=self.normal_force[e], tangential_force=self.tangential_force[e],
                       fn=float(fn[e]), ft=float(ft[e]), overlap=float(self.overlap[e]),
                       sliding=bool(self.sliding[e]))
        return g
