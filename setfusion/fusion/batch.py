"""Raw kernels of the closed-form parallel cut and of sequential cuts (numba).

Nothing here validates or builds set objects: these functions work on raw float64 arrays and
records, and are called by :mod:`setfusion.fusion.closed_form` (and the Deller form), which
validates at the public boundary.

The update (``docs/theory.md``, "The parallel cut with clipping"; [BGT81], [Tod82] in its
"References"), for ``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}`` in dimension ``n ≥ 2``::

    τ = √(aᵀPa), u = Pa/τ, α∓ = (lo|hi − aᵀc)/τ, clipped to [−1, 1]
    m = (α₋ + α₊)/2, p = α₋α₊, w = (α₊ − α₋)/2, η = 1 + n·p          (η ≤ 0: unchanged)
    h = (1 + p)/2 + n·m²,  √D = √(h² − (n + 1)·η·m²),  σ = η/(h + √D)
    c⁺ = c + σ·m·u,  P⁺ = (K/ω)·(P − uuᵀ) + K·uuᵀ,  ω = 1 − σ,  K = ω(1 − m²) + ω²m² + σw²

with ``D = (h − η)² + (n − 1)·η·w²`` and ``1 − σ`` evaluated without cancellation, and
``P − uuᵀ`` formed exactly singular along ``a`` (2-D: ``(det P/τ²)·vvᵀ``, ``v = (−a₂, a₁)``; n-D:
in double-double). Every result is rounded outward: it contains the exact intersection of the
given doubles (``docs/rounding.md``, "The 2-D parallel cut" and "The n-D parallel cut").

* :func:`cut2` — one 2-D minimum-volume cut on scalars (records in, a record out);
* :func:`cut_nd` — one cut in any dimension, minimum-volume or the Deller form's weight, on
  arrays (the current set is overwritten where the cut reduces it);
* :func:`sequence_rows` — the one state machine of sequential cuts (REDUCED → a TANGENT ball →
  EMPTY), row by row: every sequential path of the toolkit (one strip or many, one ellipsoid or
  a batch, the closed form and the Deller form) runs it.

Status codes (``int8``): :data:`STATUS_REDUCED` = 0, :data:`STATUS_UNCHANGED` = 1,
:data:`STATUS_TANGENT` = 2, :data:`STATUS_EMPTY` = 3 (a larger code is a worse outcome).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._typing import FloatArray
from .eft import UNIT_ROUNDOFF, dot2, two_prod, two_sum

STATUS_REDUCED: int = 0
"""Status code: the ellipsoid was reduced."""
STATUS_UNCHANGED: int = 1
"""Status code: no strip reduced the ellipsoid."""
STATUS_TANGENT: int = 2
"""Status code: the intersection lies in a ball too small to carry an ellipsoid (a point)."""
STATUS_EMPTY: int = 3
"""Status code: the intersection is empty."""

OMEGA_MIN_VOLUME: int = 0
"""``NDRule.rule``: the minimum-volume parallel cut's ``ω``."""
OMEGA_DELLER: int = 1
"""``NDRule.rule``: the Deller form's ``ω = 1/(1 + λ)``, ``λ`` of relation (10)."""

_U = UNIT_ROUNDOFF
_K_ALPHA = 8.0  # rounding-error constants of the 2-D kernel, derived in docs/rounding.md
_K_SHAPE = 56.0
_K_CENTER = 8.0
_K_RADIUS = 16.0
_SAFE_LO = 2.0**-400  # max(P), max|a|, |c| and finite bounds inside (_SAFE_LO, _SAFE_HI)
_SAFE_HI = 2.0**400  # are computed without rescaling
_TINY = 2.0**-1000  # a REDUCED shape keeps det/q00 above this (its Cholesky factor is normal)
_ND_CENTER_MAX = 2.0**500  # |c| (after rescaling) beyond this: the prior is returned
_ND_BOUND_CLAMP = 2.0**600  # bounds are clamped here after rescaling (changes no outcome)
_ND_TINY = 2.0**-900  # absolute slack of the certified λ_min (underflow of the Cholesky test)
_JACOBI_SWEEPS = 10  # at most this many sweeps of the λ_min estimate (quadratic convergence)
_JACOBI_OFF = 1e-30  # converged: Σ off-diagonal² ≤ this·Σ diagonal² (the eigenvalues then err
# by ~ off²/gap, second order: far below the rounding of the entries)


