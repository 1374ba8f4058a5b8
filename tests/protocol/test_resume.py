"""A run killed (SIGKILL) in the middle resumes to the same result as an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from granfail import protocol
from granfail.protocol.driver import KILL_ENV
from granfail.runfile import RunFile

from .conftest import needs_numba, small_config

_CHILD = """
import json, sys
from granfail import protocol
cfg = json.loads(sys.argv[1])
protocol.run(cfg, sys.argv[2], progress=False)
"""


def _blocks_before_pull(path) -> int:
    """Checkpoints a run that checkpoints at every block has made when its pull starts."""
    rf = RunFile(path)
    starts = rf.events["phase_starts"]
    cfg = rf.config
    dt = cfg["simulation"]["dt"]
    fill_block = round(cfg["fill"]["batch_interval"] / dt)
    sample_block = round(cfg["output"]["sample_interval"] * (0.0349 / 9.81) ** 0.5 / dt)
    return 1 + starts["settle"]["step"] // fill_block + (starts["pull"]["step"] - starts["settle"]["step"]) // sample_block


@needs_numba
@pytest.mark.parametrize("where", ["fill", "pull"])
def test_resume_after_kill_gives_the_same_result(small_run, tmp_path, where):
    reference, ref_path, _ = small_run
    # Checkpoint at every block so that the kill lands at a known place: early in the fill, or
    # a few samples into the pull (where the failure detector and N_b windows hold state).
    kill_after = 5 if where == "fill" else _blocks_before_pull(ref_path) + 4
    cfg = small_config(**{"output.checkpoint_wall_s": 0.0})
    env = dict(os.environ, **{KILL_ENV: str(kill_after)})
    proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(cfg), str(tmp_path)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    path = tmp_path / protocol.RUN_FILE
    rf = RunFile(path)
    assert not rf.finished and rf.has_checkpoint
    assert not (tmp_path / protocol.SUMMARY_FILE).exists()
    assert rf.checkpoint_info()["phase"] == where
    resumed = protocol.resume(path, progress=False, checkpoint_wall_s=1000.0)
    for key in ("F_pf_first_motion", "F_pf_escape", "F0_N", "packing_fraction", "n_beads", "steps",
                "simulated_time_s", "bed_height_Di"):
        assert resumed[key] == reference[key], key
    a, b = RunFile(ref_path), RunFile(path)
    sa, sb = a.series, b.series
    for name in sa:
        assert np.array_equal(sa[name], sb[name], equal_nan=True), name
    assert len(a) == len(b)
    last_a, last_b = a.snapshot(-1), b.snapshot(-1)
    assert np.array_equal(last_a.positions, last_b.positions)
    assert np.array_equal(last_a.contacts.normal_force, last_b.contacts.normal_force)
    assert b.events["escape"] == a.events["escape"]


@needs_numba
def test_resume_refuses_a_finished_run(small_run):
    from granfail.errors import ConfigError

    _, path, _ = small_run
    with pytest.raises(ConfigError, match="finished run"):
        protocol.resume(path)
