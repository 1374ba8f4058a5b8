import math

import numpy as np
import pytest

from granfail.measures import force_maps, running_average, sample_snapshot, windowed_series

from .helpers import B, I, contacts, snapshot


def test_running_average_window():
    t = np.arange(10.0)
    y = np.arange(10.0)
    out = running_average(t, y, 3.0)
    # Samples in (t-3, t]: the last three.
    assert out[0] == 0.0 and out[1] == 0.5
    assert out[5] == pytest.approx(4.0)
    y[4] = np.nan
    assert running_average(t, y, 3.0)[5] == pytest.approx(4.0)   # mean of 3 and 5
    with pytest.raises(ValueError):
        running_average(t, y, 0.0)


def test_windowed_series_uses_time_units():
    t = np.linspace(0, 1, 101)
    raw = {"time": t, "F_p": t, "z_intruder": t, "N_b": t, "F_w": (t > 0.5).astype(float),
           "F_n_a": np.ones_like(t), "F_t_a": t, "Ft_over_Fn": t, "N_s": t, "Ek_over_Ep": t}
    tu = 0.5
    out = windowed_series(raw, tu, fw_window=0.2, average_window=0.2)   # windows of 0.1 s
    k = np.searchsorted(t, 0.55)
    # F_w at 0.55 s averages (0.45, 0.55]: 0.46..0.50 are 0, 0.51..0.55 are 1.
    assert out["F_w"][k] == pytest.approx(0.5)
    assert out["F_n_a"][k] == pytest.approx(1.0)


def test_sample_snapshot_fields():
    pos = [[0, 0, 0.02], [0, 0, 0.05]]
    snap = snapshot(pos, [0.0175, 0.0025], [I, B], velocities=[[0, 0, 0.3], [0, 0, 2.0]],
                    wall_forces=[[0, 0, -3.0], [0, 0, -1.5]])
    row = sample_snapshot(snap, 1.25)
    m = 2500 * 4 / 3 * math.pi * 0.0025 ** 3
    assert row["F_p"] == 1.25 and row["z_intruder"] == 0.02 and row["vz_intruder"] == 0.3
    assert row["F_w"] == -3.0 or row["F_w"] == -1.5
    assert row["F_w"] == -1.5 and row["F_floor"] == -3.0
    assert row["E_k"] == pytest.approx(0.5 * m * 4.0)
    assert row["E_p"] == pytest.approx(m * 9.81 * 0.05)
    assert row["Ek_over_Ep"] == pytest.approx(4.0 / (2 * 9.81 * 0.05))


def test_force_maps_components_and_cells():
    d = 0.005
    # Two bead pairs: one at r ~ 0.01 (horizontal contact along x), one at r ~ 0.03 (vertical).
    pos = [[0.0075, 0, 0.01], [0.0125, 0, 0.01], [0.03, 0, 0.0075], [0.03, 0, 0.0125], [0, 0, -1]]
    pair = contacts([0, 2], [1, 3], fn=[[-2.0, 0, 0], [0, 0, -3.0]], ft=[[0, 0, 0.5], [0.25, 0.0, 0]])
    snap = snapshot(pos, [d / 2] * 4 + [0.001], [B, B, B, B, I], pair=pair)
    maps = force_maps(snap, [0, 0.02, 0.04], [0, 0.02], 1.0)
    assert maps.count.tolist() == [[1], [1]]
    assert maps.normal_r[0, 0] == pytest.approx(2.0) and maps.normal_z[0, 0] == pytest.approx(0.0)
    assert maps.tangential_z[0, 0] == pytest.approx(0.5)
    assert maps.normal_z[1, 0] == pytest.approx(3.0) and maps.tangential_r[1, 0] == pytest.approx(0.25)
    # Empty cells are NaN, not zero.
    empty = force_maps(snap, [0.05, 0.06], [0, 0.02], 1.0)
    assert empty.count[0, 0] == 0 and np.isnan(empty.normal_r[0, 0])
