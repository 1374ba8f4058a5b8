"""The Numba backend's neighbour list: every pair within reach, once, in (i, j) order."""

import numpy as np
import pytest

from granfail.backends.numba import neighbours


def _brute_force(x, rad, skin):
    n = len(rad)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)
             if np.sum((x[i] - x[j]) ** 2) < (rad[i] + rad[j] + skin) ** 2]
    return np.array(pairs, np.int64).reshape(-1, 2)


@pytest.mark.parametrize("seed", [0, 1])
def test_build_pairs_lists_every_pair_within_reach_in_order(seed):
    rng = np.random.default_rng(seed)
    n = 400
    x = rng.uniform(0.0, 0.05, (n, 3))
    rad = rng.uniform(0.0015, 0.0025, n)
    rad[7] = 0.012  # a large body (an intruder): tested against every body, outside the cells
    rad[250] = 0.009
    large = rad > 2.0 * rad.min()
    skin = 0.0004
    pi, pj = neighbours.build_pairs(x, rad, large, skin)
    expected = _brute_force(x, rad, skin)
    assert len(expected) > 128  # the pair arrays start at 64 entries: growth is exercised
    np.testing.assert_array_equal(np.column_stack([pi, pj]), expected)
    # the skin tuner's count of the listed pairs within half the skin
    half = _brute_force(x, rad, 0.5 * skin)
    assert 0 < len(half) < len(expected)
    assert neighbours.count_within(x, rad, pi, pj, 0.5 * skin) == len(half)
