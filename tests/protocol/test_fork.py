"""Forking a run at the start of its pull: same settings reproduce it, new ones reuse the packing."""

from __future__ import annotations

import numpy as np
import pytest

from granfail import protocol
from granfail.errors import ConfigError
from granfail.runfile import RunFile


def test_fork_with_same_settings_reproduces_the_pull(small_run, tmp_path):
    summary, path, _ = small_run
    again = protocol.fork(path, tmp_path / "same", {}, progress=False)
    for key in ("F_pf_first_motion", "F_pf_escape", "packing_fraction", "n_beads", "steps"):
        assert again[key] == summary[key], key
    a, b = RunFile(path).series, RunFile(tmp_path / "same" / protocol.RUN_FILE).series
    pull_a = a["phase"] == protocol.PHASES.index("pull")
    assert np.array_equal(a["z_intruder"][pull_a], b["z_intruder"])


def test_fork_at_another_rate_keeps_the_packing(small_run, tmp_path):
    summary, path, _ = small_run
    slow = protocol.fork(path, tmp_path / "slow", {"pull.rate": 10.0}, progress=False)
    assert slow["packing_fraction"] == summary["packing_fraction"] and slow["n_beads"] == summary["n_beads"]
    assert slow["pull_rate_N_per_s"] == 10.0
    assert slow["status"] == "escaped" and slow["F_pf_escape"] != summary["F_pf_escape"]
    rf = RunFile(tmp_path / "slow" / protocol.RUN_FILE)
    assert rf.events["forked_from"] == str(path)
    assert np.array_equal(rf.snapshot(0).positions, RunFile(path).snapshot(0).positions)


@pytest.mark.parametrize("key, value", [("scene.fill_height", 2.0), ("fill.hold_intruder", 1.0), ("seed", 3),
                                        ("relax.ke_threshold", 1e-4), ("scene.bead_diameter", 0.004)])
def test_fork_refuses_packing_keys(small_run, tmp_path, key, value):
    _, path, _ = small_run
    with pytest.raises(ConfigError, match=f"a fork cannot change {key!r}.*pull.*, output.*simulation.dt"):
        protocol.fork(path, tmp_path / "x", {key: value})
    assert not (tmp_path / "x").exists()


def test_fork_names_an_unknown_key(small_run, tmp_path):
    _, path, _ = small_run
    with pytest.raises(ConfigError, match="unknown config key 'pull.rat'"):
        protocol.fork(path, tmp_path / "x", {"pull.rat": 2.0})


def test_fork_with_another_contact_law_keeps_the_packing(small_run, tmp_path):
    """simulation.tangential_cap / limit_damping may change at the pull: same packing, new law, recorded."""
    summary, path, _ = small_run
    out = tmp_path / "law"
    forked = protocol.fork(path, out, {"simulation.tangential_cap": "total", "simulation.limit_damping": True},
                           progress=False)
    assert forked["status"] == "escaped" and forked["packing_fraction"] == summary["packing_fraction"]
    rf = RunFile(out / protocol.RUN_FILE)
    # the law acts: the pull takes another path (F_pf itself is read at samples, and may coincide)
    assert forked["steps"] != summary["steps"]
    pulled, base = rf.series, RunFile(path).series
    n = min(len(pulled["time"]), len(base["time"]))
    assert not np.array_equal(pulled["z_intruder"][:n], base["z_intruder"][:n])
    assert rf.config["simulation"]["tangential_cap"] == "total" and rf.config["simulation"]["limit_damping"] is True
    assert rf.options["tangential_cap"] == "total" and rf.options["limit_damping"] is True
    assert np.array_equal(rf.snapshot(0).positions, RunFile(path).snapshot(0).positions)


def test_fork_with_another_skin_pulls_the_same_packing(small_run, tmp_path):
    """simulation.skin is how the pull is integrated, not what is pulled: a fork may change it."""
    summary, path, cfg = small_run
    out = tmp_path / "skin"
    forked = protocol.fork(path, out, {"simulation.skin": 0.05}, progress=False)
    assert forked["status"] == "escaped" and forked["packing_fraction"] == summary["packing_fraction"]
    rf = RunFile(out / protocol.RUN_FILE)
    assert rf.config["simulation"]["skin"] == 0.05
    assert rf.options["skin"] == pytest.approx(0.05 * cfg["scene"]["bead_diameter"])
    # (the Numba backend's forces do not depend on the skin: the same pull to round-off)
    assert forked["F_pf_escape"] == pytest.approx(summary["F_pf_escape"], rel=1e-6)


def test_fork_with_zero_history_restarts_the_clock_and_the_contacts(small_run, tmp_path):
    """The same-engine control of a cross-backend pull: same packing, history zeroed, ramp from 0."""
    summary, path, cfg = small_run
    out = tmp_path / "zero"
    forked = protocol.fork(path, out, {}, zero_history=True, progress=False)
    assert forked["status"] == "escaped" and forked["backend"] == "numba"
    assert forked["packing_fraction"] == summary["packing_fraction"] and forked["n_beads"] == summary["n_beads"]
    rf, src = RunFile(out / protocol.RUN_FILE), RunFile(path)
    assert rf.events["pull_start"]["time"] == 0.0 and rf.events["pull_start"]["step"] == 0
    assert "zeroed" in rf.events["fork_history"]
    first = rf.snapshot(0)
    assert np.array_equal(first.positions, src.snapshot(0).positions)
    pull = rf.series["phase"] == protocol.PHASES.index("pull")
    assert rf.series["F_p"][pull][0] == pytest.approx(cfg["pull"]["rate"] * rf.series["time"][pull][0])
    # zeroing the history changes the pull (the packing's tangential springs are gone) but not
    # what the packing is: the failure force stays within the spread between packings
    assert forked["F_pf_escape"] == pytest.approx(summary["F_pf_escape"], rel=0.3)
    with pytest.raises(ConfigError, match="zero_history = 'yes' must be True or False"):
        protocol.fork(path, tmp_path / "bad", {}, zero_history="yes")


