"""Bring your own data: snapshots and force networks from LIGGGHTS/LAMMPS dump files."""

from __future__ import annotations

import numpy as np
import pytest

from granfail.dump_snapshot import pair_columns, snapshot_from_dump
from granfail.errors import ConfigError
from granfail.network import ContactNetwork


def _write(tmp_path, *, pairs_keywords=("id", "force_normal", "force_tangential", "delta"), step=100):
    atoms = tmp_path / "atoms.dump"
    atoms.write_text(
        f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
        "ITEM: ATOMS id type x y z radius\n"
        "3 1 0.0 0.0 0.0 0.0025\n1 2 0.01 0.0 0.0 0.01\n2 1 0.0 0.0049 0.0 0.0025\n")
    cols = [c for cs in pair_columns(pairs_keywords, "pc").values() for c in cs]
    fields = pair_columns(pairs_keywords, "pc")
    rows = []
    # contact 1: atoms 3 and 1 (force on atom 3 along -x); contact 2: atoms 2 and 3
    for a, b, fn, ft, d in ((3, 1, (-2.0, 0, 0), (0, 0.5, 0), 1e-5), (2, 3, (0, 1.0, 0), (0.1, 0, 0), 1e-4)):
        row = {fields["id_i"][0]: a, fields["id_j"][0]: b, fields["periodic"][0]: 0}
        if "force_normal" in fields:
            row.update(zip(fields["force_normal"], fn))
            row.update(zip(fields["force_tangential"], ft))
        if "force" in fields:
            row.update(zip(fields["force"], np.add(fn, ft)))
        if "delta" in fields:
            row[fields["delta"][0]] = d
        rows.append(" ".join(str(row.get(c, 0.0)) for c in cols))
    pairs = tmp_path / "pairs.dump"
    pairs.write_text(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n2\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
                     f"ITEM: ENTRIES {' '.join(cols)}\n" + "\n".join(rows) + "\n")
    return atoms, pairs


def test_snapshot_from_hand_written_dumps(tmp_path):
    atoms, pairs = _write(tmp_path)
    snap = snapshot_from_dump(atoms, pairs, pair_keywords=("id", "force_normal", "force_tangential", "delta"),
                              dt=1e-6, friction=0.2)
    assert snap.n_bodies == 3 and snap.step == 100 and snap.time == pytest.approx(1e-4)
    assert snap.names == {"intruder": 0}           # atom id 1, the largest, sorted first
    np.testing.assert_array_equal(snap.positions[0], [0.01, 0.0, 0.0])
    c = snap.contacts
    # pairs in snapshot convention (i < j, force on i): (0, 2) from atoms (1, 3) swapped; (1, 2)
    assert list(zip(c.i, c.j)) == [(0, 2), (1, 2)]
    np.testing.assert_allclose(c.normal_force[0], [2.0, 0, 0])
    np.testing.assert_allclose(c.normal_force[1], [0, 1.0, 0])
    assert list(c.sliding) == [True, False]        # 0.5 >= 0.2 * 2; 0.1 < 0.2 * 1
    net = ContactNetwork.from_dump(atoms, pairs, pair_keywords=("id", "force_normal", "force_tangential", "delta"))
    assert net.n_edges == 2
    np.testing.assert_allclose(sorted(net.weights), [1.0 / 1.5, 2.0 / 1.5])  # by the mean normal force


def test_total_force_is_split_along_the_line_of_centres(tmp_path):
    atoms, pairs = _write(tmp_path, pairs_keywords=("id", "force"))
    snap = snapshot_from_dump(atoms, pairs, pair_keywords=("id", "force"))
    np.testing.assert_allclose(snap.contacts.normal_force[0], [2.0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(snap.contacts.tangential_force[0], [0, -0.5, 0], atol=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"pair_keywords": ("id", "force_normal", "force_tangential")}, "name the keywords the compute was given"),
    ({"pair_keywords": ("id", "forces")}, "'forces' is not a pair/gran/local keyword"),
    ({"intruder": 7}, "intruder = type 7: 0 atoms have that type"),
    ({"frame": 3}, "frame 3 of"),
])
def test_dump_reader_names_what_is_wrong(tmp_path, kwargs, message):
    atoms, pairs = _write(tmp_path)
    kwargs = {"pair_keywords": ("id", "force_normal", "force_tangential", "delta")} | kwargs
    with pytest.raises(ConfigError, match=message):
        snapshot_from_dump(atoms, pairs, **kwargs)


def test_dump_reader_refuses_frames_of_other_steps(tmp_path):
    atoms, _ = _write(tmp_path, step=100)
    _, pairs = _write_other(tmp_path)
    with pytest.raises(ConfigError, match="the contact frame is of step 200"):
        snapshot_from_dump(atoms, pairs, pair_keywords=("id", "force_normal", "force_tangential", "delta"))


def _write_other(tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    return _write(other, step=200)
