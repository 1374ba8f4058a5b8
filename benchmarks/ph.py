"""Benchmark of the force-network / persistent-homology half of granfail (issue 4).

Measures, on synthetic packings (``granfail.network.synthetic``):

1. diagrams (beta_0, beta_1) of networks of 2,500, 25,000 and 100,000 beads;
2. exact d_W2 between the diagrams of consecutive snapshots, side by side with GUDHI's POT-based
   exact distance (and hera's approximation) at 2,500 beads;
3. the full time-series analysis of a 200-snapshot run of 2,500 beads;
4. (issue 12) exact d_W2 on a real run: every consecutive pair of pull snapshots, beta_0 and
   beta_1, whole bed and the five SPEC slabs, against POT (GUDHI), interleaved pair by pair (best
   of 3 below 1M pairs of points), and
   the pairs 10 F_0 apart (diagrams that moved a lot). The diagrams come from a demo run, cached
   in ``benchmarks/data/ph_real_run_diagrams.npz`` (``--run RUN.h5`` recomputes them from a run);
5. the exact bottleneck distance on the same pairs, against ``gudhi.bottleneck_distance`` (its
   default, near-exact mode; its exact mode, ``e=0``, is 20-30x slower on the whole bed).

Run: ``python benchmarks/ph.py [--quick] [--real-only] [--run RUN.h5]``; writes
``benchmarks/results/ph.json`` (``--real-only`` replaces only the real-run records).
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

from machine import cpu_model

REAL_RUN_CACHE = Path(__file__).parent / "data" / "ph_real_run_diagrams.npz"
REGIONS = ("whole", "slab0", "slab1", "slab2", "slab3", "slab4")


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


def real_run_diagrams(run: str | None) -> dict[str, np.ndarray]:
    """Diagrams (B, D rows; essential classes at D = 0) of every snapshot, whole bed and SPEC slabs,
    keys ``s{k}_{region}_d{dim}``, plus ``F_p`` (in F_0); cached in ``REAL_RUN_CACHE``."""
    if run is None and REAL_RUN_CACHE.exists():
        with np.load(REAL_RUN_CACHE) as z:
            return {k: z[k] for k in z.files}
    if run is None:
        raise SystemExit(f"no cached diagrams ({REAL_RUN_CACHE}); make a run (granfail run --preset demo "
                         "--out DIR) and pass --run DIR/run.h5")
    from granfail.network import SPEC_SLAB_EDGES
    from granfail.runfile import RunFile

    rf = RunFile(run)
    info = rf.snapshot_info()
    out = {"F_p": np.array([float(i.get("F_p", np.nan)) for i in info])}
    for k in range(len(info)):
        net = ContactNetwork.from_snapshot(rf.snapshot(k))
        subs = [net, *net.slabs(SPEC_SLAB_EDGES, rf.geometry["intruder_diameter"])]
        for region, sub in zip(REGIONS, subs):
            for dim, dg in enumerate(diagrams(sub, maxdim=1)):
                out[f"s{k}_{region}_d{dim}"] = dg.as_array()
    REAL_RUN_CACHE.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(REAL_RUN_CACHE, **out)
    return out


def bench_real_run(dg: dict[str, np.ndarray], far: float, max_pairs: int | None) -> list[dict]:
    """Ours against POT on consecutive pairs (and pairs ``far`` F_0 apart), interleaved."""
    import gudhi.wasserstein

    cpu = cpu_model()
    fp = dg["F_p"]
    pairs = real_run_pairs(fp, far, max_pairs)
    wasserstein(np.array([[2.0, 1.0]]), np.array([[2.5, 1.0]]))  # compile (numba cache) once
    rows = []
    for case, i, j in pairs:
        for region in REGIONS:
            for dim in (0, 1):
                a, b = dg[f"s{i}_{region}_d{dim}"], dg[f"s{j}_{region}_d{dim}"]
                # Interleaved, best of a few for the small diagrams (a busy machine's minimum is
                # the honest number; sub-millisecond calls are otherwise dominated by noise).
                ours, pot = np.inf, np.inf
                for _ in range(1 if len(a) * len(b) > 1_000_000 else 3):
                    t = time.perf_counter()
                    w = wasserstein(a, b)
                    ours = min(ours, time.perf_counter() - t)
                    t = time.perf_counter()
                    ref = gudhi.wasserstein.wasserstein_distance(-a, -b, order=2, internal_p=np.inf)
                    pot = min(pot, time.perf_counter() - t)
                rows.append(dict(case=case, region=region, dim=dim, snapshots=[i, j],
                                 F_p=[float(fp[i]), float(fp[j])], n_points=[len(a), len(b)], ours_s=ours,
                                 pot_s=pot, ratio=pot / ours, d_w2=w, d_w2_pot=float(ref),
                                 max_abs_error=abs(w - float(ref)), cpu=cpu))
        print(f"{case} {i}->{j} done; whole beta_1 {rows[-11]['n_points']} ours {rows[-11]['ours_s']:.3f} s "
              f"POT {rows[-11]['pot_s']:.3f} s", flush=True)
    return rows


def real_run_pairs(fp: np.ndarray, far: float, max_pairs: int | None) -> list[tuple[str, int, int]]:
    """Consecutive pairs, and every fourth snapshot against the first one ``far`` F_0 later."""
    ns = fp.size
    pairs = [("real_run_consecutive", k, k + 1) for k in range(ns - 1)][:max_pairs]
    for k in range(ns):
        later = np.flatnonzero(fp >= fp[k] + far)
        if later.size and (k % 4 == 0):
            pairs.append(("real_run_far", k, int(later[0])))
    return pairs


def bench_real_run_bottleneck(dg: dict[str, np.ndarray], far: float, max_pairs: int | None) -> list[dict]:
    """Our exact bottleneck distance against GUDHI's, interleaved, best of 3."""
    import gudhi

    from granfail.ph import bottleneck

    cpu = cpu_model()
    fp = dg["F_p"]
    bottleneck(np.array([[2.0, 1.0]]), np.array([[2.5, 1.0]]))  # compile (numba cache) once
    rows = []
    for case, i, j in real_run_pairs(fp, far, max_pairs):
        for region in REGIONS:
            for dim in (0, 1):
                a, b = dg[f"s{i}_{region}_d{dim}"], dg[f"s{j}_{region}_d{dim}"]
                ours, ref_t = np.inf, np.inf
                for _ in range(3):
                    t = time.perf_counter()
                    d = bottleneck(a, b)
                    ours = min(ours, time.perf_counter() - t)
                    t = time.perf_counter()
                    ref = float(gudhi.bottleneck_distance(-a, -b))
                    ref_t = min(ref_t, time.perf_counter() - t)
                rows.append(dict(case=case, region=region, dim=dim, snapshots=[i, j],
                                 n_points=[len(a), len(b)], ours_s=ours, gudhi_s=ref_t, ratio=ref_t / ours,
                                 d_b=d, d_b_gudhi=ref, max_abs_error=abs(d - ref), cpu=cpu))
    return rows


