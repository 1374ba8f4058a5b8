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


def test_fork_refuses_packing_keys(small_run, tmp_path):
    _, path, _ = small_run
    with pytest.raises(ConfigError, match="a fork can only change pull.*, output.* keys"):
        protocol.fork(path, tmp_path / "x", {"scene.fill_height": 2.0})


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
