"""A run's snapshots as VTK files for ParaView (written with meshio).

For every stored snapshot ``k`` of a run file, :func:`export_vtk` writes

- ``bodies_<k>.vtu``: one vertex per body (beads and intruder) with point data ``radius``,
  ``diameter``, ``velocity``, ``angular_velocity``, ``force`` (the sum of its contact forces,
  bodies and walls, N), ``contacts`` (how many bodies and walls it touches) and ``kind`` (0 bead,
  1 intruder, see :data:`granfail.snapshot.KIND_NAMES`);
- ``contacts_<k>.vtu``: one line cell per body-body contact between the two centres, with cell
  data ``normal_force`` and ``tangential_force`` (vectors on the first body, N), their magnitudes
  ``fn`` and ``ft``, ``overlap`` (m) and ``sliding`` (1 at the Coulomb limit);

plus ``walls.vtu`` (the floor as a disc, the side wall as a tube of quads, cell data ``wall``:
the wall's index) and ``run.pvd``, the ParaView collection: open it, and the time slider steps
through the snapshots (``timestep`` = simulated time in s; each entry also names its ``F_p``
in N). The bodies files carry ``F_p`` and ``time`` as constant point arrays too. In ParaView, show ``bodies`` with the *Point Gaussian*
representation scaled by ``radius``; colour ``contacts`` by ``fn``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from ._paths import make_out_dir
from .errors import BackendNotAvailableError, ConfigError
from .runfile import RunFile
from .snapshot import Snapshot

#: Segments of the side wall's tube and of the floor's disc.
WALL_SEGMENTS = 72


def _meshio():
    try:
        import meshio
    except ImportError:  # pragma: no cover - a core dependency
        raise BackendNotAvailableError("VTK export needs meshio: pip install meshio") from None
    return meshio


def body_forces(snap: Snapshot) -> tuple[np.ndarray, np.ndarray]:
    """Per body: the sum of its contact forces (N, shape (n, 3)) and its number of contacts."""
    n = snap.n_bodies
    force = np.zeros((n, 3))
    count = np.zeros(n, np.int64)
    c = snap.contacts
    total = c.normal_force + c.tangential_force
    np.add.at(force, c.i, total)
    np.add.at(force, c.j, -total)
    np.add.at(count, c.i, 1)
    np.add.at(count, c.j, 1)
    w = snap.wall_contacts
    np.add.at(force, w.i, w.normal_force + w.tangential_force)
    np.add.at(count, w.i, 1)
    return force, count


def write_bodies(path: Path, snap: Snapshot, fp: float) -> None:
    meshio = _meshio()
    force, count = body_forces(snap)
    n = snap.n_bodies
    mesh = meshio.Mesh(
        snap.positions, [("vertex", np.arange(n).reshape(-1, 1))],
        point_data={"radius": snap.radii, "diameter": 2.0 * snap.radii, "velocity": snap.velocities,
                    "angular_velocity": snap.angular_velocities, "force": force, "contacts": count,
                    "kind": snap.kinds.astype(np.int32),
                    # meshio's VTU writer has no field data: the snapshot's F_p and time as
                    # constant point arrays, so a ParaView annotation can show them
                    "F_p": np.full(n, fp), "time": np.full(n, snap.time)})
    mesh.write(path, file_format="vtu", binary=True)


def write_contacts(path: Path, snap: Snapshot, fp: float) -> None:
    meshio = _meshio()
    c = snap.contacts
    lines = np.column_stack([c.i, c.j]).astype(np.int64) if len(c) else np.zeros((0, 2), np.int64)
    data = {"normal_force": c.normal_force, "tangential_force": c.tangential_force, "fn": c.normal_magnitude,
            "ft": c.tangential_magnitude, "overlap": c.overlap, "sliding": c.sliding.astype(np.int32)}
    mesh = meshio.Mesh(snap.positions, [("line", lines)], cell_data={k: [np.asarray(v)] for k, v in data.items()})
    mesh.write(path, file_format="vtu", binary=True)


def write_walls(path: Path, rf: RunFile, top: float) -> None:
    """The floor (a disc) and the side wall (a tube up to ``top``) of the run's column."""
    from .scene import CylinderWall, PlaneWall

    meshio = _meshio()
    scene = rf.scene()
    cyl = [w for w in scene.walls if isinstance(w, CylinderWall)]
    radius = max((w.radius for w in cyl), default=0.5 * rf.geometry["column_diameter"])
    cx, cy = cyl[0].center if cyl else (0.0, 0.0)
    a = np.linspace(0.0, 2.0 * np.pi, WALL_SEGMENTS, endpoint=False)
    ring = np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a)])
    points, quads, tris, quad_wall, tri_wall = [], [], [], [], []
    for k, w in enumerate(scene.walls):
        base = sum(len(p) for p in points)
        if isinstance(w, CylinderWall):
            pts = np.vstack([np.column_stack([ring, np.zeros(len(a))]), np.column_stack([ring, np.full(len(a), top)])])
            s = np.arange(len(a))
            quads.append(np.column_stack([s, (s + 1) % len(a), (s + 1) % len(a) + len(a), s + len(a)]) + base)
            quad_wall.append(np.full(len(a), k))
            points.append(pts)
        elif isinstance(w, PlaneWall):
            n = np.asarray(w.normal)
            if abs(abs(n[2]) - 1.0) > 1e-12:
                continue  # only horizontal planes are drawn (the column has no other)
            z = float(w.point[2])
            pts = np.vstack([[cx, cy, z], np.column_stack([ring, np.full(len(a), z)])])
            s = np.arange(len(a))
            tris.append(np.column_stack([np.zeros(len(a), np.int64), s + 1, (s + 1) % len(a) + 1]) + base)
            tri_wall.append(np.full(len(a), k))
            points.append(pts)
    cells, wall = [], []
    if quads:
        cells.append(("quad", np.vstack(quads)))
        wall.append(np.concatenate(quad_wall).astype(np.int32))
    if tris:
        cells.append(("triangle", np.vstack(tris)))
        wall.append(np.concatenate(tri_wall).astype(np.int32))
    mesh = meshio.Mesh(np.vstack(points) if points else np.zeros((0, 3)), cells, cell_data={"wall": wall})
    mesh.write(path, file_format="vtu", binary=True)


