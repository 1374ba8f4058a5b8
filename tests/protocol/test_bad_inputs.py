"""Bad and hostile inputs: each is refused with exit status 2 and one line naming the key or path,
before any work, and leaves the run file (if any) as it was."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from granfail import config, protocol, study
from granfail.cli import main
from granfail.errors import ConfigError
from granfail.protocol.driver import KILL_ENV
from granfail.runfile import RunFile
from tests.protocol.conftest import SMALL, needs_numba, small_config


def _digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _refused(capsys, argv, message):
    """``granfail argv`` exits 2 with one 'granfail: error:' line containing ``message``."""
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("granfail: error: ") and message in lines[0], err
    assert "Traceback" not in err
    return lines[-1]


@pytest.fixture()
def run_copy(small_run, tmp_path):
    """A private copy of the small run's file (tests may try to damage it)."""
    _, path, _ = small_run
    out = tmp_path / "copy" / "run.h5"
    out.parent.mkdir()
    shutil.copy(path, out)
    return out


def _small_toml(tmp_path, **changes):
    p = tmp_path / "small.toml"
    p.write_text(config.to_toml(config.merge(config.merge(config.defaults(), SMALL), config.nest(changes))))
    return p


# ------------------------------------------------------------------- data lost or mixed
def test_analyse_refuses_to_write_its_csv_over_the_run_file(run_copy, capsys):
    before = _digest(run_copy)
    _refused(capsys, ["analyse", str(run_copy), "--csv", str(run_copy)], "is the input")
    assert _digest(run_copy) == before


def test_analyse_csv_into_an_unwritable_place_is_refused_before_writing(run_copy, tmp_path, capsys):
    before = _digest(run_copy)
    _refused(capsys, ["analyse", str(run_copy), "--csv", str(tmp_path / "no" / "such" / "ph.csv")], "does not exist")
    _refused(capsys, ["analyse", str(run_copy), "--csv", "/proc/ph.csv"], "cannot be written")
    assert _digest(run_copy) == before


