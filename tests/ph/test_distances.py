"""Wasserstein (degree 2, L-infinity) and bottleneck distances against GUDHI/POT, and metric laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granfail.errors import ConfigError
from granfail.network import ContactNetwork
from granfail.network.synthetic import evolve, synthetic_snapshot
from granfail.ph import PersistenceDiagram, bottleneck, diagrams, wasserstein



def reference_w(a: PersistenceDiagram, b: PersistenceDiagram, order=2.0, essential="finite"):
    """GUDHI's POT-based exact distance, on the negated (sublevel) diagrams: same L-inf geometry."""
    pytest.importorskip("ot")
    gw = pytest.importorskip("gudhi.wasserstein")
    def sub(d):
        x = -d.as_array()
        if essential == "separate":
            x[d.essential, 1] = np.inf  # a class that never dies: (-B, +inf) in sublevel form
        return x
    return gw.wasserstein_distance(sub(a), sub(b), order=order, internal_p=np.inf,
                                   keep_essential_parts=essential == "separate")


def random_diagram(rng, n, ess=3):
    b = 10.0 ** rng.uniform(-6, 2, n)
    d = b * rng.random(n) ** 2
    pts = np.stack([b, d], 1)
    pts[:ess, 1] = np.inf
    return PersistenceDiagram.from_pairs(1, pts)


@pytest.fixture(scope="module")
def consecutive():
    s = synthetic_snapshot(1200, seed=7)
    return [diagrams(ContactNetwork.from_snapshot(x)) for x in (s, evolve(s, seed=1, drift=0.05))]


@pytest.mark.parametrize("dim", [0, 1])
def test_consecutive_snapshot_diagrams_match_pot(consecutive, dim):
    a, b = consecutive[0][dim], consecutive[1][dim]
    assert len(a) > 100
    ours = wasserstein(a, b)
    ref = reference_w(a, b)
    assert ours == pytest.approx(ref, rel=1e-9)
    assert ours > 0


@pytest.mark.parametrize("seed", range(4))
def test_random_diagrams_spanning_eight_decades_match_pot(seed):
    rng = np.random.default_rng(seed)
    a, b = random_diagram(rng, 300 + 50 * seed), random_diagram(rng, 280)
    for order in (1.0, 2.0, 3.0):
        assert wasserstein(a, b, order=order) == pytest.approx(reference_w(a, b, order), rel=1e-9)
    assert wasserstein(a, b, essential="separate") == pytest.approx(
        reference_w(a, b, essential="separate"), rel=1e-9)


def test_matching_is_returned_and_sums_to_the_distance(consecutive):
    a, b = consecutive[0][1], consecutive[1][1]
    w, m = wasserstein(a, b, matching=True)
    pa, pb = a.as_array(), b.as_array()
    both = (m[:, 0] >= 0) & (m[:, 1] >= 0)
    cost = np.max(np.abs(pa[m[both, 0]] - pb[m[both, 1]]), axis=1) ** 2
    diag_a = (0.5 * np.abs(np.diff(pa[m[m[:, 1] < 0, 0]], axis=1)).ravel()) ** 2
    diag_b = (0.5 * np.abs(np.diff(pb[m[m[:, 0] < 0, 1]], axis=1)).ravel()) ** 2
    assert math.sqrt(math.fsum(np.concatenate([cost, diag_a, diag_b]))) == pytest.approx(w, rel=1e-12)
    assert sorted(m[m[:, 0] >= 0, 0].tolist()) == list(range(len(a)))
    assert sorted(m[m[:, 1] >= 0, 1].tolist()) == list(range(len(b)))


def test_essential_points_are_kept_not_dropped():
    a = PersistenceDiagram.from_pairs(0, [[5.0, np.inf], [2.0, 1.0]])
    b = PersistenceDiagram.from_pairs(0, [[4.0, np.inf], [2.0, 1.0]])
    # finite: (5, 0) vs (4, 0): cost 1; separate: births 5 vs 4, cost 1.
    assert wasserstein(a, b) == pytest.approx(1.0)
    assert wasserstein(a, b, essential="separate") == pytest.approx(1.0)
    c = PersistenceDiagram.from_pairs(0, [[5.0, np.inf], [4.0, np.inf]])
    assert wasserstein(a, c, essential="separate") == math.inf
    assert bottleneck(a, c, essential="separate") == math.inf
    # finite: the extra essential point (4, 0) of c goes to the diagonal (cost 2) or to (2, 1).
    assert wasserstein(a, c) == pytest.approx(reference_w(a, c), rel=1e-12)


