"""What every gallery script shares: its command line and the run files it needs.

Each script takes ``--quick`` (a small softened column: seconds), ``--backend`` (numba or
liggghts: the same script on either) and ``--out DIR`` (where its figure goes). The runs it
needs are made on first use and kept in ``DIR/runs/`` (or taken from ``--run RUN.h5``), so a
second script, or a second call, draws from the same files. Only granfail's public API is used.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files, not windows: the scripts run unattended too
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from granfail import config, protocol, study  # noqa: E402
from granfail.protocol import PHASES  # noqa: E402
from granfail.runfile import RunFile  # noqa: E402

__all__ = ["BIRTH_RANGE_COLOURS", "QUICK", "ensure_run", "mark_failure", "parser", "ph_table", "plt",
           "pull_until_escape", "run_config", "save", "study_folder", "study_grid", "study_run", "sweep_progress"]

#: One colour per birth range, kept across figures (SPEC section 6: strong > 2.5, medium 1-2.5,
#: weak < 1, in units of the mean normal force).
BIRTH_RANGE_COLOURS = {"strong": "#b2182b", "medium": "#ef8a62", "weak": "#67a9cf"}

#: The quick inputs: about 250 beads of 8 mm in a 1.75 D_i column filled to 1.5 D_i, moduli
#: / 1000, pulled at 20 N/s, a snapshot every F_0 (seconds on one core).
QUICK = {
    "seed": 1,
    "scene": {"column_diameter": 1.75, "fill_height": 1.5, "bead_diameter": 0.008, "youngs_scale": 1e-3},
    "simulation": {"dt": 2.5e-5, "threads": 1},
    "fill": {"mass_flow_rate": 1.0},
    "relax": {"ke_threshold": 1e-5, "max_time": 1.0},
    "pull": {"rate": 20.0, "out_rise": 0.3},
    "output": {"sample_interval": 0.05, "snapshot_every_force": 1.0, "map_forces": [0.0, 2.0, 4.0],
               "checkpoint_wall_s": 1000.0},
}


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true", help="tiny inputs (seconds), for a first look and the tests")
    p.add_argument("--backend", default="numba", choices=["numba", "liggghts"], help="simulator backend")
    p.add_argument("--out", type=Path, default=Path("gallery"), help="folder of the figure (and of the runs)")
    p.add_argument("--run", type=Path, help="use this run file instead of making one")
    return p


def run_config(quick: bool, **changes) -> dict:
    """The config of the script's run: the quick inputs, or the study preset on the reference
    column (full stiffness: its error against full fidelity is measured, `granfail config
    --preset study`), with a snapshot every F_0 and force maps."""
    if quick:
        cfg = config.merge(config.defaults(), QUICK)
    else:
        cfg = config.build(preset="study", overrides={"output.snapshot_every_force": 1.0,
                                                      "output.map_forces": [0.0, 10.0, 20.0, 30.0]})
    return config.merge(cfg, config.nest(changes)) if changes else cfg


def ensure_run(args: argparse.Namespace, name: str = "pullout", **changes) -> RunFile:
    """The run file the script draws from: ``--run``, else a finished run in DIR/runs/NAME, else
    made now (resumed if an earlier call was interrupted)."""
    if args.run is not None:
        return RunFile(args.run)
    folder = args.out / "runs" / f"{name}-{'quick' if args.quick else 'study'}-{args.backend}"
    return _finished_run(folder, run_config(args.quick, **changes), args.backend)


def study_grid(quick: bool) -> dict:
    """The grid of the study of SPEC section 7 (``failure_force_vs_height.py`` runs all of it):
    both column diameters, the filling heights, both friction sets, three fills each."""
    heights = [1.0, 1.5] if quick else list(study.STUDY_GRID["scene.fill_height"])
    return {"scene.column_diameter": [1.49, 1.75], "scene.fill_height": heights,
            "scene.friction": ["table1", "low"], "seed": [1, 2] if quick else [0, 1, 2]}


def study_folder(args: argparse.Namespace) -> Path:
    """Where the study's runs are kept: one sub-folder per grid point (``granfail.study.sweep``)."""
    return args.out / "runs" / f"study-{'quick' if args.quick else 'study'}-{args.backend}"


