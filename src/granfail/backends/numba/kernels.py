"""Compiled kernels of the Numba backend: neighbour list, contact forces, the step loop.

Conventions follow LIGGGHTS ``pair gran model hertz tangential history`` (SPEC section 2):
for a pair (i, j) the unit normal ``en`` points from j to i, lever arms are
``cr = r - delta/2``, the shear displacement is incremented by the relative tangential velocity
times dt and then projected onto the contact plane, the Coulomb test compares the spring force
``kt |xi|`` with ``mu |Fn|`` (``Fn`` including damping), and a sliding contact has no tangential
damping. Integration is velocity Verlet with the forces evaluated at half-step velocities (the
LAMMPS/LIGGGHTS ``nve/sphere`` order).

Parallelism: the bodies are split into one contiguous chunk per thread; each chunk walks its
own pairs in order and adds each force to both bodies as it goes, and the few pairs that cross
into a later chunk are computed beforehand into rows that their second body adds at the right
place (see :func:`compute_forces`). No two threads write the same memory, and every body sums
the same terms in the same order whatever the number of threads, so results are bit-identical
for any thread count.

Pairs are computed in lanes of :data:`BATCH` (SIMD code): their constants and contact history
live field by field in blocks (the pair store), the bodies' data is gathered into a lane buffer,
the arithmetic runs without branches, and the results are added to the bodies in pair order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# Status codes returned by run_chunk / per-body error codes.
STATUS_DONE = 0
STATUS_REBUILD = 1
STATUS_ERROR = 2

ERR_NONE = 0
ERR_NONFINITE = 1
ERR_OVERLAP = 2
ERR_COINCIDENT = 3
ERR_THROUGH_WALL = 4
FLAG_REBUILD = -1  # not an error: the next drift leaves the neighbour list's validity region

WALL_PLANE = 0
WALL_CYLINDER = 1
#: Columns of the row a chunk-crossing pair leaves for its bodies (scratch, rewritten every
#: step): force on i (3), en x Ft (3), lever arms of i and j (2), overlap / smaller radius (1;
#: inf for coincident centres).
PG_WIDTH = 9


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _contact(enx, eny, enz, delta, vrx, vry, vrz, wsx, wsy, wsz, reff, meff, c0, c1, c2, c3, mu,
             friction, shear_update, dt, xi0, xi1, xi2, cap_total, limit_fn):
    """Hertz-Mindlin force of one contact.

    ``ws`` is ``cri * omega_i + crj * omega_j``; ``xi`` is the shear history; ``c0..c3`` are the
    pair-table coefficients ``(4/3 Y*, 8 G*, -2 sqrt(5/6) beta sqrt(2 Y*), -2 sqrt(5/6) beta
    sqrt(8 G*))`` so that ``kn = c0 sqrt(R* d)``, ``kt = c1 sqrt(R* d)`` and the damping
    coefficients ``gamma = c2|c3 sqrt(sqrt(R* d) m*)`` (the SPEC formulas, rearranged to take
    one square root for both). Returns the normal force magnitude, the tangential force vector on
    body i, the sliding flag and the updated shear history (scalars: no array views in the hot loop).

    ``cap_total`` and ``limit_fn`` are the options of :class:`granfail.scene.ContactModel`
    (``tangential_cap == "total"``, ``limit_damping``); both false is the LIGGGHTS law. They are
    the same for every contact of a call, so the compiler can hoist the tests out of the loops.
    """
    sqrtval = math.sqrt(reff * delta)
    root = math.sqrt(sqrtval * meff)
    kn = c0 * sqrtval
    gamman = c2 * root
    vn = vrx * enx + vry * eny + vrz * enz
    fn = kn * delta - gamman * vn
    if limit_fn:
        fn = fn if fn > 0.0 else 0.0  # (a NaN stays NaN: the run stops)
    if not friction:
        return fn, 0.0, 0.0, 0.0, False, 0.0, 0.0, 0.0
    kt = c1 * sqrtval
    gammat = c3 * root
    # relative tangential velocity at the contact point: v_t + en x (cr_i w_i + cr_j w_j)
    vtr1 = vrx - vn * enx + (eny * wsz - enz * wsy)
    vtr2 = vry - vn * eny + (enz * wsx - enx * wsz)
    vtr3 = vrz - vn * enz + (enx * wsy - eny * wsx)
    if shear_update:
        xi0 += vtr1 * dt
        xi1 += vtr2 * dt
        xi2 += vtr3 * dt
        rsht = xi0 * enx + xi1 * eny + xi2 * enz
        xi0 -= rsht * enx
        xi1 -= rsht * eny
        xi2 -= rsht * enz
    ft_friction = mu * abs(fn)
    if cap_total:
        # spring plus damping capped together; on sliding the history is set so that the spring
        # gives the capped force less the damping: kt xi = -(Ft + gammat vt)
        ts1 = -kt * xi0 - gammat * vtr1
        ts2 = -kt * xi1 - gammat * vtr2
        ts3 = -kt * xi2 - gammat * vtr3
        ft_total = math.sqrt(ts1 * ts1 + ts2 * ts2 + ts3 * ts3)
        sliding = ft_total > ft_friction
        ratio = ft_friction / max(ft_total, ft_friction, 1e-300)
        ft1 = ts1 * ratio
        ft2 = ts2 * ratio
        ft3 = ts3 * ratio
        inv_kt = 1.0 / kt
        xi0 = -ft1 * inv_kt if sliding else xi0
        xi1 = -ft2 * inv_kt if sliding else xi1
        xi2 = -ft3 * inv_kt if sliding else xi2
        return fn, ft1, ft2, ft3, sliding, xi0, xi1, xi2
    ft_shear = kt * math.sqrt(xi0 * xi0 + xi1 * xi1 + xi2 * xi2)
    # Coulomb cap without a branch (a quarter of the contacts of a settled bed slide, in no
    # predictable order): ratio = 1 exactly while sticking (x / x), the cap while sliding; the
    # floor of the denominator only matters when both forces are zero, where the spring is too.
    sliding = ft_shear > ft_friction
    ratio = ft_friction / max(ft_shear, ft_friction, 1e-300)
    damping = 0.0 if sliding else gammat
    ft1 = -kt * xi0 * ratio - damping * vtr1
    ft2 = -kt * xi1 * ratio - damping * vtr2
    ft3 = -kt * xi2 * ratio - damping * vtr3
    xi0 *= ratio
    xi1 *= ratio
    xi2 *= ratio
    return fn, ft1, ft2, ft3, sliding, xi0, xi1, xi2


#: Columns of the per-pair constants ``pk`` (set at each neighbour-list build, see
#: :func:`pair_constants`, and packed into the pair store by :func:`pack_pairs`): R*, m*, the
#: four pair-table coefficients, mu, r_i + r_j, r_i, r_j, min(r_i, r_j).
PK_WIDTH = 12


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _add_pair(i, j, res, acc, f, tq, err, errval, max_overlap):
    """Add the result ``res`` of the pair (i, j) (lane results, see :func:`_lane_forces`) to body j and
    to ``acc``, body i's force and torque held in registers (see :func:`_hold`); flag an
    overlap. Returns the new ``acc``."""
    gx, gy, gz, tor1, tor2, tor3, cri, crj, ratio = res
    if ratio > max_overlap:  # (inf: coincident centres)
        code = ERR_COINCIDENT if ratio == np.inf else ERR_OVERLAP
        err[i] = code
        err[j] = code
        errval[i] = ratio
        errval[j] = ratio
    f[j, 0] -= gx
    f[j, 1] -= gy
    f[j, 2] -= gz
    tq[j, 0] += -crj * tor1
    tq[j, 1] += -crj * tor2
    tq[j, 2] += -crj * tor3
    return (acc[0] + gx, acc[1] + gy, acc[2] + gz,
            acc[3] + -cri * tor1, acc[4] + -cri * tor2, acc[5] + -cri * tor3)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _hold(k, f, tq):
    """Body k's force and torque, to be summed in registers while its pairs are walked (its
    pairs are consecutive and nothing else adds to it meanwhile: the same sums in the same order
    as adding in memory; measured 2x faster than adding in memory after a batch)."""
    return f[k, 0], f[k, 1], f[k, 2], tq[k, 0], tq[k, 1], tq[k, 2]


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _put(k, acc, f, tq):
    """Store what :func:`_hold` took from body k."""
    f[k, 0] = acc[0]
    f[k, 1] = acc[1]
    f[k, 2] = acc[2]
    tq[k, 0] = acc[3]
    tq[k, 1] = acc[4]
    tq[k, 2] = acc[5]


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _start_body(k, f, tq, err, errval, mass, gravity, ext0, extrate, ext_t0, time):
    """Gravity and the external force on body k; no torque and no error yet."""
    f[k, 0] = mass[k] * gravity[0]
    f[k, 1] = mass[k] * gravity[1]
    f[k, 2] = mass[k] * gravity[2]
    if ext_t0[k] == ext_t0[k]:  # NaN start time means: no external force on this body
        ramp = max(time - ext_t0[k], 0.0)
        f[k, 0] += ext0[k, 0] + extrate[k, 0] * ramp
        f[k, 1] += ext0[k, 1] + extrate[k, 1] * ramp
        f[k, 2] += ext0[k, 2] + extrate[k, 2] * ramp
    tq[k, 0] = 0.0
    tq[k, 1] = 0.0
    tq[k, 2] = 0.0
    err[k] = ERR_NONE
    errval[k] = 0.0


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _add_row(k, p, side, pg, f, tq, err, errval, max_overlap):
    """Add the stored result of a chunk-crossing pair p to body k (``side`` 0: k is i, 1: k is j)."""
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
    if side == 0:
        f[k, 0] += pg[p, 0]
        f[k, 1] += pg[p, 1]
        f[k, 2] += pg[p, 2]
        tq[k, 0] += -pg[p, 6] * pg[p, 3]
        tq[k, 1] += -pg[p, 6] * pg[p, 4]
        tq[k, 2] += -pg[p, 6] * pg[p, 5]
    else:
        f[k, 0] -= pg[p, 0]
        f[k, 1] -= pg[p, 1]
        f[k, 2] -= pg[p, 2]
        tq[k, 0] += -pg[p, 7] * pg[p, 3]
        tq[k, 1] += -pg[p, 7] * pg[p, 4]
        tq[k, 2] += -pg[p, 7] * pg[p, 5]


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
# pair is computed in its chunk's walk (0 for pairs computed ahead, see compute_forces), history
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
_LANE_MASK = BATCH - 1
_LANE_SHIFT = 6  # log2(BATCH)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _block_span(q, q_end):
    """For a walk over entries ``q:q_end`` of a store: the first entry of the block holding q,
    that block's row, and the lanes ``k0:k1`` of it the walk covers."""
    base = q & ~np.uint64(_LANE_MASK)
    return base, q >> np.uint64(_LANE_SHIFT), q - base, min(np.uint64(BATCH), q_end - base)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _gather_lane(buf, k, i, j, x, v, w):
    """Inputs of the pair (i, j) in lane k: centre offset, relative velocity, both spins."""
    buf[L_DX * BATCH + k] = x[i, 0] - x[j, 0]
    buf[L_DY * BATCH + k] = x[i, 1] - x[j, 1]
    buf[L_DZ * BATCH + k] = x[i, 2] - x[j, 2]
    buf[L_VRX * BATCH + k] = v[i, 0] - v[j, 0]
    buf[L_VRY * BATCH + k] = v[i, 1] - v[j, 1]
    buf[L_VRZ * BATCH + k] = v[i, 2] - v[j, 2]
    buf[L_WIX * BATCH + k] = w[i, 0]
    buf[L_WIY * BATCH + k] = w[i, 1]
    buf[L_WIZ * BATCH + k] = w[i, 2]
    buf[L_WJX * BATCH + k] = w[j, 0]
    buf[L_WJY * BATCH + k] = w[j, 1]
    buf[L_WJZ * BATCH + k] = w[j, 2]


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _lane_forces(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn):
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
        fn, ft1, ft2, ft3, sl, xi0, xi1, xi2 = _contact(
            enx, eny, enz, delta, buf[L_VRX * BATCH + k], buf[L_VRY * BATCH + k], buf[L_VRZ * BATCH + k],
            cri * buf[L_WIX * BATCH + k] + crj * buf[L_WJX * BATCH + k],
            cri * buf[L_WIY * BATCH + k] + crj * buf[L_WJY * BATCH + k],
            cri * buf[L_WIZ * BATCH + k] + crj * buf[L_WJZ * BATCH + k],
            blk[P_REFF * BATCH + k], blk[P_MEFF * BATCH + k], blk[P_C0 * BATCH + k], blk[P_C1 * BATCH + k],
            blk[P_C2 * BATCH + k], blk[P_C3 * BATCH + k], blk[P_MU * BATCH + k], friction, shear_update, dt,
            xi0_in, xi1_in, xi2_in, cap_total, limit_fn)
        blk[P_XI0 * BATCH + k] = xi0 if live else (xi0_in if keep else 0.0)
        blk[P_XI1 * BATCH + k] = xi1 if live else (xi1_in if keep else 0.0)
        blk[P_XI2 * BATCH + k] = xi2 if live else (xi2_in if keep else 0.0)
        delta_in = blk[P_DELTA * BATCH + k]
        blk[P_DELTA * BATCH + k] = delta if live else (radsum if coincident else (delta_in if keep else 0.0))
        fnx = fn * enx if live else 0.0
        fny = fn * eny if live else 0.0
        fnz = fn * enz if live else 0.0
        ft1 = ft1 if live else 0.0
        ft2 = ft2 if live else 0.0
        ft3 = ft3 if live else 0.0
        buf[L_FNX * BATCH + k] = fnx
        buf[L_FNY * BATCH + k] = fny
        buf[L_FNZ * BATCH + k] = fnz
        buf[L_FTX * BATCH + k] = ft1
        buf[L_FTY * BATCH + k] = ft2
        buf[L_FTZ * BATCH + k] = ft3
        buf[L_SLIDE * BATCH + k] = 1.0 if (live & sl) else 0.0
        buf[L_GX * BATCH + k] = fnx + ft1
        buf[L_GY * BATCH + k] = fny + ft2
        buf[L_GZ * BATCH + k] = fnz + ft3
        # en x Ft and the lever arms, not the torques: the products -cr (en x Ft) are formed where
        # they are added (see _add_pair, _add_row, _walls_of_body), so that with fused
        # multiply-adds every path rounds alike
        buf[L_TX * BATCH + k] = eny * ft3 - enz * ft2 if live else 0.0
        buf[L_TY * BATCH + k] = enz * ft1 - enx * ft3 if live else 0.0
        buf[L_TZ * BATCH + k] = enx * ft2 - eny * ft1 if live else 0.0
        buf[L_CRI * BATCH + k] = cri if live else 0.0
        buf[L_CRJ * BATCH + k] = crj if live else 0.0
        # (times the inverse: the ratio only guards the overlap limit, and a division is costly)
        buf[L_RATIO * BATCH + k] = delta * blk[P_INV_RMIN * BATCH + k] if live else (np.inf if coincident else 0.0)
        buf[L_ADDS * BATCH + k] = 1.0 if (live | coincident | (not own)) else 0.0


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _store_lane(buf, k, p, pfn, pft, pslide):
    """Snapshot results of lane k for pair p."""
    pfn[p, 0] = buf[L_FNX * BATCH + k]
    pfn[p, 1] = buf[L_FNY * BATCH + k]
    pfn[p, 2] = buf[L_FNZ * BATCH + k]
    pft[p, 0] = buf[L_FTX * BATCH + k]
    pft[p, 1] = buf[L_FTY * BATCH + k]
    pft[p, 2] = buf[L_FTZ * BATCH + k]
    pslide[p] = buf[L_SLIDE * BATCH + k] != 0.0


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


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _wall_lane_forces(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn):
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
        dist_cyl = rad if inside else wall_r - rho
        off_axis = rho > 0.0
        cx = -rx / rho if off_axis else 0.0
        cy = -ry / rho if off_axis else 0.0
        enx = nx if plane else cx
        eny = ny if plane else cy
        enz = nz if plane else 0.0
        dist = dist_plane if plane else dist_cyl
        apart = dist >= rad
        live = (not apart) & (not (dist <= 0.0))  # a NaN distance gives NaN forces (the run stops)
        delta = rad - dist
        cr = rad - 0.5 * delta
        xi0_in = blk[Q_XI0 * BATCH + k]
        xi1_in = blk[Q_XI1 * BATCH + k]
        xi2_in = blk[Q_XI2 * BATCH + k]
        fn, ft1, ft2, ft3, sl, xi0, xi1, xi2 = _contact(
            enx, eny, enz, delta, buf[M_VX * BATCH + k], buf[M_VY * BATCH + k], buf[M_VZ * BATCH + k],
            cr * buf[M_WX * BATCH + k], cr * buf[M_WY * BATCH + k], cr * buf[M_WZ * BATCH + k],
            rad, blk[Q_MASS * BATCH + k], blk[Q_C0 * BATCH + k], blk[Q_C1 * BATCH + k],
            blk[Q_C2 * BATCH + k], blk[Q_C3 * BATCH + k], blk[Q_MU * BATCH + k], friction, shear_update, dt,
            xi0_in, xi1_in, xi2_in, cap_total, limit_fn)
        blk[Q_XI0 * BATCH + k] = xi0 if live else (0.0 if apart else xi0_in)
        blk[Q_XI1 * BATCH + k] = xi1 if live else (0.0 if apart else xi1_in)
        blk[Q_XI2 * BATCH + k] = xi2 if live else (0.0 if apart else xi2_in)
        delta_in = blk[Q_DELTA * BATCH + k]
        blk[Q_DELTA * BATCH + k] = delta if live else (0.0 if apart else delta_in)
        fnx = fn * enx
        fny = fn * eny
        fnz = fn * enz
        buf[M_FNX * BATCH + k] = fnx if live else 0.0
        buf[M_FNY * BATCH + k] = fny if live else 0.0
        buf[M_FNZ * BATCH + k] = fnz if live else 0.0
        buf[M_GX * BATCH + k] = fnx + ft1 if live else 0.0
        buf[M_GY * BATCH + k] = fny + ft2 if live else 0.0
        buf[M_GZ * BATCH + k] = fnz + ft3 if live else 0.0
        buf[M_TX * BATCH + k] = eny * ft3 - enz * ft2 if live else 0.0
        buf[M_TY * BATCH + k] = enz * ft1 - enx * ft3 if live else 0.0
        buf[M_TZ * BATCH + k] = enx * ft2 - eny * ft1 if live else 0.0
        buf[M_FTX * BATCH + k] = ft1 if live else 0.0
        buf[M_FTY * BATCH + k] = ft2 if live else 0.0
        buf[M_FTZ * BATCH + k] = ft3 if live else 0.0
        buf[M_SLIDE * BATCH + k] = 1.0 if (live & sl) else 0.0
        buf[M_CR * BATCH + k] = cr
        buf[M_DIST * BATCH + k] = dist
        buf[M_ADDS * BATCH + k] = 0.0 if apart else 1.0


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _walls_of_chunk(b0, b1, x, v, w, wstore, wall_off, wall_list, wall_body, wfn, wft, wslide, buf,
                    friction, shear_update, dt, cap_total, limit_fn, max_overlap, store, f, tq, err, errval):
    """Add the wall contacts of bodies ``b0:b1`` (after all their pairs), body by body and each
    body's walls in wall order."""
    e = np.uint64(wall_off[b0])
    e_end = np.uint64(wall_off[b1])
    while e < e_end:
        base, row, k0, k1 = _block_span(e, e_end)
        blk = wstore[row]
        for k in range(k0, k1):
            b = np.uint64(wall_body[base + k])
            buf[M_X * BATCH + k] = x[b, 0]
            buf[M_Y * BATCH + k] = x[b, 1]
            buf[M_Z * BATCH + k] = x[b, 2]
            buf[M_VX * BATCH + k] = v[b, 0]
            buf[M_VY * BATCH + k] = v[b, 1]
            buf[M_VZ * BATCH + k] = v[b, 2]
            buf[M_WX * BATCH + k] = w[b, 0]
            buf[M_WY * BATCH + k] = w[b, 1]
            buf[M_WZ * BATCH + k] = w[b, 2]
        _wall_lane_forces(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn)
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
            f[b, 0] += buf[M_GX * BATCH + k]
            f[b, 1] += buf[M_GY * BATCH + k]
            f[b, 2] += buf[M_GZ * BATCH + k]
            tq[b, 0] += -cr * buf[M_TX * BATCH + k]
            tq[b, 1] += -cr * buf[M_TY * BATCH + k]
            tq[b, 2] += -cr * buf[M_TZ * BATCH + k]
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


