"""Two builds of the engine on the settled column at the same time, one per vCPU, swapped each round.

On a shared virtual machine the same build's step time moves by up to 1.6x from minute to minute,
and one vCPU can be slower than the other for minutes: runs of two builds one after the other
cannot resolve a change of a few per cent. Here the base build (``git archive`` of ``--base``,
default ``HEAD``) and the working tree run at the same time, each pinned to its own vCPU, and
swap vCPUs every round, so that the minute and the vCPU fall on both alike. Each run steps the
settled 2,500-bead column of ``throughput.py`` (``--blocks`` blocks of 500 steps after 3,000
warm-up steps) and reports its median and fastest block.

Usage::

    python benchmarks/ab_builds.py [--base REV] [--rounds 6] [--blocks 16] [--threads 1]

Prints one line per round and a summary (rounds the working tree was faster, by fastest block
and by median; median ratios), and writes ``benchmarks/results/ab_builds.json`` (with ``cpu``).
Needs two CPUs and ``taskset`` (util-linux) for the pinning; without them the runs share the CPUs.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_model, write_results  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

_CHILD = """
import json, sys, time
sys.path.insert(0, {bench!r})
import numpy as np
import granfail
assert granfail.__file__.startswith({src!r}), granfail.__file__
import columns
from granfail import Simulator
sim = Simulator.create("numba", columns.load("column_2500"), dt=columns.DT_REFERENCE, threads={threads},
                       thread_fallback=False)
sim.step({warmup})
t = []
for _ in range({blocks}):
    t0 = time.perf_counter()
    sim.step(500)
    t.append((time.perf_counter() - t0) / 500 * 1e6)
print(json.dumps({{"median_us": float(np.median(t)), "min_us": float(min(t))}}))
"""


def _child(src: Path, cache: Path, cpu: int | None, threads: int, blocks: int, warmup: int) -> subprocess.Popen:
    code = _CHILD.format(bench=str(ROOT / "benchmarks"), src=str(src), threads=threads, blocks=blocks,
                         warmup=warmup)
    cmd = [sys.executable, "-c", code]
    if cpu is not None:
        cmd = ["taskset", "-c", str(cpu)] + cmd
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _result(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"a timed run failed:\n{err[-2000:]}")
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD", help="git revision of the base build (default HEAD)")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--blocks", type=int, default=16)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--warmup", type=int, default=3000)
    args = ap.parse_args(argv)
    for name in ("rounds", "blocks", "threads"):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name} = {getattr(args, name)} must be >= 1")
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", args.base + "^{commit}"],
                         capture_output=True, text=True)
    if rev.returncode != 0:
        raise SystemExit(f"--base {args.base!r} is not a revision of this repository")
    pin = shutil.which("taskset") is not None and (os.cpu_count() or 1) >= 2
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = tmp / "base"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev.stdout.strip(), "src"], capture_output=True,
                                 check=True)
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive.stdout, check=True)
        builds = {"base": base / "src", "working tree": ROOT / "src"}
        caches = {k: tmp / f"cache-{i}" for i, k in enumerate(builds)}
        for k, src in builds.items():  # compile each once (own cache), untimed
            _result(_child(src, caches[k], None, args.threads, 1, 10))
        rounds = []
        for r in range(args.rounds):
            cpus = {"base": r % 2, "working tree": 1 - r % 2} if pin else {"base": None, "working tree": None}
            procs = {k: _child(src, caches[k], cpus[k], args.threads, args.blocks, args.warmup)
                     for k, src in builds.items()}
            res = {k: _result(p) for k, p in procs.items()}
            rounds.append({"cpus": cpus, **res})
            a, b = res["base"], res["working tree"]
            print(f"round {r + 1}: base {a['median_us']:.1f} (fastest {a['min_us']:.1f}) us/step on cpu {cpus['base']}, "
                  f"working tree {b['median_us']:.1f} (fastest {b['min_us']:.1f}) on cpu {cpus['working tree']}: "
                  f"ratio {b['median_us'] / a['median_us']:.3f} / {b['min_us'] / a['min_us']:.3f}", flush=True)
    by_min = [r["working tree"]["min_us"] / r["base"]["min_us"] for r in rounds]
    by_median = [r["working tree"]["median_us"] / r["base"]["median_us"] for r in rounds]
    summary = {"base": args.base, "rounds": len(rounds), "threads": args.threads, "pinned": pin,
               "faster_by_fastest_block": int(sum(x < 1.0 for x in by_min)),
               "faster_by_median": int(sum(x < 1.0 for x in by_median)),
               "median_ratio_fastest_block": float(np.median(by_min)),
               "median_ratio_median": float(np.median(by_median)), "cpu": cpu_model(), "round_results": rounds}
    print(f"working tree / base ({args.base}): fastest blocks {summary['median_ratio_fastest_block']:.3f} "
          f"(faster in {summary['faster_by_fastest_block']} of {len(rounds)} rounds), medians "
          f"{summary['median_ratio_median']:.3f} (faster in {summary['faster_by_median']}); CPU: {summary['cpu']}")
    write_results("ab_builds", summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
