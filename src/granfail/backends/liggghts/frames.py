"""From LIGGGHTS dump frames to :class:`granfail.Snapshot` (and the dump commands that make them).

Atom dumps carry ids, positions, velocities, spins, radii, masses and, per wall, the total force
the wall exerts on each atom (``store_force yes``). Primitive walls touch a sphere at one point
at most, so that total force *is* the per-contact wall force; its normal and tangential parts
follow from the wall geometry. Pair contacts come from ``compute pair/gran/local``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ...dump_snapshot import canonical_pairs
from ...scene import CylinderWall, PlaneWall, Scene
from ...snapshot import ContactSet, Snapshot
from .dumps import DumpFormatError, DumpFrame
from .render import line
from .script import WALL_FIX_PREFIX

#: Atom dump columns (names as LIGGGHTS writes them in the ITEM: ATOMS header).
ATOM_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius", "mass")

PAIR_COMPUTE = "gf_pairs"
#: Keywords of ``compute pair/gran/local`` and the columns each yields. LIGGGHTS writes them in
#: this fixed order whatever order the keywords are given in; the reader checks the header.
PAIR_KEYWORDS = ("pos", "id", "force", "force_normal", "force_tangential", "history", "delta", "contactPoint")
_PAIR_LAYOUT = (("pos_i", 3), ("pos_j", 3), ("id_i", 1), ("id_j", 1), ("periodic", 1), ("force", 3),
                ("force_normal", 3), ("force_tangential", 3), ("history", 3), ("delta", 1), ("contact_point", 3))
PAIR_FIELDS: dict[str, tuple[str, ...]] = {}
_k = 1
for _field, _width in _PAIR_LAYOUT:
    PAIR_FIELDS[_field] = tuple(f"c_{PAIR_COMPUTE}[{_k + c}]" for c in range(_width))
    _k += _width
N_PAIR_COLUMNS = _k - 1

# A contact counts as sliding when |F_t| reaches mu |F_n| to this relative precision (LIGGGHTS
# rescales F_t to exactly mu |F_n| when it slides; rounding leaves a few ulps).
SLIDING_RTOL = 1e-9

_FMT = "%.17g"  # float64 round-trip


def wall_force_column(wall: str, component: int) -> str:
    """Dump column of a wall's force on each atom: ``store_force yes`` keeps it in a
    ``fix property/atom`` called ``force_<wall fix id>``."""
    return f"f_force_{WALL_FIX_PREFIX}{wall}[{component}]"


def wall_force_columns(scene: Scene) -> list[str]:
    """Names of the per-atom wall force columns, three per wall."""
    return [wall_force_column(w.name, c) for w in scene.walls for c in (1, 2, 3)]


def atom_dump_commands(dump_id: str, every: int, filename: str, scene: Scene) -> list[str]:
    """``dump custom`` of the atoms with exact (17-digit) floats."""
    cols = list(ATOM_COLUMNS) + wall_force_columns(scene)
    fmt = " ".join(["%d", "%d"] + [_FMT] * (len(cols) - 2))
    return [line("dump", dump_id, "all custom", str(int(every)), filename, *cols),
            line("dump_modify", dump_id, f'format "{fmt}"', "sort id")]


def pair_compute_command() -> str:
    """The contact compute (defined once per process)."""
    return line("compute", PAIR_COMPUTE, "all pair/gran/local", *PAIR_KEYWORDS)


def pair_dump_commands(dump_id: str, filename: str, every: int = 1) -> list[str]:
    """``dump local`` of every pair contact with exact floats.

    When written between runs, LIGGGHTS evaluates the contact compute afresh at the current
    positions and velocities, without touching forces or histories.
    """
    cols = [f"c_{PAIR_COMPUTE}[{k}]" for k in range(1, N_PAIR_COLUMNS + 1)]
    fmt = " ".join([_FMT] * N_PAIR_COLUMNS)
    return [line("dump", dump_id, "all local", str(int(every)), filename, *cols),
            line("dump_modify", dump_id, f'format "{fmt}"')]


@dataclass(frozen=True)
class BodyTable:
    """What the simulator knows about the bodies that LIGGGHTS does not dump."""

    ids: np.ndarray          # LIGGGHTS atom id of each body, in granfail order
    kinds: np.ndarray
    materials: tuple[str, ...]
    names: Mapping[str, int]


def build_snapshot(atoms: DumpFrame, pairs: DumpFrame | None, scene: Scene, table: BodyTable, *,
                   time: float, step: int, external_forces: np.ndarray) -> Snapshot:
    """A :class:`Snapshot` from an atom frame (and a pair frame, or None for no contacts).

    Raises
    ------
    DumpFormatError
        If the atoms in the dump are not exactly the simulator's bodies.
    """
    order = _order(atoms.column("id"), table.ids)
    take = lambda *cols: atoms.vectors(*cols)[order]  # noqa: E731
    positions = take("x", "y", "z")
    radii = atoms.column("radius")[order]
    masses = atoms.column("mass")[order]
    n_walls = len(scene.walls)
    wall_total = np.zeros((n_walls, 3))
    wall_contacts = ContactSet.empty()
    per_wall = []
    for w, wall in enumerate(scene.walls):
        f = take(*[wall_force_column(wall.name, c) for c in (1, 2, 3)])
        wall_total[w] = -f.sum(axis=0)
        per_wall.append(_wall_contacts(w, wall, f, positions, radii, table.materials, scene))
    if per_wall:
        wall_contacts = _concat(per_wall)
    contacts = ContactSet.empty() if pairs is None else _pair_contacts(pairs, table, scene)
    return Snapshot(
        time=float(time), step=int(step), positions=positions, velocities=take("vx", "vy", "vz"),
        angular_velocities=take("omegax", "omegay", "omegaz"), radii=radii, masses=masses,
        kinds=np.asarray(table.kinds, np.int8).copy(), names=dict(table.names), contacts=contacts,
        wall_contacts=wall_contacts, wall_names=tuple(w.name for w in scene.walls), wall_forces=wall_total,
        external_forces=np.asarray(external_forces, float).reshape(-1, 3),
        gravity=np.array(scene.gravity, dtype=float))


def empty_snapshot(scene: Scene, *, time: float, step: int) -> Snapshot:
    """The snapshot of a simulation without bodies (LIGGGHTS cannot dump or run those)."""
    z3, z = np.zeros((0, 3)), np.zeros(0)
    return Snapshot(time=float(time), step=int(step), positions=z3, velocities=z3.copy(), angular_velocities=z3.copy(),
                    radii=z, masses=z.copy(), kinds=np.zeros(0, np.int8), names={}, contacts=ContactSet.empty(),
                    wall_contacts=ContactSet.empty(), wall_names=tuple(w.name for w in scene.walls),
                    wall_forces=np.zeros((len(scene.walls), 3)), external_forces=z3.copy(),
                    gravity=np.array(scene.gravity, dtype=float))


def _order(dump_ids: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Row of each body (in granfail order) in a dump listing ``dump_ids``."""
    dump_ids = dump_ids.astype(np.int64)
    if len(dump_ids) != len(ids):
        raise DumpFormatError(f"the dump lists {len(dump_ids)} atoms, the simulator has {len(ids)} bodies")
    pos = {int(a): r for r, a in enumerate(dump_ids)}
    try:
        return np.array([pos[int(a)] for a in ids], dtype=np.int64)
    except KeyError as exc:
        raise DumpFormatError(f"atom id {exc.args[0]} of the simulator is missing from the dump") from None


