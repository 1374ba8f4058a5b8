"""simulation.pull_dt: the pull integrated with its own time step (the pour needs a short one, the pull not)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from granfail import protocol
from granfail.errors import ConfigError, StabilityError
from granfail.protocol.driver import KILL_ENV
from granfail.protocol.plan import make_plan
from granfail.runfile import RunFile
from tests.protocol.conftest import small_config
from tests.protocol.test_resume import _CHILD, _blocks_before_pull


def test_a_run_with_pull_dt_pulls_as_a_fork_with_that_step_does(small_run, tmp_path):
    # Same packing (the fill and relaxation are the small run's, step for step), then the pull
    # on the new step's clock: the same pull as forking the small run with simulation.dt = pull_dt.
    summary, path, cfg = small_run
    dt = cfg["simulation"]["dt"]
    run = protocol.run(small_config(**{"simulation.pull_dt": dt / 2}), tmp_path / "run", progress=False)
    fork = protocol.fork(path, tmp_path / "fork", {"simulation.dt": dt / 2}, progress=False)
    assert run["dt"] == dt and run["pull_dt"] == dt / 2 and run["status"] == "escaped"
    assert run["packing_fraction"] == summary["packing_fraction"]
    assert run["F_pf_escape"] == fork["F_pf_escape"] and run["F_pf_first_motion"] == fork["F_pf_first_motion"]
    a, b = RunFile(tmp_path / "run" / protocol.RUN_FILE), RunFile(tmp_path / "fork" / protocol.RUN_FILE)
    pull = a.series["phase"] == protocol.PHASES.index("pull")
    assert np.array_equal(a.series["z_intruder"][pull], b.series["z_intruder"])
    # steps are counted as taken: the small run's steps before the pull, then the pull's
    ev, src = a.events["pull_start"], RunFile(path).events["pull_start"]
    assert ev["steps_before"] == src["step"] and ev["step"] == 2 * src["step"]
    assert run["steps"] == src["step"] + (fork["steps"] - b.events["pull_start"]["step"])
    # the pull samples every sample_interval on its own clock
    t = a.series["time"][pull]
    assert np.allclose(np.diff(t), np.diff(t)[0], rtol=1e-9)


def test_resume_in_the_pull_continues_on_the_pull_step(small_run, tmp_path):
    # Killed a few samples into the pull (checkpoints at every block), resumed: the same result
    # as the same run uninterrupted, so the resume builds its simulator on the pull's step.
    _, ref_path, cfg = small_run
    pull_dt = cfg["simulation"]["dt"] / 2
    whole = protocol.run(small_config(**{"simulation.pull_dt": pull_dt}), tmp_path / "whole", progress=False)
    part_cfg = small_config(**{"simulation.pull_dt": pull_dt, "output.checkpoint_wall_s": 0.0})
    env = dict(os.environ, **{KILL_ENV: str(_blocks_before_pull(ref_path) + 4)})
    proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(part_cfg), str(tmp_path / "part")], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    path = tmp_path / "part" / protocol.RUN_FILE
    assert RunFile(path).checkpoint_info()["phase"] == "pull"
    resumed = protocol.resume(path, progress=False, checkpoint_wall_s=1000.0)
    for key in ("F_pf_first_motion", "F_pf_escape", "steps", "simulated_time_s", "pull_dt"):
        assert resumed[key] == whole[key], key


def test_pull_dt_is_checked_before_any_work():
    with pytest.raises(StabilityError, match="simulation.pull_dt above the stable limit of the pull"):
        make_plan(small_config(**{"simulation.pull_dt": 1e-3}))
    with pytest.raises(ConfigError, match="simulation.pull_dt = 0.0 must be >= 1e-09"):
        make_plan(small_config(**{"simulation.pull_dt": 0.0}))
    plan = make_plan(small_config())
    assert plan.pull_dt == plan.dt and plan.pull_sample_block == plan.sample_block
