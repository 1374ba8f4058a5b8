"""Run the demo pull-out, print its numbers and draw its road to failure.

    python examples/pullout_demo.py [OUT_DIR]

The same run as ``granfail run --preset demo --out runs/demo``: the reference column at reduced
cost (see docs/protocol.md for what the preset changes).
"""

from __future__ import annotations

import sys
from pathlib import Path

from granfail import config, protocol
from granfail.plots import plot_force_map, plot_road_to_failure


def main(out: Path) -> None:
    cfg = config.build(preset="demo", overrides={"output.map_forces": [0.0, 5.0]})
    summary = protocol.run(cfg, out, overwrite=True)
    print(f"{summary['n_beads']} beads, packing fraction {summary['packing_fraction']:.3f}, "
          f"bed height {summary['bed_height_Di']:.3f} D_i, F_0 = {summary['F0_N']:.4f} N")
    print(f"F_pf: first motion {summary['F_pf_first_motion']:.3g} F_0, escape {summary['F_pf_escape']:.3g} F_0")
    print("stress state at rest (N):", {k: round(v, 4) for k, v in summary["stress_state_N"].items()})
    print(plot_road_to_failure(out / protocol.RUN_FILE, out / "road_to_failure.png"))
    print(plot_force_map(out / protocol.RUN_FILE, out / "force_map.png"))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/demo"))
