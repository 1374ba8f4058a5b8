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

**Independent fills on both backends** (five seeds each, the preparation fidelity settles on)
are the second part, still to run: ``--list`` shows the plan.

Runs live in fidelity's run folder (``GRANFAIL_FIDELITY_RUNS``) and resume like fidelity's.
Writes ``benchmarks/results/backend_agreement.json`` (one record per run, fidelity's fields plus
``backend`` and ``zero_history``) and the table between the ``<!-- backend-agreement -->`` markers
in BENCHMARKS.md.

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
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fidelity as fd  # noqa: E402

RESULTS = fd.RESULTS
MARK, END = "<!-- backend-agreement -->", "<!-- /backend-agreement -->"
SEEDS = (0, 1)
RATE, DT = 40.0, 2e-6


def _engine_fork(source: fd.Variant, backend: str, zero_history: bool, tag: str) -> fd.Variant:
    v = fd.fork(source, RATE, DT, group="same_packing")
    return dataclasses.replace(v, name=f"{v.name}__{tag}", backend=backend, zero_history=zero_history)


def plan() -> list[fd.Variant]:
    """The same-packing pulls, seed by seed (the packings come from fidelity's plan)."""
    out: list[fd.Variant] = []
    for s in SEEDS:
        pack = fd.pack(fd.REFERENCE_PREP, 1.0, s)
        out += [_engine_fork(pack, "numba", True, "nb_h0"), _engine_fork(pack, "liggghts", True, "lig")]
    return out


def _with_history(v: fd.Variant) -> str:
    """fidelity's pull of the same packing at the same rate and step, history kept."""
    return v.name.rsplit("__", 1)[0]


def report(variants: list[fd.Variant], runs: Path) -> list[dict[str, Any]]:
    records = []
    for v in variants:
        if fd._state(runs, v) != "done":
            continue
        r = fd.measure(runs, v)
        r |= {"backend": v.backend, "zero_history": v.zero_history, "same_packing": True,
              "same_pull_with_history": _with_history(v)}
        ref = fd._run_file(runs, _with_history(v))
        if ref.exists():
            from granfail.runfile import RunFile

            s = RunFile(ref).summary
            r["with_history_F_pf_first_motion"], r["with_history_F_pf_escape"] = s["F_pf_first_motion"], s["F_pf_escape"]
        records.append(r)
    by = {r["variant"]: r for r in records}
    for r in records:  # LIGGGHTS against the Numba control of the same packing
        ctl = by.get(r["variant"].replace("__lig", "__nb_h0")) if r["backend"] == "liggghts" else None
        for key in ("F_pf_first_motion", "F_pf_escape"):
            r[f"dev_{key}_vs_numba_h0"] = (r[key] / ctl[key] - 1) if ctl and ctl.get(key) and r.get(key) else None
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "backend_agreement.json").write_text(json.dumps(records, indent=1, default=float) + "\n")
    _write_table(records)
    return records


def _pct(x: Any) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:+.1f} %"


def table(records: list[dict[str, Any]]) -> str:
    lines = ["Same packing (full stiffness, held-intruder fill, 40 N/s, dt 2e-6 s), F_pf in F_0 of the packing:", "",
             "| pull | backend | history | F_pf first / escape | with history (same pull) | LIGGGHTS vs Numba h0 "
             "(first / escape) | N_b before | steps | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        wh = (f"{r['with_history_F_pf_first_motion']:.2f} / {r['with_history_F_pf_escape']:.2f}"
              if r.get("with_history_F_pf_escape") else "-")
        lines.append(
            f"| {r['variant']} | {r['backend']} | {'zero' if r['zero_history'] else 'kept'} | "
            f"{r['F_pf_first_motion']:.2f} / {r['F_pf_escape']:.2f} | {wh} | "
            f"{_pct(r.get('dev_F_pf_first_motion_vs_numba_h0'))} / {_pct(r.get('dev_F_pf_escape_vs_numba_h0'))} | "
            f"{r.get('N_b_before_failure', float('nan')):.3f} | {r['steps']:.3g} | {r['wall_s']:.0f} |")
    return "\n".join(lines)


def _write_table(records: list[dict[str, Any]]) -> None:
    doc = RESULTS.parent.parent / "BENCHMARKS.md"
    text = doc.read_text()
    if MARK in text and END in text:
        head, _, rest = text.partition(MARK)
        _, _, tail = rest.partition(END)
        doc.write_text(head + MARK + "\n" + table(records) + "\n" + END + tail)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=fd.DEFAULT_RUNS)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", nargs="+", default=["*"], metavar="PATTERN")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--report", action="store_true")
    args = ap.parse_args(argv)
    variants = plan()
    if args.list:
        for v in variants:
            print(f"{fd._state(args.runs, v):8s} {v.backend:9s} {v.name}")
        return 0
    fd.import_packings(args.runs, fd.plan())
    if not args.report:
        chosen = [v for v in variants if any(fnmatch.fnmatch(v.name, p) for p in args.only)]
        fd.execute(chosen, args.runs, args.jobs, on_done=lambda: report(variants, args.runs))
    print(table(report(variants, args.runs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
