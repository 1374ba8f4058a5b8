"""Memory layout of the Numba backend's pair and wall stores, and packing them (SPEC-free bookkeeping).

Pairs and wall contacts are computed in lanes of :data:`BATCH` (SIMD code, see
:mod:`.pair_lanes` and :mod:`.wall_lanes`): their constants and contact history live field by
field in blocks (the stores), and each step the bodies' data is gathered into a lane buffer.
This module names the fields of blocks and lane buffers and converts between stores and
per-pair / per-body arrays.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .codes import WALL_PLANE

#: Columns of the row a chunk-crossing pair leaves for its bodies (scratch, rewritten every
#: step): force on i (3), en x Ft (3), lever arms of i and j (2), overlap / smaller radius (1;
#: inf for coincident centres).
PG_WIDTH = 9


#: The pairs are computed in lanes of ``BATCH``: pair p is lane ``p % BATCH`` of block
#: ``p // BATCH``. A block keeps its pairs' constants and contact history field by field (field
#: f of lane k at ``f * BATCH + k`` of the block's row in ``pstore``); each step the bodies'
#: positions and velocities are gathered into a lane buffer of the same shape, the contact
#: arithmetic runs over the lanes in a loop without branches (SIMD code: a pair apart is computed
#: too and its result discarded by a select), and the results are added to the bodies in pair
#: order. Measured on the settled 2,400-bead column (8,149 listed pairs, 4,553 touching): the
#: vectorised arithmetic of all listed pairs ~55 us per step, the gather ~30 us; gathering only
#: the touching pairs with their constants and history (no persistent blocks) moved more data
#: than the arithmetic saved, and was no faster than scalar code.
BATCH = 64
# fields of a block (persistent): pair constants (set at each neighbour-list build), whether the
# pair is computed in its chunk's walk (0 for pairs computed ahead, see step.run_steps), history
P_RADSUM, P_REFF, P_MEFF, P_C0, P_C1, P_C2, P_C3, P_MU, P_RI, P_RJ, P_INV_RMIN, P_OWN = range(12)
P_XI0, P_XI1, P_XI2, P_DELTA = 12, 13, 14, 15
PAIR_FIELDS = 16
# fields of the lane buffer (rewritten every step): inputs gathered from the bodies ...
L_DX, L_DY, L_DZ, L_VRX, L_VRY, L_VRZ, L_WIX, L_WIY, L_WIZ, L_WJX, L_WJY, L_WJZ = range(12)
# ... and results: force on i, en x Ft, lever arms, overlap / smaller radius (0 apart, inf for
# coincident centres), then the snapshot results (normal force, tangential force, sliding)
L_GX, L_GY, L_GZ, L_TX, L_TY, L_TZ, L_CRI, L_CRJ, L_RATIO = 12, 13, 14, 15, 16, 17, 18, 19, 20
L_FNX, L_FNY, L_FNZ, L_FTX, L_FTY, L_FTZ, L_SLIDE = 21, 22, 23, 24, 25, 26, 27
# 1 where the lane adds something to a body (touching, coincident, or computed ahead)
L_ADDS = 28
LANE_FIELDS = 29
LANE_MASK = BATCH - 1
LANE_SHIFT = 6  # log2(BATCH)


@njit(cache=True, forceinline=True, _nrt=False, error_model="numpy", fastmath={"contract"})
def block_span(q, q_end):
    """For a walk over entries ``q:q_end`` of a store: the first entry of the block holding q,
    that block's row, and the lanes ``k0:k1`` of it the walk covers."""
    base = q & ~np.uint64(LANE_MASK)
    return base, q >> np.uint64(LANE_SHIFT), q - base, min(np.uint64(BATCH), q_end - base)



#: Wall contacts are computed in lanes too: entry e of the per-body wall list (body
#: ``wall_body[e]``, wall ``wall_list[e]``) is lane ``e % BATCH`` of block ``e // BATCH`` of the
#: wall store, which keeps the wall's geometry, the body's constants and the contact history.
Q_PLANE, Q_PX, Q_PY, Q_PZ, Q_NX, Q_NY, Q_NZ, Q_R = range(8)  # plane (1) or cylinder (0), point, normal, radius
Q_RAD, Q_MASS, Q_C0, Q_C1, Q_C2, Q_C3, Q_MU = 8, 9, 10, 11, 12, 13, 14
Q_XI0, Q_XI1, Q_XI2, Q_DELTA = 15, 16, 17, 18
WALL_FIELDS = 19
# fields of the lane buffer for wall contacts: the body's position, velocity and spin, then the
# results: normal force, force on the body, en x Ft, lever arm, distance from the wall,
# tangential force, sliding, whether the lane adds anything
M_X, M_Y, M_Z, M_VX, M_VY, M_VZ, M_WX, M_WY, M_WZ, M_FNX, M_FNY, M_FNZ = range(12)
M_GX, M_GY, M_GZ, M_TX, M_TY, M_TZ, M_CR, M_DIST, M_FTX, M_FTY, M_FTZ, M_SLIDE, M_ADDS = range(12, 25)


