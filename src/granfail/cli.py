"""The ``granfail`` command line: run, resume, fork, export, info, sweep, plot, analyse, config.

Exit status: 0 on success, 2 for a bad command line or configuration (reported before any
simulation starts), 1 when a run fails while simulating (e.g. a numerical blow-up).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Sequence

from .errors import BackendNotAvailableError, ConfigError, GranfailError, StabilityError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="granfail", description="DEM pull-out of an intruder from a granular column.")
    sub = p.add_subparsers(dest="command", required=True)

    def config_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("config", nargs="?", help="config TOML file (keys not given take the preset's or defaults)")
        sp.add_argument("--preset", help="named preset: demo, reference, study")
        sp.add_argument("--seed", type=int, help="random seed (same as --set seed=N)")
        sp.add_argument("--backend", help="simulator backend (default: the config's, numba)")
        sp.add_argument("-s", "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. --set pull.rate=20 (repeatable)")

    r = sub.add_parser("run", help="run one pull-out experiment")
    config_args(r)
    r.add_argument("--out", help="output folder (run.h5 and summary.json); default runs/<preset or config name>")
    r.add_argument("--no-progress", action="store_true", help="no progress bars even on a terminal")
    r.add_argument("--force", action="store_true", help="replace a run file already in the output folder")

    rs = sub.add_parser("resume", help="continue an interrupted run from its last checkpoint")
    rs.add_argument("run_file")
    rs.add_argument("--backend")
    rs.add_argument("--checkpoint-every", type=float, metavar="SECONDS", help="wall seconds between checkpoints")
    rs.add_argument("--no-progress", action="store_true")

    fk = sub.add_parser("fork", help="pull the relaxed packing of a run again with other pull, output or "
                                     "time-step settings (the fill is not repeated)")
    fk.add_argument("run_file", help="a run file that reached the pull")
    fk.add_argument("-s", "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="a pull.*, output.*, simulation.dt/pull_dt/threads/chunk_steps/stability or "
                         "scene.tangential_cap/limit_damping key, e.g. --set pull.rate=5 (repeatable)")
    fk.add_argument("--out", required=True, help="output folder of the new run")
    fk.add_argument("--backend", default=None,
                    help="pull on this backend (default: the source's); the contact history starts at zero")
    fk.add_argument("--zero-history", action="store_true",
                    help="start the pull with zero contact history (the same-engine control of --backend)")
    fk.add_argument("--no-progress", action="store_true")
    fk.add_argument("--force", action="store_true", help="replace a run file already in the output folder")

    i = sub.add_parser("info", help="describe a run file")
    i.add_argument("run_file")
    i.add_argument("--json", action="store_true", help="print machine-readable JSON")
    i.add_argument("--config", action="store_true",
                   help="print the run's config as TOML (granfail run on it reproduces the run)")

    sw = sub.add_parser("sweep", help="run a grid of independent runs (a study)")
    config_args(sw)
    sw.add_argument("--grid", action="append", default=[], metavar="KEY=[V1, V2, ...]",
                    help="a grid axis, e.g. --grid 'scene.fill_height=[1.8, 3.0]' (repeatable); "
                         "default with --preset study: the SPEC section 7 grid")
    sw.add_argument("--out", required=True, help="study folder")
    sw.add_argument("--workers", type=int, help="local worker processes")
    sw.add_argument("--dask", metavar="ADDRESS", help="run on a Dask cluster at this scheduler address")
    sw.add_argument("--force", action="store_true",
                    help="run every point again (default: reuse finished points whose whole config matches)")

    pl = sub.add_parser("plot", help="plot the road to failure of a run (SPEC section 5 series against F_p)")
    pl.add_argument("run_file")
    pl.add_argument("--out", help="image file (default: road_to_failure.png next to the run file)")

    an = sub.add_parser("analyse", help="persistent-homology time series of a run's snapshots "
                                        "(stored in the run file under analysis/ph_series)")
    an.add_argument("run_file")
    an.add_argument("--csv", help="also write the table as CSV")
    an.add_argument("--thresholds", type=float, nargs="+", default=[0.5, 1.0, 2.5],
                    help="thresholds theta for beta_k and S_c (units of the mean normal force)")
    an.add_argument("--weight", choices=["normal", "tangential", "total"], default="normal")
    an.add_argument("--workers", type=int, help="worker processes")
    an.add_argument("--no-whole-distance", action="store_true",
                    help="skip the whole-bed d_W2 series (columns dW0, dW1; the slabs' are always computed)")

    ex = sub.add_parser("export", help="write a run's snapshots as VTK files for ParaView (open DIR/run.pvd)")
    ex.add_argument("run_file")
    ex.add_argument("--vtk", required=True, metavar="DIR", help="output folder of the .vtu files and run.pvd")
    ex.add_argument("--every", type=int, default=1, help="every N-th snapshot (the last one always)")

    c = sub.add_parser("config", help="print the resolved config as TOML (nothing runs)")
    config_args(c)
    c.add_argument("--keys", action="store_true", help="list every key with its default, allowed range and meaning")
    return p


def _build(args: argparse.Namespace) -> dict[str, Any]:
    from . import config

    overrides = list(args.overrides)
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    if args.backend:
        overrides.append(f'backend="{args.backend}"')
    if args.config is None and args.preset is None:
        raise ConfigError("give a config file or --preset NAME (presets: demo, reference, study; "
                          "'granfail config --keys' lists every key)")
    return config.build(path=args.config, preset=args.preset, overrides=overrides)


def _cmd_run(args: argparse.Namespace) -> int:
    from .protocol import PulloutRun

    cfg = _build(args)
    out = Path(args.out) if args.out else Path("runs") / (args.preset or Path(args.config).stem)
    run = PulloutRun.start(cfg, out, progress=False if args.no_progress else None, overwrite=args.force)
    print(f"granfail: run file {run.path}", file=sys.stderr)
    summary = run.run()
    _print_summary(summary)
    return EXIT_OK


def _cmd_resume(args: argparse.Namespace) -> int:
    from .protocol import PulloutRun

    run = PulloutRun.resume(args.run_file, backend=args.backend, checkpoint_wall_s=args.checkpoint_every,
                            progress=False if args.no_progress else None)
    print(f"granfail: resuming {run.path} at t = {run.sim.time:.6g} s ({run.state['phase']})", file=sys.stderr)
    _print_summary(run.run())
    return EXIT_OK


def _cmd_fork(args: argparse.Namespace) -> int:
    from .config import parse_override
    from .protocol import PulloutRun
    from .protocol.driver import RUN_FILE, check_fork_keys

    overrides = dict(parse_override(o) for o in args.overrides)
    check_fork_keys(overrides)
    src, out = Path(args.run_file).resolve(), Path(args.out) / RUN_FILE
    if not Path(args.run_file).is_file():
        raise ConfigError(f"run file {args.run_file!r} does not exist")
    if out.resolve() == src:
        raise ConfigError(f"--out {args.out!r} holds the source run file; choose another folder")
    if out.exists() and not args.force:
        raise ConfigError(f"{str(out)!r} already exists: choose another output folder, or replace it (--force)")
    run = PulloutRun.fork(args.run_file, args.out, overrides, progress=False if args.no_progress else None,
                          backend=args.backend, zero_history=args.zero_history)
    print(f"granfail: fork of {args.run_file} -> {run.path}", file=sys.stderr)
    _print_summary(run.run())
    return EXIT_OK


def _print_summary(s: dict[str, Any]) -> None:
    def f(x: Any) -> str:
        return "-" if x is None else (f"{x:.4g}" if isinstance(x, float) else str(x))

    print(f"status {f(s['status'])}; {s['n_beads']} beads, packing fraction {f(s['packing_fraction'])}, "
          f"bed height {f(s['bed_height_Di'])} D_i, F_0 = {f(s['F0_N'])} N")
    print(f"F_pf first motion {f(s['F_pf_first_motion'])} F_0, escape {f(s['F_pf_escape'])} F_0; "
          f"{s['steps']} steps, {f(s['wall_s'])} s wall ({s['backend']})")
    for w in s.get("warnings", []):
        print(f"warning: {w}")


def _cmd_info(args: argparse.Namespace) -> int:
    from .runfile import RunFile

    rf = RunFile(args.run_file)
    if args.config:
        print(rf.attrs["config_toml"], end="")
        return EXIT_OK
    info = {"path": str(rf.path), "backend": rf.backend, "created_utc": rf.attrs.get("created_utc"),
            "finished": rf.finished, "checkpoint": rf.checkpoint_info(), "n_samples": len(rf.series.get("time", [])),
            "n_snapshots": len(rf), "n_maps": len(rf.maps()), "geometry": rf.geometry, "events": rf.events,
            "summary": {k: v for k, v in (rf.summary or {}).items() if k not in ("config", "options")} or None}
    if args.json:
        print(json.dumps(info, indent=2, default=str))
        return EXIT_OK
    g = rf.geometry
    print(f"{rf.path}: granfail run file, backend {rf.backend}, created {info['created_utc']}")
    print(f"  column {g['column_diameter'] / g['intruder_diameter']:.3g} D_i, H = "
          f"{g['fill_height'] / g['intruder_diameter']:.3g} D_i, beads {g['bead_diameter'] * 1e3:.3g} mm")
    cp = info["checkpoint"]
    state = "finished" if rf.finished else (f"unfinished, checkpoint in phase {cp['phase']} at t = {cp['time']:.6g} s"
                                            if cp else "unfinished, no checkpoint")
    print(f"  {state}; {info['n_samples']} series samples, {info['n_snapshots']} snapshots, {info['n_maps']} maps")
    if rf.summary:
        _print_summary(rf.summary)
    return EXIT_OK


def _parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    from .config import parse_override

    grid = {}
    for item in items:
        key, value = parse_override(item)
        grid[key] = value if isinstance(value, list) else [value]
    return grid


def _cmd_sweep(args: argparse.Namespace) -> int:
    from . import study

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: must be at least 1")
    base = _build(args)
    grid = _parse_grid(args.grid)
    if not grid:
        if args.preset != "study":
            raise ConfigError("give at least one --grid KEY=[...] (or --preset study for the SPEC section 7 grid)")
        grid = dict(study.STUDY_GRID)
    executor = None
    client = None
    if args.dask:
        try:
            from dask.distributed import Client
        except ImportError:
            raise BackendNotAvailableError("--dask needs the optional extra: pip install 'granfail[dask]'") from None
        client = Client(args.dask)
        executor = client.get_executor()
    try:
        n = len(study.grid_points(grid))
        print(f"granfail: {n} runs in {args.out}", file=sys.stderr)
        rows = study.sweep(base, grid, args.out, executor=executor, max_workers=args.workers, backend=args.backend,
                           force=args.force,
                           on_result=lambda r: print(f"done {r['name']}: F_pf escape {r['F_pf_escape']}",
                                                     file=sys.stderr))
    finally:
        if client is not None:
            client.close()
    print(f"granfail: table {Path(args.out) / study.TABLE_FILE} ({len(rows)} rows)")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from .plots import plot_road_to_failure
    from .runfile import RunFile

    rf = RunFile(args.run_file)
    if "pull_start" not in rf.events:
        raise ConfigError(f"{args.run_file!r} has not reached the pull yet; nothing to plot")
    out = Path(args.out) if args.out else Path(args.run_file).with_name("road_to_failure.png")
    if out.is_dir():
        out = out / "road_to_failure.png"
    if not out.suffix:
        out = out.with_suffix(".png")
    if out.exists() and out.resolve() == Path(args.run_file).resolve():
        raise ConfigError(f"--out {str(out)!r} is the input run file; it would be overwritten. Choose another path")
    formats = _image_formats()
    if out.suffix[1:].lower() not in formats:
        raise ConfigError(f"--out {str(out)!r}: unknown image type {out.suffix!r}; allowed: "
                          f"{', '.join('.' + f for f in sorted(formats))}")
    _check_output_file(str(out), inputs=[args.run_file], what="--out")
    print(plot_road_to_failure(args.run_file, out))
    return EXIT_OK


def _cmd_analyse(args: argparse.Namespace) -> int:
    from .analysis import analyse_run_file
    from .runfile import RunFile

    rf = RunFile(args.run_file)
    if args.csv is not None:
        _check_output_file(args.csv, inputs=[args.run_file], what="--csv")
    bad = [t for t in args.thresholds if not (math.isfinite(t) and t >= 0)]
    if bad:
        raise ConfigError(f"--thresholds {bad[0]!r}: thresholds must be finite numbers >= 0 (units of the mean "
                          "normal force)")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: must be at least 1")
    import time

    start = time.perf_counter()

    def progress(stage: str, done: int, total: int) -> None:
        # One status line on stderr, rewritten in place; stdout keeps the result line only.
        print(f"\r{stage}: {done}/{total} ({time.perf_counter() - start:.0f} s)", end="" if done < total else "\n",
              file=sys.stderr, flush=True)

    table = analyse_run_file(rf, csv=args.csv, workers=args.workers, thresholds=tuple(args.thresholds),
                             weight=args.weight, whole_distance=not args.no_whole_distance, progress=progress)
    print(f"analysed {len(table)} snapshots in {time.perf_counter() - start:.1f} s -> "
          f"{args.run_file}:analysis/ph_series" + (f" and {args.csv}" if args.csv else ""))
    return EXIT_OK


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import export_vtk

    if args.every < 1:
        raise ConfigError(f"--every {args.every}: must be at least 1")
    if Path(args.vtk).exists() and Path(args.vtk).resolve() == Path(args.run_file).resolve():
        raise ConfigError(f"--vtk {args.vtk!r} is the input run file; give a folder")
    done = export_vtk(args.run_file, args.vtk, every=args.every)
    print(f"granfail: {done['snapshots']} snapshots -> {done['pvd']} ({len(done['files'])} files); open it in ParaView")
    return EXIT_OK


def _image_formats() -> set[str]:
    from matplotlib.figure import Figure

    return set(Figure().canvas.get_supported_filetypes())


def _check_output_file(path: str, *, inputs: Sequence[str], what: str) -> None:
    """Refuse an output path that is an input of the same command or cannot be written, before any work."""
    out = Path(path)
    for src in inputs:
        if Path(src).exists() and out.exists() and out.resolve() == Path(src).resolve():
            raise ConfigError(f"{what} {path!r} is the input {src!r}; it would be overwritten. Choose another path")
    if out.exists() and not out.is_file():
        raise ConfigError(f"{what} {path!r} exists and is not a regular file")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(f"{what} {path!r}: folder {str(folder)!r} does not exist")
    # Try it: permission bits do not tell (root, read-only or virtual file systems such as /proc).
    try:
        if out.exists():
            with open(out, "ab"):
                pass
        else:
            with open(out, "xb"):
                pass
            out.unlink()
    except OSError as exc:
        raise ConfigError(f"{what} {path!r} cannot be written: {exc.strerror or exc}") from None


def _cmd_config(args: argparse.Namespace) -> int:
    from . import config

    if args.keys:
        print(config.describe_keys())
        return EXIT_OK
    cfg = _build(args)
    if args.preset:
        notes = config.preset_notes(args.preset)
        print(f"# preset {args.preset!r}" + ("; measured on the reference column (benchmarks/fidelity.py):"
                                              if notes else ": not measured against full fidelity yet"))
        for line in notes:
            print(f"#   {line}")
    print(config.to_toml(cfg), end="")
    return EXIT_OK


def _after_interrupt(args: argparse.Namespace) -> str:
    """What an interrupted command leaves: a run file to resume, or nothing."""
    from .protocol.driver import RUN_FILE

    path = None
    if args.command == "resume":
        path = Path(args.run_file)
    elif args.command in ("run", "fork") and getattr(args, "out", None):
        path = Path(args.out) / RUN_FILE
    elif args.command == "run":
        path = Path("runs") / (args.preset or Path(args.config or "run").stem) / RUN_FILE
    if path is None:
        return "nothing was changed"
    try:
        from .runfile import RunFile

        if path.is_file() and RunFile(path).has_checkpoint:
            return f"resume with 'granfail resume {path}'"
    except GranfailError:
        pass
    return "it stopped before its run file held a checkpoint; nothing to resume (start it again)"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``granfail`` console script; returns the exit status."""
    args = _parser().parse_args(argv)
    commands = {"run": _cmd_run, "resume": _cmd_resume, "fork": _cmd_fork, "export": _cmd_export, "info": _cmd_info,
                "sweep": _cmd_sweep,
                "plot": _cmd_plot, "analyse": _cmd_analyse, "config": _cmd_config}
    try:
        return commands[args.command](args)
    except (ConfigError, StabilityError, BackendNotAvailableError) as exc:
        print(f"granfail: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except GranfailError as exc:
        print(f"granfail: run failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:
        # the reader went away (e.g. `granfail config --keys | head`): nothing left to tell
        sys.stderr.close()
        return EXIT_OK
    except KeyboardInterrupt:
        print(f"granfail: interrupted; {_after_interrupt(args)}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
