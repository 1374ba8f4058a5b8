"""benchmarks/fidelity.py on the small run: its records carry the contract's keys, and a packing
exported small still forks."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

from granfail import protocol, runlock
from granfail.runfile import RunFile

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import fidelity  # noqa: E402

CONTRACT = ("variant", "youngs_scale", "dt", "pull_rate", "seed", "F_pf_first_motion", "F_pf_escape", "wall_s",
            "steps", "full_fidelity")


def test_record_of_a_finished_run(small_run, tmp_path):
    summary, path, cfg = small_run
    runs = tmp_path / "runs"
    v = fidelity.Variant("pack_x", "packing", "hold", cfg["scene"]["youngs_scale"], cfg["seed"],
                         cfg["simulation"]["dt"], cfg["pull"]["rate"])
    (runs / v.name).mkdir(parents=True)
    (runs / v.name / "run.h5").symlink_to(path)
    rec = fidelity.measure(runs, v)
    assert all(k in rec for k in CONTRACT)
    assert rec["F_pf_escape"] == summary["F_pf_escape"] and rec["full_fidelity"] is False
    assert 0 <= rec["rise_at_0.5_escape"] < rec["rise_at_0.9_escape"] < 0.05
    assert rec["steps"] == summary["steps"] and rec["cpu"]


def test_full_fidelity_is_table1_1Ns_reference_fill_at_5e7_or_a_validated_step():
    plan = fidelity.plan()
    full = [v for v in plan if v.full_fidelity]
    assert full and all(v.youngs_scale == 1.0 and v.pull_rate == 1.0 and v.pour_dt == 5e-7
                        and v.prep == fidelity.REFERENCE_PREP for v in full)
    assert {v.dt for v in full} == {5e-7} | set(fidelity.VALIDATED_PULL_DTS)
    # the record says which step: the strict one by name, a validated one with its evidence
    assert all((v.full_fidelity_basis == "Table 1, 5e-7 s, 1 N/s") == (v.dt == 5e-7) for v in full)
    assert all("chaos floor" in v.full_fidelity_basis for v in full if v.dt != 5e-7)
    # not full fidelity: a packing poured at a larger step, softened moduli, or a faster pull
    assert not any(v.full_fidelity for v in plan if v.pour_dt != 5e-7 or v.youngs_scale != 1.0 or v.pull_rate != 1.0)
    assert len({v.name for v in plan}) == len(plan)


def test_exported_packing_is_small_and_forks(small_run, tmp_path):
    _, path, _ = small_run
    out = fidelity.export_packing(path, tmp_path / "p.h5")
    rf = RunFile(out)
    assert rf.finished and "pull_start" in rf.events and len(rf) == 2
    assert out.stat().st_size < path.stat().st_size
    run = protocol.PulloutRun.fork(out, tmp_path / "f", {"pull.rate": 5.0}, progress=False)
    try:
        assert run.state["phase"] == "pull" and run.sim.n_bodies == rf.snapshot(0).n_bodies
    finally:
        runlock.release(run.path)


@pytest.mark.parametrize("bad", [["--jobs", "0"]])
def test_command_line_refuses_bad_jobs(bad, capsys):
    with pytest.raises(SystemExit):
        fidelity.main(bad + ["--list"])


def test_the_study_preset_is_the_measured_study_candidate():
    # The study preset's deviation is measured by fidelity runs of the same settings made from the
    # reference preset with overrides (group "study_candidate"): the two must be the same
    # physics, key for key (output, threads and how far the intruder is followed after escape
    # aside).
    from granfail import config

    preset = config.build(preset="study", overrides={"seed": 0})
    twin = fidelity.pack(fidelity.REFERENCE_PREP, preset["scene"]["youngs_scale"], 0, dt=preset["simulation"]["dt"],
                         pull_dt=preset["simulation"]["pull_dt"], rate=preset["pull"]["rate"])
    measured = config.build(preset="reference", overrides=twin.overrides)
    ignore = ("output.", "simulation.threads", "pull.out_rise")
    keys = [k for k in config.all_keys() if not k.startswith(ignore)]
    differ = [(k, config.get(measured, k), config.get(preset, k)) for k in keys
              if config.get(measured, k) != config.get(preset, k)]
    assert not differ
    # the fidelity runs of the preset itself differ from it in output settings only, under the
    # name of their reference-preset twin
    own = [v for v in fidelity.plan() if v.group == "study_preset"]
    assert own and all(v.preset == "study" and v.pull_rate == preset["pull"]["rate"] for v in own)
    assert all(v.name == fidelity.pack(fidelity.REFERENCE_PREP, 1.0, v.seed, dt=twin.pour_dt, pull_dt=twin.dt,
                                               rate=twin.pull_rate).name for v in own)
    assert all(k.startswith(("output.", "simulation.threads", "pull.out_rise")) or k == "seed"
               for v in own for k in v.overrides)


def test_fills_to_resolve_five_per_cent():
    """Two fills per side with a spread of 10 % of the mean: 1.96 * 0.1 * sqrt(2 / n) <= 0.05 takes
    n = 31 fills per side; the line says so, and gives the cost from the runs' wall times."""
    full = [{"F_pf_escape": 40.0 - 4.0 / math.sqrt(2), "wall_s": 3600.0},
            {"F_pf_escape": 40.0 + 4.0 / math.sqrt(2), "wall_s": 3600.0}]  # sd 4 = 10 % of 40
    study = [{"F_pf_escape": 36.0 - 4.0 / math.sqrt(2), "wall_s": 900.0},
             {"F_pf_escape": 36.0 + 4.0 / math.sqrt(2), "wall_s": 900.0}]
    line = fidelity._fills_to_resolve(study, full)
    assert "pooled sd 4.0 F_0, 10 %" in line and "about 31 fills per side" in line
    assert "about 39 core-hours" in line  # 31 * (1 h + 0.25 h)
    assert fidelity._fills_to_resolve(study[:1], full) is None  # no spread from one fill