@njit(cache=True)
def blocks_for(nentries):
    """Blocks of ``BATCH`` lanes that hold ``nentries`` entries (at least one block)."""
    return max(1, -(-nentries // BATCH))


@njit(cache=True, error_model="numpy")
def pair_store(pi, pj, rad, mass, mat, coef, mu, pxi, pdelta):
    """The pair store of :func:`.step.run_steps`: per block of ``BATCH`` pairs, field by field,
    each pair's constants (``R*``, ``m*``, the four pair-table coefficients ``coef[mat_i,
    mat_j]``, ``mu``, ``r_i + r_j``, ``r_i``, ``r_j``, ``1 / min(r_i, r_j)``), its history
    ``pxi`` and overlap ``pdelta``, and every pair marked as computed in its chunk's walk.

    The constants are computed with the floating-point operations the contact would otherwise do
    per step (no fast-math here), so results do not change by a bit. One pass in compiled code:
    the same in NumPy took 1.2 ms of a 5 ms rebuild of the 2,400-bead column."""
    npairs = pi.shape[0]
    store = np.zeros((blocks_for(npairs), PAIR_FIELDS * BATCH))
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        ri = rad[i]
        rj = rad[j]
        mi = mass[i]
        mj = mass[j]
        radsum = ri + rj
        b = store[p // BATCH]
        k = p % BATCH
        b[P_RADSUM * BATCH + k] = radsum
        b[P_REFF * BATCH + k] = ri * rj / radsum
        b[P_MEFF * BATCH + k] = mi * mj / (mi + mj)
        for c in range(4):
            b[(P_C0 + c) * BATCH + k] = coef[mat[i], mat[j], c]
        b[P_MU * BATCH + k] = mu[mat[i], mat[j]]
        b[P_RI * BATCH + k] = ri
        b[P_RJ * BATCH + k] = rj
        b[P_INV_RMIN * BATCH + k] = 1.0 / min(ri, rj)
        b[P_OWN * BATCH + k] = 1.0
        for c in range(3):
            b[(P_XI0 + c) * BATCH + k] = pxi[p, c]
        b[P_DELTA * BATCH + k] = pdelta[p]
    return store


def _blank_fields(nfields, nentries):
    """Field-by-entry array for a store of ``nentries`` (padded to whole blocks, at least one)."""
    return np.zeros((nfields, blocks_for(nentries) * BATCH))


def _store_of(fields):
    """The store (one row per block, field by field within it) of a field-by-entry array."""
    nfields, padded = fields.shape
    nblocks = padded // BATCH
    return np.ascontiguousarray(fields.reshape(nfields, nblocks, BATCH).transpose(1, 0, 2)
                                .reshape(nblocks, nfields * BATCH))


def _store_field(store, nfields, field, nentries):
    """Field ``field`` of the first ``nentries`` entries of a store, as a view where possible."""
    return store.reshape(store.shape[0], nfields, BATCH)[:, field, :].ravel()[:nentries]


def mark_own_pairs(pstore, cross):
    """Mark the pairs ``cross`` (computed ahead, see :func:`partition`) in the pair store."""
    view = pstore.reshape(pstore.shape[0], PAIR_FIELDS, BATCH)
    view[:, P_OWN, :] = 1.0
    view[cross // BATCH, P_OWN, cross % BATCH] = 0.0


def unpack_history(pstore, npairs):
    """Shear history ``(npairs, 3)`` and overlaps ``(npairs,)`` from the pair store."""
    xi = np.empty((npairs, 3))
    for c in range(3):
        xi[:, c] = _store_field(pstore, PAIR_FIELDS, P_XI0 + c, npairs)
    return xi, _store_field(pstore, PAIR_FIELDS, P_DELTA, npairs).copy()


def pack_walls(wall_off, wall_list, rad, mass, mat, wall_type, wall_p, wall_n, wall_r, wall_mat, coef, mu,
               wxi, wdelta):
    """The wall store of :func:`.step.run_steps` for the wall list ``wall_off``/``wall_list``
    (see :func:`build_wall_list`), and the body of each entry."""
    body = np.repeat(np.arange(rad.shape[0]), np.diff(wall_off)).astype(np.int64)
    wall = wall_list
    nent = body.shape[0]
    fields = _blank_fields(WALL_FIELDS, nent)
    fields[Q_PLANE, :nent] = wall_type[wall] == WALL_PLANE
    fields[Q_PX:Q_PZ + 1, :nent] = wall_p[wall].T
    fields[Q_NX:Q_NZ + 1, :nent] = wall_n[wall].T
    fields[Q_R, :nent] = wall_r[wall]
    fields[Q_RAD, :nent] = rad[body]
    fields[Q_MASS, :nent] = mass[body]
    fields[Q_C0:Q_C3 + 1, :nent] = coef[mat[body], wall_mat[wall]].T
    fields[Q_MU, :nent] = mu[mat[body], wall_mat[wall]]
    fields[Q_XI0:Q_XI2 + 1, :nent] = wxi[body, wall].T
    fields[Q_DELTA, :nent] = wdelta[body, wall]
    return _store_of(fields), body


def unpack_wall_history(wstore, wall_body, wall_list, wxi, wdelta):
    """Put the wall store's history back into ``wxi`` (n, walls, 3) and ``wdelta`` (n, walls)."""
    nent = wall_body.shape[0]
    wxi[:] = 0.0
    wdelta[:] = 0.0
    for c in range(3):
        wxi[wall_body, wall_list, c] = _store_field(wstore, WALL_FIELDS, Q_XI0 + c, nent)
    wdelta[wall_body, wall_list] = _store_field(wstore, WALL_FIELDS, Q_DELTA, nent)


@njit(cache=True, error_model="numpy")
def carry_pairs(old_i, old_j, old_data, new_i, new_j, n):
    """Rows of ``old_data`` (per-pair history and results) for the new pair list, zero for new pairs.

    Both lists are sorted by ``i * n + j``, so one merge pass finds the pairs that persist.
    """
    out = np.zeros((new_i.shape[0], old_data.shape[1]))
    a = 0
    for b in range(new_i.shape[0]):
        key = new_i[b] * n + new_j[b]
        while a < old_i.shape[0] and old_i[a] * n + old_j[a] < key:
            a += 1
        if a < old_i.shape[0] and old_i[a] * n + old_j[a] == key:
            for c in range(old_data.shape[1]):
                out[b, c] = old_data[a, c]
    return out
