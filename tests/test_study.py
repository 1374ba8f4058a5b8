"""Sweeps: grid expansion, local processes, picking up an interrupted study, a Dask cluster."""

from __future__ import annotations

import csv
import json

import pytest

import granfail
from granfail import config, study
from granfail.errors import ConfigError, StabilityError

from tests.protocol.conftest import SMALL

needs_numba = pytest.mark.skipif("numba" not in granfail.available_backends(), reason="needs the numba backend")
# A still smaller column than the protocol tests' (lower bed): the study tests are about scheduling.
BASE = config.merge(config.merge(config.defaults(), SMALL), {"scene": {"fill_height": 1.25},
                                                             "output": {"snapshot_every_force": 0.0,
                                                                        "map_forces": []}})
GRID = {"seed": [1, 2]}


def test_grid_points_order_and_names():
    pts = study.grid_points({"scene.fill_height": [1.8, 3.0], "scene.friction": ["table1", "low"]})
    assert pts[0] == {"scene.fill_height": 1.8, "scene.friction": "table1"} and len(pts) == 4
    names = [study.point_name(p) for p in pts]
    assert len(set(names)) == 4 and names[0].startswith("fill_height-1.8_friction-table1_")
    assert study.point_name(pts[0]) == names[0]          # stable
    assert len(study.grid_points(study.STUDY_GRID)) == 20


def test_bad_grid_is_rejected_before_any_run(tmp_path):
    with pytest.raises(ConfigError, match="unknown config key 'scene.hieght'"):
        study.sweep(BASE, {"scene.hieght": [1.0]}, tmp_path / "s")
    with pytest.raises(ConfigError, match="non-empty list"):
        study.sweep(BASE, {"seed": []}, tmp_path / "s")
    with pytest.raises(ConfigError, match=r"grid point \{'scene.column_diameter': 0.9\}.*not wider"):
        study.sweep(BASE, {"scene.column_diameter": [1.75, 0.9]}, tmp_path / "s")
    assert not (tmp_path / "s").exists()


def test_a_point_above_the_stable_time_step_is_named_before_any_run(tmp_path):
    # The study preset's time steps resolve a 5 mm bead's impacts; a 3 mm bead's contacts last
    # 3/5 as long, too few steps: refused for that point, before the 5 mm point runs.
    base = config.build(preset="study")
    with pytest.raises(StabilityError, match=r"grid point \{'scene.bead_diameter': 0.003\}: time step above"):
        study.sweep(base, {"scene.bead_diameter": [0.005, 0.003]}, tmp_path / "s")
    assert not (tmp_path / "s").exists()
    scaled = config.merge(base, {"simulation": {"dt": 6e-7, "pull_dt": 1.2e-6}})
    cfgs = study.check_grid(scaled, {"scene.bead_diameter": [0.003], "seed": [0, 1]})
    assert [(c["scene"]["bead_diameter"], c["seed"]) for c in cfgs] == [(0.003, 0), (0.003, 1)]


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    if "numba" not in granfail.available_backends():
        pytest.skip("needs the numba backend")
    out = tmp_path_factory.mktemp("sweep")
    rows = study.sweep(BASE, GRID, out, max_workers=2)
    return out, rows


@needs_numba
def test_local_sweep_writes_table_and_plot(local_sweep):
    out, rows = local_sweep
    assert [r["seed"] for r in rows] == [1, 2]
    assert all(r["status"] == "escaped" and r["F_pf_escape"] > 0 for r in rows)
    # Different fills give different failure forces.
    assert rows[0]["F_pf_escape"] != rows[1]["F_pf_escape"]
    table = list(csv.DictReader(open(out / study.TABLE_FILE)))
    assert [float(t["F_pf_escape"]) for t in table] == [r["F_pf_escape"] for r in rows]
    assert (out / study.PLOT_FILE).stat().st_size > 1000


@needs_numba
def test_interrupted_study_picks_up(local_sweep):
    import shutil

    out, rows = local_sweep
    done, lost = (out / r["name"] for r in rows)
    stamp = (done / "summary.json").stat().st_mtime_ns
    shutil.rmtree(lost)                       # as if the study had stopped before this point
    again = study.sweep(BASE, GRID, out, max_workers=1)
    assert (done / "summary.json").stat().st_mtime_ns == stamp      # not run again
    assert (lost / "summary.json").exists()
    assert [r["F_pf_escape"] for r in again] == [r["F_pf_escape"] for r in rows]   # reproducible


