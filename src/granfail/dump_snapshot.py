"""A :class:`~granfail.snapshot.Snapshot` from dump files of a DEM run made elsewhere (LIGGGHTS or
LAMMPS): bring your own data to the force-network and persistent-homology analysis.

The atoms come from a ``dump custom`` with at least ``id x y z radius`` (and, when present,
``type vx vy vz omegax omegay omegaz mass``); the contacts from a ``dump local`` of
``compute pair/gran/local``, whose columns are named ``c_ID[k]``. Which keywords the compute
was given decides what the columns hold; LIGGGHTS writes them in a fixed order whatever order
they were given in (pos, id, force, force_normal, force_tangential, history, delta,
contactPoint: the keywords checked against LIGGGHTS 3.8 by the backend's tests), so the reader
needs only the keyword set (``pair_keywords``).

What a dump cannot say is stated in the snapshot: there are no walls (wall contacts are not in
``pair/gran/local``), ``sliding`` is computed only when ``friction`` is given, and masses not in
the dump follow from ``density``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .dumpfiles import DumpFormatError, DumpFrame, read_dump
from .errors import ConfigError
from .snapshot import ContactSet, Snapshot, kind_code

#: The keywords of ``compute pair/gran/local`` in the order LIGGGHTS writes their columns, and
#: how many columns each writes.
PAIR_LAYOUT: tuple[tuple[str, tuple[tuple[str, int], ...]], ...] = (
    ("pos", (("pos_i", 3), ("pos_j", 3))),
    ("id", (("id_i", 1), ("id_j", 1), ("periodic", 1))),
    ("force", (("force", 3),)),
    ("force_normal", (("force_normal", 3),)),
    ("force_tangential", (("force_tangential", 3),)),
    ("history", (("history", 3),)),
    ("delta", (("delta", 1),)),
    ("contactPoint", (("contact_point", 3),)),
)
#: The keywords the granfail LIGGGHTS backend gives the compute.
DEFAULT_PAIR_KEYWORDS = ("pos", "id", "force", "force_normal", "force_tangential", "history", "delta",
                         "contactPoint")


def pair_columns(keywords: Sequence[str], compute_id: str) -> dict[str, list[str]]:
    """Column names of each field of a ``pair/gran/local`` dump made with ``keywords``."""
    known = {k for k, _ in PAIR_LAYOUT}
    bad = [k for k in keywords if k not in known]
    if bad:
        raise ConfigError(f"pair_keywords: {bad[0]!r} is not a pair/gran/local keyword; known: {', '.join(known)}")
    out: dict[str, list[str]] = {}
    k = 1
    for keyword, fields in PAIR_LAYOUT:
        if keyword not in keywords:
            continue
        for field, width in fields:
            out[field] = [f"c_{compute_id}[{k + c}]" for c in range(width)]
            k += width
    return out


def _frame(frames: list[DumpFrame], frame: int, path: Path) -> DumpFrame:
    if not frames:
        raise ConfigError(f"dump file {str(path)!r} holds no complete frame")
    try:
        return frames[frame]
    except IndexError:
        raise ConfigError(f"frame {frame} of {str(path)!r}: the file holds {len(frames)}") from None


def snapshot_from_dump(atoms: str | Path, pairs: str | Path | None = None, *, frame: int = -1,
                       pair_frame: int | None = None, pair_keywords: Sequence[str] = DEFAULT_PAIR_KEYWORDS,
                       intruder: str | int | None = "largest", dt: float | None = None,
                       density: float = 2500.0, friction: float | None = None,
                       gravity: Sequence[float] = (0.0, 0.0, -9.81)) -> Snapshot:
    """A snapshot from an atom dump and (optionally) a contact dump of the same step.

    Parameters
    ----------
    atoms : path
        ``dump custom`` file with columns ``id x y z radius`` at least.
    pairs : path, optional
        ``dump local`` file of ``compute pair/gran/local`` (its ``c_ID[k]`` columns); without it
        the snapshot has no contacts.
    frame, pair_frame : int
        Which frame of each file (default: the last; ``pair_frame`` defaults to ``frame``). Their
        time steps must agree.
    pair_keywords : sequence of str
        The keywords the compute was given; they must include ``id`` and either both
        ``force_normal`` and ``force_tangential`` or ``force`` (then split along the line of
        centres, which needs the atom positions).
    intruder : "largest", int or None
        Which atom is the intruder: the largest, the one of this LIGGGHTS ``type``, or none.
    dt : float, optional
        Time step, so that ``time = step * dt`` (else time is the step number).
    density : float
        Density (kg/m^3) for masses when the dump has no ``mass`` column.
    friction : float, optional
        Coulomb coefficient to flag sliding contacts (``|F_t| >= mu |F_n|``); else none slide.

    Raises
    ------
    ConfigError
        Missing files or columns, frames of different steps, a contact naming an unknown atom.
    """
    apath = Path(atoms)
    if not apath.is_file():
        raise ConfigError(f"atom dump {str(apath)!r} does not exist")
    af = _frame(read_dump(apath), frame, apath)
    for need in ("id", "x", "y", "z", "radius"):
        if need not in af.columns:
            raise ConfigError(f"atom dump {str(apath)!r} lacks column {need!r}; it has {', '.join(af.columns)}")
    order = np.argsort(af.column("id"), kind="stable")
    ids = af.column("id")[order].astype(np.int64)
    col = lambda name, default=0.0: (af.column(name)[order] if name in af.columns  # noqa: E731
                                     else np.full(len(ids), default))
    positions = np.column_stack([col("x"), col("y"), col("z")])
    radii = col("radius")
    masses = col("mass") if "mass" in af.columns else density * 4.0 / 3.0 * np.pi * radii ** 3
    kinds = np.full(len(ids), kind_code("bead"), np.int8)
    names: dict[str, int] = {}
    if intruder is not None and len(ids):
        if intruder == "largest":
            k = int(np.argmax(radii))
        else:
            match = np.flatnonzero(col("type", -1) == int(intruder))
            if match.size != 1:
                raise ConfigError(f"intruder = type {intruder}: {match.size} atoms have that type (need exactly 1)")
            k = int(match[0])
        kinds[k] = kind_code("intruder")
        names["intruder"] = k
    contacts = ContactSet.empty()
    if pairs is not None:
        ppath = Path(pairs)
        if not ppath.is_file():
            raise ConfigError(f"contact dump {str(ppath)!r} does not exist")
        pf = _frame(read_dump(ppath), frame if pair_frame is None else pair_frame, ppath)
        if pf.step != af.step:
            raise ConfigError(f"the contact frame is of step {pf.step}, the atom frame of step {af.step}")
        contacts = _contacts(pf, ids, positions, pair_keywords, friction, ppath)
    return Snapshot(time=float(af.step * dt) if dt else float(af.step), step=int(af.step), positions=positions,
                    velocities=np.column_stack([col("vx"), col("vy"), col("vz")]),
                    angular_velocities=np.column_stack([col("omegax"), col("omegay"), col("omegaz")]),
                    radii=radii, masses=masses, kinds=kinds, names=names, contacts=contacts,
                    wall_contacts=ContactSet.empty(), wall_names=(), wall_forces=np.zeros((0, 3)),
                    external_forces=np.zeros((len(ids), 3)), gravity=np.asarray(gravity, float))


def canonical_pairs(i: np.ndarray, j: np.ndarray, fn: np.ndarray, ft: np.ndarray, delta: np.ndarray,
                    n_bodies: int) -> tuple[np.ndarray, ...]:
    """Contact rows in the snapshot convention: ``i < j`` with the forces on ``i`` (a dump gives
    them on its first atom), each pair once (under MPI a pair straddling two ranks is listed by
    both: the first is kept), in the dump's order."""
    swap = i > j
    i, j = np.where(swap, j, i), np.where(swap, i, j)
    sign = np.where(swap, -1.0, 1.0)[:, None]
    fn, ft = fn * sign, ft * sign
    _, first = np.unique(i * (n_bodies + 1) + j, return_index=True)
    first.sort()
    return i[first], j[first], fn[first], ft[first], delta[first]


