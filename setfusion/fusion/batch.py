"""Raw kernels of the closed-form parallel cut: compiled 2-D and n-D (numba; n = 1 numpy).

Nothing here validates or builds set objects: these functions work on raw float64 arrays and
are called by :mod:`setfusion.fusion.closed_form`, which validates at the public boundary.

The update (``docs/theory.md``, "The parallel cut with clipping"; [BGT81],
[Tod82] in its "References"), for
``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}`` in dimension ``n ≥ 2``::

    τ = √(aᵀPa), u = Pa/τ, α∓ = (lo|hi − aᵀc)/τ, clipped to [−1, 1]
    m = (α₋ + α₊)/2, p = α₋α₊, w = (α₊ − α₋)/2, η = 1 + n·p          (η ≤ 0: unchanged)
    h = (1 + p)/2 + n·m²,  √D = √(h² − (n + 1)·η·m²),  σ = η/(h + √D)
    δ = 1 − σ·m² + (√D − h + η)/(n − 1),  c⁺ = c + σ·m·u,  P⁺ = δ·(P − σ·u·uᵀ)

evaluated in a cancellation-free arrangement: with ``h − η = n·w² − (1 − p)/2`` one has
``D = (h − η)² + (n − 1)·η·w²`` (a sum of non-negative terms), ``√D − (h − η)`` and
``1 − σ = (√D + (h − η))/(h + √D)`` are each computed from the form without a difference of
nearly equal numbers (rationalized when needed). For thin strips (``1 − σ < thin_switch``)
``P − σuuᵀ`` is split as ``(P − uuᵀ) + (1 − σ)·uuᵀ`` where ``P − uuᵀ`` is formed exactly
singular along ``a`` (2-D: ``(det P/τ²)·vvᵀ`` with ``v = (−a₂, a₁)``; n-D: ``Π P Πᵀ`` with
``Π = I − u aᵀ/τ``). Against 60-digit arithmetic this keeps ``‖ΔP⁺‖/‖P⁺‖ ~ 1e-14`` for any
width, where the plain information form ``δ·(P⁻¹ + σ/(1 − σ)·aaᵀ/τ²)⁻¹`` loses accuracy like
``eps/w²`` (2e-4 at w = 1e-6). Every fused shape is finally padded by a derived bound on its
rounding error plus the floor ``SHAPE_PAD_RTOL·tr(P⁺)·I`` (see
:data:`setfusion.tolerances.SHAPE_PAD_RTOL`), and by its centre's rounding: 2-D in
``docs/rounding.md``, "The 2-D parallel cut"; n-D (where ``P − uuᵀ`` is formed in
double-double instead of as ``Π P Πᵀ``, by a compiled loop over the rows, compiled on its first
call) in ``docs/rounding.md``, "The n-D parallel cut".

Status codes (``int8``): :data:`STATUS_REDUCED` = 0, :data:`STATUS_UNCHANGED` = 1,
:data:`STATUS_TANGENT` = 2, :data:`STATUS_EMPTY` = 3 (a larger code is a worse outcome).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numba import njit, types

from .._numba import interleaved_pipeline, kernel_array
from .._typing import BoolArray, FloatArray
from .eft import UNIT_ROUNDOFF, dot2, two_prod, two_sum

STATUS_REDUCED: int = 0
"""Batch status code: the row's ellipsoid was reduced."""
STATUS_UNCHANGED: int = 1
"""Batch status code: no strip reduced the row's ellipsoid."""
STATUS_TANGENT: int = 2
"""Batch status code: the row's intersection is a single point."""
STATUS_EMPTY: int = 3
"""Batch status code: the row's intersection is empty."""

# validation codes returned by the checking kernels (0 = fine)
CODE_OK = 0
CODE_NONFINITE = 1
CODE_ASYMMETRIC = 2
CODE_NOT_PD = 3
CODE_ZERO_NORMAL = 4
CODE_LO_NAN_OR_PINF = 5
CODE_HI_NAN_OR_MINF = 6
CODE_BOTH_INF = 7
CODE_LO_GE_HI = 8
CODE_NONFINITE_SHAPE = 9


# --------------------------------------------------------------------------------------- 2-D
_U = UNIT_ROUNDOFF
_K_ALPHA = 8.0  # rounding-error constants of the 2-D kernel, derived in docs/rounding.md
_K_SHAPE = 56.0
_K_CENTER = 8.0
_K_RADIUS = 16.0
_SAFE_LO = 2.0**-400  # max(P), max|a|, |c| and finite bounds inside (_SAFE_LO, _SAFE_HI)
_SAFE_HI = 2.0**400  # are computed without rescaling
_STATUS_REDO = 4  # first-pass mark of a batch row that needs rescaling (never returned)
STATUS_INVALID: int = 5
"""Batch mark of a row that fails validation (never a result: the caller raises)."""
_TINY = 2.0**-1000  # a REDUCED shape keeps det/q00 above this (its Cholesky factor is normal)


@njit(cache=True, inline="always", error_model="numpy")
def _alpha_bound(d, itau, lo_abs, ac_abs, rt):
    """Rigorous bound on the error of ``α = fl(d·fl(1/τ))`` (see docs/rounding.md, step 1)."""
    return _K_ALPHA * itau * (abs(d) * (_U + rt) + _U * _U * (lo_abs + ac_abs))


@njit(cache=True, inline="always", error_model="numpy")
def _is_safe2(c0, c1, p00, p11, a0, a1, lo, hi):
    """Whether the row's magnitudes need no rescaling (docs/rounding.md, step 0)."""
    pm = max(p00, p11)
    am = max(abs(a0), abs(a1))
    return (_SAFE_LO < pm) & (pm < _SAFE_HI) & (_SAFE_LO < am) & (am < _SAFE_HI) & \
        (abs(c0) < _SAFE_HI) & (abs(c1) < _SAFE_HI) & \
        ((lo == -math.inf) | (abs(lo) < _SAFE_HI)) & ((hi == math.inf) | (abs(hi) < _SAFE_HI))


