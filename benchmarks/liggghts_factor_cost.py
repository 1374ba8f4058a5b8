"""What the LIGGGHTS backend's ``contact_distance_factor`` costs LIGGGHTS (issue: engine lead).

The backend sets ``neigh_modify contact_distance_factor`` (``script.CONTACT_DISTANCE_FACTOR``) so
that a pair that comes apart loses its shear history, as the model says (docs/liggghts.md,
"Where the engines differed"); the neighbour cutoff grows by the same 2 % of the radius sum. This
times LIGGGHTS on the settled 2,500-bead column of ``benchmarks/throughput.py`` with the factor at
LIGGGHTS's default (1) and at the backend's, in alternating blocks (a fresh LIGGGHTS run for each
block, 200 warm-up steps), and prints the ratio of the best blocks and of the means. It says how
far Numba/LIGGGHTS ratios measured before and after the change are comparable.

    python benchmarks/liggghts_factor_cost.py [--rounds 4] [--steps 1500]

Writes ``benchmarks/results/liggghts_factor_cost.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import columns  # noqa: E402
import machine  # noqa: E402

from granfail import Simulator  # noqa: E402
from granfail.backends.liggghts import script  # noqa: E402

RESULT = Path(__file__).resolve().parent / "results" / "liggghts_factor_cost.json"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--steps", type=int, default=1500)
    args = ap.parse_args(argv)
    scene = columns.load("column_2500")
    factors = (1.0, script.CONTACT_DISTANCE_FACTOR)
    blocks: dict[float, list[float]] = {f: [] for f in factors}
    kept = script.CONTACT_DISTANCE_FACTOR
    try:
        for _ in range(args.rounds):
            for f in factors:
                script.CONTACT_DISTANCE_FACTOR = f
                with Simulator.create("liggghts", scene, dt=columns.DT_REFERENCE, threads=1) as sim:
                    sim.step(200)
                    t0 = time.perf_counter()
                    sim.step(args.steps)
                    blocks[f].append(time.perf_counter() - t0)
    finally:
        script.CONTACT_DISTANCE_FACTOR = kept
    lo, hi = factors
    rec = {"cpu": machine.cpu_model(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "steps": args.steps, "rounds": args.rounds, "block_walls_s": {str(f): blocks[f] for f in factors},
           "ratio_best": min(blocks[hi]) / min(blocks[lo]), "ratio_mean": sum(blocks[hi]) / sum(blocks[lo])}
    RESULT.parent.mkdir(exist_ok=True)
    RESULT.write_text(json.dumps(rec, indent=1) + "\n")
    print("| contact_distance_factor | best block (s) | mean block (s) |\n|---|---|---|")
    for f in factors:
        print(f"| {f:g} | {min(blocks[f]):.3f} | {sum(blocks[f]) / len(blocks[f]):.3f} |")
    print(f"time with / without the factor: best {rec['ratio_best']:.3f}, mean {rec['ratio_mean']:.3f} "
          f"({rec['cpu']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
