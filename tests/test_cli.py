"""The granfail command line: exit codes and messages, a small run, info and resume."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import granfail
from granfail import config
from granfail.cli import main

from tests.protocol.conftest import SMALL


def _small_toml(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(config.to_toml(config.merge(config.defaults(), SMALL)))
    return p


@pytest.mark.parametrize("override, message", [
    ("scene.heigth=2", "unknown config key 'scene.heigth'"),
    ("scene.fill_height=-1", "scene.fill_height = -1 must be > 0"),
    ("scene.column_diameter=0.9", "is not wider than the intruder"),
    ("fill.n_beads=100000", "fill.n_beads = 100000 beads do not fit"),
])
def test_bad_config_exits_2_before_any_work(tmp_path, capsys, override, message):
    out = tmp_path / "out"
    rc = main(["run", "--preset", "demo", "--out", str(out), "--set", override])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("granfail: error: ") and message in err
    assert not out.exists()          # nothing was created, nothing ran


def test_bad_config_file_and_missing_inputs(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene]\ncolumn_diameter = 0.5\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "column_diameter = 0.5 D_i is not wider than the intruder" in capsys.readouterr().err
    bad.write_text("[pull]\nspeed = 3\n")
    assert main(["run", str(bad)]) == 2
    assert "unknown config key 'pull.speed'" in capsys.readouterr().err
    assert main(["run"]) == 2
    assert "give a config file or --preset" in capsys.readouterr().err
    assert main(["run", "--preset", "demo", "--backend", "nosuch", "--out", str(tmp_path / "o")]) == 2
    assert "unknown backend 'nosuch'" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "missing.h5")]) == 2
    assert "does not exist" in capsys.readouterr().err
    # argparse's own usage errors also exit with 2.
    with pytest.raises(SystemExit) as exc:
        main(["run", "--preset"])
    assert exc.value.code == 2


def test_unstable_time_step_is_refused(tmp_path, capsys):
    rc = main(["run", "--preset", "demo", "--set", "simulation.dt=1e-3", "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "time step above the stable limit" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_config_command_prints_resolved_toml(capsys):
    assert main(["config", "--preset", "demo", "--seed", "7", "--set", "pull.rate=12.5"]) == 0
    text = capsys.readouterr().out
    import tomllib
    cfg = tomllib.loads(text)
    assert cfg["seed"] == 7 and cfg["pull"]["rate"] == 12.5 and cfg["scene"]["youngs_scale"] == 3e-3


@pytest.mark.skipif("numba" not in granfail.available_backends(), reason="needs the numba backend")
def test_run_info_resume_via_console_script(tmp_path):
    # the script installed beside this interpreter (CI runs .venv/bin/python without .venv/bin on PATH)
    beside = Path(sys.executable).with_name("granfail")
    exe = str(beside) if beside.exists() else shutil.which("granfail")
    if exe is None:
        pytest.skip("granfail console script not installed")
    out = tmp_path / "run"
    proc = subprocess.run([exe, "run", str(_small_toml(tmp_path)), "--out", str(out), "--seed", "2"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    # Not a terminal: no progress bars in the output.
    assert "it/s" not in proc.stderr and "%|" not in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 2 and summary["F_pf_escape"] > 0
    assert f"escape {summary['F_pf_escape']:.4g} F_0" in proc.stdout
    info = subprocess.run([exe, "info", str(out / "run.h5"), "--json"], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0
    data = json.loads(info.stdout)
    assert data["finished"] and data["summary"]["F_pf_escape"] == summary["F_pf_escape"]
    assert data["n_snapshots"] >= 2
    stored = subprocess.run([exe, "info", str(out / "run.h5"), "--config"], capture_output=True, text=True, timeout=60)
    import tomllib
    # The stored config is the complete one the run used: running it again reproduces the run.
    assert config.validate(tomllib.loads(stored.stdout)) == config.build(path=_small_toml(tmp_path),
                                                                         overrides=["seed=2"])
    text = subprocess.run([exe, "info", str(out / "run.h5")], capture_output=True, text=True, timeout=60)
    assert "finished" in text.stdout and "granfail run file" in text.stdout
    again = subprocess.run([exe, "resume", str(out / "run.h5")], capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and "finished run" in again.stderr
    # A second run into the same folder does not silently replace the first.
    twice = subprocess.run([exe, "run", str(_small_toml(tmp_path)), "--out", str(out)], capture_output=True,
                           text=True, timeout=120)
    assert twice.returncode == 2 and "already exists" in twice.stderr and "--force" in twice.stderr
