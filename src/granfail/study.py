"""Studies: a grid of independent runs submitted through a ``concurrent.futures.Executor``.

:func:`sweep` expands a grid (dotted config keys -> lists of values) over a base config, checks
every point's config before anything runs, and submits one :func:`run_point` per point to an
executor: a local ``ProcessPoolExecutor`` by default, or any other ``Executor`` such as
``dask.distributed.Client(...).get_executor()`` for a cluster. Each point runs in its own
folder; a point with a ``summary.json`` is done and skipped, a point with a run file is resumed
from its checkpoint, so an interrupted study picks up where it stopped. The results go to one
CSV table and a plot of ``F_pf`` against ``H`` per column diameter. :func:`sweeps` runs several
such studies in one folder through one executor, so that no worker idles between them.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import os
from ._processes import process_context as _process_context
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from . import config as _config
from .errors import ConfigError, StabilityError
from .runlock import RunFileBusyError

#: The grid of SPEC section 7: F_pf against H for both column diameters and both friction sets.
STUDY_GRID: dict[str, list[Any]] = {
    "scene.column_diameter": [1.49, 1.75],
    "scene.fill_height": [1.8, 2.4, 3.0, 3.6, 4.18],
    "scene.friction": ["table1", "low"],
}

POINTS_FILE = "study.json"
TABLE_FILE = "study.csv"
PLOT_FILE = "F_pf_vs_H.png"
#: Summary keys copied into the table, after the grid keys.
TABLE_KEYS = ("F_pf_first_motion", "F_pf_escape", "F0_N", "packing_fraction", "n_beads", "bed_height_Di",
              "status", "relax_status", "steps", "wall_s")



def grid_points(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Cartesian product of a grid (dotted keys -> lists), in a fixed order."""
    for key, values in grid.items():
        _config.get(_config.defaults(), key)  # unknown keys fail here, naming the key
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
            raise ConfigError(f"grid key {key!r} must map to a non-empty list of values, got {values!r}")
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def point_name(point: Mapping[str, Any]) -> str:
    """A folder name for a grid point, stable across sessions (readable part + short hash)."""
    text = json.dumps(point, sort_keys=True)
    readable = "_".join(f"{k.rsplit('.', 1)[-1]}-{v}" for k, v in point.items())
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "-" for ch in readable)[:80]
    return f"{safe}_{hashlib.sha1(text.encode()).hexdigest()[:8]}"


