"""Pair contacts in lanes: gather the bodies of a block of pairs, compute their forces, add them up.

The pairs are summed into the bodies in pair order (see :mod:`.step` for why that order makes
results independent of the thread count).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .branchless import pick
from .codes import ERR_COINCIDENT, ERR_OVERLAP
from .contact_law import contact_force, law_options, route_options
from .stores import (BATCH, L_ADDS, L_CRI, L_CRJ, L_DX, L_DY, L_DZ, L_FNX, L_FNY, L_FNZ, L_FTX, L_FTY, L_FTZ,
                     L_GX, L_GY, L_GZ, L_RATIO, L_SLIDE, L_TX, L_TY, L_TZ, L_VRX, L_VRY, L_VRZ, L_WIX, L_WIY,
                     L_WIZ, L_WJX, L_WJY, L_WJZ, P_C0, P_C1, P_C2, P_C3, P_DELTA, P_INV_RMIN, P_MEFF, P_MU,
                     P_OWN, P_RADSUM, P_REFF, P_RI, P_RJ, P_XI0, P_XI1, P_XI2)


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def add_pair(i, j, res, acc, ff, tqf, err, errval, max_overlap):
    """Add the result ``res`` of the pair (i, j) (lane results, see :func:`lane_forces`) to body j and
    to ``acc``, body i's force and torque held in registers (see :func:`hold`); flag an
    overlap. Returns the new ``acc``. ``ff``, ``tqf`` are the force and torque arrays flat (see
    :func:`gather_lane` for why), ``i`` and ``j`` unsigned."""
    gx, gy, gz, tor1, tor2, tor3, cri, crj, ratio = res
    if ratio > max_overlap:  # (inf: coincident centres)
        code = ERR_COINCIDENT if ratio == np.inf else ERR_OVERLAP
        err[i] = code
        err[j] = code
        errval[i] = ratio
        errval[j] = ratio
    e = np.uint64(3) * j
    ff[e] -= gx
    ff[e + np.uint64(1)] -= gy
    ff[e + np.uint64(2)] -= gz
    tqf[e] += -crj * tor1
    tqf[e + np.uint64(1)] += -crj * tor2
    tqf[e + np.uint64(2)] += -crj * tor3
    return (acc[0] + gx, acc[1] + gy, acc[2] + gz,
            acc[3] + -cri * tor1, acc[4] + -cri * tor2, acc[5] + -cri * tor3)


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def lane_result(buf, k):
    """What lane k (unsigned) adds to its bodies, for :func:`add_pair`. The offsets are unsigned
    too: a signed sum (an int constant plus an unsigned lane) is an index numba guards against
    wrapping below zero, and those guards were a third of the instructions of the loop that adds
    the lanes to the bodies, which indexes its lanes through a list."""
    k = np.uint64(k)
    return (buf[np.uint64(L_GX * BATCH) + k], buf[np.uint64(L_GY * BATCH) + k], buf[np.uint64(L_GZ * BATCH) + k],
            buf[np.uint64(L_TX * BATCH) + k], buf[np.uint64(L_TY * BATCH) + k], buf[np.uint64(L_TZ * BATCH) + k],
            buf[np.uint64(L_CRI * BATCH) + k], buf[np.uint64(L_CRJ * BATCH) + k],
            buf[np.uint64(L_RATIO * BATCH) + k])


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def hold(k, ff, tqf):
    """Body k's force and torque (``ff``, ``tqf`` flat, k unsigned), to be summed in registers
    while its pairs are walked (its pairs are consecutive and nothing else adds to it meanwhile:
    the same sums in the same order as adding in memory; measured 2x faster than adding in
    memory after a batch)."""
    e = np.uint64(3) * k
    return (ff[e], ff[e + np.uint64(1)], ff[e + np.uint64(2)],
            tqf[e], tqf[e + np.uint64(1)], tqf[e + np.uint64(2)])


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def switch_held(change, fresh, acc):
    """``fresh`` (a body's force and torque just read, see :func:`hold`) where ``change``, else
    ``acc``: selects, not a branch."""
    return (pick(change, fresh[0], acc[0]), pick(change, fresh[1], acc[1]), pick(change, fresh[2], acc[2]),
            pick(change, fresh[3], acc[3]), pick(change, fresh[4], acc[4]), pick(change, fresh[5], acc[5]))


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def put(k, acc, ff, tqf):
    """Store what :func:`hold` took from body k."""
    e = np.uint64(3) * k
    ff[e] = acc[0]
    ff[e + np.uint64(1)] = acc[1]
    ff[e + np.uint64(2)] = acc[2]
    tqf[e] = acc[3]
    tqf[e + np.uint64(1)] = acc[4]
    tqf[e + np.uint64(2)] = acc[5]



@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def add_row(k, p, side, pg, ff, tqf, err, errval, max_overlap):
    """Add the stored result of a chunk-crossing pair p to body k (``side`` 0: k is i, 1: k is
    j; ``ff``, ``tqf`` flat, k unsigned)."""
    ratio = pg[p, 8]  # overlap / smaller radius; 0 when apart, inf for coincident centres
    if ratio <= 0.0:
        return
    if ratio == np.inf:
        err[k] = ERR_COINCIDENT
        errval[k] = ratio
        return
    if ratio > max_overlap:
        err[k] = ERR_OVERLAP
        errval[k] = ratio
    e = np.uint64(3) * k
    if side == 0:
        ff[e] += pg[p, 0]
        ff[e + np.uint64(1)] += pg[p, 1]
        ff[e + np.uint64(2)] += pg[p, 2]
        tqf[e] += -pg[p, 6] * pg[p, 3]
        tqf[e + np.uint64(1)] += -pg[p, 6] * pg[p, 4]
        tqf[e + np.uint64(2)] += -pg[p, 6] * pg[p, 5]
    else:
        ff[e] -= pg[p, 0]
        ff[e + np.uint64(1)] -= pg[p, 1]
        ff[e + np.uint64(2)] -= pg[p, 2]
        tqf[e] += -pg[p, 7] * pg[p, 3]
        tqf[e + np.uint64(1)] += -pg[p, 7] * pg[p, 4]
        tqf[e + np.uint64(2)] += -pg[p, 7] * pg[p, 5]



@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def gather_lane(buf, k, i, j, xf, vf, wf):
    """Inputs of the pair (i, j) (unsigned) in lane k: centre offset, relative velocity, both
    spins. The bodies' arrays come flat (``xf`` is ``x.reshape(-1)``, ...): body i's row starts
    at ``3 i``, a shift and an add, where a 2-D array's row needs its stride (a run-time value
    to numba) loaded and multiplied."""
    a = np.uint64(3) * i
    b = np.uint64(3) * j
    one = np.uint64(1)
    two = np.uint64(2)
    buf[L_DX * BATCH + k] = xf[a] - xf[b]
    buf[L_DY * BATCH + k] = xf[a + one] - xf[b + one]
    buf[L_DZ * BATCH + k] = xf[a + two] - xf[b + two]
    buf[L_VRX * BATCH + k] = vf[a] - vf[b]
    buf[L_VRY * BATCH + k] = vf[a + one] - vf[b + one]
    buf[L_VRZ * BATCH + k] = vf[a + two] - vf[b + two]
    buf[L_WIX * BATCH + k] = wf[a]
    buf[L_WIY * BATCH + k] = wf[a + one]
    buf[L_WIZ * BATCH + k] = wf[a + two]
    buf[L_WJX * BATCH + k] = wf[b]
    buf[L_WJY * BATCH + k] = wf[b + one]
    buf[L_WJZ * BATCH + k] = wf[b + two]


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def lane_forces(blk, buf, k0, k1, friction, shear_update, dt, law, snapshot):
    """Contact forces of lanes ``k0:k1`` (see :func:`_lane_forces_loop`), with the
    SPEC law compiled in as constants where no contact-law option is on: a run-time test of an
    option inside the loop stops it from vectorising (measured 15-20 % slower), and the options'
    loop is a call of its own, compiled once, not inlined into every caller, and not compiled
    at all for ``law=None`` (see :func:`.contact_law.law_options`). The lane bounds are made
    unsigned here, whatever the caller passes, so that the options' loop has one signature (a
    signed and an unsigned caller compiled it twice, and the step took ~10 s longer to JIT).

    ``snapshot`` (a constant where inlined) says whether the lanes' snapshot results (normal and
    tangential force, sliding) are written too; the steps no snapshot can see skip those 7
    stores per lane (the options' loop always writes them)."""
    k0 = np.uint64(k0)
    k1 = np.uint64(k1)
    cap_total, limit_fn = law_options(law)
    if cap_total or limit_fn:
        options_loop(law, blk, buf, k0, k1, friction, shear_update, dt)
    else:
        _lane_forces_loop(blk, buf, k0, k1, friction, shear_update, dt, False, False, snapshot)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def lane_forces_called(blk, buf, k0, k1, friction, shear_update, dt, law):
    """:func:`lane_forces` with the snapshot results written, as a call of its own, compiled once,
    for the lanes where a call costs nothing that shows: the crossing pairs (3 % of a column's
    pairs with two threads; inlined there too, the lane loop was a second copy in the step,
    seconds of cold JIT) and the walk's lanes at the steps a snapshot can see."""
    lane_forces(blk, buf, k0, k1, friction, shear_update, dt, law, True)


def options_loop(law, blk, buf, k0, k1, friction, shear_update, dt):
    """:func:`lane_forces_with_options` for a ``law`` with options; nothing for ``law=None``
    (see :func:`.contact_law.route_options`)."""


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def lane_forces_with_options(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn):
    """:func:`_lane_forces_loop` with the options as run-time values (not inlined)."""
    _lane_forces_loop(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn, True)


route_options(options_loop, lane_forces_with_options)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _lane_forces_loop(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn, snapshot):
    """Contact forces of lanes ``k0:k1`` (block ``blk``, gathered inputs and results in ``buf``).

    A lane whose surfaces are apart gets zero results and, if its pair is computed here
    (``P_OWN``), zero history; coincident centres give the ratio inf (the caller reports it) and
    leave the history as it is. Selects, not branches, so the loop compiles to SIMD code.
    """
    for k in range(k0, k1):
        dx = buf[L_DX * BATCH + k]
        dy = buf[L_DY * BATCH + k]
        dz = buf[L_DZ * BATCH + k]
        r2 = dx * dx + dy * dy + dz * dz
        radsum = blk[P_RADSUM * BATCH + k]
        own = blk[P_OWN * BATCH + k] != 0.0
        apart = r2 >= radsum * radsum
        coincident = own & (r2 == 0.0)
        # (written as "not apart", not "r2 < ...": a NaN distance must give a NaN force, which
        # stops the run, not a quiet zero)
        live = own & (not apart) & (r2 != 0.0)
        keep = not (own & apart)  # history stays (not ours, or coincident)
        r = math.sqrt(r2)
        rinv = 1.0 / r
        enx = dx * rinv
        eny = dy * rinv
        enz = dz * rinv
        delta = radsum - r
        cri = blk[P_RI * BATCH + k] - 0.5 * delta
        crj = blk[P_RJ * BATCH + k] - 0.5 * delta
        xi0_in = blk[P_XI0 * BATCH + k]
        xi1_in = blk[P_XI1 * BATCH + k]
        xi2_in = blk[P_XI2 * BATCH + k]
        fn, ft1, ft2, ft3, sl, xi0, xi1, xi2 = contact_force(
            enx, eny, enz, delta, buf[L_VRX * BATCH + k], buf[L_VRY * BATCH + k], buf[L_VRZ * BATCH + k],
            cri * buf[L_WIX * BATCH + k] + crj * buf[L_WJX * BATCH + k],
            cri * buf[L_WIY * BATCH + k] + crj * buf[L_WJY * BATCH + k],
            cri * buf[L_WIZ * BATCH + k] + crj * buf[L_WJZ * BATCH + k],
            blk[P_REFF * BATCH + k], blk[P_MEFF * BATCH + k], blk[P_C0 * BATCH + k], blk[P_C1 * BATCH + k],
            blk[P_C2 * BATCH + k], blk[P_C3 * BATCH + k], blk[P_MU * BATCH + k], friction, shear_update, dt,
            xi0_in, xi1_in, xi2_in, cap_total, limit_fn)
        blk[P_XI0 * BATCH + k] = pick(live, xi0, pick(keep, xi0_in, 0.0))
        blk[P_XI1 * BATCH + k] = pick(live, xi1, pick(keep, xi1_in, 0.0))
        blk[P_XI2 * BATCH + k] = pick(live, xi2, pick(keep, xi2_in, 0.0))
        delta_in = blk[P_DELTA * BATCH + k]
        blk[P_DELTA * BATCH + k] = pick(live, delta, pick(coincident, radsum, pick(keep, delta_in, 0.0)))
        fnx = pick(live, fn * enx, 0.0)
        fny = pick(live, fn * eny, 0.0)
        fnz = pick(live, fn * enz, 0.0)
        ft1 = pick(live, ft1, 0.0)
        ft2 = pick(live, ft2, 0.0)
        ft3 = pick(live, ft3, 0.0)
        if snapshot:
            buf[L_FNX * BATCH + k] = fnx
            buf[L_FNY * BATCH + k] = fny
            buf[L_FNZ * BATCH + k] = fnz
            buf[L_FTX * BATCH + k] = ft1
            buf[L_FTY * BATCH + k] = ft2
            buf[L_FTZ * BATCH + k] = ft3
            buf[L_SLIDE * BATCH + k] = pick(live & sl, 1.0, 0.0)
        buf[L_GX * BATCH + k] = fnx + ft1
        buf[L_GY * BATCH + k] = fny + ft2
        buf[L_GZ * BATCH + k] = fnz + ft3
        # en x Ft and the lever arms, not the torques: the products -cr (en x Ft) are formed where
        # they are added (see add_pair, add_row, _walls_of_body), so that with fused
        # multiply-adds every path rounds alike
        buf[L_TX * BATCH + k] = pick(live, eny * ft3 - enz * ft2, 0.0)
        buf[L_TY * BATCH + k] = pick(live, enz * ft1 - enx * ft3, 0.0)
        buf[L_TZ * BATCH + k] = pick(live, enx * ft2 - eny * ft1, 0.0)
        buf[L_CRI * BATCH + k] = pick(live, cri, 0.0)
        buf[L_CRJ * BATCH + k] = pick(live, crj, 0.0)
        # (times the inverse: the ratio only guards the overlap limit, and a division is costly)
        buf[L_RATIO * BATCH + k] = pick(live, delta * blk[P_INV_RMIN * BATCH + k], pick(coincident, np.inf, 0.0))
        buf[L_ADDS * BATCH + k] = pick(live | coincident | (not own), 1.0, 0.0)


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def store_lane(buf, k, p, pfn, pft, pslide):
    """Snapshot results of lane k for pair p."""
    pfn[p, 0] = buf[L_FNX * BATCH + k]
    pfn[p, 1] = buf[L_FNY * BATCH + k]
    pfn[p, 2] = buf[L_FNZ * BATCH + k]
    pft[p, 0] = buf[L_FTX * BATCH + k]
    pft[p, 1] = buf[L_FTY * BATCH + k]
    pft[p, 2] = buf[L_FTZ * BATCH + k]
    pslide[p] = buf[L_SLIDE * BATCH + k] != 0.0
