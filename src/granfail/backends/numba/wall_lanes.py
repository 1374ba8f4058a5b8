"""Wall contacts in lanes: each body's planes and cylinders, and the per-body list of walls it can reach."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .branchless import pick
from .codes import ERR_NONE, ERR_OVERLAP, ERR_THROUGH_WALL, WALL_PLANE
from .contact_law import contact_force, law_options, route_options
from .stores import (BATCH, M_ADDS, M_CR, M_DIST, M_FNX, M_FNY, M_FNZ, M_FTX, M_FTY, M_FTZ, M_GX, M_GY, M_GZ,
                     M_SLIDE, M_TX, M_TY, M_TZ, M_VX, M_VY, M_VZ, M_WX, M_WY, M_WZ, M_X, M_Y, M_Z, Q_C0, Q_C1,
                     Q_C2, Q_C3, Q_DELTA, Q_MASS, Q_MU, Q_NX, Q_NY, Q_NZ, Q_PLANE, Q_PX, Q_PY, Q_PZ, Q_R, Q_RAD,
                     Q_XI0, Q_XI1, Q_XI2, block_span)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def wall_lane_forces(blk, buf, k0, k1, friction, shear_update, dt, law):
    """Wall lanes ``k0:k1``: the SPEC law inlined, the options' loop called (and not compiled for
    ``law=None``), the bounds unsigned (why: :func:`.pair_lanes.lane_forces`)."""
    k0 = np.uint64(k0)
    k1 = np.uint64(k1)
    cap_total, limit_fn = law_options(law)
    if cap_total or limit_fn:
        wall_options_loop(law, blk, buf, k0, k1, friction, shear_update, dt)
    else:
        _wall_lane_forces_loop(blk, buf, k0, k1, friction, shear_update, dt, False, False)


def wall_options_loop(law, blk, buf, k0, k1, friction, shear_update, dt):
    """:func:`wall_lane_forces_with_options` for a ``law`` with options; nothing for ``law=None``
    (see :func:`.contact_law.route_options`)."""


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def wall_lane_forces_with_options(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn):
    """:func:`_wall_lane_forces_loop` with the options as run-time values (not inlined)."""
    _wall_lane_forces_loop(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn)


route_options(wall_options_loop, wall_lane_forces_with_options)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _wall_lane_forces_loop(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn):
    """Contact forces of wall lanes ``k0:k1`` (block ``blk``, inputs and results in ``buf``).

    Both wall shapes are evaluated and one is selected, so the loop compiles to SIMD code. A
    body apart from its wall gets zero results and history; a body through its wall (distance
    <= 0) leaves the history as it is (the caller reports it).
    """
    for k in range(k0, k1):
        x0 = buf[M_X * BATCH + k]
        x1 = buf[M_Y * BATCH + k]
        x2 = buf[M_Z * BATCH + k]
        plane = blk[Q_PLANE * BATCH + k] != 0.0
        px = blk[Q_PX * BATCH + k]
        py = blk[Q_PY * BATCH + k]
        pz = blk[Q_PZ * BATCH + k]
        nx = blk[Q_NX * BATCH + k]
        ny = blk[Q_NY * BATCH + k]
        nz = blk[Q_NZ * BATCH + k]
        wall_r = blk[Q_R * BATCH + k]
        rad = blk[Q_RAD * BATCH + k]
        dist_plane = (x0 - px) * nx + (x1 - py) * ny + (x2 - pz) * nz
        rx = x0 - px
        ry = x1 - py
        rho2 = rx * rx + ry * ry
        inner = wall_r - rad
        inside = (inner > 0.0) & (rho2 < inner * inner)  # clearly inside the cylinder
        rho = math.sqrt(rho2)
        dist_cyl = pick(inside, rad, wall_r - rho)
        off_axis = rho > 0.0
        cx = pick(off_axis, -rx / rho, 0.0)
        cy = pick(off_axis, -ry / rho, 0.0)
        enx = pick(plane, nx, cx)
        eny = pick(plane, ny, cy)
        enz = pick(plane, nz, 0.0)
        dist = pick(plane, dist_plane, dist_cyl)
        apart = dist >= rad
        live = (not apart) & (not (dist <= 0.0))  # a NaN distance gives NaN forces (the run stops)
        delta = rad - dist
        cr = rad - 0.5 * delta
        xi0_in = blk[Q_XI0 * BATCH + k]
        xi1_in = blk[Q_XI1 * BATCH + k]
        xi2_in = blk[Q_XI2 * BATCH + k]
        fn, ft1, ft2, ft3, sl, xi0, xi1, xi2 = contact_force(
            enx, eny, enz, delta, buf[M_VX * BATCH + k], buf[M_VY * BATCH + k], buf[M_VZ * BATCH + k],
            cr * buf[M_WX * BATCH + k], cr * buf[M_WY * BATCH + k], cr * buf[M_WZ * BATCH + k],
            rad, blk[Q_MASS * BATCH + k], blk[Q_C0 * BATCH + k], blk[Q_C1 * BATCH + k],
            blk[Q_C2 * BATCH + k], blk[Q_C3 * BATCH + k], blk[Q_MU * BATCH + k], friction, shear_update, dt,
            xi0_in, xi1_in, xi2_in, cap_total, limit_fn)
        blk[Q_XI0 * BATCH + k] = pick(live, xi0, pick(apart, 0.0, xi0_in))
        blk[Q_XI1 * BATCH + k] = pick(live, xi1, pick(apart, 0.0, xi1_in))
        blk[Q_XI2 * BATCH + k] = pick(live, xi2, pick(apart, 0.0, xi2_in))
        delta_in = blk[Q_DELTA * BATCH + k]
        blk[Q_DELTA * BATCH + k] = pick(live, delta, pick(apart, 0.0, delta_in))
        fnx = fn * enx
        fny = fn * eny
        fnz = fn * enz
        buf[M_FNX * BATCH + k] = pick(live, fnx, 0.0)
        buf[M_FNY * BATCH + k] = pick(live, fny, 0.0)
        buf[M_FNZ * BATCH + k] = pick(live, fnz, 0.0)
        buf[M_GX * BATCH + k] = pick(live, fnx + ft1, 0.0)
        buf[M_GY * BATCH + k] = pick(live, fny + ft2, 0.0)
        buf[M_GZ * BATCH + k] = pick(live, fnz + ft3, 0.0)
        buf[M_TX * BATCH + k] = pick(live, eny * ft3 - enz * ft2, 0.0)
        buf[M_TY * BATCH + k] = pick(live, enz * ft1 - enx * ft3, 0.0)
        buf[M_TZ * BATCH + k] = pick(live, enx * ft2 - eny * ft1, 0.0)
        buf[M_FTX * BATCH + k] = pick(live, ft1, 0.0)
        buf[M_FTY * BATCH + k] = pick(live, ft2, 0.0)
        buf[M_FTZ * BATCH + k] = pick(live, ft3, 0.0)
        buf[M_SLIDE * BATCH + k] = pick((live & sl), 1.0, 0.0)
        buf[M_CR * BATCH + k] = cr
        buf[M_DIST * BATCH + k] = dist
        buf[M_ADDS * BATCH + k] = pick(apart, 0.0, 1.0)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def walls_of_chunk(b0, b1, x, v, w, wstore, wall_off, wall_list, wall_body, wfn, wft, wslide, buf,
                    friction, shear_update, dt, law, max_overlap, store, f, tq, err, errval):
    """Add the wall contacts of bodies ``b0:b1`` (after all their pairs), body by body and each
    body's walls in wall order. A call of its own, once per chunk and step, not inlined into the
    step: 5 s less cold JIT at the same speed (paired A/B 0.991 on one thread, 0.983 on two; the
    pair walk, made a call the same way, was 1.2x slower and stays inlined)."""
    # the bodies' arrays flat: a row at 3 b, not b times a stride numba only knows at run time
    xf, vf, wf, ff, tqf = x.reshape(-1), v.reshape(-1), w.reshape(-1), f.reshape(-1), tq.reshape(-1)
    one = np.uint64(1)
    two = np.uint64(2)
    e = np.uint64(wall_off[b0])
    e_end = np.uint64(wall_off[b1])
    while e < e_end:
        base, row, k0, k1 = block_span(e, e_end)
        blk = wstore[row]
        for k in range(k0, k1):
            r = np.uint64(3) * np.uint64(wall_body[base + k])
            buf[M_X * BATCH + k] = xf[r]
            buf[M_Y * BATCH + k] = xf[r + one]
            buf[M_Z * BATCH + k] = xf[r + two]
            buf[M_VX * BATCH + k] = vf[r]
            buf[M_VY * BATCH + k] = vf[r + one]
            buf[M_VZ * BATCH + k] = vf[r + two]
            buf[M_WX * BATCH + k] = wf[r]
            buf[M_WY * BATCH + k] = wf[r + one]
            buf[M_WZ * BATCH + k] = wf[r + two]
        wall_lane_forces(blk, buf, k0, k1, friction, shear_update, dt, law)
        for k in range(k0, k1):
            if buf[M_ADDS * BATCH + k] == 0.0:
                continue
            b = np.uint64(wall_body[base + k])
            dist = buf[M_DIST * BATCH + k]
            if dist <= 0.0:
                err[b] = ERR_THROUGH_WALL
                errval[b] = dist
                continue
            delta = blk[Q_DELTA * BATCH + k]
            rad = blk[Q_RAD * BATCH + k]
            if delta > max_overlap * rad and err[b] == ERR_NONE:
                err[b] = ERR_OVERLAP
                errval[b] = delta / rad
            cr = buf[M_CR * BATCH + k]
            r = np.uint64(3) * b
            ff[r] += buf[M_GX * BATCH + k]
            ff[r + one] += buf[M_GY * BATCH + k]
            ff[r + two] += buf[M_GZ * BATCH + k]
            tqf[r] += -cr * buf[M_TX * BATCH + k]
            tqf[r + one] += -cr * buf[M_TY * BATCH + k]
            tqf[r + two] += -cr * buf[M_TZ * BATCH + k]
        if store:
            for k in range(k0, k1):
                if buf[M_ADDS * BATCH + k] != 0.0 and buf[M_DIST * BATCH + k] <= 0.0:
                    continue  # through the wall: left as it was (the run stops)
                b = np.uint64(wall_body[base + k])
                wi = np.uint64(wall_list[base + k])
                wfn[b, wi, 0] = buf[M_FNX * BATCH + k]
                wfn[b, wi, 1] = buf[M_FNY * BATCH + k]
                wfn[b, wi, 2] = buf[M_FNZ * BATCH + k]
                wft[b, wi, 0] = buf[M_FTX * BATCH + k]
                wft[b, wi, 1] = buf[M_FTY * BATCH + k]
                wft[b, wi, 2] = buf[M_FTZ * BATCH + k]
                wslide[b, wi] = buf[M_SLIDE * BATCH + k] != 0.0
        e = base + k1


@njit(cache=True, error_model="numpy")
def build_wall_list(x, rad, wall_type, wall_p, wall_n, wall_r, wdelta, skin):
    """Per-body index of the walls a body can touch before the next neighbour-list build.

    A body moves less than half the skin between builds, so a wall farther than ``r + skin``
    from its surface now cannot be reached; bodies touching a wall are always listed. Body k's
    walls are ``wall_list[wall_off[k]:wall_off[k+1]]``, in wall order.
    """
    n = x.shape[0]
    nw = wall_type.shape[0]
    off = np.zeros(n + 1, np.int64)
    near = np.zeros((n, nw), np.bool_)
    for k in range(n):
        for wi in range(nw):
            if wall_type[wi] == WALL_PLANE:
                dist = ((x[k, 0] - wall_p[wi, 0]) * wall_n[wi, 0] + (x[k, 1] - wall_p[wi, 1]) * wall_n[wi, 1]
                        + (x[k, 2] - wall_p[wi, 2]) * wall_n[wi, 2])
            else:
                rx = x[k, 0] - wall_p[wi, 0]
                ry = x[k, 1] - wall_p[wi, 1]
                dist = wall_r[wi] - math.sqrt(rx * rx + ry * ry)
            # (not dist >= ...) also lists a body with a non-finite position: the step reports it
            near[k, wi] = not (dist >= rad[k] + skin) or wdelta[k, wi] > 0.0
            if near[k, wi]:
                off[k + 1] += 1
    for k in range(n):
        off[k + 1] += off[k]
    walls = np.empty(off[n], np.int64)
    for k in range(n):
        e = off[k]
        for wi in range(nw):
            if near[k, wi]:
                walls[e] = wi
                e += 1
    return off, walls
