"""Test oracle: boundary points of ``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}`` in n-D, 60-digit decimal.

The given float64 inputs are read exactly. In the prior's normalized coordinates
``z = L⁻¹(x − c)`` (``LLᵀ = P``, computed to 60 digits) the region is the unit ball between two
parallel planes ``eᵀz = α∓``; its extreme points are the ball's surface between the planes and
the rims where the planes meet the sphere. Every point returned lies on that TRUE boundary (to
~1e-55 relative): ``z = t·e + √(1 − t²)·v``, ``v ⊥ e`` a unit vector, ``t`` in the clipped
interval including both ends (the rims). ``max_form`` evaluates a candidate ellipsoid's
quadratic form there, and ``max_dist`` the distance to a ball's centre, also in decimal.
Nothing here uses the toolkit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from decimal import Decimal, localcontext

import numpy as np

PREC = 60
D = Decimal
Vec = list[Decimal]


def _dec(x: float) -> Decimal:
    return D(float(x))  # exact: every float64 is a finite decimal


def _cholesky(P: list[list[Decimal]]) -> list[list[Decimal]]:
    n = len(P)
    L = [[D(0)] * n for _ in range(n)]
    for j in range(n):
        s = P[j][j] - sum(L[j][k] * L[j][k] for k in range(j))
        if s <= 0:
            raise ValueError("not positive definite in 60 digits")
        L[j][j] = s.sqrt()
        for i in range(j + 1, n):
            L[i][j] = (P[i][j] - sum(L[i][k] * L[j][k] for k in range(j))) / L[j][j]
    return L


def _sym(P: np.ndarray) -> list[list[Decimal]]:
    """The shape as the toolkit stores it: ``fl((Pᵢⱼ + Pⱼᵢ)/2)``, read exactly."""
    Ps = 0.5 * (P + P.T)
    return [[_dec(Ps[i, j]) for j in range(P.shape[0])] for i in range(P.shape[0])]


def boundary_points(c: np.ndarray, P: np.ndarray, a: np.ndarray, lo: float, hi: float,
                    rng: np.random.Generator, n_dirs: int = 6, n_levels: int = 5,
                    prec: int = PREC) -> list[Vec]:
    """Points on the true boundary of ``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}``; [] if it is empty.

    ``prec`` digits (raise it when ``|c|`` exceeds the semi-axes by more than ~1e30).
    """
    n = c.shape[0]
    with localcontext() as ctx:
        ctx.prec = prec
        cd = [_dec(v) for v in c]
        ad = [_dec(v) for v in a]
        L = _cholesky(_sym(P))
        w = [sum(L[i][j] * ad[i] for i in range(n)) for j in range(n)]  # Lᵀa
        tau = sum(x * x for x in w).sqrt()
        e = [x / tau for x in w]
        ac = sum(x * y for x, y in zip(ad, cd, strict=True))
        t_lo = D(-1) if math.isinf(lo) else max(D(-1), (_dec(lo) - ac) / tau)
        t_hi = D(1) if math.isinf(hi) else min(D(1), (_dec(hi) - ac) / tau)
        if t_lo > t_hi:
            return []
        levels = [t_lo, t_hi] + [t_lo + (t_hi - t_lo) * _dec(f)
                                 for f in rng.uniform(0.0, 1.0, n_levels)]
        pts: list[Vec] = []
        for _ in range(n_dirs):
            g = [_dec(v) for v in rng.standard_normal(n)]
            ge = sum(x * y for x, y in zip(g, e, strict=True))
            v = [x - ge * y for x, y in zip(g, e, strict=True)]  # v ⊥ e
            nv = sum(x * x for x in v).sqrt()
            v = [x / nv for x in v]
            for t in levels:
                r = max(D(0), 1 - t * t).sqrt()
                z = [t * ei + r * vi for ei, vi in zip(e, v, strict=True)]
                pts.append([cd[i] + sum(L[i][j] * z[j] for j in range(i + 1)) for i in range(n)])
        return pts


def max_form(center: np.ndarray, shape: np.ndarray, pts: Sequence[Vec],
             prec: int = PREC) -> Decimal:
    """``max (x − c)ᵀS⁻¹(x − c)`` over ``pts`` for the stored doubles (``prec`` digits)."""
    n = center.shape[0]
    with localcontext() as ctx:
        ctx.prec = prec
        L = _cholesky(_sym(shape))
        cd = [_dec(v) for v in center]
        worst = D(0)
        for x in pts:
            d = [x[i] - cd[i] for i in range(n)]
            y: Vec = []
            for i in range(n):  # forward substitution L y = d
                y.append((d[i] - sum(L[i][k] * y[k] for k in range(i))) / L[i][i])
            worst = max(worst, sum(v * v for v in y))
        return worst


def max_dist(point: np.ndarray, pts: Sequence[Vec]) -> Decimal:
    """``max |x − point|`` over ``pts`` (60 digits)."""
    with localcontext() as ctx:
        ctx.prec = PREC
        p = [_dec(v) for v in point]
        return max((sum((x[i] - p[i]) ** 2 for i in range(len(p))).sqrt() for x in pts),
                   default=D(0))


def in_strip(x: Vec, a: np.ndarray, lo: float, hi: float) -> bool:
    """Whether ``lo ≤ aᵀx ≤ hi`` holds exactly (60 digits) at the decimal point ``x``."""
    with localcontext() as ctx:
        ctx.prec = PREC
        s = sum(_dec(ai) * xi for ai, xi in zip(a, x, strict=True))
        return (math.isinf(lo) or s >= _dec(lo)) and (math.isinf(hi) or s <= _dec(hi))


def minkowski_boundary_points(ellipsoids: Sequence[tuple[np.ndarray, np.ndarray]],
                              rng: np.random.Generator, n_dirs: int = 24,
                              prec: int = PREC) -> list[Vec]:
    """Points on the true boundary of ``E₁ ⊕ … ⊕ E_K`` (support points summed, ``prec`` digits).

    For a direction ``g`` the sum's support point is ``Σᵢ (cᵢ + Qᵢg/√(gᵀQᵢg))``, a point of its
    boundary.
    """
    with localcontext() as ctx:
        ctx.prec = prec
        mats = [(_sym(Q), [_dec(v) for v in c]) for c, Q in ellipsoids]
        n = len(mats[0][1])
        pts: list[Vec] = []
        for _ in range(n_dirs):
            g = [_dec(v) for v in rng.standard_normal(n)]
            x = [D(0)] * n
            for Q, c in mats:
                Qg = [sum(Q[i][j] * g[j] for j in range(n)) for i in range(n)]
                s = sum(gi * qi for gi, qi in zip(g, Qg, strict=True)).sqrt()
                x = [x[i] + c[i] + Qg[i] / s for i in range(n)]
            pts.append(x)
        return pts