@njit(cache=True, parallel=True, error_model="numpy", fastmath={"contract"})
def compute_forces(x, v, w, mass, ext0, extrate, ext_t0, gravity, time, dt,
                   pi, pj, pstore, pfn, pft, pslide, pg,
                   chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes, cross_blocks, events,
                   wstore, wall_off, wall_list, wall_body, wfn, wft, wslide,
                   friction, shear_update, cap_total, limit_fn, max_overlap, store, f, tq, err, errval):
    """Forces and torques on every body.

    The bodies are split into contiguous chunks, one per thread (see :func:`partition`). A chunk
    owns its bodies and the pairs whose first body it owns. Pairs whose second body lies in a
    later chunk are computed first, in parallel, into the rows ``pg``; then every chunk, in
    parallel, starts each of its bodies with gravity and the external force, adds the crossing
    pairs it receives, walks its own pairs in order (adding each force to both bodies, or a
    crossing pair's row to its first body), and adds each body's walls last. So every body sums
    the same terms in the same order as one thread walking all pairs does: results are
    bit-identical for any thread count. Pairs are computed in lanes (see :data:`BATCH`; chunk t
    uses the scratch rows ``lanes[t]``, ``cross_blocks[t]`` and ``events[t]``); their history
    lives in ``pstore``. Per-contact results for snapshots are stored only when ``store``.
    """
    nchunks = chunk_body.shape[0] - 1
    for t in prange(nchunks):
        buf = lanes[t]
        blk = cross_blocks[t]
        ev = events[t]
        e = cross_chunk[t]
        e_end = cross_chunk[t + 1]
        while e < e_end:
            # the crossing pairs, a batch at a time, copied into a block of their own
            n = min(BATCH, e_end - e)
            for k in range(n):
                p = np.uint64(cross[e + k])
                src = pstore[p >> np.uint64(_LANE_SHIFT)]
                lane = p & np.uint64(_LANE_MASK)
                for c in range(PAIR_FIELDS):
                    blk[c * BATCH + k] = src[c * BATCH + lane]
                blk[P_OWN * BATCH + k] = 1.0
                _gather_lane(buf, k, np.uint64(pi[p]), np.uint64(pj[p]), x, v, w)
                ev[k] = p
            _lane_forces(blk, buf, 0, n, friction, shear_update, dt, cap_total, limit_fn)
            for k in range(n):
                p = np.uint64(ev[k])
                dst = pstore[p >> np.uint64(_LANE_SHIFT)]
                lane = p & np.uint64(_LANE_MASK)
                for c in range(P_XI0, PAIR_FIELDS):
                    dst[c * BATCH + lane] = blk[c * BATCH + k]
                for c in range(PG_WIDTH):
                    pg[p, c] = buf[(L_GX + c) * BATCH + k]
                if store:
                    _store_lane(buf, k, p, pfn, pft, pslide)
            e += n
    for t in prange(nchunks):
        b0 = np.uint64(chunk_body[t])
        b1 = np.uint64(chunk_body[t + 1])
        buf = lanes[t]
        ev = events[t]
        for k in range(b0, b1):
            _start_body(k, f, tq, err, errval, mass, gravity, ext0, extrate, ext_t0, time)
            for e in range(cross_off[k], cross_off[k + 1]):  # crossing pairs ending here, in order
                _add_row(k, cross_pair[e], 1, pg, f, tq, err, errval, max_overlap)
        q = np.uint64(chunk_pair[t])  # unsigned indices: no negative-index wrap-around code
        q_end = np.uint64(chunk_pair[t + 1])
        while q < q_end:
            # the chunk's pairs in block q // BATCH
            base, row, k0, k1 = _block_span(q, q_end)
            blk = pstore[row]
            for k in range(k0, k1):
                p = base + k
                _gather_lane(buf, k, np.uint64(pi[p]), np.uint64(pj[p]), x, v, w)
            _lane_forces(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn)
            nadds = 0
            for k in range(k0, k1):  # the lanes that add something, without a branch
                ev[nadds] = k
                nadds += 1 if buf[L_ADDS * BATCH + k] != 0.0 else 0
            held = b0  # the body whose force and torque are in acc (when holding)
            holding = False
            acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            for m in range(nadds):
                k = np.uint64(ev[m])
                p = base + k
                i = np.uint64(pi[p])
                j = np.uint64(pj[p])
                if j >= b1:  # computed ahead (crossing into a later chunk): add its row
                    if holding:
                        _put(held, acc, f, tq)
                        holding = False
                    _add_row(i, p, 0, pg, f, tq, err, errval, max_overlap)
                    continue
                if not holding or i != held:
                    if holding:
                        _put(held, acc, f, tq)
                    held = i
                    holding = True
                    acc = _hold(i, f, tq)
                res = (buf[L_GX * BATCH + k], buf[L_GY * BATCH + k], buf[L_GZ * BATCH + k],
                       buf[L_TX * BATCH + k], buf[L_TY * BATCH + k], buf[L_TZ * BATCH + k],
                       buf[L_CRI * BATCH + k], buf[L_CRJ * BATCH + k], buf[L_RATIO * BATCH + k])
                acc = _add_pair(i, j, res, acc, f, tq, err, errval, max_overlap)
            if holding:
                _put(held, acc, f, tq)
            if store:
                for k in range(k0, k1):
                    p = base + k
                    if np.uint64(pj[p]) < b1:
                        _store_lane(buf, k, p, pfn, pft, pslide)
            q = base + k1
        _walls_of_chunk(b0, b1, x, v, w, wstore, wall_off, wall_list, wall_body, wfn, wft, wslide, buf,
                        friction, shear_update, dt, cap_total, limit_fn, max_overlap, store, f, tq, err, errval)


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _flag_nonfinite(k, f, err, errval):
    """Flag body k if its total force is not finite (and it has no other error)."""
    if err[k] == ERR_NONE and not (math.isfinite(f[k, 0]) and math.isfinite(f[k, 1]) and math.isfinite(f[k, 2])):
        err[k] = ERR_NONFINITE
        errval[k] = f[k, 0] + f[k, 1] + f[k, 2]


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _drift_leaves_skin(k, x, v, f, x_ref, inv_mass, dt, hdt, skin_half_sq):
    """Would the next drift take body k more than half the skin from its position at the last
    neighbour-list build?"""
    px = x[k, 0] + dt * (v[k, 0] + hdt * f[k, 0] * inv_mass[k]) - x_ref[k, 0]
    py = x[k, 1] + dt * (v[k, 1] + hdt * f[k, 1] * inv_mass[k]) - x_ref[k, 1]
    pz = x[k, 2] + dt * (v[k, 2] + hdt * f[k, 2] * inv_mass[k]) - x_ref[k, 2]
    return px * px + py * py + pz * pz > skin_half_sq