@njit(cache=True, inline="always", error_model="numpy")
def _cut2_core(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, pad_rtol):
    """The 2-D parallel cut for inputs of safe magnitude, without branches (see :func:`cut2`).

    Every quantity is computed for every row and the outcome is chosen at the end (selects,
    no jumps), so that a loop over rows is vectorized by the compiler; divisions and square
    roots are shared (``1/τ``, ``1/ω``): four divisions and three square roots per row
    (docs/rounding.md, "The kernel's arithmetic").

    Returns
    -------
    tuple
        ``(status, x0, x1, q00, q01, q11, det, u0, u1, alpha_lo, alpha_hi, bl, bh)``: for
        REDUCED the new centre and shape and ``det`` the shape's determinant (computed without
        cancellation); ``u = Pa/τ`` and the certain bounds ``bl ≤ α₋``, ``bh ≥ α₊`` serve the
        TANGENT ball. For other statuses the shape fields hold no meaning.
    """
    pa0, e0 = dot2(p00, a0, p01, a1)  # Pa, as a double-double
    pa1, e1 = dot2(p01, a0, p11, a1)
    t2, et = dot2(a0, pa0, a1, pa1)
    tau2 = t2 + (et + (a0 * e0 + a1 * e1))  # τ² = aᵀPa
    itau = 1.0 / math.sqrt(tau2)  # 1/τ, τ = √(aᵀPa)
    itau2 = itau * itau  # 1/τ² (relative error ≤ 5u + ρ)
    pa0 += e0
    pa1 += e1
    # relative error of τ² (u for its rounding; 8u² times the worst cancellation |a|²·tr P/τ²)
    rt = 2.0 * _U + 8.0 * _U * _U * (a0 * a0 + a1 * a1) * (p00 + p11) * itau2
    s, es = dot2(a0, c0, a1, c1)  # aᵀc, as a double-double
    ac_abs = abs(a0 * c0) + abs(a1 * c1)
    lo_inf = lo == -math.inf
    hi_inf = hi == math.inf
    lof = 0.0 if lo_inf else lo  # a finite stand-in keeps the arithmetic free of NaN
    hif = 0.0 if hi_inf else hi
    d, ed = two_sum(lof, -s)
    d = d + (ed - es)  # lo − aᵀc
    al = d * itau  # α₋ = (lo − aᵀc)/τ
    bl = al - _alpha_bound(d, itau, abs(lof), ac_abs, rt)  # certain lower bound of α₋
    d, ed = two_sum(hif, -s)
    d = d + (ed - es)  # hi − aᵀc
    ah = d * itau  # α₊ = (hi − aᵀc)/τ
    bh = ah + _alpha_bound(d, itau, abs(hif), ac_abs, rt)  # certain upper bound of α₊
    al = -math.inf if lo_inf else al
    bl = -math.inf if lo_inf else bl
    ah = math.inf if hi_inf else ah
    bh = math.inf if hi_inf else bh
    empty = (bl > 1.0) | (bh < -1.0)  # the strip certainly misses the ellipsoid
    tangent = (bl >= 1.0 - cut_tol) | (bh <= -1.0 + cut_tol)  # a cap of depth ≤ cut_tol
    u0 = pa0 * itau  # u = Pa/τ
    u1 = pa1 * itau
    alc = max(bl, -1.0)  # clipping (essential)
    ahc = min(bh, 1.0)
    m = 0.5 * (alc + ahc)  # m = (α₋ + α₊)/2
    p = alc * ahc  # p = α₋α₊
    eta = 1.0 + 2.0 * p  # η = 1 + n·p   (η ≤ 0: unchanged)
    w = 0.5 * (ahc - alc)  # normalized half-width
    w2 = w * w
    h = 0.5 * (1.0 + p) + 2.0 * m * m  # h = (1 + p)/2 + n·m²
    hme = 2.0 * w2 - 0.5 * (1.0 - p)  # h − η = n·w² − (1 − p)/2
    sd = math.sqrt(hme * hme + eta * w2)  # √D, D = (h − η)² + (n − 1)·η·w²
    hsd = h + sd
    neg = hme <= 0.0
    # 1 − σ = (n − 1)·η·w²/((h + √D)(√D − h + η)) if h ≤ η, else (√D + h − η)/(h + √D)
    num = eta * w2 if neg else sd + hme
    den = (sd - hme) * hsd if neg else hsd
    oms = num / den  # ω = 1 − σ
    ioms = den / num  # 1/ω (independent of ω: the two divisions overlap)
    # The S-procedure ellipse of σ = 1 − ω (ω = oms, any value in (0, 1]) contains the region
    # exactly: in z = L⁻¹(x − c), (1 − σ)|z⊥|² + (t − σm)² ≤ K, t = eᵀz, with
    # K = ω(1 − m)(1 + m) + ω²m² + σw² (a sum of non-negative terms; docs/rounding.md step 3).
    sig = 1.0 - oms  # σ
    k = oms * (0.25 * ((1.0 - ahc) + (1.0 - alc)) * ((1.0 + alc) + (1.0 + ahc))) \
        + oms * oms * m * m + sig * w2  # K
    x0 = c0 + sig * m * u0  # c⁺ = c + σ·m·u
    x1 = c1 + sig * m * u1
    dq, edq = two_prod(p00, p11)
    dr, edr = two_prod(p01, p01)
    det_p = (dq - dr) + (edq - edr)  # det P, as if in double-double
    kw = k * ioms  # K/ω
    g = kw * (det_p * itau2)  # P⁺ = (K/ω)·(det P/τ²)·vvᵀ + K·uuᵀ, v = (−a₂, a₁)
    q00 = g * a1 * a1 + k * u0 * u0
    q01 = -g * a0 * a1 + k * u0 * u1
    q11 = g * a0 * a0 + k * u1 * u1
    tr = q00 + q11
    det = k * kw * det_p  # det P⁺ = K²·det P/ω
    beta = (_K_SHAPE * _U + pad_rtol) * tr  # rounding bound of P⁺ (+ representability floor)
    # λ_min(P⁺ + βI) ≥ max(β/2, det P⁺/tr P⁺·(1 − 128u)): 1/λ_lo in one division
    ilam = tr / max(0.5 * beta * tr, det * (1.0 - 128.0 * _U))
    # ‖x̃ − x‖ ≤ u‖x̃‖ (the final rounding) + 8u·|σm|·‖u‖ (the rounding of σ·m·u)
    dc = _U * (1.0 + 8.0 * _U) * (abs(x0) + abs(x1)) \
        + _K_CENTER * _U * abs(sig * m) * (abs(u0) + abs(u1))  # (1-norms bound the 2-norms)
    sh = dc * math.sqrt(ilam)  # centre error in units of the thinnest semi-axis
    f = (1.0 + sh) * (1.0 + sh) * (1.0 + 16.0 * _U)  # E(x̃, f·(P⁺ + βI)) ⊇ E(x, P⁺)
    det = f * f * (det + beta * tr + beta * beta)  # det of the stored shape
    q00 = f * (q00 + beta)
    q01 = f * q01
    q11 = f * (q11 + beta)
    # over/underflow (or a vanishing ω): the prior is a sound answer
    fine = (oms > 0.0) & (q00 > 0.0) & (det > q00 * _TINY) & (det < math.inf) & \
        (q00 < math.inf) & (q11 < math.inf) & (abs(x0) < math.inf) & (abs(x1) < math.inf)
    status = STATUS_REDUCED if fine else STATUS_UNCHANGED
    status = STATUS_UNCHANGED if eta <= 0.0 else status
    status = STATUS_TANGENT if tangent else status
    status = STATUS_EMPTY if empty else status
    return status, x0, x1, q00, q01, q11, det, u0, u1, al, ah, bl, bh


@njit(cache=True, inline="always", error_model="numpy")
def _tangent_ball2(c0, c1, p00, p01, p11, u0, u1, bl, bh, cut_tol):
    """The ball ``(t0, t1, radius)`` that holds a near-tangent cap (docs/rounding.md, step 2)."""
    sg = 1.0 if bl >= 1.0 - cut_tol else -1.0
    depth = 1.0 - bl if sg > 0.0 else 1.0 + bh  # 1 − α of the cap, ≥ 0
    x0 = c0 + sg * u0  # the touching point c ± u
    x1 = c1 + sg * u1
    lam = 0.5 * (p00 + p11) + math.sqrt(0.25 * (p00 - p11) ** 2 + p01 * p01)  # λ_max(P)
    rad = math.sqrt(lam * 2.0 * depth)  # cap ⊆ ball(c ± u, √λ_max·√(2(1 − α)))
    rad = rad * (1.0 + _K_RADIUS * _U) + _K_RADIUS * _U * (
        abs(x0) + abs(x1) + abs(u0) + abs(u1))
    return x0, x1, rad


@njit(cache=True, inline="always", error_model="numpy")
def _cut2_result(r, c0, c1, p00, p01, p11, cut_tol):
    """A :func:`_cut2_core` result ``r`` for the prior ``(c, P)``, as :func:`cut2_shape` lays it.

    Adds ``s`` of a REDUCED shape and the ball of a TANGENT cap; other statuses keep the prior.
    """
    st = r[0]
    if st == STATUS_REDUCED:  # s = q11 − q01²/q00 = det/q00 (cancellation-free, > 2⁻¹⁰⁰⁰)
        return st, r[1], r[2], r[3], r[4], r[5], r[6] / r[3], 0.0, 0.0, r[9], r[10]
    if st == STATUS_TANGENT:
        t0, t1, rad = _tangent_ball2(c0, c1, p00, p01, p11, r[7], r[8], r[11], r[12], cut_tol)
        return st, t0, t1, p00, p01, p11, rad, 0.0, 0.0, r[9], r[10]
    return st, c0, c1, p00, p01, p11, 0.0, 0.0, 0.0, r[9], r[10]


@njit(cache=True, error_model="numpy")
def _cut2_safe(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, pad_rtol):
    """:func:`_cut2_core` plus the TANGENT ball, in the tuple layout of :func:`cut2_shape`.

    A called (not inlined) function: :func:`cut2_shape` (itself inlined into its callers: a
    small wrapper, whose call cost a tenth of the single cut's time) and :func:`seq2_rows` call
    it, and every caller shares this one compiled copy of the kernel (inlining it into each
    caller multiplied their compile time).
    """
    return _cut2_result(_cut2_core(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, pad_rtol),
                        c0, c1, p00, p01, p11, cut_tol)


@njit(cache=True, inline="always", error_model="numpy")
def cut2_shape(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, thin_switch, pad_rtol):  # noqa: D417, ARG001
    """One 2-D parallel cut on scalars, rounded outward (the batch kernels' form, no factor).

    Returns
    -------
    tuple
        ``(status, x0, x1, q00, q01, q11, s, 0, 0, alpha_lo, alpha_hi)``: for REDUCED the new
        centre, shape and ``s = q11 − q01²/q00 > 0`` (computed from the cancellation-free
        determinant; :func:`cut2` turns it into the Cholesky factor); for TANGENT the point in
        ``(x0, x1)`` and in ``s``'s place a radius of a ball around it that contains the
        intersection;
        otherwise the prior centre and shape. ``alpha_lo, alpha_hi`` are the unclipped
        normalized offsets.

    Notes
    -----
    The result contains the exact intersection of the given (symmetrized) double inputs:
    ``α∓`` are computed as if in double-double and widened by a rigorous bound of their error,
    EMPTY is returned only when the widened strip misses the ellipsoid, and the shape is the
    S-procedure ellipse of the computed σ padded by a bound on its rounding error and on the
    centre's (``docs/rounding.md``). Inputs of extreme magnitude are rescaled by powers of two
    (exact); a result that overflows when scaled back, or whose factor would leave the normal
    range, is replaced by the prior (UNCHANGED, as in the unscaled kernel). ``thin_switch`` is
    unused in 2-D (the rank-split form is always used).
    """
    if _is_safe2(c0, c1, p00, p11, a0, a1, lo, hi):
        return _cut2_safe(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, pad_rtol)
    # x' = x/2^e with P' = P/2^(2e), a' = a/2^f, bounds /2^(e+f): all exact (powers of two)
    ea = math.frexp(max(abs(a0), abs(a1)))[1]
    e = math.frexp(max(p00, p11))[1] // 2
    r = _cut2_safe(math.ldexp(c0, -e), math.ldexp(c1, -e), math.ldexp(p00, -2 * e),
                   math.ldexp(p01, -2 * e), math.ldexp(p11, -2 * e), math.ldexp(a0, -ea),
                   math.ldexp(a1, -ea), math.ldexp(lo, -e - ea), math.ldexp(hi, -e - ea),
                   cut_tol, pad_rtol)
    if r[0] == STATUS_REDUCED:
        x0, x1 = math.ldexp(r[1], e), math.ldexp(r[2], e)
        q00, q01, q11 = math.ldexp(r[3], 2 * e), math.ldexp(r[4], 2 * e), math.ldexp(r[5], 2 * e)
        sq = math.ldexp(r[6], 2 * e)
        if abs(x0) < math.inf and abs(x1) < math.inf and q00 < math.inf and q11 < math.inf \
                and sq < math.inf and q00 > _TINY and sq > _TINY:
            return r[0], x0, x1, q00, q01, q11, sq, 0.0, 0.0, r[9], r[10]
        # scaled back, the padded set overflows, or its factor would leave the normal range
        # (the rule of the unscaled kernel, s > 2⁻¹⁰⁰⁰): the prior is the sound answer
        return STATUS_UNCHANGED, c0, c1, p00, p01, p11, 0.0, 0.0, 0.0, r[9], r[10]
    if r[0] == STATUS_TANGENT:
        return (r[0], math.ldexp(r[1], e), math.ldexp(r[2], e), p00, p01, p11,
                math.ldexp(r[6], e), 0.0, 0.0, r[9], r[10])
    return r[0], c0, c1, p00, p01, p11, 0.0, 0.0, 0.0, r[9], r[10]