def _hold_lock(path: Path) -> subprocess.Popen:
    """Another process that holds the run file's lock until killed."""
    code = textwrap.dedent(f"""
        import sys, time
        from granfail import runlock
        runlock.acquire({str(path)!r}, "granfail run (test)")
        print("held", flush=True)
        time.sleep(600)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_run_file_has_one_writer(run_copy, tmp_path, capsys):
    # A second run into the folder, a resume, an analysis and a fork onto it are all refused
    # while another live process holds the file; the message names that process.
    holder = _hold_lock(run_copy)
    try:
        before = _digest(run_copy)
        line = _refused(capsys, ["run", str(_small_toml(tmp_path)), "--out", str(run_copy.parent), "--force"],
                        "is in use by process")
        assert str(holder.pid) in line
        _refused(capsys, ["resume", str(run_copy)], f"is in use by process {holder.pid}")
        _refused(capsys, ["analyse", str(run_copy)], f"is in use by process {holder.pid}")
        assert _digest(run_copy) == before
    finally:
        holder.kill()
        holder.wait()
    # A killed holder releases the lock: the file can be used again.
    assert main(["analyse", str(run_copy), "--workers", "1"]) == 0


@needs_numba
def test_two_runs_started_together_do_not_share_a_file(tmp_path):
    out = tmp_path / "same"
    cfg = str(_small_toml(tmp_path))
    cmd = [sys.executable, "-m", "granfail.cli", "run", cfg, "--out", str(out), "--no-progress"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=600) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes == [0, 2], results
    loser = next(err for p, (_, err) in zip(procs, results) if p.returncode == 2)
    assert "is in use by process" in loser or "already exists" in loser
    rf = RunFile(out / "run.h5")
    assert rf.finished
    t = rf.series["time"]
    assert np.all(np.diff(t) > 0)  # one run's rows, time never going back


@needs_numba
def test_resume_while_the_run_is_paused_is_refused(tmp_path):
    # A paused run keeps its lock: a resume meanwhile is refused (naming the process), and the
    # run, continued, ends alone in its file with time never going back.
    import signal

    out = tmp_path / "p"
    cfg = _small_toml(tmp_path, **{"output.checkpoint_wall_s": 0.5})
    run = subprocess.Popen([sys.executable, "-m", "granfail.cli", "run", str(cfg), "--out", str(out), "--no-progress"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    path = out / "run.h5"
    try:
        deadline = time.time() + 300
        while time.time() < deadline:
            try:
                if path.exists() and RunFile(path).has_checkpoint and (RunFile(path).checkpoint_info() or {}).get(
                        "phase") in ("settle", "relax", "pull"):
                    break
            except ConfigError:
                pass
            time.sleep(0.2)
        run.send_signal(signal.SIGSTOP)
        time.sleep(0.5)
        again = subprocess.run([sys.executable, "-m", "granfail.cli", "resume", str(path), "--no-progress"],
                               capture_output=True, text=True, timeout=120)
        assert again.returncode == 2 and f"is in use by process {run.pid}" in again.stderr, again.stderr
    finally:
        run.send_signal(signal.SIGCONT)
    run.communicate(timeout=600)
    assert run.returncode == 0
    rf = RunFile(path)
    assert rf.finished and np.all(np.diff(rf.series["time"]) > 0)


@needs_numba
def test_reading_a_run_while_it_is_written(tmp_path):
    # `granfail info` polled during a run: every answer is the file's state or a clear
    # "being written, try again", never a traceback.
    out = tmp_path / "w"
    cfg = _small_toml(tmp_path, **{"output.checkpoint_wall_s": 0.2})
    run = subprocess.Popen([sys.executable, "-m", "granfail.cli", "run", str(cfg), "--out", str(out), "--no-progress"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    answers = []
    while run.poll() is None:
        if (out / "run.h5").exists():
            p = subprocess.run([sys.executable, "-m", "granfail.cli", "info", str(out / "run.h5"), "--json"],
                               capture_output=True, text=True, timeout=60)
            assert "Traceback" not in p.stderr, p.stderr
            assert p.returncode == 0 or (p.returncode == 2 and "try again" in p.stderr), p.stderr
            answers.append(p.returncode)
        time.sleep(0.05)
    assert run.returncode == 0 and answers


def test_sweep_reuses_a_point_only_when_its_whole_config_matches(small_run, tmp_path, capsys):
    summary, path, cfg = small_run
    grid = {"seed": [cfg["seed"]]}
    point = tmp_path / "study" / study.point_name({"seed": cfg["seed"]})
    point.mkdir(parents=True)
    shutil.copy(path, point / "run.h5")
    (point / "summary.json").write_text(json.dumps(summary))
    rows = study.sweep(cfg, grid, tmp_path / "study", max_workers=1, plot=False)
    assert rows[0]["F_pf_escape"] == summary["F_pf_escape"]  # same config: reused
    other = config.merge(cfg, {"pull": {"rate": cfg["pull"]["rate"] / 2}})
    with pytest.raises(ConfigError, match=r"holds a run of another config \(pull.rate = .* there"):
        study.sweep(other, grid, tmp_path / "study", max_workers=1, plot=False)


def test_sweep_refuses_bad_workers_before_writing(tmp_path, capsys):
    out = tmp_path / "study"
    _refused(capsys, ["sweep", "--preset", "study", "--out", str(out), "--workers", "-1"], "--workers -1")
    assert not out.exists()


@needs_numba
def test_every_resume_moves_forward_even_when_killed_soon(tmp_path):
    # Each process is killed right after its third checkpoint; checkpoints come soon after a
    # start and at every pull snapshot, so every resume advances and the run ends.
    out = tmp_path / "k"
    cfg_file = _small_toml(tmp_path)
    env = {**os.environ, KILL_ENV: "3"}
    cmd = [sys.executable, "-m", "granfail.cli", "run", str(cfg_file), "--out", str(out), "--no-progress"]
    subprocess.run(cmd, env=env, capture_output=True, timeout=600)
    path = out / "run.h5"
    steps = [RunFile(path).checkpoint_info()["step"]]
    for _ in range(60):
        if RunFile(path).finished:
            break
        subprocess.run([sys.executable, "-m", "granfail.cli", "resume", str(path), "--no-progress"], env=env,
                       capture_output=True, timeout=600)
        info = RunFile(path).checkpoint_info()
        if not RunFile(path).finished:
            assert info["step"] > steps[-1], "a resume made no progress"
            steps.append(info["step"])
    assert RunFile(path).finished and RunFile(path).summary["status"] == "escaped"


def test_reading_a_file_being_written_says_so(run_copy, capsys):
    # A reader that meets a broken file while a writer holds its lock is told to try again.
    with h5py.File(run_copy, "a") as f:
        del f["series"]
    holder = _hold_lock(run_copy)
    try:
        _refused(capsys, ["plot", str(run_copy), "--out", str(run_copy.parent / "x.png")], "is being written by process")
    finally:
        holder.kill()
        holder.wait()
    _refused(capsys, ["plot", str(run_copy), "--out", str(run_copy.parent / "x.png")], "not a complete granfail run file")


# ------------------------------------------------------------------ one-line errors
def test_config_path_that_is_a_folder(tmp_path, capsys):
    _refused(capsys, ["config", "--preset", "demo", str(tmp_path)], "is a folder")
    from granfail import Scene

    with pytest.raises(ConfigError, match="is a folder"):
        Scene.from_toml(tmp_path)


def test_config_file_not_utf8(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_bytes(b"seed = 1\n# \xff\xfe caf\xe9\n")
    _refused(capsys, ["config", str(p)], "is not UTF-8")


def test_empty_config_file_needs_a_preset(tmp_path, capsys):
    p = tmp_path / "empty.toml"
    p.write_text("")
    _refused(capsys, ["config", str(p)], "sets no keys; name a preset")
    assert main(["config", "--preset", "demo", str(p)]) == 0


@pytest.mark.parametrize("where, message", [
    ("/proc/granfail_x", "cannot create the output folder"),
    ("/dev/null", "exists and is not a folder"),
])
def test_run_out_at_an_impossible_place(tmp_path, capsys, where, message):
    _refused(capsys, ["run", str(_small_toml(tmp_path)), "--out", where], message)


def test_run_out_at_a_regular_file(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("keep me")
    _refused(capsys, ["run", str(_small_toml(tmp_path)), "--out", str(f)], "exists and is not a folder")
    assert f.read_text() == "keep me"


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_run_out_whose_run_file_is_a_folder(tmp_path, capsys, force):
    (tmp_path / "d" / "run.h5").mkdir(parents=True)
    line = _refused(capsys, ["run", str(_small_toml(tmp_path)), "--out", str(tmp_path / "d"), *force],
                    "exists and is not a file")
    assert "resume it" not in line


def test_plot_out_checked_before_plotting(run_copy, tmp_path, capsys):
    _refused(capsys, ["plot", str(run_copy), "--out", str(tmp_path / "fig.xyz")], "unknown image type '.xyz'")
    _refused(capsys, ["plot", str(run_copy), "--out", str(tmp_path / "nope" / "fig.png")], "does not exist")
    _refused(capsys, ["plot", str(run_copy), "--out", "/proc/fig.png"], "cannot be written")
    _refused(capsys, ["plot", str(run_copy), "--out", str(run_copy)], "is the input")


def test_plot_prints_the_path_it_wrote(run_copy, tmp_path, capsys):
    folder = tmp_path / "figs"
    folder.mkdir()
    assert main(["plot", str(run_copy), "--out", str(folder)]) == 0
    printed = Path(capsys.readouterr().out.strip())
    assert printed == folder / "road_to_failure.png" and printed.is_file()
    assert main(["plot", str(run_copy), "--out", str(tmp_path / "noext")]) == 0
    printed = Path(capsys.readouterr().out.strip())
    assert printed == tmp_path / "noext.png" and printed.is_file()


def _incomplete(tmp_path) -> Path:
    p = tmp_path / "fake.h5"
    with h5py.File(p, "w") as f:
        f.attrs["format"] = "granfail-run"
    return p


@pytest.mark.parametrize("cmd", [["info"], ["resume"], ["analyse"], ["plot"], ["fork"]])
def test_hdf5_file_that_claims_to_be_a_run_file(tmp_path, capsys, cmd):
    from granfail.runfile import FORMAT

    p = _incomplete(tmp_path)
    with h5py.File(p, "a") as f:
        f.attrs["format"] = FORMAT
    extra = ["--out", str(tmp_path / "o")] if cmd == ["fork"] else []
    _refused(capsys, [*cmd, str(p), *extra], "is not a complete granfail run file")


def test_run_file_with_damaged_bytes(run_copy, capsys):
    data = bytearray(run_copy.read_bytes())
    with h5py.File(run_copy, "r") as f:
        ds = f["snapshots"][sorted(f["snapshots"])[-1]]["positions"]
        offset = ds.id.get_offset() if ds.chunks is None else ds.id.get_chunk_info(0).byte_offset
    data[offset:offset + 64] = b"\xa5" * 64
    run_copy.write_bytes(bytes(data))
    before = _digest(run_copy)
    _refused(capsys, ["analyse", str(run_copy), "--workers", "1"], "is damaged")
    assert _digest(run_copy) == before


def test_plain_resume_uses_the_backend_of_the_checkpoint(run_copy, capsys):
    # The checkpoint holds one backend's state; asking for another names the one it needs.
    with h5py.File(run_copy, "a") as f:
        del f["summary"]
    _refused(capsys, ["resume", str(run_copy), "--backend", "liggghts"], "resume it with --backend numba")


def test_interrupted_start_says_nothing_to_resume(tmp_path):
    out = tmp_path / "r"
    code = textwrap.dedent(f"""
        import os, signal, sys
        from granfail import cli, protocol
        real = protocol.PulloutRun.start
        def start(*a, **k):
            raise KeyboardInterrupt
        protocol.PulloutRun.start = start
        sys.exit(cli.main(["run", {str(_small_toml(tmp_path))!r}, "--out", {str(out)!r}]))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 130 and "Traceback" not in proc.stderr
    assert "nothing to resume" in proc.stderr


# ---------------------------------------------------------------- bad values in a config
@pytest.mark.parametrize("override, message", [
    ("scene.fill_height=1e6", "scene.fill_height = 1000000.0 must be <= 20"),
    ("fill.insert_height=1e6", "fill.insert_height = 1000000.0 must be <= 20"),
    ("scene.youngs_scale=1e-300", "scene.youngs_scale = 1e-300 must be >= 1e-06"),
    ("scene.mu_bead_bead=1e6", "scene.mu_bead_bead = 1000000.0 must be <= 10"),
    ("pull.rate=1e-300", "pull.rate = 1e-300 must be >= 0.001"),
    ("output.map_forces=[inf]", "output.map_forces[0] = inf must be a finite number"),
    ("simulation.skin=1e6", "simulation.skin = 1000000.0 must be <= 5 bead diameters"),
    ("simulation.threads=1000000", "simulation.threads = 1000000 must be <= 1024"),
    ("seed=100000000000000000000000000", "seed = 100000000000000000000000000 must be <= 9.22337e+18"),
    ("fill.batch_interval=1e6", "fill.batch_interval = 1000000.0 must be <= 1"),
    ("output.sample_interval=1e-12", "output.sample_interval = 1e-12 must be >= 0.0001"),
    ("simulation.chunk_steps=true", "simulation.chunk_steps = True must be an integer, not a boolean"),
    # ours
    ("pull.rate=nan", "pull.rate = nan must be finite"),
    ("scene.friction='ice'", "scene.friction = 'ice'; allowed: 'table1', 'low'"),
    ("seed=-1", "seed = -1 must be >= 0"),
    ("output.map_forces=[1, 'a']", "output.map_forces[1] = 'a' must be a finite number"),
    ("simulation.dt=0.5", "simulation.dt = 0.5 must be <= 0.01 s"),
    ("simulation.skin=-1", "simulation.skin = -1 must be > 0 or 'auto'"),
    ("fill.pour_fraction=0.7", "fill.pour_fraction = 0.7 must be <= 0.64"),
    ("pull.escape_rise=0.001", "pull.escape_rise = 0.001 must be >= pull.first_motion_rise"),
    ("fill.hold_intruder=-1", "fill.hold_intruder = -1 must be >= 0"),
    ("output.compression=12", "output.compression = 12 must be <= 9"),
    ("pull.after_escape='wait'", "pull.after_escape = 'wait'; allowed: 'hold', 'ramp'"),
    ("simulation.dt=1e-4", "time step above the stable limit"),
    ("scene.youngs_scale=1e-5", "simulation.dt = 'auto' = simulation.dt_reference / sqrt(scene.youngs_scale)"),
    ("pull.rate=0.001;simulation.dt=1e-8", "pull.rate = 0.001 N/s would take up to"),
    ("fill.batch_interval=0.5;fill.max_time=0.2", "fill.batch_interval = 0.5 s is longer than fill.max_time"),
    ("output.sample_interval=0.0001;simulation.dt=1e-5;scene.youngs_scale=1e-4",
     "output.sample_interval = 0.0001 time units"),
])
def test_bad_config_values_named_before_any_work(tmp_path, capsys, override, message):
    out = tmp_path / "o"
    sets = [x for o in override.split(";") for x in ("--set", o)]
    _refused(capsys, ["run", "--preset", "demo", "--out", str(out), *sets], message)
    assert not out.exists()


def test_config_keys_lists_every_key_with_its_range(capsys):
    assert main(["config", "--keys"]) == 0
    text = capsys.readouterr().out
    for path in config.all_keys():
        line = next((ln for ln in text.splitlines() if ln.split(" ", 1)[0] == path), None)
        assert line is not None, path
        spec = config._key(path)
        if spec.low is not None or spec.high is not None:
            assert "range" in line, line


def test_analyse_refuses_bad_thresholds_and_workers(run_copy, capsys):
    before = _digest(run_copy)
    _refused(capsys, ["analyse", str(run_copy), "--thresholds", "-1"], "--thresholds -1.0")
    _refused(capsys, ["analyse", str(run_copy), "--thresholds", "nan"], "--thresholds nan")
    _refused(capsys, ["analyse", str(run_copy), "--workers", "0"], "--workers 0")
    assert _digest(run_copy) == before


def test_info_on_what_is_not_a_run_file(tmp_path, capsys):
    txt = tmp_path / "notes.h5"
    txt.write_text("hello")
    _refused(capsys, ["info", str(txt)], "is not a readable HDF5 file")
    _refused(capsys, ["info", str(tmp_path)], "is not a file")
    _refused(capsys, ["info", str(tmp_path / "none.h5")], "does not exist")


def test_fork_onto_its_own_source(run_copy, capsys):
    before = _digest(run_copy)
    _refused(capsys, ["fork", str(run_copy), "--out", str(run_copy.parent)], "holds the source run file")
    assert _digest(run_copy) == before
