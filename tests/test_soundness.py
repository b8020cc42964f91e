"""Soundness of every fusion method (Hypothesis, derandomized).

* points sampled from the true intersection lie inside the result of every method;
* ``sdp`` and ``exact`` report EMPTY exactly when the region is empty; the sequential closed
  form never reports EMPTY for a nonempty region (it may miss an emptiness that only the strips
  jointly create, a documented limit of sequential cuts);
* every method returns the prior, UNCHANGED, when every strip contains the ellipse.

The emptiness oracle is independent of the toolkit: shapely polygons of the ellipse inscribed
(an inner bound) and circumscribed (an outer bound) clipped by the strips.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from setfusion import Ellipsoid, FusionStatus, Strip
from setfusion.fusion.api import fuse

JOINT = ("sdp", "exact")
ALL = ("closed_form", "sequential", "deller", "sdp", "exact")
_K = 720  # polygon resolution of the oracle


def _ellipse_polygon(E: Ellipsoid, outer: bool) -> Polygon:
    t = np.linspace(0.0, 2 * np.pi, _K, endpoint=False)
    L = np.linalg.cholesky(E.shape)
    s = 1.0 / math.cos(math.pi / _K) if outer else 1.0
    return Polygon(E.center + s * (L @ np.stack([np.cos(t), np.sin(t)])).T)


def _clip(poly: Polygon, strips: list[Strip], R: float) -> Polygon:
    for s in strips:
        a = s.normal / np.linalg.norm(s.normal)
        d = np.array([-a[1], a[0]])
        lo = max(s.lo / np.linalg.norm(s.normal), -R)
        hi = min(s.hi / np.linalg.norm(s.normal), R)
        poly = poly.intersection(Polygon([a * lo - d * R, a * hi - d * R,
                                          a * hi + d * R, a * lo + d * R]))
    return poly


def _oracle(E: Ellipsoid, strips: list[Strip]) -> bool | None:
    """True: nonempty (with interior), False: empty, None: too close to call."""
    R = 10.0 * (float(np.abs(E.center).max()) + 10.0)
    scale = E.area
    inner = _clip(_ellipse_polygon(E, outer=False), strips, R)
    outer = _clip(_ellipse_polygon(E, outer=True), strips, R)
    if inner.area > 1e-6 * scale:
        return True
    if outer.is_empty or outer.area == 0.0:
        return False
    return None


@st.composite
def problems(draw: st.DrawFn, max_strips: int = 3) -> tuple[Ellipsoid, list[Strip]]:
    cx = draw(st.floats(-20.0, 20.0))
    cy = draw(st.floats(-20.0, 20.0))
    a = draw(st.floats(0.5, 10.0))
    b = a * draw(st.floats(0.1, 1.0))
    ang = draw(st.floats(0.0, math.pi))
    E = Ellipsoid.from_axes([cx, cy], [a, b], ang)
    m = draw(st.integers(1, max_strips))
    strips = []
    for _ in range(m):
        phi = draw(st.floats(0.0, 2 * math.pi))
        n = np.array([math.cos(phi), math.sin(phi)]) * draw(st.floats(0.2, 5.0))
        tau = math.sqrt(float(n @ E.shape @ n))
        ac = float(n @ E.center)
        lo = draw(st.floats(-1.5, 1.2))  # normalized edges: some miss, some clip
        width = draw(st.floats(0.02, 2.5))
        kind = draw(st.sampled_from(["strip", "strip", "lower", "upper"]))
        lo_x, hi_x = ac + tau * lo, ac + tau * (lo + width)
        if kind == "lower":
            strips.append(Strip(n, lo_x, math.inf))
        elif kind == "upper":
            strips.append(Strip(n, -math.inf, hi_x))
        else:
            strips.append(Strip(n, lo_x, hi_x))
    return E, strips


def _region_samples(E: Ellipsoid, strips: list[Strip], seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = E.sample(rng, 4000)
    keep = np.ones(len(X), bool)
    for s in strips:
        keep &= s.contains(X, tol=0.0)
    return X[keep]


@settings(derandomize=True, deadline=None, max_examples=80)
@given(problems())
def test_every_method_contains_the_region_and_detects_emptiness(
    problem: tuple[Ellipsoid, list[Strip]],
) -> None:
    E, strips = problem
    truth = _oracle(E, strips)
    assume(truth is not None)  # a region of (near-)zero area: no clear-cut ground truth
    pts = _region_samples(E, strips, seed=len(strips))
    for method in ALL:
        r = fuse(E, strips, method=method)
        if truth:
            assert r.status is not FusionStatus.EMPTY, method
            assert r.status is not FusionStatus.TANGENT, method
            assert r.ellipsoid is not None
            if len(pts):
                q = r.ellipsoid.quad_form(pts)
                assert float(np.max(q)) <= 1.0 + 1e-9, (method, float(np.max(q)))
        elif method in JOINT:
            assert r.status is FusionStatus.EMPTY, method
            assert r.ellipsoid is None


@settings(derandomize=True, deadline=None, max_examples=30)
@given(problems(max_strips=4), st.data())
def test_strips_containing_the_ellipse_leave_it_unchanged(
    problem: tuple[Ellipsoid, list[Strip]], data: st.DataObject,
) -> None:
    E, strips = problem
    wide = []
    for s in strips:  # widen every strip so that it contains the ellipse
        tau = math.sqrt(float(s.normal @ E.shape @ s.normal))
        ac = float(s.normal @ E.center)
        lo = ac - tau * data.draw(st.floats(1.0, 3.0))
        hi = ac + tau * data.draw(st.floats(1.0, 3.0))
        wide.append(Strip(s.normal, lo if math.isfinite(s.lo) else -math.inf,
                          hi if math.isfinite(s.hi) else math.inf))
    for method in ALL:
        r = fuse(E, wide, method=method)
        assert r.status is FusionStatus.UNCHANGED, method
        assert r.ellipsoid is E
