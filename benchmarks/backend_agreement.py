"""Do the two backends agree on the experiment? Same packing first, then the spread between fills.

**Same packing** (this script's first part): a relaxed Numba packing of the reference column at
full stiffness (``benchmarks/fidelity.py``'s ``pack_hold_Y1_dt5e-7_s<seed>``) is pulled at
40 N/s with dt 2e-6 s three ways:

- ``__nb_h0``: on Numba, the contact history zeroed (``granfail fork --zero-history``);
- ``__lig``: on LIGGGHTS from the same state (``granfail fork --backend liggghts``; history zero
  too, since one engine's history cannot be handed to the other);
- the packing's own pull with its history (fidelity's ``__r40_dt2e-6``), for what zeroing costs.

``__nb_h0`` against ``__lig`` differs only by the engine. A pull is chaotic (a relative change of
1e-4 in the time step moves F_pf by 1-6 %, fidelity's "chaos" group), so the engines agree when
their difference is within that floor, not to round-off.

**Independent fills on both backends** (the second part): five fills per backend, each a whole
run (fill, settle, trim, relax, pull at 40 N/s) with the study preset's preparation (full
stiffness, the intruder held on the floor until the pull, 1 kg/s) and one time step for the whole
run, 1e-6 s (the LIGGGHTS backend has no separate pull step). The Numba fills are fidelity's
``pack_hold_Y1_dt1e-6_s<k>`` (group ``prep_dt``), the LIGGGHTS ones the same runs with
``--backend liggghts`` (``..._lig``). Per backend: the mean and spread of the packing fraction,
the beads, the coordination number, the loads at rest and ``F_pf``; between them, the difference
of the means with Welch's t, its degrees of freedom, p-value and 95 % interval (``welch`` in the
summary record).

**After the LIGGGHTS backend's two fixes** (2026-12-17: a separated pair's history zeroed,
``contact_distance_factor``; a save no longer starts the next run with a set-up), the same
pulls and fills again under names ending in ``cdf``, and:

- each engine's chaos on one packing (``chaos_summary``): the zero-history pulls with the step
  changed by :data:`CHAOS`;
- ``__lig_quiet_cdf``: LIGGGHTS pulls without snapshots, hence without checkpoints;
- the same pull on both engines sample by sample (``divergence``);
- the other way round: LIGGGHTS's packings pulled on Numba (``__nb_h0``) and on LIGGGHTS;
- the shallow probe of the beads' load on the held intruder (``--probe-report FOLDER``, runs made
  with :data:`PROBE_COMMAND`).

Records say which LIGGGHTS artefact a run had (``stale_history``, ``checkpoint_setups``).

Runs live in fidelity's run folder (``GRANFAIL_FIDELITY_RUNS``) and resume like fidelity's.
Writes ``benchmarks/results/backend_agreement.json`` (one record per run, fidelity's fields plus
``backend`` and ``zero_history``, then the summaries) and the table between the
``<!-- backend-agreement -->`` markers in BENCHMARKS.md.

Usage::

    python benchmarks/backend_agreement.py --list
    python benchmarks/backend_agreement.py --jobs 2
    python benchmarks/backend_agreement.py --report
"""

from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fidelity as fd  # noqa: E402
import machine  # noqa: E402

RESULTS = fd.RESULTS
MARK, END = "<!-- backend-agreement -->", "<!-- /backend-agreement -->"
SEEDS = (0, 1)
RATE, DT = 40.0, 2e-6
#: Independent fills per backend, and their one time step.
FILL_SEEDS, FILL_DT = range(5), 1e-6
#: Compared between the backends' fills (Welch's t).
COMPARED = ("F_pf_first_motion", "F_pf_escape", "packing_fraction", "n_beads", "coordination_number",
            "floor_load", "intruder_floor_load", "beads_on_intruder", "side_wall_load")


