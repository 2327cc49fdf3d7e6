"""Dynamic work sharing for the parallel loops: an atomic counter from which threads claim chunks.

A ``prange`` splits its iterations into one static share per thread, so when another process takes
one thread's core, the whole loop waits for that thread's share (issue 14). Here each thread of a
``prange(workers)`` instead claims the next chunk from a shared counter until none is left
(:func:`claim`); a thread that lost its core then holds up only the chunk it is on.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def claim(typingctx, counter, slot):
    """``claim(counter, slot)``: atomically add 1 to the int64 ``counter[slot]`` and return its value
    before the addition — each call, from any thread, gets a different number (a chunk index)."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64 and isinstance(slot, types.Integer)):
        return None
    sig = types.int64(counter, slot)

    def codegen(context, builder, signature, args):
        counter_v, slot_v = args
        ary = context.make_array(signature.args[0])(context, builder, counter_v)
        index = context.cast(builder, slot_v, signature.args[1], types.intp)
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [index])
        one = context.get_constant(types.int64, 1)
        return builder.atomic_rmw("add", ptr, one, "seq_cst")

    return sig, codegen
