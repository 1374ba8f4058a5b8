"""Persistent homology of a real run file: granfail.analysis.analyse_run_file and `granfail analyse`."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from granfail.analysis import analyse_run_file
from granfail.cli import main
from granfail.ph import diagrams
from granfail.network import ContactNetwork
from granfail.runfile import RunFile


def test_run_file_ph_series_round_trip(small_run, tmp_path):
    _, path, _ = small_run
    copy = tmp_path / "run.h5"
    shutil.copy(path, copy)
    rf = RunFile(copy)
    info = rf.snapshot_info()
    table = analyse_run_file(rf, csv=tmp_path / "ph.csv", workers=1)
    assert len(table) == len(info) >= 3
    np.testing.assert_array_equal(table["F_p"], [i["F_p"] for i in info])
    # the last row agrees with a direct computation on the last snapshot
    last = diagrams(ContactNetwork.from_snapshot(rf.snapshot(-1)), maxdim=1)
    assert table["beta1_theta1"][-1] == last[1].betti(1.0)
    assert table["beta0_theta0.5"][-1] == last[0].betti(0.5)
    assert table["TP1"][-1] == pytest.approx(last[1].total_persistence(), rel=1e-12)
    with h5py.File(copy, "r") as f:
        stored = f["analysis/ph_series"]
        for name in table.names:
            np.testing.assert_array_equal(stored[name][()], table[name])
    header = (tmp_path / "ph.csv").read_text().splitlines()[0].split(",")
    assert header == table.names


def test_cli_analyse(small_run, tmp_path, capsys):
    _, path, _ = small_run
    copy = tmp_path / "run.h5"
    shutil.copy(path, copy)
    assert main(["analyse", str(copy), "--csv", str(tmp_path / "t.csv"), "--workers", "1"]) == 0
    out = capsys.readouterr()
    assert "analysed" in out.out and " s -> " in out.out  # reports its own time
    assert "diagrams:" in out.err and "distances:" in out.err  # progress on stderr
    assert (tmp_path / "t.csv").exists()
    # The whole-bed d_W2 series is computed by default (NaN only in the first row).
    with h5py.File(copy, "r") as f:
        for k in (0, 1):
            d = f[f"analysis/ph_series/dW{k}"][()]
            assert np.isnan(d[0]) and np.all(np.isfinite(d[1:]))
    with pytest.raises(SystemExit):
        main(["analyse"])


def test_plots_of_a_run(small_run, tmp_path):
    from granfail.plots import plot_force_map, plot_road_to_failure

    _, path, _ = small_run
    for out in (plot_road_to_failure(path, tmp_path / "road.png"), plot_force_map(path, tmp_path / "map.png")):
        data = out.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