@njit(cache=True, error_model="numpy")
def cut2(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, pad_rtol):  # noqa: D417
    """One 2-D parallel cut on scalars, rounded outward, with the new shape's Cholesky factor.

    The single call's kernel: :func:`cut2_shape` (whose ``thin_switch`` is unused in 2-D) in a
    layout of nine values, each passed back only where it means something (every value crossing
    into Python costs as much as a few arithmetic operations).

    Returns
    -------
    tuple
        ``(status, x0, x1, q00, q01, q11, f0, f1, f2)``. REDUCED: the new centre and shape and
        the Cholesky factor ``[[f0, 0], [f1, f2]]`` of the shape. TANGENT: the point in
        ``(x0, x1)``, the prior's shape, ``f0`` the radius of a ball around the point that
        contains the intersection. UNCHANGED, EMPTY: the prior's centre and shape, ``f0 = 0``.
        For every status but REDUCED, ``(f1, f2)`` are the unclipped normalized offsets
        ``(alpha_lo, alpha_hi)``.
    """
    r = cut2_shape(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, 0.0, pad_rtol)
    if r[0] != STATUS_REDUCED:
        return r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[9], r[10]
    l00 = math.sqrt(r[3])  # Cholesky factor of P⁺
    return r[0], r[1], r[2], r[3], r[4], r[5], l00, r[4] / l00, math.sqrt(r[6])


Cut2Result = tuple[int, float, float, float, float, float, float, float, float]
"""The tuple :func:`cut2` returns."""


def _entry_for_floats(kernel: Callable[..., Cut2Result], n_args: int
                      ) -> Callable[..., Cut2Result]:
    """The compiled entry point of ``kernel`` for ``n_args`` float64 arguments.

    Calling it skips numba's type dispatch (which inspects every argument on every call), so
    every argument must be a Python float (or a subclass such as ``numpy.float64``).
    ``compile`` loads the kernel from numba's cache when it is there and compiles it
    otherwise, exactly as a first call with floats would. Under ``NUMBA_DISABLE_JIT`` the
    kernel is a plain Python function and is returned as it is.
    """
    compile_for = getattr(kernel, "compile", None)
    if compile_for is None:  # pragma: no cover - NUMBA_DISABLE_JIT
        return kernel
    entry: Callable[..., Cut2Result] = compile_for((types.float64,) * n_args)
    return entry


def _cut2_first_call(*args: float) -> Cut2Result:
    """:data:`cut2_direct` before its first use: resolve the entry point, then call it."""
    global cut2_direct
    cut2_direct = _entry_for_floats(cut2, len(args))
    return cut2_direct(*args)


cut2_direct: Callable[..., Cut2Result] = _cut2_first_call
""":func:`cut2` called without numba's type dispatch: all eleven arguments Python floats.

The same compiled code and results as :func:`cut2` (its float64 entry point, resolved on first
use); the lean path of a single :func:`setfusion.fusion.closed_form.parallel_cut`, where the
dispatch cost as much as the cut itself.
"""


@njit(cache=True, inline="always", error_model="numpy")
def _store_row2(out_c, out_p, i, x0, x1, q00, q01, q11):
    """Write row ``i``: centre ``(x0, x1)``, symmetric shape ``[[q00, q01], [q01, q11]]``."""
    out_c[i, 0] = x0
    out_c[i, 1] = x1
    out_p[i, 0, 0] = q00
    out_p[i, 0, 1] = q01
    out_p[i, 1, 0] = q01
    out_p[i, 1, 1] = q11


@njit(cache=True, inline="always", error_model="numpy")
def _row_bad2(c0, c1, p00, p01, p10, p11, a0, a1, lo, hi, sym_rtol, pd_rtol):
    """1 if the 2-D row breaks a rule of :func:`check_priors2` or :func:`check_strips`, else 0.

    The same rules as :func:`_prior_code2` and :func:`_strip_code2`, evaluated without branches
    (all of them; a row is bad if any holds), so that the loop over a block is vectorized.
    """
    fin = math.isfinite
    bad = not (fin(c0) and fin(c1))  # CODE_NONFINITE
    bad |= not (fin(p00) and fin(p01) and fin(p10) and fin(p11))  # CODE_NONFINITE_SHAPE
    scale = max(1.0, max(max(abs(p00), abs(p01)), max(abs(p10), abs(p11))))
    bad |= abs(p01 - p10) > sym_rtol * scale  # CODE_ASYMMETRIC
    bad |= _not_pd2(p00, 0.5 * (p01 + p10), p11, pd_rtol)  # CODE_NOT_PD
    bad |= not (fin(a0) and fin(a1))  # CODE_NONFINITE (normal)
    bad |= (a0 == 0.0) & (a1 == 0.0)  # CODE_ZERO_NORMAL
    bad |= math.isnan(lo) | (lo == math.inf)  # CODE_LO_NAN_OR_PINF
    bad |= math.isnan(hi) | (hi == -math.inf)  # CODE_HI_NAN_OR_MINF
    bad |= math.isinf(lo) & math.isinf(hi)  # CODE_BOTH_INF
    bad |= not lo < hi  # CODE_LO_GE_HI
    return 1 if bad else 0


class BatchTols(NamedTuple):
    """The scalar settings of :func:`batch2_rows` (a numba-friendly record)."""

    cut_tol: float
    """Slack on the normalized offsets (:data:`~setfusion.tolerances.CUT_TOL`)."""
    pad_rtol: float
    """Representability floor of the padding (:data:`~setfusion.tolerances.SHAPE_PAD_RTOL`)."""
    sym_rtol: float
    """Symmetry tolerance of the validation; ``< 0`` skips the validation."""
    pd_rtol: float
    """Positive-definiteness tolerance of the validation."""


@njit(cache=True, nogil=True, error_model="numpy", pipeline_class=interleaved_pipeline())
def batch2_rows(i0, i1, cf, sf, nf, lo, hi, tols, status, ocf, opf):  # noqa: D417
    """Parallel cut of the 2-D rows ``i0 ≤ i < i1``, outputs written in place; one loop.

    Parameters
    ----------
    cf, sf, nf : ndarray
        The centres (B, 2), shapes (B, 2, 2) and normals (B, 2), C-contiguous and flattened
        (``reshape(-1)``, no copy); ``ocf``, ``opf`` the outputs, flattened the same way.
    tols : BatchTols
        The tolerances; ``tols.sym_rtol < 0`` skips the validation.

    Notes
    -----
    One loop reads each row where it lies, validates it (:func:`_row_bad2`, the rules of
    :func:`check_priors2` and :func:`check_strips`), runs the branch-free :func:`_cut2_core`
    and writes the row: the compiler vectorizes it, several rows per instruction, loading the
    interleaved fields with shuffles (the flat arrays and unsigned indices let it see the
    access pattern; docs/rounding.md, "The kernel's arithmetic"). A row's result is bit for bit
    what :func:`cut2_shape` returns. A row whose magnitudes need rescaling is marked and redone
    by :func:`_batch2_flat_row` after the loop; an invalid row gets status :data:`STATUS_INVALID`
    (never a result: the caller locates it and raises). ``nogil``: the rows may be split over
    threads (:func:`setfusion._numba.run_chunks`).
    """
    cut_tol, pad_rtol, sym_rtol, pd_rtol = tols
    one = np.uint64(1)
    two = np.uint64(2)
    three = np.uint64(3)
    four = np.uint64(4)
    check = sym_rtol >= 0.0
    for k in range(np.uint64(i0), np.uint64(i1)):
        i = np.uint64(k)  # unsigned: no negative-index wrap, the loop vectorizes
        c0 = cf[two * i]
        c1 = cf[two * i + one]
        p00 = sf[four * i]
        p01r = sf[four * i + one]
        p10r = sf[four * i + two]
        p11 = sf[four * i + three]
        a0 = nf[two * i]
        a1 = nf[two * i + one]
        lo_i = lo[i]
        hi_i = hi[i]
        p01 = 0.5 * (p01r + p10r)  # symmetrized
        r = _cut2_core(c0, c1, p00, p01, p11, a0, a1, lo_i, hi_i, cut_tol, pad_rtol)
        red = r[0] == STATUS_REDUCED
        safe = _is_safe2(c0, c1, p00, p11, a0, a1, lo_i, hi_i)
        bad = check and _row_bad2(c0, c1, p00, p01r, p10r, p11, a0, a1, lo_i, hi_i,
                                  sym_rtol, pd_rtol) != 0
        st = r[0] if safe else _STATUS_REDO
        status[i] = STATUS_INVALID if bad else st
        q01 = r[4] if red else p01  # REDUCED: the new set; otherwise the prior's
        ocf[two * i] = r[1] if red else c0
        ocf[two * i + one] = r[2] if red else c1
        opf[four * i] = r[3] if red else p00
        opf[four * i + one] = q01
        opf[four * i + two] = q01
        opf[four * i + three] = r[5] if red else p11
    for i in range(i0, i1):  # the rare rows of extreme magnitude
        if status[i] == _STATUS_REDO:
            _batch2_flat_row(i, cf, sf, nf, lo, hi, cut_tol, pad_rtol, status, ocf, opf)