#: A neighbour skin (bead diameters, 2e-6 m) below the gaps that open between beads that bounce
#: apart: LIGGGHTS 3.8.0 as shipped keeps a separated pair's shear history while the pair stays
#: in its neighbour list (tests/backends/test_liggghts_long.py), so its default skin (0.2 R) lets
#: a re-formed contact start from the old spring. The first way round it, measured before the
#: backend's own fix (``contact_distance_factor``, the ``cdf`` runs) made it unnecessary.
SMALL_SKIN = 4e-4
#: Name tag of the LIGGGHTS runs made after the backend zeroes a separated pair's history
#: (``script.CONTACT_DISTANCE_FACTOR``; tests/backends/test_liggghts_long.py).
FIXED_TAG = "cdf"


#: Relative changes of the pull's time step that sample each engine's chaos on one packing
#: (fidelity's "chaos" group: a change of 1e-4 moves F_pf by 1-6 %).
CHAOS = (1e-4, 2e-4, 3e-4)
#: A pull with no LIGGGHTS set-ups but its first: no snapshots or maps, hence no checkpoints in
#: the pull. Measured when every save made LIGGGHTS's next run start with a set-up (these runs
#: also had "output.checkpoint_blocks" = 1e6, a key of that code: no checkpoints at all); since
#: saves change nothing, every LIGGGHTS run is this quiet.
QUIET = {"output.snapshot_every_force": 0.0, "output.map_forces": []}


def _engine_fork(source: fd.Variant, backend: str, zero_history: bool, tag: str, dt: float = DT,
                 **overrides: Any) -> fd.Variant:
    v = fd.fork(source, RATE, dt, group="same_packing")
    return dataclasses.replace(v, name=f"{v.name}__{tag}", backend=backend, zero_history=zero_history,
                               overrides={**v.overrides, **overrides})


def plan() -> list[fd.Variant]:
    """The same-packing pulls, seed by seed (the packings come from fidelity's plan)."""
    out: list[fd.Variant] = []
    for s in SEEDS:
        pack = fd.pack(fd.REFERENCE_PREP, 1.0, s)
        out += [_engine_fork(pack, "numba", True, "nb_h0"), _engine_fork(pack, "liggghts", True, "lig")]
    for s in SEEDS:  # LIGGGHTS without its stale histories (after the fills above had started)
        pack = fd.pack(fd.REFERENCE_PREP, 1.0, s)
        out.append(_engine_fork(pack, "liggghts", True, "lig_skin", **{"simulation.skin": SMALL_SKIN}))
    for s in FILL_SEEDS:
        out += [fd.pack(fd.REFERENCE_PREP, 1.0, s, dt=FILL_DT, group="prep_dt"),
                fd.pack(fd.REFERENCE_PREP, 1.0, s, dt=FILL_DT, group="independent_fills", backend="liggghts")]
    # After the fix of the stale history (contact_distance_factor, 2026-12-17): the same pulls
    # and fills on LIGGGHTS again, under names of their own
    for s in SEEDS:
        out.append(_engine_fork(fd.pack(fd.REFERENCE_PREP, 1.0, s), "liggghts", True, f"lig_{FIXED_TAG}"))
    for s in FILL_SEEDS:
        v = fd.pack(fd.REFERENCE_PREP, 1.0, s, dt=FILL_DT, group="independent_fills", backend="liggghts")
        out.append(dataclasses.replace(v, name=f"{v.name}_{FIXED_TAG}"))
    # LIGGGHTS without the set-ups of the pull's checkpoints (one per snapshot, every F_0): no
    # snapshots or force maps (QUIET)
    for s in SEEDS[::-1]:
        out.append(_engine_fork(fd.pack(fd.REFERENCE_PREP, 1.0, s), "liggghts", True, f"lig_quiet_{FIXED_TAG}",
                                **QUIET))
    for c in CHAOS[:2]:  # seed 1's quiet chaos (its pulls with set-ups moved first motion the most)
        out.append(_engine_fork(fd.pack(fd.REFERENCE_PREP, 1.0, 1), "liggghts", True, f"lig_quiet_{FIXED_TAG}",
                                dt=DT * (1 + c), **QUIET))
    # the other way round: LIGGGHTS's packings (its fills with the history fix) pulled on both
    for s in SEEDS:
        v = fd.pack(fd.REFERENCE_PREP, 1.0, s, dt=FILL_DT, group="independent_fills", backend="liggghts")
        lig_pack = dataclasses.replace(v, name=f"{v.name}_{FIXED_TAG}")
        out += [_engine_fork(lig_pack, "numba", True, "nb_h0"),
                _engine_fork(lig_pack, "liggghts", True, f"lig_quiet_{FIXED_TAG}", **QUIET)]
    # each engine's chaos on one packing: the same pulls with the step changed by 1e-4 .. 3e-4
    for s in SEEDS[::-1]:
        pack = fd.pack(fd.REFERENCE_PREP, 1.0, s)
        for c in CHAOS:
            out += [_engine_fork(pack, "numba", True, "nb_h0", dt=DT * (1 + c)),
                    _engine_fork(pack, "liggghts", True, f"lig_{FIXED_TAG}", dt=DT * (1 + c))]
    return out


