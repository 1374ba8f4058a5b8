"""benchmarks/backend_agreement.py: Welch's t between the backends' fills, and its table."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import backend_agreement as ba  # noqa: E402


def test_welch_matches_scipy_and_its_interval_covers_the_difference():
    a, b = [39.5, 46.3, 45.1, 37.5, 29.1], [32.7, 46.9, 55.1, 41.0]
    w = ba.welch(a, b)
    ref = stats.ttest_ind(b, a, equal_var=False)
    assert w["t"] == pytest.approx(ref.statistic, rel=1e-12) and w["p"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert w["diff"] == pytest.approx(np.mean(b) - np.mean(a))
    lo, hi = w["ci95"]
    assert lo < w["diff"] < hi and hi - lo == pytest.approx(2 * stats.t.ppf(0.975, w["dof"]) * w["se"])
    # the interval excludes zero exactly when p < 0.05
    far = ba.welch([1.0, 1.1, 0.9], [2.0, 2.1, 1.9])
    assert far["p"] < 0.05 and far["ci95"][0] > 0
    assert ba.welch([1.0], [2.0, 3.0]) is None
    same = ba.welch([4.6, 4.6], [4.6, 4.6])
    assert same["p"] == 1.0 and same["diff"] == 0.0 and same["levene_p"] == 1.0
    # the spreads: Levene's test (median-centred), a wide sample against a narrow one
    assert w["levene_p"] == pytest.approx(stats.levene(a, b).pvalue, rel=1e-12)
    wide = ba.welch([1.0, 5.0, -2.0, 3.0, 0.0, 4.0], [1.0, 1.1, 0.9, 1.05, 0.95, 1.0])
    assert wide["levene_p"] < 0.05


def _fill(backend, seed, esc):
    return {"variant": f"f{seed}_{backend}", "backend": backend, "seed": seed, "same_packing": False,
            "packing_fraction": 0.563 + 0.001 * seed, "n_beads": 2470 + seed, "coordination_number": 4.6,
            "stress_state_N": {"floor_load": 7.7, "intruder_floor_load": 2.0, "side_wall_load": -0.5},
            "F_pf_first_motion": esc - 5, "F_pf_escape": esc, "steps": 1e6, "wall_s": 600.0, "cpu": "x"}


def test_fill_summary_and_table_compare_the_backends_fill_for_fill():
    recs = [_fill("numba", s, e) for s, e in enumerate([40.0, 44.0, 38.0])]
    recs += [_fill("liggghts", s, e) for s, e in enumerate([41.0, 47.0, 36.0])]
    summ = ba.fill_summary(recs)
    assert summ["n_numba"] == 3 and summ["n_liggghts"] == 3
    assert summ["F_pf_escape"]["diff"] == pytest.approx(np.mean([41, 47, 36]) - np.mean([40, 44, 38]))
    text = ba.table(recs, summ)
    assert "Welch" in text and "| F_pf_escape |" in text and sum(f"| f{s}_" in text for s in range(3)) == 3 and text.count("_liggghts |") == 3
