"""Run-file round trips on synthetic data (no simulator needed)."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from granfail.errors import ConfigError
from granfail.runfile import RunFile, RunFileWriter, read_tree, write_tree
from granfail.snapshot import ContactSet, Snapshot


def _state(rng):
    return {"x": rng.random((50, 3)), "kind": np.arange(50, dtype=np.int8), "flags": rng.random(50) > 0.5,
            "step": 12345, "dt": 1.0 / 3.0, "backend": "numba", "materials": ["glass", "intruder"],
            "names": {"intruder": 0}, "external": {"intruder": ([0.0, 0.0, 1.7], [0.0, 0.0, 20.0], 0.1 + 0.2)},
            "none": None, "nested": {"pairs": rng.integers(0, 50, (10, 2)), "skin": 2.5e-4}}


def test_tree_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    state = _state(rng)
    with h5py.File(tmp_path / "t.h5", "w") as f:
        write_tree(f.create_group("s"), state, compression=4)
    with h5py.File(tmp_path / "t.h5", "r") as f:
        back = read_tree(f["s"])
    assert set(back) == set(state)
    assert np.array_equal(back["x"], state["x"]) and back["x"].dtype == np.float64
    assert back["kind"].dtype == np.int8 and back["flags"].dtype == bool
    assert back["step"] == 12345 and back["dt"] == 1.0 / 3.0 and back["backend"] == "numba"
    assert back["materials"] == ["glass", "intruder"] and back["names"] == {"intruder": 0}
    c, r, t0 = back["external"]["intruder"]
    assert c == [0.0, 0.0, 1.7] and t0 == 0.1 + 0.2     # float bits survive
    assert back["none"] is None
    assert np.array_equal(back["nested"]["pairs"], state["nested"]["pairs"]) and back["nested"]["skin"] == 2.5e-4


def _snapshot(rng, n=30, m=40):
    cs = ContactSet(rng.integers(0, n, m), rng.integers(0, n, m), rng.normal(size=(m, 3)), rng.normal(size=(m, 3)),
                    rng.random(m) * 1e-5, rng.random(m) > 0.7)
    wc = ContactSet(np.arange(5), np.array([0, 1, 0, 1, 1]), rng.normal(size=(5, 3)), rng.normal(size=(5, 3)),
                    rng.random(5), np.zeros(5, bool))
    return Snapshot(time=0.25, step=1000, positions=rng.random((n, 3)), velocities=rng.normal(size=(n, 3)),
                    angular_velocities=rng.normal(size=(n, 3)), radii=np.full(n, 0.0025), masses=rng.random(n),
                    kinds=np.r_[1, np.zeros(n - 1)].astype(np.int8), names={"intruder": 0}, contacts=cs,
                    wall_contacts=wc, wall_names=("floor", "side"), wall_forces=rng.normal(size=(2, 3)),
                    external_forces=rng.normal(size=(n, 3)))


def _writer(tmp_path):
    w = RunFileWriter(tmp_path / "run.h5", compression=4)
    w.create(backend="fake", config_toml='seed = 3\n[output]\nfw_window = 0.13\naverage_window = 0.13\n',
             scene_toml="", options={"dt": 1e-5}, geometry={"intruder_diameter": 0.0349}, fields=("time", "F_w"))
    return w


def test_snapshot_series_checkpoint_and_truncate(tmp_path):
    rng = np.random.default_rng(1)
    w = _writer(tmp_path)
    snap = _snapshot(rng)
    rows = [{"time": 0.01 * k, "F_w": float(k)} for k in range(10)]
    state = _state(rng)
    ckpt = {"sim_state": state, "protocol": {"phase": "pull", "time": 0.1, "step": 10, "rng": {"a": 2 ** 70}},
            "arrays": {"keys": np.arange(4)}, "scene_toml": "name = 'x'\n"}
    w.commit(rows=rows, snapshots=[(snap, {"phase": "pull", "F_p": 1.5})], checkpoint=ckpt, events={"a": 1})
    # After the checkpoint, more rows and a snapshot arrive, then the run dies.
    w.commit(rows=[{"time": 0.2, "F_w": 99.0}], snapshots=[(snap, {"phase": "pull", "F_p": 2.0})])
    rf = RunFile(w.path)
    assert len(rf) == 2 and rf.series["time"].size == 11
    back = rf.snapshot(0)
    for name in ("positions", "velocities", "angular_velocities", "radii", "masses", "wall_forces", "external_forces"):
        assert np.array_equal(getattr(back, name), getattr(snap, name)), name
    assert back.kinds.dtype == np.int8 and np.array_equal(back.kinds, snap.kinds)
    assert np.array_equal(back.contacts.normal_force, snap.contacts.normal_force)
    assert np.array_equal(back.contacts.sliding, snap.contacts.sliding)
    assert np.array_equal(back.wall_contacts.j, snap.wall_contacts.j)
    assert back.wall_names == ("floor", "side") and back.names == {"intruder": 0} and back.time == 0.25
    assert rf.snapshot_info()[0]["F_p"] == 1.5
    assert rf.checkpoint_info() == {"phase": "pull", "time": 0.1, "step": 10}
    got = w.read_checkpoint()
    assert got["protocol"]["rng"]["a"] == 2 ** 70            # big integers of an RNG state survive
    assert np.array_equal(got["sim_state"]["x"], state["x"]) and got["series_rows"] == 10
    w.truncate_to_checkpoint(got)
    rf = RunFile(w.path)
    assert len(rf) == 1 and rf.series["time"].size == 10 and rf.series["F_w"][-1] == 9.0
    assert rf.events == {"a": 1} and not rf.finished
    w.commit(summary={"F_pf_escape": 3.5})
    assert RunFile(w.path).finished and RunFile(w.path).summary == {"F_pf_escape": 3.5}


def test_checkpoints_replace_each_other_without_growing_the_file(tmp_path):
    rng = np.random.default_rng(2)
    w = _writer(tmp_path)
    big = {"sim_state": {"x": rng.random((20000, 3))}, "protocol": {"phase": "fill", "time": 0.0, "step": 0},
           "scene_toml": ""}
    w.commit(checkpoint=big)
    size1 = w.path.stat().st_size
    for _ in range(5):
        w.commit(checkpoint=big)
    # Freed space is reused: five more checkpoints do not add five checkpoints' worth of bytes.
    assert w.path.stat().st_size < size1 + 2 * 20000 * 3 * 8


def test_reader_rejects_other_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        RunFile(tmp_path / "none.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(ConfigError, match="not a readable HDF5 file"):
        RunFile(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.attrs["format"] = "something"
    with pytest.raises(ConfigError, match="not a granfail run file"):
        RunFile(tmp_path / "other.h5")
    w = _writer(tmp_path)
    with pytest.raises(ConfigError, match="no checkpoint"):
        w.read_checkpoint()


def test_many_checkpoints_reuse_the_same_space(tmp_path):
    # Two slots written in turn in place: after the first two checkpoints the file does not grow
    # at all, however many follow (each replaced group used to leave about 10 KB behind).
    rng = np.random.default_rng(3)
    w = _writer(tmp_path)
    state = _state(rng)
    for k in range(2):
        w.commit(checkpoint={"sim_state": state, "protocol": {"phase": "pull", "time": 0.1 * k, "step": k},
                             "scene_toml": "x"}, events={"k": k, "warnings": ["w" * 3000]})
    size = w.path.stat().st_size
    for k in range(2, 300):
        state["x"] = rng.random(state["x"].shape)
        # the events are rewritten at every commit too, and grow a little as the run goes
        w.commit(checkpoint={"sim_state": state, "protocol": {"phase": "pull", "time": 0.1 * k, "step": k},
                             "scene_toml": "x"}, events={"k": k, "warnings": ["w" * (3000 + k)]})
    assert w.path.stat().st_size - size < 16 * 1024
    assert RunFile(w.path).events["k"] == 299
    got = w.read_checkpoint()
    assert got["protocol"]["step"] == 299 and np.array_equal(got["sim_state"]["x"], state["x"])


def test_an_interrupted_checkpoint_leaves_the_last_one(tmp_path, monkeypatch):
    from granfail import checkpoints

    rng = np.random.default_rng(4)
    w = _writer(tmp_path)
    state = _state(rng)
    w.commit(checkpoint={"sim_state": state, "protocol": {"phase": "fill", "time": 0.0, "step": 7},
                         "scene_toml": "x"})
    real = checkpoints.pack

    def half_written(ck):
        blob = real(ck)
        return blob[: blob.size // 2]   # the slot gets half a checkpoint ...

    monkeypatch.setattr(checkpoints, "pack", half_written)

    def die(*a, **k):                  # ... and the process dies before switching slots
        raise KeyboardInterrupt

    with h5py.File(w.path, "a") as f:
        monkeypatch.setattr(f.attrs.__class__, "modify", die)
        with pytest.raises(KeyboardInterrupt):
            checkpoints.write(f, {"sim_state": state, "protocol": {"step": 8}, "scene_toml": "x"})
    monkeypatch.undo()
    assert w.read_checkpoint()["protocol"]["step"] == 7


def test_checkpoints_of_the_older_layout_are_still_read(tmp_path):
    rng = np.random.default_rng(5)
    w = _writer(tmp_path)
    state = _state(rng)
    with h5py.File(w.path, "a") as f:
        g = f.create_group("checkpoint")
        write_tree(g.create_group("sim_state"), state)
        write_tree(g.create_group("arrays"), {"keys": np.arange(3)})
        g.attrs.update({"protocol_json": json.dumps({"phase": "relax", "time": 0.5, "step": 50}), "scene_toml": "s",
                        "series_rows": 0, "n_snapshots": 0, "n_maps": 0})
    rf = RunFile(w.path)
    assert rf.has_checkpoint and rf.checkpoint_info() == {"phase": "relax", "time": 0.5, "step": 50}
    got = w.read_checkpoint()
    assert np.array_equal(got["sim_state"]["x"], state["x"]) and np.array_equal(got["arrays"]["keys"], np.arange(3))
    # the next checkpoint supersedes it in the new layout
    w.commit(checkpoint={"sim_state": state, "protocol": {"phase": "pull", "time": 0.6, "step": 60}, "scene_toml": "s"})
    assert RunFile(w.path).checkpoint_info()["step"] == 60
    with h5py.File(w.path, "r") as f:
        assert "checkpoint" not in f


def test_series_met_in_the_middle_of_a_commit_is_not_returned(tmp_path):
    from granfail.errors import ConfigError as _CE

    w = _writer(tmp_path)
    w.commit(rows=[{"time": 0.1, "F_w": 1.0}])
    with h5py.File(w.path, "a") as f:   # one column grown, the other not yet
        f["series/raw/time"].resize((2,))
    with pytest.raises(_CE, match="damaged|being written"):
        RunFile(w.path).series
