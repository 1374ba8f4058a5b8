"""Paired A/B timing of two builds of the Numba kernels, in one process, on the settled column.

On a shared virtual machine the speed of a process drifts by up to 1.4x over seconds (see
BENCHMARKS.md, "Selects instead of branches"), so timing two builds in two processes one after
the other measures the host as much as the code. This script loads the kernel modules of two
source trees as two packages, steps two copies of the settled 2,500-bead column (as in
``throughput.py``), one with each, in alternating blocks, and reports the median of the paired
block ratios (B over A) with its quartiles, and whether both copies ended in the same state.

Usage::

    python benchmarks/kernel_ab.py A B [--threads 1] [--blocks 40] [--steps 200]

where A and B are git revisions of this repository (``HEAD~1``) or folders holding a
``granfail`` package (``src``). The simulator of the checkout drives both; only the compiled
step (``run_steps``) differs, so the two builds must share ``run_steps``'s signature (the
creation of both copies uses B's kernels). Prints one line; writes nothing.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import columns  # noqa: E402

from granfail import Simulator  # noqa: E402
from granfail.backends.numba import simulator as numba_simulator  # noqa: E402
from granfail.backends.numba._cache_guard import KERNEL_MODULES  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def _kernel_package(source: str, where: Path, name: str):
    """The kernel modules of ``source`` (a folder with a granfail package, or a git revision)
    copied into the package ``name`` under ``where``; returns its step module."""
    pkg = where / name
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    folder = Path(source) / "granfail" / "backends" / "numba"
    for module in KERNEL_MODULES:
        target = pkg / f"{module}.py"
        if folder.is_dir():
            shutil.copy(folder / f"{module}.py", target)
        else:
            blob = subprocess.run(["git", "-C", str(REPO), "show", f"{source}:src/granfail/backends/numba/{module}.py"],
                                  capture_output=True, text=True)
            if blob.returncode:
                raise SystemExit(f"{source}: no kernel module {module}.py ({blob.stderr.strip()})")
            target.write_text(blob.stdout)
    return importlib.import_module(f"{name}.step")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", help="build A: a git revision or a folder holding granfail/")
    parser.add_argument("b", help="build B: the same")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--blocks", type=int, default=40, help="blocks per build (alternating)")
    parser.add_argument("--steps", type=int, default=200, help="steps per block")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        sys.path.insert(0, tmp)
        kernels = [_kernel_package(src, Path(tmp), f"kernels_{tag}") for src, tag in ((args.a, "a"), (args.b, "b"))]
        scene = columns.load("column_2500")
        sims = []
        for _ in kernels:
            numba_simulator.step = kernels[1]  # creation computes forces: B's signature
            sim = Simulator.create("numba", scene, dt=columns.DT_REFERENCE, threads=args.threads,
                                   thread_fallback=False)
            sim.step(200)  # (compiles, warms up)
            sims.append(sim)
        walls: list[list[float]] = [[], []]
        for block in range(args.blocks):
            for k in ((0, 1) if block % 2 == 0 else (1, 0)):
                numba_simulator.step = kernels[k]
                t0 = time.perf_counter()
                sims[k].step(args.steps)
                walls[k].append(time.perf_counter() - t0)
    us = np.array(walls) / args.steps * 1e6
    ratio = us[1] / us[0]
    same = all(np.array_equal(getattr(sims[0], a), getattr(sims[1], a)) for a in ("x", "v", "w"))
    print(f"threads={args.threads}  A {args.a}: best {us[0].min():.1f}, median {np.median(us[0]):.1f} us/step | "
          f"B {args.b}: best {us[1].min():.1f}, median {np.median(us[1]):.1f} us/step | B/A paired median "
          f"{np.median(ratio):.3f} (quartiles {np.percentile(ratio, 25):.3f}-{np.percentile(ratio, 75):.3f}) | "
          f"same state: {same}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