def summarise_real_run(rows: list[dict], ref_key: str = "pot_s") -> list[dict]:
    """Median and worst ratio against POT and the largest error, per case, region and dimension."""
    out = []
    for case in dict.fromkeys(r["case"] for r in rows):
        for region in REGIONS:
            for dim in (0, 1):
                sel = [r for r in rows if r["case"] == case and r["region"] == region and r["dim"] == dim]
                if not sel:
                    continue
                ratio = np.array([r["ratio"] for r in sel])
                s = dict(case=case, region=region, dim=dim, pairs=len(sel),
                         n_points=int(np.median([np.mean(r["n_points"]) for r in sel])),
                         ours_s=float(np.median([r["ours_s"] for r in sel])),
                         **{ref_key: float(np.median([r[ref_key] for r in sel]))},
                         ratio=float(np.median(ratio)), worst_ratio=float(ratio.min()),
                         max_abs_error=max(r["max_abs_error"] for r in sel), cpu=sel[0]["cpu"])
                out.append(s)
                print(f"{case:<22} {region:<6} beta_{dim}  {s['pairs']:>3} pairs  ~{s['n_points']:>5} points  "
                      f"median {s['ratio']:5.2f}x  worst {s['worst_ratio']:5.2f}x  max |err| "
                      f"{s['max_abs_error']:.1e}", flush=True)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small sizes, one repeat (a smoke run)")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" / "ph.json"))
    p.add_argument("--real-only", action="store_true", help="only the real-run case (other records are kept)")
    p.add_argument("--run", help="run file whose pull snapshots make the real-run case (default: the cache)")
    p.add_argument("--far", type=float, default=10.0, help="F_p gap (F_0) of the far pairs of the real run")
    args = p.parse_args()
    quick = args.quick
    out = Path(args.out)
    result = json.loads(out.read_text()) if args.real_only and out.exists() else {}
    result["machine"] = dict(platform=platform.platform(), processor=platform.processor(), cpu=cpu_model(),
                             cpus=os.cpu_count(), python=platform.python_version(),
                             load_average_at_start=os.getloadavg())
    if not args.real_only:
        result.update(
            diagrams=bench_diagrams([2500] if quick else [2500, 25000, 100000], 1 if quick else 5),
            distances=bench_distances(2500, [0.01] if quick else [0.01, 0.05], 1 if quick else 3),
            series=bench_series(10 if quick else 200, 2500, 0.01, os.cpu_count() or 1),
        )
    dg = real_run_diagrams(args.run)
    records = bench_real_run(dg, args.far, 3 if quick else None)
    result["real_run"] = dict(summary=summarise_real_run(records), records=records)
    print("bottleneck distance, ours against gudhi.bottleneck_distance:", flush=True)
    records = bench_real_run_bottleneck(dg, args.far, 3 if quick else None)
    result["real_run_bottleneck"] = dict(summary=summarise_real_run(records, "gudhi_s"), records=records)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