@needs_numba
def test_a_tagged_grid_in_the_same_folder_reuses_its_runs_and_keeps_the_first_table(local_sweep):
    out, rows = local_sweep
    first = (out / study.TABLE_FILE).read_text()
    stamp = (out / rows[0]["name"] / "summary.json").stat().st_mtime_ns
    again = study.sweep(BASE, {"seed": [1]}, out, max_workers=1, plot=False, tag="one-fill")
    assert again[0]["F_pf_escape"] == rows[0]["F_pf_escape"]
    assert (out / rows[0]["name"] / "summary.json").stat().st_mtime_ns == stamp   # reused, not run again
    assert (out / study.TABLE_FILE).read_text() == first
    assert len(list(csv.DictReader(open(out / "study-one-fill.csv")))) == 1
    assert json.loads((out / "study-one-fill.json").read_text())["grid"] == {"seed": [1]}
    with pytest.raises(ConfigError, match="tag = 'a/b'"):
        study.sweep(BASE, {"seed": [1]}, out, tag="a/b")


class _CountingPool:
    """A process pool that counts the points submitted to it."""

    def __init__(self) -> None:
        from concurrent.futures import ProcessPoolExecutor

        from granfail._processes import process_context

        self.pool, self.submitted = ProcessPoolExecutor(1, mp_context=process_context()), []

    def submit(self, fn, *args, **kwargs):
        self.submitted.append(args[1])
        return self.pool.submit(fn, *args, **kwargs)


@needs_numba
def test_several_studies_share_one_pool_and_a_shared_point_runs_once(local_sweep):
    out, rows = local_sweep
    pool = _CountingPool()
    seen = []
    try:
        tables = study.sweeps([("both", BASE, {"seed": [1, 2]}), ("second", BASE, {"seed": [2]})], out,
                              executor=pool, plot=False, on_result=lambda tag, row: seen.append((tag, row["seed"])))
    finally:
        pool.pool.shutdown()
    assert sorted(pool.submitted) == sorted(str(out / r["name"]) for r in rows)   # 3 rows, 2 points
    assert [[r["F_pf_escape"] for r in t] for t in tables] == [[r["F_pf_escape"] for r in rows],
                                                               [rows[1]["F_pf_escape"]]]
    assert sorted(seen) == [("both", 1), ("both", 2), ("second", 2)]
    assert len(list(csv.DictReader(open(out / "study-second.csv")))) == 1
    # The same point with another config in a second study would share its folder: refused first.
    other = config.merge(BASE, {"pull": {"rate": BASE["pull"]["rate"] * 2}})
    with pytest.raises(ConfigError, match=r"grid point \{'seed': 1\} of study 'x' has another config \(pull.rate\)"):
        study.sweeps([(None, BASE, {"seed": [1]}), ("x", other, {"seed": [1]})], out)
    with pytest.raises(ConfigError, match="a tag of its own"):
        study.sweeps([("a", BASE, {"seed": [1]}), ("a", BASE, {"seed": [2]})], out)


@needs_numba
def test_sweep_on_a_dask_cluster(local_sweep, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    _, rows = local_sweep
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        got = study.sweep(BASE, {"seed": [1]}, tmp_path / "dask", executor=client.get_executor(), plot=False)
    assert len(got) == 1 and got[0]["F_pf_escape"] == rows[0]["F_pf_escape"]


@needs_numba
def test_sweep_command_line(local_sweep, tmp_path, capsys):
    from granfail.cli import main

    _, rows = local_sweep
    cfg = tmp_path / "base.toml"
    cfg.write_text(config.to_toml(BASE))
    assert main(["sweep", str(cfg), "--grid", "seed=[1]", "--out", str(tmp_path / "cli"), "--workers", "1"]) == 0
    table = list(csv.DictReader(open(tmp_path / "cli" / study.TABLE_FILE)))
    assert len(table) == 1 and float(table[0]["F_pf_escape"]) == rows[0]["F_pf_escape"]
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "none")]) == 2
    assert "give at least one --grid" in capsys.readouterr().err
    assert main(["sweep", str(cfg), "--grid", "scene.nokey=[1]", "--out", str(tmp_path / "bad")]) == 2
    assert "unknown config key 'scene.nokey'" in capsys.readouterr().err