# ------------------------------------------------------------------------------- records
class CutTols(NamedTuple):
    """The tolerances of a cut: :data:`~setfusion.tolerances.CUT_TOL`, ``SHAPE_PAD_RTOL``."""

    cut_tol: float  # slack on the normalized offsets
    pad_rtol: float  # representability floor of the padding


class NDRule(NamedTuple):
    """The settings of the n-D kernel :func:`cut_nd`."""

    rule: int  # OMEGA_MIN_VOLUME or OMEGA_DELLER: the S-procedure weight ω
    clip: bool  # clip the strip to the ellipsoid (False: the paper's unclipped Appendix form)
    report: bool  # compute Cut.pad (an eigenvalue estimate per REDUCED cut)


class Ellipse2(NamedTuple):
    """A 2-D ellipse ``E(c, P)``: ``c = (c0, c1)``, ``P = [[p00, p01], [p01, p11]]``."""

    c0: float
    c1: float
    p00: float
    p01: float
    p11: float


class Strip2(NamedTuple):
    """A 2-D strip ``{lo ≤ a0·x0 + a1·x1 ≤ hi}``."""

    a0: float
    a1: float
    lo: float
    hi: float


class Cut2(NamedTuple):
    """The outcome of :func:`cut2`."""

    status: int  # one of the status codes
    ellipse: Ellipse2  # REDUCED: the fused ellipse (outward-rounded); otherwise the prior
    t0: float  # TANGENT: the centre (t0, t1) and the radius of a ball holding the intersection
    t1: float
    radius: float
    alpha_lo: float  # the unclipped normalized offsets α∓ (∓inf for a half-space)
    alpha_hi: float


class Cut(NamedTuple):
    """The outcome of :func:`cut_nd`, besides the sets it writes in place."""

    status: int  # one of the status codes
    radius: float  # TANGENT: the radius of a ball around the written point holding the region
    alpha_lo: float  # the unclipped normalized offsets α∓ (∓inf for a half-space)
    alpha_hi: float
    pad: float  # REDUCED (NDRule.report): growth of the thinnest semi-axis by the rounding


class SequenceOut(NamedTuple):
    """The outputs of :func:`sequence_rows`, B rows of dimension n with M strips each."""

    status: np.ndarray  # (B,) int8: the row's worst outcome
    centers: FloatArray  # (B, n) the fused set (REDUCED, UNCHANGED), else the prior
    shapes: FloatArray  # (B, n, n) (the prior's symmetrized)
    points: FloatArray  # (B, n) a TANGENT row's point (else the prior centre)
    radius: FloatArray  # (B,) its ball's radius (else 0)
    pad: FloatArray  # (B,) the largest Cut.pad of a REDUCED row's cuts (else 0)
    strip_status: np.ndarray  # (B, M) int8: what strip j did to the set current at its turn
    alpha: FloatArray  # (B, 2) the offsets (α₋, α₊) of the cut that emptied the row (else 0)


def new_sequence(B: int, M: int, n: int) -> SequenceOut:
    """Output arrays of :func:`sequence_rows` for B rows of dimension n with M strips each."""
    return SequenceOut(np.empty(B, np.int8), np.empty((B, n)), np.empty((B, n, n)),
                       np.empty((B, n)), np.empty(B), np.empty(B), np.empty((B, M), np.int8),
                       np.empty((B, 2)))