def config_differences(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    """Dotted keys whose values differ between two complete configs."""
    flat_a, flat_b = ({k: _config.get(c, k) for k in _config.all_keys()} for c in (a, b))
    return [k for k in flat_a if flat_a[k] != flat_b[k]]


def _check_reuse(cfg: Mapping[str, Any], stored: Mapping[str, Any], where: Path, backend: str | None) -> None:
    want = dict(cfg) if backend is None else {**cfg, "backend": backend}
    diff = config_differences(_config.validate(want), _config.validate(stored))
    # When the checkpoint interval changes, the result does not.
    diff = [k for k in diff if k != "output.checkpoint_wall_s"]
    if diff:
        shown = ", ".join(f"{k} = {_config.get(stored, k)!r} there, {_config.get(want, k)!r} here" for k in diff[:3])
        raise ConfigError(f"{str(where)!r} holds a run of another config ({shown}"
                          f"{', ...' if len(diff) > 3 else ''}): it is not reused; use another study folder or "
                          "--force to run the point again")


def run_point(cfg: Mapping[str, Any], out_dir: str, backend: str | None = None, force: bool = False) -> dict[str, Any]:
    """Run (or resume, or just read) one point; what the executor calls. Returns its summary.

    A finished or interrupted run in ``out_dir`` is reused only when its whole resolved config
    is this point's (else ConfigError, or with ``force`` the point runs again from scratch).
    """
    from . import protocol
    from .runfile import RunFile

    out = Path(out_dir)
    summary_path = out / protocol.SUMMARY_FILE
    run_path = out / protocol.RUN_FILE
    if force:
        return protocol.run(cfg, out, backend=backend, progress=False, overwrite=True)
    if summary_path.exists():
        summary = json.loads(summary_path.read_text())
        _check_reuse(cfg, summary["config"], out, backend)
        return summary
    if run_path.exists():
        try:
            rf = RunFile(run_path)
            stored = rf.config
        except ConfigError:
            stored = None  # an unreadable partial file (killed while created): start again
        if stored is not None:
            _check_reuse(cfg, stored, out, backend)
        try:
            if stored is not None and rf.finished:
                # Finished, but killed before summary.json was written next to it.
                summary = rf.summary
                summary_path.write_text(json.dumps(summary, indent=2) + "\n")
                return summary
            if stored is not None and rf.has_checkpoint:
                return protocol.resume(run_path, backend=backend, progress=False)
        except RunFileBusyError:
            raise
        except ConfigError:
            pass  # an unreadable partial file (killed while created): start the point again
    return protocol.run(cfg, out, backend=backend, progress=False, overwrite=True)


def sweep(base: Mapping[str, Any], grid: Mapping[str, Sequence[Any]], out_dir: str | Path, *,
          executor: Executor | None = None, max_workers: int | None = None, backend: str | None = None,
          on_result: Callable[[dict[str, Any]], None] | None = None, plot: bool = True,
          force: bool = False, tag: str | None = None) -> list[dict[str, Any]]:
    """Run every grid point as an independent run; write the table (and plot); return its rows.

    Parameters
    ----------
    base : mapping
        Validated base config (e.g. ``config.build(preset="study")``).
    grid : mapping of dotted key -> list
    out_dir : path
        Study folder: one sub-folder per point, plus ``study.json``, ``study.csv`` and the plot.
    executor : Executor, optional
        Where to run; default a ``ProcessPoolExecutor(max_workers)`` owned by this call.
    on_result : callable, optional
        Called with each finished row (e.g. to report progress).
    force : bool
        Run every point again, even one whose folder holds a finished run (default: a finished
        point is reused when its whole config matches, and refused when it does not).
    tag : str, optional
        Several grids sharing one folder (and so their common points' runs): the table files of
        this one are ``study-TAG.json``, ``study-TAG.csv`` (and the plot ``F_pf_vs_H-TAG.png``).
        To run several such grids through one pool at once, see :func:`sweeps`.
    """
    report = None if on_result is None else (lambda _tag, row: on_result(row))
    return sweeps([(tag, base, grid)], out_dir, executor=executor, max_workers=max_workers, backend=backend,
                  on_result=report, plot=plot, force=force)[0]


def sweeps(studies: Sequence[tuple[str | None, Mapping[str, Any], Mapping[str, Sequence[Any]]]],
           out_dir: str | Path, *, executor: Executor | None = None, max_workers: int | None = None,
           backend: str | None = None, on_result: Callable[[str | None, dict[str, Any]], None] | None = None,
           plot: bool = True, force: bool = False) -> list[list[dict[str, Any]]]:
    """Several studies sharing one folder, every point of all of them through one executor.

    Run one after another, studies of a few points each leave workers idle while the last point
    of each finishes (three points on two workers: a worker idles for a whole run); here the
    next study's points fill them. Points are submitted in the order given, so put the longest
    runs first for the pool to end together. A point in several studies runs once.

    Parameters
    ----------
    studies : sequence of ``(tag, base, grid)``
        As :func:`sweep`'s ``tag``, ``base`` and ``grid``; at most one tag ``None`` (the
        folder's ``study.json`` and ``study.csv``), the others distinct.
    on_result : callable, optional
        Called with the study's tag and each finished row.
    out_dir, executor, max_workers, backend, plot, force
        As for :func:`sweep`.

    Returns
    -------
    list of list of dict
        Each study's rows, in the order of ``studies``.
    """
    if max_workers is not None and (isinstance(max_workers, bool) or max_workers < 1):
        raise ConfigError(f"max_workers = {max_workers!r} must be an integer >= 1")
    tags = [t for t, _, _ in studies]
    for tag in tags:
        if tag is not None and (not isinstance(tag, str) or not tag
                                or not all(c.isalnum() or c in "-_." for c in tag)):
            raise ConfigError(f"tag = {tag!r} must be a non-empty name of letters, digits, '-', '_' or '.'")
    if len(set(tags)) != len(tags):
        raise ConfigError(f"tags {tags!r}: each study of a folder needs a tag of its own (one may be None)")
    out = Path(out_dir)
    # Every point of every study checked before any runs; a point shared by two studies runs
    # once, its row going to each (study s, row k) in ``targets[name]``.
    points = [grid_points(grid) for _, _, grid in studies]
    unique: dict[str, dict[str, Any]] = {}
    targets: dict[str, list[tuple[int, int]]] = {}
    for s, (tag, base, grid) in enumerate(studies):
        for k, (point, cfg) in enumerate(zip(points[s], check_grid(base, grid, backend))):
            name = point_name(point)
            diff = config_differences(unique[name], cfg) if name in unique else []
            if diff:
                raise ConfigError(f"grid point {point} of study {tag!r} has another config ({', '.join(diff[:3])}) "
                                  "than the same point of an earlier study: both would run in one folder")
            unique.setdefault(name, cfg)
            targets.setdefault(name, []).append((s, k))
    out.mkdir(parents=True, exist_ok=True)
    for (tag, base, grid), pts in zip(studies, points):
        (out / _table_files(tag)[0]).write_text(json.dumps(
            {"grid": dict(grid), "base": dict(base), "points": [{"name": point_name(p), "point": p} for p in pts]},
            indent=2, default=str) + "\n")
    own = executor is None
    if own:
        executor = ProcessPoolExecutor(mp_context=_process_context(), max_workers=max_workers or max(1, (os.cpu_count() or 2) // 2))
    rows: list[dict[int, dict[str, Any]]] = [{} for _ in studies]
    try:
        if not force:
            for name, cfg in unique.items():  # every reuse refused before any point runs
                _precheck_reuse(cfg, out / name, backend)
        futures = {executor.submit(run_point, cfg, str(out / name), backend, force): name
                   for name, cfg in unique.items()}
        from concurrent.futures import as_completed

        for fut in as_completed(futures):
            name = futures[fut]
            summary = fut.result()
            for s, k in targets[name]:
                row = {"name": name, **points[s][k], **{key: summary.get(key) for key in TABLE_KEYS}}
                rows[s][k] = row
                if on_result is not None:
                    on_result(tags[s], row)
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    tables = []
    for tag, got in zip(tags, rows):
        ordered = [got[k] for k in sorted(got)]
        _, table_file, plot_file = _table_files(tag)
        write_table(ordered, out / table_file)
        if plot:
            plot_study(ordered, out / plot_file)
        tables.append(ordered)
    return tables


def _table_files(tag: str | None) -> tuple[str, str, str]:
    """The points, table and plot files of a study (``tag`` None: the folder's main study)."""
    if tag is None:
        return POINTS_FILE, TABLE_FILE, PLOT_FILE
    return f"study-{tag}.json", f"study-{tag}.csv", f"F_pf_vs_H-{tag}.png"


def check_grid(base: Mapping[str, Any], grid: Mapping[str, Sequence[Any]],
               backend: str | None = None) -> list[dict[str, Any]]:
    """Every point's complete config, in grid order, each checked as a run would check it
    (keys, values, feasibility of the column, time step against the stable limit, backend).

    Nothing runs and nothing is written: a study script can check all its grids at once before
    hours of runs (:func:`sweep` does this first).

    Raises
    ------
    ConfigError, StabilityError
        Naming the first point that fails and why.
    """
    from .protocol.plan import make_plan

    configs = []
    for point in grid_points(grid):
        try:
            cfg = _config.merge(base, _config.nest(point))
            _config.check_feasible(cfg)
            make_plan(cfg, backend)   # time step and backend too: every error before any run
        except (ConfigError, StabilityError) as exc:
            raise type(exc)(f"grid point {point}: {exc}") from None
        configs.append(cfg)
    return configs


def _precheck_reuse(cfg: Mapping[str, Any], out: Path, backend: str | None) -> None:
    from . import protocol
    from .runfile import RunFile

    summary_path, run_path = out / protocol.SUMMARY_FILE, out / protocol.RUN_FILE
    if summary_path.exists():
        _check_reuse(cfg, json.loads(summary_path.read_text())["config"], out, backend)
    elif run_path.exists():
        try:
            stored = RunFile(run_path).config
        except ConfigError:
            return
        _check_reuse(cfg, stored, out, backend)


def write_table(rows: Iterable[Mapping[str, Any]], path: str | Path) -> None:
    """One CSV row per point."""
    rows = list(rows)
    if not rows:
        return
    fields = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def read_table(path: str | Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def plot_study(rows: Sequence[Mapping[str, Any]], path: str | Path) -> None:
    """``F_pf`` (escape, in F_0) against ``H`` (D_i), one line per column diameter and friction set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[tuple, list[tuple[float, float]]] = {}
    for r in rows:
        if r.get("F_pf_escape") is None:
            continue
        h = r.get("scene.fill_height", _config.defaults()["scene"]["fill_height"])
        dc = r.get("scene.column_diameter", _config.defaults()["scene"]["column_diameter"])
        fr = r.get("scene.friction", "table1")
        groups.setdefault((dc, fr), []).append((float(h), float(r["F_pf_escape"])))
    fig, ax = plt.subplots(figsize=(5, 4))
    for (dc, fr), pts in sorted(groups.items()):
        pts.sort()
        hs = sorted({p[0] for p in pts})
        means = [sum(v for h, v in pts if h == x) / sum(1 for h, _ in pts if h == x) for x in hs]
        line, = ax.plot(hs, means, "-o", label=f"D_c = {dc} D_i, friction {fr}")
        ax.plot([p[0] for p in pts], [p[1] for p in pts], ".", color=line.get_color(), alpha=0.5)
    ax.set_xlabel("H / D_i")
    ax.set_ylabel("F_pf / F_0 (escape)")
    ax.set_yscale("log")
    if groups:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