@njit(cache=True, inline="always", error_model="numpy")
def _batch2_flat_row(i, cf, sf, nf, lo, hi, cut_tol, pad_rtol, status, ocf, opf):
    """Row ``i`` of :func:`batch2_rows` through :func:`cut2_shape` (any magnitude)."""
    c0 = cf[2 * i]
    c1 = cf[2 * i + 1]
    p00 = sf[4 * i]
    p01 = 0.5 * (sf[4 * i + 1] + sf[4 * i + 2])
    p11 = sf[4 * i + 3]
    r = cut2_shape(c0, c1, p00, p01, p11, nf[2 * i], nf[2 * i + 1], lo[i], hi[i],
                   cut_tol, 0.0, pad_rtol)
    status[i] = r[0]
    red = r[0] == STATUS_REDUCED
    ocf[2 * i] = r[1] if red else c0
    ocf[2 * i + 1] = r[2] if red else c1
    opf[4 * i] = r[3] if red else p00
    opf[4 * i + 1] = r[4] if red else p01
    opf[4 * i + 2] = r[4] if red else p01
    opf[4 * i + 3] = r[5] if red else p11


@njit(cache=True, inline="always", error_model="numpy")
def tangent_ball_misses(t0, t1, rad, a0, a1, lo, hi):
    """Whether the strip ``lo ≤ aᵀx ≤ hi`` certainly misses the ball ``|x − t| ≤ rad``.

    The ball holds a near-tangent intersection; the test is rounded so that ``True`` is certain:
    ``aᵀt`` is formed as a double-double and ``rad·‖a‖`` is rounded up (docs/rounding.md).
    """
    s, es = dot2(a0, t0, a1, t1)  # aᵀt
    reach = rad * math.sqrt(a0 * a0 + a1 * a1) * (1.0 + 8.0 * _U) \
        + 8.0 * _U * _U * (abs(a0 * t0) + abs(a1 * t1))
    if lo > -math.inf:
        d, ed = two_sum(lo, -s)
        d = d + (ed - es)  # lo − aᵀt
        if d * (1.0 - 4.0 * _U) > reach:
            return True
    if hi < math.inf:
        d, ed = two_sum(s, -hi)
        d = d + es + ed  # aᵀt − hi
        if d * (1.0 - 4.0 * _U) > reach:
            return True
    return False


@njit(cache=True, nogil=True, error_model="numpy")
def seq2_rows(i0, i1, centers, shapes, normals, lo, hi, active, cut_tol, thin_switch, pad_rtol,
              status, out_c, out_p):
    """Sequential cuts of the rows ``i0 ≤ i < i1`` (2-D); outputs written in place.

    Each cut is :func:`cut2_shape`: the common case (magnitudes that need no rescaling) calls
    :func:`_cut2_safe` directly, the rare rest ``cut2_shape``. One compiled kernel
    for one thread and for many: :func:`setfusion._numba.run_chunks` splits the rows over
    threads (each row writes only its own outputs).
    """
    for i in range(i0, i1):
        c0 = centers[i, 0]
        c1 = centers[i, 1]
        p00 = shapes[i, 0, 0]
        p01 = 0.5 * (shapes[i, 0, 1] + shapes[i, 1, 0])
        p11 = shapes[i, 1, 1]
        x0, x1, q00, q01, q11 = c0, c1, p00, p01, p11  # the current ellipse
        st = STATUS_UNCHANGED
        t0 = 0.0
        t1 = 0.0
        rad = 0.0
        for j in range(normals.shape[1]):
            if not active[i, j]:
                continue
            a0 = normals[i, j, 0]
            a1 = normals[i, j, 1]
            lo_ij = lo[i, j]
            hi_ij = hi[i, j]
            if st == STATUS_TANGENT:
                # the current set lies in the ball(t, rad): empty only if the strip misses it
                if tangent_ball_misses(t0, t1, rad, a0, a1, lo_ij, hi_ij):
                    st = STATUS_EMPTY
                    break
                continue
            if _is_safe2(x0, x1, q00, q11, a0, a1, lo_ij, hi_ij):  # cut2_shape's safe path
                r = _cut2_safe(x0, x1, q00, q01, q11, a0, a1, lo_ij, hi_ij, cut_tol, pad_rtol)
            else:
                r = cut2_shape(x0, x1, q00, q01, q11, a0, a1, lo_ij, hi_ij, cut_tol,
                               thin_switch, pad_rtol)
            if r[0] == STATUS_EMPTY:
                st = STATUS_EMPTY
                break
            if r[0] == STATUS_TANGENT:
                st = STATUS_TANGENT
                t0 = r[1]
                t1 = r[2]
                rad = r[6]
            elif r[0] == STATUS_REDUCED:
                st = STATUS_REDUCED
                x0, x1, q00, q01, q11 = r[1], r[2], r[3], r[4], r[5]
        status[i] = st
        if st == STATUS_EMPTY or st == STATUS_TANGENT:
            x0, x1, q00, q01, q11 = c0, c1, p00, p01, p11
        _store_row2(out_c, out_p, i, x0, x1, q00, q01, q11)


# ------------------------------------------------------------------------------ validation
@njit(cache=True, inline="always", error_model="numpy")
def _not_pd2(p00, s, p11, pd_rtol):
    """Whether ``[[p00, s], [s, p11]]`` fails ``λ_min > pd_rtol·λ_max`` (without branches).

    The entries are first divided by their largest magnitude (the test is homogeneous), so that
    priors of any magnitude, e.g. ``1e-200·I``, are judged alike (no underflow of ``det``).
    With ``q = λ_min/λ_max`` one has ``det/tr² = q/(1 + q)²``, increasing in ``q`` on
    ``[0, 1]``, so for ``0 ≤ r < 1`` the rule ``q > r`` is ``tr > 0`` and
    ``det·(1 + r)² > r·tr²`` (``q ≤ 0`` gives ``det ≤ 0``; ``q < −1`` gives ``tr < 0``): no
    square root and no eigenvalue.
    """
    im = 1.0 / max(max(abs(p00), abs(p11)), abs(s))
    h00 = p00 * im
    h11 = p11 * im
    hs = s * im
    tr = h00 + h11
    det = h00 * h11 - hs * hs
    r1 = 1.0 + pd_rtol
    # a zero matrix gives NaN here: not PD
    return not ((tr > 0.0) & (det * r1 * r1 > pd_rtol * tr * tr))


@njit(cache=True, inline="always")
def _prior_code2(i, centers, shapes, sym_rtol, pd_rtol):
    if not (math.isfinite(centers[i, 0]) and math.isfinite(centers[i, 1])):
        return CODE_NONFINITE
    p00 = shapes[i, 0, 0]
    p01 = shapes[i, 0, 1]
    p10 = shapes[i, 1, 0]
    p11 = shapes[i, 1, 1]
    if not (math.isfinite(p00) and math.isfinite(p01) and math.isfinite(p10)
            and math.isfinite(p11)):
        return CODE_NONFINITE_SHAPE
    scale = max(1.0, max(max(abs(p00), abs(p01)), max(abs(p10), abs(p11))))
    if abs(p01 - p10) > sym_rtol * scale:
        return CODE_ASYMMETRIC
    if _not_pd2(p00, 0.5 * (p01 + p10), p11, pd_rtol):
        return CODE_NOT_PD
    return CODE_OK


@njit(cache=True, inline="always")
def _bounds_code(lo_ij, hi_ij):
    if math.isnan(lo_ij) or lo_ij == math.inf:
        return CODE_LO_NAN_OR_PINF
    if math.isnan(hi_ij) or hi_ij == -math.inf:
        return CODE_HI_NAN_OR_MINF
    if math.isinf(lo_ij) and math.isinf(hi_ij):
        return CODE_BOTH_INF
    if not lo_ij < hi_ij:
        return CODE_LO_GE_HI
    return CODE_OK


@njit(cache=True, inline="always")
def _strip_code(i, j, normals, lo, hi):
    nrm = 0.0
    for k in range(normals.shape[2]):
        v = normals[i, j, k]
        if not math.isfinite(v):
            return CODE_NONFINITE
        nrm = max(nrm, abs(v))
    if nrm == 0.0:
        return CODE_ZERO_NORMAL
    return _bounds_code(lo[i, j], hi[i, j])


