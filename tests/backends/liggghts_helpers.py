"""Scenes and markers shared by the LIGGGHTS tests (kept small: the machine's cores are shared)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import granfail
from granfail import (Bodies, CylinderWall, Material, PairProperties, PlaneWall, Scene, Simulator, Sphere,
                      scenes)

HAVE_LIGGGHTS = shutil.which("liggghts") is not None
HAVE_MPIRUN = shutil.which("mpirun") is not None

#: Apply to every test that runs the real binary: marked, and skipped with a reason without it.
needs_liggghts = [pytest.mark.liggghts,
                  pytest.mark.skipif(not HAVE_LIGGGHTS, reason="LIGGGHTS binary 'liggghts' not on PATH")]


def numba_or_skip() -> None:
    """Skip the calling test when the Numba backend cannot be imported."""
    try:
        granfail.get_backend("numba")
    except granfail.BackendNotAvailableError as exc:
        pytest.skip(f"numba backend not available: {exc}")


R = 0.0025
RHO = 2500.0


def materials(youngs: float = 1e8) -> list[Material]:
    """Softened glass and steel (fast tests); ``youngs`` is the glass modulus."""
    return [Material("glass", youngs, 0.2, RHO), Material("steel", 20.0 * youngs, 0.3, 7800.0)]


def pairs(friction: float = 0.4, restitution: float = 0.8) -> dict:
    return {("glass", "glass"): PairProperties(friction, restitution),
            ("glass", "steel"): PairProperties(friction, restitution),
            ("steel", "steel"): PairProperties(friction, restitution)}


def sphere_on_floor(z: float = R + 1e-4, velocity=(0.0, 0.0, 0.0), spin=(0.0, 0.0, 0.0),
                    gravity=(0.0, 0.0, -9.81), friction: float = 0.4, restitution: float = 0.8) -> Scene:
    """One glass bead above a steel floor at z = 0."""
    return Scene(materials=materials(), pairs=pairs(friction, restitution),
                 bodies=[Sphere((0.0, 0.0, z), R, "glass", velocity=velocity, angular_velocity=spin, name="bead")],
                 walls=[PlaneWall("floor", "steel")], gravity=gravity)


def two_spheres(offset_y: float = 0.0, speed: float = 0.5, spin=(0.0, 0.0, 0.0), restitution: float = 0.8,
                friction: float = 0.4) -> Scene:
    """Two beads approaching along x (head-on, or oblique with ``offset_y``), no gravity."""
    gap = 2e-5  # between the surfaces, along the line of centres
    x = 0.5 * ((2 * R + gap) ** 2 - offset_y ** 2) ** 0.5
    return Scene(materials=materials(), pairs=pairs(friction, restitution), gravity=(0.0, 0.0, 0.0),
                 bodies=[Sphere((-x, 0.0, 0.0), R, "glass", velocity=(speed / 2, 0.0, 0.0), angular_velocity=spin),
                         Sphere((x, offset_y, 0.0), R, "glass", velocity=(-speed / 2, 0.0, 0.0))])


def small_column(height: float = 1.3, seed: int = 3, velocity_scale: float = 0.0,
                 youngs_scale: float = 1e-3) -> tuple[Scene, scenes.ColumnGeometry]:
    """The pull-out column, softened, with a loose lattice of beads up to ``height`` D_i."""
    scene, geo = scenes.pullout_column(fill_height=max(height, 1.0), youngs_scale=youngs_scale)
    beads = scenes.lattice_beads(scene, geo, height * geo.intruder_diameter, seed=seed,
                                 velocity_scale=velocity_scale)
    return scene.with_bodies(beads), geo


def make(backend: str, scene: Scene, dt: float, **options) -> Simulator:
    """A simulator that does not refuse the (deliberately soft) test scenes on stability grounds."""
    options.setdefault("stability", "warn")
    return Simulator.create(backend, scene, dt=dt, **options)


def with_random_motion(bodies: Bodies, seed: int, speed: float, spin: float) -> Bodies:
    """The same bodies with random velocities and spins (normal components of std ``speed``/``spin``)."""
    rng = np.random.default_rng(seed)
    n = len(bodies)
    return Bodies(bodies.positions, bodies.radii, bodies.materials, rng.normal(0.0, speed, (n, 3)),
                  rng.normal(0.0, spin, (n, 3)), bodies.kinds, dict(bodies.names))


def cylinder_wall(radius: float) -> CylinderWall:
    return CylinderWall("side", "steel", radius)
