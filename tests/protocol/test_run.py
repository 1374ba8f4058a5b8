"""The whole protocol on the small column (one shared run, see conftest.small_run)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from granfail import protocol, scenes
from granfail.measures import stress_state
from granfail.runfile import RunFile

from tests.protocol.conftest import needs_numba, small_config


def test_bed_height_and_bead_count(small_run):
    summary, path, cfg = small_run
    rf = RunFile(path)
    ev = rf.events
    relaxed = rf.snapshot(0)
    assert rf.snapshot_info()[0]["phase"] == "relaxed"
    n_in_snapshot = int(relaxed.kind_mask("bead").sum())
    assert summary["n_beads"] == n_in_snapshot
    assert summary["n_beads"] == ev["fill"]["n_poured"] - ev["settle"]["n_trimmed"]
    assert ev["fill"]["n_poured"] == ev["fill"]["target"]
    assert 150 < summary["n_beads"] < 400
    h = cfg["scene"]["fill_height"]
    d = cfg["scene"]["bead_diameter"] / scenes.INTRUDER_DIAMETER
    # Trimmed at H: no bead centre above H, and the equal-volume surface within a bead of H.
    assert relaxed.positions[relaxed.kind_mask("bead"), 2].max() <= h * scenes.INTRUDER_DIAMETER
    assert abs(summary["bed_height_Di"] - h) < d
    assert 0.40 < summary["packing_fraction"] < 0.64


def test_force_balance_at_rest(small_run):
    summary, path, _ = small_run
    relaxed = RunFile(path).snapshot(0)
    s = stress_state(relaxed)
    assert summary["relax_status"] in ("converged", "converged_excluding_rattlers")
    # Floor plus side wall carry the weight of beads and intruder within 1 %.
    assert abs(s["floor_load"] + s["side_wall_load"] - s["weight"]) < 0.01 * s["weight"]
    assert summary["stress_state_N"]["balance_error"] == pytest.approx(s["balance_error"])


def test_pull_force_follows_the_ramp(small_run):
    summary, path, cfg = small_run
    rf = RunFile(path)
    t0 = rf.events["pull_start"]["time"]
    m_i = rf.geometry["intruder_mass"]
    rate = cfg["pull"]["rate"]
    pulls = [k for k, info in enumerate(rf.snapshot_info()) if info["phase"] in ("pull", "end")]
    assert len(pulls) >= 2
    hold = rf.events["hold"]
    assert hold["F_p"] == rf.events["escape"]["F_p"]
    before = after = 0
    for k in pulls:
        snap = rf.snapshot(k)
        ii = snap.index_of("intruder")
        # The force the simulator applied, minus the intruder's weight, is r (t - t0) up to the
        # escape, and held at the escape force after it.
        applied = snap.external_forces[ii, 2] - m_i * 9.81
        expected = rate * (snap.time - t0) if snap.time < hold["time"] else hold["F_p"]
        before, after = before + (snap.time < hold["time"]), after + (snap.time >= hold["time"])
        assert applied == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert before >= 1 and after >= 1
    s = rf.series
    ramp = (s["phase"] == protocol.PHASES.index("pull")) & (s["time"] < hold["time"])
    assert ramp.sum() > 10
    assert np.allclose(s["F_p"][ramp], rate * (s["time"][ramp] - t0), rtol=1e-12, atol=1e-12)
    held = s["time"] >= hold["time"]
    assert np.all(s["F_p"][held] == hold["F_p"])


def test_failure_detected_once_after_rise(small_run):
    summary, path, cfg = small_run
    rf = RunFile(path)
    ev = rf.events
    fm, es = ev["first_motion"], ev["escape"]
    assert summary["status"] == "escaped"
    assert fm["time"] < es["time"] and fm["F_p"] < es["F_p"]
    di = scenes.INTRUDER_DIAMETER
    assert es["rise"] >= cfg["pull"]["escape_rise"] * di
    assert es["velocity"] >= cfg["pull"]["escape_velocity"] * math.sqrt(9.81 * di)
    s = rf.series
    z0 = ev["pull_start"]["z0"]
    rise = s["z_intruder"] - z0
    pull = s["phase"] == protocol.PHASES.index("pull")
    # Before first motion the intruder had not risen by first_motion_rise; at escape it had.
    before = pull & (s["time"] < fm["time"])
    assert np.all(rise[before] < cfg["pull"]["first_motion_rise"] * di)
    k = np.flatnonzero(s["time"] == es["time"])[0]
    assert rise[k] == pytest.approx(es["rise"])
    # Clearly out at the end: the intruder's bottom above the bed.
    assert ev["end"]["z"] - di / 2 > summary["bed_height_Di"] * di
    # Reported in F_0 units, consistent with the N values.
    assert summary["F_pf_escape"] * summary["F0_N"] == pytest.approx(summary["F_pf_escape_N"])
    assert 0 < summary["F_pf_first_motion"] < summary["F_pf_escape"]


def test_units_and_series_windows(small_run):
    summary, path, cfg = small_run
    rf = RunFile(path)
    phi = summary["packing_fraction"]
    di = scenes.INTRUDER_DIAMETER
    assert summary["F0_N"] == pytest.approx(2500 * phi * 9.81 * math.pi * di ** 3 / 4, rel=1e-12)
    tu = math.sqrt(di / 9.81)
    assert summary["time_unit_s"] == pytest.approx(tu)
    s = rf.series
    dt_samples = np.diff(s["time"])
    # One sample per sample_interval time units (rounded to whole steps).
    assert np.allclose(dt_samples, cfg["output"]["sample_interval"] * tu, rtol=0.01)
    w = rf.windowed()
    k = len(s["time"]) - 1
    inside = s["time"] > s["time"][k] - cfg["output"]["fw_window"] * tu
    assert w["F_w"][k] == pytest.approx(np.mean(s["F_w"][inside]))
    assert inside.sum() == round(0.13 / 0.05)
    # N_b is filled once a 0.84 time-unit window of the pull has closed, and is a fraction.
    pull = s["phase"] == protocol.PHASES.index("pull")
    nb = s["N_b"][pull]
    assert np.isnan(nb[0]) and np.isfinite(nb[-1]) and 0 <= nb[-1] <= 1


def test_contact_series_defined_at_every_pull_sample(small_run):
    _, path, _ = small_run
    s = RunFile(path).series
    pull = s["phase"] == protocol.PHASES.index("pull")
    # A bed of ~250 beads always has contacts; every sample's fractions are then defined.
    assert np.all(s["n_contacts"][pull] > 50)
    assert np.all((s["N_s"][pull] >= 0) & (s["N_s"][pull] <= 1))


def test_maps_and_summary_file(small_run):
    summary, path, cfg = small_run
    rf = RunFile(path)
    maps = rf.maps()
    assert [m["F_p_target_F0"] for m in maps] == [0.0, 1.0]
    assert maps[1]["F_p"] >= summary["F0_N"] * 1.0
    m = maps[0]
    assert m["count"].sum() > 100 and m["normal_z"].shape == m["count"].shape
    on_disk = json.loads((path.parent / protocol.SUMMARY_FILE).read_text())
    for key in ("F_pf_first_motion", "F_pf_escape", "F0_N", "packing_fraction", "n_beads", "steps",
                "wall_s", "backend", "options"):
        assert key in on_disk
    assert on_disk["F_pf_escape"] == summary["F_pf_escape"] and on_disk["backend"] == "numba"
    assert on_disk["options"]["dt"] == cfg["simulation"]["dt"]
    assert rf.finished and rf.summary["steps"] == summary["steps"]


@needs_numba
def test_intruder_held_on_the_floor_until_the_pull(tmp_path):
    # fill.hold_intruder presses the intruder down with k times its weight while the bed is made;
    # the pull's ramp replaces that force, and the force balance at rest counts it.
    cfg = small_config(**{"fill.hold_intruder": 2.0, "output.snapshot_every_steps": 0})
    summary = protocol.run(cfg, tmp_path, progress=False)
    rf = RunFile(tmp_path / protocol.RUN_FILE)
    relaxed = rf.snapshot(0)
    ii = relaxed.index_of("intruder")
    weight = rf.geometry["intruder_mass"] * float(np.linalg.norm(relaxed.gravity))
    assert relaxed.external_forces[ii, 2] == pytest.approx(-2.0 * weight)
    s = summary["stress_state_N"]
    assert s["external_load"] == pytest.approx(2.0 * weight)
    assert abs(s["balance_error"]) < 0.01
    # held and at rest: the floor carries the hold, the intruder's weight and the beads on it
    assert s["intruder_floor_load"] == pytest.approx(3.0 * weight + s["beads_on_intruder"], rel=0.02)
    first_pull = next(k for k, i in enumerate(rf.snapshot_info()) if i["phase"] == "pull")
    snap = rf.snapshot(first_pull)
    t0 = rf.events["pull_start"]["time"]
    assert snap.external_forces[ii, 2] == pytest.approx(weight + cfg["pull"]["rate"] * (snap.time - t0))
    assert summary["status"] == "escaped"
