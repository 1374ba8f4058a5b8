"""From a validated config to everything the protocol needs, in SI, checked before any work.

:func:`make_plan` builds the empty column scene, the simulator options and the derived step
counts, and checks the time step against the scene *with beads in it* (the stability of the
bead-bead contact is what limits the step), so that a bad time step is reported before a run
file is created or a step is taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .. import scenes
from ..errors import ConfigError, StabilityError
from ..scene import Scene
from ..simulator import SimulatorOptions, get_backend, stability_report
from ..units import time_unit
from .fill import bead_bodies, target_count


@dataclass(frozen=True)
class Plan:
    """A run's fixed inputs in SI (derived from its config)."""

    config: Mapping[str, Any]
    backend: str
    scene: Scene
    geometry: scenes.ColumnGeometry
    options: SimulatorOptions
    n_target: int
    bead_mass: float
    intruder_mass: float
    time_unit: float
    fill_block: int
    sample_block: int
    impact_velocity: float
    #: Options and sampling of the pull phase (``simulation.pull_dt``; the same as above if unset).
    pull_options: SimulatorOptions
    pull_sample_block: int
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def dt(self) -> float:
        return self.options.dt

    @property
    def pull_dt(self) -> float:
        """Time step of the pull phase."""
        return self.pull_options.dt

    def options_for(self, phase: str) -> SimulatorOptions:
        """The simulator options of a phase (the pull and what follows it may use ``pull_dt``)."""
        return self.pull_options if phase in ("pull", "done") else self.options

    @property
    def g(self) -> float:
        return float(np.linalg.norm(self.scene.gravity))

    @property
    def hold_force(self) -> float:
        """Downward force (N) holding the intruder on the floor until the pull (``fill.hold_intruder``)."""
        return float(self.config["fill"]["hold_intruder"]) * self.intruder_mass * self.g

    @property
    def ke_threshold_J(self) -> float:
        """Relaxation threshold on the mean kinetic energy per bead, in J."""
        return self.config["relax"]["ke_threshold"] * self.bead_mass * self.g * self.geometry.bead_diameter

    def geometry_dict(self) -> dict[str, float]:
        g = self.geometry
        return {"column_diameter": g.column_diameter, "fill_height": g.fill_height,
                "bead_diameter": g.bead_diameter, "intruder_diameter": g.intruder_diameter,
                "intruder_mass": self.intruder_mass, "bead_mass": self.bead_mass,
                "bead_density": scenes.BEAD_DENSITY, "g": self.g}


def _check_blocks(cfg: Mapping[str, Any], dt: float, tu: float) -> None:
    """Derived step counts within sane bounds, each error naming the key that makes it."""
    from ..config import MAX_PACKING_FRACTION, MAX_PLANNED_STEPS

    fill, out, pull = cfg["fill"], cfg["output"], cfg["pull"]
    if fill["batch_interval"] < dt:
        raise ConfigError(f"fill.batch_interval = {fill['batch_interval']!r} s is shorter than one time step "
                          f"(dt = {dt:.3g} s)")
    if fill["batch_interval"] > fill["max_time"]:
        raise ConfigError(f"fill.batch_interval = {fill['batch_interval']!r} s is longer than fill.max_time = "
                          f"{fill['max_time']!r} s: no second batch would ever be poured")
    if out["sample_interval"] * tu < dt:
        raise ConfigError(f"output.sample_interval = {out['sample_interval']!r} time units ({out['sample_interval'] * tu:.3g}"
                          f" s) is shorter than one time step (dt = {dt:.3g} s)")
    # Time to reach pull.max_force, with F_0 at the densest packing (an upper bound on F_0).
    d_i = scenes.INTRUDER_DIAMETER
    f0 = scenes.BEAD_DENSITY * MAX_PACKING_FRACTION * 9.81 * math.pi * d_i ** 3 / 4.0
    steps = pull["max_force"] * f0 / pull["rate"] / dt
    if steps > MAX_PLANNED_STEPS:
        raise ConfigError(f"pull.rate = {pull['rate']!r} N/s would take up to {steps:.2g} steps (dt = {dt:.3g} s) to "
                          f"reach pull.max_force = {pull['max_force']!r} F_0; at most {MAX_PLANNED_STEPS:.0e} steps: "
                          "raise pull.rate or lower pull.max_force")


def _pull_options(cfg: Mapping[str, Any], backend: str, probe: Scene, options: SimulatorOptions,
                  tu: float) -> SimulatorOptions:
    """Options of the pull phase (``simulation.pull_dt``; ``options`` when it is unset).

    The Rayleigh criterion is the run's. The contact-time criterion is not applied: it sizes the
    step for the pour's impacts (2-3 m/s), and the pull has none; its contacts load and unload
    over many contact durations. Measured on the reference column at full stiffness
    (``benchmarks/fidelity.py``, group "dt"): pulls at 1e-6 and 2e-6 s (0.14 and 0.28 of the
    Rayleigh step) move F_pf within the spread that any perturbation of a pull gives.
    """
    pull_dt = cfg["simulation"]["pull_dt"]
    if pull_dt is None or float(pull_dt) == options.dt:
        return options
    pull_dt = float(pull_dt)
    if backend != "numba":
        raise ConfigError(f"simulation.pull_dt = {pull_dt!r}: a pull with its own time step is supported on the numba "
                          f"backend only (this run: {backend!r}); leave it unset")
    pull = options.replace(dt=pull_dt, min_steps_per_contact=0.0)
    problems = stability_report(probe, pull).problems(pull)
    if problems and pull.stability == "error":
        raise StabilityError("simulation.pull_dt above the stable limit of the pull: " + "; ".join(problems) +
                             " (lower simulation.pull_dt, or set simulation.stability = 'warn')")
    _check_blocks(cfg, pull_dt, tu)
    return pull