# --------------------------------------------------------------------------------------- 2-D
@njit(cache=True, error_model="numpy")
def cut2(e, s, tols):  # noqa: PLR0915 - one derivation, step by step
    """One 2-D minimum-volume parallel cut, rounded outward (``docs/rounding.md``, 2-D steps).

    Parameters
    ----------
    e : Ellipse2
        The prior (symmetric shape).
    s : Strip2
        The strip (validated: nonzero normal, ``lo < hi``, one bound finite).
    tols : CutTols
        The tolerances.

    Returns
    -------
    Cut2
        The status, the fused ellipse (REDUCED), the ball of a TANGENT cap and the offsets.

    Notes
    -----
    The result contains the exact intersection of the given double inputs: ``α∓`` are computed
    as if in double-double and widened by a rigorous bound of their error, EMPTY is returned
    only when the widened strip misses the ellipse, and the shape is the S-procedure ellipse of
    the computed σ padded by a bound on its rounding error and on the centre's. Inputs of
    extreme magnitude are rescaled by powers of two (exact, step 0); a result that overflows
    when scaled back, or whose factor would leave the normal range, is replaced by the prior
    (UNCHANGED).
    """
    cut_tol, pad_rtol = tols
    # step 0: x' = x/2^ex with P' = P/2^(2ex), a' = a/2^ea, bounds /2^(ex+ea): exact
    pm = max(e.p00, e.p11)
    am = max(abs(s.a0), abs(s.a1))
    safe = (_SAFE_LO < pm < _SAFE_HI) and (_SAFE_LO < am < _SAFE_HI) and \
        abs(e.c0) < _SAFE_HI and abs(e.c1) < _SAFE_HI and \
        (s.lo == -math.inf or abs(s.lo) < _SAFE_HI) and (s.hi == math.inf or abs(s.hi) < _SAFE_HI)
    ex = 0 if safe else math.frexp(pm)[1] // 2
    ea = 0 if safe else math.frexp(am)[1]
    c0, c1 = math.ldexp(e.c0, -ex), math.ldexp(e.c1, -ex)
    p00, p01, p11 = (math.ldexp(e.p00, -2 * ex), math.ldexp(e.p01, -2 * ex),
                     math.ldexp(e.p11, -2 * ex))
    a0, a1 = math.ldexp(s.a0, -ea), math.ldexp(s.a1, -ea)
    lo, hi = math.ldexp(s.lo, -ex - ea), math.ldexp(s.hi, -ex - ea)
    # step 1: the normalized offsets, with a certain error bound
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
    sc, esc = dot2(a0, c0, a1, c1)  # aᵀc, as a double-double
    ac_abs = abs(a0 * c0) + abs(a1 * c1)
    lo_inf = lo == -math.inf
    hi_inf = hi == math.inf
    lof = 0.0 if lo_inf else lo  # a finite stand-in keeps the arithmetic free of NaN
    hif = 0.0 if hi_inf else hi
    d, ed = two_sum(lof, -sc)
    d = d + (ed - esc)  # lo − aᵀc
    al = d * itau  # α₋ = (lo − aᵀc)/τ
    # e_α = 8·(1/τ)·(|d|(u + ρ) + u²(|lo| + |a₀c₀| + |a₁c₁|)): bl is a certain lower bound of α₋
    bl = al - _K_ALPHA * itau * (abs(d) * (_U + rt) + _U * _U * (abs(lof) + ac_abs))
    d, ed = two_sum(hif, -sc)
    d = d + (ed - esc)  # hi − aᵀc
    ah = d * itau  # α₊ = (hi − aᵀc)/τ
    bh = ah + _K_ALPHA * itau * (abs(d) * (_U + rt) + _U * _U * (abs(hif) + ac_abs))
    al = -math.inf if lo_inf else al
    bl = -math.inf if lo_inf else bl
    ah = math.inf if hi_inf else ah
    bh = math.inf if hi_inf else bh
    # step 2: certified statuses
    if bl > 1.0 or bh < -1.0:  # the widened strip misses the ellipse: certainly empty
        return Cut2(STATUS_EMPTY, e, 0.0, 0.0, 0.0, al, ah)
    u0 = pa0 * itau  # u = Pa/τ
    u1 = pa1 * itau
    if bl >= 1.0 - cut_tol or bh <= -1.0 + cut_tol:  # a cap of depth ≤ cut_tol: a ball
        sg = 1.0 if bl >= 1.0 - cut_tol else -1.0
        depth = 1.0 - bl if sg > 0.0 else 1.0 + bh  # 1 − α of the cap, ≥ 0
        x0 = c0 + sg * u0  # the touching point c ± u
        x1 = c1 + sg * u1
        lam = 0.5 * (p00 + p11) + math.sqrt(0.25 * (p00 - p11) ** 2 + p01 * p01)  # λ_max(P)
        rad = math.sqrt(lam * 2.0 * depth)  # cap ⊆ ball(c ± u, √λ_max·√(2(1 − α)))
        rad = rad * (1.0 + _K_RADIUS * _U) + _K_RADIUS * _U * (
            abs(x0) + abs(x1) + abs(u0) + abs(u1))
        return Cut2(STATUS_TANGENT, e, math.ldexp(x0, ex), math.ldexp(x1, ex),
                    math.ldexp(rad, ex), al, ah)
    alc = max(bl, -1.0)  # clipping (essential)
    ahc = min(bh, 1.0)
    m = 0.5 * (alc + ahc)  # m = (α₋ + α₊)/2
    p = alc * ahc  # p = α₋α₊
    eta = 1.0 + 2.0 * p  # η = 1 + n·p   (η ≤ 0: unchanged)
    if eta <= 0.0:
        return Cut2(STATUS_UNCHANGED, e, 0.0, 0.0, 0.0, al, ah)
    w = 0.5 * (ahc - alc)  # normalized half-width
    w2 = w * w
    h = 0.5 * (1.0 + p) + 2.0 * m * m  # h = (1 + p)/2 + n·m²
    hme = 2.0 * w2 - 0.5 * (1.0 - p)  # h − η = n·w² − (1 − p)/2
    sd = math.sqrt(hme * hme + eta * w2)  # √D, D = (h − η)² + (n − 1)·η·w²
    hsd = h + sd
    # 1 − σ = (n − 1)·η·w²/((h + √D)(√D − h + η)) if h ≤ η, else (√D + h − η)/(h + √D)
    neg = hme <= 0.0
    num = eta * w2 if neg else sd + hme
    den = (sd - hme) * hsd if neg else hsd
    oms = num / den  # ω = 1 − σ
    ioms = den / num  # 1/ω (independent of ω: the two divisions overlap)
    # step 3: the S-procedure ellipse of σ = 1 − ω contains the region exactly: in
    # z = L⁻¹(x − c), (1 − σ)|z⊥|² + (t − σm)² ≤ K, t = eᵀz, K = ω(1 − m)(1 + m) + ω²m² + σw²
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
    # step 4: λ_min(P⁺ + βI) ≥ max(β/2, det P⁺/tr P⁺·(1 − 128u)): 1/λ_lo in one division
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
    fine = oms > 0.0 and q00 > 0.0 and det > q00 * _TINY and det < math.inf and \
        q00 < math.inf and q11 < math.inf and abs(x0) < math.inf and abs(x1) < math.inf
    if fine and not safe:  # scaled back (exact); the factor must stay in the normal range
        sq = math.ldexp(det / q00, 2 * ex)  # s = q11 − q01²/q00 = det/q00, scaled back
        x0, x1 = math.ldexp(x0, ex), math.ldexp(x1, ex)
        q00, q01, q11 = math.ldexp(q00, 2 * ex), math.ldexp(q01, 2 * ex), math.ldexp(q11, 2 * ex)
        fine = abs(x0) < math.inf and abs(x1) < math.inf and q00 < math.inf and \
            q11 < math.inf and sq < math.inf and q00 > _TINY and sq > _TINY
    if not fine:
        return Cut2(STATUS_UNCHANGED, e, 0.0, 0.0, 0.0, al, ah)
    return Cut2(STATUS_REDUCED, Ellipse2(x0, x1, q00, q01, q11), 0.0, 0.0, 0.0, al, ah)


