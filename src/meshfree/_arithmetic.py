"""Arithmetic that compiled loops spell out rather than leave to the compiler.

`fused_multiply_add(a, b, c)` is ``a b + c`` rounded once (IEEE 754 fusedMultiplyAdd, the
LLVM intrinsic ``llvm.fma``). A loop compiled with ``fastmath={"contract"}`` lets the
compiler fuse a product into a sum wherever it chooses, and which product of ``x0 y0 + x1 y1``
it fuses depends on the shape of the surrounding code; a loop that calls this function
states the rounding itself, so its answer does not change when the code around it does.
"""

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

__all__ = ["fused_multiply_add"]


@intrinsic
def fused_multiply_add(typingctx, a, b, c):
    """``a b + c`` with one rounding, in compiled code (float64)."""
    signature = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, arguments):
        double = ir.DoubleType()
        function = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(function, arguments)

    return signature, codegen
