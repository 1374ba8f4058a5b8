"""Do this machine's two cores add up? One single-thread run alone against two at once, one per core.

The two-thread goal of the engine (two threads at least 1.6x one) assumes that a second core
doubles what the machine can do. On a virtual machine the two "cores" may be the two hardware
threads of one physical core, which share its execution units: then no program gains 2x, and
vectorised code (which keeps the units busy) gains less than scalar code. This benchmark
measures that ceiling directly, with no threading in the picture: the settled 2,500-bead column
(as in ``throughput.py``) stepped by one single-thread process pinned to core 0, then by two such
processes at once, pinned to cores 0 and 1, for the Numba backend and (when installed) LIGGGHTS
on one MPI rank. The ratio "pair / alone" is the machine's combined throughput of two
independent runs over one run's: 2.0 for two real cores, near 1.0-1.4 for two hardware threads
of one core.

Usage::

    python benchmarks/core_sharing.py [--rounds 5] [--steps 1500]

The host's load drifts over seconds, so alone and pair take turns ``--repeats`` times and the
best of each is compared. Writes ``benchmarks/results/core_sharing.json`` (records with
``backend``, ``mode`` ("alone" or "pair"), ``repeat``, ``core``, ``particle_steps_per_s`` (per
process, best block), ``cpu``) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import granfail  # noqa: E402

from machine import cpu_model, write_results  # noqa: E402


_CHILD = """
import json, sys, time
sys.path.insert(0, {bench!r})
import columns
from granfail import Simulator
scene = columns.load("column_2500")
extra = {{"thread_fallback": False}} if {backend!r} == "numba" else {{}}
sim = Simulator.create({backend!r}, scene, dt=columns.DT_REFERENCE, threads=1, **extra)
sim.step(200)
print("ready", flush=True)
sys.stdin.readline()  # start together
walls = []
for _ in range({rounds}):
    t0 = time.perf_counter()
    sim.step({steps})
    walls.append(time.perf_counter() - t0)
sim.close()
print(json.dumps({{"n": sim.n_bodies, "walls": walls}}), flush=True)
"""


def _run(backend: str, cores: list[int], rounds: int, steps: int) -> list[dict]:
    """Start one single-thread child per core, let them all set up, then time them together."""
    code = _CHILD.format(bench=str(Path(__file__).resolve().parent), backend=backend, rounds=rounds, steps=steps)
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    procs = [subprocess.Popen(["taskset", "-c", str(c), sys.executable, "-c", code], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=env) for c in cores]
    for p in procs:
        while p.stdout.readline().strip() != "ready":
            if p.poll() is not None:
                raise RuntimeError(f"{backend} child failed to start (exit {p.returncode})")
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    out = []
    for core, p in zip(cores, procs):
        res = json.loads(p.stdout.read().strip().splitlines()[-1])
        p.wait()
        best = min(res["walls"])
        out.append({"core": core, "particle_steps_per_s": res["n"] * steps / best, "block_walls_s": res["walls"],
                    "n_particles": res["n"], "steps": steps, "rounds": rounds})
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="timed blocks per process (best is kept)")
    parser.add_argument("--steps", type=int, default=1500, help="steps per timed block")
    parser.add_argument("--repeats", type=int, default=3,
                        help="alone/pair measurements taking turns (the host's load drifts: best of each kept)")
    args = parser.parse_args(argv)
    if shutil.which("taskset") is None or (os.cpu_count() or 1) < 2:
        print("needs taskset and two cores")
        return 1
    backends = ["numba"] + (["liggghts"] if shutil.which("liggghts") and "liggghts" in granfail.available_backends()
                            else [])
    cpu = cpu_model()
    records = []
    for repeat in range(args.repeats):
        for backend in backends:
            for mode, cores in (("alone", [0]), ("pair", [0, 1])):
                records += [dict(r, backend=backend, mode=mode, repeat=repeat, cpu=cpu)
                            for r in _run(backend, cores, args.rounds, args.steps)]
    print("\n| backend | one process alone (best) | two at once: sum (best repeat) | two at once / one alone |")
    print("|---|---|---|---|")
    for backend in backends:
        alone = max(r["particle_steps_per_s"] for r in records if r["backend"] == backend and r["mode"] == "alone")
        pair = max(sum(r["particle_steps_per_s"] for r in records
                       if r["backend"] == backend and r["mode"] == "pair" and r["repeat"] == k)
                   for k in range(args.repeats))
        print(f"| {backend} | {alone:.3g} | {pair:.3g} | {pair / alone:.2f}x |")
    print(f"CPU: {cpu}")
    write_results("core_sharing", records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