def _index_of_ids(ids: np.ndarray) -> dict[int, int]:
    return {int(a): k for k, a in enumerate(ids)}


def _pair_contacts(frame: DumpFrame, table: BodyTable, scene: Scene) -> ContactSet:
    expected = [f"c_{PAIR_COMPUTE}[{k}]" for k in range(1, N_PAIR_COLUMNS + 1)]
    if list(frame.columns) != expected:
        raise DumpFormatError(f"pair dump columns {list(frame.columns)} differ from the expected {expected}")
    if len(frame) == 0:
        return ContactSet.empty()
    index = _index_of_ids(table.ids)
    id_i = frame.column(PAIR_FIELDS["id_i"][0]).astype(np.int64)
    id_j = frame.column(PAIR_FIELDS["id_j"][0]).astype(np.int64)
    try:
        i = np.array([index[int(a)] for a in id_i], np.int64)
        j = np.array([index[int(a)] for a in id_j], np.int64)
    except KeyError as exc:
        raise DumpFormatError(f"pair dump names atom id {exc.args[0]}, which is not a body") from None
    fn = frame.vectors(*PAIR_FIELDS["force_normal"])
    ft = frame.vectors(*PAIR_FIELDS["force_tangential"])
    delta = frame.column(PAIR_FIELDS["delta"][0])
    i, j, fn, ft, delta = canonical_pairs(i, j, fn, ft, delta, len(table.ids))
    mu = np.array([scene.pair(table.materials[a], table.materials[b]).friction for a, b in zip(i, j)])
    return ContactSet(i, j, fn, ft, delta, _sliding(fn, ft, mu))


