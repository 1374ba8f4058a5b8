"""The exact bottleneck distance (granfail.ph._bottleneck) against GUDHI's exact algorithm (e = 0),
on real-run diagram pairs and on inputs chosen to break it (ties, the diagonal, empty sides)."""

from __future__ import annotations


import numpy as np
import pytest

from granfail.ph import bottleneck



def exact_ref(a, b):
    gudhi = pytest.importorskip("gudhi")
    return gudhi.bottleneck_distance(-np.asarray(a, float), -np.asarray(b, float), 0.0)


def assert_exact(a, b):
    """Ours is one of the input's distances exactly (pair or diagonal), and GUDHI's exact value
    up to its own rounding (it can return a value a few ulps off any input distance)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = bottleneck(a, b)
    pair = np.maximum(np.abs(a[:, None, 0] - b[None, :, 0]), np.abs(a[:, None, 1] - b[None, :, 1]))
    diag = np.concatenate([0.5 * np.abs(a[:, 0] - a[:, 1]), 0.5 * np.abs(b[:, 0] - b[:, 1])])
    assert d in set(pair.ravel().tolist()) | set(diag.tolist())
    assert d == pytest.approx(exact_ref(a, b), rel=1e-13, abs=1e-300)


@pytest.mark.parametrize("region, dim", [("slab1", 1), ("slab4", 1), ("whole", 0), ("slab2", 0)])
def test_real_pairs_match_gudhi_exactly(dg, region, dim):
    fp = dg["F_p"]
    far = int(np.flatnonzero(fp >= fp[0] + 10.0)[0])
    for i, j in ((3, 4), (12, 13), (0, far)):
        a, b = dg[f"s{i}_{region}_d{dim}"], dg[f"s{j}_{region}_d{dim}"]
        assert_exact(a, b)


def test_whole_bed_beta1(dg):
    # The large case, against GUDHI's default (its exact algorithm takes seconds here).
    gudhi = pytest.importorskip("gudhi")
    for i, j in ((12, 13), (0, 22)):
        a, b = dg[f"s{i}_whole_d1"], dg[f"s{j}_whole_d1"]
        assert bottleneck(a, b) == pytest.approx(gudhi.bottleneck_distance(-a, -b), rel=1e-12)


def test_ties_on_a_grid():
    rng = np.random.default_rng(4)

    def grid(n):
        b = rng.integers(1, 30, n).astype(float)
        d = np.where(rng.random(n) < 0.6, 0.0, np.floor(b * rng.random(n)))
        return np.stack([b, d], 1)

    for _ in range(5):
        assert_exact(grid(300), grid(280))


def test_degenerate_inputs():
    empty = np.zeros((0, 2))
    a = np.array([[3.0, 1.0], [2.0, 0.0], [1.0, 1.0]])
    assert bottleneck(empty, empty) == 0.0
    assert bottleneck(a, empty) == 1.0 and bottleneck(empty, a) == 1.0
    assert bottleneck(a, a[::-1]) == 0.0
    diag = np.stack([np.arange(5.0), np.arange(5.0)], 1)  # on the diagonal: free
    assert bottleneck(diag, diag[:2] * 3) == 0.0
    assert bottleneck(np.vstack([a, diag]), a) == 0.0
    # One point far from everything: it goes to the diagonal, or to its partner if nearer.
    b = np.array([[3.0, 1.0], [2.0, 0.0], [1.0, 1.0], [40.0, 0.0]])
    assert bottleneck(a, b) == exact_ref(a, b) == 20.0
    line = np.stack([np.linspace(1, 9, 200), np.zeros(200)], 1)
    assert_exact(line, line * 1.1)
