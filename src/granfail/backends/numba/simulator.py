"""The Numba backend: the :class:`~granfail.Simulator` interface over the compiled kernels."""

from __future__ import annotations

import math
import time
from typing import Any, Mapping

import numba
import numpy as np

from ...errors import ConfigError, NumericalBlowUpError
from ...physics import (INERTIA_FACTOR, SQRT_FIVE_SIXTHS, damping_beta, effective_shear_modulus,
                        effective_youngs_modulus)
from ...scene import Bodies, CylinderWall, ExternalForce, PlaneWall, Scene
from ...simulator import Simulator, SimulatorOptions, body_indices
from ...snapshot import ContactSet, Snapshot
from . import atomics, codes, neighbours, step, stores, wall_lanes
from .skin_tuner import SkinTuner
from .thread_balance import ChunkBalancer
from .thread_governor import ThreadGovernor

_ERROR_NAMES = {codes.ERR_NONFINITE: "force (non-finite)", codes.ERR_OVERLAP: "overlap",
                codes.ERR_COINCIDENT: "coincident centres", codes.ERR_THROUGH_WALL: "position (through a wall)"}

# Arrays that make up the state; save_state copies them, restore_state puts them back.
_BODY_ARRAYS = ("x", "v", "w", "f", "tq", "x_ref", "rad", "mass", "mat", "kind", "ext0", "extrate", "ext_t0",
                "wxi", "wfn", "wft", "wdelta", "wslide")
_PAIR_ARRAYS = ("pi", "pj", "pxi", "pfn", "pft", "pdelta", "pslide")


#: Default thread count is 1 below this many bodies. Measured with one parallel region per call
#: (truncated settled columns, fresh processes alternating; BENCHMARKS.md): two threads over
#: one gave 1.15-1.26x at 400-700 bodies while the host ran both vCPUs at once, but 0.64x at 400
#: and 1.0x at 1,000 minutes later, when it did not; 0.5-0.9x at 150-250. Each step's barriers
#: cost a few microseconds when the partner runs and far more when it waits for its vCPU.
SERIAL_BELOW = 1000


