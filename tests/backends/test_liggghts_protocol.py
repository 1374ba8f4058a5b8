"""The pull-out protocol on the LIGGGHTS backend: same API, run file and summary as on Numba."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from granfail import protocol
from granfail.protocol.driver import KILL_ENV
from granfail.runfile import RunFile
from tests.backends.liggghts_helpers import needs_liggghts
from tests.protocol.conftest import small_config

pytestmark = needs_liggghts

_CHILD = """
import json, sys
from granfail import protocol
protocol.run(json.loads(sys.argv[1]), sys.argv[2], backend="liggghts", progress=False)
"""


@pytest.fixture(scope="module")
def lig_run(tmp_path_factory):
    """The small column of the protocol tests, run on LIGGGHTS, checkpointing at every block."""
    out = tmp_path_factory.mktemp("lig_run")
    cfg = small_config(**{"output.checkpoint_wall_s": 0.0})
    return protocol.run(cfg, out, backend="liggghts", progress=False), out / protocol.RUN_FILE, cfg


def test_protocol_runs_on_liggghts(lig_run):
    summary, path, _ = lig_run
    assert summary["backend"] == "liggghts" and summary["status"] == "escaped"
    assert summary["relax_status"] == "converged"
    assert 150 < summary["n_beads"] < 400
    assert 0.0 < summary["F_pf_first_motion_N"] <= summary["F_pf_escape_N"]
    stress = summary["stress_state_N"]
    # at rest before the pull the walls carry the bed and the intruder
    assert stress["floor_load"] + stress["side_wall_load"] == pytest.approx(stress["weight"], rel=1e-2)
    assert abs(stress["balance_error"]) < 1e-2 * stress["weight"]
    rf = RunFile(path)
    assert rf.finished and rf.backend == "liggghts"
    assert rf.config["backend"] == "liggghts"  # the stored config reproduces this run
    assert len(rf.snapshot_info()) >= 2
    snap = rf.snapshot(0)  # the bed at rest, as the pull starts
    assert len(snap.contacts) > summary["n_beads"] and snap.n_bodies == summary["n_beads"] + 1
    series = rf.series
    assert all(math.isfinite(x) for x in series["F_p"][:10])


def test_checkpoints_change_nothing_on_liggghts(lig_run, tmp_path):
    # Until 2026-12-17 every save made LIGGGHTS's next run start with a set-up, which moves sliding
    # contacts: the same config gave packing fraction 0.484104 / 0.484049 and escape 2.142 /
    # 2.083 N with checkpoint_wall_s 0 and 3600, so a result depended on the machine's speed.
    reference, _, _ = lig_run
    summary = protocol.run(small_config(**{"output.checkpoint_wall_s": 3600.0}), tmp_path, backend="liggghts",
                           progress=False)
    for key in ("F_pf_first_motion", "F_pf_escape", "n_beads", "packing_fraction", "steps", "simulated_time_s"):
        assert summary[key] == reference[key], key


def test_resume_after_kill_on_liggghts_continues_from_the_checkpoint(lig_run, tmp_path):
    """A resumed LIGGGHTS run starts with a set-up (a restart holds no forces): it continues the
    killed run exactly up to the checkpoint, then as that run would after a set-up there, the
    same way every time (docs/liggghts.md, "Run boundaries")."""
    import shutil

    reference, ref_path, cfg = lig_run
    # the killed child cannot clean up: keep its LIGGGHTS working directory inside tmp_path
    work = tmp_path / "work"
    work.mkdir()
    # (killed in the relaxation, the 150th of about 280 checkpoints: samples before and after)
    env = dict(os.environ, **{KILL_ENV: "150", "GRANFAIL_LIGGGHTS_WORKDIR": str(work)})
    proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(cfg), str(tmp_path / "run")], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    path = tmp_path / "run" / protocol.RUN_FILE
    rf = RunFile(path)
    assert not rf.finished and rf.has_checkpoint
    killed_at = rf.checkpoint_info()["step"]
    twin = tmp_path / "twin" / protocol.RUN_FILE
    twin.parent.mkdir()
    shutil.copy(path, twin)
    resumed = protocol.resume(path, backend="liggghts", progress=False)
    again = protocol.resume(twin, backend="liggghts", progress=False)
    assert resumed["status"] == "escaped"
    for key in ("F_pf_first_motion", "F_pf_escape", "n_beads", "steps", "simulated_time_s", "bed_height_Di"):
        assert resumed[key] == again[key], key
    # up to the checkpoint the resumed run is the uninterrupted one, sample for sample
    ours, ref = RunFile(path).series, RunFile(ref_path).series
    n = int(np.count_nonzero(np.asarray(ours["step"]) <= killed_at))
    assert 0 < n < len(ours["step"])
    for key in ("F_p", "z_intruder", "E_k"):
        np.testing.assert_array_equal(ours[key][:n], ref[key][:n])


def test_cli_runs_the_protocol_on_liggghts(tmp_path):
    import tomli_w

    from granfail import cli
    from tests.protocol.conftest import SMALL

    cfg_file = tmp_path / "small.toml"
    cfg_file.write_text(tomli_w.dumps(SMALL))
    out = tmp_path / "out"
    cli.main(["run", str(cfg_file), "--backend", "liggghts", "--out", str(out), "--no-progress"])
    summary = json.loads((out / protocol.SUMMARY_FILE).read_text())
    assert summary["backend"] == "liggghts" and summary["status"] == "escaped"
    assert RunFile(out / protocol.RUN_FILE).backend == "liggghts"
    assert summary["F_pf_first_motion_N"] > 0


def test_numba_packing_pulled_on_liggghts(tmp_path):
    """A relaxed Numba packing handed to LIGGGHTS (positions, velocities, spins; zero history)."""
    cfg = small_config()
    src = tmp_path / "numba"
    protocol.run(cfg, src, progress=False)
    summary = protocol.fork(src / protocol.RUN_FILE, tmp_path / "lig", {}, backend="liggghts", progress=False)
    control = protocol.fork(src / protocol.RUN_FILE, tmp_path / "ctl", {}, zero_history=True, progress=False)
    assert summary["backend"] == "liggghts" and summary["status"] == "escaped"
    rf = RunFile(tmp_path / "lig" / protocol.RUN_FILE)
    assert rf.backend == "liggghts" and "from a numba packing" in rf.events["fork_history"]
    np.testing.assert_array_equal(rf.snapshot(0).positions[:, 2],
                                  RunFile(src / protocol.RUN_FILE).snapshot(0).positions[:, 2])
    # the same state and the same law on both engines: the pulls differ by round-off growth only
    # (a chaotic packing: the failure force agrees to the spread of perturbed pulls, not bitwise)
    assert summary["F_pf_escape"] == pytest.approx(control["F_pf_escape"], rel=0.25)


def test_liggghts_packing_pulled_on_numba(lig_run, tmp_path):
    """The other way round: LIGGGHTS's relaxed packing handed to Numba (zero history)."""
    summary, path, _ = lig_run
    forked = protocol.fork(path, tmp_path / "nb", {}, backend="numba", progress=False)
    assert forked["backend"] == "numba" and forked["status"] == "escaped"
    assert forked["n_beads"] == summary["n_beads"] and forked["packing_fraction"] == summary["packing_fraction"]
    rf = RunFile(tmp_path / "nb" / protocol.RUN_FILE)
    assert "from a liggghts packing" in rf.events["fork_history"]
    np.testing.assert_allclose(rf.snapshot(0).positions, RunFile(path).snapshot(0).positions, rtol=0, atol=1e-12)
    assert forked["F_pf_escape"] == pytest.approx(summary["F_pf_escape"], rel=0.3)
