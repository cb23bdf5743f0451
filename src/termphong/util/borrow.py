"""Array views that skip numba's reference counting, for read-only inputs shared by threads.

Each view numba makes (`lights[i]`), or passes to a function it does not inline, adds to and
drops from its parent's counter atomically: threads shading one frame bounced that cache line
between cores at every pixel. A borrowed view has no counter (a null meminfo, which incref and
decref skip) and must not outlive its parent: borrow only a kernel's own arguments, inside it.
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
