"""`granfail export RUN.h5 --vtk DIR`: ParaView files, read back with meshio and checked."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from granfail.cli import main
from granfail.export import body_forces
from granfail.runfile import RunFile

meshio = pytest.importorskip("meshio")


def test_export_writes_what_paraview_reads(small_run, tmp_path, capsys):
    _, path, _ = small_run
    out = tmp_path / "vtk"
    assert main(["export", str(path), "--vtk", str(out)]) == 0
    assert "run.pvd" in capsys.readouterr().out
    rf = RunFile(path)
    info = rf.snapshot_info()
    coll = ET.parse(out / "run.pvd").getroot().find("Collection")
    sets = coll.findall("DataSet")
    bodies = [d for d in sets if d.get("name") == "bodies"]
    assert len(bodies) == len(info)
    assert [float(d.get("timestep")) for d in bodies] == [pytest.approx(i["time"]) for i in info]
    assert {d.get("name") for d in sets} == {"bodies", "contacts", "walls"}
    for k in (0, len(info) - 1):
        snap = rf.snapshot(k)
        b = meshio.read(out / bodies[k].get("file"))
        assert len(b.points) == snap.n_bodies
        np.testing.assert_array_equal(b.points, snap.positions)
        np.testing.assert_array_equal(b.point_data["radius"], snap.radii)
        np.testing.assert_array_equal(b.point_data["velocity"], snap.velocities)
        force, count = body_forces(snap)
        np.testing.assert_allclose(b.point_data["force"], force)
        np.testing.assert_array_equal(b.point_data["contacts"], count)
        assert b.point_data["F_p"][0] == pytest.approx(info[k]["F_p"])
        assert float(bodies[k].get("F_p")) == pytest.approx(info[k]["F_p"])
        c = meshio.read(out / f"contacts_{k:04d}.vtu")
        lines = c.cells_dict["line"]
        assert len(lines) == len(snap.contacts)
        np.testing.assert_array_equal(lines[:, 0], snap.contacts.i)
        np.testing.assert_allclose(c.cell_data["fn"][0], snap.contacts.normal_magnitude)
        np.testing.assert_allclose(c.cell_data["tangential_force"][0], snap.contacts.tangential_force)
    # every body's contact count is its number of rows in the contact tables
    snap = rf.snapshot(0)
    _, count = body_forces(snap)
    assert count.sum() == 2 * len(snap.contacts) + len(snap.wall_contacts)
    walls = meshio.read(out / "walls.vtu")
    radius = 0.5 * rf.geometry["column_diameter"]
    side = walls.points[np.abs(walls.points[:, 2]) > 0]
    np.testing.assert_allclose(np.hypot(side[:, 0], side[:, 1]), radius)
    assert set(walls.cells_dict) == {"quad", "triangle"}


def test_export_every_other_snapshot_keeps_the_last(small_run, tmp_path, capsys):
    _, path, _ = small_run
    n = len(RunFile(path).snapshot_info())
    assert main(["export", str(path), "--vtk", str(tmp_path / "v"), "--every", "2"]) == 0
    written = sorted((tmp_path / "v").glob("bodies_*.vtu"))
    assert len(written) == len(range(0, n, 2)) + (0 if (n - 1) % 2 == 0 else 1)


@pytest.mark.parametrize("argv, message", [
    (["--every", "0"], "--every 0"),
])
def test_export_refuses_bad_input(small_run, tmp_path, capsys, argv, message):
    _, path, _ = small_run
    assert main(["export", str(path), "--vtk", str(tmp_path / "v"), *argv]) == 2
    assert message in capsys.readouterr().err
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["export", str(path), "--vtk", str(f)]) == 2
    assert "is not a folder" in capsys.readouterr().err
