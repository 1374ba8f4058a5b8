"""A select that stays a select: ``pick(c, a, b)`` is ``a if c else b`` without a branch.

Numba lowers a conditional expression to branches. Inside the lane loops LLVM turns some of
those branches into conditional stores, which the vectoriser makes masked stores; AMD Zen CPUs
execute a masked store as microcode, many times slower than a plain store (on the settled
column a quarter of the step went to them). ``pick`` emits LLVM's ``select`` instruction: both
values are computed, one is kept, and the loop vectorises to blends and plain stores.
"""

from __future__ import annotations

from numba import types
from numba.core.extending import intrinsic


@intrinsic
def pick(typingctx, cond, a, b):
    """``a if cond else b`` as one ``select`` instruction (``cond`` a boolean, ``a`` and ``b``
    of one numeric type)."""
    if not isinstance(cond, types.Boolean) or a != b:
        return None
    sig = a(cond, a, b)

    def codegen(context, builder, signature, args):
        c, x, y = args
        return builder.select(c, x, y)

    return sig, codegen