@njit(cache=True, inline="always")
def _strip_code2(a0, a1, lo_i, hi_i):
    """:func:`_strip_code` of one 2-D strip given by scalars."""
    if not (math.isfinite(a0) and math.isfinite(a1)):
        return CODE_NONFINITE
    if a0 == 0.0 and a1 == 0.0:
        return CODE_ZERO_NORMAL
    return _bounds_code(lo_i, hi_i)


@njit(cache=True)
def check_priors2(centers, shapes, sym_rtol, pd_rtol):
    """First invalid row of 2-D priors: ``(row, code)``, ``(-1, 0)`` when all are valid.

    Same rules as :func:`setfusion.validation.check_spd` (finite, symmetric within
    ``sym_rtol`` relative to ``max(1, max|P|)``, ``λ_min > pd_rtol·λ_max``).
    """
    for i in range(centers.shape[0]):
        code = _prior_code2(i, centers, shapes, sym_rtol, pd_rtol)
        if code != CODE_OK:
            return i, code
    return -1, CODE_OK


@njit(cache=True)
def check_strips(normals, lo, hi, active):
    """First invalid active strip: ``(row, column, code)``, ``(-1, -1, 0)`` when all are valid.

    ``normals`` (B, M, n), ``lo``/``hi``/``active`` (B, M). A strip must have a finite
    nonzero normal, ``lo`` not NaN nor +inf, ``hi`` not NaN nor −inf, one bound finite and
    ``lo < hi`` (the rules of :class:`setfusion.sets.Strip`). Inactive entries are not looked at.
    """
    for i in range(normals.shape[0]):
        for j in range(normals.shape[1]):
            if active[i, j]:
                code = _strip_code(i, j, normals, lo, hi)
                if code != CODE_OK:
                    return i, j, code
    return -1, -1, CODE_OK


@njit(cache=True, nogil=True)
def flag_invalid_rows2(i0, i1, centers, shapes, normals, lo, hi, active, sym_rtol, pd_rtol, bad):
    """``bad[i]`` for the rows ``i0 ≤ i < i1``: whether the 2-D prior or an active strip is invalid.

    The fast half of the validation (:func:`setfusion._numba.run_chunks` splits the rows over
    threads); :func:`check_priors2` and :func:`check_strips` then locate the first bad row for
    the error message when a row is flagged.
    """
    for i in range(i0, i1):
        flag = _prior_code2(i, centers, shapes, sym_rtol, pd_rtol) != CODE_OK
        if not flag:
            for j in range(normals.shape[1]):
                if active[i, j] and _strip_code(i, j, normals, lo, hi) != CODE_OK:
                    flag = True
                    break
        bad[i] = flag


# ---------------------------------------------------------------------------------------- n-D
# The n-D kernel is outward-rounded like the 2-D one; its bound is derived in docs/rounding.md,
# "The n-D parallel cut". The constants below are the ones of that derivation. The numpy
# double-double helpers serve the tangent-ball test and the numpy certified λ_min.
_ND_CENTER_MAX = 2.0**500  # |c| (after rescaling) beyond this: the prior is returned
_ND_BOUND_CLAMP = 2.0**600  # bounds are clamped here after rescaling (changes no outcome)
_VELTKAMP = 134217729.0  # 2²⁷ + 1, the splitting constant of Dekker's TwoProduct
_ND_TINY = 2.0**-900  # absolute slack of the certified λ_min (underflow of the Cholesky test)


class NDCut(NamedTuple):
    """Result record of :func:`cut_nd_full` (B rows of dimension n)."""

    status: np.ndarray
    """(B,) int8 status codes."""
    centers: FloatArray
    """(B, n) fused centres (REDUCED), else the prior's."""
    shapes: FloatArray
    """(B, n, n) fused shapes (REDUCED), else the prior's."""
    points: FloatArray
    """(B, n) the point of a TANGENT row (else the prior centre)."""
    radius: FloatArray
    """(B,) a TANGENT row's intersection lies in the ball of this radius around ``points``."""
    alpha_lo: FloatArray
    """(B,) unclipped normalized offset α₋ (−inf for a half-space)."""
    alpha_hi: FloatArray
    """(B,) unclipped normalized offset α₊ (+inf for a half-space)."""
    pad: FloatArray
    """(B,) REDUCED rows: relative growth of the thinnest semi-axis by the outward rounding
    (derived bound plus the ``pad_rtol`` floor); 0 elsewhere."""