#: From this time on a LIGGGHTS save no longer starts the next run with a set-up (the code in
#: the working tree from 12:20 UTC, committed 12:27): runs created earlier had one set-up per
#: checkpoint (every pull snapshot, every F_0 here), the quiet ones none in their pull.
SAVES_FREE_SINCE = "2026-12-17T12:20:00+00:00"


def checkpoint_setups(variant: str, backend: str, created_utc: str | None) -> bool:
    """Whether a LIGGGHTS run had a set-up at each of its checkpoints."""
    if backend != "liggghts" or "__lig_quiet_" in variant:
        return False
    return created_utc is None or created_utc < SAVES_FREE_SINCE


def stale_history(variant: str, backend: str) -> bool:
    """Whether a run had LIGGGHTS 3.8.0's stale shear history (the LIGGGHTS runs made before the
    backend set ``contact_distance_factor``; those with the 2e-6 m skin had little of it)."""
    return backend == "liggghts" and not variant.endswith(FIXED_TAG)


def welch(a: list[float], b: list[float]) -> dict[str, float] | None:
    """Difference of means ``mean(b) - mean(a)`` with Welch's t-test and its 95 % interval
    (``None`` with fewer than two values on a side)."""
    from scipy import stats

    if len(a) < 2 or len(b) < 2:
        return None
    ma, mb = float(np.mean(a)), float(np.mean(b))
    va, vb = float(np.var(a, ddof=1)) / len(a), float(np.var(b, ddof=1)) / len(b)
    se = math.sqrt(va + vb)
    dof = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1)) if va + vb > 0 else math.inf
    if se == 0.0:  # no spread on either side: the means differ or they do not
        t, p = (math.copysign(math.inf, mb - ma), 0.0) if mb != ma else (0.0, 1.0)
    else:
        t = (mb - ma) / se
        p = float(2 * stats.t.sf(abs(t), dof))
    half = float(stats.t.ppf(0.975, dof)) * se if math.isfinite(dof) else 0.0
    # the spreads too (Levene's test, median-centred: robust to a skewed sample)
    levene = float(stats.levene(a, b).pvalue) if np.ptp(a) > 0 or np.ptp(b) > 0 else 1.0
    return {"mean_a": ma, "mean_b": mb, "diff": mb - ma, "rel_diff": (mb - ma) / ma if ma else math.nan,
            "se": se, "t": t, "dof": dof, "p": p, "ci95": [mb - ma - half, mb - ma + half], "n_a": len(a),
            "n_b": len(b), "sd_a": float(np.std(a, ddof=1)), "sd_b": float(np.std(b, ddof=1)), "levene_p": levene}


