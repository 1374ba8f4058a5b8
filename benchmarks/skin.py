"""The neighbour skin tuned at run time against the fixed 0.2 R, on the settled column and on a real pull.

The Numba backend tunes its skin while it runs (``backends/numba/skin_tuner.py``) unless one is
given; results do not depend on it. This benchmark times, in interleaved blocks in one process:

- ``column``: the settled 2,500-bead column of ``throughput.py``, on one thread and on two;
- with ``--run RUN.h5`` (repeatable; a run of the study or reference preset), the run itself
  from two of its checkpoints: ``pull_start`` (the packing as the force starts to rise) and the
  last one (for a finished run the end, the intruder on its way out: the fastest motion of a
  run; for an unfinished one wherever it stopped, e.g. the settling of a fresh fill). The states
  carry the pull's force ramp, so the blocks continue the real run.

Each case is timed with the fixed skin of before (0.2 x the bead radius) and with the tuned one,
after ``--warmup`` steps (the tuned skin narrows from 0.2 R in its first few thousand steps).

Usage::

    python benchmarks/skin.py [--run RUN.h5 ...] [--blocks 8] [--steps 1000]

Prints a table and writes ``benchmarks/results/skin.json`` (per case: median and best us per
step of each setting, paired median gain, listed pairs, rebuilds, final skin, ``cpu``).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import columns  # noqa: E402
from machine import cpu_model, write_results  # noqa: E402

from granfail import Simulator  # noqa: E402
from granfail.protocol.driver import scene_from_checkpoint  # noqa: E402
from granfail.protocol.plan import make_plan  # noqa: E402
from granfail import checkpoints  # noqa: E402
from granfail.runfile import RunFile, read_file  # noqa: E402
from granfail import config as _config  # noqa: E402



def column_cases(threads_list):
    scene = columns.load("column_2500")
    radius = float(np.min(scene.bodies.radii))
    for threads in threads_list:
        def make(skin, threads=threads):
            return Simulator.create("numba", scene, dt=columns.DT_REFERENCE, threads=threads,
                                    thread_fallback=False, skin=skin)
        yield f"column_2500, {threads} thread{'s' if threads > 1 else ''}", radius, make


def run_cases(path: Path):
    rf = RunFile(path)
    cfg = _config.validate(rf.config)
    plan = make_plan(cfg, "numba")
    for name in ("pull_start", "checkpoint"):
        ckpt = read_file(path, lambda f, name=name: checkpoints.read(f, name))
        if ckpt is None:
            if name == "checkpoint":
                raise SystemExit(f"{path}: no checkpoint (--run needs a run that has written one)")
            continue  # (a run still filling has no pull start yet)
        phase = ckpt["protocol"]["state"]["phase"]
        scene = scene_from_checkpoint(ckpt)
        opts = plan.options_for(phase)
        radius = float(np.min(scene.bodies.radii))

        def make(skin, ckpt=ckpt, scene=scene, opts=opts):
            sim = Simulator.create("numba", scene, replace(opts, skin=skin, threads=1, thread_fallback=False))
            sim.restore_state(ckpt["sim_state"])  # (with its skin, 0.2 R: where a tuned one starts)
            return sim
        if name == "pull_start":
            label = "pull start"
        elif phase in ("pull", "done"):
            label = "end of run (escaping)" if rf.finished else "last checkpoint, pulling"
        else:
            label = f"last checkpoint, {phase} phase"
        yield f"{path.parent.name[:40]}: {label}, 1 thread", radius, make


def time_case(make, radius, blocks, steps, warmup):
    sims = {"fixed 0.2 R": make(0.2 * radius), "tuned": make(None)}
    for s in sims.values():
        s.step(warmup)
    walls = {k: [] for k in sims}
    rebuilds0 = {k: s.rebuilds for k, s in sims.items()}
    for _ in range(blocks):
        for k, s in sims.items():
            t0 = time.perf_counter()
            s.step(steps)
            walls[k].append((time.perf_counter() - t0) / steps * 1e6)
    a, b = (np.array(walls[k]) for k in sims)
    out = {"blocks": blocks, "steps": steps, "warmup": warmup,
           "paired_median_gain": float(np.median(a / b))}
    for k, s in sims.items():
        out[k] = {"median_us_per_step": float(np.median(walls[k])), "best_us_per_step": float(min(walls[k])),
                  "listed_pairs": int(len(s.pi)), "rebuilds_in_blocks": int(s.rebuilds - rebuilds0[k]),
                  "skin_over_radius": float(s._skin / radius), "block_us_per_step": walls[k]}
    same = all(np.array_equal(getattr(sims["fixed 0.2 R"], n), getattr(sims["tuned"], n)) for n in ("x", "v", "w"))
    out["bit_identical"] = bool(same)
    for s in sims.values():
        s.close()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, action="append", default=[],
                    help="a run file to take real states from (its pull start and last checkpoint); repeatable")
    ap.add_argument("--blocks", type=int, default=8)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=3000)
    args = ap.parse_args(argv)
    cases = list(column_cases([1, 2]))
    for path in args.run:
        cases += list(run_cases(path))
    records = []
    for label, radius, make in cases:
        rec = {"case": label, **time_case(make, radius, args.blocks, args.steps, args.warmup), "cpu": cpu_model()}
        records.append(rec)
        f, t = rec["fixed 0.2 R"], rec["tuned"]
        print(f"{label}: fixed {f['median_us_per_step']:.0f} us/step ({f['listed_pairs']} pairs, "
              f"{f['rebuilds_in_blocks']} rebuilds), tuned {t['median_us_per_step']:.0f} us/step "
              f"({t['listed_pairs']} pairs, {t['rebuilds_in_blocks']} rebuilds, skin {t['skin_over_radius']:.3f} R); "
              f"gain {rec['paired_median_gain']:.3f}x; bit-identical {rec['bit_identical']}", flush=True)
    print("\n| case | fixed 0.2 R: us/step (pairs, rebuilds) | tuned: us/step (pairs, rebuilds, skin) | paired gain |")
    print("|---|---|---|---|")
    for r in records:
        f, t = r["fixed 0.2 R"], r["tuned"]
        print(f"| {r['case']} | {f['median_us_per_step']:.0f} ({f['listed_pairs']}, {f['rebuilds_in_blocks']}) | "
              f"{t['median_us_per_step']:.0f} ({t['listed_pairs']}, {t['rebuilds_in_blocks']}, "
              f"{t['skin_over_radius']:.3f} R) | {r['paired_median_gain']:.2f}x |")
    print(f"CPU: {cpu_model()}")
    write_results("skin", records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
