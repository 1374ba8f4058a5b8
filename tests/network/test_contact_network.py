"""ContactNetwork: construction from snapshots and plain arrays, weights, regions, rattlers."""

from __future__ import annotations

import numpy as np
import pytest

from granfail.errors import ConfigError
from granfail.network import KIND_WALL, ContactNetwork
from granfail.network.synthetic import synthetic_snapshot
from granfail.scenes import INTRUDER_DIAMETER


@pytest.fixture(scope="module")
def snap():
    return synthetic_snapshot(600, seed=3)


def test_default_weights_are_normal_over_mean_normal(snap):
    net = ContactNetwork.from_snapshot(snap)
    fn = np.linalg.norm(snap.contacts.normal_force, axis=1)
    assert net.n_nodes == snap.n_bodies
    assert net.n_edges == len(snap.contacts)
    assert net.scale == pytest.approx(fn.mean(), rel=1e-15)
    np.testing.assert_allclose(net.weights, fn / fn.mean(), rtol=1e-15)
    assert net.weights.mean() == pytest.approx(1.0, rel=1e-12)
    assert np.all(net.i < net.j)


def test_other_weights_and_raw(snap):
    fn = np.linalg.norm(snap.contacts.normal_force, axis=1)
    ft = np.linalg.norm(snap.contacts.tangential_force, axis=1)
    tot = np.linalg.norm(snap.contacts.normal_force + snap.contacts.tangential_force, axis=1)
    raw = ContactNetwork.from_snapshot(snap, normalise="raw")
    np.testing.assert_array_equal(raw.weights, fn)
    tan = ContactNetwork.from_snapshot(snap, weight="tangential")
    # SPEC: tangential weights are still divided by the mean *normal* force.
    np.testing.assert_allclose(tan.weights, ft / fn.mean(), rtol=1e-15)
    np.testing.assert_allclose(ContactNetwork.from_snapshot(snap, weight="total", normalise=2.0).weights,
                               tot / 2.0, rtol=1e-15)
    with pytest.raises(ConfigError, match="weight = 'shear'"):
        ContactNetwork.from_snapshot(snap, weight="shear")
    with pytest.raises(ConfigError, match="normalise"):
        ContactNetwork.from_snapshot(snap, normalise=-1.0)


def test_walls_excluded_by_default_and_added_on_request(snap):
    net = ContactNetwork.from_snapshot(snap)
    assert not np.any(net.kinds == KIND_WALL)
    wnet = ContactNetwork.from_snapshot(snap, include_walls=True)
    assert wnet.n_nodes == snap.n_bodies + len(snap.wall_names)
    assert wnet.n_edges == len(snap.contacts) + len(snap.wall_contacts)
    assert np.sum(wnet.kinds == KIND_WALL) == 2
    # The wall edges join a body to node n_bodies + wall index; scale unchanged (body-body F_n,a).
    assert wnet.scale == net.scale
    wall_edges = wnet.j >= snap.n_bodies
    assert wall_edges.sum() == len(snap.wall_contacts)
    np.testing.assert_array_equal(wnet.j[wall_edges], snap.n_bodies + snap.wall_contacts.j)
    g = wnet.graph
    assert g.nodes[snap.n_bodies + 1]["kind"] == "wall" and g.nodes[snap.n_bodies + 1]["name"] == "side"


def test_graph_carries_node_and_edge_data(snap):
    net = ContactNetwork.from_snapshot(snap)
    g = net.graph
    assert g.number_of_nodes() == snap.n_bodies and g.number_of_edges() == net.n_edges
    e = 5
    i, j = int(net.i[e]), int(net.j[e])
    d = g.edges[i, j]
    np.testing.assert_array_equal(d["normal_force"], snap.contacts.normal_force[e])
    assert d["fn"] == pytest.approx(np.linalg.norm(snap.contacts.normal_force[e]))
    assert d["weight"] == net.weights[e]
    assert d["sliding"] == bool(snap.contacts.sliding[e])
    assert g.nodes[0]["kind"] == "intruder" and g.nodes[0]["radius"] == snap.radii[0]


def test_slabs_partition_nodes_by_height(snap):
    net = ContactNetwork.from_snapshot(snap)
    slabs = net.slabs()
    z = snap.positions[:, 2] / INTRUDER_DIAMETER
    edges = [0.0, 1.0, 1.72, 2.44, 3.16, 4.18]
    for k, sub in enumerate(slabs):
        inside = (z >= edges[k]) & ((z <= edges[k + 1]) if k == 4 else (z < edges[k + 1]))
        np.testing.assert_array_equal(sub.members, inside)
        assert np.all(inside[sub.i]) and np.all(inside[sub.j])
        # Induced subgraph: every contact with both ends inside is kept.
        assert sub.n_edges == int(np.sum(inside[net.i] & inside[net.j]))
        assert sub.scale == net.scale
    assert sum(s.count("bead") for s in slabs) == 600 - int(np.sum(z[1:] > 4.18))
    custom = net.subset(lambda pos, rad, kinds: pos[:, 0] > 0)
    assert custom.n_members == int(np.sum(snap.positions[:, 0] > 0))