# ---------------------------------------------------------------------------------------- n-D
# The n-D kernel is outward-rounded like the 2-D one; its bound is derived in docs/rounding.md,
# "The n-D parallel cut", whose steps the comments name.
@njit(cache=True, error_model="numpy")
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
    ``n(1 − b²) ≥ G`` of no reduction) is returned (``docs/rounding.md``, "The Deller form").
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
        lam = np.minimum(lam, W[i, i])
    return lam


@njit(cache=True, error_model="numpy")
def _certified_lambda_min(A, W):
    """A certain lower bound ``t ≥ 0`` of ``λ_min(A)`` (symmetric ``A``; ``W`` scratch).

    ``t = λ̃_min/2`` (Jacobi's estimate), certified by a Cholesky factorization of
    ``fl(A − (t + c)I)``, ``c = 4(n + 2)u·tr A``, that runs to completion (docs/rounding.md,
    "The n-D parallel cut", step 6); 0 when the test fails.
    """
    n = A.shape[0]
    t = 0.5 * np.maximum(_jacobi_lambda_min(A, W), 0.0)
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


def certified_lambda_min(P: FloatArray) -> FloatArray:
    """A certain lower bound ``t ≥ 0`` of ``λ_min(P[b])`` for symmetric ``P`` (B, n, n).

    The n-D kernel's own bound (docs/rounding.md, "The n-D parallel cut", step 6): half of
    Jacobi's estimate, certified by a Cholesky test; 0 where the test fails.
    """
    A = np.ascontiguousarray(P, dtype=np.float64)
    W = np.empty(A.shape[1:])
    return np.array([_certified_lambda_min(A[b], W) for b in range(A.shape[0])])


