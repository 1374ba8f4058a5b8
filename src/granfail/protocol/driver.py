"""The pull-out run: fill -> settle/trim -> relax -> pull, written to a run file as it goes.

:class:`PulloutRun` drives any :class:`~granfail.simulator.Simulator` through the protocol of
SPEC section 3 (rules in :mod:`.fill`, :mod:`.relax`, :mod:`.failure` and docs/protocol.md). The
run advances in fixed blocks of steps (one fill batch, or one series sample), and every
decision is taken at a block end from a snapshot, so the result depends only on the config and
the seed. At checkpoints (every ``output.checkpoint_wall_s`` of wall time and at every phase
change) it commits the pending series rows and snapshots to the run file together with the
simulator's state, the protocol's state and the random generator's state; :meth:`resume`
continues from there to the same result, bit for bit, as an uninterrupted run (on LIGGGHTS,
whose restored run starts with a set-up phase: as the run would after a set-up there).
"""

from __future__ import annotations

import json
import math
import os
import signal
import time as _time
import tomllib
import warnings
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import config as _config
from .._paths import make_out_dir
from .. import runlock
from ..errors import ConfigError
from ..measures import (SAMPLE_FIELDS, BrokenContactWindow, contact_pairs, force_maps, packing_report,
                        sample_snapshot, stress_state)
from ..measures.maps import default_edges
from ..runfile import RunFile, RunFileWriter, dumps
from ..scene import Bodies, ExternalForce, Scene
from ..simulator import Simulator
from ..snapshot import Snapshot
from ..units import Scales
from .failure import FailureDetector
from .fill import bead_bodies, beads_above, insertion_positions
from .plan import Plan, make_plan
from .progress import PhaseProgress
from .relax import rest_check

RUN_FILE = "run.h5"
SUMMARY_FILE = "summary.json"
PHASES = ("fill", "settle", "relax", "pull", "done")
#: Extra series column: the phase code (index in PHASES) of each sample.
FIELDS = SAMPLE_FIELDS + ("phase",)
#: Name of the checkpoint kept at the start of the pull (the relaxed packing), for forks.
PULL_START = "pull_start"
#: Config sections a fork may change: they act after the packing is made.
FORK_SECTIONS = ("pull", "output")
#: Single keys outside those sections a fork may change: how the pull is integrated, not what
#: is pulled (the time step is measured against the packing's own, see docs/protocol.md).
FORK_KEYS = ("simulation.dt", "simulation.threads", "simulation.chunk_steps", "simulation.stability",
             "simulation.max_rayleigh_fraction", "simulation.tangential_cap", "simulation.limit_damping",
             "simulation.pull_dt", "simulation.skin")
#: Shortest wall time between two checkpoints taken for the interval (s).
MIN_CHECKPOINT_S = 2.0
#: Test hook: kill the process (SIGKILL) right after this many checkpoints of one process.
KILL_ENV = "GRANFAIL_KILL_AFTER_CHECKPOINT"


