"""Test oracle: boundary points of ``E(c, P) ∩ strips`` in 50-digit decimal arithmetic.

The inputs are the given float64 numbers, read exactly; every point returned lies on the TRUE
boundary of the region (to ~1e-48 relative): the vertices where strip lines meet the ellipse or
each other, and points along the ellipse arcs between them. ``max_form`` evaluates a candidate
ellipse's quadratic form at those points, also in decimal. Nothing here uses the toolkit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from decimal import Decimal, localcontext

import numpy as np

PREC = 60
D = Decimal


def _dec(x: float) -> Decimal:
    return D(float(x))  # exact: every float64 is a finite decimal


def _inv2(P: np.ndarray) -> tuple[Decimal, Decimal, Decimal]:
    p00, p01, p11 = _dec(P[0, 0]), _dec(0.5 * (P[0, 1] + P[1, 0])), _dec(P[1, 1])
    det = p00 * p11 - p01 * p01
    return p11 / det, -p01 / det, p00 / det


def _form(i00: Decimal, i01: Decimal, i11: Decimal, d0: Decimal, d1: Decimal) -> Decimal:
    return i00 * d0 * d0 + 2 * i01 * d0 * d1 + i11 * d1 * d1


def region_boundary_points(c: np.ndarray, P: np.ndarray,
                           strips: Sequence[tuple[np.ndarray, float, float]],
                           arc_samples: int = 8) -> list[tuple[Decimal, Decimal]]:
    """Vertices and arc points of ``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}`` (decimal pairs); [] if empty.

    ``P`` is used symmetrized exactly as ``(P01 + P10)/2`` in float64 (what the toolkit stores).
    """
    with localcontext() as ctx:
        ctx.prec = PREC
        c0, c1 = _dec(c[0]), _dec(c[1])
        i00, i01, i11 = _inv2(P)
        halfs: list[tuple[Decimal, Decimal, Decimal]] = []  # nᵀx ≤ b
        for a, lo, hi in strips:
            a0, a1 = _dec(a[0]), _dec(a[1])
            if math.isfinite(hi):
                halfs.append((a0, a1, _dec(hi)))
            if math.isfinite(lo):
                halfs.append((-a0, -a1, -_dec(lo)))

        def inside(x0: Decimal, x1: Decimal, skip: int = -1, skip2: int = -1) -> bool:
            tol = D(10) ** (-(PREC - 8))
            for k, (n0, n1, b) in enumerate(halfs):
                if k in (skip, skip2):
                    continue
                scale = abs(n0 * x0) + abs(n1 * x1) + abs(b) + 1
                if n0 * x0 + n1 * x1 - b > tol * scale:
                    return False
            return True

        def in_ellipse(x0: Decimal, x1: Decimal) -> bool:
            return _form(i00, i01, i11, x0 - c0, x1 - c1) <= 1 + D(10) ** (-(PREC - 8))

        pts: list[tuple[Decimal, Decimal]] = []
        angles: list[float] = []
        # line ∩ ellipse: x = x₀ + s·d on nᵀx = b, d = (−n1, n0), x₀ = b·n/|n|²
        for k, (n0, n1, b) in enumerate(halfs):
            nn = n0 * n0 + n1 * n1
            x00, x01 = b * n0 / nn - c0, b * n1 / nn - c1  # relative to the centre
            d0, d1 = -n1, n0
            qa = _form(i00, i01, i11, d0, d1)
            qb = 2 * (i00 * x00 * d0 + i01 * (x00 * d1 + x01 * d0) + i11 * x01 * d1)
            qc = _form(i00, i01, i11, x00, x01) - 1
            disc = qb * qb - 4 * qa * qc
            if disc < 0:
                continue
            r = disc.sqrt()
            for s in ((-qb - r) / (2 * qa), (-qb + r) / (2 * qa)):
                y0, y1 = x00 + s * d0, x01 + s * d1
                if inside(y0 + c0, y1 + c1, skip=k):
                    pts.append((y0 + c0, y1 + c1))
                    angles.append(math.atan2(float(y1), float(y0)))
        # line ∩ line inside the ellipse
        for k in range(len(halfs)):
            for j in range(k + 1, len(halfs)):
                n0, n1, b = halfs[k]
                m0, m1, e = halfs[j]
                det = n0 * m1 - n1 * m0
                if det == 0:
                    continue
                x0 = (b * m1 - n1 * e) / det
                x1 = (n0 * e - b * m0) / det
                if in_ellipse(x0, x1) and inside(x0, x1, skip=k, skip2=j):
                    pts.append((x0, x1))
        # arc points: rays from the centre in float directions, the point exactly on the ellipse
        crit = sorted(angles)
        grid = list(np.linspace(-math.pi, math.pi, 4 * arc_samples, endpoint=False))
        for t0, t1 in zip(crit, crit[1:] + [crit[0] + 2 * math.pi] if crit else [], strict=False):
            grid.extend(np.linspace(t0, t1, arc_samples + 2)[1:-1])
        for t in grid:
            v0, v1 = _dec(math.cos(t)), _dec(math.sin(t))
            rr = 1 / _form(i00, i01, i11, v0, v1).sqrt()
            x0, x1 = c0 + rr * v0, c1 + rr * v1
            if inside(x0, x1):
                pts.append((x0, x1))
        return pts


def max_form(center: np.ndarray, shape: np.ndarray,
             pts: Sequence[tuple[Decimal, Decimal]]) -> Decimal:
    """``max (x − c)ᵀ P⁻¹ (x − c)`` over ``pts``, exactly (50 digits) for the stored doubles."""
    with localcontext() as ctx:
        ctx.prec = PREC
        i00, i01, i11 = _inv2(shape)
        c0, c1 = _dec(center[0]), _dec(center[1])
        return max((_form(i00, i01, i11, x0 - c0, x1 - c1) for x0, x1 in pts), default=D(0))


def ball_max_dist(point: np.ndarray, pts: Sequence[tuple[Decimal, Decimal]]) -> Decimal:
    """``max |x − point|`` over ``pts`` (50 digits)."""
    with localcontext() as ctx:
        ctx.prec = PREC
        p0, p1 = _dec(point[0]), _dec(point[1])
        return max((((x0 - p0) ** 2 + (x1 - p1) ** 2).sqrt() for x0, x1 in pts), default=D(0))