def _sliding(fn: np.ndarray, ft: np.ndarray, mu: np.ndarray) -> np.ndarray:
    cap = mu * np.linalg.norm(fn, axis=1)
    return np.linalg.norm(ft, axis=1) >= cap * (1.0 - SLIDING_RTOL)


def _wall_contacts(w: int, wall: PlaneWall | CylinderWall, force: np.ndarray, positions: np.ndarray,
                   radii: np.ndarray, materials: Sequence[str], scene: Scene) -> ContactSet:
    if isinstance(wall, PlaneWall):
        n_w = np.array(wall.normal)
        dist = (positions - np.array(wall.point)) @ n_w
        # LIGGGHTS planes push from whichever side the sphere is on.
        normal = np.where(dist[:, None] >= 0.0, 1.0, -1.0) * n_w
        gap = np.abs(dist)
    else:
        rel = positions[:, :2] - np.array(wall.center)
        rho = np.hypot(rel[:, 0], rel[:, 1])
        safe = np.where(rho > 0.0, rho, 1.0)
        normal = np.zeros_like(positions)
        normal[:, :2] = -rel / safe[:, None]  # from the wall towards the axis
        gap = wall.radius - rho
    overlap = radii - gap
    touching = (overlap > 0.0) | np.any(force != 0.0, axis=1)
    rows = np.flatnonzero(touching)
    f, nrm = force[rows], normal[rows]
    fn = np.einsum("ij,ij->i", f, nrm)[:, None] * nrm
    ft = f - fn
    mu = np.array([scene.pair(materials[k], wall.material).friction for k in rows])
    return ContactSet(rows.astype(np.int64), np.full(len(rows), w, np.int64), fn, ft, overlap[rows],
                      _sliding(fn, ft, mu))


def _concat(sets: list[ContactSet]) -> ContactSet:
    return ContactSet(np.concatenate([s.i for s in sets]), np.concatenate([s.j for s in sets]),
                      np.vstack([s.normal_force for s in sets]), np.vstack([s.tangential_force for s in sets]),
                      np.concatenate([s.overlap for s in sets]), np.concatenate([s.sliding for s in sets]))


def pair_history(frame: DumpFrame, table: BodyTable) -> dict[str, np.ndarray]:
    """The tangential history of every pair contact (body indices and the 3-vector), for export."""
    if len(frame) == 0:
        return {"history_i": np.zeros(0, np.int64), "history_j": np.zeros(0, np.int64),
                "history_shear": np.zeros((0, 3))}
    index = _index_of_ids(table.ids)
    i = np.array([index[int(a)] for a in frame.column(PAIR_FIELDS["id_i"][0])], np.int64)
    j = np.array([index[int(a)] for a in frame.column(PAIR_FIELDS["id_j"][0])], np.int64)
    return {"history_i": i, "history_j": j, "history_shear": frame.vectors(*PAIR_FIELDS["history"])}