def test_fill_candidates_against_the_study_fill():
    def rec(group, prep, seed, esc):
        return {"group": group, "prep": prep, "seed": seed, "fork_of": None, "F_pf_first_motion": esc - 5.0,
                "F_pf_escape": esc, "packing_fraction": 0.565, "stress_state_N": {"floor_load": 7.5}}
    records = [rec("study_candidate", "hold", 0, 36.0), rec("study_candidate", "hold", 1, 44.0),
               rec("prep_fill", "holdslow", 0, 48.0), rec("prep_fill", "holdslow", 1, 52.0)]
    (row,) = fidelity.fill_candidates(records)  # the other candidates have no fills yet
    assert row["prep"] == "holdslow" and row["overrides"] == {"fill.mass_flow_rate": 0.5} and row["n"] == 2
    esc = row["F_pf_escape"]
    assert esc["mean"] == 50.0 and esc["reference_mean"] == 40.0 and esc["rel_diff"] == pytest.approx(0.25)
    assert esc["diff_in_sd"] == pytest.approx(10.0 / math.sqrt(32.0))  # sd of 36, 44


def test_a_report_keeps_records_its_plan_does_not_know(tmp_path, monkeypatch):
    """An orchestrator started with an older plan must not drop the records of newer variants."""
    for name in ("_into_benchmarks_md", "plot"):
        monkeypatch.setattr(fidelity, name, lambda *a, **k: None)
    monkeypatch.setattr(fidelity, "table", lambda records: "")  # (the tables need full records)
    foreign = {"variant": "pack_future_Y1_dt1e-6_s0", "group": "future", "prep": "hold", "youngs_scale": 1.0,
               "dt": 1e-6, "run_dt": 1e-6, "pull_rate": 40.0, "seed": 0, "fork_of": None, "F_pf_first_motion": 30.0,
               "F_pf_escape": 35.0, "wall_s": 1.0, "steps": 10, "full_fidelity": False}
    (tmp_path / "fidelity.json").write_text(json.dumps([foreign]))
    records = fidelity.report([], tmp_path / "runs", out=tmp_path)
    assert [r["variant"] for r in records] == [foreign["variant"]]
    assert json.loads((tmp_path / "fidelity.json").read_text())[0]["variant"] == foreign["variant"]
