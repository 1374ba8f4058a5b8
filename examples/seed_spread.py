"""Spread of F_pf over random fills of one scene (SPEC section 7), as a small study.

    python examples/seed_spread.py OUT_DIR [N_SEEDS] [--dask SCHEDULER_ADDRESS]

Runs go to local processes, or to a Dask cluster when an address is given.
"""

from __future__ import annotations

import argparse
import statistics

from granfail import config, study


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("n_seeds", type=int, nargs="?", default=4)
    p.add_argument("--dask")
    a = p.parse_args()
    executor = None
    if a.dask:
        from dask.distributed import Client

        executor = Client(a.dask).get_executor()
    rows = study.sweep(config.build(preset="study"), {"seed": list(range(a.n_seeds))}, a.out, executor=executor)
    esc = [r["F_pf_escape"] for r in rows if r["F_pf_escape"] is not None]
    first = [r["F_pf_first_motion"] for r in rows if r["F_pf_first_motion"] is not None]
    for name, v in (("first motion", first), ("escape", esc)):
        if len(v) > 1:
            print(f"F_pf {name}: mean {statistics.mean(v):.3g} F_0, sd {statistics.stdev(v):.3g} F_0 over {len(v)} fills")


if __name__ == "__main__":
    main()
