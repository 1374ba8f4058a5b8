"""The LIGGGHTS backend: :class:`LiggghtsSimulator`.

Shape: write input, execute, read results. The scene becomes LIGGGHTS commands (:mod:`.script`),
which a persistent LIGGGHTS process executes (:mod:`.process`); snapshots are dumps written on
demand and read back by header names (:mod:`.dumps`, :mod:`.frames`).

Run boundaries: every LIGGGHTS ``run`` with its set-up phase recomputes the forces at the current
(full-step) velocities, and the first half-kick of the run then uses them; with frictionless or
sliding contacts that set-up force is not even Coulomb-capped. So consecutive ``step`` calls use
``run n pre no post no`` (no set-up: the same trajectory as one long run), and a set-up is done
only after something changed the system (bodies added or removed, a new force fix, a restart).
Snapshots are written by permanent dumps fired with ``run 0 pre no post no`` (no set-up either).

Clock: ``time = t0 + (step - step0) * dt``, the same formula the external-force ramps use inside
LIGGGHTS. Body order: granfail index order is LIGGGHTS atom-id order (new bodies get higher ids,
removals keep the order), so indices and ids map one to one.
"""

from __future__ import annotations

import dataclasses
import itertools
import shutil
import tempfile
import warnings
import weakref
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ...errors import ConfigError
from ...scene import Bodies, ExternalForce, Scene
from ...simulator import Simulator, SimulatorOptions, body_indices
from ...snapshot import Snapshot
from . import frames as fr
from . import script
from . import state as state_mod
from .config import LiggghtsConfig
from .dumps import DumpFrame, read_dump
from .errors import LiggghtsError
from .process import LiggghtsProcess
from .render import integer, line

_TRAJ_DUMP = "gf_traj"
_SNAP_ATOMS = "gf_snap_a"
_SNAP_PAIRS = "gf_snap_p"
#: 'every' of the on-demand dumps between snapshots (LIGGGHTS takes a 32-bit int).
_NEVER = 2_000_000_000
#: Named bodies that get a (zero) force fix on insertion.
_PREPARED_FORCES = 16


