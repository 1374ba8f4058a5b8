"""Time-series analysis of a (synthetic) run: columns, values, CSV and HDF5 output, parallel path."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from granfail.errors import ConfigError
from granfail.network import ContactNetwork
from granfail.network.synthetic import synthetic_run
from granfail.ph import analyse_run, diagrams, wasserstein, write_table


@pytest.fixture(scope="module")
def run():
    return synthetic_run(4, 400, seed=2, drift=0.02)


@pytest.fixture(scope="module")
def table(run):
    return analyse_run(run, pull_forces=[0.0, 0.1, 0.2, 0.3], thresholds=(1.0,), workers=1,
                       whole_distance=True)


def test_columns_and_values_match_direct_computation(run, table):
    assert len(table) == 4
    np.testing.assert_array_equal(table["F_p"], [0.0, 0.1, 0.2, 0.3])
    net = ContactNetwork.from_snapshot(run[2])
    d0, d1 = diagrams(net)
    assert table["beta1_theta1"][2] == d1.betti(1.0)
    assert table["S_c0_theta1"][2] == d0.structure_size(1.0)
    assert table["TP1_strong"][2] == d1.total_persistence("strong")
    assert table["count0_weak"][2] == d0.count("weak")
    assert table["TP0"][2] == pytest.approx(table["TP0_strong"][2] + table["TP0_medium"][2]
                                            + table["TP0_weak"][2], rel=1e-12)
    prev = diagrams(ContactNetwork.from_snapshot(run[1]))
    assert table["dW1"][2] == wasserstein(prev[1], d1)
    assert np.isnan(table["dW0"][0]) and np.isnan(table["slab3_dW1_per_Np"][0])
    slab = net.slabs()[3]
    sd = diagrams(slab)
    n_p = slab.count("bead")
    assert table["slab3_Np"][2] == n_p > 0
    assert table["slab3_TP1_per_Np"][2] == pytest.approx(sd[1].total_persistence() / n_p, rel=1e-15)
    sprev = diagrams(ContactNetwork.from_snapshot(run[1]).slabs()[3])
    assert table["slab3_dW0_per_Np"][2] == pytest.approx(wasserstein(sprev[0], sd[0]) / n_p, rel=1e-15)
    assert table["slab3_dW0_per_Np"][2] > 0


def test_csv_and_hdf5_round_trip(table, tmp_path):
    path = tmp_path / "series.csv"
    table.to_csv(path)
    with open(path) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == table.names and len(rows) == 5
    k = table.names.index("TP1")
    assert float(rows[3][k]) == table["TP1"][2]
    h5py = pytest.importorskip("h5py")
    with h5py.File(tmp_path / "run.h5", "w") as f:
        g = write_table(f, table)
        np.testing.assert_array_equal(g["slab2_TP0_per_Np"][()], table["slab2_TP0_per_Np"])
        assert [c.decode() for c in g.attrs["columns"]] == table.names
        write_table(f, table)  # replacing an existing table is allowed


def test_parallel_equals_serial(run, table):
    par = analyse_run(run, pull_forces=[0.0, 0.1, 0.2, 0.3], thresholds=(1.0,), workers=2,
                      serial_below=0, whole_distance=True)
    assert par.names == table.names
    for c in table.names:
        np.testing.assert_array_equal(par[c], table[c])


def test_bad_inputs(run):
    with pytest.raises(ConfigError, match="pull_forces has 2 values for 4 snapshots"):
        analyse_run(run, pull_forces=[1.0, 2.0])
    with pytest.raises(ConfigError, match="strictly increasing"):
        analyse_run(run, slab_edges=(0.0, 2.0, 1.0))
    assert len(analyse_run([], workers=1)) == 0
