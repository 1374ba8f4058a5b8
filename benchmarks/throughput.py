"""Throughput of the DEM backends on the settled pull-out column (issue: engine performance).

Times the near-static settled column of SPEC section 1 (about 2,500 beads, real moduli,
dt = 5e-7 s) and a column scaled to about 25,000 beads, with 1 and 2 threads (Numba) or MPI ranks
(LIGGGHTS, when the ``liggghts`` binary is on PATH), all in one invocation, and prints
particle-steps per second and the Numba/LIGGGHTS ratio. JIT compile time with a cold and a warm
cache is measured in fresh subprocesses.

Usage::

    python benchmarks/throughput.py            # both columns
    python benchmarks/throughput.py --quick    # only the 2,500-bead column (under 3 minutes)

The Numba backend tunes its neighbour skin at run time (docs/engine.md); LIGGGHTS is timed at
its default skin (0.2 x the bead radius) and at 0.05 x, where the Numba skin ends on this column
and where LIGGGHTS is faster too, and the ratio is given against both (records carry ``skin``).

Each configuration is timed in ``--rounds`` blocks, the configurations taking turns, and its
best block is reported (the machine is shared: interleaving spreads the load over all of them,
the best block is the least disturbed one; the mean is recorded too).

Writes ``benchmarks/results/throughput.json``: a list of records with ``backend``,
``n_particles``, ``threads``, ``steps``, ``wall_s``, ``particle_steps_per_s`` (of the best
block) and more.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import granfail  # noqa: E402
from granfail import Simulator  # noqa: E402

import columns  # noqa: E402
from machine import cpu_model  # noqa: E402

RESULTS = Path(__file__).parent / "results"

_COMPILE_PROBE = """
import time
t0 = time.perf_counter()
from granfail import Simulator
from granfail import scenes
s, g = scenes.pullout_column(youngs_scale=1e-3)
sim = Simulator.create("numba", s.with_bodies(scenes.lattice_beads(s, g, 0.04)), dt=1.5e-5)
sim.step(10)
print(time.perf_counter() - t0)
"""


def compile_times() -> dict[str, float]:
    """Seconds to import, build and take the first steps with a cold and with a warm JIT cache."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold_cache", "warm_cache"):
            res = subprocess.run([sys.executable, "-c", _COMPILE_PROBE], env=env, capture_output=True, text=True,
                                 check=True)
            out[label] = float(res.stdout.strip().splitlines()[-1])
    return out


def _block(sim, steps: int) -> float:
    t0 = time.perf_counter()
    sim.step(steps)
    return time.perf_counter() - t0


