"""Checks of the joint methods' results in exact rational arithmetic (internal).

The conic solvers return floating-point points that satisfy their constraints only to a
tolerance. The two statements the joint methods make are therefore checked afterwards, in exact
rational arithmetic (:class:`fractions.Fraction`; every float64 is a dyadic rational, so the
given inputs are read exactly), about the **given** double-precision inputs:

* **emptiness** (:func:`farkas_certifies_empty`): nonnegative multipliers ``μ`` of valid
  half-spaces ``gₖᵀx ≤ bₖ`` such that the combined half-space ``gᵀx ≤ β`` (``g = Σμₖgₖ``,
  ``β = Σμₖbₖ``) misses the prior ellipsoid: ``gᵀc − β > 0`` and ``(gᵀc − β)² > gᵀPg``;
* **containment** (:func:`s_procedure_certifies`): multipliers ``τ₀, τᵢ ≥ 0`` such that
  ``f(x) − τ₀q₀(x) − Στᵢlᵢ(x)`` is a negative definite quadratic form in ``(x, 1)``, where ``f`` is
  the returned ellipsoid's form minus one, ``q₀`` the prior's and ``lᵢ = (aᵢᵀx − loᵢ)(aᵢᵀx − hiᵢ)``
  (the S-procedure; on the region every ``q ≤ 0``, hence ``f ≤ 0``).

The multipliers come from the solvers (floating point); only their *check* is exact, so a
wrong multiplier can make a check fail but never make a wrong statement pass. See
``docs/rounding.md``, section "The joint methods: checked certificates", and ``docs/theory.md``,
section "The S-procedure SDP".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .._typing import FloatArray
from ..sets import Ellipsoid, Strip

__all__ = [
    "ExactRegion",
    "exact_region",
    "farkas_certifies_empty",
    "s_procedure_certifies",
]

_SUPPORT_MARGIN = 2.0 ** -40  # relative outward step of a rounded support value (then checked)
_SUPPORT_TRIES = 8


def _q(x: float) -> Fraction:
    """The exact rational value of a double."""
    return Fraction(float(x))


def _dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(a, b, strict=True)), Fraction(0))


def _matvec(A: Sequence[Sequence[Fraction]], x: Sequence[Fraction]) -> list[Fraction]:
    return [_dot(row, x) for row in A]


def _to_int_matrix(A: Sequence[Sequence[Fraction]]) -> tuple[list[list[int]], int]:
    """``A = A_int / 2ᵏ`` for a matrix of dyadic rationals: ``(A_int, k)``."""
    k = max(v.denominator.bit_length() - 1 for row in A for v in row)
    if any(v.denominator & (v.denominator - 1) for row in A for v in row):
        raise ValueError("expected dyadic rationals")  # pragma: no cover - internal use
    return [[v.numerator << (k - (v.denominator.bit_length() - 1)) for v in row]
            for row in A], k


def _leading_minors(A: list[list[int]]) -> list[int]:
    """Leading principal minors of an integer matrix (Bareiss fraction-free elimination).

    A zero pivot stops the elimination; the minors from there on are reported as 0.
    """
    n = len(A)
    M = [row[:] for row in A]
    minors: list[int] = []
    prev = 1
    for k in range(n):
        piv = M[k][k]
        minors.append(piv)
        if piv == 0:
            return minors + [0] * (n - k - 1)
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                M[i][j] = (M[i][j] * piv - M[i][k] * M[k][j]) // prev  # exact (Bareiss)
        prev = piv
    return minors


def _det(A: list[list[int]]) -> int:
    """Determinant of an integer matrix (Bareiss, with row pivoting)."""
    n = len(A)
    if n == 0:
        return 1
    M = [row[:] for row in A]
    sign, prev = 1, 1
    for k in range(n - 1):
        p = next((i for i in range(k, n) if M[i][k] != 0), None)
        if p is None:
            return 0
        if p != k:
            M[k], M[p] = M[p], M[k]
            sign = -sign
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                M[i][j] = (M[i][j] * M[k][k] - M[i][k] * M[k][j]) // prev
        prev = M[k][k]
    return sign * M[n - 1][n - 1]


def _adjugate_inverse(A: Sequence[Sequence[Fraction]]) -> tuple[list[list[Fraction]], int]:
    """``A⁻¹ = N / d`` for a dyadic matrix: ``(N, d)`` with dyadic ``N`` and integer ``d``.

    ``d = det(A_int)`` for ``A = A_int/2ᵏ`` and ``N = 2ᵏ·adj(A_int)`` (no division is performed,
    so every later product stays dyadic). ``d == 0`` means singular.
    """
    Ai, k = _to_int_matrix(A)
    n = len(Ai)
    d = _det(Ai)
    scale = Fraction(1 << k)
    N = [[Fraction(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(n):
            minor = [row[:j] + row[j + 1:] for r, row in enumerate(Ai) if r != i]
            N[j][i] = scale * ((-1) ** (i + j) * _det(minor))  # adj(A)ⱼᵢ = cofactorᵢⱼ
    return N, d


def _positive_definite(A: list[list[Fraction]]) -> bool:
    """Exact test of ``A ≻ 0`` (symmetric, dyadic): every leading principal minor is > 0."""
    Ai, _k = _to_int_matrix(A)
    return all(m > 0 for m in _leading_minors(Ai))


@dataclass(frozen=True)
class ExactRegion:
    """``E(c, P) ∩ {loᵢ ≤ aᵢᵀx ≤ hiᵢ}`` with finite edges, as exact rationals.

    Attributes
    ----------
    center : list of Fraction
        ``c``, the prior's stored centre.
    shape : list of list of Fraction
        ``P``, the stored (symmetric) shape.
    information, det : list of list of Fraction, int
        ``P⁻¹ = information / det`` exactly (``det > 0``).
    normals : list of list of Fraction
        ``aᵢ``.
    lo, hi : list of Fraction
        Finite edges. Where the given edge is infinite or beyond the prior, it is replaced by a
        rounded support value of the prior checked to lie outside it (``lo′ ≤ minₑ aᵀx``,
        ``hi′ ≥ maxₑ aᵀx``), so that ``E ∩ {lo′ ≤ aᵀx ≤ hi′} = E ∩ {lo ≤ aᵀx ≤ hi}``.
    """

    center: list[Fraction]
    shape: list[list[Fraction]]
    information: list[list[Fraction]]
    det: int
    normals: list[list[Fraction]]
    lo: list[Fraction]
    hi: list[Fraction]

    @property
    def n(self) -> int:
        """Dimension."""
        return len(self.center)

    def halfspaces(self) -> list[tuple[list[Fraction], Fraction]]:
        """The valid half-spaces ``gₖᵀx ≤ bₖ``, in the order ``hi₀, lo₀, hi₁, lo₁, …``."""
        out: list[tuple[list[Fraction], Fraction]] = []
        for a, lo, hi in zip(self.normals, self.lo, self.hi, strict=True):
            out.append((a, hi))  # aᵀx ≤ hi
            out.append(([-v for v in a], -lo))  # −aᵀx ≤ −lo
        return out


def _support_outside(c: list[Fraction], P: list[list[Fraction]], a: list[Fraction],
                     guess: float, sign: int) -> float:
    """A double ``s`` with ``sign·(s − aᵀc) ≥ √(aᵀPa)`` (checked exactly), near ``guess``."""
    ac = _dot(a, c)
    aPa = _dot(a, _matvec(P, a))
    s = float(guess)
    step = _SUPPORT_MARGIN * (abs(s) + math.sqrt(max(float(aPa), 0.0))) + 1e-300
    for _ in range(_SUPPORT_TRIES):
        d = sign * (_q(s) - ac)
        if d >= 0 and d * d >= aPa:
            return s
        s += sign * step
        step *= 16.0
    raise ArithmeticError("no representable support bound found")  # pragma: no cover


def exact_region(ellipsoid: Ellipsoid, strips: Sequence[Strip]) -> ExactRegion | None:
    """Read the prior and the strips exactly; None when the prior's shape is not invertible.

    Edges are clipped to the prior as described in :class:`ExactRegion` (the float decision
    of *whether* to clip only affects tightness: either edge gives the same region).
    """
    c = [_q(v) for v in ellipsoid.center]
    P = [[_q(v) for v in row] for row in ellipsoid.shape]
    Pi, det = _adjugate_inverse(P)
    if det <= 0:
        return None
    U: list[list[Fraction]] = []
    lo: list[Fraction] = []
    hi: list[Fraction] = []
    for s in strips:
        a_f = np.asarray(s.normal, dtype=np.float64)
        a = [_q(v) for v in a_f]
        ac = float(a_f @ ellipsoid.center)
        tau = math.sqrt(float(a_f @ ellipsoid.shape @ a_f))
        edges = []
        for edge, sign in ((s.hi, 1), (s.lo, -1)):
            support = ac + sign * tau
            if math.isfinite(edge) and sign * (edge - support) <= 0.0:
                edges.append(float(edge))  # the given edge, exactly
            else:
                edges.append(_support_outside(c, P, a, support, sign))
        h, l_ = edges
        U.append(a)
        hi.append(_q(h))
        lo.append(_q(l_))
    return ExactRegion(c, P, Pi, det, U, lo, hi)


def farkas_certifies_empty(region: ExactRegion, mu: Sequence[float]) -> bool:
    """Whether the multipliers prove the region empty (exactly, for the given doubles).

    Parameters
    ----------
    region : ExactRegion
        The region.
    mu : sequence of float
        One multiplier per half-space of :meth:`ExactRegion.halfspaces` (negative entries
        are taken as 0).

    Returns
    -------
    bool
        True iff, with ``g = Σμₖgₖ`` and ``β = Σμₖbₖ``, ``gᵀc − β > 0`` and
        ``(gᵀc − β)² > gᵀPg``: then every point of the prior has ``gᵀx ≥ gᵀc − √(gᵀPg) > β``,
        while every point of the half-spaces has ``gᵀx ≤ β``.
    """
    hs = region.halfspaces()
    if len(mu) != len(hs):
        raise ValueError(f"mu: expected {len(hs)} multipliers, found {len(mu)}")
    n = region.n
    g = [Fraction(0)] * n
    beta = Fraction(0)
    for m_k, (gk, bk) in zip(mu, hs, strict=True):
        if not (m_k > 0.0 and math.isfinite(m_k)):
            continue
        q = _q(m_k)
        g = [gi + q * v for gi, v in zip(g, gk, strict=True)]  # g = Σμₖgₖ
        beta += q * bk  # β = Σμₖbₖ
    gap = _dot(g, region.center) - beta  # gᵀc − β
    return gap > 0 and gap * gap > _dot(g, _matvec(region.shape, g))


def s_procedure_certifies(region: ExactRegion, center: FloatArray, shape: FloatArray,
                          tau0: float, tau: Sequence[float]) -> bool:
    """Whether ``E(center, shape)`` provably contains the region (exactly, given doubles).

    Parameters
    ----------
    region : ExactRegion
        The region.
    center, shape : ndarray
        The candidate ellipsoid, as stored.
    tau0, tau : float, sequence of float
        Multipliers of the prior and of each strip (must be ≥ 0).

    Returns
    -------
    bool
        True iff ``M = M_f − τ₀M₀ − ΣτᵢMᵢ ≺ 0`` exactly, with the ``(n+1) × (n+1)`` matrices of
        the quadratics ``f(x) = (x − c⁺)ᵀS⁻¹(x − c⁺) − 1``, ``q₀(x) = (x − c)ᵀP⁻¹(x − c) − 1`` and
        ``lᵢ(x) = (aᵢᵀx − loᵢ)(aᵢᵀx − hiᵢ)``; then ``f ≤ τ₀q₀ + Στᵢlᵢ ≤ 0`` on the region.
    """
    n = region.n
    if tau0 < 0.0 or any(t < 0.0 for t in tau) or not all(
            math.isfinite(t) for t in (tau0, *tau)):
        return False
    cp_ = [_q(v) for v in center]
    S = [[_q(v) for v in row] for row in shape]
    Qn, dS = _adjugate_inverse(S)  # S⁻¹ = Qn/dS
    if dS <= 0:
        return False
    dP = region.det  # P⁻¹ = information/dP
    # the matrix times dS·dP > 0 (same definiteness), with every entry dyadic:
    # A = Q − τ₀P⁻¹ − Στᵢaᵢaᵢᵀ, b = −Qc⁺ + τ₀P⁻¹c + Στᵢ(loᵢ + hiᵢ)/2·aᵢ,
    # d = c⁺ᵀQc⁺ − 1 − τ₀(cᵀP⁻¹c − 1) − Στᵢloᵢhiᵢ
    t0 = _q(tau0)
    Q = [[v * dP for v in row] for row in Qn]  # Q·dS·dP
    Pi = [[v * dS for v in row] for row in region.information]  # P⁻¹·dS·dP
    w = dS * dP
    Pic = _matvec(Pi, region.center)
    Qc = _matvec(Q, cp_)
    A = [[Q[i][j] - t0 * Pi[i][j] for j in range(n)] for i in range(n)]
    b = [-Qc[i] + t0 * Pic[i] for i in range(n)]
    d = _dot(cp_, Qc) - w - t0 * (_dot(region.center, Pic) - w)
    for t_f, a, lo, hi in zip(tau, region.normals, region.lo, region.hi, strict=True):
        if t_f == 0.0:
            continue
        t = _q(t_f) * w
        mid = (lo + hi) / 2
        for i in range(n):
            ta_i = t * a[i]
            for j in range(n):
                A[i][j] -= ta_i * a[j]
            b[i] += ta_i * mid
        d -= t * lo * hi
    neg = [[-v for v in row] + [-b[i]] for i, row in enumerate(A)]
    neg.append([-v for v in b] + [-d])
    return _positive_definite(neg)