def test_simple_values():
    a = np.array([[3.0, 1.0]])
    empty = np.zeros((0, 2))
    assert wasserstein(a, empty) == pytest.approx(1.0)  # L-inf distance to the diagonal: (3-1)/2
    assert wasserstein(empty, empty) == 0.0
    assert wasserstein(a, np.array([[3.5, 1.2]])) == pytest.approx(0.5)
    assert bottleneck(a, np.array([[3.5, 1.2]])) == pytest.approx(0.5)
    assert bottleneck(a, empty) == pytest.approx(1.0)


def test_metric_laws_on_samples():
    rng = np.random.default_rng(11)
    ds = [random_diagram(rng, int(n)) for n in rng.integers(40, 120, 5)]
    for x in ds:
        assert wasserstein(x, x) == 0.0 and bottleneck(x, x) == 0.0
    w = np.array([[wasserstein(x, y) for y in ds] for x in ds])
    bn = np.array([[bottleneck(x, y) for y in ds] for x in ds])
    np.testing.assert_allclose(w, w.T, rtol=1e-12)
    np.testing.assert_allclose(bn, bn.T, rtol=1e-12)
    assert np.all(w[~np.eye(5, dtype=bool)] > 0)
    for i in range(5):
        for j in range(5):
            for k in range(5):
                assert w[i, k] <= w[i, j] + w[j, k] + 1e-12
                assert bn[i, k] <= bn[i, j] + bn[j, k] + 1e-12
    # Bottleneck is the degree-infinity limit: below every finite degree.
    assert np.all(bn <= w + 1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_bottleneck_matches_gudhi(seed):
    rng = np.random.default_rng(seed + 20)
    a, b = random_diagram(rng, 150, ess=0), random_diagram(rng, 170, ess=0)
    gudhi = pytest.importorskip("gudhi")
    ref = gudhi.bottleneck_distance(-a.as_array(), -b.as_array(), 0.0)
    assert bottleneck(a, b) == pytest.approx(ref, rel=1e-12)


def test_hera_is_within_its_bound(consecutive):
    pytest.importorskip("gudhi.hera")
    a, b = consecutive[0][1], consecutive[1][1]
    exact = wasserstein(a, b)
    approx = wasserstein(a, b, method="hera", delta=0.01)
    assert exact <= approx * (1 + 1e-9) and approx <= exact * 1.01 + 1e-12


def test_bad_arguments():
    a = np.array([[2.0, 1.0]])
    with pytest.raises(ConfigError, match="order"):
        wasserstein(a, a, order=0.5)
    with pytest.raises(ConfigError, match="essential"):
        wasserstein(a, a, essential="drop")
    with pytest.raises(ConfigError, match="method"):
        wasserstein(a, a, method="sinkhorn")
    with pytest.raises(ConfigError, match="shape"):
        wasserstein(np.zeros((2, 3)), a)
    with pytest.raises(ConfigError, match="finite"):
        wasserstein(np.array([[np.nan, 1.0]]), a)


@pytest.mark.parametrize("k, rounds", [(3, 12), (2, 0)])
def test_certificate_rounds_and_fallback_are_exact(consecutive, k, rounds):
    # k=3: the first candidate graph misses the optimum, the certificate must add pairs and
    # re-solve (warm start); rounds=0: no certificate at all, the solve on every positive-gain
    # pair (the path without POT) is used. No POT in either, and no all-pairs shortcut.
    from granfail.ph.distances import _exact_matching, _split
    a, b = consecutive[0][1], consecutive[1][1]
    fa, fb = _split(a, "finite")[0], _split(b, "finite")[0]
    total, _ = _exact_matching(fa, fb, 2.0, k=k, max_rounds=rounds, use_pot=False, all_pairs=0)
    assert math.sqrt(total) == pytest.approx(reference_w(a, b), rel=1e-9)
