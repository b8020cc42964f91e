"""The pencil bound of two ellipses (setfusion.fusion.pencil).

Oracles, each independent of the bound's own algebra:

* 50-digit arithmetic (mpmath): the computed ellipse, read exactly from its doubles, holds the
  corners of the intersection (the points on both boundaries, found by bisection along one
  boundary) and the boundary arcs of each ellipse that lie inside the other;
* the ends of the pencil are the two ellipses: the bound's trace is at most either's;
* the constant ``λ(1 − λ)dᵀA₁A⁻¹A₂d`` against the direct expansion, in 50 digits;
* disjoint ellipses are reported empty, and ellipses sharing a point never are;
* a disk cut by a thin strip (the toolkit's own closed-form fusion): the bound of the fused set
  and the disk keeps the disk's extent along the strip where the fused set is √2 longer, and
  holds a dense sample of the true disk ∩ strip.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion.errors import ShapeError, ValidationError
from setfusion.fusion import sequential_cuts
from setfusion.fusion.pencil import (
    PencilStatus,
    intersection_bound,
    intersection_bound_rows,
)
from setfusion.sets import Ellipsoid, Strip

mp.mp.dps = 50


_INV: dict[int, tuple] = {}


def _q(E: Ellipsoid, x) -> mp.mpf:
    """(x − c)ᵀP⁻¹(x − c) of the ellipse's doubles, in 50 digits."""
    key = id(E)
    if key not in _INV or _INV[key][0] is not E:
        c = [mp.mpf(float(v)) for v in E.center]
        a, b, d = (mp.mpf(float(E.shape[0, 0])), mp.mpf(float(E.shape[0, 1])),
                   mp.mpf(float(E.shape[1, 1])))
        det = a * d - b * b
        _INV[key] = (E, c, d / det, -b / det, a / det)  # P⁻¹, exactly to 50 digits
    _, c, i00, i01, i11 = _INV[key]
    u, v = x[0] - c[0], x[1] - c[1]
    return i00 * u * u + 2 * i01 * u * v + i11 * v * v


def _boundary(E: Ellipsoid, phi) -> list:
    """E's boundary point at angle phi, in 50 digits (through the exact Cholesky factor)."""
    P = [[mp.mpf(float(E.shape[i, j])) for j in range(2)] for i in range(2)]
    l11 = mp.sqrt(P[0][0])
    l21 = P[1][0] / l11
    l22 = mp.sqrt(P[1][1] - l21 ** 2)
    u, v = mp.cos(phi), mp.sin(phi)
    return [mp.mpf(float(E.center[0])) + l11 * u, mp.mpf(float(E.center[1])) + l21 * u + l22 * v]


def _intersection_points(E1: Ellipsoid, E2: Ellipsoid, n: int = 240) -> list:
    """Boundary points of each ellipse inside the other, and the corners (both boundaries)."""
    pts = []
    for a, b in ((E1, E2), (E2, E1)):
        phis = [2 * mp.pi * k / n for k in range(n + 1)]
        g = [_q(b, _boundary(a, p)) - 1 for p in phis]
        for k in range(n):
            if g[k] <= 0:
                pts.append(_boundary(a, phis[k]))
            if (g[k] < 0) != (g[k + 1] < 0):  # a corner between: bisect to 1e-32
                lo, hi = phis[k], phis[k + 1]
                for _ in range(110):
                    mid = (lo + hi) / 2
                    if (_q(b, _boundary(a, mid)) - 1 < 0) == (g[k] < 0):
                        lo = mid
                    else:
                        hi = mid
                pts.append(_boundary(a, (lo + hi) / 2))
    return pts


def _ellipse(cx, cy, a, b, angle) -> Ellipsoid:
    return Ellipsoid.from_axes([cx, cy], [a, b], angle)


coords = st.floats(-40.0, 40.0, allow_nan=False)
axes = st.floats(0.5, 60.0, allow_nan=False)
angles = st.floats(0.0, math.pi, allow_nan=False)
far = st.floats(-2000.0, 2000.0, allow_nan=False)  # map coordinates: the centres' magnitude


@settings(max_examples=30, deadline=None, derandomize=True)
@given(coords, coords, axes, axes, angles, coords, coords, axes, axes, angles, far, far)
def test_the_bound_holds_the_intersection_in_50_digit_arithmetic(x1, y1, a1, b1, t1, x2, y2,
                                                                 a2, b2, t2, ox, oy):
    E1 = _ellipse(ox + x1, oy + y1, a1, b1, t1)
    E2 = _ellipse(ox + x2, oy + y2, a2, b2, t2)
    res = intersection_bound(E1, E2)
    pts = _intersection_points(E1, E2, n=72)
    if res.status is PencilStatus.EMPTY:
        assert not pts  # nothing of either boundary lies in the other: disjoint (or nested)
        assert not (E1.contains(E2.center) or E2.contains(E1.center))
        return
    F = res.ellipsoid
    assert F is not None
    for p in pts:
        assert _q(F, p) <= 1 + mp.mpf("1e-30"), (res, p)  # the oracle's points: to 1e-32
    assert np.trace(F.shape) <= min(np.trace(E1.shape), np.trace(E2.shape)) * (1 + 1e-9)