class LiggghtsSimulator(Simulator):
    """A scene simulated by LIGGGHTS 3.8 (``pair_style gran model hertz tangential history``).

    Parameters
    ----------
    scene : Scene
    options : SimulatorOptions
        ``threads`` is the number of MPI ranks unless ``config.ranks`` says otherwise.
    config : LiggghtsConfig, optional
        Binary, MPI launcher, working directory; default :meth:`LiggghtsConfig.from_env`.

    Notes
    -----
    Walls are LIGGGHTS primitive walls (axis-aligned planes, z cylinders) with ``store_force``;
    see ``docs/liggghts.md`` for the atom-type mapping and what is and is not exchanged with
    other backends.
    """

    backend_name = "liggghts"

    def __init__(self, scene: Scene, options: SimulatorOptions, *,
                 config: LiggghtsConfig | Mapping[str, Any] | None = None) -> None:
        super().__init__(scene, options)
        if isinstance(config, Mapping):
            allowed = {f.name for f in dataclasses.fields(LiggghtsConfig)}
            unknown = sorted(set(config) - allowed)
            if unknown:
                raise ConfigError(f"unknown LIGGGHTS option {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")
            config = dataclasses.replace(LiggghtsConfig.from_env(), **config)
        self.config = LiggghtsConfig.from_env() if config is None else config
        if not isinstance(self.config, LiggghtsConfig):
            raise ConfigError(f"config must be a LiggghtsConfig, got {type(self.config).__name__}")
        _refuse_contact_law_options(options)  # before any work
        self.ranks = self.config.ranks or options.threads or 1
        self._argv = self.config.command(self.ranks)  # a missing binary fails here, before any work
        for wall in scene.walls:
            script.wall_fix(wall, script.material_types(scene))  # unsupported walls fail before starting
        # Materials, pairs, walls and gravity; its bodies are never used (the tables below are).
        self._template = scene
        radii = scene.bodies.radii
        self._skin = options.skin if options.skin is not None else (
            0.2 * float(radii.min()) if len(radii) else 1e-4)
        self._counter = itertools.count(1)
        self._process: LiggghtsProcess | None = None
        self.workdir = Path(tempfile.mkdtemp(prefix="granfail-liggghts-", dir=self.config.workdir))
        self._finalizer = weakref.finalize(self, _cleanup, [None], self.workdir, self.config.keep_workdir)
        self._start_fresh(scene.bodies, scene.external_forces, time=0.0, step=0)

    # ------------------------------------------------------------------------ process set-up
    def _new_process(self) -> LiggghtsProcess:
        if self._process is not None:
            self._process.close()
        self._traj_file = f"traj_{next(self._counter)}.atoms"
        self._process = LiggghtsProcess(self._argv, self.workdir, self.config.timeout,
                                        on_failure=_weak_call(self.trajectory))
        self._finalizer.detach()
        self._finalizer = weakref.finalize(self, _cleanup, [self._process], self.workdir, self.config.keep_workdir)
        return self._process

    def _reset_tables(self, time: float, step: int) -> None:
        self._ids = np.zeros(0, np.int64)
        self._kinds = np.zeros(0, np.int8)
        self._materials: tuple[str, ...] = ()
        self._radii = np.zeros(0)
        self._names: dict[str, int] = {}
        self._forces: dict[str, ExternalForce] = {}   # every force fix in LIGGGHTS
        self._user_forces: set[str] = set()             # the ones set through the API
        self._t0, self._step0, self._step = float(time), int(step), int(step)
        # Every id ever used -> (kind, material), to read trajectory frames of earlier times.
        self._id_info: dict[int, tuple[int, str]] = {}
        self._id_names: dict[str, int] = {}
        # True until a run with a set-up phase has followed the last change of the system.
        self._needs_setup = True
        # Dump frames already read at the current step and state: dump name -> frame.
        self._frames: dict[str, DumpFrame] = {}

    def _start_fresh(self, bodies: Bodies, forces: tuple[ExternalForce, ...] | list[ExternalForce],
                     time: float, step: int) -> None:
        self._reset_tables(time, step)
        lo, hi = script.box_for(self._template, bodies, self._skin)
        proc = self._new_process()
        cmds = script.header() + script.create_box(lo, hi, len(self._template.materials))
        cmds += self._physics_commands()
        if step:
            # After the contact compute: LIGGGHTS wants that defined at the step it was created.
            cmds.append(line("reset_timestep", integer(step, "step")))
        proc.execute(cmds)
        self._insert(bodies)
        for f in forces:
            self.set_external_force(f)

    def _physics_commands(self) -> list[str]:
        cmds = script.physics(self._template, self.options.dt, self._skin) + [fr.pair_compute_command()]
        # Snapshot dumps, one file per step ('*'), fired on demand by lowering 'every' to the
        # current step (see _dump_now); defined before any run so that LIGGGHTS initialises them.
        cmds += fr.atom_dump_commands(_SNAP_ATOMS, _NEVER, "snap_atoms.*", self._template)
        cmds += fr.pair_dump_commands(_SNAP_PAIRS, "snap_pairs.*", every=_NEVER)
        if self.config.dump_every is not None:
            cmds += fr.atom_dump_commands(_TRAJ_DUMP, self.config.dump_every, self._traj_file, self._template)
        return cmds

    @property
    def process(self) -> LiggghtsProcess:
        """The running LIGGGHTS process (raises once the simulator is closed)."""
        if self._process is None:
            raise LiggghtsError("this LIGGGHTS simulator is closed")
        return self._process

    # ------------------------------------------------------------------------------- running
    @property
    def time(self) -> float:
        return self._t0 + (self._step - self._step0) * self.options.dt

    @property
    def step_count(self) -> int:
        return self._step

    @property
    def n_bodies(self) -> int:
        return len(self._ids)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps with one LIGGGHTS ``run n``."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"step count n = {n!r} must be a non-negative integer")
        if n == 0:
            return
        if self.n_bodies == 0:
            # LIGGGHTS refuses to run without atoms; only the clock moves.
            self._step += int(n)
            self.process.execute([line("reset_timestep", integer(self._step, "step"))])
            self._changed()
            return
        run = line("run", integer(int(n), "steps", 1)) if self._needs_setup else \
            line("run", integer(int(n), "steps", 1), "pre no post no")
        self._frames.clear()
        self.process.execute([run])
        self._needs_setup = False
        self._step += int(n)

    def _changed(self) -> None:
        """The system changed: the next run needs a set-up, and earlier dumps are stale."""
        self._needs_setup = True
        self._frames.clear()

    # ----------------------------------------------------------------------------- reading
    def _dump_now(self, contacts: bool) -> tuple[DumpFrame, DumpFrame | None]:
        """Dump atoms (and contacts) at the current state without changing the run.

        Normally ``run 0 pre no post no`` with the snapshot dumps due at this step: no set-up, so
        forces, torques and histories stay as the last step left them. Where a set-up is due
        anyway (after a change, or before the first run), fresh dumps and a ``run 0`` with its
        set-up do it now: the next run would compute the same set-up forces. Frames read at the
        current state are kept, since LIGGGHTS writes a dump once per step.
        """
        step = self._step
        wanted = [_SNAP_ATOMS] + ([_SNAP_PAIRS] if contacts else [])
        missing = [d for d in wanted if d not in self._frames]
        if missing and self._needs_setup:
            k = next(self._counter)
            files = {_SNAP_ATOMS: f"setup_{k}.atoms", _SNAP_PAIRS: f"setup_{k}.pairs"}
            cmds = (fr.atom_dump_commands("gf_tmp_a", 1, files[_SNAP_ATOMS], self._template)
                    + fr.pair_dump_commands("gf_tmp_p", files[_SNAP_PAIRS])
                    + [line("run 0 post no"), line("undump gf_tmp_a"), line("undump gf_tmp_p")])
            self.process.execute(cmds)
            self._needs_setup = False
            self._read_frames(files, step)
        elif missing:
            if step == 0:
                raise LiggghtsError("internal: no set-up dump at step 0")  # the set-up path covers step 0
            files = {d: f"snap_{'atoms' if d == _SNAP_ATOMS else 'pairs'}.{step}" for d in missing}
            cmds = [line("dump_modify", d, "every", integer(step, "step", 1)) for d in missing]
            cmds.append(line("run 0 pre no post no"))
            cmds += [line("dump_modify", d, "every", integer(_NEVER, "every", 1)) for d in missing]
            self.process.execute(cmds)
            self._read_frames(files, step)
        return self._frames[_SNAP_ATOMS], self._frames[_SNAP_PAIRS] if contacts else None

    def _read_frames(self, files: dict[str, str], step: int) -> None:
        for dump, name in files.items():
            self._frames[dump] = _last_frame(self.workdir / name, step)
            if not self.config.keep_workdir:
                (self.workdir / name).unlink(missing_ok=True)

    def _table(self) -> fr.BodyTable:
        return fr.BodyTable(self._ids, self._kinds, self._materials, self._names)

    def _external_force_array(self, n: int, names: Mapping[str, int], time: float) -> np.ndarray:
        out = np.zeros((n, 3))
        for body, force in self._forces.items():
            if body in names:
                out[names[body]] = force.at(time)
        return out

    def snapshot(self, contacts: bool = True) -> Snapshot:
        if self.n_bodies == 0:
            return fr.empty_snapshot(self._template, time=self.time, step=self._step)
        atoms, pairs = self._dump_now(contacts)
        return fr.build_snapshot(atoms, pairs, self._template, self._table(), time=self.time, step=self._step,
                                 external_forces=self._external_force_array(self.n_bodies, self._names, self.time))

    def trajectory(self) -> list[Snapshot]:
        """Snapshots (no contact tables) of the dumps written every ``config.dump_every`` steps.

        Available after a LIGGGHTS failure too (also attached to the error as ``frames``).
        """
        out: dict[int, Snapshot] = {}
        for path in sorted(self.workdir.glob("traj_*.atoms"), key=lambda p: int(p.stem.split("_")[1])):
            for frame in read_dump(path):
                out[frame.step] = self._frame_snapshot(frame)
        return [out[s] for s in sorted(out)]

    def _frame_snapshot(self, frame: DumpFrame) -> Snapshot:
        ids = np.sort(frame.column("id").astype(np.int64))
        info = [self._id_info.get(int(a), (0, next(iter(self._template.materials)))) for a in ids]
        pos = {int(a): k for k, a in enumerate(ids)}
        names = {nm: pos[a] for nm, a in self._id_names.items() if a in pos}
        table = fr.BodyTable(ids, np.array([k for k, _ in info], np.int8), tuple(m for _, m in info), names)
        time = self._t0 + (frame.step - self._step0) * self.options.dt
        return fr.build_snapshot(frame, None, self._template, table, time=time, step=frame.step,
                                 external_forces=self._external_force_array(len(ids), names, time))

    def current_scene(self) -> Scene:
        if self.n_bodies == 0:
            forces = tuple(f for nm, f in self._forces.items() if nm in self._user_forces)
            return self._template.replace(bodies=Bodies.empty(), external_forces=forces)
        atoms, _ = self._dump_now(False)
        order = fr._order(atoms.column("id"), self._ids)
        bodies = Bodies(atoms.vectors("x", "y", "z")[order], self._radii.copy(), self._materials,
                        atoms.vectors("vx", "vy", "vz")[order], atoms.vectors("omegax", "omegay", "omegaz")[order],
                        self._kinds.copy(), dict(self._names))
        forces = tuple(f for nm, f in self._forces.items() if nm in self._user_forces)
        return self._template.replace(bodies=bodies, external_forces=forces)

    # ------------------------------------------------------------------------ changing things
    def _query(self, keywords: list[str]) -> list[float]:
        """Values of LIGGGHTS thermo keywords (``atoms``, ``xlo``...) now."""
        cmds = [line("variable", f"gf_q{k}", "equal", kw) for k, kw in enumerate(keywords)]
        cmds.append(line('print "GF_Q ' + " ".join(f"${{gf_q{k}}}" for k in range(len(keywords))) + '"',
                         query=True))
        out = self.process.execute(cmds)
        for text in out:
            if text.startswith("GF_Q "):
                return [float(x) for x in text.split()[1:]]
        raise LiggghtsError(f"LIGGGHTS printed no answer to a query of {keywords}")

    def _insert(self, bodies: Bodies) -> np.ndarray:
        n_old, n_new = self.n_bodies, len(bodies)
        if n_new == 0:
            return np.zeros(0, np.int64)
        box = self._query(["xlo", "xhi", "ylo", "yhi", "zlo", "zhi"])
        lo, hi = np.array(box[0::2]), np.array(box[1::2])
        want_lo = (bodies.positions - bodies.radii[:, None]).min(axis=0) - self._skin
        want_hi = (bodies.positions + bodies.radii[:, None]).max(axis=0) + self._skin
        cmds = []
        if np.any(want_lo < lo) or np.any(want_hi > hi):
            cmds += script.change_box(np.minimum(lo, want_lo), np.maximum(hi, want_hi))
        first = int(self._ids.max()) + 1 if n_old else 1  # create_atoms continues after the largest id
        ids = np.arange(first, first + n_new, dtype=np.int64)
        self.process.execute(cmds + script.create_bodies(bodies, ids, self._template))
        self._changed()
        count = int(self._query(["atoms"])[0])
        if count != n_old + n_new:
            raise LiggghtsError(f"LIGGGHTS holds {count} atoms after inserting {n_new} bodies into {n_old}; "
                                "some were not created")
        self._ids = np.concatenate([self._ids, ids])
        self._kinds = np.concatenate([self._kinds, bodies.kinds]).astype(np.int8)
        self._materials = self._materials + tuple(bodies.materials)
        self._radii = np.concatenate([self._radii, bodies.radii])
        for nm, k in bodies.names.items():
            self._names[nm] = n_old + int(k)
            self._id_names[nm] = int(ids[k])
        for a, kind, mat in zip(ids, bodies.kinds, bodies.materials):
            self._id_info[int(a)] = (int(kind), mat)
        # A zero force fix per named body now (a set-up is due anyway), so that setting a force
        # later only redefines variables and needs no set-up (LIGGGHTS allows 32 groups).
        for nm in list(bodies.names)[:_PREPARED_FORCES]:
            if nm not in self._forces:
                self._apply_force(ExternalForce(nm))
        return np.arange(n_old, n_old + n_new, dtype=np.int64)

    def add_bodies(self, bodies: Bodies) -> np.ndarray:
        if not isinstance(bodies, Bodies):
            raise ConfigError(f"add_bodies needs a Bodies object, got {type(bodies).__name__}")
        # Validates the new bodies against the materials, pair table and walls (finite values,
        # inside the walls, defined pairs) before any of it reaches LIGGGHTS.
        self._validate(bodies)
        clash = sorted(set(bodies.names) & set(self._names))
        if clash:
            raise ConfigError(f"body name {clash[0]!r} is already used in the simulation")
        return self._insert(bodies)

    def _validate(self, bodies: Bodies, forces: list[ExternalForce] | tuple = ()) -> None:
        """Check bodies against the scene's materials, pairs and walls (raises ConfigError)."""
        if len(bodies):
            self._template.replace(bodies=bodies, external_forces=tuple(forces))
        elif forces:
            raise ConfigError(f"external force on body {forces[0].body!r}, but the state has no bodies")

    def remove_bodies(self, indices: np.ndarray) -> None:
        idx = body_indices(indices, self.n_bodies)
        if idx.size == 0:
            return
        ids = self._ids[idx]
        cmds = []
        for start in range(0, len(ids), 200):  # keep input lines short
            cmds.append(line("group gf_del id", *(integer(int(a), "atom id", 1) for a in ids[start:start + 200])))
        # compress no: the other atoms keep their ids (and the id <-> index map stays valid).
        cmds += [line("delete_atoms group gf_del compress no"), line("group gf_del delete")]
        removed = {nm for nm, k in self._names.items() if k in set(idx.tolist())}
        for nm in sorted(removed):
            if nm in self._forces:
                cmds = script.remove_force(nm) + cmds
                del self._forces[nm]
                self._user_forces.discard(nm)
        self.process.execute(cmds)
        self._changed()
        keep = np.ones(self.n_bodies, bool)
        keep[idx] = False
        new_index = np.cumsum(keep) - 1
        self._ids, self._kinds, self._radii = self._ids[keep], self._kinds[keep], self._radii[keep]
        self._materials = tuple(m for m, k in zip(self._materials, keep) if k)
        self._names = {nm: int(new_index[k]) for nm, k in self._names.items() if nm not in removed}
        count = int(self._query(["atoms"])[0])
        if count != self.n_bodies:
            raise LiggghtsError(f"LIGGGHTS holds {count} atoms after the removal; expected {self.n_bodies}")

    def set_external_force(self, force: ExternalForce) -> None:
        if not isinstance(force, ExternalForce):
            raise ConfigError(f"set_external_force needs an ExternalForce, got {type(force).__name__}")
        if force.body not in self._names:
            raise ConfigError(f"external force on body {force.body!r}: no body has that name; "
                              f"named bodies: {sorted(self._names)}")
        self._apply_force(force)
        self._user_forces.add(force.body)

    def _apply_force(self, force: ExternalForce) -> None:
        atom = int(self._ids[self._names[force.body]])
        defined = force.body in self._forces
        self.process.execute(script.external_force(force, atom, self._t0, self._step0, self.options.dt,
                                                   defined=defined))
        if not defined:
            self._changed()
        self._forces[force.body] = force

    # -------------------------------------------------------------------------------- state
    def save_state(self) -> dict[str, Any]:
        """Bodies, clock, external forces, the contact history table and a LIGGGHTS restart file.

        Saving changes nothing in the run that follows. The restart file (``"restart"``, bytes
        as uint8) carries the full state, histories of pair and wall contacts included; the
        arrays are there for other backends and for reading. A restart holds no forces, so a run
        restored from it starts with a set-up phase (forces recomputed at the current velocities)
        and continues as the saved run would after a set-up at that step, not bit for bit as
        the saved run itself (docs/liggghts.md, "Run boundaries").
        """
        atoms, pairs = self._dump_now(True)
        table = self._table()
        order = fr._order(atoms.column("id"), self._ids)
        name = f"state_{next(self._counter)}.restart"
        self.process.execute([line("write_restart", name)])
        restart = (self.workdir / name).read_bytes()
        # no set-up for the saved run: a set-up moves sliding contacts (see the docstring)
        if not self.config.keep_workdir:
            (self.workdir / name).unlink(missing_ok=True)
        forces = [f for nm, f in self._forces.items() if nm in self._user_forces]
        state: dict[str, Any] = {
            "format": state_mod.STATE_FORMAT, "backend": self.backend_name,
            "time": self.time, "step": self._step, "time_origin": self._t0, "step_origin": self._step0,
            "positions": atoms.vectors("x", "y", "z")[order], "velocities": atoms.vectors("vx", "vy", "vz")[order],
            "angular_velocities": atoms.vectors("omegax", "omegay", "omegaz")[order],
            "radii": self._radii.copy(), "materials": np.array(self._materials, dtype=str),
            "kinds": self._kinds.copy(), "ids": self._ids.copy(),
            "name_keys": np.array(list(self._names), dtype=str),
            "name_values": np.array(list(self._names.values()), dtype=np.int64),
            "force_bodies": np.array([f.body for f in forces], dtype=str),
            "force_constant": np.array([f.constant for f in forces], float).reshape(-1, 3),
            "force_rate": np.array([f.rate for f in forces], float).reshape(-1, 3),
            "force_start": np.array([f.start_time for f in forces], float),
            "restart": np.frombuffer(restart, dtype=np.uint8).copy(),
        }
        assert pairs is not None
        state.update(fr.pair_history(pairs, table))
        return state

    def restore_state(self, state: Mapping[str, Any]) -> None:
        """Restore a state of :meth:`save_state`, or the bodies of another backend's state.

        A LIGGGHTS state (with ``"restart"``) restores everything, contact histories included.
        Any other mapping with ``positions``, ``velocities``, ``angular_velocities``, ``radii``,
        ``materials`` and ``kinds`` (e.g. a Numba state) restarts LIGGGHTS from those bodies;
        contact histories are not transferred (LIGGGHTS has no command to set them), which a
        RuntimeWarning says.
        """
        if not isinstance(state, Mapping):
            raise ConfigError(f"state must be a mapping, got {type(state).__name__}")
        bodies, forces, time, step = state_mod.bodies_from_state(state)
        self._validate(bodies, forces)  # before stopping anything
        if state.get("format") == state_mod.STATE_FORMAT and "restart" in state:
            _check_restart(state["restart"])
            self._restore_restart(state, bodies, forces)
            return
        warnings.warn("restoring a state without a LIGGGHTS restart file: positions, velocities and spins are "
                      "restored, contact histories start from zero", RuntimeWarning, stacklevel=2)
        self._start_fresh(bodies, forces, time=time, step=step)

    def _restore_restart(self, state: Mapping[str, Any], bodies: Bodies, forces: list[ExternalForce]) -> None:
        name = f"restore_{next(self._counter)}.restart"
        (self.workdir / name).write_bytes(np.asarray(state["restart"], np.uint8).tobytes())
        self._reset_tables(float(state["time_origin"]), int(state["step_origin"]))
        self._step = int(state["step"])
        proc = self._new_process()
        cmds = [line("atom_modify map array"), line("read_restart", name),
                line("newton off"), line("communicate single vel yes")]
        proc.execute(cmds + self._physics_commands())
        ids = np.asarray(state["ids"], np.int64)
        self._ids, self._kinds = ids.copy(), bodies.kinds.copy()
        self._materials, self._radii = tuple(bodies.materials), bodies.radii.copy()
        self._names = dict(bodies.names)
        self._id_names = {nm: int(ids[k]) for nm, k in self._names.items()}
        self._id_info = {int(a): (int(k), m) for a, k, m in zip(ids, bodies.kinds, bodies.materials)}
        count = int(self._query(["atoms"])[0])
        if count != len(ids):
            raise LiggghtsError(f"the restart file holds {count} atoms, the state {len(ids)}")
        for f in forces:
            self.set_external_force(f)

    # ------------------------------------------------------------------------------ closing
    @property
    def warnings(self) -> list[str]:
        """WARNING lines LIGGGHTS printed so far (this process)."""
        return [] if self._process is None else list(self._process.warnings)

    def close(self) -> None:
        """Stop LIGGGHTS and delete the working directory (unless ``config.keep_workdir``)."""
        self._finalizer()
        self._process = None


