"""Throughput of the DEM backends on the settled pull-out column (issue: engine performance).

Times the near-static settled column of SPEC section 1 (about 2,500 beads, real moduli,
dt = 5e-7 s) and a column scaled to about 25,000 beads, with 1 and 2 threads (Numba) or MPI ranks
(LIGGGHTS, when the ``liggghts`` binary is on PATH), all in one invocation, and prints
particle-steps per second and the Numba/LIGGGHTS ratio. JIT compile time with a cold and a warm
cache is measured in fresh subprocesses.

Usage::

    python benchmarks/throughput.py            # both columns
    python benchmarks/throughput.py --quick    # only the 2,500-bead column (under 3 minutes)

Writes ``benchmarks/results/throughput.json``: a list of records with ``backend``,
``n_particles``, ``threads``, ``steps``, ``wall_s``, ``particle_steps_per_s`` (and more).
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


def time_backend(backend: str, scene, threads: int, steps: int, warmup: int) -> dict:
    sim = Simulator.create(backend, scene, dt=columns.DT_REFERENCE, threads=threads)
    try:
        sim.step(warmup)
        snap = sim.snapshot()
        t0 = time.perf_counter()
        sim.step(steps)
        wall = time.perf_counter() - t0
        n = sim.n_bodies
        rec = {"backend": backend, "n_particles": int(n), "threads": threads, "steps": steps, "wall_s": wall,
               "particle_steps_per_s": n * steps / wall, "contacts": len(snap.contacts)}
        if backend == "numba":
            rec["neighbour_rebuilds"] = int(sim.rebuilds)
        return rec
    finally:
        sim.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the 2,500-bead column")
    parser.add_argument("--steps", type=int, default=None, help="timed steps per run")
    parser.add_argument("--no-compile", action="store_true", help="skip the JIT compile-time probe")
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
        steps = args.steps or (4000 if name == "column_2500" else 1000)
        for backend in ["numba"] + (["liggghts"] if have_liggghts else []):
            for threads in (1, 2):
                rec = time_backend(backend, scene, threads, steps, warmup=200)
                rec["scene"] = name
                if backend == "numba" and ct:
                    rec["compile_cold_cache_s"] = ct["cold_cache"]
                    rec["compile_warm_cache_s"] = ct["warm_cache"]
                records.append(rec)
                print(f"{name:13s} {backend:8s} threads={threads}  {rec['particle_steps_per_s']:12.4g} "
                      f"particle-steps/s  ({rec['wall_s']:.2f} s for {steps} steps)", flush=True)
    timed = records
    print("\n| scene | backend | threads/ranks | particles | steps | wall s | particle-steps/s | vs LIGGGHTS |")
    print("|---|---|---|---|---|---|---|---|")
    for r in timed:
        ref = [q for q in timed if q["backend"] == "liggghts" and q["scene"] == r["scene"]
               and q["threads"] == r["threads"]]
        ratio = f"{r['particle_steps_per_s'] / ref[0]['particle_steps_per_s']:.2f}x" if ref else "n/a"
        print(f"| {r['scene']} | {r['backend']} | {r['threads']} | {r['n_particles']} | {r['steps']} | "
              f"{r['wall_s']:.2f} | {r['particle_steps_per_s']:.3g} | {ratio} |")
    RESULTS.mkdir(exist_ok=True)
    machine = {"machine": platform.machine(), "processor": platform.processor(), "cpus": os.cpu_count(),
               "python": platform.python_version(), "granfail": granfail.__version__}
    for r in records:
        r["machine"] = machine
    (RESULTS / "throughput.json").write_text(json.dumps(records, indent=2))
    print(f"\nwrote {RESULTS / 'throughput.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
