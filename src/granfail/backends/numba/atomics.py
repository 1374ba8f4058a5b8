"""Atomic operations on int64 arrays, and a barrier built from them, for the step's one parallel region.

Numba has no atomics on the CPU. These intrinsics emit LLVM's atomic instructions (sequentially
consistent) on an element of a C-contiguous int64 array. LLVM does not move ordinary loads and
stores across an atomic operation stronger than monotonic, whatever it knows of their aliasing,
so data written before a barrier by one thread is seen after it by the others.

:func:`barrier` lets the threads of a parallel loop wait for each other inside one iteration, so
that a chunk of steps needs one parallel region instead of several per step (each region costs
2.5-4.5 us to start on the 2-vCPU machines measured, BENCHMARKS.md). A thread that waits spins
with the processor's pause hint and, after :data:`SPINS_BEFORE_YIELD` rounds, gives its time slice
away (``sched_yield``) at each round, so that on a machine with more runnable threads than cores
the partner it waits for can run.
"""

from __future__ import annotations

import platform
import sys

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.core.extending import intrinsic

_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")
_LINUX = sys.platform.startswith("linux")

#: Spin rounds (each a pause hint, about 0.03-0.1 us) before a waiting thread yields its time slice
#: at each further round.
SPINS_BEFORE_YIELD = 4000

# Layout of a barrier's int64 array: the arrival count and the generation on cache lines of their
# own (a line is 64 bytes: 8 int64s), then the gate of the region's start (see region_gate).
B_COUNT = 0
B_GENERATION = 8
B_JOINED = 16
B_GATE = 24
BARRIER_WORDS = 32
GATE_CLOSED = 0
GATE_OPEN = 1  # every worker joined: all work together
# GATE_SOLO + w: worker w does all the work alone (the others return)
GATE_SOLO = 2


def _element_pointer(context, builder, signature, args):
    """Pointer to ``arr[idx]``, the intrinsic's first two arguments."""
    arrty, idxty = signature.args[0], signature.args[1]
    ary = context.make_array(arrty)(context, builder, args[0])
    index = context.cast(builder, args[1], idxty, types.intp)
    return cgutils.get_item_pointer(context, builder, arrty, ary, [index], wraparound=False)


def _int64_arg(context, builder, signature, args, k):
    """The intrinsic's argument k as an int64."""
    return context.cast(builder, args[k], signature.args[k], types.int64)


def _int64_element(arr, *integers):
    """Do the types fit an operation on an element of a C-contiguous 1-d int64 array (the array,
    then the index and any values, all integers)?"""
    return (isinstance(arr, types.Array) and arr.dtype == types.int64 and arr.ndim == 1 and arr.layout == "C"
            and all(isinstance(t, types.Integer) for t in integers))


@intrinsic
def atomic_add(typingctx, arr, idx, value):
    """``arr[idx] += value`` atomically; returns the value before the addition."""
    if not _int64_element(arr, idx, value):
        return None
    sig = types.int64(arr, idx, value)

    def codegen(context, builder, signature, args):
        ptr = _element_pointer(context, builder, signature, args)
        val = _int64_arg(context, builder, signature, args, 2)
        return builder.atomic_rmw("add", ptr, val, "seq_cst")

    return sig, codegen


@intrinsic
def atomic_load(typingctx, arr, idx):
    """``arr[idx]``, read atomically."""
    if not _int64_element(arr, idx):
        return None
    sig = types.int64(arr, idx)

    def codegen(context, builder, signature, args):
        ptr = _element_pointer(context, builder, signature, args)
        return builder.load_atomic(ptr, "seq_cst", 8)

    return sig, codegen


