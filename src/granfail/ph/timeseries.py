"""Time series of the persistence measures over a run (a sequence of snapshots).

One row per snapshot: the pull force ``F_p`` (when given), the force scale, the Betti numbers and
structure sizes at chosen thresholds, total persistence and generator counts by birth range, and,
per SPEC z-slab, ``TP / N_p`` and the degree-2 Wasserstein distance to the previous snapshot
divided by ``N_p`` (``N_p``: beads whose centre lies in the slab). Snapshots are analysed in
parallel processes (then the distances between consecutive ones), serially for small inputs.
"""

from __future__ import annotations

import csv
import math
import os
from .._processes import process_context as _process_context
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence

import numpy as np

from ..errors import ConfigError
from ..network import SPEC_SLAB_EDGES, ContactNetwork
from ..network.regions import check_slab_edges
from .diagram import PersistenceDiagram
from .distances import wasserstein
from .filtration import diagrams
from .ranges import BIRTH_RANGES



@dataclass(frozen=True)
class AnalysisOptions:
    """What :func:`analyse_run` computes (see its parameters)."""

    thresholds: tuple[float, ...] = (0.5, 1.0, 2.5)
    weight: str = "normal"
    normalise: str | float = "mean_normal"
    include_walls: bool = False
    rattlers: str = "keep"
    slab_edges: tuple[float, ...] = SPEC_SLAB_EDGES
    length_scale: float | None = None
    maxdim: int = 1
    order: float = 2.0
    whole_distance: bool = True


