import math

import numpy as np

from granfail.protocol.fill import beads_above, insertion_positions, target_count
from granfail.snapshot import KIND_BEAD, KIND_INTRUDER


def test_target_count_matches_volume():
    n = target_count(0.05, 0.1, 0.0025, 0.01, 0.6)
    space = math.pi * 0.05 ** 2 * 0.1 - 4 / 3 * math.pi * 0.01 ** 3
    assert n == round(0.6 * space / (4 / 3 * math.pi * 0.0025 ** 3))


def test_insertion_non_overlapping_inside_region_and_seeded():
    existing = np.array([[0.0, 0.0, 0.105]])
    kwargs = dict(existing=existing, existing_radii=np.array([0.01]), bead_radius=0.0025,
                  region_radius=0.02, z_low=0.1, z_high=0.12)
    a = insertion_positions(np.random.default_rng(5), 80, **kwargs)
    b = insertion_positions(np.random.default_rng(5), 80, **kwargs)
    assert np.array_equal(a, b)
    assert len(a) == 80
    d = np.linalg.norm(a[:, None] - a[None], axis=2) + np.eye(len(a))
    assert d.min() >= 0.005
    assert np.linalg.norm(a - existing, axis=1).min() >= 0.0125
    assert np.hypot(a[:, 0], a[:, 1]).max() <= 0.02
    assert a[:, 2].min() >= 0.1 and a[:, 2].max() <= 0.12


def test_insertion_stops_when_region_is_full():
    # A region that holds only a handful of beads: fewer are returned, no overlap.
    pos = insertion_positions(np.random.default_rng(0), 500, existing=np.zeros((0, 3)), existing_radii=np.zeros(0),
                              bead_radius=0.0025, region_radius=0.005, z_low=0.0, z_high=0.005)
    assert 0 < len(pos) < 20


def test_trim_rule_selects_beads_with_centre_above_h():
    pos = np.array([[0, 0, 0.05], [0, 0, 0.099], [0, 0, 0.101], [0, 0, 0.2]])
    kinds = np.array([KIND_INTRUDER, KIND_BEAD, KIND_BEAD, KIND_INTRUDER])
    assert beads_above(pos, kinds, 0.1).tolist() == [2]