def _contacts(pf: DumpFrame, ids: np.ndarray, positions: np.ndarray, keywords: Sequence[str],
              friction: float | None, path: Path) -> ContactSet:
    heads = list(pf.columns)
    cid = heads[0].split("[")[0][2:] if heads and heads[0].startswith("c_") else None
    if cid is None:
        raise ConfigError(f"contact dump {str(path)!r}: columns {heads[:3]} are not c_ID[k] columns of a compute")
    fields = pair_columns(keywords, cid)
    expected = [c for cols in fields.values() for c in cols]
    if heads != expected:
        raise ConfigError(f"contact dump {str(path)!r} has {len(heads)} columns, pair_keywords "
                          f"{list(keywords)} give {len(expected)}: name the keywords the compute was given")
    if "id_i" not in fields:
        raise ConfigError("pair_keywords must include 'id' (which atoms touch)")
    if len(pf) == 0:
        return ContactSet.empty()
    index = {int(a): k for k, a in enumerate(ids)}
    try:
        i = np.array([index[int(a)] for a in pf.column(fields["id_i"][0])], np.int64)
        j = np.array([index[int(a)] for a in pf.column(fields["id_j"][0])], np.int64)
    except KeyError as exc:
        raise ConfigError(f"contact dump {str(path)!r} names atom id {exc.args[0]}, which the atom dump lacks") from None
    if "force_normal" in fields and "force_tangential" in fields:
        fn, ft = pf.vectors(*fields["force_normal"]), pf.vectors(*fields["force_tangential"])
    elif "force" in fields:
        f = pf.vectors(*fields["force"])
        n = positions[j] - positions[i]
        n /= np.linalg.norm(n, axis=1)[:, None]
        fn = np.sum(f * n, axis=1)[:, None] * n
        ft = f - fn
    else:
        raise ConfigError("pair_keywords must include force_normal and force_tangential, or force")
    delta = pf.column(fields["delta"][0]) if "delta" in fields else np.full(len(i), np.nan)
    i, j, fn, ft, delta = canonical_pairs(i, j, fn, ft, delta, len(ids))
    if friction is not None:
        sliding = np.linalg.norm(ft, axis=1) >= friction * np.linalg.norm(fn, axis=1) * (1.0 - 1e-9)
    else:
        sliding = np.zeros(len(i), bool)
    return ContactSet(i, j, fn, ft, delta, sliding)


__all__ = ["DEFAULT_PAIR_KEYWORDS", "DumpFormatError", "canonical_pairs", "pair_columns", "snapshot_from_dump"]