@dataclass
class Table:
    """Named NumPy columns of equal length, one row per snapshot."""

    columns: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None

    def __len__(self) -> int:
        return 0 if not self.columns else int(next(iter(self.columns.values())).shape[0])

    @property
    def names(self) -> list[str]:
        """Column names, in order."""
        return list(self.columns)

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write the table as CSV (header row of column names, full float precision)."""
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.names)
            cols = [self.columns[c] for c in self.names]
            for r in range(len(self)):
                w.writerow([repr(float(c[r])) if c.dtype.kind == "f" else int(c[r]) for c in cols])


def write_table(group, table: Table, name: str = "ph_series"):
    """Write a table into an open h5py group, one dataset per column under ``group[name]``.

    Parameters
    ----------
    group : h5py.Group
        E.g. the run file's root or a run group; an existing ``name`` is replaced.
    table : Table
    name : str

    Returns
    -------
    h5py.Group
        The group holding the columns (attribute ``columns`` lists them in order).
    """
    if name in group:
        del group[name]
    g = group.create_group(name)
    for col in table.names:
        g.create_dataset(col, data=table.columns[col])
    g.attrs["columns"] = np.array(table.names, dtype=object).astype("S")
    return g


def _slab_names(n: int) -> list[str]:
    return [f"slab{s}" for s in range(n)]


def _analyse_one(args) -> tuple[dict[str, float], list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]]]:
    snapshot, opt = args
    net = ContactNetwork.from_snapshot(snapshot, weight=opt.weight, normalise=opt.normalise,
                                       include_walls=opt.include_walls, rattlers=opt.rattlers)
    row: dict[str, float] = {"time": float(snapshot.time), "step": float(snapshot.step),
                             "n_contacts": float(net.n_edges), "force_scale": float(net.scale)}
    dg = diagrams(net, maxdim=opt.maxdim)
    for k, d in enumerate(dg):
        for t in opt.thresholds:
            row[f"beta{k}_theta{t:g}"] = float(d.betti(t))
            row[f"S_c{k}_theta{t:g}"] = float(d.structure_size(t))
        row[f"TP{k}"] = d.total_persistence()
        row[f"count{k}"] = float(d.count())
        for rname in BIRTH_RANGES:
            row[f"TP{k}_{rname}"] = d.total_persistence(rname)
            row[f"count{k}_{rname}"] = float(d.count(rname))
    kept = [[(d.births, d.deaths, d.essential) for d in dg]]
    for sname, sub in zip(_slab_names(len(opt.slab_edges) - 1), net.slabs(opt.slab_edges, opt.length_scale)):
        n_p = sub.count("bead")
        row[f"{sname}_Np"] = float(n_p)
        sdg = diagrams(sub, maxdim=opt.maxdim)
        for k, d in enumerate(sdg):
            row[f"{sname}_TP{k}_per_Np"] = d.total_persistence() / n_p if n_p else math.nan
        kept.append([(d.births, d.deaths, d.essential) for d in sdg])
    return row, kept


def _distance_one(args) -> list[list[float]]:
    prev, cur, order, whole = args
    out = []
    for r, (region_prev, region_cur) in enumerate(zip(prev, cur)):
        if r == 0 and not whole:
            out.append([math.nan] * len(region_cur))
            continue
        out.append([wasserstein(PersistenceDiagram(k, *p), PersistenceDiagram(k, *c), order=order)
                    for k, (p, c) in enumerate(zip(region_prev, region_cur))])
    return out


def _map(fn, jobs: list, serial: bool, workers: int, stage: str, progress) -> list:
    """``[fn(j) for j in jobs]``, in worker processes unless ``serial``, reporting progress in order."""
    out = []
    if serial:
        it = map(fn, jobs)
        for r in it:
            out.append(r)
            if progress is not None:
                progress(stage, len(out), len(jobs))
        return out
    # Pairs one by one: a whole-bed distance takes seconds, so progress should move per pair.
    chunk = 1 if stage == "distances" else max(1, len(jobs) // (4 * workers))
    with ProcessPoolExecutor(mp_context=_process_context(), max_workers=workers) as ex:
        for r in ex.map(fn, jobs, chunksize=chunk):
            out.append(r)
            if progress is not None:
                progress(stage, len(out), len(jobs))
    return out


def analyse_run(snapshots: Iterable, pull_forces: Sequence[float] | np.ndarray | None = None, *,
                thresholds: Sequence[float] = (0.5, 1.0, 2.5), weight: str = "normal",
                normalise: str | float = "mean_normal", include_walls: bool = False,
                rattlers: str = "keep", slab_edges: Sequence[float] = SPEC_SLAB_EDGES,
                length_scale: float | None = None, maxdim: int = 1, order: float = 2.0,
                whole_distance: bool = True, workers: int | None = None, serial_below: int = 8,
                progress: Callable[[str, int, int], None] | None = None) -> Table:
    """Analyse a run into a table of persistence measures, one row per snapshot.

    Parameters
    ----------
    snapshots : iterable of Snapshot
        In time order.
    pull_forces : array of float, optional
        ``F_p`` per snapshot (column ``F_p``; NaN when omitted).
    thresholds : sequence of float
        Thresholds ``theta`` (in the weights' units) for ``beta_k`` and ``S_c``.
    weight, normalise, include_walls, rattlers
        Passed to :meth:`ContactNetwork.from_snapshot`.
    slab_edges : sequence of float
        Slab edges in units of ``length_scale`` (default: SPEC slabs, in ``D_i``).
    length_scale : float, optional
        Default ``granfail.scenes.INTRUDER_DIAMETER``.
    maxdim : int
        Highest homology dimension.
    order : float
        Wasserstein degree of the consecutive-snapshot distances.
    whole_distance : bool
        Also compute the distance for the whole network (column ``dW{k}``, else NaN). On by
        default; the costliest column (the whole bed's beta_1 diagram has thousands of points,
        about as long as POT's exact solver on it, see BENCHMARKS.md), so it can be switched off.
    workers : int, optional
        Worker processes (default: ``os.cpu_count()``); 1 runs serially.
    serial_below : int
        Runs serially when there are fewer snapshots than this (process start-up would dominate).
    progress : callable, optional
        Called as ``progress(stage, done, total)`` after each snapshot (stage ``"diagrams"``) and
        each consecutive pair (stage ``"distances"``).

    Returns
    -------
    Table
        Columns ``time``, ``step``, ``F_p``, ``n_contacts``, ``force_scale``;
        ``beta{k}_theta{t}``, ``S_c{k}_theta{t}``; ``TP{k}``, ``count{k}`` and their ``_strong``,
        ``_medium``, ``_weak`` parts; ``dW{k}`` (whole network, to the previous snapshot, NaN in
        the first row); per slab ``slab{s}_Np``, ``slab{s}_TP{k}_per_Np``, ``slab{s}_dW{k}_per_Np``.
    """
    snaps = list(snapshots)
    n = len(snaps)
    if pull_forces is not None:
        fp = np.asarray(pull_forces, dtype=np.float64).ravel()
        if fp.shape != (n,):
            raise ConfigError(f"pull_forces has {fp.size} values for {n} snapshots; give one per snapshot")
    else:
        fp = np.full(n, np.nan)
    edges = tuple(float(x) for x in check_slab_edges(slab_edges))
    opt = AnalysisOptions(tuple(float(t) for t in thresholds), weight, normalise, include_walls, rattlers,
                          edges, length_scale, int(maxdim), float(order), bool(whole_distance))
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise ConfigError(f"workers = {workers!r}; must be >= 1")
    serial = workers == 1 or n < serial_below
    jobs = [(s, opt) for s in snaps]
    results = _map(_analyse_one, jobs, serial, workers, "diagrams", progress)
    pair_jobs = [(results[k - 1][1], results[k][1], opt.order, opt.whole_distance) for k in range(1, n)]
    dists = _map(_distance_one, pair_jobs, serial, workers, "distances", progress)
    cols: dict[str, np.ndarray] = {"time": np.array([r[0]["time"] for r in results]),
                                   "step": np.array([int(r[0]["step"]) for r in results], dtype=np.int64),
                                   "F_p": fp}
    if n:
        for key in results[0][0]:
            if key not in ("time", "step"):
                cols[key] = np.array([r[0][key] for r in results], dtype=np.float64)
    slabs = _slab_names(len(edges) - 1)
    for k in range(opt.maxdim + 1):
        d = np.full(n, np.nan)
        d[1:] = [x[0][k] for x in dists]
        cols[f"dW{k}"] = d
        for s, sname in enumerate(slabs, start=1):
            d = np.full(n, np.nan)
            d[1:] = [x[s][k] for x in dists]
            n_p = cols.get(f"{sname}_Np", np.zeros(n))
            with np.errstate(invalid="ignore", divide="ignore"):
                cols[f"{sname}_dW{k}_per_Np"] = np.where(n_p > 0, d / np.where(n_p > 0, n_p, 1), np.nan)
    return Table(cols)