def fill_summary(records: list[dict[str, Any]], stale: bool = False) -> dict[str, Any]:
    """LIGGGHTS fills against Numba fills, quantity by quantity (Welch: b = LIGGGHTS, a = Numba):
    the LIGGGHTS fills made after the history fix, or (``stale``) those made before it."""
    fills = [r for r in records if not r["same_packing"]]
    by = {"numba": [r for r in fills if r["backend"] == "numba"],
          "liggghts": [r for r in fills if r["backend"] == "liggghts" and r.get("stale_history", True) == stale]}
    out: dict[str, Any] = {"summary": "independent_fills" + ("_stale_history" if stale else ""),
                           "n_numba": len(by["numba"]), "n_liggghts": len(by["liggghts"])}
    for key in COMPARED:
        vals = {b: [float(v) for r in rs if (v := fd.at_rest(r, key)) is not None] for b, rs in by.items()}
        out[key] = welch(vals["numba"], vals["liggghts"])
    return out


def chaos_summary(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per packing, the zero-history pulls at 40 N/s whose steps differ by 0-3e-4 (each engine's
    chaos): LIGGGHTS after the history fix against Numba (Welch: b = LIGGGHTS, a = Numba), once
    for the LIGGGHTS pulls with a set-up at each checkpoint and once for those without."""
    out = []
    for seed in SEEDS:
        pack = fd.pack(fd.REFERENCE_PREP, 1.0, seed)
        pulls_of = {fd.fork(pack, RATE, DT * (1 + c)).name for c in (0.0, *CHAOS)}
        mine = [r for r in records if r["same_packing"] and r["variant"].rsplit("__", 1)[0] in pulls_of]
        numba = [r for r in mine if r["variant"].endswith("__nb_h0")]
        lig = [r for r in mine if r["backend"] == "liggghts" and not r.get("stale_history", True)]
        for setups in (True, False):
            pulls = [r for r in lig if bool(r.get("checkpoint_setups", True)) == setups]
            row: dict[str, Any] = {"summary": "same_packing_chaos", "seed": seed, "liggghts_checkpoint_setups": setups,
                                   "n_numba": len(numba), "n_liggghts": len(pulls),
                                   "liggghts_pulls": [r["variant"] for r in pulls]}
            for key in ("F_pf_first_motion", "F_pf_escape"):
                row[key] = welch([float(r[key]) for r in numba], [float(r[key]) for r in pulls])
            out.append(row)
    return out


#: Pull forces (F_0) at which the two engines' runs of one packing are compared sample by sample.
DIVERGENCE_AT = (1.0, 2.0, 5.0, 10.0, 20.0, 30.0)


def divergence(runs: Path) -> list[dict[str, Any]]:
    """How far the Numba and the quiet LIGGGHTS pull of one packing (same state, same step, no
    history, no set-up after the first) are apart as the force rises: the intruder's height and
    the bed's kinetic energy, sample by sample. Round-off at first, then growing as chaos does."""
    from granfail.runfile import RunFile

    out = []
    for seed in SEEDS:
        base = fd.fork(fd.pack(fd.REFERENCE_PREP, 1.0, seed), RATE, DT).name
        pa, pb = fd._run_file(runs, base + "__nb_h0"), fd._run_file(runs, f"{base}__lig_quiet_{FIXED_TAG}")
        if not (pa.exists() and pb.exists()):
            continue
        a, b = RunFile(pa), RunFile(pb)
        sa, sb = a.series, b.series
        n = min(len(sa["step"]), len(sb["step"]))
        if n == 0 or not np.array_equal(np.asarray(sa["step"][:n]), np.asarray(sb["step"][:n])):
            continue
        f = np.asarray(sa["F_p"][:n]) / a.summary["F0_N"]
        dz = np.abs(np.asarray(sa["z_intruder"][:n]) - np.asarray(sb["z_intruder"][:n]))
        ek = np.asarray(sa["E_k"][:n])
        dek = np.abs(ek - np.asarray(sb["E_k"][:n])) / np.maximum(np.abs(ek), 1e-300)
        rows = []
        for at in DIVERGENCE_AT:
            k = int(np.searchsorted(f, at))
            if k < n:
                rows.append({"F_p_F0": at, "dz_intruder_m": float(dz[k]), "rel_dE_k": float(dek[k])})
        out.append({"summary": "same_packing_divergence", "seed": seed, "numba": base + "__nb_h0",
                    "liggghts": f"{base}__lig_quiet_{FIXED_TAG}", "rows": rows})
    return out


def _created(path: Path) -> str | None:
    """When a run file was created (None without one)."""
    from granfail.runfile import RunFile

    return str(RunFile(path).attrs["created_utc"]) if path.exists() else None


def _with_history(v: fd.Variant) -> str:
    """fidelity's pull of the same packing at the same rate and step, history kept."""
    return v.name.rsplit("__", 1)[0]


def report(variants: list[fd.Variant], runs: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    path = RESULTS / "backend_agreement.json"
    old = {r["variant"]: r for r in json.loads(path.read_text()) if "variant" in r} if path.exists() else {}
    records = []
    for v in variants:
        if fd._state(runs, v) != "done":
            if v.name in old:
                records.append(old[v.name])  # measured earlier (its run files may be elsewhere now)
            continue
        r = dict(fd.measured_elsewhere(runs, v) or fd.measure(runs, v))
        same = v.source is not None
        r |= {"backend": v.backend, "zero_history": v.zero_history, "same_packing": same,
              "stale_history": stale_history(v.name, v.backend),
              "checkpoint_setups": checkpoint_setups(v.name, v.backend, _created(fd._run_file(runs, v.name)))}
        if not same:
            records.append(r)
            continue
        r["same_pull_with_history"] = _with_history(v)
        ref = fd._run_file(runs, _with_history(v))
        if ref.exists():
            from granfail.runfile import RunFile

            s = RunFile(ref).summary
            r["with_history_F_pf_first_motion"], r["with_history_F_pf_escape"] = s["F_pf_first_motion"], s["F_pf_escape"]
        records.append(r)
    by = {r["variant"]: r for r in records}
    for r in records:  # LIGGGHTS against the Numba control of the same packing
        same = r["backend"] == "liggghts" and r["same_packing"]
        ctl = by.get(r["variant"].rsplit("__", 1)[0] + "__nb_h0") if same else None
        for key in ("F_pf_first_motion", "F_pf_escape"):
            r[f"dev_{key}_vs_numba_h0"] = (r[key] / ctl[key] - 1) if ctl and ctl.get(key) and r.get(key) else None
    for r in records:  # records kept from before the fields existed
        r.setdefault("stale_history", stale_history(r["variant"], r["backend"]))
        r.setdefault("checkpoint_setups", checkpoint_setups(r["variant"], r["backend"], None))
    RESULTS.mkdir(exist_ok=True)
    summaries = [fill_summary(records), fill_summary(records, stale=True), *chaos_summary(records),
                 *divergence(runs)]
    path.write_text(json.dumps(records + summaries, indent=1, default=float) + "\n")
    _write_table(records, summaries)
    return records, summaries


def _pct(x: Any) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:+.1f} %"


def table(records: list[dict[str, Any]], summaries: list[dict[str, Any]] = ()) -> str:
    lines = ["Same packing (full stiffness, held-intruder fill, 40 N/s, dt 2e-6 s), F_pf in F_0 of the packing:", "",
             "| pull | backend | history | LIGGGHTS: stale history / set-up per checkpoint | F_pf first / escape | with history (same pull) | LIGGGHTS vs Numba h0 "
             "(first / escape) | N_b before | steps | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in (r for r in records if r["same_packing"]):
        wh = (f"{r['with_history_F_pf_first_motion']:.2f} / {r['with_history_F_pf_escape']:.2f}"
              if r.get("with_history_F_pf_escape") else "-")
        lines.append(
            f"| {r['variant']} | {r['backend']} | {'zero' if r['zero_history'] else 'kept'} | "
            f"{_artefacts(r)} | {r['F_pf_first_motion']:.2f} / {r['F_pf_escape']:.2f} | {wh} | "
            f"{_pct(r.get('dev_F_pf_first_motion_vs_numba_h0'))} / {_pct(r.get('dev_F_pf_escape_vs_numba_h0'))} | "
            f"{r.get('N_b_before_failure', float('nan')):.3f} | {r['steps']:.3g} | {r['wall_s']:.0f} |")
    fills = [r for r in records if not r["same_packing"]]
    if fills:
        lines += ["", f"Independent fills (full stiffness, held-intruder fill, dt {fd._fmt(FILL_DT)} s throughout, "
                      "40 N/s; forces in F_0):", "",
                  "| run | backend | LIGGGHTS: stale history / set-up per checkpoint | seed | phi | beads | Z | floor / intruder-floor / side-wall load (N) | "
                  "F_pf first / escape | steps | wall (s) | cpu |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(fills, key=lambda r: (r["backend"], r["seed"])):
            st = r.get("stress_state_N") or {}
            lines.append(
                f"| {r['variant']} | {r['backend']} | {_artefacts(r)} | {r['seed']} | {r['packing_fraction']:.4f} | {r['n_beads']} | "
                f"{r.get('coordination_number', float('nan')):.2f} | {st.get('floor_load', float('nan')):.2f} / "
                f"{st.get('intruder_floor_load', float('nan')):.2f} / {st.get('side_wall_load', float('nan')):.2f} | "
                f"{r['F_pf_first_motion']:.2f} / {r['F_pf_escape']:.2f} | {r['steps']:.3g} | {r['wall_s']:.0f} | "
                f"{r.get('cpu', '-')} |")
    chaos = [c for c in summaries if c["summary"] == "same_packing_chaos" and c.get("F_pf_escape")]
    if chaos:
        lines += ["", "Each engine's chaos on one packing: the zero-history pulls above with the time step changed "
                      "by 0, 1e-4, 2e-4 and 3e-4 (F_0; LIGGGHTS with the history fix; Welch's t):", "",
                  "| packing | LIGGGHTS set-up at each checkpoint | pulls (Numba / LIGGGHTS) | first motion: Numba / "
                  "LIGGGHTS mean (sd), p | escape: Numba / LIGGGHTS mean (sd), difference (95 % interval), p |",
                  "|---|---|---|---|---|"]
        for c in chaos:
            f, e = c["F_pf_first_motion"], c["F_pf_escape"]
            setups = "yes" if c.get("liggghts_checkpoint_setups", True) else "no"
            lines.append(f"| seed {c['seed']} | {setups} | {c['n_numba']} / {c['n_liggghts']} | {f['mean_a']:.2f} ({f['sd_a']:.2f}) / "
                         f"{f['mean_b']:.2f} ({f['sd_b']:.2f}), {f['p']:.2f} | {e['mean_a']:.2f} ({e['sd_a']:.2f}) / "
                         f"{e['mean_b']:.2f} ({e['sd_b']:.2f}), {100 * e['rel_diff']:+.1f} % ({e['ci95'][0]:+.2f} .. "
                         f"{e['ci95'][1]:+.2f}), {e['p']:.2f} |")
    div = [d for d in summaries if d["summary"] == "same_packing_divergence" and d["rows"]]
    if div:
        lines += ["", "The same pull on both engines, sample by sample (Numba `__nb_h0` against LIGGGHTS "
                      "`__lig_quiet_cdf`: same state, same step, no set-up after the first): intruder height apart "
                      "(m) / relative difference of the bed's kinetic energy:", "",
                  "| packing | " + " | ".join(f"F_p = {r['F_p_F0']:g} F_0" for r in div[0]["rows"]) + " |",
                  "|---|" + "---|" * len(div[0]["rows"])]
        for d in div:
            lines.append(f"| seed {d['seed']} | " + " | ".join(f"{r['dz_intruder_m']:.1e} / {r['rel_dE_k']:.0e}"
                                                             for r in d["rows"]) + " |")
    for summary in summaries:
        if summary["summary"] in ("same_packing_chaos", "same_packing_divergence") or \
                not any(summary.get(k) for k in COMPARED):
            continue
        which = ("made before the fix, with LIGGGHTS's stale history" if summary["summary"].endswith("stale_history")
                 else "with the history fix")
        lines += ["", f"LIGGGHTS minus Numba over the fills ({summary['n_liggghts']} LIGGGHTS fills {which}, against "
                      f"{summary['n_numba']}; Welch's t):", "", "| quantity | Numba mean (sd) | LIGGGHTS mean (sd) | "
                      "difference | 95 % interval | t | dof | p | spreads differ: Levene p |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for key in COMPARED:
            w = summary.get(key)
            if w:
                lines.append(f"| {key} | {w['mean_a']:.4g} ({w['sd_a']:.2g}) | {w['mean_b']:.4g} ({w['sd_b']:.2g}) | "
                             f"{w['diff']:+.3g} ({100 * w['rel_diff']:+.1f} %) | {w['ci95'][0]:+.3g} .. "
                             f"{w['ci95'][1]:+.3g} | {w['t']:.2f} | {w['dof']:.1f} | {w['p']:.2f} | {w['levene_p']:.3f} |")
    return "\n".join(lines)


def _artefacts(r: dict[str, Any]) -> str:
    """A LIGGGHTS run's two backend artefacts since fixed: the stale history, a set-up per checkpoint."""
    if r["backend"] != "liggghts":
        return "-"
    return f"{'yes' if r.get('stale_history') else 'no'} / {'yes' if r.get('checkpoint_setups', True) else 'no'}"


def _write_table(records: list[dict[str, Any]], summaries: list[dict[str, Any]] = ()) -> None:
    doc = RESULTS.parent.parent / "BENCHMARKS.md"
    text = doc.read_text()
    if MARK in text and END in text:
        head, _, rest = text.partition(MARK)
        _, _, tail = rest.partition(END)
        doc.write_text(head + MARK + "\n" + table(records, summaries) + "\n" + END + tail)


# ---------------------------------------------------------------- the shallow probe of one load
PROBE = RESULTS / "backend_agreement_probe.json"
#: Run-folder prefix -> (backend, skin in bead diameters or "auto", stale LIGGGHTS history).
PROBE_KINDS = {"nb": ("numba", "auto", False), "lig": ("liggghts", "auto", True),
               "ligskin": ("liggghts", SMALL_SKIN, True), "ligcdf": ("liggghts", "auto", False)}
PROBE_COMMAND = (".venv/bin/python -m granfail.cli run --preset reference -s fill.mass_flow_rate=1.0 "
                 "-s relax.ke_threshold=1e-05 -s relax.max_time=1.0 -s relax.rattler_wait=0.02 "
                 "-s fill.hold_intruder=1.0 -s scene.youngs_scale=1.0 -s simulation.dt=1e-6 -s scene.fill_height=1.5 "
                 "-s pull.rate=400 -s pull.out_rise=0.1 -s simulation.threads=1 --no-progress --seed SEED --out DIR "
                 "--force > DIR.log 2>&1")


def _probe_kind(run: str) -> str:
    """'ligcdf' of the probe run 'ligcdf_s7'."""
    return run.rpartition("_s")[0]


def probe_report(folder: Path) -> dict[str, Any]:
    """The probe's records (``folder/<kind>_s<seed>/summary.json``; records of runs whose folders
    are gone are kept from the results file) and, per LIGGGHTS kind, Welch's t against Numba."""
    old = json.loads(PROBE.read_text()) if PROBE.exists() else {}
    records = {r["run"]: r for r in old.get("records", [])}
    for summary in sorted(folder.glob("*_s*/summary.json")):
        run = summary.parent.name
        kind, seed = _probe_kind(run), run.rpartition("_s")[2]
        if kind not in PROBE_KINDS or not seed.isdigit():
            continue
        d = json.loads(summary.read_text())
        backend, skin, _ = PROBE_KINDS[kind]
        records[run] = {"run": run, "backend": backend, "skin_bead_diameters": skin, "seed": int(seed),
                        "stress_state_N": d["stress_state_N"], "packing_fraction": d["packing_fraction"],
                        "n_beads": d["n_beads"]}
    for run, r in records.items():
        r["stale_history"] = PROBE_KINDS[_probe_kind(run)][2]
    by: dict[str, list[dict[str, Any]]] = {}
    for run, r in sorted(records.items(), key=lambda kv: (_probe_kind(kv[0]), kv[1]["seed"])):
        by.setdefault(_probe_kind(run), []).append(r)
    vals = {k: [r["stress_state_N"]["beads_on_intruder"] for r in rs] for k, rs in by.items()}
    welchs = {k: welch(vals["nb"], v) for k, v in vals.items() if k != "nb" and "nb" in vals}
    out = {"what": "the beads' load on the held intruder at rest after the study's fill on a shallow bed "
                   "(H = 1.5 D_i), Numba against LIGGGHTS (BENCHMARKS.md, 'The two backends on the experiment')",
           "command": PROBE_COMMAND,
           "liggghts_extra": "--backend liggghts (and -s simulation.skin=4e-4 for the ligskin runs); lig and ligskin "
                             "ran before the backend's history fix, ligcdf after it",
           "cpu": machine.cpu_model(), "date": time.strftime("%Y-%m-%d"),
           "records": [r for rs in by.values() for r in rs],
           "beads_on_intruder_vs_numba": welchs}
    PROBE.write_text(json.dumps(out, indent=1, default=float) + "\n")
    return out


def probe_table(out: dict[str, Any]) -> str:
    lines = ["| runs | backend | skin | stale LIGGGHTS history | fills | beads on the intruder (N), mean +- sd | "
             "vs Numba: difference (95 % interval) | Welch p | Levene p |", "|---|---|---|---|---|---|---|---|---|"]
    kinds: dict[str, list[dict[str, Any]]] = {}
    for r in out["records"]:
        kinds.setdefault(_probe_kind(r["run"]), []).append(r)
    for kind, rs in kinds.items():
        v = [r["stress_state_N"]["beads_on_intruder"] for r in rs]
        w = out["beads_on_intruder_vs_numba"].get(kind)
        cmp = (f"{w['diff']:+.2f} ({w['ci95'][0]:+.2f} .. {w['ci95'][1]:+.2f}) | {w['p']:.3f} | {w['levene_p']:.3f}"
               if w else "- | - | -")
        stale = "-" if rs[0]["backend"] == "numba" else ("yes" if rs[0]["stale_history"] else "no (fixed)")
        lines.append(f"| {kind}_s* | {rs[0]['backend']} | {rs[0]['skin_bead_diameters']} | {stale} | {len(v)} | "
                     f"{np.mean(v):+.2f} +- {np.std(v, ddof=1):.2f} | {cmp} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=fd.DEFAULT_RUNS)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", nargs="+", default=["*"], metavar="PATTERN")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--probe-report", type=Path, metavar="FOLDER",
                    help="records and table of the shallow probe's runs in FOLDER (e.g. RUNS/probe)")
    args = ap.parse_args(argv)
    if args.probe_report:
        print(probe_table(probe_report(args.probe_report)))
        return 0
    variants = plan()
    if args.list:
        for v in variants:
            print(f"{fd._state(args.runs, v):8s} {v.backend:9s} {v.name}")
        return 0
    fd.import_packings(args.runs, fd.plan())
    if not args.report:
        chosen = [v for v in variants if any(fnmatch.fnmatch(v.name, p) for p in args.only)]
        fd.execute(chosen, args.runs, args.jobs, on_done=lambda: report(variants, args.runs))
    print(table(*report(variants, args.runs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
