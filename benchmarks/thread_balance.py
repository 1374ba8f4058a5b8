"""The balance of the chunks between threads against the even split, over minutes of a shared host.

The option ``SimulatorOptions.thread_balance=True`` moves the split of the bodies between two
threads towards each thread's measured speed (docs/engine.md, "Balance of the chunks between
threads"; on by default until this benchmark's first run). Short checks of it gave anything from
-12 % to +14 % against the even split, because the host's two vCPUs change speed from minute to
minute. This benchmark runs long enough to see the distribution: three simulators of the settled column in one process (one thread; two
threads balanced; two threads, even split) take blocks of steps in turn, the order rotated each
round, for a given number of minutes.

It reports the paired ratio balanced / even (time per step; below 1: the balance is faster) over
all rounds, its quartiles, the share of rounds the balance won, and the same split by how much
two threads gained over one in that round (the host quiet or not), and writes
``benchmarks/results/thread_balance.json`` (every round's times and the balancer's share of
thread 0, with ``cpu``).

Usage::

    python benchmarks/thread_balance.py [--minutes 20] [--steps 1000]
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

from granfail import Simulator  # noqa: E402

RESULTS = Path(__file__).parent / "results"
CASES = ("one thread", "balanced", "even split")


def summary(rounds: list[dict]) -> dict:
    """Paired statistics of balanced / even over ``rounds`` (each with the three cases' us/step)."""
    ratio = np.array([r["balanced"] / r["even split"] for r in rounds])
    gain = np.array([r["one thread"] / min(r["balanced"], r["even split"]) for r in rounds])
    out = {"rounds": len(rounds), "median_ratio": float(np.median(ratio)),
           "quartiles": [float(q) for q in np.percentile(ratio, [25, 75])],
           "balance_won": float(np.mean(ratio < 1.0)),
           "mean_ratio": float(np.mean(ratio)),
           "two_over_one_median": float(np.median(gain))}
    # by the host's state: rounds where two threads gained less than 1.4x one are a busy host
    for name, sel in (("two_threads_gained_1.4x_or_more", gain >= 1.4), ("two_threads_gained_less", gain < 1.4)):
        out[name] = {"rounds": int(sel.sum()),
                     "median_ratio": float(np.median(ratio[sel])) if sel.any() else None,
                     "balance_won": float(np.mean(ratio[sel] < 1.0)) if sel.any() else None}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=20.0, help="how long to run (wall minutes)")
    parser.add_argument("--steps", type=int, default=1000, help="steps per block")
    args = parser.parse_args(argv)
    if args.minutes <= 0 or args.steps < 50:
        raise SystemExit(f"--minutes must be > 0 (got {args.minutes}) and --steps >= 50 (got {args.steps}; "
                         "the balancer updates after calls of 50 steps or more)")
    column = columns.load("column_2500")
    opts = {"one thread": dict(threads=1), "balanced": dict(threads=2, thread_balance=True),
            "even split": dict(threads=2, thread_balance=False)}
    sims = {name: Simulator.create("numba", column, dt=columns.DT_REFERENCE, thread_fallback=False, **opts[name])
            for name in CASES}
    for sim in sims.values():
        sim.step(2000)  # compiles, warms up, tunes the skin, lets the balancer settle
    rounds: list[dict] = []
    start = time.perf_counter()
    end = start + 60.0 * args.minutes
    order = list(CASES)
    while time.perf_counter() < end:
        row = {"t_s": round(time.perf_counter() - start, 2)}
        for name in order:
            t0 = time.perf_counter()
            sims[name].step(args.steps)
            row[name] = round((time.perf_counter() - t0) / args.steps * 1e6, 2)
        row["share0"] = round(float(sims["balanced"]._chunk_balancer.shares[0]), 4)
        rounds.append(row)
        order = order[1:] + order[:1]
        if len(rounds) % 200 == 0:
            s = summary(rounds)
            print(f"{row['t_s']:7.0f} s  {s['rounds']:5d} rounds  balanced/even median {s['median_ratio']:.3f} "
                  f"(won {100 * s['balance_won']:.0f} %)  two/one {s['two_over_one_median']:.2f}x", flush=True)
    s = summary(rounds)
    cpu = cpu_model()
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"\n{cpu}, {stamp}, {len(rounds)} rounds of {args.steps} steps per case over {args.minutes:g} min")
    print("| rounds | balanced / even, median (quartiles) | balance faster in | two threads over one, median |")
    print("|---|---|---|---|")
    print(f"| all {s['rounds']} | {s['median_ratio']:.3f} ({s['quartiles'][0]:.3f}-{s['quartiles'][1]:.3f}) | "
          f"{100 * s['balance_won']:.0f} % | {s['two_over_one_median']:.2f}x |")
    for key, label in (("two_threads_gained_1.4x_or_more", "two threads >= 1.4x one"),
                       ("two_threads_gained_less", "two threads < 1.4x one")):
        part = s[key]
        if part["rounds"]:
            print(f"| {label}: {part['rounds']} | {part['median_ratio']:.3f} | {100 * part['balance_won']:.0f} % | |")
    RESULTS.mkdir(exist_ok=True)
    record = {"cpu": cpu, "threads": 2, "when": stamp, "steps": args.steps, "minutes": args.minutes,
              "summary": s, "rounds": rounds}
    # (one line per round: thousands of them)
    text = json.dumps({k: v for k, v in record.items() if k != "rounds"}, indent=1)[:-2]
    text += ',\n "rounds": [\n' + ",\n".join(json.dumps(r) for r in rounds) + "\n ]\n}\n"
    (RESULTS / "thread_balance.json").write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