@njit(cache=True, parallel=True, error_model="numpy", fastmath={"contract"})
def run_chunk(nsteps, step0, dt, skin_half_sq,
              x, v, w, f, tq, x_ref, mass, inv_mass, inv_inertia,
              ext0, extrate, ext_t0, gravity,
              pi, pj, pstore, pfn, pft, pslide, pg,
              chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes, cross_blocks, events,
              wstore, wall_off, wall_list, wall_body, wfn, wft, wslide,
              friction, cap_total, limit_fn, max_overlap, err, errval):
    """Take up to ``nsteps`` velocity-Verlet steps.

    Returns ``(steps_taken, status)``: ``STATUS_DONE``, ``STATUS_REBUILD`` (the next drift would
    move a body more than half the skin from its position at the last neighbour-list build; the
    caller rebuilds and calls again) or ``STATUS_ERROR`` (see ``err``/``errval`` per body).
    Per-contact results for snapshots are stored at the last step only (see
    :func:`compute_forces`); a chunk that returns early for a rebuild is followed by another.
    """
    n = x.shape[0]
    hdt = 0.5 * dt
    # The state may come from a rebuild or a restore: check the first drift here; later steps
    # are checked in the kick loop, in parallel.
    for k in range(n):
        if _drift_leaves_skin(k, x, v, f, x_ref, inv_mass, dt, hdt, skin_half_sq):
            return 0, STATUS_REBUILD
    for s in range(nsteps):
        for k in prange(n):
            for c in range(3):
                v[k, c] += hdt * f[k, c] * inv_mass[k]
                w[k, c] += hdt * tq[k, c] * inv_inertia[k]
                x[k, c] += dt * v[k, c]
        time = (step0 + s + 1) * dt
        compute_forces(x, v, w, mass, ext0, extrate, ext_t0, gravity, time, dt,
                       pi, pj, pstore, pfn, pft, pslide, pg,
                       chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes, cross_blocks, events,
                       wstore, wall_off, wall_list, wall_body, wfn, wft, wslide,
                       friction, nsteps > 0, cap_total, limit_fn, max_overlap, s == nsteps - 1, f, tq, err, errval)
        for k in prange(n):
            _flag_nonfinite(k, f, err, errval)
            for c in range(3):
                v[k, c] += hdt * f[k, c] * inv_mass[k]
                w[k, c] += hdt * tq[k, c] * inv_inertia[k]
            if err[k] == ERR_NONE and _drift_leaves_skin(k, x, v, f, x_ref, inv_mass, dt, hdt, skin_half_sq):
                err[k] = FLAG_REBUILD
        rebuild = False
        for k in range(n):
            if err[k] != ERR_NONE:
                if err[k] != FLAG_REBUILD:
                    return s + 1, STATUS_ERROR
                rebuild = True
                err[k] = ERR_NONE
        if rebuild:
            return s + 1, STATUS_REBUILD
    return nsteps, STATUS_DONE


