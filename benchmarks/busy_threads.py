"""Two threads on a busy machine: the Numba engine with and without its fallback to one thread.

Times the settled 2,500-bead column (as ``throughput.py``) with one thread, two threads with the
fallback off (``thread_fallback=False``: GNU OpenMP threads that spin while they wait) and two
threads with it on (the default), first as the machine is, then with every core kept busy by a
spinning process of this script's own. Each configuration runs in a fresh process (the OpenMP
pool is per process) for ``--rounds`` blocks; the best block is reported, and the mean.

Usage::

    python benchmarks/busy_threads.py            # about two minutes on 2 cores

Writes ``benchmarks/results/busy_threads.json`` and prints a table (particle-steps per second and
the ratio to one thread under the same load).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_model  # noqa: E402

RESULTS = Path(__file__).parent / "results"

_PROBE = """
import json, sys, time
sys.path.insert(0, {here!r})
from granfail import Simulator
import columns
threads, fallback, steps, rounds = {threads}, {fallback}, {steps}, {rounds}
sim = Simulator.create("numba", columns.load("column_2500"), dt=columns.DT_REFERENCE, threads=threads,
                       thread_fallback=fallback)
sim.step(100)
walls = []
for _ in range(rounds):
    t0 = time.perf_counter()
    sim.step(steps)
    walls.append(time.perf_counter() - t0)
print(json.dumps({{"n": sim.n_bodies, "walls": walls, "threads_in_use": sim.threads_in_use}}))
"""

#: (label, threads, fallback, steps per block when quiet, when busy)
CONFIGS = [("1 thread", 1, False, 3000, 1500), ("2 threads, no fallback", 2, False, 3000, 150),
           ("2 threads (fallback, default)", 2, True, 3000, 1500)]


def _hog(stop) -> None:
    while not stop.is_set():
        pass


def _run(threads: int, fallback: bool, steps: int, rounds: int) -> dict:
    code = _PROBE.format(here=str(Path(__file__).resolve().parent), threads=threads, fallback=fallback,
                         steps=steps, rounds=rounds)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="timed blocks per configuration")
    args = ap.parse_args(argv)
    import columns

    if not (columns.DATA / "column_2500.npz").exists():
        columns.prepare("column_2500", *columns.COLUMNS["column_2500"])
    records = []
    for load in ("as is", "busy"):
        hogs, stop = [], None
        if load == "busy":
            ctx = mp.get_context("spawn")
            stop = ctx.Event()
            hogs = [ctx.Process(target=_hog, args=(stop,), daemon=True) for _ in range(os.cpu_count() or 2)]
            for h in hogs:
                h.start()
            time.sleep(0.5)
        try:
            for label, threads, fallback, quiet_steps, busy_steps in CONFIGS:
                steps = busy_steps if load == "busy" else quiet_steps
                loadavg = os.getloadavg()[0]
                res = _run(threads, fallback, steps, args.rounds)
                best = min(res["walls"])
                records.append({"load": load, "hogs": len(hogs), "config": label, "threads": threads,
                                "thread_fallback": fallback, "steps": steps, "n_particles": res["n"],
                                "block_walls_s": res["walls"], "particle_steps_per_s": res["n"] * steps / best,
                                "mean_particle_steps_per_s": res["n"] * steps * len(res["walls"]) / sum(res["walls"]),
                                "threads_in_use": res["threads_in_use"], "load_average_before": loadavg})
                r = records[-1]
                print(f"{load:6s} {label:30s} {r['particle_steps_per_s']:10.3g} particle-steps/s "
                      f"(mean {r['mean_particle_steps_per_s']:.3g}; ran on {r['threads_in_use']} thread(s))", flush=True)
        finally:
            if stop is not None:
                stop.set()
                for h in hogs:
                    h.join(5)
    cpu = cpu_model()
    print("\n| load | configuration | particle-steps/s (best block) | mean | vs 1 thread | ran on |")
    print("|---|---|---|---|---|---|")
    for r in records:
        one = next(q for q in records if q["load"] == r["load"] and q["threads"] == 1)
        r["vs_one_thread"] = r["particle_steps_per_s"] / one["particle_steps_per_s"]
        r["cpu"] = cpu
        print(f"| {r['load']} ({r['hogs']} spinning processes) | {r['config']} | {r['particle_steps_per_s']:.3g} | "
              f"{r['mean_particle_steps_per_s']:.3g} | {r['vs_one_thread']:.2f}x | {r['threads_in_use']} |")
    print(f"CPU: {cpu}")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "busy_threads.json").write_text(json.dumps(records, indent=1) + "\n")
    print(f"wrote {RESULTS / 'busy_threads.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
