"""Two threads over one on the settled column, beside the most two threads could give on this host.

The engine's goal is two threads at least 1.6x one thread on the settled 2,500-bead column. On a
virtual machine the second core may be slower than the first, or share a physical core or its
caches with it, by an amount that changes from minute to minute. So this benchmark measures, in
one process and in interleaved blocks (each pair of blocks seconds apart):

- ``column``: the settled column (as in ``throughput.py``) on one thread and on two, with the
  even split (the default) and with the balance of the chunks between threads on;
- ``twin``: two copies of the column 1 m apart, one per thread: the same work per thread with
  nothing shared between the threads (no crossing pairs, no shared bodies). Its two-thread
  gain is the most this host gave two threads of this code at that time: the ceiling. It still
  synchronises its threads at every step; two processes with a copy each gained more (1.93x
  against 1.58x in quiet minutes; BENCHMARKS.md, "Two processes against two threads").

Usage::

    python benchmarks/two_threads.py [--blocks 24] [--steps 1000]

Prints a table and writes ``benchmarks/results/two_threads.json`` (one record per case with its
median and best microseconds per step, and the paired median gains, with ``cpu``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import columns  # noqa: E402
from machine import cpu_model  # noqa: E402

from granfail import Bodies, Simulator  # noqa: E402
from granfail.backends.numba import neighbours, stores  # noqa: E402

RESULTS = Path(__file__).parent / "results"


def twin_scene(scene):
    """The column and a copy of its bodies 1 m above it (no pair between the copies)."""
    b = scene.bodies
    up = b.positions + np.array([0.0, 0.0, 1.0])
    bodies = Bodies(np.vstack([b.positions, up]), np.concatenate([b.radii, b.radii]), b.materials + b.materials,
                    np.vstack([b.velocities, b.velocities]), np.vstack([b.angular_velocities, b.angular_velocities]),
                    np.concatenate([b.kinds, b.kinds]), dict(b.names))
    return scene.replace(bodies=bodies)


def _split_between_copies(sim, n_copy: int) -> None:
    """Make the twin's simulator split its bodies between the copies whatever its thread count
    (one chunk per copy; at every rebuild too)."""
    def split(nchunks: int) -> None:
        sim._chunks = neighbours.split_at(sim.pi, sim.pj, sim.n_bodies, [0, n_copy, 2 * n_copy])
        stores.mark_own_pairs(sim.pstore, sim._chunks[2])
        sim._chunk_cycles = np.zeros(2, np.uint64)
    sim._split_between_threads = split
    split(2)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=24, help="blocks per case (interleaved)")
    parser.add_argument("--steps", type=int, default=1000, help="steps per block")
    args = parser.parse_args(argv)
    column = columns.load("column_2500")
    twin = twin_scene(column)
    cases = {
        "column 1 thread": (column, dict(threads=1)),
        "column 2 threads": (column, dict(threads=2)),
        "column 2 threads, balanced": (column, dict(threads=2, thread_balance=True)),
        "twin 1 thread": (twin, dict(threads=1)),
        "twin 2 threads": (twin, dict(threads=2, thread_balance=False)),
    }
    sims = {}
    for name, (scene, opts) in cases.items():
        sims[name] = Simulator.create("numba", scene, dt=columns.DT_REFERENCE, thread_fallback=False, **opts)
        if name.startswith("twin"):
            _split_between_copies(sims[name], len(column.bodies))
        sims[name].step(2000)  # compiles, warms up, lets the balancer settle
    crossing = len(sims["twin 2 threads"]._chunks[2])
    if crossing:
        raise SystemExit(f"the twin's split should cut between the copies, but {crossing} pairs cross it")
    us = {name: [] for name in sims}
    order = list(sims)
    for block in range(args.blocks):
        for name in (order if block % 2 == 0 else order[::-1]):
            t0 = time.perf_counter()
            sims[name].step(args.steps)
            us[name].append((time.perf_counter() - t0) / args.steps * 1e6)
    us = {k: np.array(v) for k, v in us.items()}

    def gain(one: str, two: str) -> float:
        return float(np.median(us[one] / us[two]))

    engine = gain("column 1 thread", "column 2 threads")
    balanced = gain("column 1 thread", "column 2 threads, balanced")
    ceiling = gain("twin 1 thread", "twin 2 threads")
    cpu = cpu_model()
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"{cpu}, {stamp}, {args.blocks} blocks of {args.steps} steps per case")
    print(f"{'case':32s} {'median us/step':>15s} {'best':>8s}")
    for name, v in us.items():
        print(f"{name:32s} {np.median(v):15.0f} {v.min():8.0f}")
    print(f"two threads over one (paired medians): column {engine:.2f}x (balanced {balanced:.2f}x), "
          f"twin (the host's ceiling) {ceiling:.2f}x; column / ceiling {engine / ceiling:.2f}")
    records = [{"case": name, "median_us_per_step": float(np.median(v)), "best_us_per_step": float(v.min()),
                "blocks": args.blocks, "steps": args.steps, "n_particles": sims[name].n_bodies - 1}
               for name, v in us.items()]
    records.append({"case": "gains", "column_two_over_one": engine, "column_balanced_two_over_one": balanced,
                    "twin_two_over_one": ceiling, "column_over_ceiling": engine / ceiling,
                    "shares": [float(s) for s in sims["column 2 threads, balanced"]._chunk_balancer.shares]})
    for r in records:
        r.update(cpu=cpu, threads=2, when=stamp)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "two_threads.json").write_text(json.dumps(records, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
