"""Small scenes shared by the tests (SI units)."""

from __future__ import annotations

import numpy as np

from granfail import (Bodies, CylinderWall, Material, PairProperties, PlaneWall, Scene, Simulator,
                      Sphere)
from granfail import physics as P

R = 0.0025          # bead radius (m)
RHO = 2500.0        # glass density
Y_GLASS = 1e10
NU_GLASS = 0.2


def glass(youngs: float = Y_GLASS) -> Material:
    return Material("glass", youngs, NU_GLASS, RHO)


def steel() -> Material:
    return Material("steel", 2e11, 0.3, 7800.0)


def two_spheres(speed: float, restitution: float, friction: float = 0.0, gap: float = 1e-4) -> Scene:
    """Two equal glass spheres approaching head-on along x, each at ``speed``."""
    mats = [glass()]
    pairs = {("glass", "glass"): PairProperties(friction, restitution)}
    bodies = [Sphere((0.0, 0.0, 0.0), R, "glass", velocity=(speed, 0.0, 0.0)),
              Sphere((2 * R + gap, 0.0, 0.0), R, "glass", velocity=(-speed, 0.0, 0.0))]
    return Scene(materials=mats, pairs=pairs, bodies=bodies, gravity=(0.0, 0.0, 0.0))


def sphere_on_floor(*, youngs: float = Y_GLASS, friction: float = 0.3, restitution: float = 0.5,
                    velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0), height: float | None = None,
                    gravity: float = -9.81) -> Scene:
    """A glass sphere on a steel floor at z = 0, placed at its static Hertz overlap unless ``height``."""
    mats = [glass(youngs), steel()]
    pairs = {("glass", "glass"): PairProperties(friction, restitution),
             ("glass", "steel"): PairProperties(friction, restitution)}
    if height is None:
        y = P.effective_youngs_modulus(youngs, NU_GLASS, 2e11, 0.3)
        weight = P.sphere_mass(R, RHO) * abs(gravity)
        height = R - (P.hertz_static_overlap(y, R, weight) if gravity else 0.0)
    body = Sphere((0.0, 0.0, height), R, "glass", velocity=velocity, angular_velocity=angular_velocity,
                  name="ball")
    return Scene(materials=mats, pairs=pairs, bodies=[body], walls=[PlaneWall("floor", "steel")],
                 gravity=(0.0, 0.0, gravity))


def small_column(n_side: int = 5, layers: int = 6, youngs: float = 1e7, seed: int = 0,
                 friction: float = 0.4) -> Scene:
    """A loose jittered lattice of beads in a cylinder on a floor (soft, for settling tests)."""
    rng = np.random.default_rng(seed)
    pitch = 2.1 * R
    radius = 0.5 * n_side * pitch + 1.5 * R
    pts = []
    for iz in range(layers):
        for ix in range(n_side):
            for iy in range(n_side):
                x = (ix - (n_side - 1) / 2) * pitch
                y = (iy - (n_side - 1) / 2) * pitch
                if np.hypot(x, y) < radius - 1.2 * R:
                    pts.append((x, y, R * 1.05 + iz * pitch))
    pts = np.array(pts) + rng.uniform(-0.04 * R, 0.04 * R, size=(len(pts), 3))
    n = len(pts)
    mats = [glass(youngs), Material("steel", youngs * 20, 0.3, 7800.0), Material("pvc", youngs * 0.3, 0.4, 1400.0)]
    pairs = {("glass", "glass"): PairProperties(friction, 0.5),
             ("glass", "steel"): PairProperties(friction, 0.5),
             ("glass", "pvc"): PairProperties(friction * 0.75, 0.5)}
    bodies = Bodies(pts, np.full(n, R), ("glass",) * n, rng.normal(0, 0.05, (n, 3)), np.zeros((n, 3)),
                    np.zeros(n, np.int8), {})
    walls = [PlaneWall("floor", "steel"), CylinderWall("side", "pvc", radius)]
    return Scene(materials=mats, pairs=pairs, bodies=bodies, walls=walls)


def soft_dt(youngs: float = 1e7) -> float:
    """5e-7 s scaled by the Rayleigh criterion from glass at 10 GPa to ``youngs``."""
    return 5e-7 * np.sqrt(Y_GLASS / youngs)


def make(backend: str, scene: Scene, **options) -> Simulator:
    return Simulator.create(backend, scene, **options)