class PulloutRun:
    """One run of the pull-out protocol (create with :meth:`start` or :meth:`resume`).

    Attributes
    ----------
    plan : Plan
    sim : Simulator
    path : Path
        The run file.
    state : dict
        The protocol's JSON-able state (phase, counters, events).
    """

    def __init__(self, plan: Plan, sim: Simulator, writer: RunFileWriter, state: dict[str, Any],
                 rng: np.random.Generator, detector: FailureDetector | None, nb: BrokenContactWindow | None,
                 progress: bool | None) -> None:
        self.plan = plan
        self.sim = sim
        self.writer = writer
        self.path = writer.path
        self.state = state
        self.rng = rng
        self.detector = detector
        self.nb = nb
        self.progress_enabled = progress
        self._rows: list[dict[str, float]] = []
        self._snaps: list[tuple[Snapshot, dict]] = []
        self._maps: list[tuple[dict, dict]] = []
        self._bar: PhaseProgress | None = None
        self._wall0 = _time.perf_counter()
        self._wall_base = float(state.get("wall_s", 0.0))
        self._last_ckpt = self._wall0
        self._snapshot_since_ckpt = False
        self._n_ckpt = 0

    # ------------------------------------------------------------------------------ creation
    @classmethod
    def start(cls, cfg: Mapping[str, Any], out_dir: str | Path, *, backend: str | None = None,
              progress: bool | None = None, overwrite: bool = False) -> "PulloutRun":
        """Validate, plan and set up a new run in ``out_dir`` (the run file is created there).

        A folder that already holds a run file is refused unless ``overwrite`` (a long run
        is not to be lost to a repeated command; resume it instead).
        """
        if backend is not None:
            # the stored config must name the backend that ran, so that it reproduces the run
            cfg = {**cfg, "backend": backend}
        cfg = _config.validate(cfg)
        plan = make_plan(cfg, backend)
        out_dir = Path(out_dir)
        path = out_dir / RUN_FILE
        _check_out_dir(out_dir)
        # The lock first, then the test: two runs started together cannot both pass it.
        runlock.acquire(path, "granfail run")
        try:
            if path.exists() and not overwrite:
                raise ConfigError(f"{str(path)!r} already exists: resume it (granfail resume), "
                                  "choose another output folder, or overwrite it (--force)")
            return cls._start(cfg, plan, out_dir, progress)
        except BaseException:
            runlock.release(path)
            raise

    @classmethod
    def _start(cls, cfg: Mapping[str, Any], plan: Plan, out_dir: Path, progress: bool | None) -> "PulloutRun":
        rng = np.random.default_rng(np.random.SeedSequence(cfg["seed"]))
        g = plan.geometry
        r_b = 0.5 * g.bead_diameter
        carry = cfg["fill"]["mass_flow_rate"] * cfg["fill"]["batch_interval"] / plan.bead_mass
        first = insertion_positions(rng, min(int(carry), plan.n_target) or 1, existing=plan.scene.bodies.positions,
                                    existing_radii=plan.scene.bodies.radii, bead_radius=r_b,
                                    **_region(plan))
        scene = plan.scene.with_bodies(bead_bodies(first, r_b, "glass", cfg["fill"]["insert_speed"]))
        # Creating the simulator with beads in it makes its stability check cover bead contacts.
        sim = Simulator.create(plan.backend, scene, plan.options)
        if plan.hold_force > 0:
            # Held on the floor while the bed is made, as an experiment holds it while filling:
            # beads wedged under its lower half cannot ratchet it up. The pull's force replaces it.
            sim.set_external_force(ExternalForce(body="intruder", constant=(0.0, 0.0, -plan.hold_force),
                                                 rate=(0.0, 0.0, 0.0), start_time=0.0))
        state: dict[str, Any] = {"phase": "fill", "phase_start": 0.0, "time": sim.time, "step": sim.step_count,
                                 "n_inserted": len(first), "carry": carry - len(first), "rattler_since": None,
                                 "events": {"warnings": []}, "wall_s": 0.0, "next_snapshot_step": 0,
                                 "next_snapshot_force": 0.0, "next_map": 0, "n_beads": len(first)}
        writer = RunFileWriter(out_dir / RUN_FILE, cfg["output"]["compression"])
        writer.create(backend=plan.backend, config_toml=_config.to_toml(cfg), scene_toml=plan.scene.to_toml(),
                      options=plan.options.to_dict(), geometry=plan.geometry_dict(), fields=FIELDS)
        (out_dir / SUMMARY_FILE).unlink(missing_ok=True)
        run = cls(plan, sim, writer, state, rng, None, None, progress)
        run.checkpoint()
        return run

    @classmethod
    def resume(cls, path: str | Path, *, backend: str | None = None, progress: bool | None = None,
               checkpoint_wall_s: float | None = None) -> "PulloutRun":
        """Continue a run from the last checkpoint in its run file.

        ``checkpoint_wall_s`` replaces the run's checkpoint interval from here on (it changes
        when the state is saved, never the result).
        """
        runlock.acquire(path, "granfail resume")
        try:
            return cls._resume(path, backend, progress, checkpoint_wall_s)
        except BaseException:
            runlock.release(path)
            raise

    @classmethod
    def _resume(cls, path: str | Path, backend: str | None, progress: bool | None,
                checkpoint_wall_s: float | None) -> "PulloutRun":
        rf = RunFile(path)
        if rf.finished:
            raise ConfigError(f"run file {str(path)!r} holds a finished run; nothing to resume")
        cfg = _config.validate(rf.config)
        if checkpoint_wall_s is not None:
            cfg = _config.merge(cfg, {"output": {"checkpoint_wall_s": checkpoint_wall_s}})
        writer = RunFileWriter(path, cfg["output"]["compression"])
        ckpt = writer.read_checkpoint()
        # The state in the checkpoint is one backend's: a plain resume continues with it.
        written_by = str(ckpt["sim_state"].get("backend", rf.backend))
        if backend is None:
            backend = written_by
        elif backend != written_by:
            raise ConfigError(f"the last checkpoint of {str(path)!r} holds a {written_by!r} state; resume it with "
                              f"--backend {written_by} (not {backend!r})")
        plan = make_plan(cfg, backend)
        writer.truncate_to_checkpoint(ckpt)
        p = ckpt["protocol"]
        scene = scene_from_checkpoint(ckpt)
        sim = Simulator.create(plan.backend, scene, plan.options_for(p["state"]["phase"]))
        sim.restore_state(ckpt["sim_state"])
        rng = np.random.default_rng()
        rng.bit_generator.state = p["rng"]
        detector = FailureDetector.from_state(p["detector"]) if p.get("detector") else None
        nb = None
        if p.get("nb"):
            nb = BrokenContactWindow.from_state(p["nb"] | {"start_keys": ckpt["arrays"].get("nb_start_keys", []),
                                                           "broken": ckpt["arrays"].get("nb_broken", [])})
        # The simulator's state carries the pull force; setting it again would change the
        # rounding of the ramp and break the bit-for-bit continuation.
        return cls(plan, sim, writer, p["state"], rng, detector, nb, progress)

    @classmethod
    def fork(cls, source: str | Path, out_dir: str | Path, overrides: Mapping[str, Any], *,
             progress: bool | None = None, backend: str | None = None,
             zero_history: bool = False) -> "PulloutRun":
        """A new run that pulls the relaxed packing of ``source`` with changed pull/output settings.

        The new run starts from the checkpoint ``source`` kept at the start of its pull (same
        beads, contacts and contact history), so pulls at different rates or with different
        failure criteria are compared on one packing without paying for the fill again.

        Parameters
        ----------
        source : path
            A run file that reached the pull.
        out_dir : path
            Folder of the new run.
        overrides : mapping of dotted key -> value
            ``pull.*`` and ``output.*`` keys and the integration keys of :data:`FORK_KEYS`
            (``simulation.dt``: the pull is integrated with another time step; numba backend) and
            the contact-law options ``simulation.tangential_cap`` and ``simulation.limit_damping`` (the
            packing and its contact history stay; the law they obey from the pull on changes), and
            ``simulation.skin`` (the neighbour skin: no effect on a Numba pull but round-off, but
            LIGGGHTS keeps a separated pair's shear history while the pair is in its neighbour
            list, see docs/liggghts.md).
            Any other key would need a new packing and is refused.
        backend : str, optional
            Pull on another backend than the source's (the packing's positions, velocities and
            spins are handed over; the contact history cannot be, so it starts at zero).
        zero_history : bool
            Start the pull with zero contact history (shear displacements and contact ages) on
            the source's backend too: the control for a pull on another backend, which differs
            from it only by the engine.
        """
        check_fork_keys(overrides)
        if not isinstance(zero_history, bool):
            raise ConfigError(f"zero_history = {zero_history!r} must be True or False")
        rf = RunFile(source)
        if backend is not None and backend != rf.backend:
            zero_history = True
        if "pull_start" not in rf.events:
            raise ConfigError(f"{str(source)!r} has not reached the pull: it holds no relaxed packing to fork")
        cfg = _config.merge(_config.validate(rf.config), _config.nest(dict(overrides)), "fork")
        _config.check_feasible(cfg)
        plan = make_plan(cfg, backend or rf.backend)
        target = Path(out_dir) / RUN_FILE
        if target.resolve() == Path(source).resolve():
            raise ConfigError(f"the fork's output {str(target)!r} is its source; choose another folder")
        _check_out_dir(Path(out_dir))
        runlock.acquire(target, "granfail fork")
        try:
            return cls._fork(rf, cfg, plan, out_dir, progress, zero_history)
        except BaseException:
            runlock.release(target)
            raise

    @classmethod
    def _fork(cls, rf: RunFile, cfg: dict[str, Any], plan: Plan, out_dir: str | Path,
              progress: bool | None, zero_history: bool = False) -> "PulloutRun":
        source = rf.path
        ckpt = RunFileWriter(source).read_checkpoint(PULL_START)
        scene = scene_from_checkpoint(ckpt)
        if zero_history:
            # A fresh simulator from the packing (history zero, clock at 0); the ramp restarts there.
            sim = Simulator.create(plan.backend, scene.replace(external_forces=[]), plan.pull_options)
            new_clock = True
        else:
            sim = cls._restored(plan, scene, dict(ckpt["sim_state"]), rf.backend)
            new_clock = sim.options.dt != float(ckpt["sim_state"].get("dt", plan.pull_dt))
        p = ckpt["protocol"]
        state = p["state"]
        ev = state["events"]
        ev["forked_from"] = str(source)
        if zero_history:
            ev["fork_history"] = f"zeroed (pulled on {plan.backend} from a {rf.backend} packing)"
        if new_clock:  # another step, or a fresh simulator: the pull starts on its clock
            ev["pull_start"] |= {"time": sim.time, "step": sim.step_count}
            state["phase_start"], state["time"], state["step"] = sim.time, sim.time, sim.step_count
        writer = RunFileWriter(Path(out_dir) / RUN_FILE, cfg["output"]["compression"])
        writer.create(backend=plan.backend, config_toml=_config.to_toml(cfg), scene_toml=rf.attrs["scene_toml"],
                      options=plan.options.to_dict(), geometry=plan.geometry_dict(), fields=FIELDS)
        (Path(out_dir) / SUMMARY_FILE).unlink(missing_ok=True)
        rng = np.random.default_rng()
        rng.bit_generator.state = p["rng"]
        run = cls(plan, sim, writer, state, rng, None, None, progress)
        run._wall_base = 0.0
        snap = sim.snapshot(contacts=True)
        run._snaps.append((snap, {"phase": "relaxed", "F_p": 0.0}))
        # The restored state carries the source's ramp; setting the same ramp again would change
        # its rounding, so it is replaced only when the rate differs.
        run._start_pull(snap, apply_force=new_clock or cfg["pull"]["rate"] != rf.config["pull"]["rate"])
        run.checkpoint()
        return run

    @staticmethod
    def _restored(plan: Plan, scene: Scene, sim_state: dict[str, Any], source_backend: str) -> Simulator:
        """A simulator in a saved state (history included), on ``plan``'s time step of the pull."""
        sim = Simulator.create(plan.backend, scene, plan.pull_options)
        dt = plan.pull_dt
        if float(sim_state.get("dt", dt)) != dt:
            if sim_state.get("backend") != "numba":
                raise ConfigError(f"a pull with time step {dt!r} (simulation.dt / pull_dt) from a state taken with "
                                  f"{sim_state.get('dt')!r}: supported on the numba backend only "
                                  f"(this run: {source_backend!r})")
            # Same instant on the new step's clock (to within half a step); the ramp restarts there.
            sim_state["step"] = int(round(int(sim_state["step"]) * float(sim_state["dt"]) / dt))
            sim_state["dt"] = dt
        sim.restore_state(sim_state)
        return sim

    # ---------------------------------------------------------------------------------- loop
    def run(self) -> dict[str, Any]:
        """Run to the end; returns the summary (also written as summary.json)."""
        try:
            return self._run()
        finally:
            runlock.release(self.path)

    def _run(self) -> dict[str, Any]:
        handlers = {"fill": self._fill_block, "settle": self._settle_block, "relax": self._relax_block,
                    "pull": self._pull_block}
        try:
            while self.state["phase"] != "done":
                phase = self.state["phase"]
                self._open_bar(phase)
                handlers[phase]()
                self.state["time"], self.state["step"] = self.sim.time, self.sim.step_count
                changed = self.state["phase"] != phase
                if changed:
                    self._close_bar()
                if changed or self._checkpoint_due():
                    self.checkpoint()
        finally:
            self._close_bar()
        summary = self.summary()
        self.writer.commit(rows=self._take(self._rows), snapshots=self._take(self._snaps),
                           maps=self._take(self._maps), events=self.state["events"], summary=summary)
        (self.path.parent / SUMMARY_FILE).write_text(json.dumps(summary, indent=2, default=_plain) + "\n")
        return summary

    # ----------------------------------------------------------------------------- phases
    def _fill_block(self) -> None:
        plan, st, cfg = self.plan, self.state, self.plan.config["fill"]
        self.sim.step(plan.fill_block)
        st["carry"] += cfg["mass_flow_rate"] * plan.fill_block * plan.dt / plan.bead_mass
        want = min(int(st["carry"]), plan.n_target - st["n_inserted"])
        snap = self.sim.snapshot(contacts=False)
        if want > 0:
            pos = insertion_positions(self.rng, want, existing=snap.positions, existing_radii=snap.radii,
                                      bead_radius=0.5 * plan.geometry.bead_diameter, **_region(plan))
            if len(pos):
                self.sim.add_bodies(bead_bodies(pos, 0.5 * plan.geometry.bead_diameter, "glass", cfg["insert_speed"]))
                st["n_inserted"] += len(pos)
                st["carry"] -= len(pos)
        st["n_beads"] = self.sim.n_bodies - 1
        self._maybe_step_snapshot(snap)
        self._bar_update(st["n_inserted"], plan.fill_block)
        elapsed = self.sim.time - st["phase_start"]
        if st["n_inserted"] >= plan.n_target or elapsed >= cfg["max_time"]:
            if st["n_inserted"] < plan.n_target:
                self._warn(f"fill stopped at fill.max_time = {cfg['max_time']} s with {st['n_inserted']} of "
                           f"{plan.n_target} beads poured")
            st["events"]["fill"] = {"time": self.sim.time, "n_poured": st["n_inserted"], "target": plan.n_target}
            self._next_phase("settle")

    def _rest_block(self) -> tuple[Snapshot, str | None]:
        """Advance one sample block and judge rest; returns the snapshot and a status when done."""
        plan, st, cfg = self.plan, self.state, self.plan.config["relax"]
        self.sim.step(plan.sample_block)
        snap = self.sim.snapshot(contacts=True)
        rc = rest_check(snap)
        thr = plan.ke_threshold_J
        status = None
        if rc.ke_per_bead < thr:
            status = "converged"
        elif rc.ke_per_bead_no_rattlers < thr:
            if st["rattler_since"] is None:
                st["rattler_since"] = snap.time
            if snap.time - st["rattler_since"] >= cfg["rattler_wait"]:
                status = "converged_excluding_rattlers"
        else:
            st["rattler_since"] = None
        if status is None and snap.time - st["phase_start"] >= cfg["max_time"]:
            status = "not_converged"
        st["last_rest"] = {"ke_per_bead": rc.ke_per_bead, "ke_per_bead_no_rattlers": rc.ke_per_bead_no_rattlers,
                           "n_rattlers": rc.n_rattlers, "threshold_J": thr}
        self._bar_update(snap.time - st["phase_start"], plan.sample_block, ke=rc.ke_per_bead / thr)
        return snap, status

    def _settle_block(self) -> None:
        snap, status = self._rest_block()
        self._maybe_step_snapshot(snap)
        if status is None:
            return
        st = self.state
        ev = {"time": snap.time, "status": status, **st["last_rest"]}
        if status == "not_converged":
            self._warn("the poured bed did not come to rest within relax.max_time before trimming")
        removed = 0
        if self.plan.config["relax"]["trim"]:
            idx = beads_above(snap.positions, snap.kinds, self.plan.geometry.fill_height)
            if idx.size:
                self.sim.remove_bodies(idx)
                removed = int(idx.size)
        ev["n_trimmed"] = removed
        st["events"]["settle"] = ev
        st["n_beads"] = self.sim.n_bodies - 1
        self._next_phase("relax")

    def _relax_block(self) -> None:
        snap, status = self._rest_block()
        st = self.state
        self._record(snap, 0.0)
        self._maybe_step_snapshot(snap)
        if status is None:
            return
        if status == "not_converged":
            self._warn(f"the bed did not come to rest within relax.max_time: mean kinetic energy per bead "
                       f"{st['last_rest']['ke_per_bead']:.3g} J > threshold {st['last_rest']['threshold_J']:.3g} J")
        elif status == "converged_excluding_rattlers":
            self._warn(f"{st['last_rest']['n_rattlers']} rattlers kept the mean kinetic energy above the "
                       "threshold; the rest of the packing is at rest")
        g = self.plan.geometry
        pack = packing_report(snap, g.column_radius)
        scales = Scales(g.intruder_diameter, self.plan.geometry_dict()["bead_density"], pack.packing_fraction,
                        self.plan.g)
        ii = snap.index_of("intruder")
        st["events"]["relax"] = {"time": snap.time, "status": status, **st["last_rest"]}
        st["events"]["packing"] = pack.to_dict()
        st["events"]["stress_state"] = stress_state(snap, external_load=self.plan.hold_force)
        st["events"]["F0_N"] = scales.force
        steps_before = snap.step
        if self.plan.pull_dt != self.plan.dt:
            # The pull's own step (simulation.pull_dt): the same state on the new step's clock,
            # as a fork with that step would start it; steps_before keeps the count of steps
            # taken so far, which the new clock does not.
            self.sim = self._restored(self.plan, self.sim.current_scene(), dict(self.sim.save_state()),
                                      self.plan.backend)
            snap = self.sim.snapshot(contacts=True)
        st["events"]["pull_start"] = {"time": snap.time, "step": snap.step, "z0": float(snap.positions[ii, 2])}
        if steps_before != snap.step:
            st["events"]["pull_start"]["steps_before"] = steps_before
        self._snaps.append((snap, {"phase": "relaxed", "F_p": 0.0}))
        self._next_phase("pull")
        self._start_pull(snap)

    def _start_pull(self, snap: Snapshot, apply_force: bool = True) -> None:
        """Failure detector, N_b window and (if ``apply_force``) the ramp, from the relaxed ``snap``."""
        st, g = self.state, self.plan.geometry
        ii = snap.index_of("intruder")
        self.detector = FailureDetector(
            float(snap.positions[ii, 2]), self._pc("first_motion_rise") * g.intruder_diameter,
            self._pc("escape_rise") * g.intruder_diameter,
            self._pc("escape_velocity") * math.sqrt(self.plan.g * g.intruder_diameter),
            self._pc("velocity_window") * self.plan.time_unit)
        self.nb = BrokenContactWindow(self.plan.config["output"]["nb_window"] * self.plan.time_unit)
        self.nb.feed(snap.time, contact_pairs(snap))
        self.detector.update(snap.time, 0.0, float(snap.positions[ii, 2]))
        st["next_snapshot_force"] = self._oc("snapshot_every_force") * st["events"]["F0_N"]
        if apply_force:
            self._apply_pull_force()

    def _pull_block(self) -> None:
        """One sample block of the pull: step, then each job of a sample in turn."""
        self.sim.step(self.plan.pull_sample_block)
        snap = self.sim.snapshot(contacts=True)
        fp = self.pull_force(snap.time)
        z = float(snap.positions[snap.index_of("intruder"), 2])
        self._pull_events(snap, fp, z)
        self._record(snap, fp)
        self._pull_snapshot(snap, fp)
        self._pull_maps(snap, fp)
        self._pull_progress(fp, z)
        self._pull_end(snap, fp, z)

    def _pull_events(self, snap: Snapshot, fp: float, z: float) -> None:
        """Failure events (first motion, escape) from the detector; on escape with
        ``pull.after_escape = "hold"`` the ramp stops."""
        ev = self.state["events"]
        for name in self.detector.update(snap.time, fp, z):
            ev[name] = getattr(self.detector, name) | {"step": snap.step}
            if name == "escape" and self._pc("after_escape") == "hold":
                # Failure is recorded; the ramp stops so the intruder leaves the bed under the
                # force that broke it (a growing force would load softened beads far beyond
                # what the packing ever carried, and blow up).
                ev["hold"] = {"time": snap.time, "step": snap.step, "F_p": fp}
                self.sim.set_external_force(ExternalForce(
                    body="intruder", constant=(0.0, 0.0, self.plan.intruder_mass * self.plan.g + fp),
                    rate=(0.0, 0.0, 0.0), start_time=snap.time))

    def _pull_snapshot(self, snap: Snapshot, fp: float) -> None:
        """Keep the snapshot when the pull force passed the next multiple of
        ``output.snapshot_every_force`` F_0 (else when a step-interval snapshot is due)."""
        st = self.state
        every = self._oc("snapshot_every_force") * st["events"]["F0_N"]
        if every > 0 and fp >= st["next_snapshot_force"]:
            self._snaps.append((snap, {"phase": "pull", "F_p": fp}))
            self._snapshot_since_ckpt = True
            st["next_snapshot_force"] = (math.floor(fp / every) + 1) * every
        else:
            self._maybe_step_snapshot(snap)

    def _pull_maps(self, snap: Snapshot, fp: float) -> None:
        """The (r, z) force maps at the pull forces of ``output.map_forces`` (in F_0) passed."""
        st, g = self.state, self.plan.geometry
        ev = st["events"]
        forces = self._oc("map_forces")
        while st["next_map"] < len(forces) and fp >= forces[st["next_map"]] * ev["F0_N"]:
            edges = default_edges(g.column_radius, max(ev["packing"]["bed_height"], g.fill_height),
                                  g.intruder_diameter, self._oc("map_cell"))
            maps = force_maps(snap, *edges, g.intruder_diameter).as_dict()
            self._maps.append((maps, {"F_p": fp, "F_p_target_F0": float(forces[st["next_map"]]),
                                      "time": snap.time, "step": snap.step}))
            st["next_map"] += 1

    def _pull_progress(self, fp: float, z: float) -> None:
        """The progress bar: the pull force in F_0 until escape, then the rise in D_i."""
        plan = self.plan
        rise_di = (z - self.detector.z0) / plan.geometry.intruder_diameter
        if self._bar is not None and self._bar.phase == "pull" and self.detector.escape is not None:
            self._close_bar()
            self._open_bar("pull")
        if self.detector.escape is None:
            self._bar_update(fp / self.state["events"]["F0_N"], plan.pull_sample_block, rise_Di=rise_di)
        else:
            self._bar_update(rise_di, plan.pull_sample_block)

    def _pull_end(self, snap: Snapshot, fp: float, z: float) -> None:
        """End the pull when the intruder is out, stuck after escape, or the force cap is reached."""
        plan, ev = self.plan, self.state["events"]
        bottom = z - 0.5 * plan.geometry.intruder_diameter
        out = bottom > ev["packing"]["bed_height"] + self._pc("out_height") * plan.geometry.intruder_diameter
        out_rise = self._pc("out_rise") * plan.geometry.intruder_diameter
        # A cheaper end for runs that cannot afford the whole way out: escaped and risen enough.
        out = out or (out_rise > 0 and self.detector.escape is not None and z - self.detector.z0 >= out_rise)
        hold = ev.get("hold")
        stuck = hold is not None and snap.time - hold["time"] >= self._pc("max_hold_time") * plan.time_unit
        if out or stuck or fp >= self._pc("max_force") * ev["F0_N"]:
            ev["end"] = {"time": snap.time, "step": snap.step, "F_p": fp, "z": z,
                         "status": "escaped" if (out and self.detector.escape) else
                         ("out_without_escape_signal" if out else
                          ("stuck_after_escape" if stuck else "max_force_reached"))}
            if stuck and not out:
                self._warn(f"the intruder did not leave the bed within pull.max_hold_time = "
                           f"{self._pc('max_hold_time')} time units under the held escape force")
            elif not out:
                self._warn(f"pull stopped at pull.max_force = {self._pc('max_force')} F_0 before the intruder "
                           "left the bed")
            self._snaps.append((snap, {"phase": "end", "F_p": fp}))
            self._next_phase("done")

    # ---------------------------------------------------------------------------- helpers
    def _rise(self) -> float:
        """The intruder's rise since the start of the pull (m)."""
        snap = self.sim.snapshot(contacts=False)
        return float(snap.positions[snap.index_of("intruder"), 2]) - self.state["events"]["pull_start"]["z0"]

    def _rise_to_out(self) -> float:
        """Rise (m) from the start of the pull at which the intruder counts as out (after escape)."""
        g, ev = self.plan.geometry, self.state["events"]
        z_out = ev["packing"]["bed_height"] + (self._pc("out_height") + 0.5) * g.intruder_diameter
        rise = z_out - ev["pull_start"]["z0"]
        out_rise = self._pc("out_rise") * g.intruder_diameter
        return min(rise, out_rise) if out_rise > 0 else rise

    def pull_force(self, time: float) -> float:
        """``F_p = r (t - t_0)`` at ``time`` (0 before the pull), held after escape if so configured."""
        ev = self.state["events"]
        t0 = ev.get("pull_start", {}).get("time")
        if t0 is None:
            return 0.0
        hold = ev.get("hold")
        if hold is not None and time >= hold["time"]:
            return hold["F_p"]
        return self._pc("rate") * max(time - t0, 0.0)

    def _apply_pull_force(self) -> None:
        t0 = self.state["events"]["pull_start"]["time"]
        self.sim.set_external_force(ExternalForce(
            body="intruder", constant=(0.0, 0.0, self.plan.intruder_mass * self.plan.g),
            rate=(0.0, 0.0, self._pc("rate")), start_time=t0))

    def _pc(self, key: str) -> Any:
        return self.plan.config["pull"][key]

    def _oc(self, key: str) -> Any:
        return self.plan.config["output"][key]

    def _record(self, snap: Snapshot, fp: float) -> None:
        broken = float("nan")
        if self.nb is not None and self.state["phase"] == "pull":
            self.nb.feed(snap.time, contact_pairs(snap))
            broken = self.nb.last
        row = sample_snapshot(snap, fp, broken=broken)
        row["phase"] = float(PHASES.index(self.state["phase"]))
        self._rows.append(row)

    def _maybe_step_snapshot(self, snap: Snapshot) -> None:
        k = self._oc("snapshot_every_steps")
        if k and snap.step >= self.state["next_snapshot_step"]:
            if not len(snap.contacts) and self.state["phase"] == "fill":
                snap = self.sim.snapshot(contacts=True)
            self._snaps.append((snap, {"phase": self.state["phase"], "F_p": self.pull_force(snap.time)}))
            self.state["next_snapshot_step"] = (snap.step // k + 1) * k

    def _next_phase(self, phase: str) -> None:
        self.state["phase"] = phase
        self.state["phase_start"] = self.sim.time
        self.state["rattler_since"] = None
        self.state["events"].setdefault("phase_starts", {})[phase] = {"time": self.sim.time,
                                                                      "step": self.sim.step_count}

    def _warn(self, message: str) -> None:
        self.state["events"]["warnings"].append(message)
        warnings.warn(message, RuntimeWarning, stacklevel=3)

    @staticmethod
    def _take(items: list) -> list:
        out = list(items)
        items.clear()
        return out

    def _open_bar(self, phase: str) -> None:
        if self._bar is not None:
            return
        st = self.state
        if phase == "fill":
            self._bar = PhaseProgress("fill", self.plan.n_target, "beads", self.progress_enabled, st["n_inserted"])
        elif phase in ("settle", "relax"):
            # Settling and relaxing end when the bed is at rest, at most after relax.max_time.
            self._bar = PhaseProgress(phase, self.plan.config["relax"]["max_time"], "s", self.progress_enabled,
                                      self.sim.time - st["phase_start"], bound=True)
        elif "escape" not in st["events"]:
            # The failure force is what the run measures, so it is not known ahead: the bar runs
            # to the cap pull.max_force and its ETA is an upper bound.
            f0 = st["events"]["F0_N"]
            self._bar = PhaseProgress("pull", self._pc("max_force"), "F0", self.progress_enabled,
                                      self.pull_force(self.sim.time) / f0, bound=True)
        else:
            # After escape the end is a known rise (out of the bed), reached at the intruder's pace.
            self._bar = PhaseProgress("escape", self._rise_to_out() / self.plan.geometry.intruder_diameter,
                                      "D_i rise", self.progress_enabled, self._rise() / self.plan.geometry.intruder_diameter)

    def _bar_update(self, value: float, steps: int, **postfix: Any) -> None:
        if self._bar is not None:
            self._bar.update(value, steps, t=f"{self.sim.time:.4g}s",
                             F_p=f"{self.pull_force(self.sim.time):.3g}N", **postfix)

    def _close_bar(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _checkpoint_due(self) -> bool:
        """At every pull snapshot, and at an interval that grows with this process's age.

        The interval is a quarter of the wall time this process has run (at least
        :data:`MIN_CHECKPOINT_S`, at most ``output.checkpoint_wall_s``): a process that is killed
        soon after it started has still checkpointed, so a run resumed again and again always
        moves forward, and a long quiet run writes rarely.
        """
        if self._snapshot_since_ckpt:
            return True
        now = _time.perf_counter()
        interval = min(self.plan.config["output"]["checkpoint_wall_s"],
                       max(MIN_CHECKPOINT_S, 0.25 * (now - self._wall0)))
        return now - self._last_ckpt >= interval

    def wall_seconds(self) -> float:
        return self._wall_base + (_time.perf_counter() - self._wall0)

    # ------------------------------------------------------------------------- checkpoint
    def checkpoint(self) -> None:
        """Commit pending rows/snapshots with the full state (simulator, protocol, RNG)."""
        self.state["wall_s"] = self.wall_seconds()
        protocol = {"state": self.state, "rng": self.rng.bit_generator.state, "phase": self.state["phase"],
                    "time": self.sim.time, "step": self.sim.step_count,
                    "detector": self.detector.state() if self.detector else None, "nb": None}
        arrays: dict[str, Any] = {}
        if self.nb is not None:
            s = self.nb.state()
            protocol["nb"] = {k: s[k] for k in ("window", "start_time", "last")}
            arrays = {"nb_start_keys": s["start_keys"], "nb_broken": s["broken"]}
        frame, bodies = scene_to_checkpoint(self.sim.current_scene())
        arrays["bodies"] = bodies
        # JSON round trip now, so a state that cannot be stored fails here and not on resume.
        protocol = json.loads(dumps(protocol))
        self.writer.commit(rows=self._take(self._rows), snapshots=self._take(self._snaps),
                           maps=self._take(self._maps), events=self.state["events"],
                           checkpoint={"sim_state": self.sim.save_state(), "protocol": protocol, "arrays": arrays,
                                       "scene_toml": frame},
                           keep_as=PULL_START if self.state["phase"] == "pull" else None)
        self._last_ckpt = _time.perf_counter()
        self._snapshot_since_ckpt = False
        self._n_ckpt += 1
        kill_after = os.environ.get(KILL_ENV)
        if kill_after and self._n_ckpt >= int(kill_after):
            os.kill(os.getpid(), signal.SIGKILL)

    # ---------------------------------------------------------------------------- summary
    def summary(self) -> dict[str, Any]:
        """The run's results (forces in F_0 and in N, geometry in D_i)."""
        ev = self.state["events"]
        f0 = ev.get("F0_N", float("nan"))
        g = self.plan.geometry
        fm, es = ev.get("first_motion"), ev.get("escape")
        pack = ev.get("packing", {})
        return {
            "F_pf_first_motion": fm["F_p"] / f0 if fm else None,
            "F_pf_escape": es["F_p"] / f0 if es else None,
            "F_pf_first_motion_N": fm["F_p"] if fm else None,
            "F_pf_escape_N": es["F_p"] if es else None,
            "F0_N": f0,
            "packing_fraction": pack.get("packing_fraction"),
            "bulk_packing_fraction": pack.get("bulk_packing_fraction"),
            "bed_height_Di": pack.get("bed_height", float("nan")) / g.intruder_diameter,
            "n_beads": pack.get("n_beads", self.state["n_beads"]),
            "n_trimmed": ev.get("settle", {}).get("n_trimmed"),
            "relax_status": ev.get("relax", {}).get("status"),
            "stress_state_N": ev.get("stress_state"),
            "status": ev.get("end", {}).get("status"),
            # steps taken (a pull with its own step counts on another clock from its start)
            "steps": int(self.sim.step_count - ev.get("pull_start", {}).get("step", 0)
                         + ev.get("pull_start", {}).get("steps_before", ev.get("pull_start", {}).get("step", 0))),
            "simulated_time_s": float(self.sim.time),
            "wall_s": self.wall_seconds(),
            "backend": self.plan.backend,
            "seed": self.plan.config["seed"],
            "dt": self.plan.dt,
            "pull_dt": self.plan.pull_dt,
            "pull_rate_N_per_s": self._pc("rate"),
            "time_unit_s": self.plan.time_unit,
            "stability": self.plan.extra,
            "options": self.plan.options.to_dict(),
            "config": self.plan.config,
            "warnings": ev.get("warnings", []),
            "run_file": str(self.path),
        }


def _check_out_dir(out_dir: Path) -> None:
    """Refuse an output folder that cannot hold a run file, before anything is written."""
    target = out_dir / RUN_FILE
    if target.exists() and not target.is_file():
        raise ConfigError(f"{str(target)!r} exists and is not a file; choose another output folder")
    make_out_dir(out_dir)


def check_fork_keys(overrides: Mapping[str, Any]) -> None:
    """Refuse (ConfigError) a key a fork cannot change: it would need a new packing."""
    for key in overrides:
        _config.get(_config.defaults(), key)  # an unknown key is named as such
        if key.partition(".")[0] not in FORK_SECTIONS and key not in FORK_KEYS:
            raise ConfigError(f"a fork cannot change {key!r}: it reuses the source's packing, so only "
                              f"{', '.join(s + '.*' for s in FORK_SECTIONS)} and {', '.join(FORK_KEYS)} may "
                              "change (start a new run for the others)")


def scene_to_checkpoint(scene: Scene) -> tuple[str, dict[str, Any]]:
    """The scene as TOML without its bodies, plus the bodies as arrays (TOML of thousands of
    bodies is slow to write; arrays are fast and exact)."""
    b = scene.bodies
    names = sorted(set(b.materials))
    # The frame keeps one body: a scene without bodies does not validate at present.
    one = Bodies(b.positions[:1], b.radii[:1], b.materials[:1], b.velocities[:1], b.angular_velocities[:1],
                 b.kinds[:1], {})
    frame = scene.replace(bodies=one, external_forces=()).to_dict()
    frame["external_forces"] = scene.to_dict()["external_forces"] if scene.external_forces else []
    import tomli_w

    bodies = {"positions": b.positions, "radii": b.radii, "velocities": b.velocities,
              "angular_velocities": b.angular_velocities, "kinds": b.kinds,
              "material_index": np.array([names.index(m) for m in b.materials], np.int32),
              "material_names": names, "names": dict(b.names)}
    return tomli_w.dumps(frame), bodies


def scene_from_checkpoint(ckpt: Mapping[str, Any]) -> Scene:
    """Inverse of :func:`scene_to_checkpoint` (reads a checkpoint from :meth:`RunFileWriter.read_checkpoint`)."""
    frame = tomllib.loads(ckpt["scene_toml"])
    forces = frame.pop("external_forces", [])
    base = Scene.from_dict(frame)
    a = ckpt["arrays"]["bodies"]
    mats = tuple(a["material_names"][int(k)] for k in a["material_index"])
    bodies = Bodies(np.asarray(a["positions"], float), np.asarray(a["radii"], float), mats,
                    np.asarray(a["velocities"], float), np.asarray(a["angular_velocities"], float),
                    np.asarray(a["kinds"], np.int8), {str(k): int(v) for k, v in dict(a["names"]).items()})
    return base.replace(bodies=bodies, external_forces=[ExternalForce(**f) for f in forces])


def _region(plan: Plan) -> dict[str, float]:
    g, f = plan.geometry, plan.config["fill"]
    r_b = 0.5 * g.bead_diameter
    z_low = g.fill_height + f["insert_gap"] * g.intruder_diameter + r_b
    return {"region_radius": g.column_radius - r_b * 1.001, "z_low": z_low,
            "z_high": max(z_low, z_low + f["insert_height"] * g.intruder_diameter - 2 * r_b)}


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(type(obj).__name__)


def run(cfg: Mapping[str, Any], out_dir: str | Path, *, backend: str | None = None,
        progress: bool | None = None, overwrite: bool = False) -> dict[str, Any]:
    """Start a run in ``out_dir`` and carry it to the end; returns the summary."""
    return PulloutRun.start(cfg, out_dir, backend=backend, progress=progress, overwrite=overwrite).run()


def fork(source: str | Path, out_dir: str | Path, overrides: Mapping[str, Any], *,
         progress: bool | None = None, backend: str | None = None, zero_history: bool = False) -> dict[str, Any]:
    """Pull the relaxed packing of ``source`` again with changed settings (see :meth:`PulloutRun.fork`)."""
    return PulloutRun.fork(source, out_dir, overrides, progress=progress, backend=backend,
                           zero_history=zero_history).run()


def resume(path: str | Path, *, backend: str | None = None, progress: bool | None = None,
           checkpoint_wall_s: float | None = None) -> dict[str, Any]:
    """Resume the run file at ``path`` from its last checkpoint; returns the summary."""
    return PulloutRun.resume(path, backend=backend, progress=progress, checkpoint_wall_s=checkpoint_wall_s).run()
