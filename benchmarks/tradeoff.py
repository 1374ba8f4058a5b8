"""The speed-accuracy trade of the pull-out run: what cheaper settings cost in F_pf and packing.

Each variant changes one setting of a base run and is compared with the most faithful variant
that is affordable here (``--reference``). Variants:

- Young's moduli divided by 10, 100, 1000 (``scene.youngs_scale``), the time step scaled by the
  Rayleigh criterion (``dt = 5e-7 s / sqrt(youngs_scale)``); each is a full run (fill included);
- pull rates from 1 to 200 N/s, as forks of one packing (``granfail.protocol.fork``), so the
  rate's effect is seen without the packing's;
- a coarser neighbour skin (``simulation.skin`` in bead diameters), full runs;
- a second seed of the base packing, which gives the run-to-run spread against which the other
  deviations are to be read.

For every variant: wall time, steps, ``F_pf`` at first motion and escape (``F_0``), the packing
fraction, and the mean normal contact force ``F_n,a`` at a fixed pull force (``--at-force`` F_0),
and their relative deviation from the reference variant. Results go to
``benchmarks/results/tradeoff.json``, a Markdown table ``tradeoff.md`` and a plot ``tradeoff.png``.

Usage::

    python benchmarks/tradeoff.py --quick            # what fits in about an hour on 2 cores
    python benchmarks/tradeoff.py --youngs 1e-1 1e-2 1e-3 --rates 1 3 10 40 200 --skins 0.4 1.0
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from granfail import config, protocol
from granfail.runfile import RunFile

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"


def base_config(height: float, youngs: float, seed: int, skin: float | str, rate: float) -> dict[str, Any]:
    """The benchmark column: reference diameter and beads, a lower bed to stay affordable."""
    return config.build(preset="demo", overrides={
        "scene.fill_height": height, "scene.youngs_scale": youngs, "seed": seed,
        "simulation.skin": skin, "pull.rate": rate, "output.snapshot_every_force": 0.0,
        "output.checkpoint_wall_s": 120.0})


def full_run(args: tuple[str, dict[str, Any], str]) -> dict[str, Any]:
    name, cfg, out = args
    done = Path(out) / protocol.SUMMARY_FILE
    if REUSE and done.exists():
        summary = json.loads(done.read_text())
        return {"name": name, "kind": "full", "wall": summary["wall_s"], **_metrics(summary, out)}
    t = time.perf_counter()
    try:
        summary = protocol.run(cfg, out, progress=False, overwrite=True)
    except Exception as exc:  # a variant that breaks is a result too (e.g. too fast a pull)
        return _failed(name, "full", exc, cfg)
    return {"name": name, "kind": "full", "wall": time.perf_counter() - t, **_metrics(summary, out)}


def fork_run(args: tuple[str, str, float, str]) -> dict[str, Any]:
    name, source, rate, out = args
    t = time.perf_counter()
    try:
        summary = protocol.fork(source, out, {"pull.rate": rate}, progress=False)
    except Exception as exc:
        return _failed(name, "fork", exc, {"pull": {"rate": rate}})
    return {"name": name, "kind": "fork", "wall": time.perf_counter() - t, **_metrics(summary, out)}


def _failed(name: str, kind: str, exc: Exception, cfg: dict[str, Any]) -> dict[str, Any]:
    # Plain data only: some granfail exceptions do not survive pickling between processes.
    return {"name": name, "kind": kind, "wall": float("nan"), "status": f"failed: {type(exc).__name__}: {exc}"[:200],
            "F_pf_first_motion": None, "F_pf_escape": None, "packing_fraction": None, "n_beads": None,
            "F_n_a_at_force": None, "steps": 0, "dt": float("nan"),
            "youngs_scale": cfg.get("scene", {}).get("youngs_scale"), "rate": cfg.get("pull", {}).get("rate"),
            "skin": cfg.get("simulation", {}).get("skin"), "seed": cfg.get("seed"), "relax_status": None}


def _metrics(summary: dict[str, Any], out: str) -> dict[str, Any]:
    rf = RunFile(Path(out) / protocol.RUN_FILE)
    s = rf.series
    f0 = summary["F0_N"]
    pull = s["phase"] == protocol.PHASES.index("pull")
    at = AT_FORCE * f0
    k = np.flatnonzero(pull & (s["F_p"] >= at))
    fna = float(s["F_n_a"][k[0]] / f0) if k.size else float("nan")
    return {"F_pf_first_motion": summary["F_pf_first_motion"], "F_pf_escape": summary["F_pf_escape"],
            "packing_fraction": summary["packing_fraction"], "n_beads": summary["n_beads"],
            "F_n_a_at_force": fna, "steps": summary["steps"], "dt": summary["dt"],
            "youngs_scale": summary["config"]["scene"]["youngs_scale"], "rate": summary["pull_rate_N_per_s"],
            "skin": summary["config"]["simulation"]["skin"], "seed": summary["seed"],
            "status": summary["status"], "relax_status": summary["relax_status"]}


AT_FORCE = 1.0
REUSE = False


def main() -> None:
    global AT_FORCE, REUSE
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="a reduced set that fits in about an hour here")
    p.add_argument("--height", type=float, default=2.0, help="bed height H in D_i (default 2.0)")
    p.add_argument("--youngs", type=float, nargs="*", default=[1e-1, 1e-2, 1e-3])
    p.add_argument("--rates", type=float, nargs="*", default=[200.0, 40.0, 10.0, 3.0, 1.0])
    p.add_argument("--skins", type=float, nargs="*", default=[0.4, 1.0], help="skins in bead diameters")
    p.add_argument("--base-youngs", type=float, default=1e-3, help="packing the rates and skins vary from")
    p.add_argument("--base-rate", type=float, default=40.0)
    p.add_argument("--reference", default=None, help="name of the reference variant (default: stiffest, slowest)")
    p.add_argument("--at-force", type=float, default=1.0, help="F_p (F_0) at which F_n,a is compared")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=str(RESULTS / "tradeoff_runs"))
    p.add_argument("--reuse", action="store_true", help="reuse finished full runs found in --out")
    a = p.parse_args()
    AT_FORCE = a.at_force
    REUSE = a.reuse
    if a.quick:
        a.youngs, a.rates, a.skins = [1e-2, 1e-3], [200.0, 40.0, 10.0], [0.5]
    out = Path(a.out)
    jobs = []
    for y in a.youngs:
        jobs.append((f"Y/{1 / y:g}", base_config(a.height, y, 0, "auto", a.base_rate), str(out / f"Y{1 / y:g}")))
    jobs.append((f"Y/{1 / a.base_youngs:g} seed 1", base_config(a.height, a.base_youngs, 1, "auto", a.base_rate),
                 str(out / "seed1")))
    for s in a.skins:
        jobs.append((f"skin {s:g} d", base_config(a.height, a.base_youngs, 0, s, a.base_rate), str(out / f"skin{s:g}")))
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(a.workers) as ex:
        for row in ex.map(full_run, jobs):
            print(json.dumps(row), flush=True)
            rows.append(row)
        # (modulus scale, job): the rates vary from the base packing; every other modulus is
        # pulled at the slowest rate too, so the moduli are compared where the rate no longer
        # dominates. The most faithful variant affordable: the stiffest packing, slowest rate.
        source = str(out / f"Y{1 / a.base_youngs:g}" / protocol.RUN_FILE)
        planned = [(a.base_youngs, (f"Y/{1 / a.base_youngs:g} rate {r:g}", source, r, str(out / f"rate{r:g}")))
                   for r in a.rates if r != a.base_rate]
        stiff, slow = max(a.youngs), min(a.rates)
        faithful = f"Y/{1 / stiff:g} rate {slow:g}"
        for y in a.youngs:
            if y != a.base_youngs:
                planned.append((y, (f"Y/{1 / y:g} rate {slow:g}", str(out / f"Y{1 / y:g}" / protocol.RUN_FILE),
                                    slow, str(out / f"Y{1 / y:g}_rate{slow:g}"))))
        # Longest first (steps ~ sqrt(scale) / rate), so that the workers finish together.
        planned.sort(key=lambda p: -math.sqrt(p[0]) / p[1][2])
        forks = [job for _, job in planned]
        for row in ex.map(fork_run, forks):
            print(json.dumps(row), flush=True)
            rows.append(row)
    write_report(rows, a.reference or faithful, a)


def write_report(rows: list[dict[str, Any]], ref_name: str, a: argparse.Namespace) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    ref = next(r for r in rows if r["name"] == ref_name)
    keys = ("F_pf_first_motion", "F_pf_escape", "packing_fraction", "F_n_a_at_force")
    for r in rows:
        for k in keys:
            r[f"dev_{k}"] = (r[k] - ref[k]) / ref[k] if r[k] is not None and ref.get(k) else None
    (RESULTS / "tradeoff.json").write_text(json.dumps({"reference": ref_name, "height_Di": a.height,
                                                       "at_force_F0": a.at_force, "rows": rows}, indent=2) + "\n")

    def f(x: Any, pct: bool = False) -> str:
        if x is None or (isinstance(x, float) and math.isnan(x)):
            return "-"
        return f"{100 * x:+.1f} %" if pct else f"{x:.4g}"

    lines = [f"Column D_c = 1.49 D_i, H = {a.height:g} D_i, 5 mm beads, Table 1 friction. Reference: **{ref_name}**. "
             f"`F_n,a` at F_p = {a.at_force:g} F_0. Deviations relative to the reference. Wall times on the shared "
             "2-core machine (other jobs running); a fork's wall time is its pull only.", "",
             "| variant | dt (s) | rate (N/s) | steps | wall (s) | phi | F_pf first (F_0) | F_pf escape (F_0) | "
             "F_n,a (F_0) | dev phi | dev F_pf first | dev F_pf escape | dev F_n,a |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if str(r.get("status", "")).startswith("failed"):
            lines.append(f"| {r['name']} | - | {r['rate']:g} | - | - | {r['status']} |||||||| ")
            continue
        lines.append(f"| {r['name']} | {r['dt']:.3g} | {r['rate']:g} | {r['steps']} | {r['wall']:.0f} | "
                     f"{f(r['packing_fraction'])} | {f(r['F_pf_first_motion'])} | {f(r['F_pf_escape'])} | "
                     f"{f(r['F_n_a_at_force'])} | {f(r['dev_packing_fraction'], True)} | "
                     f"{f(r['dev_F_pf_first_motion'], True)} | {f(r['dev_F_pf_escape'], True)} | "
                     f"{f(r['dev_F_n_a_at_force'], True)} |")
    (RESULTS / "tradeoff.md").write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for r in rows:
        if r["F_pf_escape"] is None or not math.isfinite(r["wall"]):
            continue
        ax.scatter(r["wall"], r["F_pf_escape"], label=r["name"])
        ax.annotate(r["name"], (r["wall"], r["F_pf_escape"]), fontsize=6)
    ax.set_xscale("log")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("F_pf escape (F_0)")
    fig.tight_layout()
    fig.savefig(RESULTS / "tradeoff.png", dpi=120)
    plt.close(fig)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