def study_run(args: argparse.Namespace, point: dict) -> RunFile:
    """The run of one point of :func:`study_grid` (keys in the grid's order): the study's own if
    it has made it, else made now in the study's folder, where the study will find it."""
    grid = study_grid(args.quick)
    if list(point) != list(grid) or any(point[k] not in grid[k] for k in grid):
        raise ValueError(f"{point} is not a point of the study grid {grid}")
    folder = study_folder(args) / study.point_name(point)
    return _finished_run(folder, run_config(args.quick, **point), args.backend)


def sweep_progress(what: str, n_points: int):
    """A callback for ``granfail.study.sweep``'s ``on_result``: one line per finished point (a
    study runs for hours; points already made are reported at once)."""
    import time

    started = time.perf_counter()
    done = []

    def report(row: dict) -> None:
        done.append(row)
        escape = row.get("F_pf_escape")
        wall = row.get("wall_s")
        print(f"{what} [{len(done)}/{n_points}] {row['name']}: F_pf at escape "
              f"{'-' if escape is None else f'{float(escape):.1f} F_0'}, run {'-' if wall is None else f'{float(wall):.0f} s'}"
              f" ({time.perf_counter() - started:.0f} s since start)", flush=True)

    return report


def _finished_run(folder: Path, cfg: dict, backend: str) -> RunFile:
    """The finished run in ``folder``: reused, resumed if an earlier call was interrupted, or made."""
    path = folder / protocol.RUN_FILE
    if path.exists():
        rf = RunFile(path)
        if rf.finished:
            return rf
        protocol.resume(path, backend=backend)
        return RunFile(path)
    protocol.run(cfg, folder, backend=backend, overwrite=True)
    return RunFile(path)


def pull_until_escape(rf: RunFile) -> np.ndarray:
    """Mask of the series samples of the pull up to escape (after it the force is held while the
    intruder leaves, so later samples pile up at one F_p)."""
    raw = rf.series
    escape_t = rf.events.get("escape", {}).get("time", np.inf)
    return (raw["phase"] == PHASES.index("pull")) & (raw["time"] <= escape_t)


def mark_failure(ax, rf: RunFile, to_force, legend: bool = False, color: str = "k") -> None:
    """Dotted line at the first-motion force, dashed at the escape force (``to_force``: N -> F_0)."""
    for event, style in (("first_motion", ":"), ("escape", "--")):
        if event in rf.events:
            ax.axvline(to_force(rf.events[event]["F_p"]), color=color, ls=style, lw=0.8,
                       label=event.replace("_", " ") if legend else None)


def ph_table(rf: RunFile, thresholds=(0.5, 1.0, 2.5), whole_distance: bool = False) -> dict[str, np.ndarray]:
    """The persistent-homology table of the run's snapshots (granfail.analysis), cached beside
    the run file so that several scripts (and second calls) compute it once."""
    from granfail.analysis import analyse_run_file

    tag = "-".join(f"{t:g}" for t in thresholds) + ("-w" if whole_distance else "")
    cache = rf.path.with_name(f"ph-{tag}.npz")
    if cache.exists() and cache.stat().st_mtime >= rf.path.stat().st_mtime:
        with np.load(cache) as z:
            return {k: z[k] for k in z.files}
    table = analyse_run_file(rf, write=False, thresholds=tuple(thresholds), whole_distance=whole_distance)
    columns = {name: np.asarray(table[name]) for name in table.names}
    np.savez(cache, **columns)
    return columns


def save(fig, args: argparse.Namespace, name: str) -> Path:
    """Write the figure as DIR/NAME.png (120 dpi) and say where."""
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{name}.png"
    fig.savefig(path, dpi=120)
    print(path)
    return path
