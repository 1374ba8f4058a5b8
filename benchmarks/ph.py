"""Benchmark of the force-network / persistent-homology half of granfail (issue 4).

Measures, on synthetic packings (``granfail.network.synthetic``):

1. diagrams (beta_0, beta_1) of networks of 2,500, 25,000 and 100,000 beads;
2. exact d_W2 between the diagrams of consecutive snapshots, side by side with GUDHI's POT-based
   exact distance (and hera's approximation) at 2,500 beads;
3. the full time-series analysis of a 200-snapshot run of 2,500 beads.

Run: ``python benchmarks/ph.py [--quick]``; writes ``benchmarks/results/ph.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from granfail.network import ContactNetwork
from granfail.network.synthetic import evolve, synthetic_run, synthetic_snapshot
from granfail.ph import analyse_run, diagrams, wasserstein


def best_of(fn, repeat: int) -> tuple[float, object]:
    """Smallest wall time of ``repeat`` calls (the least disturbed by other load), and the result."""
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def bench_diagrams(sizes, repeat):
    rows = []
    for n in sizes:
        # Many repeats for the small case: on a shared machine the minimum is the honest number.
        reps = repeat * 6 if n <= 2500 else repeat
        snap = synthetic_snapshot(n, seed=0)
        t_net, net = best_of(lambda: ContactNetwork.from_snapshot(snap), reps)
        t_dg, dg = best_of(lambda: diagrams(net), reps)
        rows.append(dict(beads=n, contacts=net.n_edges, beta0_points=len(dg[0]), beta1_points=len(dg[1]),
                         network_s=t_net, diagrams_s=t_dg))
        print(f"diagrams  {n:>7} beads  {net.n_edges:>7} contacts  H0 {len(dg[0]):>6}  H1 {len(dg[1]):>6}  "
              f"network {t_net * 1e3:8.1f} ms  diagrams {t_dg * 1e3:8.1f} ms", flush=True)
    return rows


def bench_distances(n, drifts, repeat):
    import gudhi.hera
    import gudhi.wasserstein

    rows = []
    s0 = synthetic_snapshot(n, seed=0)
    wasserstein(np.array([[2.0, 1.0]]), np.array([[2.5, 1.0]]))  # compile (numba cache) once
    for drift in drifts:
        s1 = evolve(s0, seed=1, drift=drift)
        a, b = (diagrams(ContactNetwork.from_snapshot(s)) for s in (s0, s1))
        for k in (0, 1):
            t_ours, w = best_of(lambda: wasserstein(a[k], b[k]), repeat)
            xa, xb = -a[k].as_array(), -b[k].as_array()
            t_pot, ref = best_of(lambda: gudhi.wasserstein.wasserstein_distance(
                xa, xb, order=2, internal_p=np.inf, keep_essential_parts=False), repeat)
            t_hera, h = best_of(lambda: gudhi.hera.wasserstein_distance(xa, xb, order=2, internal_p=np.inf,
                                                                         delta=0.01), repeat)
            rows.append(dict(beads=n, drift=drift, dim=k, points=(len(a[k]), len(b[k])), ours_s=t_ours,
                             pot_s=t_pot, hera_s=t_hera, speedup_vs_pot=t_pot / t_ours, d_w2=w, d_w2_pot=ref,
                             rel_diff=abs(w - ref) / ref, d_w2_hera=h))
            print(f"d_W2  drift {drift:<5} H{k} {len(a[k]):>5}/{len(b[k]):<5} points  ours {t_ours * 1e3:8.1f} ms  "
                  f"POT {t_pot * 1e3:8.1f} ms  ({t_pot / t_ours:4.1f}x)  hera {t_hera * 1e3:7.1f} ms  "
                  f"rel diff {abs(w - ref) / ref:.1e}", flush=True)
    return rows


def bench_series(n_snapshots, n, drift, workers):
    run = synthetic_run(n_snapshots, n, seed=0, drift=drift)
    t = time.perf_counter()
    table = analyse_run(run, pull_forces=np.linspace(0, 5, n_snapshots), workers=workers)
    dt = time.perf_counter() - t
    print(f"series  {n_snapshots} snapshots x {n} beads, drift {drift}, {workers} workers: {dt:.1f} s "
          f"({len(table.names)} columns)", flush=True)
    return dict(snapshots=n_snapshots, beads=n, drift=drift, workers=workers, seconds=dt,
                columns=len(table.names))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small sizes, one repeat (a smoke run)")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" / "ph.json"))
    args = p.parse_args()
    quick = args.quick
    result = dict(
        machine=dict(platform=platform.platform(), processor=platform.processor(), cpus=os.cpu_count(),
                     python=platform.python_version(), load_average_at_start=os.getloadavg()),
        diagrams=bench_diagrams([2500] if quick else [2500, 25000, 100000], 1 if quick else 5),
        distances=bench_distances(2500, [0.01] if quick else [0.01, 0.05], 1 if quick else 3),
        series=bench_series(10 if quick else 200, 2500, 0.01, os.cpu_count() or 1),
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