class NumbaSimulator(Simulator):
    """Native DEM engine compiled with Numba (the default backend, registered as ``"numba"``).

    Float64 throughout. See :mod:`granfail.backends.numba.contact_law` for the contact model and
    :mod:`granfail.backends.numba.step` for the parallel scheme (bit-identical results for any
    thread count).
    """

    backend_name = "numba"

    def __init__(self, scene: Scene, options: SimulatorOptions) -> None:
        super().__init__(scene, options)
        self._material_names = list(scene.materials)
        self._mat_index = {name: k for k, name in enumerate(self._material_names)}
        self._build_tables(scene)
        self._walls = list(scene.walls)
        self._setup_walls()
        self._gravity = np.array(scene.gravity, dtype=float)
        self._step = 0
        # scratch of the step kernel's call: its barrier's words and its (steps taken, status)
        self._bar = np.zeros(atomics.BARRIER_WORDS, np.int64)
        self._outcome = np.zeros(2, np.int64)
        self._init_bodies(scene.bodies)
        for force in scene.external_forces:
            self.set_external_force(force, _recompute=False)
        self._rebuild()
        self._forces(shear_update=False)

    # -------------------------------------------------------------------------- construction
    def _build_tables(self, scene: Scene) -> None:
        n = len(self._material_names)
        self._coef = np.zeros((n, n, 4))  # see contact_law.contact_force
        self._mu = np.zeros((n, n))
        self._defined = np.zeros((n, n), bool)
        for (a, b), props in scene.pairs.items():
            ma, mb = scene.materials[a], scene.materials[b]
            ia, ib = self._mat_index[a], self._mat_index[b]
            y = effective_youngs_modulus(ma.youngs_modulus, ma.poisson_ratio, mb.youngs_modulus, mb.poisson_ratio)
            g = effective_shear_modulus(ma.youngs_modulus, ma.poisson_ratio, mb.youngs_modulus, mb.poisson_ratio)
            beta = damping_beta(props.restitution)
            damping = -2.0 * SQRT_FIVE_SIXTHS * beta
            coef = (4.0 / 3.0 * y, 8.0 * g, damping * math.sqrt(2.0 * y), damping * math.sqrt(8.0 * g))
            for p, q in ((ia, ib), (ib, ia)):
                self._coef[p, q] = coef
                self._mu[p, q] = props.friction
                self._defined[p, q] = True
        # Friction history only where some pair has friction (the scene says what it needs).
        self._friction = bool(np.any(self._mu > 0.0))
        # the contact law as the kernels take it: None for SPEC's (then the options' loops are
        # not even compiled), else the options (tangential cap on the total force, limit_damping)
        self._law = None if self.options.spec_contact_law else (self.options.tangential_cap == "total",
                                                                 self.options.limit_damping)
        self._density = np.array([scene.materials[m].density for m in self._material_names])

    def _setup_walls(self) -> None:
        nw = len(self._walls)
        self._wall_type = np.zeros(nw, np.int64)
        self._wall_p = np.zeros((nw, 3))
        self._wall_n = np.zeros((nw, 3))
        self._wall_r = np.zeros(nw)
        self._wall_mat = np.zeros(nw, np.int64)
        for k, wall in enumerate(self._walls):
            self._wall_mat[k] = self._mat_index[wall.material]
            if isinstance(wall, PlaneWall):
                self._wall_type[k] = codes.WALL_PLANE
                self._wall_p[k] = wall.point
                self._wall_n[k] = wall.normal
            elif isinstance(wall, CylinderWall):
                self._wall_type[k] = codes.WALL_CYLINDER
                self._wall_p[k, :2] = wall.center
                self._wall_r[k] = wall.radius
            else:  # pragma: no cover - Scene validation prevents this
                raise ConfigError(f"wall type {type(wall).__name__} is not supported by the numba backend")

    def _init_bodies(self, bodies: Bodies) -> None:
        n = len(bodies)
        nw = len(self._walls)
        self.x = np.ascontiguousarray(bodies.positions, dtype=float).copy()
        self.v = np.ascontiguousarray(bodies.velocities, dtype=float).copy()
        self.w = np.ascontiguousarray(bodies.angular_velocities, dtype=float).copy()
        self.f = np.zeros((n, 3))
        self.tq = np.zeros((n, 3))
        self.x_ref = self.x.copy()
        self.rad = np.array(bodies.radii, dtype=float)
        self.mat = np.array([self._mat_index[m] for m in bodies.materials], dtype=np.int64)
        self.mass = self._density[self.mat] * 4.0 / 3.0 * np.pi * self.rad ** 3
        self.kind = np.array(bodies.kinds, dtype=np.int8)
        self.ext0 = np.zeros((n, 3))
        self.extrate = np.zeros((n, 3))
        self.ext_t0 = np.full(n, np.nan)
        self.wxi = np.zeros((n, nw, 3))
        self.wfn = np.zeros((n, nw, 3))
        self.wft = np.zeros((n, nw, 3))
        self.wdelta = np.zeros((n, nw))
        self.wslide = np.zeros((n, nw), bool)
        self._names = dict(bodies.names)
        self._external: dict[str, ExternalForce] = {}
        self.pi = np.zeros(0, np.int64)
        self.pj = np.zeros(0, np.int64)
        self.pxi = np.zeros((0, 3))
        self._derive()

    def _derive(self) -> None:
        """Arrays that follow from the state (not saved)."""
        self.inv_mass = 1.0 / self.mass
        self.inv_inertia = 1.0 / (INERTIA_FACTOR * self.mass * self.rad ** 2)
        n = self.x.shape[0]
        self.err = np.zeros(n, np.int64)
        self.errval = np.zeros(n)
        small = self.rad[~self._large_mask()] if n else self.rad
        # no skin given: tuned at run time (see skin_tuner), starting from 0.2 x the smallest radius
        self._skin_tuner = SkinTuner(float(small.min())) if self.options.skin is None and n else None
        self._skin = self.options.skin if self.options.skin is not None else (
            self._skin_tuner.start_skin if n else 0.0)

    def _large_mask(self) -> np.ndarray:
        # Bodies more than twice the smallest radius are kept out of the cell grid.
        if self.rad.size == 0:
            return np.zeros(0, bool)
        return self.rad > 2.0 * self.rad.min()

    # ------------------------------------------------------------------------ neighbour list
    def _rebuild(self) -> None:
        n = self.x.shape[0]
        if not np.all(np.isfinite(self.x)):
            k = int(np.flatnonzero(~np.isfinite(self.x).all(axis=1))[0])
            raise NumericalBlowUpError(f"numerical blow-up at step {self._step}: body {k} has a non-finite "
                                       f"position {tuple(self.x[k])}", step=self._step, body=k,
                                       quantity="position", value=float(np.sum(self.x[k])))
        started = time.perf_counter()
        new_i, new_j = neighbours.build_pairs(self.x, self.rad, self._large_mask(), float(self._skin))
        # History and the last per-contact results move with their pair: a touching pair is always
        # in the new list, so a snapshot taken right after a rebuild still shows every contact.
        if self.pi.shape[0]:
            old = np.hstack([self.pxi, self.pfn, self.pft, self.pdelta[:, None], self.pslide[:, None].astype(float)])
        else:
            old = np.zeros((0, 11))
        data = stores.carry_pairs(self.pi, self.pj, old, new_i, new_j, n)
        self.pi, self.pj = new_i, new_j
        self.pxi = np.ascontiguousarray(data[:, 0:3])
        self.pfn = np.ascontiguousarray(data[:, 3:6])
        self.pft = np.ascontiguousarray(data[:, 6:9])
        self.pdelta = np.ascontiguousarray(data[:, 9])
        self.pslide = data[:, 10] != 0.0
        self.x_ref = self.x.copy()
        self._derive_neighbour_data()
        self.rebuilds = getattr(self, "rebuilds", 0) + 1
        # (the first rebuild of this object may include compiling the neighbour kernels)
        self._show_list_to_tuner(time.perf_counter() - started, timed=getattr(self, "_rebuilt_once", False))
        self._rebuilt_once = True

    def _show_list_to_tuner(self, wall_s: float, timed: bool) -> None:
        """Tell the skin tuner (if any) of the pair list now in use: its size and how many of its
        pairs lie within half the skin (the slope of the list against the skin), and what the
        rebuild that made it cost (``timed``). Until it knows a list, the tuner cannot weigh the
        skin, and a packing at rest might not rebuild for millions of steps."""
        if self._skin_tuner is None:
            return
        within_half = neighbours.count_within(self.x_ref, self.rad, self.pi, self.pj, 0.5 * self._skin)
        self._skin_tuner.record_rebuild(wall_s, self.pi.shape[0], int(within_half), timed=timed)

    def _derive_neighbour_data(self) -> None:
        """What follows from the pair list, the bodies at the last build and the thread count, so
        states do not store it: the kernels' pair store (each listed pair's constants, with the
        history packed in), the split of bodies and pairs between threads, the scratch rows of
        crossing pairs, the walls each body can reach before the next rebuild and their wall
        store."""
        self.pstore = stores.pair_store(self.pi, self.pj, self.rad, self.mass, self.mat, self._coef, self._mu,
                                        self.pxi, self.pdelta)
        self.pg = np.zeros((self.pi.shape[0], stores.PG_WIDTH))
        self._split_between_threads(self.threads)
        self.wall_off, self.wall_list = wall_lanes.build_wall_list(self.x_ref, self.rad, self._wall_type, self._wall_p,
                                                          self._wall_n, self._wall_r, self.wdelta,
                                                          float(self._skin))
        self.wstore, self.wall_body = stores.pack_walls(self.wall_off, self.wall_list, self.rad, self.mass, self.mat,
                                                   self._wall_type, self._wall_p, self._wall_n, self._wall_r,
                                                   self._wall_mat, self._coef, self._mu, self.wxi, self.wdelta)

    def _split_between_threads(self, nchunks: int) -> None:
        """Split bodies and pairs into ``nchunks`` chunks (one per thread; see neighbours.partition),
        with the balancer's shares when it balances that many."""
        balancer = self._balancer(nchunks)
        shares = None if balancer is None else balancer.shares
        self._chunks = neighbours.partition(self.pi, self.pj, self.n_bodies, nchunks, shares)
        stores.mark_own_pairs(self.pstore, self._chunks[2])
        self._chunk_cycles = np.zeros(nchunks, np.uint64)

    def _balancer(self, nchunks: int) -> ChunkBalancer | None:
        """The balance of the chunks between threads (see :mod:`.thread_balance`), kept while the
        chunk count stays; ``None`` for one chunk or with ``options.thread_balance`` off."""
        if nchunks < 2 or not self.options.thread_balance:
            return None
        if getattr(self, "_chunk_balancer", None) is None or self._chunk_balancer.nchunks != nchunks:
            self._chunk_balancer = ChunkBalancer(nchunks)
        return self._chunk_balancer

    def _rebalance(self, threads: int, steps: int, rebuilding: bool) -> None:
        """Feed the cycles of the last call to the balancer; split again if it moved the shares
        (not when a rebuild follows, which splits with the new shares anyway). Calls run on
        fewer threads than chunks (a fallback to one thread) are not used."""
        nchunks = self._chunks[0].shape[0] - 1
        balancer = self._balancer(nchunks)
        moved = balancer is not None and threads >= nchunks and balancer.record(self._chunk_cycles, steps)
        if moved and not rebuilding:
            self._split_between_threads(nchunks)
        self._chunk_cycles[:] = 0

    def _pull_history(self) -> None:
        """Copy the shear history and overlaps out of the kernels' pair and wall stores (after
        they ran); wall contacts that ended since the last stored step read zero."""
        self.pxi, self.pdelta = stores.unpack_history(self.pstore, self.pi.shape[0])
        stores.unpack_wall_history(self.wstore, self.wall_body, self.wall_list, self.wxi, self.wdelta)
        ended = self.wdelta == 0.0
        self.wfn[ended] = 0.0
        self.wft[ended] = 0.0
        self.wslide[ended] = False

    def _forces(self, shear_update: bool) -> None:
        """Recompute forces at the current state (after creation or a change of bodies)."""
        self._set_threads()
        self._run_steps(0, shear_update, self.threads, timed=False)
        self._pull_history()
        bad = ~np.isfinite(self.f).all(axis=1) & (self.err == codes.ERR_NONE)
        self.err[bad] = codes.ERR_NONFINITE
        self.errval[bad] = self.f[bad].sum(axis=1)
        self._raise_if_error()

    def _run_steps(self, nsteps: int, shear_update: bool, threads: int, timed: bool = True) -> tuple[int, int]:
        """:func:`.step.run_steps` on this state (``nsteps = 0``: the forces at the current state,
        snapshot results stored) with ``threads`` workers; returns ``(steps_taken, status)``.
        ``timed``: count the chunks' cycles for the balancer (not for a recomputation of forces)."""
        step.run_steps(nsteps, self._step, self.time, self.options.dt, (0.5 * self._skin) ** 2,
                       self.x, self.v, self.w, self.f, self.tq, self.x_ref, self.mass, self.inv_mass,
                       self.inv_inertia, self.ext0, self.extrate, self.ext_t0, self._gravity,
                       self.pi, self.pj, self.pstore, self.pfn, self.pft, self.pslide, self.pg, *self._chunks,
                       self.wstore, self.wall_off, self.wall_list, self.wall_body, self.wfn, self.wft, self.wslide,
                       self._friction, bool(shear_update), self._law, self.options.max_overlap_fraction,
                       self.err, self.errval, self._chunk_cycles if timed else np.zeros_like(self._chunk_cycles),
                       int(threads), self._bar, self._outcome)
        return int(self._outcome[0]), int(self._outcome[1])

    def _set_threads(self) -> None:
        numba.set_num_threads(self.threads)

    def _governor(self) -> ThreadGovernor | None:
        """The fallback to one thread on a busy machine (see :mod:`.thread_governor`), kept for
        the simulator's life; ``None`` for one thread or with ``options.thread_fallback`` off."""
        if self.threads < 2 or not self.options.thread_fallback:
            return None
        if getattr(self, "_thread_governor", None) is None or self._thread_governor.asked != self.threads:
            self._thread_governor = ThreadGovernor(self.threads)
        return self._thread_governor

    @property
    def threads_in_use(self) -> int:
        """The thread count the last chunk ran with (``threads``, or one after a fallback)."""
        g = getattr(self, "_thread_governor", None)
        return self.threads if g is None else g.current

    @property
    def threads(self) -> int:
        """Worker threads in use: ``options.threads``, or by default one thread for small scenes
        (below ``SERIAL_BELOW`` bodies the cost of starting parallel loops outweighs the gain)."""
        available = numba.config.NUMBA_NUM_THREADS
        if self.options.threads is not None:
            return min(self.options.threads, available)
        return 1 if self.n_bodies < SERIAL_BELOW else available

    # ------------------------------------------------------------------------------ running
    @property
    def time(self) -> float:
        return self._step * self.options.dt

    @property
    def step_count(self) -> int:
        return self._step

    @property
    def n_bodies(self) -> int:
        return int(self.x.shape[0])

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps (raises :class:`NumericalBlowUpError` on a blow-up)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"number of steps {n!r} must be a non-negative integer")
        if self.n_bodies == 0:
            self._step += int(n)
            return
        self._set_threads()
        remaining = int(n)
        just_rebuilt = False
        tuner = self._skin_tuner
        governor = self._governor()
        while remaining > 0:
            chunk = min(remaining, self.options.chunk_steps)
            threads = self.threads
            if governor is not None:
                threads, chunk = governor.plan(chunk)
                numba.set_num_threads(threads)
            before = self.save_state()
            started = time.perf_counter()
            taken, status = self._run_steps(chunk, True, threads)
            wall = time.perf_counter() - started
            if governor is not None:
                governor.record(threads, int(taken), wall)
            if tuner is not None:
                tuner.record_steps(int(taken), wall)
            self._pull_history()
            self._rebalance(threads, int(taken), rebuilding=status == codes.STATUS_REBUILD)
            self._step += int(taken)
            remaining -= int(taken)
            if status == codes.STATUS_REBUILD:
                if taken == 0 and just_rebuilt:
                    wider = None if tuner is None else tuner.widen(self._skin)
                    if wider is None:
                        self._raise_too_fast(before)
                    self._skin = wider
                elif tuner is not None:
                    self._skin = tuner.optimum(self._skin)
                self._rebuild()
                just_rebuilt = True
            elif status == codes.STATUS_ERROR:
                self._raise_if_error(before)
            else:
                narrower = None if tuner is None else tuner.shrink_now(self._skin)
                if narrower is not None:
                    self._skin = narrower
                    self._rebuild()
                just_rebuilt = narrower is not None

    def _raise_too_fast(self, state: dict[str, Any]) -> None:
        """A body would move more than half the skin in one step right after a rebuild: the
        neighbour list cannot be kept valid, so contacts would be missed."""
        hdt = 0.5 * self.options.dt
        move = np.linalg.norm(self.options.dt * (self.v + hdt * self.f * self.inv_mass[:, None]), axis=1)
        k = int(np.argmax(move))
        raise NumericalBlowUpError(
            f"numerical blow-up at step {self._step} (t = {self.time:.6g} s), body {k} "
            f"({self._kind_name(k)}): displacement per step: it would move {move[k]:.3g} m in one step, more "
            f"than half the neighbour skin ({0.5 * self._skin:.3g} m); its speed is "
            f"{np.linalg.norm(self.v[k]):.3g} m/s. Reduce dt or increase the skin. "
            "The state at the start of the failing chunk is attached as .state.",
            step=self._step, body=k, quantity="displacement per step", value=float(move[k]), state=state)

    def _raise_if_error(self, state: dict[str, Any] | None = None) -> None:
        bad = np.flatnonzero(self.err > 0)  # (FLAG_REBUILD, -1, is not an error)
        if bad.size == 0:
            return
        k = int(bad[0])
        code = int(self.err[k])
        quantity = _ERROR_NAMES.get(code, "unknown")
        value = float(self.errval[k])
        detail = {
            codes.ERR_OVERLAP: f"a contact overlap reached {value:.3g} x the smaller radius (allowed: "
                           f"{self.options.max_overlap_fraction:g}); the time step is probably too large "
                           "or the stiffness too low for the loading",
            codes.ERR_COINCIDENT: "two body centres coincide, so the contact has no normal direction",
            codes.ERR_THROUGH_WALL: f"its centre crossed a wall (signed distance {value:.3g} m)",
            codes.ERR_NONFINITE: "a force became non-finite (NaN or inf)",
        }.get(code, "")
        raise NumericalBlowUpError(
            f"numerical blow-up at step {self._step} (t = {self.time:.6g} s), body {k} "
            f"({self._kind_name(k)} at {tuple(np.round(self.x[k], 6))}): {quantity}: {detail}. "
            "The state at the start of the failing chunk is attached as .state.",
            step=self._step, body=k, quantity=quantity, value=value, state=state)

    def _kind_name(self, k: int) -> str:
        from ...snapshot import KIND_NAMES

        names = [name for name, idx in self._names.items() if idx == k]
        return names[0] if names else KIND_NAMES[int(self.kind[k])]

    # ------------------------------------------------------------------------------ reading
    def snapshot(self, contacts: bool = True) -> Snapshot:
        n = self.n_bodies
        ext = np.zeros((n, 3))
        active = ~np.isnan(self.ext_t0)
        if np.any(active):
            ramp = np.maximum(self.time - self.ext_t0[active], 0.0)[:, None]
            ext[active] = self.ext0[active] + self.extrate[active] * ramp
        nw = len(self._walls)
        if contacts:
            touching = self.pdelta > 0.0
            pairs = ContactSet(self.pi[touching].copy(), self.pj[touching].copy(), self.pfn[touching].copy(),
                               self.pft[touching].copy(), self.pdelta[touching].copy(),
                               self.pslide[touching].copy())
            kk, ww = np.nonzero(self.wdelta > 0.0)
            walls = ContactSet(kk.astype(np.int64), ww.astype(np.int64), self.wfn[kk, ww].copy(),
                               self.wft[kk, ww].copy(), self.wdelta[kk, ww].copy(), self.wslide[kk, ww].copy())
        else:
            pairs = ContactSet.empty()
            walls = ContactSet.empty()
        wall_forces = -(self.wfn + self.wft).sum(axis=0) if n else np.zeros((nw, 3))
        return Snapshot(time=self.time, step=self._step, positions=self.x.copy(), velocities=self.v.copy(),
                        angular_velocities=self.w.copy(), radii=self.rad.copy(), masses=self.mass.copy(),
                        kinds=self.kind.copy(), names=dict(self._names), contacts=pairs, wall_contacts=walls,
                        wall_names=tuple(w.name for w in self._walls), wall_forces=wall_forces,
                        external_forces=ext, gravity=self._gravity.copy())

    def save_state(self) -> dict[str, Any]:
        state: dict[str, Any] = {name: getattr(self, name).copy() for name in _BODY_ARRAYS + _PAIR_ARRAYS}
        state.update(backend=self.backend_name, step=self._step, dt=self.options.dt,
                     materials=list(self._material_names), names=dict(self._names),
                     rebuilds=self.rebuilds, skin=self._skin,
                     external={k: (list(f.constant), list(f.rate), f.start_time) for k, f in self._external.items()})
        return state

    def restore_state(self, state: Mapping[str, Any]) -> None:
        if state.get("backend") != self.backend_name:
            raise ConfigError(f"state from backend {state.get('backend')!r} cannot be restored into "
                              f"{self.backend_name!r} (exchange scenes instead: current_scene())")
        if list(state["materials"]) != self._material_names:
            raise ConfigError(f"state materials {list(state['materials'])} differ from this simulator's "
                              f"{self._material_names}")
        if float(state["dt"]) != self.options.dt:
            raise ConfigError(f"state was taken with dt = {float(state['dt'])!r}, this simulator uses "
                              f"dt = {self.options.dt!r}; bit-for-bit continuation needs the same dt")
        for name in _BODY_ARRAYS + _PAIR_ARRAYS:
            setattr(self, name, np.array(state[name], copy=True))
        self._step = int(state["step"])
        self._names = {str(k): int(v) for k, v in dict(state["names"]).items()}
        self.rebuilds = int(state["rebuilds"])
        self._external = {k: ExternalForce(k, tuple(c), tuple(r), float(t0))
                          for k, (c, r, t0) in dict(state.get("external", {})).items()}
        self._derive()
        # A tuned skin goes on from the state's; a skin given in the options is used (the state's
        # pair list was built for the state's skin, so another one needs a new list; results do
        # not depend on the skin)
        state_skin = float(state["skin"])
        self._skin = state_skin if self.options.skin is None else float(self.options.skin)
        if self._skin != state_skin:
            self._rebuild()
        else:
            self._derive_neighbour_data()
            # (the state's list, not built here: nothing to time)
            self._show_list_to_tuner(0.0, timed=False)

    # ---------------------------------------------------------------------- changing bodies
    def add_bodies(self, bodies: Bodies) -> np.ndarray:
        """Insert bodies; validated against the current scene (materials, pairs, walls, overlaps)."""
        # full validation, and the stable time step of the scene with the new bodies in it,
        # before touching the state
        self.check_stability(self.current_scene().with_bodies(bodies), self.options)
        n0 = self.n_bodies
        n = len(bodies)
        nw = len(self._walls)
        clash = set(bodies.names) & set(self._names)
        if clash:
            raise ConfigError(f"body names already used: {sorted(clash)}")
        mat = np.array([self._mat_index[m] for m in bodies.materials], dtype=np.int64)
        rad = np.array(bodies.radii, dtype=float)
        self.x = np.vstack([self.x, bodies.positions])
        self.v = np.vstack([self.v, bodies.velocities])
        self.w = np.vstack([self.w, bodies.angular_velocities])
        self.f = np.vstack([self.f, np.zeros((n, 3))])
        self.tq = np.vstack([self.tq, np.zeros((n, 3))])
        self.x_ref = np.vstack([self.x_ref, bodies.positions])
        self.rad = np.concatenate([self.rad, rad])
        self.mat = np.concatenate([self.mat, mat])
        self.mass = np.concatenate([self.mass, self._density[mat] * 4.0 / 3.0 * np.pi * rad ** 3])
        self.kind = np.concatenate([self.kind, bodies.kinds]).astype(np.int8)
        self.ext0 = np.vstack([self.ext0, np.zeros((n, 3))])
        self.extrate = np.vstack([self.extrate, np.zeros((n, 3))])
        self.ext_t0 = np.concatenate([self.ext_t0, np.full(n, np.nan)])
        self.wxi = np.concatenate([self.wxi, np.zeros((n, nw, 3))])
        self.wfn = np.concatenate([self.wfn, np.zeros((n, nw, 3))])
        self.wft = np.concatenate([self.wft, np.zeros((n, nw, 3))])
        self.wdelta = np.concatenate([self.wdelta, np.zeros((n, nw))])
        self.wslide = np.concatenate([self.wslide, np.zeros((n, nw), bool)])
        self._names.update({k: v + n0 for k, v in bodies.names.items()})
        self._derive()
        self._rebuild()
        self._forces(shear_update=False)
        return np.arange(n0, n0 + n)

    def remove_bodies(self, indices: np.ndarray) -> None:
        """Delete bodies; the others keep their order, their contact history is kept."""
        n = self.n_bodies
        idx = body_indices(indices, n)
        keep = np.ones(n, bool)
        keep[idx] = False
        new_index = np.cumsum(keep) - 1
        pair_keep = keep[self.pi] & keep[self.pj]
        self.pi = new_index[self.pi[pair_keep]]
        self.pj = new_index[self.pj[pair_keep]]
        for name in ("pxi", "pfn", "pft", "pdelta", "pslide"):
            setattr(self, name, getattr(self, name)[pair_keep])
        for name in _BODY_ARRAYS:
            setattr(self, name, getattr(self, name)[keep].copy())
        self._names = {k: int(new_index[v]) for k, v in self._names.items() if keep[v]}
        self._external = {k: f for k, f in self._external.items() if k in self._names}
        self._derive()
        self._rebuild()
        if self.n_bodies:
            self._forces(shear_update=False)

    def set_external_force(self, force: ExternalForce, _recompute: bool = True) -> None:
        if force.body not in self._names:
            raise ConfigError(f"external force on body {force.body!r}: no body has that name; "
                              f"named bodies: {sorted(self._names)}")
        k = self._names[force.body]
        before = self._external_at(k)
        self.ext0[k] = force.constant
        self.extrate[k] = force.rate
        self.ext_t0[k] = force.start_time
        self._external[force.body] = force
        if _recompute:
            # The force of the current step changes by the difference alone (contact forces are
            # untouched), so re-applying the same force changes nothing, to the last bit.
            delta = self._external_at(k) - before
            if np.any(delta != 0.0):
                self.f[k] += delta

    def _external_at(self, k: int) -> np.ndarray:
        if np.isnan(self.ext_t0[k]):
            return np.zeros(3)
        return self.ext0[k] + self.extrate[k] * max(self.time - self.ext_t0[k], 0.0)

    def current_scene(self) -> Scene:
        s = self.initial_scene
        inv = {v: k for k, v in self._names.items()}
        bodies = Bodies(self.x.copy(), self.rad.copy(), tuple(self._material_names[m] for m in self.mat),
                        self.v.copy(), self.w.copy(), self.kind.copy(), {inv[k]: k for k in inv})
        return Scene(materials=list(s.materials.values()), pairs=dict(s.pairs), bodies=bodies, walls=s.walls,
                     gravity=s.gravity, external_forces=list(self._external.values()), name=s.name)