def make_plan(cfg: Mapping[str, Any], backend: str | None = None) -> Plan:
    """Derive the :class:`Plan` of a validated config; raises ConfigError/StabilityError early."""
    backend = backend or cfg["backend"]
    get_backend(backend)  # an unknown or unusable backend is reported now, not after the setup
    sc = cfg["scene"]
    friction: Any = sc["friction"]
    overrides = {k: sc[f"mu_{k}"] for k in ("intruder_bead", "bead_bead", "bead_side") if sc[f"mu_{k}"] is not None}
    if overrides:
        friction = dict(scenes.FRICTION_SETS[sc["friction"]]) | overrides
    scene, geom = scenes.pullout_column(column_diameter=sc["column_diameter"], fill_height=sc["fill_height"],
                                        bead_diameter=sc["bead_diameter"] / scenes.INTRUDER_DIAMETER,
                                        friction=friction, youngs_scale=sc["youngs_scale"])
    sim = cfg["simulation"]
    dt = sim["dt"]
    if dt == "auto":
        # The Rayleigh step scales as 1/sqrt(Y): softening by s allows a step 1/sqrt(s) longer.
        dt = sim["dt_reference"] / math.sqrt(sc["youngs_scale"])
    fill = cfg["fill"]
    g = float(np.linalg.norm(scene.gravity))
    top = geom.fill_height + (fill["insert_gap"] + fill["insert_height"]) * geom.intruder_diameter
    # Fastest expected impact: a bead thrown down at insert_speed, falling from the top of the
    # insertion region to the floor; 20 % margin for rebounds.
    impact = 1.2 * math.sqrt(fill["insert_speed"] ** 2 + 2.0 * g * top)
    skin = None if sim["skin"] == "auto" else sim["skin"] * geom.bead_diameter
    options = SimulatorOptions(dt=float(dt), skin=skin, threads=sim["threads"] or None,
                               stability=sim["stability"], max_rayleigh_fraction=sim["max_rayleigh_fraction"],
                               impact_velocity=impact, chunk_steps=sim["chunk_steps"],
                               tangential_cap=sim["tangential_cap"], limit_damping=sim["limit_damping"])
    r_b = 0.5 * geom.bead_diameter
    n_target = fill["n_beads"] or target_count(geom.column_radius, geom.fill_height, r_b,
                                               0.5 * geom.intruder_diameter, fill["pour_fraction"])
    if n_target < 1:
        raise ConfigError(f"the fill would pour {n_target} beads; raise fill.n_beads or fill.pour_fraction")
    # Check the time step on the scene with one bead in it: bead-bead contacts set the limit.
    probe = scene.with_bodies(bead_bodies(np.array([[0.0, 0.0, geom.fill_height + r_b]]), r_b, "glass", 0.0))
    report = stability_report(probe, options)
    problems = report.problems(options)
    if problems and options.stability == "error":
        origin = (f"simulation.dt = 'auto' = simulation.dt_reference / sqrt(scene.youngs_scale) = "
                  f"{sim['dt_reference']:g} / sqrt({sc['youngs_scale']:g}): lower simulation.dt_reference, raise "
                  "scene.youngs_scale, give simulation.dt" if sim["dt"] == "auto" else "lower simulation.dt")
        raise StabilityError("time step above the stable limit: " + "; ".join(problems) +
                             f" ({origin}, or set simulation.stability = 'warn')")
    tu = time_unit(geom.intruder_diameter, g)
    _check_blocks(cfg, float(dt), tu)
    fill_block = max(1, int(round(fill["batch_interval"] / dt)))
    pull_options = _pull_options(cfg, backend, probe, options, tu)
    sample_block, pull_sample_block = (max(1, int(round(cfg["output"]["sample_interval"] * tu / step)))
                                       for step in (float(dt), pull_options.dt))
    bead_mass = scenes.BEAD_DENSITY * math.pi / 6.0 * geom.bead_diameter ** 3
    return Plan(config=cfg, backend=backend, scene=scene, geometry=geom, options=options, n_target=int(n_target),
                bead_mass=bead_mass, intruder_mass=scene.body_mass("intruder"), time_unit=tu,
                fill_block=fill_block, sample_block=sample_block, impact_velocity=impact,
                pull_options=pull_options, pull_sample_block=pull_sample_block,
                extra={"rayleigh_time_step": report.rayleigh_time_step, "rayleigh_fraction": report.rayleigh_fraction,
                       "hertz_contact_time": report.hertz_contact_time, "steps_per_contact": report.steps_per_contact})