@njit(cache=True, error_model="numpy")
def _cut_1d(center, shape, normal, lo, hi, tols, point):
    """The interval intersection (n = 1), rounded outward (docs/rounding.md, n-D step 7)."""
    cut_tol, pad_rtol = tols
    c, p, a = center[0], shape[0, 0], normal[0]
    r = np.sqrt(p) * (1.0 + 4.0 * _U)  # ≥ √p
    e_lo = c - r
    e_lo = e_lo - 2.0 * _U * abs(e_lo)  # the prior [c − √p, c + √p], rounded outward
    e_hi = c + r
    e_hi = e_hi + 2.0 * _U * abs(e_hi)
    q1, q2 = lo / a, hi / a  # the strip in x
    s_lo = np.minimum(q1, q2)
    s_hi = np.maximum(q1, q2)
    s_lo = s_lo - 2.0 * _U * abs(s_lo)
    s_hi = s_hi + 2.0 * _U * abs(s_hi)
    x_lo = np.maximum(e_lo, s_lo)
    x_hi = np.minimum(e_hi, s_hi)
    tau = abs(a) * np.sqrt(p)
    al = (lo - a * c) / tau
    ah = (hi - a * c) / tau
    if x_lo > x_hi:  # certain: both intervals were rounded outward
        return Cut(STATUS_EMPTY, 0.0, al, ah, 0.0)
    if s_lo <= e_lo and s_hi >= e_hi:
        return Cut(STATUS_UNCHANGED, 0.0, al, ah, 0.0)
    mid = 0.5 * (x_lo + x_hi)
    half = np.maximum(x_hi - mid, mid - x_lo) * (1.0 + 4.0 * _U)
    q = half * half * (1.0 + 4.0 * _U + pad_rtol)
    if al >= 1.0 - cut_tol or ah <= -1.0 + cut_tol or not q > 0.0 or not np.isfinite(q):
        point[0] = mid
        return Cut(STATUS_TANGENT, half * (1.0 + 4.0 * _U) + 2.0 * _U * abs(mid), al, ah, 0.0)
    center[0] = mid
    shape[0, 0] = q
    return Cut(STATUS_REDUCED, 0.0, al, ah, np.sqrt(1.0 + 4.0 * _U + pad_rtol) - 1.0)