def test_rattler_rule_removes_beads_with_few_contacts_iteratively(snap):
    net = ContactNetwork.from_snapshot(snap, rattlers="remove", min_contacts=4)
    deg = net.degrees()
    walls = np.bincount(snap.wall_contacts.i, minlength=snap.n_bodies)
    beads = net.members & (net.kinds == 0)
    assert np.all(deg[beads] + walls[beads] >= 4)
    assert net.members[0]  # the intruder is never a rattler
    assert net.n_members < snap.n_bodies


def test_rattler_chain_is_removed():
    # A bead 3 hanging on bead 2, which has only 3 other contacts: removing 3 makes 2 a rattler.
    pairs = np.array([[0, 1], [0, 2], [1, 2], [2, 4], [2, 3], [0, 4], [1, 4], [0, 5], [1, 5], [4, 5],
                      [0, 6], [1, 6], [4, 6], [5, 6]])
    from granfail.network import rattler_mask
    kinds = np.zeros(7, np.int8)
    r = rattler_mask(7, kinds, pairs[:, 0], pairs[:, 1], np.ones(len(pairs), bool),
                     np.zeros(0, np.int64), np.zeros(0, bool), 4)
    np.testing.assert_array_equal(np.flatnonzero(r), [2, 3])


def test_from_arrays_magnitudes_vectors_and_order():
    pairs = np.array([[2, 0], [1, 2]])
    vec = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1.0]])
    net = ContactNetwork.from_arrays(pairs, vec, normalise="raw")
    np.testing.assert_array_equal(net.i, [0, 1])
    np.testing.assert_array_equal(net.j, [2, 2])
    np.testing.assert_array_equal(net.weights, [5.0, 1.0])
    # The vector is re-expressed as the force on the smaller node.
    np.testing.assert_array_equal(net.normal_force[0], -vec[0])
    m = ContactNetwork.from_arrays(pairs, [5.0, 1.0])
    np.testing.assert_allclose(m.weights, [5.0 / 3.0, 1.0 / 3.0])
    assert m.n_nodes == 3


@pytest.mark.parametrize("pairs, forces, message", [
    ([[0, 1], [1, 2]], [1.0, np.nan], "contact 1 is nan"),
    ([[0, 1], [1, 2]], [1.0, -2.0], "contact 1 is -2.0"),
    ([[0, 1], [1, 0]], [1.0, 2.0], r"\(0, 1\) is listed 2 times"),
    ([[0, 0]], [1.0], "to itself"),
    ([[0, 1]], [1.0, 2.0], "forces has shape"),
    ([[0, 1, 2]], [1.0], "pairs has shape"),
    ([[-1, 1]], [1.0], "negative node index"),
])
def test_from_arrays_rejects_bad_input(pairs, forces, message):
    with pytest.raises(ConfigError, match=message):
        ContactNetwork.from_arrays(np.array(pairs), np.array(forces))


def test_from_arrays_inf_vector_and_zero_mean():
    with pytest.raises(ConfigError, match="finite"):
        ContactNetwork.from_arrays([[0, 1]], np.array([[np.inf, 0, 0]]))
    with pytest.raises(ConfigError, match="zero force"):
        ContactNetwork.from_arrays([[0, 1]], [0.0])
    assert ContactNetwork.from_arrays([[0, 1]], [0.0], normalise="raw").weights[0] == 0.0


def test_snapshot_with_nan_force_is_rejected(snap):
    from dataclasses import replace
    from granfail.snapshot import ContactSet
    c = snap.contacts
    nf = c.normal_force.copy()
    nf[7, 0] = np.nan
    bad = replace(snap, contacts=ContactSet(c.i, c.j, nf, c.tangential_force, c.overlap, c.sliding))
    with pytest.raises(ConfigError, match="contact 7 is nan"):
        ContactNetwork.from_snapshot(bad)


def test_empty_snapshot_network():
    from dataclasses import replace
    from granfail.snapshot import ContactSet
    s = synthetic_snapshot(50, seed=1)
    empty = replace(s, contacts=ContactSet.empty(), wall_contacts=ContactSet.empty())
    net = ContactNetwork.from_snapshot(empty)
    assert net.n_edges == 0 and net.scale == 1.0 and net.graph.number_of_edges() == 0
