"""Analysis of a stored run: the persistent-homology time series of its snapshots.

A thin layer over the run file (storage) and :mod:`granfail.ph` (analysis), so that neither has
to know the other: the run file stays a reader/writer of HDF5, ``ph`` stays free of files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import runlock
from .errors import ConfigError
from .runfile import RunFile


def analyse_run_file(run_file: str | Path | RunFile, *, csv: str | Path | None = None, write: bool = True,
                     workers: int | None = None, **options: Any):
    """Persistent-homology time series of the stored snapshots (:func:`granfail.ph.analyse_run`).

    Parameters
    ----------
    run_file : path or RunFile
    csv : path, optional
        Also write the table as CSV (not the run file itself).
    write : bool
        Store the table in the run file under ``analysis/ph_series`` (replacing an older one);
        the run file's lock is held meanwhile, so a run still writing it is not disturbed.
    workers : int, optional
        Worker processes (default: serial for a handful of snapshots, else all cores).
    **options
        Any keyword of :func:`granfail.ph.analyse_run` (thresholds, weight, slab_edges ...).

    Returns
    -------
    granfail.ph.timeseries.Table
    """
    rf = run_file if isinstance(run_file, RunFile) else RunFile(run_file)
    if csv is not None and Path(csv).resolve() == rf.path.resolve():
        raise ConfigError(f"the CSV output {str(csv)!r} is the run file itself; choose another path")
    if not write:
        return _analyse(rf, csv, workers, options, write=False)
    with runlock.holding(rf.path, "granfail analyse"):
        return _analyse(rf, csv, workers, options, write=True)


def _analyse(rf: RunFile, csv, workers, options, write: bool):
    from .ph.timeseries import analyse_run, write_table

    info = rf.snapshot_info()
    if not info:
        raise ConfigError(f"{str(rf.path)!r} holds no snapshots to analyse")
    options.setdefault("length_scale", rf.geometry["intruder_diameter"])
    table = analyse_run(rf.snapshots(), np.array([float(i.get("F_p", np.nan)) for i in info]),
                        workers=workers, **options)
    if write:
        with rf.open_append() as f:
            write_table(f.require_group("analysis"), table)
    if csv is not None:
        table.to_csv(csv)
    return table
