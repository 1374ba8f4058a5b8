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


def _fill(backend, seed, esc, stale=False):
    return {"variant": f"f{seed}_{backend}{'_old' if stale else ''}", "backend": backend, "seed": seed,
            "same_packing": False, "stale_history": stale and backend == "liggghts",
            "packing_fraction": 0.563 + 0.001 * seed, "n_beads": 2470 + seed, "coordination_number": 4.6,
            "stress_state_N": {"floor_load": 7.7, "intruder_floor_load": 2.0, "side_wall_load": -0.5},
            "F_pf_first_motion": esc - 5, "F_pf_escape": esc, "steps": 1e6, "wall_s": 600.0, "cpu": "x"}


def test_fill_summary_and_table_compare_the_backends_fill_for_fill():
    recs = [_fill("numba", s, e) for s, e in enumerate([40.0, 44.0, 38.0])]
    recs += [_fill("liggghts", s, e) for s, e in enumerate([41.0, 47.0, 36.0])]
    recs += [_fill("liggghts", s, e, stale=True) for s, e in enumerate([30.0, 33.0])]
    summ = ba.fill_summary(recs)
    assert summ["n_numba"] == 3 and summ["n_liggghts"] == 3  # the fills made with the history fix
    assert summ["F_pf_escape"]["diff"] == pytest.approx(np.mean([41, 47, 36]) - np.mean([40, 44, 38]))
    old = ba.fill_summary(recs, stale=True)
    assert old["summary"] == "independent_fills_stale_history" and old["n_liggghts"] == 2
    assert old["F_pf_escape"]["diff"] == pytest.approx(31.5 - np.mean([40, 44, 38]))
    text = ba.table(recs, [summ, old])
    assert "Welch" in text and text.count("| F_pf_escape |") == 2
    assert sum(f"| f{s}_" in text for s in range(3)) == 3 and text.count("_liggghts |") == 3
    assert text.count("_liggghts_old |") == 2 and text.count("| yes / yes |") == 2 and text.count("| no / yes |") == 3


def test_which_liggghts_runs_had_the_stale_history():
    assert ba.stale_history("pack_hold_Y1_dt1e-6_s0_lig", "liggghts")
    assert ba.stale_history("pack_hold_Y1_dt5e-7_s0__r40_dt2e-6__lig_skin", "liggghts")
    assert not ba.stale_history("pack_hold_Y1_dt1e-6_s0_lig_cdf", "liggghts")
    assert not ba.stale_history("pack_hold_Y1_dt5e-7_s1__r40_dt2e-6__lig_cdf", "liggghts")
    assert not ba.stale_history("pack_hold_Y1_dt1e-6_s0", "numba")


def test_probe_report_reads_the_run_folders_and_keeps_records_of_runs_gone(tmp_path, monkeypatch):
    import json

    monkeypatch.setattr(ba, "PROBE", tmp_path / "probe.json")
    gone = {"run": "lig_s9", "backend": "liggghts", "skin_bead_diameters": "auto", "seed": 9,
            "stress_state_N": {"beads_on_intruder": 0.5}, "packing_fraction": 0.51, "n_beads": 700}
    ba.PROBE.write_text(json.dumps({"records": [gone]}))
    loads = {"nb": [-2.0, -1.0, -1.5], "ligcdf": [-1.2, -1.8, -0.9], "lig": [0.1, 0.0]}
    for kind, vals in loads.items():
        for seed, v in enumerate(vals):
            run = tmp_path / "runs" / f"{kind}_s{seed}"
            run.mkdir(parents=True)
            (run / "summary.json").write_text(json.dumps(
                {"stress_state_N": {"beads_on_intruder": v}, "packing_fraction": 0.51, "n_beads": 700}))
    (tmp_path / "runs" / "other_s0").mkdir()  # not a probe kind: ignored
    (tmp_path / "runs" / "other_s0" / "summary.json").write_text("{}")
    out = ba.probe_report(tmp_path / "runs")
    runs = {r["run"]: r for r in out["records"]}
    assert set(runs) == {f"{k}_s{s}" for k, v in loads.items() for s in range(len(v))} | {"lig_s9"}
    assert runs["ligcdf_s1"]["backend"] == "liggghts" and not runs["ligcdf_s1"]["stale_history"]
    assert runs["lig_s9"]["stale_history"] and not runs["nb_s0"]["stale_history"]
    w = out["beads_on_intruder_vs_numba"]
    assert set(w) == {"lig", "ligcdf"}
    assert w["lig"]["diff"] == pytest.approx(np.mean([0.1, 0.0, 0.5]) - (-1.5))
    assert w["ligcdf"]["n_b"] == 3 and json.loads(ba.PROBE.read_text())["records"]
    assert "| ligcdf_s* | liggghts | auto | no (fixed) | 3 |" in ba.probe_table(out)


def test_chaos_summary_compares_each_engines_pulls_of_one_packing():
    def pull(seed, dt, tag, first, esc, setups=True):
        return {"variant": f"pack_hold_Y1_dt5e-7_s{seed}__r40_dt{dt}__{tag}", "backend": "numba" if tag == "nb_h0"
                else "liggghts", "same_packing": True, "F_pf_first_motion": first, "F_pf_escape": esc,
                "zero_history": True, "stale_history": tag == "lig", "checkpoint_setups": setups and tag != "nb_h0",
                "steps": 1e5, "wall_s": 100.0}

    recs = [pull(1, dt, "nb_h0", 40 + k, 48 + k) for k, dt in enumerate(["2e-6", "2.0002e-6", "2.0004e-6"])]
    recs += [pull(1, dt, "lig_cdf", 38 + k, 55 + 2 * k) for k, dt in enumerate(["2e-6", "2.0002e-6"])]
    recs += [pull(1, dt, "lig_quiet_cdf", 41 + k, 49, setups=False) for k, dt in enumerate(["2e-6", "2.0002e-6"])]
    recs += [pull(1, "2e-6", "lig", 1.0, 1.0), pull(0, "2e-6", "lig_cdf", 1.0, 1.0)]  # not in seed 1's sets
    rows = {(r["seed"], r["liggghts_checkpoint_setups"]): r for r in ba.chaos_summary(recs)}
    kicked, quiet = rows[(1, True)], rows[(1, False)]
    assert kicked["n_numba"] == 3 and kicked["n_liggghts"] == 2 and quiet["n_liggghts"] == 2
    assert kicked["F_pf_escape"]["diff"] == pytest.approx(56.0 - 49.0)
    assert quiet["F_pf_first_motion"]["diff"] == pytest.approx(41.5 - 41.0)
    assert rows[(0, True)]["n_liggghts"] == 1 and rows[(0, True)]["F_pf_escape"] is None
    text = ba.table(recs, list(rows.values()))
    assert "| seed 1 | yes | 3 / 2 |" in text and "| seed 1 | no | 3 / 2 |" in text and "seed 0" not in text


def test_which_liggghts_runs_had_a_set_up_at_each_checkpoint():
    assert ba.checkpoint_setups("x__lig_cdf", "liggghts", "2026-12-17T12:03:29+00:00")
    assert not ba.checkpoint_setups("x__lig_cdf", "liggghts", "2026-12-17T12:40:00+00:00")
    assert not ba.checkpoint_setups("x__lig_quiet_cdf", "liggghts", "2026-12-17T12:03:29+00:00")
    assert ba.checkpoint_setups("x_lig", "liggghts", None) and not ba.checkpoint_setups("x", "numba", None)