def _weak_call(method):
    """``method`` called through a weak reference to its object (an empty list once the object is
    gone): the process must not keep its simulator alive, or the finalizer, which holds the
    process, would keep an unclosed simulator and its LIGGGHTS program until the interpreter exits."""
    ref = weakref.WeakMethod(method)

    def call() -> list:
        m = ref()
        return m() if m is not None else []
    return call


def _cleanup(holder: list, workdir: Path, keep: bool) -> None:
    for proc in holder:
        if proc is not None:
            proc.close()
    if not keep:
        shutil.rmtree(workdir, ignore_errors=True)


def _last_frame(path: Path, step: int) -> DumpFrame:
    got = read_dump(path) if path.exists() else []
    if not got or got[-1].step != step:
        raise LiggghtsError(f"LIGGGHTS wrote no complete dump {path.name} for step {step}")
    return got[-1]


#: A LIGGGHTS restart file opens with the header flag 0 (VERSION), the length of the version
#: string and the string itself (native-endian 32-bit ints).
_RESTART_VERSION = b"Version LIGGGHTS"


def _refuse_contact_law_options(options: SimulatorOptions) -> None:
    """The LIGGGHTS backend runs the SPEC law (``hertz tangential history``) only."""
    if options.spec_contact_law:
        return
    spec = SimulatorOptions()
    for name in ("tangential_cap", "limit_damping"):
        value, default = getattr(options, name), getattr(spec, name)
        if value != default:
            raise ConfigError(f"{name} = {value!r} is not available on the LIGGGHTS backend, which runs the SPEC "
                              f"contact law only ({name} = {default!r}); use the numba backend for it")


def _check_restart(blob: Any) -> None:
    """Refuse bytes that are not a LIGGGHTS restart file before LIGGGHTS reads them (LIGGGHTS 3.8
    loops for ever on some corrupt files, e.g. one of zeros)."""
    data = np.asarray(blob, np.uint8).tobytes()
    head = np.frombuffer(data[:8], np.int32) if len(data) >= 8 else np.zeros(0, np.int32)
    if head.size < 2 or head[0] != 0 or data[8:8 + len(_RESTART_VERSION)] != _RESTART_VERSION:
        raise ConfigError(f"state['restart'] is not a LIGGGHTS restart file ({len(data)} bytes starting "
                          f"{data[:24]!r}; expected the header flag 0 and {_RESTART_VERSION.decode()!r})")