@njit(cache=True, error_model="numpy")
def cut_nd(center, shape, normal, lo_in, hi_in, tols, nd, point):  # noqa: PLR0915
    """One outward-rounded parallel cut in dimension n ≥ 1 (docs/rounding.md, n-D steps).

    Parameters
    ----------
    center, shape : ndarray
        (n,), (n, n): the current set (``shape`` symmetric), overwritten by the fused set when
        the cut reduces it.
    normal : ndarray
        (n,) the strip's normal; ``lo_in``, ``hi_in`` its bounds (validated).
    tols : CutTols
        The tolerances.
    nd : NDRule
        The weight ``ω`` (minimum volume or the Deller form's), clipping, and whether to report
        the padding's size.
    point : ndarray
        (n,) written with the centre of a TANGENT cut's ball.

    Returns
    -------
    Cut
        The status, a TANGENT ball's radius, the unclipped offsets and the padding's size.

    Notes
    -----
    Whatever ``ω`` is used, the ellipsoid ``E(c + σmu, (K/ω)(P − uuᵀ) + K·uuᵀ)`` contains the
    exact intersection (an S-procedure combination); the kernel evaluates it in double-double
    where that removes the error, and pads the stored result by a derived bound on what
    remains. EMPTY only when certain. ``n = 1`` is the interval intersection.
    """
    n = center.shape[0]
    if n == 1:
        return _cut_1d(center, shape, normal, lo_in, hi_in, tols, point)
    cut_tol, pad_rtol = tols
    u_ = _U
    vec = np.empty((9, n))
    c, a, gh, gl, abs_pa, ut, v, du, xs = (vec[0], vec[1], vec[2], vec[3], vec[4], vec[5],
                                           vec[6], vec[7], vec[8])
    mat = np.empty((5, n, n))
    Ps, S, Q, Qo, W = mat[0], mat[1], mat[2], mat[3], mat[4]
    eps2 = 2.0 * (2 * n * u_ / (1.0 - 2 * n * u_)) ** 2  # 2γ₂ₙ²: pair error of Dot2
    edd = 2.0 * (2 * n + 2) ** 2 * u_ * u_  # pair error of lo − aᵀc, relative to |lo| + |a|ᵀ|c|
    # step 0: exact power-of-two rescaling of extreme rows; centres too far to be located
    dmax = shape[0, 0]
    amax = abs(normal[0])
    for i in range(1, n):
        dmax = np.maximum(dmax, shape[i, i])
        amax = np.maximum(amax, abs(normal[i]))
    e = 0
    f = 0
    if not (dmax > _SAFE_LO and dmax < _SAFE_HI and amax > _SAFE_LO and amax < _SAFE_HI):
        e = math.frexp(dmax)[1] // 2
        f = math.frexp(amax)[1]
    cmax = 0.0
    for i in range(n):
        c[i] = math.ldexp(center[i], -e)
        a[i] = math.ldexp(normal[i], -f)
        cmax = np.maximum(cmax, abs(c[i]))
        for j in range(n):
            Ps[i, j] = math.ldexp(shape[i, j], -2 * e)
    lo = np.minimum(np.maximum(math.ldexp(lo_in, -(e + f)), -_ND_BOUND_CLAMP), _ND_BOUND_CLAMP)
    hi = np.minimum(np.maximum(math.ldexp(hi_in, -(e + f)), -_ND_BOUND_CLAMP), _ND_BOUND_CLAMP)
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
    al_out = -np.inf if lo_in == -np.inf else al
    ah_out = np.inf if hi_in == np.inf else ah
    # step 2: certified statuses
    if not far and (bl > 1.0 or bh < -1.0):
        return Cut(STATUS_EMPTY, 0.0, al_out, ah_out, 0.0)
    tangent = not far and (bl >= 1.0 - cut_tol or bh <= -1.0 + cut_tol)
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
        depth = np.maximum(1.0 - bl if hi_side else 1.0 + bh, 0.0)  # 1 − α of the cap
        acc = 0.0
        ok = True
        for i in range(n):
            pti = c[i] + sg * ut[i]  # the touching point c ± u
            acc += u_ * abs(pti) + 1.01 * du[i]
            xs[i] = math.ldexp(pti, e)
            ok = ok and np.isfinite(xs[i])
        rad = math.ldexp(np.sqrt(2.0 * depth * tr_p) * (1.0 + 8.0 * _U)
                         + acc * (1.0 + (n + 1) * u_), e)
        if not (ok and np.isfinite(rad)):
            return Cut(STATUS_UNCHANGED, 0.0, al_out, ah_out, 0.0)
        for i in range(n):
            point[i] = xs[i]
        return Cut(STATUS_TANGENT, rad, al_out, ah_out, 0.0)
    if far:
        return Cut(STATUS_UNCHANGED, 0.0, al_out, ah_out, 0.0)
    # step 3: the S-procedure ellipse of the ω used, and its K
    alc, ahc = (np.maximum(bl, -1.0), np.minimum(bh, 1.0)) if nd.clip else (bl, bh)
    m = 0.5 * (alc + ahc)  # m = (α₋ + α₊)/2
    w = 0.5 * (ahc - alc)  # normalized half-width
    w2 = w * w
    if nd.rule == OMEGA_DELLER:  # ω = 1/(1 + λ), λ of relation (10)
        lam = deller_lambda(m, w, n)
        oms = 1.0 / (1.0 + lam) if lam > 0.0 else 1.0
        ioms = 1.0 / oms
    else:
        oms, ioms = _min_volume_weight(m, w, n)
    if not oms < 1.0:  # ω = 1: the prior itself (no reduction)
        return Cut(STATUS_UNCHANGED, 0.0, al_out, ah_out, 0.0)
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
        return Cut(STATUS_UNCHANGED, 0.0, al_out, ah_out, 0.0)
    for i in range(n):
        center[i] = math.ldexp(xs[i], e)
        for j in range(n):
            shape[i, j] = math.ldexp(Qo[i, j], 2 * e)
    pad = 0.0
    if nd.report:  # growth of the thinnest semi-axis, √(λ_min(stored)/λ_min(Q̃))
        lq = _jacobi_lambda_min(Q, W)
        pad = np.sqrt(fc * (1.0 + beta / lq)) - 1.0 if lq > 0.0 else np.inf
    return Cut(STATUS_REDUCED, 0.0, al_out, ah_out, pad)


