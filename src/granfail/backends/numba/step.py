"""The step of the Numba backend: all forces on all bodies, and the velocity-Verlet loop.

Integration is velocity Verlet with the forces evaluated at half-step velocities (the
LAMMPS/LIGGGHTS ``nve/sphere`` order).

Parallelism: the bodies are split into one contiguous chunk per thread (see
:func:`.neighbours.partition`); each chunk walks its own pairs in order and adds each force to
both bodies as it goes, and the few pairs that cross into a later chunk are computed beforehand
into rows that their second body adds at the right place (see :func:`run_steps`). No two
threads write the same memory, and every body sums the same terms in the same order whatever the
number of threads, so results are bit-identical for any thread count.

Numba's cache checks only the file of a cached function, not the files its inlined callees come
from: :mod:`granfail.backends.numba` clears this package's cache when any of its sources changes.

Two ways of inlining. The lane loops and the contact law are inlined by numba
(``inline="always"``): their code is copied into each caller, so a constant argument prunes
their branches before LLVM vectorises them. The small scalar helpers here and in
:mod:`.pair_lanes` are compiled once and inlined by LLVM (``forceinline=True``). They carry
``_nrt=False`` because a plain jitted function counts references on every array it hands to a
callee, and those counts, per body and per lane, made a step 1.3-1.7x slower. They allocate
nothing. This cut about 6 s of cold JIT at the same speed (docs/engine.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .atomics import SPINS_BEFORE_YIELD, barrier, region_gate, reset_barrier
from .branchless import pick
from .codes import ERR_NONE, ERR_NONFINITE, FLAG_REBUILD, STATUS_DONE, STATUS_ERROR, STATUS_REBUILD
from .cycles import cycles
from .pair_lanes import (add_pair, add_row, gather_lane, hold, lane_forces, lane_forces_called, lane_result, put,
                         store_lane, switch_held)
from .stores import BATCH, L_ADDS, L_GX, LANE_MASK, LANE_SHIFT, P_OWN, P_XI0, PAIR_FIELDS, PG_WIDTH, block_span
from .wall_lanes import walls_of_chunk

#: Numba's parallel transformations limited to the explicit ``prange`` loops: the kernels have
#: no array expressions, reductions or comprehensions to parallelise, and looking for them (and
#: trying to fuse the loops, which depend on each other) took 7 s of the step's cold compile.
PRANGE_ONLY = {"prange": True, "fusion": False, "comprehension": False, "reduction": False, "inplace_binop": False,
               "setitem": False, "numpy": False, "stencil": False}


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def _start_bodies(b0, b1, ff, tqf, mg3, err, errval, ext0, extrate, ext_t0, time):
    """Gravity and the external force on bodies ``b0:b1``; no torque and no error yet. ``ff``,
    ``tqf`` are the force and torque arrays flat, ``mg3`` the weights (mass times gravity) per
    component: one loop over 3 numbers a body, which vectorises."""
    for e in range(np.uint64(3) * b0, np.uint64(3) * b1):
        ff[e] = mg3[e]
        tqf[e] = 0.0
    for k in range(b0, b1):
        err[k] = ERR_NONE
        errval[k] = 0.0
        if ext_t0[k] == ext_t0[k]:  # NaN start time means: no external force on this body
            ramp = max(time - ext_t0[k], 0.0)
            e = np.uint64(3) * k
            ff[e] += ext0[k, 0] + extrate[k, 0] * ramp
            ff[e + np.uint64(1)] += ext0[k, 1] + extrate[k, 1] * ramp
            ff[e + np.uint64(2)] += ext0[k, 2] + extrate[k, 2] * ramp


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _cross_share(t, x, v, w, pi, pj, pstore, pfn, pft, pslide, pg, cross, cross_chunk, lanes, cross_blocks,
                 events, friction, shear_update, dt, law, store, chunk_cycles):
    """Chunk t's share of the pairs crossing into a later chunk, computed ahead into their rows
    ``pg`` (and their history), a batch at a time, copied into a block of their own."""
    started = cycles()
    buf = lanes[t]
    blk = cross_blocks[t]
    ev = events[t]
    xf, vf, wf = x.reshape(-1), v.reshape(-1), w.reshape(-1)
    e = cross_chunk[t]
    e_end = cross_chunk[t + 1]
    while e < e_end:
        n = min(BATCH, e_end - e)
        for k in range(n):
            p = np.uint64(cross[e + k])
            src = pstore[p >> np.uint64(LANE_SHIFT)]
            lane = p & np.uint64(LANE_MASK)
            for c in range(PAIR_FIELDS):
                blk[c * BATCH + k] = src[c * BATCH + lane]
            blk[P_OWN * BATCH + k] = 1.0
            gather_lane(buf, k, np.uint64(pi[p]), np.uint64(pj[p]), xf, vf, wf)
            ev[k] = p
        lane_forces_called(blk, buf, np.uint64(0), np.uint64(n), friction, shear_update, dt, law)
        for k in range(n):
            p = np.uint64(ev[k])
            dst = pstore[p >> np.uint64(LANE_SHIFT)]
            lane = p & np.uint64(LANE_MASK)
            for c in range(P_XI0, PAIR_FIELDS):
                dst[c * BATCH + lane] = blk[c * BATCH + k]
            for c in range(PG_WIDTH):
                pg[p, c] = buf[(L_GX + c) * BATCH + k]
            if store:
                store_lane(buf, k, p, pfn, pft, pslide)
        e += n
    chunk_cycles[t] += cycles() - started


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def _kick_chunk(b0, b1, xf, vf, wf, ff, tqf, xrf, im3, ii3, sq3, f, err, errval, dt, hdt, skin_half_sq):
    """The end of a chunk's step once its bodies' forces are final: the second half-kick, the
    bodies whose next drift would leave half the skin flagged ``FLAG_REBUILD``, and non-finite
    forces flagged as errors. Returns the chunk's status (``STATUS_ERROR`` before
    ``STATUS_REBUILD``).

    The bodies' arrays come flat (``xf`` is ``x.reshape(-1)``, ...; ``im3``, ``ii3`` the inverse
    mass and inertia per component): the kick and each component's next drift from the position
    at the last build (its square into the scratch ``sq3``) are one loop over 3 numbers a body,
    without a branch, which vectorises; a loop over bodies then sums the squares and sets the
    flags. The rare non-finite force is looked for again afterwards."""
    nonfinite = 0
    for e in range(np.uint64(3) * b0, np.uint64(3) * b1):
        # x * 0 is 0 for a finite x, NaN for inf or NaN
        nonfinite += pick(ff[e] * 0.0 == 0.0, np.int64(0), np.int64(1))
        vf[e] += hdt * ff[e] * im3[e]
        wf[e] += hdt * tqf[e] * ii3[e]
        # where the next drift would take this component, from its position at the last build
        # (the product of the next kick written another way than the kick's, dt * hdt first:
        # one the kick shared would not be fused into its multiply-add, and change the kick)
        d = xf[e] + dt * vf[e] + dt * hdt * ff[e] * im3[e] - xrf[e]
        sq3[e] = d * d
    worst = ERR_NONE
    flagged = 0
    for k in range(b0, b1):
        e = np.uint64(3) * k
        leaves = sq3[e] + sq3[e + np.uint64(1)] + sq3[e + np.uint64(2)] > skin_half_sq
        code = err[k]
        worst = max(worst, code)
        err[k] = pick(leaves & (code == ERR_NONE), np.int64(FLAG_REBUILD), code)
        flagged += pick(leaves, np.int64(1), np.int64(0))
    if nonfinite:  # (rare: the run stops)
        for k in range(b0, b1):
            if err[k] == FLAG_REBUILD:
                err[k] = ERR_NONE
            _flag_nonfinite(k, f, err, errval)
        return STATUS_ERROR
    if worst > ERR_NONE:
        return STATUS_ERROR
    return STATUS_REBUILD if flagged else STATUS_DONE


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def _flag_nonfinite(k, f, err, errval):
    """Flag body k if its total force is not finite (and it has no other error)."""
    if err[k] == ERR_NONE and not (math.isfinite(f[k, 0]) and math.isfinite(f[k, 1]) and math.isfinite(f[k, 2])):
        err[k] = ERR_NONFINITE
        errval[k] = f[k, 0] + f[k, 1] + f[k, 2]


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def _drift_leaves_skin(k, x, v, f, x_ref, inv_mass, dt, hdt, skin_half_sq):
    """Would the next drift take body k more than half the skin from its position at the last
    neighbour-list build?"""
    px = x[k, 0] + dt * (v[k, 0] + hdt * f[k, 0] * inv_mass[k]) - x_ref[k, 0]
    py = x[k, 1] + dt * (v[k, 1] + hdt * f[k, 1] * inv_mass[k]) - x_ref[k, 1]
    pz = x[k, 2] + dt * (v[k, 2] + hdt * f[k, 2] * inv_mass[k]) - x_ref[k, 2]
    return px * px + py * py + pz * pz > skin_half_sq


#: Rounds a worker waits at the start of the region for the others before it does all the work
#: alone (see :func:`.atomics.region_gate`): the pause rounds, then about a thousand time slices
#: given away.
GATE_PATIENCE = SPINS_BEFORE_YIELD + 1000


@njit(cache=True, parallel=PRANGE_ONLY, error_model="numpy", fastmath={"contract"})
def run_steps(nsteps, step0, time_now, dt, skin_half_sq,
              x, v, w, f, tq, x_ref, mass, inv_mass, inv_inertia,
              ext0, extrate, ext_t0, gravity,
              pi, pj, pstore, pfn, pft, pslide, pg,
              chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes, cross_blocks, events,
              wstore, wall_off, wall_list, wall_body, wfn, wft, wslide,
              friction, shear_update, law, max_overlap, err, errval, chunk_cycles, nworkers, bar, outcome):
    """Take up to ``nsteps`` velocity-Verlet steps, or with ``nsteps = 0`` compute the forces and
    torques at the current state (at ``time_now``; no drift, no kick, ``shear_update`` as given,
    snapshot results stored).

    Sets ``outcome`` to ``(steps_taken, status)``: ``STATUS_DONE``, ``STATUS_REBUILD`` (the next
    drift would move a body more than half the skin from its position at the last neighbour-list
    build; the caller rebuilds and calls again) or ``STATUS_ERROR`` (see ``err``/``errval`` per
    body). Per-contact results for snapshots are stored at the last step only.

    The bodies are split into contiguous chunks (see :func:`.neighbours.partition`). A chunk owns
    its bodies and the pairs whose first body it owns. The steps run in one parallel region of
    ``nworkers`` workers (the threads in use, at most the chunks), worker r taking chunks r, r +
    nworkers, ...; each step has three phases, the workers meeting at a barrier after each
    (:func:`.atomics.barrier`; none with one worker): the first half-kick and the drift of each
    chunk's bodies; the pairs crossing into a later chunk, computed ahead into rows ``pg`` (an
    even share per chunk); each chunk's bodies from scratch (its walk, written out in the
    region's loop) and the end of their step. Every body sums the same terms in the same order
    as one thread walking all pairs does: results are bit-identical for any thread count and any
    number of chunks. One region
    per call, not several per step: starting one costs more than a barrier (BENCHMARKS.md). If the
    runtime does not run the workers at the same time, one of them does all the work
    (:func:`.atomics.region_gate`). ``bar`` is the barrier's scratch (:data:`.atomics.BARRIER_WORDS`).

    ``chunk_cycles[t]`` gains the cycles spent on chunk t's work (its share of the crossing pairs
    and its walk; see :mod:`.cycles`), for the balance of the chunks between threads. ``law`` is
    ``None`` (the SPEC law) or ``(cap_total, limit_fn)``, the contact-law options (see
    :func:`.contact_law.law_options`).
    """
    n = x.shape[0]
    hdt = 0.5 * dt
    nchunks = chunk_body.shape[0] - 1
    stepping = nsteps > 0
    outcome[0] = 0
    outcome[1] = STATUS_DONE
    if stepping:
        # The state may come from a rebuild or a restore: check the first drift here; later steps
        # are checked at the end of each chunk's walk, in parallel.
        for k in range(n):
            if _drift_leaves_skin(k, x, v, f, x_ref, inv_mass, dt, hdt, skin_half_sq):
                outcome[1] = STATUS_REBUILD
                return
    # The half-kicks, the drift and the bodies' starts over flat component arrays, the inverse
    # mass and inertia and the weight repeated per component: one loop over 3 numbers a body
    # vectorises (a loop over bodies with one over their three components does not). The same
    # operations on the same numbers.
    im3 = np.empty(3 * n)
    ii3 = np.empty(3 * n)
    mg3 = np.empty(3 * n)  # (the weights, for the bodies' starts: see _start_bodies)
    for k in range(n):
        for c in range(3):
            im3[3 * k + c] = inv_mass[k]
            ii3[3 * k + c] = inv_inertia[k]
            mg3[3 * k + c] = mass[k] * gravity[c]
    sq3 = np.empty(3 * n)  # (scratch of the kick: see _kick_chunk)
    chunk_status = np.zeros(nchunks, np.int64)
    rounds = nsteps if stepping else 1
    crossing = cross_chunk[nchunks] > 0
    workers = max(1, min(nworkers, nchunks))
    reset_barrier(bar)
    for r in prange(workers):
        # Numba marks the arrays this loop's body receives as not aliasing each other when its
        # alias analysis finds no two local arrays that may alias, and that lets LLVM vectorise
        # the lane loops freely (6-7 % of a one-thread step). So: the flat views of the drift
        # are made here from the bodies' arrays (views of an argument do not count), not passed
        # in beside them; and the walk is written out here, not an inlined function, whose 30-odd
        # arguments would have to come in tuples (Python passes more than 30 as a tuple, which
        # numba cannot inline, and the arrays unpacked from a tuple count as aliases).
        xf, vf, wf, ff, tqf, xrf = (x.reshape(-1), v.reshape(-1), w.reshape(-1), f.reshape(-1), tq.reshape(-1),
                                    x_ref.reshape(-1))
        team = region_gate(bar, r, workers, GATE_PATIENCE)
        if team == 0:  # (another worker does it all)
            continue
        me = r if team > 1 else 0
        for s in range(rounds):
            if stepping:
                for t in range(me, nchunks, team):
                    for e in range(np.uint64(3 * chunk_body[t]), np.uint64(3 * chunk_body[t + 1])):
                        vf[e] += hdt * ff[e] * im3[e]
                        wf[e] += hdt * tqf[e] * ii3[e]
                        xf[e] += dt * vf[e]
                barrier(bar, team)
            time = (step0 + s + 1) * dt if stepping else time_now
            store = s == rounds - 1
            if crossing:
                for t in range(me, nchunks, team):
                    _cross_share(t, x, v, w, pi, pj, pstore, pfn, pft, pslide, pg, cross, cross_chunk, lanes,
                                 cross_blocks, events, friction, shear_update, dt, law, store, chunk_cycles)
                barrier(bar, team)
            for t in range(me, nchunks, team):
                # chunk t's bodies from scratch: gravity and the external force, the crossing pairs
                # it receives, its own pairs in order (adding each force to both bodies, or a
                # crossing pair's row to its first body), each body's walls last, and the end of
                # their step (inline here, not a function: see the note above the loop)
                started = cycles()
                b0 = np.uint64(chunk_body[t])
                b1 = np.uint64(chunk_body[t + 1])
                buf = lanes[t]
                ev = events[t]
                _start_bodies(b0, b1, ff, tqf, mg3, err, errval, ext0, extrate, ext_t0, time)
                for k in range(b0, b1):
                    for e in range(cross_off[k], cross_off[k + 1]):  # crossing pairs ending here, in order
                        add_row(k, cross_pair[e], 1, pg, ff, tqf, err, errval, max_overlap)
                q = np.uint64(chunk_pair[t])  # unsigned indices: no negative-index wrap-around code
                q_end = np.uint64(chunk_pair[t + 1])
                while q < q_end:
                    # the chunk's pairs in block q // BATCH
                    base, row, k0, k1 = block_span(q, q_end)
                    blk = pstore[row]
                    for k in range(k0, k1):
                        p = base + k
                        gather_lane(buf, k, np.uint64(pi[p]), np.uint64(pj[p]), xf, vf, wf)
                    if store:  # (the last step of a call: the lanes' snapshot results are kept)
                        lane_forces_called(blk, buf, k0, k1, friction, shear_update, dt, law)
                    else:
                        lane_forces(blk, buf, k0, k1, friction, shear_update, dt, law, False)
                    nadds = 0
                    for k in range(k0, k1):  # the lanes that add something, without a branch
                        ev[nadds] = k
                        nadds += 1 if buf[L_ADDS * BATCH + k] != 0.0 else 0
                    # the body whose force and torque are summed in acc: its pairs are consecutive
                    held = np.uint64(pi[base + np.uint64(ev[0])]) if nadds else b0
                    acc = hold(held, ff, tqf)
                    for m in range(nadds):
                        k = np.uint64(ev[m])
                        p = base + k
                        i = np.uint64(pi[p])
                        j = np.uint64(pj[p])
                        put(held, acc, ff, tqf)  # (written back each lane: a select, not a branch, takes the next body)
                        if j >= b1:  # computed ahead (crossing into a later chunk): add its row
                            add_row(i, p, 0, pg, ff, tqf, err, errval, max_overlap)
                            held = i
                            acc = hold(i, ff, tqf)
                            continue
                        acc = switch_held(i != held, hold(i, ff, tqf), acc)
                        held = i
                        acc = add_pair(i, j, lane_result(buf, k), acc, ff, tqf, err, errval, max_overlap)
                    if nadds:
                        put(held, acc, ff, tqf)
                    if store:
                        for k in range(k0, k1):
                            p = base + k
                            if np.uint64(pj[p]) < b1:
                                store_lane(buf, k, p, pfn, pft, pslide)
                    q = base + k1
                walls_of_chunk(b0, b1, x, v, w, wstore, wall_off, wall_list, wall_body, wfn, wft, wslide, buf,
                               friction, shear_update, dt, law, max_overlap, store, f, tq, err, errval)
                if stepping:
                    chunk_status[t] = _kick_chunk(b0, b1, xf, vf, wf, ff, tqf, xrf, im3, ii3, sq3, f, err, errval,
                                                  dt, hdt, skin_half_sq)
                chunk_cycles[t] += cycles() - started
            barrier(bar, team)
            # (the bodies flagged for a rebuild keep FLAG_REBUILD in err until the next step starts them)
            status = STATUS_DONE
            for t in range(nchunks):
                status = max(status, chunk_status[t])
            if me == 0:
                outcome[0] = s + 1 if stepping else 0
                outcome[1] = status
            if status != STATUS_DONE:
                break
