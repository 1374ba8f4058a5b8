"""Diagrams against an independent computation (GUDHI SimplexTree), and invariances."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from granfail.network import ContactNetwork
from granfail.network.synthetic import synthetic_snapshot
from granfail.ph import diagrams, diagrams_from_arrays



def gudhi_diagrams(i, j, w, maxdim=1):
    """Superlevel flag diagrams with GUDHI: filtration value -w (exact in float64)."""
    gudhi = pytest.importorskip("gudhi")
    st = gudhi.SimplexTree()
    nodes = np.unique(np.concatenate([i, j]))
    top = {int(v): -np.inf for v in nodes}
    for a, b, x in zip(i.tolist(), j.tolist(), w.tolist()):
        top[a] = max(top[a], x)
        top[b] = max(top[b], x)
    for v, x in top.items():
        st.insert([v], filtration=-x)
    for a, b, x in zip(i.tolist(), j.tolist(), w.tolist()):
        st.insert([a, b], filtration=-x)
    st.expansion(maxdim + 1)
    st.compute_persistence(homology_coeff_field=2, min_persistence=0.0)
    out = []
    for k in range(maxdim + 1):
        iv = st.persistence_intervals_in_dimension(k).reshape(-1, 2)
        ess = ~np.isfinite(iv[:, 1])
        out.append(sorted(zip((-iv[:, 0]).tolist(), np.where(ess, 0.0, -iv[:, 1]).tolist(), ess.tolist())))
    return out


def triples(d):
    return sorted(zip(d.births.tolist(), d.deaths.tolist(), d.essential.tolist()))


def wide_weights(rng, m):
    """Exponential forces with a fifth spread log-uniformly over [1e-6, 1e2], plus exact ties."""
    w = rng.exponential(1.0, m)
    wide = rng.random(m) < 0.2
    w[wide] = 10.0 ** rng.uniform(-6, 2, wide.sum())
    tie = rng.random(m) < 0.05
    w[tie] = w[rng.integers(0, m, tie.sum())]
    return w


@pytest.mark.parametrize("seed", [0, 1])
def test_random_packing_matches_gudhi_point_for_point(seed):
    rng = np.random.default_rng(seed)
    net = ContactNetwork.from_snapshot(synthetic_snapshot(2000, seed=seed))
    w = wide_weights(rng, net.n_edges)
    ours = diagrams_from_arrays(np.stack([net.i, net.j], 1), w)
    ref = gudhi_diagrams(net.i, net.j, w)
    assert len(ours[1]) > 500 and ours[1].essential.any() and (~ours[1].essential).any()
    for k in (0, 1):
        assert triples(ours[k]) == ref[k]  # exact equality, float64 values
    assert np.ptp(np.log10(w)) > 7.5


def test_erdos_renyi_graph_with_isolated_nodes_matches_gudhi():
    rng = np.random.default_rng(5)
    g = nx.gnm_random_graph(3000, 7000, seed=5)
    e = np.array(g.edges())
    w = wide_weights(rng, len(e))
    ours = diagrams_from_arrays(e, w, n_nodes=3000)
    ref = gudhi_diagrams(e[:, 0], e[:, 1], w)
    for k in (0, 1):
        assert triples(ours[k]) == ref[k]


def test_betti0_equals_components_of_the_superlevel_graph():
    rng = np.random.default_rng(2)
    net = ContactNetwork.from_snapshot(synthetic_snapshot(800, seed=2))
    d0 = diagrams(net)[0]
    for theta in rng.choice(net.weights, 6).tolist() + [0.3, 1.0, 2.5]:
        keep = net.weights >= theta
        g = nx.Graph()
        g.add_edges_from(zip(net.i[keep].tolist(), net.j[keep].tolist()))
        assert d0.betti(theta) == nx.number_connected_components(g)


def test_permuting_node_labels_leaves_diagrams_unchanged():
    rng = np.random.default_rng(3)
    net = ContactNetwork.from_snapshot(synthetic_snapshot(1500, seed=3))
    perm = rng.permutation(net.n_nodes)
    order = rng.permutation(net.n_edges)
    base = diagrams(net)
    moved = diagrams_from_arrays(np.stack([perm[net.j], perm[net.i]], 1)[order], net.weights[order])
    for a, b in zip(base, moved):
        assert triples(a) == triples(b)


def test_scaling_all_forces_leaves_normalised_diagrams_unchanged():
    snap = synthetic_snapshot(1500, seed=4)
    net = ContactNetwork.from_snapshot(snap)
    fn = np.linalg.norm(snap.contacts.normal_force, axis=1)
    pairs = np.stack([snap.contacts.i, snap.contacts.j], 1)
    # Powers of two scale exactly; any other factor agrees to rounding of the mean.
    for s, exact in ((8.0, True), (1e-3, False), (3.7e4, False)):
        other = diagrams(ContactNetwork.from_arrays(pairs, fn * s))
        for a, b in zip(diagrams(net), other):
            assert len(a) == len(b)
            if exact:
                assert triples(a) == triples(b)
            else:
                np.testing.assert_allclose(np.sort(a.births), np.sort(b.births), rtol=1e-12)
                np.testing.assert_allclose(np.sort(a.deaths), np.sort(b.deaths), rtol=1e-12)
