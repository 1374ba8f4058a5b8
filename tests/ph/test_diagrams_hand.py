"""Hand-built networks with known superlevel diagrams, and the measures on them."""

from __future__ import annotations

import numpy as np
import pytest

from granfail.errors import ConfigError
from granfail.network import ContactNetwork
from granfail.ph import PersistenceDiagram, diagrams, diagrams_from_arrays


def dg(pairs, w, n_nodes=None, maxdim=1):
    return diagrams(ContactNetwork.from_arrays(np.array(pairs), np.array(w, float), n_nodes=n_nodes,
                                               normalise="raw"), maxdim=maxdim)


def points(d: PersistenceDiagram):
    """Sorted (birth, death, essential) triples."""
    return sorted(zip(d.births.tolist(), d.deaths.tolist(), d.essential.tolist()))


def test_single_edge():
    d0, d1 = dg([[0, 1]], [2.0])
    assert points(d0) == [(2.0, 0.0, True)]
    assert len(d1) == 0


def test_path_with_a_weak_middle_edge():
    d0, d1 = dg([[0, 1], [1, 2], [2, 3]], [3.0, 1.0, 2.0])
    assert points(d0) == [(2.0, 1.0, False), (3.0, 0.0, True)]
    assert len(d1) == 0
    # Betti: alive when B >= theta > D (essential: B >= theta).
    assert [d0.betti(t) for t in (3.5, 3.0, 2.5, 2.0, 1.5, 1.0, 0.5)] == [0, 1, 1, 2, 2, 1, 1]
    np.testing.assert_array_equal(d0.betti(np.array([2.0, 1.0])), [2, 1])
    # S_c = contacts with weight >= theta / beta_0.
    assert d0.structure_size(1.5) == pytest.approx(2 / 2)
    assert d0.structure_size(0.5) == pytest.approx(3 / 1)
    assert np.isnan(d0.structure_size(4.0))
    np.testing.assert_array_equal(np.sort(d0.lifespans), [1.0, 3.0])
    assert d0.total_persistence() == 4.0
    assert d0.total_persistence("strong") == 3.0
    assert d0.total_persistence("medium") == 1.0
    assert d0.total_persistence("weak") == 0.0
    assert d0.count("strong") == 1 and d0.count("medium") == 1 and d0.count("weak") == 0
    assert d0.count((2.0, 3.0)) == 1 and d0.total_persistence((0.0, 10.0)) == 4.0


def test_birth_range_edges_follow_spec():
    d = PersistenceDiagram.from_pairs(0, [[2.5, 0.5], [1.0, 0.0], [0.999, 0.1], [2.5000001, 2.0]])
    assert d.count("strong") == 1  # > 2.5
    assert d.count("medium") == 2  # [1.0, 2.5]
    assert d.count("weak") == 1    # [0, 1.0)


def test_triangle_has_no_loop():
    d0, d1 = dg([[0, 1], [1, 2], [0, 2]], [3.0, 2.0, 1.0])
    assert points(d0) == [(3.0, 0.0, True)]
    assert len(d1) == 0


def test_square_loop_is_essential_then_dies_at_the_diagonal():
    sq = [[0, 1], [1, 2], [2, 3], [0, 3]]
    w = [4.0, 3.0, 2.0, 1.0]
    d0, d1 = dg(sq, w)
    assert points(d0) == [(4.0, 0.0, True)]
    assert points(d1) == [(1.0, 0.0, True)]
    d0, d1 = dg(sq + [[0, 2]], w + [0.5])
    assert points(d1) == [(1.0, 0.5, False)]
    assert d1.betti(0.75) == 1 and d1.betti(0.5) == 0 and d1.betti(1.5) == 0
    # A diagonal stronger than the loop's last edge: the triangles enter with that last edge.
    _, d1 = dg(sq + [[0, 2]], w + [5.0])
    assert len(d1) == 0


def test_two_clusters_merging():
    d0, d1 = dg([[0, 1], [1, 2], [0, 2], [3, 4], [2, 3]], [5.0, 5.0, 5.0, 2.0, 0.1])
    assert points(d0) == [(2.0, 0.1, False), (5.0, 0.0, True)]
    assert len(d1) == 0


def test_isolated_bead_has_no_point():
    d0, _ = dg([[0, 1]], [1.5], n_nodes=5)
    assert points(d0) == [(1.5, 0.0, True)]


def test_ties():
    # Square, all equal: one essential loop, one essential component, no spurious points.
    d0, d1 = dg([[0, 1], [1, 2], [2, 3], [0, 3]], [1.0] * 4)
    assert points(d0) == [(1.0, 0.0, True)]
    assert points(d1) == [(1.0, 0.0, True)]
    # With an equal diagonal the triangles enter at the same weight: no loop.
    _, d1 = dg([[0, 1], [1, 2], [2, 3], [0, 3], [0, 2]], [1.0] * 5)
    assert len(d1) == 0
    # Two components born at the same weight, merged at a lower one.
    d0, _ = dg([[0, 1], [2, 3], [1, 2]], [2.0, 2.0, 1.0])
    assert points(d0) == [(2.0, 0.0, True), (2.0, 1.0, False)]


def test_all_equal_forces_normalise_to_one():
    net = ContactNetwork.from_arrays(np.array([[0, 1], [1, 2], [2, 3], [0, 3]]), np.full(4, 7.3))
    d0, d1 = diagrams(net)
    assert points(d0) == [(1.0, 0.0, True)] and points(d1) == [(1.0, 0.0, True)]


def test_empty_and_single_contact():
    net = ContactNetwork.from_arrays(np.zeros((0, 2), int), np.zeros(0))
    d = diagrams(net)
    assert [len(x) for x in d] == [0, 0]
    assert d[0].betti(1.0) == 0 and d[0].total_persistence() == 0.0 and np.isnan(d[0].structure_size(1.0))
    d = diagrams(ContactNetwork.from_arrays([[3, 8]], [0.02]))
    assert points(d[0]) == [(1.0, 0.0, True)] and len(d[1]) == 0


def test_precision_of_tiny_and_close_forces():
    # Forces 1e-6 apart by one ulp must stay distinct: ripser's float32 would merge them.
    w1 = 1e-6
    w2 = np.nextafter(w1, 0.0)
    (d0,) = dg([[0, 1], [2, 3], [1, 2]], [100.0, w1, w2], maxdim=0)
    assert points(d0) == [(w1, w2, False), (100.0, 0.0, True)]
    assert d0.births.dtype == np.float64


def test_bad_weights_raise():
    with pytest.raises(ConfigError, match="weight of edge 1 is nan"):
        diagrams_from_arrays([[0, 1], [1, 2]], [1.0, np.nan])
    with pytest.raises(ConfigError, match="weight of edge 0 is -1.0"):
        diagrams_from_arrays([[0, 1]], [-1.0])
    with pytest.raises(ConfigError, match="needs a ContactNetwork"):
        diagrams(np.zeros((3, 2)))
    with pytest.raises(ConfigError, match="maxdim"):
        diagrams_from_arrays([[0, 1]], [1.0], maxdim=-1)


def test_from_pairs_and_plot():
    d = PersistenceDiagram.from_pairs(1, [[2.0, 1.0], [3.0, np.inf]])
    assert d.essential.tolist() == [False, True] and d.deaths.tolist() == [1.0, 0.0]
    with pytest.raises(ConfigError, match="dies above its birth"):
        PersistenceDiagram.from_pairs(1, [[1.0, 2.0]])
    import matplotlib
    matplotlib.use("Agg")
    ax = d.plot()
    assert ax.get_xlabel() == "death D"
