"""Error-free transformations of floating-point arithmetic (internal, shared by the kernels).

``two_sum(a, b)`` returns ``(s, e)`` with ``s = fl(a + b)`` and ``s + e = a + b`` exactly;
``two_prod(a, b)`` returns ``(p, e)`` with ``p = fl(a·b)`` and ``p + e = a·b`` exactly (by a fused
multiply-add; no overflow below ``|a·b| < 2¹⁰²³``, no underflow of ``e`` when ``|a·b| > 2⁻⁹⁶⁹``).
They let the closed-form kernels evaluate ``lo − aᵀc``, ``Pa``, ``aᵀPa`` and ``det P`` as if in
twice the working precision, which removes the error terms that grow with the centre offset and
the conditioning of ``P`` (see ``docs/rounding.md``). All are numba functions.

References
----------
T. Ogita, S. M. Rump, S. Oishi, "Accurate sum and dot product", SIAM J. Sci. Comput. 26(6), 2005.
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit
from numba.core import types
from numba.extending import intrinsic

UNIT_ROUNDOFF: float = 2.0**-53
"""``u``: the relative rounding error bound of one float64 operation (round to nearest)."""


@intrinsic
def fma(typingctx, a, b, c):  # noqa: ARG001
    """``a·b + c`` with a single rounding (LLVM's ``llvm.fma.f64``; numba only)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):  # noqa: ARG001
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True)
def two_sum(a, b):
    """Knuth's TwoSum: ``(s, e)`` with ``s = fl(a + b)``, ``s + e = a + b`` exactly."""
    s = a + b
    bb = s - a
    e = (a - (s - bb)) + (b - bb)
    return s, e


@njit(cache=True)
def two_prod(a, b):
    """``(p, e)`` with ``p = fl(a·b)``, ``p + e = a·b`` exactly (one FMA)."""
    p = a * b
    return p, fma(a, b, -p)


@njit(cache=True)
def dot2(x0, y0, x1, y1):
    """``x0·y0 + x1·y1`` as an unevaluated pair ``(s, e)`` (Ogita-Rump-Oishi ``Dot2``, n = 2).

    ``|s + e − (x0·y0 + x1·y1)| ≤ 2u²·(|x0·y0| + |x1·y1|)``; ``s + e`` rounded once has relative
    error ``≤ u`` plus that term.
    """
    p, ep = two_prod(x0, y0)
    q, eq = two_prod(x1, y1)
    s, es = two_sum(p, q)
    return s, es + (ep + eq)
