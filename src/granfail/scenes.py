"""Ready-made scenes: the pull-out column of SPEC section 1 and small validation scenes.

Geometry arguments of :func:`pullout_column` are in units of the intruder diameter ``D_i`` by
default (``units="D_i"``), or metres with ``units="m"``; the returned scene is always SI.

Table 1 defaults, and the choices for the pairs the table does not name (stated here once):

- intruder - bottom wall: friction 0.45, restitution 0.8 (steel on steel, taken equal to the
  intruder - bead pair);
- bead - bottom wall: friction 0.45, restitution 0.8 (glass on steel, as intruder - bead);
- intruder - side wall: friction 0.30, restitution 0.85 (as bead - side wall).

The intruder and the floor have separate materials of equal properties, so that each friction
coefficient of the table can be changed alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .errors import ConfigError
from .scene import (Bodies, CylinderWall, Material, PairProperties, PlaneWall, Scene, Sphere,
                    check_real)
from .snapshot import KIND_BEAD

#: Intruder diameter of the reference study (m).
INTRUDER_DIAMETER = 0.0349
#: Intruder density (kg/m^3): mass 0.172 kg.
INTRUDER_DENSITY = 7728.0
BEAD_DIAMETER = 0.005
BEAD_DENSITY = 2500.0

STEEL = dict(youngs_modulus=200e9, poisson_ratio=0.3)
GLASS = dict(youngs_modulus=10e9, poisson_ratio=0.2)
PVC = dict(youngs_modulus=3e9, poisson_ratio=0.4)

#: Friction sets of SPEC section 1: pair -> friction coefficient.
FRICTION_SETS: dict[str, dict[str, float]] = {
    "table1": {"intruder_bead": 0.45, "bead_bead": 0.40, "bead_side": 0.30},
    "low": {"intruder_bead": 0.40, "bead_bead": 0.35, "bead_side": 0.25},
}
RESTITUTION = {"intruder_bead": 0.8, "bead_bead": 0.9, "bead_side": 0.85}


@dataclass(frozen=True)
class ColumnGeometry:
    """The pull-out column in SI units (what the protocol needs to fill it)."""

    column_diameter: float
    fill_height: float
    bead_diameter: float
    intruder_diameter: float

    @property
    def column_radius(self) -> float:
        return 0.5 * self.column_diameter


def pullout_column(*, column_diameter: float = 1.49, fill_height: float = 4.18,
                   bead_diameter: float | None = None, units: str = "D_i",
                   friction: str | Mapping[str, float] = "table1",
                   youngs_scale: float = 1.0) -> tuple[Scene, ColumnGeometry]:
    """The column of SPEC section 1 with the intruder resting on the floor, and no beads yet.

    Parameters
    ----------
    column_diameter : float
        Inner diameter of the column (``D_i`` units by default; 1.49 and 1.75 in the study).
    fill_height : float
        Bed height ``H`` the fill aims for (1.8 to 4.2 ``D_i`` in the study).
    bead_diameter : float, optional
        Bead diameter; default 5 mm (0.005 m, whatever ``units`` says, when omitted).
    units : {"D_i", "m"}
        Units of the three lengths above.
    friction : str or mapping
        ``"table1"``, ``"low"``, or a mapping with keys ``intruder_bead``, ``bead_bead``,
        ``bead_side`` (missing keys take Table 1 values): the study's "each lowered alone".
    youngs_scale : float
        Multiplies every Young's modulus (softening for cheaper runs; 1 = full fidelity).

    Returns
    -------
    scene : Scene
        Materials ``intruder``, ``glass``, ``floor``, ``pvc``; walls ``floor`` (plane z = 0) and
        ``side`` (cylinder); the intruder body named ``"intruder"``.
    geometry : ColumnGeometry
    """
    if units not in ("D_i", "m"):
        raise ConfigError(f"units = {units!r}; allowed: 'D_i', 'm'")
    scale = INTRUDER_DIAMETER if units == "D_i" else 1.0
    dc = check_real(column_diameter, "column_diameter", low=0.0, low_open=True) * scale
    h = check_real(fill_height, "fill_height", low=0.0, low_open=True) * scale
    d = BEAD_DIAMETER if bead_diameter is None else (
        check_real(bead_diameter, "bead_diameter", low=0.0, low_open=True) * scale)
    di = INTRUDER_DIAMETER
    if dc <= di:
        raise ConfigError(f"column_diameter = {dc / scale:g} {units} is not wider than the intruder "
                          f"({di / scale:g} {units}); the intruder must fit with room for beads")
    if dc < di + 2.0 * d:
        raise ConfigError(f"column_diameter = {dc / scale:g} {units} leaves a gap narrower than one bead "
                          f"beside the intruder (needs at least {(di + 2 * d) / scale:g} {units})")
    if h < di:
        raise ConfigError(f"fill_height = {h / scale:g} {units} does not cover the intruder "
                          f"(needs at least {di / scale:g} {units})")
    fr = _friction_set(friction)
    check_real(youngs_scale, "youngs_scale", low=0.0, low_open=True)
    mats = [
        Material("intruder", STEEL["youngs_modulus"] * youngs_scale, STEEL["poisson_ratio"], INTRUDER_DENSITY),
        Material("glass", GLASS["youngs_modulus"] * youngs_scale, GLASS["poisson_ratio"], BEAD_DENSITY),
        Material("floor", STEEL["youngs_modulus"] * youngs_scale, STEEL["poisson_ratio"], 7800.0),
        Material("pvc", PVC["youngs_modulus"] * youngs_scale, PVC["poisson_ratio"], 1400.0),
    ]
    pairs = {
        ("glass", "glass"): PairProperties(fr["bead_bead"], RESTITUTION["bead_bead"]),
        ("glass", "intruder"): PairProperties(fr["intruder_bead"], RESTITUTION["intruder_bead"]),
        ("glass", "pvc"): PairProperties(fr["bead_side"], RESTITUTION["bead_side"]),
        # Pairs Table 1 does not name (module docstring):
        ("glass", "floor"): PairProperties(0.45, 0.8),
        ("floor", "intruder"): PairProperties(0.45, 0.8),
        ("intruder", "pvc"): PairProperties(0.30, 0.85),
        ("intruder", "intruder"): PairProperties(0.45, 0.8),
    }
    intruder = Sphere(position=(0.0, 0.0, 0.5 * di), radius=0.5 * di, material="intruder",
                      kind="intruder", name="intruder")
    walls = [PlaneWall("floor", "floor", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
             CylinderWall("side", "pvc", 0.5 * dc)]
    scene = Scene(materials=mats, pairs=pairs, bodies=[intruder], walls=walls,
                  name=f"pullout Dc={dc / di:.3g}Di H={h / di:.3g}Di d={d * 1e3:.3g}mm")
    return scene, ColumnGeometry(dc, h, d, di)


def _friction_set(friction: str | Mapping[str, float]) -> dict[str, float]:
    if isinstance(friction, str):
        if friction not in FRICTION_SETS:
            raise ConfigError(f"friction set {friction!r}; allowed: {', '.join(FRICTION_SETS)}")
        return dict(FRICTION_SETS[friction])
    out = dict(FRICTION_SETS["table1"])
    for key, value in dict(friction).items():
        if key not in out:
            raise ConfigError(f"friction key {key!r}; allowed: {', '.join(out)}")
        out[key] = check_real(value, f"friction[{key}]", low=0.0)
    return out


def lattice_beads(scene: Scene, geometry: ColumnGeometry, height: float, *, spacing: float = 1.02,
                  jitter: float = 0.05, seed: int = 0, material: str = "glass",
                  velocity_scale: float = 0.0) -> Bodies:
    """Beads on a jittered square lattice filling the column from the floor up to ``height`` (m).

    A quick, non-overlapping loose packing for tests and demos (the protocol's pour is the
    faithful way to fill). Sites overlapping the bodies already in ``scene`` are skipped.

    Parameters
    ----------
    spacing : float
        Lattice pitch in bead diameters (> 1 keeps beads apart before jitter).
    jitter : float
        Random offset of each bead, in bead diameters, at most ``(spacing - 1) / 2`` effective.
    velocity_scale : float
        Standard deviation of random initial velocities (m/s).
    """
    rng = np.random.default_rng(seed)
    d = geometry.bead_diameter
    r = 0.5 * d
    pitch = spacing * d
    jit = min(jitter * d, 0.5 * (pitch - d) * 0.999)
    rc = geometry.column_radius - r - 0.5 * pitch * 0.01
    ks = np.arange(-math.floor(rc / pitch), math.floor(rc / pitch) + 1) * pitch
    gx, gy = np.meshgrid(ks, ks, indexing="ij")
    inside = np.hypot(gx, gy) <= rc - jit
    gx, gy = gx[inside], gy[inside]
    zs = np.arange(r + jit + 1e-9, height - r + 1e-12, pitch)
    pts = np.array([(x, y, z) for z in zs for x, y in zip(gx, gy)], dtype=float).reshape(-1, 3)
    pts = pts + rng.uniform(-jit, jit, size=pts.shape)
    b = scene.bodies
    keep = np.ones(len(pts), bool)
    for k in range(len(b)):
        dist = np.linalg.norm(pts - b.positions[k], axis=1)
        keep &= dist > b.radii[k] + r
    pts = pts[keep]
    n = len(pts)
    vel = rng.normal(0.0, velocity_scale, size=(n, 3)) if velocity_scale > 0 else np.zeros((n, 3))
    return Bodies(pts, np.full(n, r), (material,) * n, vel, np.zeros((n, 3)),
                  np.full(n, KIND_BEAD, np.int8), {})