def test_fork_with_another_time_step_pulls_the_same_packing(small_run, tmp_path):
    # The pull integrated with half the step: same packing, same ramp from the same instant (to
    # within half a step), twice the steps; the failure force moves by integration error only.
    summary, path, cfg = small_run
    dt = cfg["simulation"]["dt"]
    fine = protocol.fork(path, tmp_path / "fine", {"simulation.dt": dt / 2}, progress=False)
    assert fine["dt"] == dt / 2 and fine["status"] == "escaped"
    assert fine["packing_fraction"] == summary["packing_fraction"]
    rf_src, rf = RunFile(path), RunFile(tmp_path / "fine" / protocol.RUN_FILE)
    t0_src, t0 = rf_src.events["pull_start"]["time"], rf.events["pull_start"]["time"]
    assert abs(t0 - t0_src) <= dt / 4 and rf.events["pull_start"]["step"] == 2 * rf_src.events["pull_start"]["step"]
    assert np.array_equal(rf.snapshot(0).positions, rf_src.snapshot(0).positions)
    pull = rf.series["phase"] == protocol.PHASES.index("pull")
    assert rf.series["F_p"][pull][0] == pytest.approx(cfg["pull"]["rate"] * (rf.series["time"][pull][0] - t0))
    # the failure force is a property of the packing, not of the step (this column: within 10 %)
    assert fine["F_pf_escape"] == pytest.approx(summary["F_pf_escape"], rel=0.1)


def test_pull_progress_shows_an_eta_bound_then_the_way_out(small_run, tmp_path, capsys):
    # Before escape the end is unknown (the failure force is the measurement): the bar runs to
    # pull.max_force with an upper-bound ETA; after escape it follows the rise to "out".
    _, path, _ = small_run
    summary = protocol.fork(path, tmp_path / "bar", {}, progress=True)
    assert summary["status"] == "escaped"
    err = capsys.readouterr().err
    pull = [line for line in err.replace("\r", "\n").splitlines() if line.lstrip().startswith("pull:")]
    out = [line for line in err.replace("\r", "\n").splitlines() if line.lstrip().startswith("escape:")]
    assert pull and all("ETA<=" in line and "/500 F0" in line for line in pull), pull[-1:]
    assert out and "D_i rise" in out[-1] and "ETA " in out[-1], out[-1:]


def test_progress_without_a_terminal_is_plain_lines(small_run, tmp_path, capsys, monkeypatch):
    # stderr is not a terminal here (captured): no bar, but a plain line at the interval and one
    # when each phase ends, naming the phase, the pull force in F_0, the rise, steps/s and an ETA.
    monkeypatch.setenv("GRANFAIL_PROGRESS_INTERVAL", "1e-9")
    _, path, _ = small_run
    protocol.fork(path, tmp_path / "lines", {}, progress=None)
    err = capsys.readouterr().err
    assert "\r" not in err and "%|" not in err
    lines = err.splitlines()
    pull = [line for line in lines if line.startswith("granfail: pull: ")]
    assert len(pull) > 3, lines[:5]
    assert all("F0" in line and "rise_Di" in line and "steps/s" in line and "ETA<=" in line for line in pull)
    assert any(line.startswith("granfail: pull done: ") for line in lines)
    assert any(line.startswith("granfail: escape: ") and "D_i rise" in line and "ETA " in line for line in lines)



def test_fork_from_the_command_line(small_run, tmp_path, capsys):
    from granfail.cli import main

    summary, path, _ = small_run
    out = tmp_path / "cli"
    assert main(["fork", str(path), "--set", "pull.rate=10", "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr()
    forked = RunFile(out / protocol.RUN_FILE)
    assert forked.summary["pull_rate_N_per_s"] == 10.0 and forked.events["forked_from"] == str(path)
    assert forked.summary["packing_fraction"] == summary["packing_fraction"]
    assert f"escape {forked.summary['F_pf_escape']:.4g} F_0" in text.out
    # the same folder again is refused (a finished fork is not replaced silently); --force replaces it
    assert main(["fork", str(path), "--set", "pull.rate=10", "--out", str(out)]) == 2
    assert "already exists" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--set", "scene.youngs_scale=0.5"], "a fork cannot change 'scene.youngs_scale'"),
    (["--set", "fill.mass_flow_rate=2"], "a fork cannot change 'fill.mass_flow_rate'"),
    (["--set", "pull.rate=-1"], "pull.rate = -1 must be >= 0.001"),
    (["--set", "pull.rate"], "must look like section.key=value"),
])
def test_fork_command_line_refuses_before_any_work(small_run, tmp_path, capsys, argv, message):
    from granfail.cli import main

    _, path, _ = small_run
    out = tmp_path / "bad"
    assert main(["fork", str(path), *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("granfail: error: ") and message in err
    assert not out.exists()


def test_fork_command_line_refuses_a_missing_or_unpulled_source(tmp_path, capsys):
    from granfail.cli import main

    assert main(["fork", str(tmp_path / "nope.h5"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
