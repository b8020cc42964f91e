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

import itertools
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


def _solve(G: list[list[Decimal]], b: Vec) -> Vec | None:
    """``G⁻¹b`` by Gaussian elimination with partial pivoting; None if ``G`` is singular."""
    k = len(b)
    A = [row[:] + [b[i]] for i, row in enumerate(G)]
    for j in range(k):
        p = max(range(j, k), key=lambda i: abs(A[i][j]))
        if abs(A[p][j]) <= D(10) ** -40:
            return None
        A[j], A[p] = A[p], A[j]
        for i in range(j + 1, k):
            f = A[i][j] / A[j][j]
            A[i] = [x - f * y for x, y in zip(A[i], A[j], strict=True)]
    out = [D(0)] * k
    for i in reversed(range(k)):
        out[i] = (A[i][k] - sum(A[i][j] * out[j] for j in range(i + 1, k))) / A[i][i]
    return out


def region_points(c: np.ndarray, P: np.ndarray,
                  strips: Sequence[tuple[np.ndarray, float, float]],
                  rng: np.random.Generator, n_samples: int = 6,
                  prec: int = PREC) -> list[Vec]:
    """Points on the TRUE boundary of ``E(c, P) ∩ strips`` (any n, any number of strips).

    In ``z = L⁻¹(x − c)`` the region is the unit ball cut by the planes ``nₖᵀz ≤ βₖ`` (unit
    ``nₖ``, each finite strip edge that cuts the ball). Its extreme points lie where a set
    ``S`` of at most ``n`` planes meets the sphere: the flat ``{nₛᵀz = βₛ, s ∈ S}`` has its
    point nearest the origin at ``z₀ = N_Sᵀ(N_S N_Sᵀ)⁻¹β_S`` and meets the sphere in a sphere of
    radius ``√(1 − |z₀|²)`` and dimension ``n − 1 − |S|`` (two points for ``|S| = n − 1``); for
    ``|S| = n`` the vertex ``z₀`` itself counts when ``|z₀| ≤ 1``. Per flat, ``n_samples``
    random points of that sphere (both points of a 0-sphere) and, for ``S = ∅``, the cap tips
    ``−nₖ``, are kept when they satisfy every other plane; returned in ``x``. [] if none (the
    region is empty).
    """
    n = c.shape[0]
    with localcontext() as ctx:
        ctx.prec = prec
        cd = [_dec(v) for v in c]
        L = _cholesky(_sym(P))
        planes: list[tuple[Vec, Decimal]] = []
        for a, lo, hi in strips:
            ad = [_dec(v) for v in a]
            w = [sum(L[i][j] * ad[i] for i in range(n)) for j in range(n)]  # Lᵀa
            tau = sum(x * x for x in w).sqrt()
            e = [x / tau for x in w]
            ac = sum(x * y for x, y in zip(ad, cd, strict=True))
            for sgn, bound in ((1, hi), (-1, lo)):
                if math.isinf(bound):
                    continue
                beta = sgn * (_dec(bound) - ac) / tau  # (±e)ᵀz ≤ β
                if beta < -1:
                    return []  # the strip misses the ball
                if beta < 1:
                    planes.append(([sgn * x for x in e], beta))
        tol = D(10) ** -(prec - 10)

        def keep(z: Vec, skip: tuple[int, ...]) -> bool:
            return all(sum(x * y for x, y in zip(nk, z, strict=True)) <= bk + tol
                       for k, (nk, bk) in enumerate(planes) if k not in skip)

        zs: list[Vec] = []
        for size in range(min(n, len(planes)) + 1):
            for S in itertools.combinations(range(len(planes)), size):
                rows = [planes[s][0] for s in S]
                G = [[sum(x * y for x, y in zip(r1, r2, strict=True)) for r2 in rows]
                     for r1 in rows]
                lam = _solve(G, [planes[s][1] for s in S]) if S else []
                if lam is None:
                    continue  # parallel planes
                z0 = [sum((lam[k] * rows[k][i] for k in range(size)), D(0)) for i in range(n)]
                rho2 = 1 - sum(x * x for x in z0)
                if rho2 < 0:
                    continue
                cands: list[Vec] = []
                if size == n:
                    cands.append(z0)
                else:
                    rho = rho2.sqrt()
                    gens = [[_dec(v) for v in rng.standard_normal(n)] for _ in range(n_samples)]
                    if not S:
                        cands += [[-x for x in nk] for nk, _b in planes]  # the cap tips
                    for g in gens:
                        mu = _solve(G, [sum(x * y for x, y in zip(r, g, strict=True))
                                        for r in rows]) if S else []
                        if mu is None:
                            continue
                        v = [g[i] - sum((mu[k] * rows[k][i] for k in range(size)), D(0))
                             for i in range(n)]  # g projected off span(N_S)
                        nv = sum(x * x for x in v).sqrt()
                        if nv == 0:
                            continue
                        cands.append([z0[i] + rho * v[i] / nv for i in range(n)])
                        if size == n - 1:  # a 0-sphere: both of its points
                            cands.append([z0[i] - rho * v[i] / nv for i in range(n)])
                            break
                zs += [z for z in cands if keep(z, S)]
        return [[cd[i] + sum(L[i][j] * z[j] for j in range(i + 1)) for i in range(n)]
                for z in zs]
