"""The demo's figures in the docs, regenerated from a real run (never typed by hand).

Runs the README's main job (``granfail run --preset demo``, seed 0) or reads a finished run
file, writes ``benchmarks/results/demo.json`` (steps, beads, packing fraction, failure forces,
wall time, CPU, date) and rewrites the text between ``<!-- demo-figures -->`` and
``<!-- /demo-figures -->`` in docs/protocol.md and README.md from it. A test checks that the
docs say what demo.json holds.

Usage::

    python benchmarks/demo_record.py                 # run the demo (a few minutes), update the docs
    python benchmarks/demo_record.py --run RUN.h5    # use a finished demo run
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from machine import cpu_model  # noqa: E402

ROOT = HERE.parent
RESULT = HERE / "results" / "demo.json"
DOCS = (ROOT / "docs" / "protocol.md", ROOT / "README.md")
BEGIN, END = "<!-- demo-figures -->", "<!-- /demo-figures -->"


def record_of(run_file: Path) -> dict[str, Any]:
    from granfail.runfile import RunFile

    rf = RunFile(run_file)
    s = rf.summary
    if s is None:
        raise SystemExit(f"{run_file} holds no finished run")
    return {"preset": "demo", "seed": s["seed"], "steps": s["steps"], "n_beads": s["n_beads"],
            "packing_fraction": s["packing_fraction"], "F_pf_first_motion": s["F_pf_first_motion"],
            "F_pf_escape": s["F_pf_escape"], "wall_s": s["wall_s"], "youngs_scale": s["config"]["scene"]["youngs_scale"],
            "dt": s["dt"], "pull_rate": s["pull_rate_N_per_s"], "cpu": cpu_model(),
            "load_average": round(os.getloadavg()[0], 1), "date": _dt.date.today().isoformat()}


def figures_text(r: dict[str, Any]) -> str:
    """The sentence the docs carry (one line, so it fits a table cell too)."""
    return (f"{r['steps']:,} steps, {r['wall_s']:.0f} s wall ({r['cpu']}, load {r['load_average']:g}, {r['date']}); "
            f"{r['n_beads']:,} beads, "
            f"phi = {r['packing_fraction']:.4f}, F_pf {r['F_pf_first_motion']:.2f} / {r['F_pf_escape']:.2f} F_0 at "
            f"first motion / escape (seed {r['seed']})")


def replace_block(text: str, body: str) -> str:
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise ValueError(f"no {BEGIN} ... {END} block")
    return pattern.sub(lambda _: f"{BEGIN}{body}{END}", text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, help="a finished demo run file (default: run the demo now)")
    args = ap.parse_args(argv)
    if args.run is None:
        out = Path(tempfile.mkdtemp(prefix="granfail-demo-"))
        subprocess.run([sys.executable, "-m", "granfail.cli", "run", "--preset", "demo", "--seed", "0",
                        "--out", str(out), "--no-progress"], check=True)
        args.run = out / "run.h5"
    rec = record_of(args.run)
    RESULT.write_text(json.dumps(rec, indent=1) + "\n")
    body = figures_text(rec)
    for doc in DOCS:
        doc.write_text(replace_block(doc.read_text(), body))
    print(body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
