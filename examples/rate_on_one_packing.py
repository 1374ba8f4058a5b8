"""Pull one packing at several rates (forks of a finished run), to separate rate from preparation.

    python examples/rate_on_one_packing.py runs/demo/run.h5 [RATE ...]

Each fork restarts from the checkpoint the source run kept at the start of its pull, so every
rate sees the same beads and contact history.
"""

from __future__ import annotations

import sys
from pathlib import Path

from granfail import protocol


def main(source: Path, rates: list[float]) -> None:
    print("rate (N/s)   F_pf first motion (F_0)   F_pf escape (F_0)   wall (s)")
    for rate in rates:
        s = protocol.fork(source, source.parent / f"rate_{rate:g}", {"pull.rate": rate})
        print(f"{rate:10g}   {s['F_pf_first_motion']:23.4g}   {s['F_pf_escape']:17.4g}   {s['wall_s']:8.1f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), [float(x) for x in sys.argv[2:]] or [100.0, 40.0, 10.0])
