"""A cycle counter that compiled kernels can read, to time each thread's share of a step.

``cycles()`` reads the processor's time-stamp counter on x86-64 (LLVM's ``readcyclecounter``,
one ``rdtsc`` instruction, a few nanoseconds; on the processors this project runs on the counter
ticks at a constant rate whatever the clock speed, flag ``constant_tsc``). Elsewhere it returns 0
(on some ARM systems the cycle counter traps in user code), and callers then do without timings.
"""

from __future__ import annotations

import platform

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.extending import intrinsic

#: Whether :func:`cycles` reads a counter here (False: it returns 0).
HAS_CYCLE_COUNTER = platform.machine().lower() in ("x86_64", "amd64")


@intrinsic
def cycles(typingctx):
    """The time-stamp counter (x86-64) or 0, as an unsigned 64-bit integer."""
    sig = types.uint64()

    def codegen(context, builder, signature, args):
        if not HAS_CYCLE_COUNTER:
            return context.get_constant(types.uint64, 0)
        fnty = ir.FunctionType(ir.IntType(64), [])
        counter = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(counter, [])

    return sig, codegen