@njit(cache=True, error_model="numpy")
def build_pairs(x, rad, large, skin):
    """Candidate pairs (i < j, sorted) with centre distance below ``r_i + r_j + skin``.

    Small bodies are binned in a cell grid sized by the largest small body; large bodies (the
    intruder) are tested against every body directly, so they do not inflate the cells.
    """
    n = x.shape[0]
    nsmall = 0
    rmax = 0.0
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for k in range(n):
        if not large[k]:
            nsmall += 1
            rmax = max(rmax, rad[k])
            for c in range(3):
                lo[c] = min(lo[c], x[k, c])
                hi[c] = max(hi[c], x[k, c])
    ci = np.empty(64, np.int64)
    cj = np.empty(64, np.int64)
    count = 0
    if nsmall > 1:
        cell = 2.0 * rmax + skin
        dims = np.empty(3, np.int64)
        for c in range(3):
            dims[c] = int((hi[c] - lo[c]) / cell) + 1
        # keep the grid no larger than a few cells per body (a stray body must not explode it)
        while dims[0] * dims[1] * dims[2] > 8 * nsmall + 64:
            cell *= 1.5
            for c in range(3):
                dims[c] = int((hi[c] - lo[c]) / cell) + 1
        ncell = dims[0] * dims[1] * dims[2]
        cid = np.full(n, -1, np.int64)
        cstart = np.zeros(ncell + 1, np.int64)
        for k in range(n):
            if not large[k]:
                ix = min(int((x[k, 0] - lo[0]) / cell), dims[0] - 1)
                iy = min(int((x[k, 1] - lo[1]) / cell), dims[1] - 1)
                iz = min(int((x[k, 2] - lo[2]) / cell), dims[2] - 1)
                cid[k] = (ix * dims[1] + iy) * dims[2] + iz
                cstart[cid[k] + 1] += 1
        for c in range(ncell):
            cstart[c + 1] += cstart[c]
        fill = cstart[:-1].copy()
        order = np.empty(nsmall, np.int64)
        for k in range(n):
            if cid[k] >= 0:
                order[fill[cid[k]]] = k
                fill[cid[k]] += 1
        for k in range(n):
            if cid[k] < 0:
                continue
            c0 = cid[k]
            iz = c0 % dims[2]
            iy = (c0 // dims[2]) % dims[1]
            ix = c0 // (dims[1] * dims[2])
            for ax in range(max(ix - 1, 0), min(ix + 2, dims[0])):
                for ay in range(max(iy - 1, 0), min(iy + 2, dims[1])):
                    for az in range(max(iz - 1, 0), min(iz + 2, dims[2])):
                        cc = (ax * dims[1] + ay) * dims[2] + az
                        for e in range(cstart[cc], cstart[cc + 1]):
                            m = order[e]
                            if m > k and _within(x, rad, k, m, skin):
                                ci, cj, count = _append(ci, cj, count, k, m)
    for k in range(n):
        if not large[k]:
            continue
        for m in range(n):
            if m == k or (large[m] and m < k):
                continue
            if _within(x, rad, k, m, skin):
                ci, cj, count = _append(ci, cj, count, min(k, m), max(k, m))
    keys = ci[:count] * n + cj[:count]
    idx = np.argsort(keys)
    return ci[:count][idx].copy(), cj[:count][idx].copy()


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _within(x, rad, k, m, skin):
    """Are bodies k and m closer than the neighbour cut-off ``r_k + r_m + skin``?"""
    cut = rad[k] + rad[m] + skin
    d2 = 0.0
    for c in range(3):
        d = x[k, c] - x[m, c]
        d2 += d * d
    return d2 < cut * cut


@njit(cache=True, error_model="numpy")
def _append(ci, cj, count, a, b):
    """Append the pair (a, b), doubling the arrays when full."""
    if count == ci.shape[0]:
        grown_i = np.empty(2 * count, np.int64)
        grown_j = np.empty(2 * count, np.int64)
        grown_i[:count] = ci
        grown_j[:count] = cj
        ci, cj = grown_i, grown_j
    ci[count] = a
    cj[count] = b
    return ci, cj, count + 1


def pair_constants(pi, pj, rad, mass, mat, coef, mu):
    """Per-pair constants (columns: see :data:`PK_WIDTH`), computed with the same floating-point
    operations the contact would otherwise do per step, so results do not change by a bit."""
    ri, rj = rad[pi], rad[pj]
    mi, mj = mass[pi], mass[pj]
    radsum = ri + rj
    pk = np.zeros((pi.shape[0], PK_WIDTH))
    pk[:, 0] = ri * rj / radsum
    pk[:, 1] = mi * mj / (mi + mj)
    pk[:, 2:6] = coef[mat[pi], mat[pj]]
    pk[:, 6] = mu[mat[pi], mat[pj]]
    pk[:, 7] = radsum
    pk[:, 8] = ri
    pk[:, 9] = rj
    pk[:, 10] = np.minimum(ri, rj)
    return pk


def _blank_fields(nfields, nentries):
    """Field-by-entry array for a store of ``nentries`` (padded to whole blocks, at least one)."""
    return np.zeros((nfields, max(1, -(-nentries // BATCH)) * BATCH))


def _store_of(fields):
    """The store (one row per block, field by field within it) of a field-by-entry array."""
    nfields, padded = fields.shape
    nblocks = padded // BATCH
    return np.ascontiguousarray(fields.reshape(nfields, nblocks, BATCH).transpose(1, 0, 2)
                                .reshape(nblocks, nfields * BATCH))


def _store_field(store, nfields, field, nentries):
    """Field ``field`` of the first ``nentries`` entries of a store, as a view where possible."""
    return store.reshape(store.shape[0], nfields, BATCH)[:, field, :].ravel()[:nentries]


def pack_pairs(pk, pxi, pdelta):
    """The pair store of :func:`compute_forces`: per block of ``BATCH`` pairs, the constants
    ``pk`` (see :func:`pair_constants`), the history ``pxi`` and the overlaps ``pdelta``, field
    by field (every pair marked as computed in its chunk's walk)."""
    npairs = pk.shape[0]
    fields = _blank_fields(PAIR_FIELDS, npairs)
    for field, column in ((P_RADSUM, 7), (P_REFF, 0), (P_MEFF, 1), (P_C0, 2), (P_C1, 3), (P_C2, 4),
                          (P_C3, 5), (P_MU, 6), (P_RI, 8), (P_RJ, 9)):
        fields[field, :npairs] = pk[:, column]
    fields[P_INV_RMIN, :npairs] = 1.0 / pk[:, 10]
    fields[P_OWN, :npairs] = 1.0
    fields[P_XI0:P_XI2 + 1, :npairs] = pxi.T
    fields[P_DELTA, :npairs] = pdelta
    return _store_of(fields)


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
    """The wall store of :func:`compute_forces` for the wall list ``wall_off``/``wall_list``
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


def partition(pi, pj, n, nchunks):
    """Split bodies into ``nchunks`` contiguous chunks with about equal numbers of pairs.

    Returns ``(chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes,
    cross_blocks, events)``: chunk t owns bodies ``chunk_body[t]:chunk_body[t+1]`` and pairs
    ``chunk_pair[t]:chunk_pair[t+1]`` (the pairs are sorted by their first body); ``cross`` lists
    the pairs whose second body lies in a later chunk (chunk t's are
    ``cross[cross_chunk[t]:cross_chunk[t+1]]``, an even share), and body k receives
    ``cross_pair[cross_off[k]:cross_off[k+1]]`` (in pair order); ``lanes``, ``cross_blocks``
    and ``events`` are each chunk's scratch rows for :func:`compute_forces`. Mark the crossing
    pairs in the pair store with :func:`mark_own_pairs`.
    """
    npairs = pi.shape[0]
    first = np.searchsorted(pi, np.arange(n + 1))  # first pair whose first body is >= k
    bounds = np.searchsorted(first, np.arange(nchunks + 1) * npairs / max(nchunks, 1))
    bounds[0], bounds[-1] = 0, n
    chunk_body = np.maximum.accumulate(np.minimum(bounds, n)).astype(np.int64)
    chunk_pair = first[chunk_body].astype(np.int64)
    owner = np.searchsorted(chunk_body, np.arange(n), side="right") - 1
    cross = np.flatnonzero(owner[pi] != owner[pj]).astype(np.int64)
    cross_pair = cross[np.argsort(pj[cross], kind="stable")]
    cross_off = np.searchsorted(pj[cross_pair], np.arange(n + 1)).astype(np.int64)
    # any thread may compute any crossing pair (each writes only its own slot and row): share
    # them out evenly
    cross_chunk = (np.arange(nchunks + 1) * cross.shape[0]) // max(nchunks, 1)
    lanes = np.zeros((nchunks, LANE_FIELDS * BATCH))
    cross_blocks = np.zeros((nchunks, PAIR_FIELDS * BATCH))
    events = np.zeros((nchunks, BATCH), np.uint64)
    return chunk_body, chunk_pair, cross, cross_off, cross_pair, cross_chunk, lanes, cross_blocks, events