@intrinsic
def atomic_store(typingctx, arr, idx, value):
    """``arr[idx] = value``, written atomically."""
    if not _int64_element(arr, idx, value):
        return None
    sig = types.none(arr, idx, value)

    def codegen(context, builder, signature, args):
        ptr = _element_pointer(context, builder, signature, args)
        val = _int64_arg(context, builder, signature, args, 2)
        builder.store_atomic(val, ptr, "seq_cst", 8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def atomic_cas(typingctx, arr, idx, expected, value):
    """If ``arr[idx] == expected``, set it to ``value``, atomically; returns whether it did."""
    if not _int64_element(arr, idx, expected, value):
        return None
    sig = types.boolean(arr, idx, expected, value)

    def codegen(context, builder, signature, args):
        ptr = _element_pointer(context, builder, signature, args)
        old = _int64_arg(context, builder, signature, args, 2)
        new = _int64_arg(context, builder, signature, args, 3)
        pair = builder.cmpxchg(ptr, old, new, "seq_cst", "seq_cst")
        return builder.extract_value(pair, 1)

    return sig, codegen


@intrinsic
def cpu_relax(typingctx):
    """The processor's spin-wait hint (``pause`` on x86; nothing elsewhere)."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        if _X86:  # (LLVM's intrinsic: numba's LLVM has no parser for inline assembly)
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), []),
                                                "llvm.x86.sse2.pause")
            builder.call(fn, [])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def yield_cpu(typingctx):
    """Give the time slice away (``sched_yield``, Linux; nothing elsewhere)."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        if _LINUX:
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(32), []), "sched_yield")
            builder.call(fn, [])
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True, inline="always")
def _wait(spins):
    """One round of waiting; returns the rounds so far."""
    if spins < SPINS_BEFORE_YIELD:
        cpu_relax()
    else:
        yield_cpu()
    return spins + 1


@njit(cache=True, inline="always")
def barrier(bar, nworkers):
    """Wait until all ``nworkers`` workers have called it (a counter and a generation: reusable at
    once). With one worker it returns at once."""
    if nworkers <= 1:
        return
    generation = atomic_load(bar, B_GENERATION)
    if atomic_add(bar, B_COUNT, 1) == nworkers - 1:  # the last to arrive lets the others go
        atomic_store(bar, B_COUNT, 0)
        atomic_add(bar, B_GENERATION, 1)
        return
    spins = 0
    while atomic_load(bar, B_GENERATION) == generation:
        spins = _wait(spins)


@njit(cache=True, inline="always")
def region_gate(bar, worker, nworkers, patience):
    """At the start of a parallel region: do the workers run at the same time?

    Returns ``nworkers`` when all of them joined (they work together, meeting at barriers),
    ``1`` when this worker is to do all the work alone, ``0`` when it is to do nothing. A parallel
    loop's iterations need not run at the same time: the runtime may give the region fewer
    threads than asked (a nested region, an OpenMP thread limit) and run them one after the other,
    and a worker waiting at a barrier for one that has not started would wait forever. So a worker
    that waits ``patience`` rounds (see :func:`_wait`) for the others to join closes the gate for
    them and does it all; exactly one of the outcomes happens (a compare-and-swap on the gate).
    ``bar`` must have been reset (:func:`reset_barrier`) before the region.
    """
    if nworkers <= 1:
        return 1
    if atomic_add(bar, B_JOINED, 1) == nworkers - 1:
        atomic_cas(bar, B_GATE, GATE_CLOSED, GATE_OPEN)
    spins = 0
    while atomic_load(bar, B_GATE) == GATE_CLOSED:
        if spins >= patience:
            atomic_cas(bar, B_GATE, GATE_CLOSED, GATE_SOLO + worker)
        else:
            spins = _wait(spins)
    gate = atomic_load(bar, B_GATE)
    if gate == GATE_OPEN:
        return nworkers
    return 1 if gate == GATE_SOLO + worker else 0


@njit(cache=True)
def reset_barrier(bar):
    """Zero a barrier's words before a region starts (no worker is running)."""
    for k in range(bar.shape[0]):
        atomic_store(bar, k, 0)
