"""Prepared packings for the benchmarks: the settled pull-out column at real moduli.

Preparation (stated, since it changes the packing): beads on a jittered lattice in the column are
settled under gravity with moduli softened 1000x (time step scaled by the Rayleigh criterion),
beads whose centre ends above ``H`` are removed, and the moduli are then raised in steps of 10x
(1e-3 -> 1e-2 -> 1e-1 -> 1), relaxing after each step until the median bead speed is below
``REST_SPEED`` (at most 0.15 s per stage), so that contact forces never jump by more than 10x. The result is cached as ``benchmarks/data/<name>.npz``; the cache is the input of every
benchmark run, so timings compare like with like.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from granfail import Bodies, Simulator, scenes

DATA = Path(__file__).parent / "data"
DT_REFERENCE = 5e-7
#: Median bead speed (m/s) below which a stage of the preparation counts as at rest.
REST_SPEED = 1e-3


def column_scene(column_diameter: float = 1.49, youngs_scale: float = 1.0):
    return scenes.pullout_column(column_diameter=column_diameter, fill_height=4.18, youngs_scale=youngs_scale)


def prepare(name: str, column_diameter: float, n_target: int, *, seed: int = 0, verbose: bool = True) -> Path:
    """Build and cache a settled column of about ``n_target`` beads (see the module docstring)."""
    t0 = time.perf_counter()
    scene, geom = column_scene(column_diameter, 1e-3)
    height = geom.fill_height
    beads = scenes.lattice_beads(scene, geom, 3.0 * height, seed=seed)
    order = np.argsort(beads.positions[:, 2], kind="stable")[: int(n_target * 1.03)]
    beads = Bodies(beads.positions[order], beads.radii[order], tuple(beads.materials[k] for k in order),
                   beads.velocities[order], beads.angular_velocities[order], beads.kinds[order], {})
    dt_soft = DT_REFERENCE * np.sqrt(1e3)
    sim = Simulator.create("numba", scene.with_bodies(beads), dt=dt_soft)
    for k in range(200):
        sim.step(2000)
        # the median speed: a few beads rolling freely on the floor never stop in this model
        v = float(np.median(np.linalg.norm(sim.snapshot(contacts=False).velocities, axis=1)))
        if verbose and k % 10 == 0:
            print(f"  settling t = {sim.time:.3f} s, median speed {v:.2e} m/s", flush=True)
        if v < REST_SPEED:
            break
    snap = sim.snapshot(contacts=False)
    above = np.flatnonzero((snap.positions[:, 2] > height) & (snap.kinds == 0))
    sim.remove_bodies(above)
    sim.step(2000)
    current = sim.current_scene()
    for scale in (1e-2, 1e-1, 1.0):
        stiff = current.scaled_stiffness(10.0)  # 10x stiffer than the last stage
        dt = DT_REFERENCE * np.sqrt(1.0 / scale)
        sim = Simulator.create("numba", stiff.replace(bodies=_at_rest(stiff.bodies)), dt=dt)
        # relax until the bed is at rest again (median bead speed), at most 0.15 s per stage
        block = int(2e-3 / dt)
        for _ in range(75):
            sim.step(block)
            snap = sim.snapshot(contacts=False)
            speed = float(np.median(np.linalg.norm(snap.velocities, axis=1)))
            if speed < REST_SPEED:
                break
        current = sim.current_scene()
        if verbose:
            print(f"  stiffness x{scale:g}: relaxed {sim.time:.3f} s, median speed {speed:.1e} m/s, "
                  f"t = {time.perf_counter() - t0:.0f} s", flush=True)
    bodies = current.bodies
    DATA.mkdir(exist_ok=True)
    path = DATA / f"{name}.npz"
    np.savez_compressed(path, positions=bodies.positions, radii=bodies.radii,
                        velocities=bodies.velocities, angular_velocities=bodies.angular_velocities,
                        kinds=bodies.kinds, materials=np.array(bodies.materials), column_diameter=column_diameter)
    if verbose:
        print(f"prepared {name}: {len(bodies) - 1} beads in {time.perf_counter() - t0:.0f} s -> {path}")
    return path


def _at_rest(bodies: Bodies) -> Bodies:
    n = len(bodies)
    return Bodies(bodies.positions, bodies.radii, bodies.materials, np.zeros((n, 3)), np.zeros((n, 3)),
                  bodies.kinds, dict(bodies.names))


def load(name: str):
    """The cached settled column as a Scene at real moduli (SPEC Table 1)."""
    path = DATA / f"{name}.npz"
    data = np.load(path)
    scene, _ = column_scene(float(data["column_diameter"]))
    n = len(data["radii"])
    names = {"intruder": int(np.flatnonzero(data["kinds"] == 1)[0])}
    bodies = Bodies(data["positions"], data["radii"], tuple(str(m) for m in data["materials"]),
                    data["velocities"], data["angular_velocities"], data["kinds"].astype(np.int8), names)
    assert len(bodies) == n
    return scene.replace(bodies=bodies)


COLUMNS = {"column_2500": (1.49, 2440), "column_25000": (1.49 * np.sqrt(10.0), 24400)}


if __name__ == "__main__":
    import sys

    for name in sys.argv[1:] or list(COLUMNS):
        dc, n = COLUMNS[name]
        prepare(name, dc, n)