def write_pvd(path: Path, entries: list[tuple[float, str, str, float]]) -> None:
    """A ParaView collection: (time, part name, file name, F_p) per data set (F_p as an extra
    attribute that ParaView ignores and scripts can read)."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    parts = sorted({p for _, p, _, _ in entries})
    for t, part, name, fp in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part=str(parts.index(part)), file=name,
                      name=part, F_p=repr(float(fp)))
    ET.indent(root)
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="utf-8")


def export_vtk(run_file: str | Path, out_dir: str | Path, *, every: int = 1) -> dict[str, Any]:
    """Write every ``every``-th snapshot of ``run_file`` as VTK files into ``out_dir``.

    Returns
    -------
    dict
        ``pvd`` (the collection's path), ``snapshots`` (how many were written), ``files``.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ConfigError(f"every = {every!r} must be a positive integer")
    rf = RunFile(run_file)
    info = rf.snapshot_info()
    if not info:
        raise ConfigError(f"{str(run_file)!r} holds no snapshots to export")
    out = make_out_dir(out_dir)
    chosen = list(range(0, len(info), every))
    if chosen[-1] != len(info) - 1:
        chosen.append(len(info) - 1)  # the last snapshot (the end of the pull) always
    entries: list[tuple[float, str, str, float]] = []
    files = []
    top = 0.0
    for n, k in enumerate(chosen):
        snap = rf.snapshot(k)
        fp = float(info[k].get("F_p", np.nan))
        top = max(top, float(np.max(snap.positions[:, 2] + snap.radii)))
        for part, writer in (("bodies", write_bodies), ("contacts", write_contacts)):
            name = f"{part}_{n:04d}.vtu"
            writer(out / name, snap, fp)
            entries.append((snap.time, part, name, fp))
            files.append(out / name)
    write_walls(out / "walls.vtu", rf, max(top, rf.geometry["fill_height"]))
    # the walls do not move: the same file at every time, so ParaView shows them throughout
    entries += [(t, "walls", "walls.vtu", fp) for t, fp in sorted({(t, fp) for t, _, _, fp in entries})]
    files.append(out / "walls.vtu")
    write_pvd(out / "run.pvd", entries)
    return {"pvd": out / "run.pvd", "snapshots": len(chosen), "files": files}
