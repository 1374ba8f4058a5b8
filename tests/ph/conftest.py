"""Shared fixtures of the persistent-homology tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

#: The diagrams of ``benchmarks/ph.py``'s real-run case (a demo run's pull snapshots, whole bed
#: and SPEC slabs).
REAL_RUN_DIAGRAMS = Path(__file__).resolve().parents[2] / "benchmarks" / "data" / "ph_real_run_diagrams.npz"


@pytest.fixture(scope="module")
def dg():
    """The real-run diagrams by name (skips when the cache is missing)."""
    if not REAL_RUN_DIAGRAMS.exists():
        pytest.skip(f"{REAL_RUN_DIAGRAMS} is missing (python benchmarks/ph.py --real-only --run RUN.h5 makes it)")
    with np.load(REAL_RUN_DIAGRAMS) as z:
        return {k: z[k] for k in z.files}
