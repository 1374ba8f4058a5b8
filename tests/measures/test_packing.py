import math

import numpy as np
import pytest

from granfail.measures import bed_height, packing_report, slab_volume, stress_state

from .helpers import B, I, contacts, snapshot


def test_slab_volume_exact_slices():
    r = np.array([1.0])
    z = np.array([0.0])
    assert slab_volume(z, r, -5, 5) == pytest.approx(4 / 3 * math.pi)
    assert slab_volume(z, r, 0, 5) == pytest.approx(2 / 3 * math.pi)
    # Cap of height 0.5: pi h^2 (3r - h) / 3.
    assert slab_volume(z, r, 0.5, 2) == pytest.approx(math.pi * 0.25 * 2.5 / 3)


def _layers(n_layers, d=0.01, R=0.05):
    """Simple cubic layers of beads (pitch d) inside a column of radius R; intruder far below."""
    pts = []
    ks = np.arange(-5, 6) * d
    for lay in range(n_layers):
        for x in ks:
            for y in ks:
                if math.hypot(x, y) <= R - d / 2:
                    pts.append((x, y, d / 2 + lay * d))
    pts.append((0.0, 0.0, -1.0))  # intruder out of the way (below the floor plane)
    kinds = [B] * (len(pts) - 1) + [I]
    radii = [d / 2] * (len(pts) - 1) + [0.001]
    return snapshot(pts, radii, kinds), len(pts) - 1


def test_bed_height_of_flat_layers():
    snap, n = _layers(10)
    # Flat layers: the equal-volume surface is the top of the top layer.
    assert bed_height(snap, 0.05) == pytest.approx(0.10, rel=1e-9)
    rep = packing_report(snap, 0.05)
    expected = n * math.pi / 6 * 0.01 ** 3 / (math.pi * 0.05 ** 2 * 0.10)
    assert rep.n_beads == n
    assert rep.packing_fraction == pytest.approx(expected, rel=1e-9)
    # Bulk slab: 0.01 .. 0.08, i.e. whole layers 2 to 8 minus half layers at the ends.
    assert rep.bulk_packing_fraction == pytest.approx(expected, rel=1e-6)


def test_bed_height_counts_a_partial_top_layer_by_volume():
    snap, n = _layers(10)
    full = packing_report(snap, 0.05)
    # Drop half of the top layer: the surface sits half a layer lower.
    top = np.flatnonzero(np.isclose(snap.positions[:, 2], 0.095))
    keep = np.ones(snap.n_bodies, bool)
    keep[top[: len(top) // 2]] = False
    thin = snapshot(snap.positions[keep], snap.radii[keep], snap.kinds[keep])
    h = bed_height(thin, 0.05)
    assert h == pytest.approx(0.10 - 0.01 * (len(top) // 2) / len(top), rel=1e-6)
    assert packing_report(thin, 0.05).packing_fraction == pytest.approx(full.packing_fraction, rel=1e-6)


def test_stress_state_balance():
    pos = [[0, 0, 0.5], [0, 0, 1.5]]
    wall = contacts([0, 1], [0, 1], fn=[[0, 0, 30.0], [0, 0, 0]], ft=[[0, 0, 0], [0, 0, 5.0]])
    pair = contacts([0], [1], fn=[[0, 0, -4.0]], ft=[[0, 0, 0]])
    snap = snapshot(pos, [0.5, 0.5], [I, B], masses=[2.0, 1.0 / 9.81 * 1.0], pair=pair, wall=wall,
                    wall_forces=[[0, 0, -30.0], [0, 0, -5.0]])
    s = stress_state(snap)
    w = (2.0 + 1.0 / 9.81) * 9.81
    assert s["weight"] == pytest.approx(w)
    assert s["floor_load"] == pytest.approx(30.0)
    assert s["side_wall_load"] == pytest.approx(5.0)
    assert s["intruder_floor_load"] == pytest.approx(30.0)
    assert s["beads_on_intruder"] == pytest.approx(4.0)
    assert s["balance_error"] == pytest.approx((35.0 - w) / w)