# ------------------------------------------------------------------------ sequential cuts
@njit(cache=True, error_model="numpy")
def tangent_ball_misses(t, rad, a, lo, hi):
    """Whether the strip ``lo ≤ aᵀx ≤ hi`` certainly misses the ball ``|x − t| ≤ rad``.

    The ball holds a near-tangent intersection; the test is rounded so that ``True`` is certain:
    ``aᵀt`` is formed as a double-double (``Dot2``) and ``rad·‖a‖`` is rounded up
    (docs/rounding.md, "The n-D parallel cut", step 2).
    """
    n = t.shape[0]
    s, es = two_prod(a[0], t[0])  # aᵀt = s + es
    at_abs = abs(a[0] * t[0])
    a2 = a[0] * a[0]
    for k in range(1, n):
        h, r = two_prod(a[k], t[k])
        s, q = two_sum(s, h)
        es = es + (q + r)
        at_abs += abs(a[k] * t[k])
        a2 += a[k] * a[k]
    reach = rad * np.sqrt(a2) * (1.0 + 4.0 * (n + 2) * _U) \
        + 2.0 * (2 * n + 2) ** 2 * _U * _U * at_abs  # ≥ rad·‖a‖ plus the error of aᵀt
    if lo > -math.inf and ((lo - s) - es) * (1.0 - 4.0 * _U) > reach + 2.0 * _U * abs(lo):
        return True  # lo − aᵀt > rad·‖a‖
    return hi < math.inf and ((s - hi) + es) * (1.0 - 4.0 * _U) > reach + 2.0 * _U * abs(hi)