@pytest.mark.parametrize("lam", [0.1, 0.37, 0.5, 0.9])
def test_the_constant_equals_the_direct_expansion(lam):
    rng = np.random.default_rng(3)
    P1, P2 = (np.array([[9.0, 2.0], [2.0, 4.0]]), np.array([[25.0, -7.0], [-7.0, 6.0]]))
    c1, c2 = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
    M = lambda a: mp.matrix([[mp.mpf(float(a[i, j])) for j in range(2)] for i in range(2)])  # noqa: E731
    V = lambda a: mp.matrix([mp.mpf(float(v)) for v in a])  # noqa: E731
    A1, A2, C1, C2, L = M(P1) ** -1, M(P2) ** -1, V(c1), V(c2), mp.mpf(lam)
    A = L * A1 + (1 - L) * A2
    c = A ** -1 * (L * A1 * C1 + (1 - L) * A2 * C2)
    direct = (L * (C1.T * A1 * C1)[0] + (1 - L) * (C2.T * A2 * C2)[0] - (c.T * A * c)[0])
    d = C1 - C2
    closed = L * (1 - L) * (d.T * A1 * A ** -1 * A2 * d)[0]
    assert abs(direct - closed) < mp.mpf("1e-40")


def test_disjoint_ellipses_are_empty_and_touching_ones_are_not():
    a = Ellipsoid.ball([0.0, 0.0], 1.0)
    assert intersection_bound(a, Ellipsoid.ball([3.0, 0.0], 1.0)).status is PencilStatus.EMPTY
    # sharing exactly one point (tangent disks): not empty, and the bound holds that point
    t = intersection_bound(a, Ellipsoid.ball([2.0, 0.0], 1.0))
    assert t.status is not PencilStatus.EMPTY and t.ellipsoid is not None
    assert _q(t.ellipsoid, [mp.mpf(1), mp.mpf(0)]) <= 1


def test_equal_or_nested_ellipses_give_the_smaller_itself():
    big, small = Ellipsoid.ball([1.0, 2.0], 10.0), _ellipse(1.5, 2.0, 3.0, 1.0, 0.3)
    r = intersection_bound(big, small)
    assert r.status is PencilStatus.SECOND and r.ellipsoid is small
    r = intersection_bound(small, small)
    assert r.status in (PencilStatus.FIRST, PencilStatus.SECOND)
    assert r.ellipsoid is small


def test_a_disk_cut_by_a_thin_strip_keeps_the_disks_extent_along_it():
    disk = Ellipsoid.ball([0.0, 0.0], 20.0)
    fused = sequential_cuts(disk, [Strip([0.0, 1.0], -5.0, 5.0)]).ellipsoid
    assert fused.semi_axes()[0].max() > 1.3 * 20.0  # the fused set: ~√2 longer along the strip
    res = intersection_bound(fused, disk)
    assert res.status is PencilStatus.PENCIL and res.ellipsoid is not None
    ax = res.ellipsoid.semi_axes()[0]
    assert ax.max() < 0.85 * fused.semi_axes()[0].max()
    # oracle: a dense sample of disk ∩ strip, boundary included, lies in the bound
    rng = np.random.default_rng(0)
    r, phi = 20.0 * np.sqrt(rng.uniform(0, 1, 20000)), rng.uniform(0, 2 * np.pi, 20000)
    pts = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    edge = np.column_stack([np.linspace(-math.sqrt(375.0), math.sqrt(375.0), 401),
                            np.full(401, 5.0)])
    pts = np.vstack([pts[np.abs(pts[:, 1]) <= 5.0], edge, edge * [1, -1], [[20.0, 0], [-20.0, 0]]])
    assert np.all(res.ellipsoid.quad_form(pts) <= 1.0 + 1e-12)


def test_rows_equal_single_calls():
    rng = np.random.default_rng(5)
    E1 = [_ellipse(*rng.uniform(-9, 9, 2), *rng.uniform(1, 20, 2), rng.uniform(0, 3)) for _ in
          range(12)]
    E2 = [_ellipse(*rng.uniform(-9, 9, 2), *rng.uniform(1, 20, 2), rng.uniform(0, 3)) for _ in
          range(12)]
    c, P, w, empty = intersection_bound_rows(np.array([e.center for e in E1]),
                                             np.array([e.shape for e in E1]),
                                             np.array([e.center for e in E2]),
                                             np.array([e.shape for e in E2]))
    for k, (a, b) in enumerate(zip(E1, E2, strict=True)):
        one = intersection_bound(a, b)
        assert empty[k] == (one.status is PencilStatus.EMPTY)
        if one.ellipsoid is not None:
            np.testing.assert_array_equal(one.ellipsoid.center, c[k])
            np.testing.assert_allclose(one.ellipsoid.shape, P[k], rtol=1e-15)


def test_bad_arguments_are_named():
    disk = Ellipsoid.ball([0.0, 0.0], 1.0)
    with pytest.raises(ValidationError, match="second"):
        intersection_bound(disk, "disk")  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="first: expected a 2-D ellipse, found dimension 3"):
        intersection_bound(Ellipsoid.ball([0.0, 0.0, 0.0], 1.0), disk)
