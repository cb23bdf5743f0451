"""Array views that skip numba's reference counting, for read-only inputs shared by threads.

Every array view numba makes in a loop (`materials[o]`, a plugin's `lights[i]`) and every
array passed to a function that is not inlined takes and drops a reference with an atomic
add on the parent array's counter. Threads shading the same frame share that counter, so
each pixel bounced one cache line between the cores. A borrowed array carries no counter
(its meminfo is null, which numba's incref and decref skip); it must not outlive the array
it borrows from, so borrow only a kernel's own arguments, inside that kernel.
"""

from __future__ import annotations

from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def borrowed(typingctx, arr):
    """`arr` without a reference count (same data, shape and strides)."""

    def codegen(context, builder, sig, args):
        value = args[0]
        return builder.insert_value(value, cgutils.get_null_value(value.type.elements[0]), 0)

    return arr(arr), codegen