def time_configs(scene, steps: int, warmup: int, rounds: int, have_liggghts: bool) -> list[dict]:
    """Best-of-``rounds`` timing of each backend and thread count, the configurations taking
    turns within every round so that the machine's load falls on all of them alike.

    Numba simulators stay alive between rounds; a LIGGGHTS run is started afresh each round
    (same settled scene, same warm-up) because idle MPI ranks busy-wait and would steal a core
    from the others.
    """
    # LIGGGHTS at its default skin (0.2 R, what the backend gives it) and at 0.05 R, the skin the
    # Numba backend tunes itself to on this column (LIGGGHTS gains from it too; a fair ratio
    # takes each engine at its best)
    small = 0.05 * float(np.min(scene.bodies.radii))
    configs = [("numba", 1, None), ("numba", 2, None)] + (
        [("liggghts", 1, None), ("liggghts", 2, None), ("liggghts", 1, small), ("liggghts", 2, small)]
        if have_liggghts else [])
    blocks: dict[tuple, list[float]] = {c: [] for c in configs}
    info: dict[tuple, dict] = {}
    alive = {}
    try:
        for _ in range(rounds):
            for config in configs:
                backend, threads, skin = config
                sim = alive.get(config)
                if sim is None:
                    # the asked count, always (the fallback to one thread is timed in busy_threads.py)
                    sim = Simulator.create(backend, scene, dt=columns.DT_REFERENCE, threads=threads, skin=skin,
                                           **({"thread_fallback": False} if backend == "numba" else {}))
                    sim.step(warmup)
                    info[config] = {"n_particles": int(sim.n_bodies),
                                    "contacts": len(sim.snapshot().contacts)}
                    if backend == "numba":
                        alive[config] = sim
                blocks[config].append(_block(sim, steps))
                info[config]["skin_m"] = float(sim._skin)  # (Numba's tuned skin: where it ended)
                if backend == "numba":
                    info[config]["neighbour_rebuilds"] = int(sim.rebuilds)
                    info[config]["skin"] = "tuned"
                else:
                    info[config]["skin"] = "default" if skin is None else "0.05 R"
                    sim.close()
    finally:
        for sim in alive.values():
            sim.close()
    records = []
    for config in configs:
        backend, threads, _ = config
        walls = blocks[config]
        n = info[config]["n_particles"]
        best = min(walls)
        records.append({"backend": backend, "threads": threads, "steps": steps, "wall_s": best,
                        "particle_steps_per_s": n * steps / best, "rounds": rounds, "block_walls_s": walls,
                        "mean_particle_steps_per_s": n * steps * len(walls) / sum(walls),
                        **info[config]})
    return records


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the 2,500-bead column")
    parser.add_argument("--steps", type=int, default=None, help="timed steps per run")
    parser.add_argument("--no-compile", action="store_true", help="skip the JIT compile-time probe")
    parser.add_argument("--rounds", type=int, default=3, help="timed blocks per configuration (best is kept)")
    args = parser.parse_args(argv)

    names = ["column_2500"] if args.quick else ["column_2500", "column_25000"]
    for name in names:
        if not (columns.DATA / f"{name}.npz").exists():
            print(f"preparing {name} (once; cached in benchmarks/data) ...", flush=True)
            dc, n = columns.COLUMNS[name]
            columns.prepare(name, dc, n)
    have_liggghts = shutil.which("liggghts") is not None and "liggghts" in granfail.available_backends()
    records = []
    ct: dict[str, float] = {}
    if not args.no_compile:
        ct = compile_times()
        print(f"JIT compile + first steps: cold cache {ct['cold_cache']:.1f} s, warm cache {ct['warm_cache']:.1f} s")
    for name in names:
        scene = columns.load(name)
        steps = args.steps or (1500 if name == "column_2500" else 300)
        for rec in time_configs(scene, steps, 200, args.rounds, have_liggghts):
            rec["scene"] = name
            if rec["backend"] == "numba" and ct:
                rec["compile_cold_cache_s"] = ct["cold_cache"]
                rec["compile_warm_cache_s"] = ct["warm_cache"]
            records.append(rec)
            print(f"{name:13s} {rec['backend']:8s} skin={rec['skin']:8s} threads={rec['threads']}  {rec['particle_steps_per_s']:12.4g} "
                  f"particle-steps/s  (best of {rec['rounds']} x {steps} steps: {rec['wall_s']:.2f} s; "
                  f"mean {rec['mean_particle_steps_per_s']:.4g})", flush=True)
    timed = records
    print("\n| scene | backend | skin | threads/ranks | particles | steps (best block) | wall s | particle-steps/s "
          "| vs LIGGGHTS (default skin) | vs LIGGGHTS (its faster skin) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in timed:
        lig = [q for q in timed if q["backend"] == "liggghts" and q["scene"] == r["scene"]
               and q["threads"] == r["threads"]]
        dflt = [q for q in lig if q["skin"] == "default"]
        ratio = f"{r['particle_steps_per_s'] / dflt[0]['particle_steps_per_s']:.2f}x" if dflt else "n/a"
        best = max((q["particle_steps_per_s"] for q in lig), default=None)
        ratio_best = f"{r['particle_steps_per_s'] / best:.2f}x" if best else "n/a"
        print(f"| {r['scene']} | {r['backend']} | {r['skin']} | {r['threads']} | {r['n_particles']} | {r['steps']} | "
              f"{r['wall_s']:.2f} | {r['particle_steps_per_s']:.3g} | {ratio} | {ratio_best} |")
    RESULTS.mkdir(exist_ok=True)
    machine = {"machine": platform.machine(), "processor": platform.processor(), "cpus": os.cpu_count(),
               "python": platform.python_version(), "granfail": granfail.__version__,
               "load_average": os.getloadavg()}
    cpu = cpu_model()
    print(f"CPU: {cpu}")
    for r in records:
        r["machine"] = machine
        r["cpu"] = cpu  # the model name as the OS reports it: a goal must hold on every kind met
    (RESULTS / "throughput.json").write_text(json.dumps(records, indent=2))
    print(f"\nwrote {RESULTS / 'throughput.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