def _two_sum_v(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Knuth's TwoSum on arrays: ``s + e = a + b`` exactly."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _split_v(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Veltkamp's split ``x = h + l`` into two 26-bit halves (exact for ``|x| < 2⁹⁹⁶``)."""
    t = _VELTKAMP * x
    h = t - (t - x)
    return h, x - h


def _two_prod_v(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Dekker's TwoProduct on arrays: ``p + e = a·b`` exactly (no FMA in numpy)."""
    p = a * b
    ah, al = _split_v(a)
    bh, bl = _split_v(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _dot2_v(x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Ogita-Rump-Oishi ``Dot2`` over the last axis: the pair ``(s, e)``, ``s + e ≈ Σ xₖyₖ``.

    ``|s + e − xᵀy| ≤ 2γ₂ₙ²·|x|ᵀ|y|`` (``γₖ = ku/(1 − ku)``), i.e. as if computed in twice the
    working precision.
    """
    p, s = _two_prod_v(x[..., 0], y[..., 0])
    for k in range(1, x.shape[-1]):
        h, r = _two_prod_v(x[..., k], y[..., k])
        p, q = _two_sum_v(p, h)
        s = s + (q + r)
    return p, s


def _cholesky_succeeds(A: FloatArray) -> BoolArray:
    """Whether the floating-point Cholesky factorization of each ``A[b]`` runs to completion."""
    B, n = A.shape[:2]
    L = np.zeros_like(A)
    ok = np.ones(B, dtype=np.bool_)
    for j in range(n):
        s = A[:, j, j] - np.sum(L[:, j, :j] * L[:, j, :j], axis=1)
        ok &= s > 0.0
        d = np.sqrt(np.where(s > 0.0, s, 1.0))
        L[:, j, j] = d
        for i in range(j + 1, n):
            L[:, i, j] = (A[:, i, j] - np.sum(L[:, i, :j] * L[:, j, :j], axis=1)) / d
    return ok


def certified_lambda_min(P: FloatArray) -> FloatArray:
    """A certain lower bound ``t ≥ 0`` of ``λ_min(P[b])`` for symmetric ``P`` (B, n, n).

    ``t = λ̃_min/2`` from LAPACK, certified by a Cholesky factorization of
    ``fl(P − (t + c)I)``, ``c = 4(n + 2)u·tr P``, that runs to completion (the backward error
    of Cholesky then proves ``P − tI ≻ 0``; docs/rounding.md, "The n-D parallel cut", step 6).
    Rows where the test fails get 0.
    """
    n = P.shape[1]
    mu = np.linalg.eigvalsh(P)[:, 0]
    t = 0.5 * np.maximum(mu, 0.0)
    tr = np.trace(P, axis1=1, axis2=2)
    shift = t + 4.0 * (n + 2) * _U * tr + _ND_TINY
    ok = _cholesky_succeeds(P - shift[:, None, None] * np.eye(n)[None])
    return np.where(ok & (t > 0.0), t, 0.0)


def _cut_1d(C: FloatArray, P: FloatArray, A: FloatArray, L: FloatArray, H: FloatArray,
            cut_tol: float, pad_rtol: float) -> NDCut:
    """The interval intersection (n = 1), rounded outward (docs/rounding.md, n-D step 8)."""
    B = C.shape[0]
    c, p, a = C[:, 0], P[:, 0, 0], A[:, 0]
    r = np.sqrt(p) * (1.0 + 4.0 * _U)  # ≥ √p
    e_lo = c - r
    e_lo = e_lo - 2.0 * _U * np.abs(e_lo)  # the prior [c − √p, c + √p], rounded outward
    e_hi = c + r
    e_hi = e_hi + 2.0 * _U * np.abs(e_hi)
    q1, q2 = L / a, H / a  # the strip in x
    s_lo = np.minimum(q1, q2)
    s_hi = np.maximum(q1, q2)
    s_lo = s_lo - 2.0 * _U * np.abs(s_lo)
    s_hi = s_hi + 2.0 * _U * np.abs(s_hi)
    x_lo = np.maximum(e_lo, s_lo)
    x_hi = np.minimum(e_hi, s_hi)
    tau = np.abs(a) * np.sqrt(p)
    al = (L - a * c) / tau
    ah = (H - a * c) / tau
    empty = x_lo > x_hi  # certain: both intervals were rounded outward
    unchanged = ~empty & (s_lo <= e_lo) & (s_hi >= e_hi)
    mid = 0.5 * (x_lo + x_hi)
    half = np.maximum(x_hi - mid, mid - x_lo) * (1.0 + 4.0 * _U)
    shape = half * half * (1.0 + 4.0 * _U + pad_rtol)
    tangent = ~empty & ~unchanged & (
        (al >= 1.0 - cut_tol) | (ah <= -1.0 + cut_tol) | ~(shape > 0.0) | ~np.isfinite(shape))
    status = np.full(B, STATUS_REDUCED, dtype=np.int8)
    status[unchanged] = STATUS_UNCHANGED
    status[tangent] = STATUS_TANGENT
    status[empty] = STATUS_EMPTY
    red = status == STATUS_REDUCED
    out_c = C.copy()
    out_p = P.copy()
    out_c[red, 0] = mid[red]
    out_p[red, 0, 0] = shape[red]
    tan = status == STATUS_TANGENT
    points = C.copy()
    points[tan, 0] = mid[tan]
    radius = np.where(tan, half * (1.0 + 4.0 * _U) + 2.0 * _U * np.abs(mid), 0.0)
    pad = np.where(red, np.sqrt(1.0 + 4.0 * _U + pad_rtol) - 1.0, 0.0)
    return NDCut(status, out_c, out_p, points, radius, al, ah, pad)


# --------------------------------------------------------------- the n-D kernel, compiled
OMEGA_MIN_VOLUME: int = 0
"""``rule`` of :func:`cut_nd_full`: the minimum-volume parallel cut's ``ω``."""
OMEGA_DELLER: int = 1
"""``rule`` of :func:`cut_nd_full`: the Deller form's ``ω = 1/(1 + λ)``, ``λ`` of relation (10)."""
_JACOBI_SWEEPS = 10  # at most this many sweeps of the λ_min estimate (quadratic convergence)
_JACOBI_OFF = 1e-30  # converged: Σ off-diagonal² ≤ this·Σ diagonal² (the eigenvalues then err
# by ~ off²/gap, second order: far below the rounding of the entries)


@njit(cache=True, inline="always", error_model="numpy")
def _fmax(x, y):
    """``np.maximum`` of two floats (NaN if either is)."""
    return x if x >= y or x != x else y


@njit(cache=True, inline="always", error_model="numpy")
def _fmin(x, y):
    """``np.minimum`` of two floats (NaN if either is)."""
    return x if x <= y or x != x else y


@njit(cache=True, inline="always", error_model="numpy")
def _min_volume_weight(m, w, n):
    """``(ω, 1/ω)`` of the minimum-volume parallel cut, cancellation-free (module docstring)."""
    w2 = w * w
    p = m * m - w2  # p = α₋α₊
    eta = 1.0 + n * p  # η = 1 + n·p   (η ≤ 0: unchanged)
    if not eta > 0.0:
        return 1.0, 1.0
    h = 0.5 * (1.0 + p) + n * m * m  # h = (1 + p)/2 + n·m²
    hme = n * w2 - 0.5 * (1.0 - p)  # h − η = n·w² − (1 − p)/2
    sd = np.sqrt(hme * hme + (n - 1) * eta * w2)  # √D, D = (h − η)² + (n − 1)·η·w²
    hsd = h + sd
    # 1 − σ = (n − 1)·η·w²/((h + √D)(√D − h + η)) if h ≤ η, else (√D + h − η)/(h + √D)
    if hme <= 0.0:
        num = (n - 1) * eta * w2
        den = (sd - hme) * hsd
    else:
        num = sd + hme
        den = hsd
    return num / den, den / num  # ω = 1 − σ, 1/ω


@njit(cache=True, error_model="numpy")
def deller_lambda(m, w, n):
    """Relation (10) in normalized units: the weight ``λ = αG`` from ``m = b/√G``, ``w = 1/√G``.

    Multiplying (10) by ``w²`` (``G = 1/w²``, ``b = m/w``) gives
    ``(n − 1)w²λ² + ((2n − 1)w² − 1 + m²)λ + n(w² − m²) − 1 = 0``, whose coefficients stay
    bounded for any strip width; its positive root (0 when ``n(w² − m²) − 1 ≥ 0``, the rule
    ``n(1 − b²) ≥ G`` of no reduction) is returned (floats; ``docs/rounding.md``, "The Deller
    form").
    """
    qa = (n - 1) * w * w  # (n − 1)w²
    qb = (2 * n - 1) * w * w - 1.0 + m * m  # (2n − 1)w² − 1 + m²
    qc = n * (w * w - m * m) - 1.0  # n(w² − m²) − 1 = −η
    if not qc < 0.0:
        return 0.0
    sq = np.sqrt(qb * qb - 4.0 * qa * qc)  # qc < 0 < qa: real roots of opposite signs
    if qb >= 0.0:
        return -2.0 * qc / (qb + sq)
    return (-qb + sq) / (2.0 * qa)


@njit(cache=True, inline="always", error_model="numpy")
def _deller_weight(m, w, n):
    """``(ω, 1/ω)`` of the Deller form: ``ω = 1/(1 + λ)`` (``ω = 1``: no reduction)."""
    lam = deller_lambda(m, w, n)
    oms = 1.0 / (1.0 + lam) if lam > 0.0 else 1.0
    return oms, 1.0 / oms


@njit(cache=True, error_model="numpy")
def _jacobi_lambda_min(A, W):
    """An estimate of ``λ_min`` of the symmetric ``A`` by cyclic Jacobi rotations (in ``W``).

    Only an estimate: :func:`_certified_lambda_min` certifies what it uses by a Cholesky test.
    """
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            W[i, j] = A[i, j]
    for _ in range(_JACOBI_SWEEPS):
        off = 0.0
        dia = 0.0
        for i in range(n):
            dia += W[i, i] * W[i, i]
            for j in range(i + 1, n):
                off += W[i, j] * W[i, j]
        if not off > _JACOBI_OFF * dia:  # converged (or non-finite): stop
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = W[p, q]
                if apq == 0.0:
                    continue
                theta = (W[q, q] - W[p, p]) / (2.0 * apq)  # the rotation that zeroes W[p, q]
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                cs = 1.0 / np.sqrt(t * t + 1.0)
                sn = t * cs
                for k in range(n):
                    wkp, wkq = W[k, p], W[k, q]
                    W[k, p] = cs * wkp - sn * wkq
                    W[k, q] = sn * wkp + cs * wkq
                for k in range(n):
                    wpk, wqk = W[p, k], W[q, k]
                    W[p, k] = cs * wpk - sn * wqk
                    W[q, k] = sn * wpk + cs * wqk
    lam = W[0, 0]
    for i in range(1, n):
        lam = _fmin(lam, W[i, i])
    return lam


@njit(cache=True, error_model="numpy")
def _certified_lambda_min(A, W):
    """A certain lower bound ``t ≥ 0`` of ``λ_min(A)`` (symmetric ``A``; ``W`` scratch).

    ``t = λ̃_min/2`` (Jacobi's estimate), certified by a Cholesky factorization of
    ``fl(A − (t + c)I)``, ``c = 4(n + 2)u·tr A``, that runs to completion (docs/rounding.md,
    "The n-D parallel cut", step 6); 0 when the test fails.
    """
    n = A.shape[0]
    t = 0.5 * _fmax(_jacobi_lambda_min(A, W), 0.0)
    tr = 0.0
    for i in range(n):
        tr += A[i, i]
    shift = t + 4.0 * (n + 2) * _U * tr + _ND_TINY
    for j in range(n):  # W: the Cholesky factor of A − shift·I, column by column
        acc = 0.0
        for k in range(j):
            acc += W[j, k] * W[j, k]
        s = (A[j, j] - shift) - acc
        if not s > 0.0:
            return 0.0
        d = np.sqrt(s)
        W[j, j] = d
        for i in range(j + 1, n):
            acc = 0.0
            for k in range(j):
                acc += W[i, k] * W[j, k]
            W[i, j] = (A[i, j] - acc) / d
    return t if t > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def _cut_nd_kernel(C, P, A, L, H, cut_tol, pad_rtol, clip, rule, outward, report,  # noqa: PLR0915
                   status, out_c, out_p, points, radius, al_out, ah_out, pad_out):
    """Rows ``n ≥ 2`` of :func:`cut_nd_full` (steps of docs/rounding.md, "The n-D parallel cut").

    Every output is written: the prior (``out_p`` symmetrized, status UNCHANGED, radius and pad
    0) unless the row's outcome replaces it (``pad_out`` only if ``report``).
    """
    B, n = C.shape
    u_ = _U
    c = np.empty(n)
    a = np.empty(n)
    gh = np.empty(n)
    gl = np.empty(n)
    abs_pa = np.empty(n)
    ut = np.empty(n)
    v = np.empty(n)
    du = np.empty(n)
    xs = np.empty(n)
    Ps = np.empty((n, n))
    S = np.empty((n, n))
    Q = np.empty((n, n))
    Qo = np.empty((n, n))
    W = np.empty((n, n))
    eps2 = 2.0 * (2 * n * u_ / (1.0 - 2 * n * u_)) ** 2  # 2γ₂ₙ²: pair error of Dot2
    edd = 2.0 * (2 * n + 2) ** 2 * u_ * u_  # pair error of lo − aᵀc, relative to |lo| + |a|ᵀ|c|
    for b in range(B):
        status[b] = STATUS_UNCHANGED
        radius[b] = 0.0
        pad_out[b] = 0.0
        for i in range(n):
            out_c[b, i] = C[b, i]
            points[b, i] = C[b, i]
            for j in range(n):
                out_p[b, i, j] = 0.5 * (P[b, i, j] + P[b, j, i])  # the symmetrized prior
        # step 0: exact power-of-two rescaling of extreme rows; centres too far to be located
        dmax = out_p[b, 0, 0]
        amax = abs(A[b, 0])
        for i in range(1, n):
            dmax = _fmax(dmax, out_p[b, i, i])
            amax = _fmax(amax, abs(A[b, i]))
        e = 0
        f = 0
        if not (dmax > _SAFE_LO and dmax < _SAFE_HI and amax > _SAFE_LO and amax < _SAFE_HI):
            e = math.frexp(dmax)[1] // 2
            f = math.frexp(amax)[1]
        cmax = 0.0
        for i in range(n):
            c[i] = math.ldexp(C[b, i], -e)
            a[i] = math.ldexp(A[b, i], -f)
            cmax = _fmax(cmax, abs(c[i]))
            for j in range(n):
                Ps[i, j] = math.ldexp(out_p[b, i, j], -2 * e)
        lo = _fmin(_fmax(math.ldexp(L[b], -(e + f)), -_ND_BOUND_CLAMP), _ND_BOUND_CLAMP)
        hi = _fmin(_fmax(math.ldexp(H[b], -(e + f)), -_ND_BOUND_CLAMP), _ND_BOUND_CLAMP)
        far = not cmax < _ND_CENTER_MAX
        if far:
            for i in range(n):
                c[i] = 0.0
        # step 1: Pa, τ² = aᵀPa and lo|hi − aᵀc as double-doubles
        for i in range(n):  # Pa = gh + gl (Dot2 per row), |P||a|
            p, s = two_prod(Ps[i, 0], a[0])
            q_abs = abs(Ps[i, 0]) * abs(a[0])
            for k in range(1, n):
                hh, r = two_prod(Ps[i, k], a[k])
                p, q = two_sum(p, hh)
                s = s + (q + r)
                q_abs += abs(Ps[i, k]) * abs(a[k])
            gh[i] = p
            gl[i] = s
            abs_pa[i] = q_abs
        th, tl = two_prod(a[0], gh[0])
        for k in range(1, n):
            hh, r = two_prod(a[k], gh[k])
            th, q = two_sum(th, hh)
            tl = tl + (q + r)
        agl = 0.0
        m_a = 0.0
        for i in range(n):
            agl += a[i] * gl[i]
            m_a += abs(a[i]) * abs_pa[i]  # |a|ᵀ|P||a|
        tl = tl + agl  # τ² = th + tl
        tau2 = th + tl
        rt2 = 32.0 * n * n * u_ * u_ * m_a / tau2  # second-order relative error of τ²
        rt = 2.0 * u_ + rt2  # relative error bound of fl(τ²)
        itau = 1.0 / np.sqrt(tau2)  # 1/τ
        sh, sl = two_prod(a[0], c[0])  # aᵀc = sh + sl
        ac_abs = abs(a[0]) * abs(c[0])
        for k in range(1, n):
            hh, r = two_prod(a[k], c[k])
            sh, q = two_sum(sh, hh)
            sl = sl + (q + r)
            ac_abs += abs(a[k]) * abs(c[k])
        d, ed = two_sum(lo, -sh)
        d = d + (ed - sl)  # lo − aᵀc
        al = d * itau  # α₋ = (lo − aᵀc)/τ
        bl = al - _K_ALPHA * itau * (abs(d) * (u_ + rt) + edd * (abs(lo) + ac_abs))
        d, ed = two_sum(hi, -sh)
        d = d + (ed - sl)  # hi − aᵀc
        ah = d * itau  # α₊ = (hi − aᵀc)/τ
        bh = ah + _K_ALPHA * itau * (abs(d) * (u_ + rt) + edd * (abs(hi) + ac_abs))
        al_out[b] = -np.inf if L[b] == -np.inf else al
        ah_out[b] = np.inf if H[b] == np.inf else ah
        # step 2: certified statuses
        empty = not far and (bl > 1.0 or bh < -1.0)
        tangent = not far and not empty and (bl >= 1.0 - cut_tol or bh <= -1.0 + cut_tol)
        if empty:
            status[b] = STATUS_EMPTY
            continue
        tr_p = 0.0
        for i in range(n):
            ut[i] = (gh[i] + gl[i]) * itau  # u = Pa/τ
            v[i] = abs_pa[i] * (itau * (1.0 + 4.0 * u_))  # v ≥ |P||a|/τ
            du[i] = (6.0 * u_ + rt) * abs(ut[i]) + 2.0 * eps2 * v[i]  # |ũ − u| ≤ du
            tr_p += Ps[i, i]
        tr_p = tr_p * (1.0 + n * u_)
        if tangent:  # step 2: the ball of a near-tangent cap
            hi_side = bl >= 1.0 - cut_tol
            sg = 1.0 if hi_side else -1.0
            depth = _fmax(1.0 - bl if hi_side else 1.0 + bh, 0.0)  # 1 − α of the cap
            acc = 0.0
            ok = True
            for i in range(n):
                pti = c[i] + sg * ut[i]  # the touching point c ± u
                acc += u_ * abs(pti) + 1.01 * du[i]
                xs[i] = math.ldexp(pti, e)
                ok = ok and np.isfinite(xs[i])
            rad = math.ldexp(np.sqrt(2.0 * depth * tr_p) * (1.0 + 8.0 * _U)
                             + acc * (1.0 + (n + 1) * u_), e)
            if ok and np.isfinite(rad):
                status[b] = STATUS_TANGENT
                radius[b] = rad
                for i in range(n):
                    points[b, i] = xs[i]
            continue
        if far:
            continue
        # step 3: the S-procedure ellipse of the ω used, and its K
        if clip:
            alc = _fmax(bl, -1.0)
            ahc = _fmin(bh, 1.0)
        else:
            alc, ahc = bl, bh
        m = 0.5 * (alc + ahc)  # m = (α₋ + α₊)/2
        w = 0.5 * (ahc - alc)  # normalized half-width
        w2 = w * w
        if rule == OMEGA_DELLER:
            oms, ioms = _deller_weight(m, w, n)
        else:
            oms, ioms = _min_volume_weight(m, w, n)
        if not oms < 1.0:  # ω = 1: the prior itself (no reduction)
            continue
        sig = 1.0 - oms  # σ
        ta = 0.25 * ((1.0 - ahc) + (1.0 - alc)) * ((1.0 + alc) + (1.0 + ahc))  # (1 − m)(1 + m)
        k = oms * ta + oms * oms * m * m + sig * w2  # K = ω(1 − m²) + ω²m² + σw²
        kap = 12.0 * u_ * (oms * abs(ta) + oms * oms * m * m + sig * w2) / k  # rel. error of K
        # step 4: P − uuᵀ, the rank-one downdate exactly singular along a, in double-double;
        # step 5: the shape Q̃ and its padding β
        rh = 1.0 / th
        pp, pe = two_prod(rh, th)
        rl = rh * (((1.0 - pp) - pe) - rh * tl)  # 1/τ² = rh + rl
        kw = k * ioms  # K/ω
        s_abs = 0.0
        v2 = 0.0
        n_u = 0.0
        n_du = 0.0
        for i in range(n):
            for j in range(n):
                wh, wl = two_prod(gh[i], gh[j])
                wl = wl + (gh[i] * gl[j] + gl[i] * gh[j])  # (Pa)(Pa)ᵀ
                vh, vl = two_prod(wh, rh)
                vl = vl + (wh * rl + wl * rh)  # uuᵀ = (Pa)(Pa)ᵀ/τ²
                s0, se = two_sum(Ps[i, j], -vh)
                S[i, j] = s0 + (se - vl)  # S = P − uuᵀ
                Q[i, j] = kw * S[i, j] + k * (ut[i] * ut[j])
            s_abs += abs(S[i, i])
            v2 += v[i] * v[i]
            n_u += ut[i] * ut[i]
            n_du += du[i] * du[i]
        s_abs = s_abs * (1.0 + n * u_)
        v2 = v2 * (1.0 + (n + 2) * u_)
        n_u = np.sqrt(n_u) * (1.0 + n * u_)
        n_du = np.sqrt(n_du) * (1.0 + n * u_)
        eps_v = 4.0 * eps2 + rt2 + 12.0 * u_ * u_
        eps_s = 2.0 * u_ * s_abs + 2.0 * (eps_v + 6.0 * u_ * u_) * v2 + 6.0 * u_ * u_ * tr_p
        t_q = kw * (s_abs + eps_s) + k * n_u * n_u  # ≥ ‖|Q̃|‖₂ and ≥ tr Q*
        eps = (kap + 6.0 * u_) * t_q + 1.01 * (kw * eps_s + k * (2.0 * n_du * n_u
                                                                 + n_du * n_du))
        beta = 2.1 * (eps + 2.1 * u_ * t_q) + pad_rtol * t_q  # ‖Q̃ − Q*‖ ≤ eps, plus the floor
        # step 6: the centre, and the factor that absorbs its rounding
        sm = sig * m
        dc = 0.0
        a2 = 0.0
        for i in range(n):
            xs[i] = c[i] + sm * ut[i]  # c⁺ = c + σ·m·u
            dc += u_ * abs(xs[i]) + (abs(sm) * (1.0 + 4.0 * u_)) * (5.0 * u_ * abs(ut[i]) + du[i])
            a2 += a[i] * a[i]
        dc = dc * (1.0 + (n + 1) * u_)  # ≥ ‖x̃ − c⁺‖₂
        a2 = a2 * (1.0 + (n + 1) * u_)
        lam_p = _certified_lambda_min(Ps, W)
        # λ_min(Q*) ≥ K/(ω/λ_min(P) + σ|a|²/τ²)
        lam_star = k * (1.0 - kap) / (oms / lam_p + sig * (1.0 + 2.0 * u_) * a2
                                      / (tau2 * (1.0 - rt)))
        if not (np.isfinite(lam_star) and lam_star > 0.0):
            lam_star = 0.0
        lam_lo = (lam_star + 0.5 * beta) * (1.0 - 4.0 * u_)
        s_c = dc / np.sqrt(lam_lo) * (1.0 + 4.0 * u_)  # centre error in thinnest-axis units
        fc = (1.0 + s_c) * (1.0 + s_c) * (1.0 + 8.0 * u_)
        if not outward:  # the floor only (tests: the derived padding is needed)
            beta = pad_rtol * t_q
            fc = 1.0
        # step 0 again: scale back (exact), and the checks that make REDUCED safe
        fine = k > 0.0 and kap < 0.5 and oms > 0.0 and np.isfinite(beta) and beta > 0.0
        for i in range(n):
            for j in range(i, n):
                Qo[i, j] = fc * (Q[i, j] + beta * (1.0 if i == j else 0.0))
                Qo[j, i] = Qo[i, j]  # exactly symmetric (the bounds are symmetric)
        for i in range(n):
            xi = math.ldexp(xs[i], e)
            fine = fine and np.isfinite(xi) and math.ldexp(xi, -e) == xs[i]
            for j in range(n):
                qij = math.ldexp(Qo[i, j], 2 * e)
                fine = fine and np.isfinite(qij) and math.ldexp(qij, -2 * e) == Qo[i, j]
            fine = fine and math.ldexp(Qo[i, i], 2 * e) > 0.0
        if not fine:
            continue
        status[b] = STATUS_REDUCED
        for i in range(n):
            out_c[b, i] = math.ldexp(xs[i], e)
            for j in range(n):
                out_p[b, i, j] = math.ldexp(Qo[i, j], 2 * e)
        if report:  # growth of the thinnest semi-axis, √(λ_min(stored)/λ_min(Q̃))
            lq = _jacobi_lambda_min(Q, W)
            pad_out[b] = np.sqrt(fc * (1.0 + beta / lq)) - 1.0 if lq > 0.0 else np.inf


def cut_nd_full(
    centers: FloatArray,
    shapes: FloatArray,
    normals: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    cut_tol: float,
    pad_rtol: float,
    *,
    clip: bool = True,
    rule: int = OMEGA_MIN_VOLUME,
    outward: bool = True,
    report: bool = True,
) -> NDCut:
    """Outward-rounded parallel cut of B rows in dimension n ≥ 1, every output.

    Parameters
    ----------
    centers, shapes, normals, lo, hi : ndarray
        (B, n), (B, n, n), (B, n), (B,), (B,): validated priors and strips.
    cut_tol : float
        Tangency slack on the normalized offsets.
    pad_rtol : float
        Representability floor of the shape padding (``SHAPE_PAD_RTOL``).
    clip : bool
        Clip the strip to the ellipsoid (``False``: the paper's unclipped Appendix form; the
        bounds must then be finite).
    rule : int
        The S-procedure weight ``ω`` of each row: :data:`OMEGA_MIN_VOLUME` (the minimum-volume
        parallel cut, default) or :data:`OMEGA_DELLER` (the Deller form's relation (10)).
    outward : bool
        ``False`` drops the derived padding (keeping only the ``pad_rtol`` floor, the kernel's
        earlier behaviour): for tests that show the padding is needed. Default ``True``.
    report : bool
        Compute ``NDCut.pad`` (an eigenvalue estimate per REDUCED row); ``False`` leaves it 0.

    Returns
    -------
    NDCut
        Statuses, centres, shapes, tangent balls, offsets and the padding's size.

    Notes
    -----
    Whatever ``ω`` is used, the ellipsoid ``E(c + σmu, (K/ω)(P − uuᵀ) + K·uuᵀ)`` contains the
    exact intersection (an S-procedure combination); the kernel evaluates it in double-double
    where that removes the error, and pads the stored result by a derived bound on what
    remains (``docs/rounding.md``, "The n-D parallel cut"). EMPTY only when certain.
    n ≥ 2 runs a compiled (numba) loop over the rows, compiled on its first call (the 2-D
    closed form has its own kernel and never compiles this one); n = 1 is vectorized numpy.
    """
    B, n = centers.shape
    if n == 1:
        with np.errstate(all="ignore"):
            return _cut_1d(centers, 0.5 * (shapes + np.swapaxes(shapes, 1, 2)), normals, lo, hi,
                           cut_tol, pad_rtol)
    status = np.empty(B, dtype=np.int8)
    out_c = np.empty((B, n))
    out_p = np.empty((B, n, n))
    points = np.empty((B, n))
    radius = np.empty(B)
    al = np.empty(B)
    ah = np.empty(B)
    pad = np.empty(B)
    _cut_nd_kernel(kernel_array(centers), kernel_array(shapes), kernel_array(normals),
                   kernel_array(lo), kernel_array(hi), float(cut_tol), float(pad_rtol),
                   bool(clip), int(rule), bool(outward), bool(report), status, out_c, out_p,
                   points, radius, al, ah, pad)
    return NDCut(status, out_c, out_p, points, radius, al, ah, pad)


def cut_nd(
    centers: FloatArray,
    shapes: FloatArray,
    normals: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    cut_tol: float,
    thin_switch: float,  # noqa: ARG001 (the double-double downdate needs no switch)
    pad_rtol: float,
) -> tuple[np.ndarray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Vectorized parallel cut of B rows in dimension n ≥ 1 (numpy), outward-rounded.

    Returns
    -------
    tuple
        ``(status (B,) int8, centers (B, n), shapes (B, n, n), points (B, n), alpha_lo (B,),
        alpha_hi (B,))``: :func:`cut_nd_full` without the tangent radii and pad sizes.
        ``thin_switch`` is unused (the downdate ``P − uuᵀ`` is always formed in double-double).
    """
    r = cut_nd_full(centers, shapes, normals, lo, hi, cut_tol, pad_rtol, report=False)
    return r.status, r.centers, r.shapes, r.points, r.alpha_lo, r.alpha_hi


def tangent_ball_misses_nd(t: FloatArray, rad: float, a: FloatArray, lo: float,
                           hi: float) -> bool:
    """Whether the strip ``lo ≤ aᵀx ≤ hi`` certainly misses the ball ``|x − t| ≤ rad`` (n-D).

    ``aᵀt`` is formed as a double-double and ``rad·‖a‖`` rounded up, so ``True`` is certain
    (as :func:`tangent_ball_misses` in 2-D).
    """
    n = t.shape[0]
    with np.errstate(all="ignore"):
        s, es = _dot2_v(a[None], t[None])
        s0, e0 = float(s[0]), float(es[0])
        reach = rad * float(np.sqrt(np.sum(a * a))) * (1.0 + 4.0 * (n + 2) * _U) \
            + 2.0 * (2 * n + 2) ** 2 * _U * _U * float(np.sum(np.abs(a * t)))
        if lo > -math.inf:
            d = (lo - s0) - e0  # lo − aᵀt
            if d * (1.0 - 4.0 * _U) > reach + 2.0 * _U * abs(lo):
                return True
        if hi < math.inf:
            d = (s0 - hi) + e0  # aᵀt − hi
            if d * (1.0 - 4.0 * _U) > reach + 2.0 * _U * abs(hi):
                return True
    return False


def check_priors_nd(
    centers: FloatArray, shapes: FloatArray, sym_rtol: float, pd_rtol: float
) -> tuple[int, int]:
    """First invalid row of n-D priors ``(row, code)`` (``(-1, 0)`` if none), numpy version.

    The positive-definiteness test is run on each matrix divided by a power of two near its
    largest entry (exact), so priors of any magnitude (``1e±300·I``) are judged alike.
    """
    fin_c = np.isfinite(centers).all(axis=1)
    if not fin_c.all():
        return int(np.argmin(fin_c)), CODE_NONFINITE
    fin_p = np.isfinite(shapes).all(axis=(1, 2))
    if not fin_p.all():
        return int(np.argmin(fin_p)), CODE_NONFINITE_SHAPE
    big = np.abs(shapes).max(axis=(1, 2))
    scale = np.maximum(1.0, big)
    asym = np.abs(shapes - np.swapaxes(shapes, 1, 2)).max(axis=(1, 2)) / scale
    bad = asym > sym_rtol
    if bad.any():
        return int(np.argmax(bad)), CODE_ASYMMETRIC
    ex = np.frexp(np.where(big > 0.0, big, 1.0))[1]
    unit = np.ldexp(shapes, -ex[:, None, None])  # max entry in [1/2, 1)
    eig = np.linalg.eigvalsh(0.5 * (unit + np.swapaxes(unit, 1, 2)))
    bad = (eig[:, 0] <= pd_rtol * np.maximum(eig[:, -1], 0.0)) | (eig[:, -1] <= 0.0)
    if bad.any():
        return int(np.argmax(bad)), CODE_NOT_PD
    return -1, CODE_OK


def all_active(shape: tuple[int, int]) -> BoolArray:
    """Return an all-true activity mask of the given shape."""
    return np.ones(shape, dtype=np.bool_)