@njit(cache=True, nogil=True, error_model="numpy")
def sequence_rows(i0, i1, centers, shapes, normals, lo, hi, active, tols, nd, out):
    """Sequential cuts of the rows ``i0 ≤ i < i1``, written into ``out`` (a :class:`SequenceOut`).

    Row ``i`` is the prior ``E(centers[i], shapes[i])`` cut by its active strips
    ``{lo[i, j] ≤ normals[i, j]ᵀx ≤ hi[i, j]}`` in the order of ``j``, each against the set
    current at its turn. The state machine: while the set is an ellipsoid each strip cuts it
    (REDUCED replaces it, UNCHANGED keeps it); a TANGENT cut leaves a ball holding the region,
    and a later strip empties that state only if it certainly misses the ball; once EMPTY,
    every later strip is EMPTY.

    ``nd`` ``None`` runs the 2-D minimum-volume kernel :func:`cut2` (numba prunes the other
    branch: this specialization never compiles :func:`cut_nd`); an :class:`NDRule` runs
    :func:`cut_nd` with its settings (any dimension, the Deller form). ``nogil``: the rows may be
    split over threads (:func:`setfusion._numba.run_chunks`), each writing only its own rows.
    """
    n = centers.shape[1]
    c = np.empty(n)  # the current ellipsoid E(c, P)
    P = np.empty((n, n))
    t = np.empty(n)  # the centre of a TANGENT state's ball
    for i in range(i0, i1):
        for k in range(n):
            c[k] = centers[i, k]
            t[k] = centers[i, k]
            for m in range(n):
                P[k, m] = 0.5 * (shapes[i, k, m] + shapes[i, m, k])  # symmetrized
        state = STATUS_UNCHANGED  # the worst outcome so far
        rad = 0.0
        pad = 0.0
        out.alpha[i, 0] = 0.0
        out.alpha[i, 1] = 0.0
        for j in range(normals.shape[1]):
            code = STATUS_UNCHANGED
            if not active[i, j]:
                pass  # an inactive strip (padding of a row with fewer): its code stays UNCHANGED
            elif state == STATUS_EMPTY:
                code = STATUS_EMPTY
            elif state == STATUS_TANGENT:  # the region lies in the ball (t, rad)
                if tangent_ball_misses(t, rad, normals[i, j], lo[i, j], hi[i, j]):
                    code = STATUS_EMPTY
            else:
                if nd is None:  # the 2-D minimum-volume kernel, on scalars
                    r2 = cut2(Ellipse2(c[0], c[1], P[0, 0], P[0, 1], P[1, 1]),
                              Strip2(normals[i, j, 0], normals[i, j, 1], lo[i, j], hi[i, j]),
                              tols)
                    r = Cut(r2.status, r2.radius, r2.alpha_lo, r2.alpha_hi, 0.0)
                    if r.status == STATUS_REDUCED:
                        c[0], c[1] = r2.ellipse.c0, r2.ellipse.c1
                        P[0, 0], P[1, 1] = r2.ellipse.p00, r2.ellipse.p11
                        P[0, 1] = P[1, 0] = r2.ellipse.p01
                    elif r.status == STATUS_TANGENT:
                        t[0], t[1] = r2.t0, r2.t1
                else:  # writes (c, P) when it reduces, t when tangent
                    r = cut_nd(c, P, normals[i, j], lo[i, j], hi[i, j], tols, nd, t)
                code = r.status
                if code == STATUS_REDUCED:
                    pad = max(pad, r.pad)
                elif code == STATUS_TANGENT:
                    rad = r.radius
                elif code == STATUS_EMPTY:
                    out.alpha[i, 0] = r.alpha_lo
                    out.alpha[i, 1] = r.alpha_hi
            out.strip_status[i, j] = code
            if code != STATUS_UNCHANGED:  # REDUCED only while an ellipsoid; then worse codes
                state = code
        out.status[i] = state
        out.radius[i] = rad if state == STATUS_TANGENT else 0.0
        out.pad[i] = pad if state == STATUS_REDUCED else 0.0
        for k in range(n):
            out.points[i, k] = t[k] if state == STATUS_TANGENT else centers[i, k]
            out.centers[i, k] = c[k] if state <= STATUS_UNCHANGED else centers[i, k]
            for m in range(n):
                out.shapes[i, k, m] = P[k, m] if state <= STATUS_UNCHANGED else \
                    0.5 * (shapes[i, k, m] + shapes[i, m, k])
