"""The contact law of the Numba backend: the Hertz-Mindlin force of one contact (SPEC section 2).

Conventions follow LIGGGHTS ``pair gran model hertz tangential history``: for a pair (i, j) the
unit normal ``en`` points from j to i, lever arms are ``cr = r - delta/2``, the shear
displacement is incremented by the relative tangential velocity times dt and then projected onto
the contact plane, the Coulomb test compares the spring force ``kt |xi|`` with ``mu |Fn|``
(``Fn`` including damping), and a sliding contact has no tangential damping. The options of
:class:`granfail.SimulatorOptions` (``tangential_cap``, ``limit_damping``) change the last two points.
"""

from __future__ import annotations

import math

from numba import njit, types
from numba.core.extending import overload

from .branchless import pick


def law_options(law):
    """``(cap_total, limit_fn)`` of a kernel's ``law`` argument: ``None`` for the SPEC law (both
    false, known when the kernel compiles) or the pair of booleans. Passing ``None`` rather than
    ``(False, False)`` gives the kernels another type, for which the options' loops are not
    compiled at all (see :func:`.pair_lanes.options_loop`)."""


@overload(law_options, inline="always")
def _law_options(law):
    if isinstance(law, types.NoneType):
        return lambda law: (False, False)
    return lambda law: (law[0], law[1])


def route_options(stub, loop):
    """Make ``stub(law, blk, buf, k0, k1, friction, shear_update, dt)`` call the options' lane
    loop ``loop(blk, buf, k0, k1, friction, shear_update, dt, cap_total, limit_fn)`` for a
    ``law`` with options, and compile to nothing for ``law=None`` (the SPEC law never calls it):
    so that runs of the SPEC law do not compile the options' loops."""

    @overload(stub)
    def _route(law, blk, buf, k0, k1, friction, shear_update, dt):
        if isinstance(law, types.NoneType):
            return lambda law, blk, buf, k0, k1, friction, shear_update, dt: None
        return lambda law, blk, buf, k0, k1, friction, shear_update, dt: loop(
            blk, buf, k0, k1, friction, shear_update, dt, law[0], law[1])

    return stub


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def contact_force(enx, eny, enz, delta, vrx, vry, vrz, wsx, wsy, wsz, reff, meff, c0, c1, c2, c3, mu,
             friction, shear_update, dt, xi0, xi1, xi2, cap_total, limit_fn):
    """Hertz-Mindlin force of one contact.

    ``ws`` is ``cri * omega_i + crj * omega_j``; ``xi`` is the shear history; ``c0..c3`` are the
    pair-table coefficients ``(4/3 Y*, 8 G*, -2 sqrt(5/6) beta sqrt(2 Y*), -2 sqrt(5/6) beta
    sqrt(8 G*))`` so that ``kn = c0 sqrt(R* d)``, ``kt = c1 sqrt(R* d)`` and the damping
    coefficients ``gamma = c2|c3 sqrt(sqrt(R* d) m*)`` (the SPEC formulas, rearranged to take
    one square root for both). Returns the normal force magnitude, the tangential force vector on
    body i, the sliding flag and the updated shear history (scalars: no array views in the hot loop).

    ``cap_total`` and ``limit_fn`` are the options of :class:`granfail.SimulatorOptions`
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
        fn = pick(fn < 0.0, 0.0, fn)  # (a NaN stays NaN: the run stops)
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
        xi0 = pick(sliding, -ft1 * inv_kt, xi0)
        xi1 = pick(sliding, -ft2 * inv_kt, xi1)
        xi2 = pick(sliding, -ft3 * inv_kt, xi2)
        return fn, ft1, ft2, ft3, sliding, xi0, xi1, xi2
    ft_shear = kt * math.sqrt(xi0 * xi0 + xi1 * xi1 + xi2 * xi2)
    # Coulomb cap without a branch (a quarter of the contacts of a settled bed slide, in no
    # predictable order): ratio = 1 exactly while sticking (x / x), the cap while sliding; the
    # floor of the denominator only matters when both forces are zero, where the spring is too.
    sliding = ft_shear > ft_friction
    ratio = ft_friction / max(ft_shear, ft_friction, 1e-300)
    damping = pick(sliding, 0.0, gammat)
    ft1 = -kt * xi0 * ratio - damping * vtr1
    ft2 = -kt * xi1 * ratio - damping * vtr2
    ft3 = -kt * xi2 * ratio - damping * vtr3
    xi0 *= ratio
    xi1 *= ratio
    xi2 *= ratio
    return fn, ft1, ft2, ft3, sliding, xi0, xi1, xi2
