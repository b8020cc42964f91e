"""Merging parallel strips before fusion: exactness (shapely), soundness, area, and area A."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from setfusion.errors import ShapeError, ValidationError
from setfusion.estimator import (
    CEstimator,
    Consensus,
    EstimationStatus,
    RejectionReason,
    maintain,
)
from setfusion.fusion import (
    FusionStatus,
    fuse,
    merge_parallel_strips,
    merge_parallel_strips_batch,
    sequential_cuts,
    sequential_cuts_batch,
)
from setfusion.sets import AngleInterval, Ellipsoid, Strip
from setfusion.world import (
    MotionCommand,
    OdometryErrorBounds,
    apply_motion,
    load_paper_map,
    paper_sensor,
)
from setfusion.world.odometry import sample_errors

BIG = 1e3  # half-size of the box standing in for the plane in the shapely oracle


def _strip_polygon(s: Strip) -> Polygon:
    """shapely polygon of a strip clipped to the box [−BIG, BIG]²."""
    u = s.normal / np.linalg.norm(s.normal)
    lo, hi = (max(b / np.linalg.norm(s.normal), -3 * BIG) if i == 0 else
              min(b / np.linalg.norm(s.normal), 3 * BIG) for i, b in enumerate((s.lo, s.hi)))
    t = np.array([-u[1], u[0]])
    pts = [lo * u - 3 * BIG * t, lo * u + 3 * BIG * t, hi * u + 3 * BIG * t, hi * u - 3 * BIG * t]
    box = shapely.box(-BIG, -BIG, BIG, BIG)
    return Polygon(pts).intersection(box)


def _random_parallel(rng: np.random.Generator, k: int, *, exact: bool) -> list[Strip]:
    """k strips sharing one direction (with random signs and lengths of the normal)."""
    phi = rng.uniform(-math.pi, math.pi)
    u = np.array([math.cos(phi), math.sin(phi)])
    out = []
    for _ in range(k):
        sgn = rng.choice([-1.0, 1.0])
        scale = 1.0 if exact else rng.uniform(0.3, 3.0)
        a = sgn * scale * u
        c = rng.uniform(-3, 3)
        w = rng.uniform(0.1, 4.0)
        out.append(Strip(a, c - w, c + w))
    return out


def test_merged_equals_shapely_intersection() -> None:
    rng = np.random.default_rng(0)
    n_nonempty = 0
    for _ in range(40):
        strips = _random_parallel(rng, int(rng.integers(2, 5)), exact=True)
        m = merge_parallel_strips(strips)  # exactly equal/opposite normals: exact merge
        inter = shapely.intersection_all([_strip_polygon(s) for s in strips])
        if m.empty:
            assert inter.area < 1e-9
            i, j = m.disjoint
            assert _strip_polygon(strips[i]).intersection(_strip_polygon(strips[j])).area < 1e-9
            continue
        n_nonempty += 1
        assert len(m.strips) == 1 and m.groups == (tuple(range(len(strips))),)
        assert not m.widened
        got = _strip_polygon(m.strips[0])
        assert got.symmetric_difference(inter).area <= 1e-9 * max(inter.area, 1.0)
    assert n_nonempty >= 10


def test_groups_order_and_non_parallel_strips() -> None:
    ey = np.array([math.cos(math.pi / 2), math.sin(math.pi / 2)])
    ey_down = np.array([math.cos(-math.pi / 2), math.sin(-math.pi / 2)])  # not exactly −ey
    E = Ellipsoid.ball([50.0, 23.0], 4.0)
    strips = [Strip(ey, 20.0, 25.0), Strip([1.0, 0.0], 45.0, 55.0), Strip(ey_down, -24.0, -21.0),
              Strip([1.0, 1e-6], 40.0, 52.0)]
    m = merge_parallel_strips(strips, ellipsoid=E)
    assert m.groups == ((0, 2), (1,), (3,)) and m.group_of == (0, 1, 0, 2) and m.widened
    assert m.strips[1] is strips[1] and m.strips[2] is strips[3]  # 1e-6 rad is not parallel
    # the merge is [21, 24] up to the (tiny) widening for the rounding of cos(±π/2)
    assert m.strips[0].lo == pytest.approx(21.0, abs=1e-12)
    assert m.strips[0].hi == pytest.approx(24.0, abs=1e-12)
    assert m.strips[0].lo <= 21.0 and m.strips[0].hi >= 24.0
    # without an ellipse, normals that are not exactly opposite vectors are left alone
    assert merge_parallel_strips(strips).groups == ((0,), (1,), (2,), (3,))
    # disjoint parallel strips: empty, naming both
    m2 = merge_parallel_strips([Strip([0.0, 1.0], 0.0, 1.0), Strip([1.0, 0.0], 0.0, 1.0),
                                Strip([0.0, -2.0], -8.0, -4.0)],
                               ellipsoid=Ellipsoid.ball([0, 0], 9))
    assert m2.empty and m2.disjoint == (0, 2)  # y ∈ [0, 1] and y ∈ [2, 4]
    r = fuse(E, [Strip([0.0, 1.0], 20.0, 22.0), Strip([0.0, -1.0], -26.0, -24.0)])
    assert r.status is FusionStatus.EMPTY and "strip 0 and strip 1" in r.message
    assert r.constraint_status == (FusionStatus.EMPTY, FusionStatus.EMPTY)
    with pytest.raises(ValidationError, match="angle_tol"):
        merge_parallel_strips(strips, angle_tol=-1.0)
    with pytest.raises(ShapeError, match=r"strips\[1\]: expected dimension 2"):
        merge_parallel_strips([Strip([1.0, 0.0], 0, 1), Strip([1.0, 0.0, 0.0], 0, 1)])


@settings(derandomize=True, deadline=None, max_examples=40)
@given(seed=st.integers(0, 2**31 - 1))
def test_soundness_and_area_against_sequential(seed: int) -> None:
    """Random ellipse and parallel pairs (normals within 1e-10 rad): every sampled point of
    E ∩ strips is in the fused set with and without merging, and merging is never larger."""
    rng = np.random.default_rng(seed)
    E = Ellipsoid.from_axes(rng.uniform(-1, 1, 2), rng.uniform(0.5, 3.0, 2),
                            rng.uniform(0, math.pi))
    phi = rng.uniform(-math.pi, math.pi)
    strips = []
    for k in range(2):
        ph = phi + (math.pi if rng.random() < 0.5 else 0.0) + k * rng.uniform(-1e-10, 1e-10)
        a = rng.uniform(0.5, 2.0) * np.array([math.cos(ph), math.sin(ph)])
        c = float(a @ E.center) + rng.uniform(-0.8, 0.8) * E.halfwidth(a)
        w = rng.uniform(0.02, 0.6) * E.halfwidth(a)
        strips.append(Strip(a, c - w, c + w))
    merged = fuse(E, strips)  # merge_parallel=True (default)
    plain = fuse(E, strips, merge_parallel=False)
    pts = E.sample(rng, 4000)
    inside = np.all([s.contains(pts, tol=0.0) for s in strips], axis=0)
    if merged.status is FusionStatus.EMPTY:
        assert not inside.any()
        return
    assert len(merged.constraint_status) == 2
    assert merged.ellipsoid is not None
    assert merged.ellipsoid.contains(pts[inside]).all()
    if plain.ellipsoid is not None:
        assert plain.ellipsoid.contains(pts[inside]).all()
        assert merged.ellipsoid.area <= plain.ellipsoid.area * (1 + 1e-9)


def test_batch_merge_equals_strip_merge() -> None:
    rng = np.random.default_rng(5)
    B, M = 30, 5
    C = rng.uniform(-2, 2, (B, 2))
    P = np.stack([Ellipsoid.from_axes([0, 0], rng.uniform(1, 3, 2), rng.uniform(0, 3)).shape
                  for _ in range(B)])
    ang = rng.choice([0.3, 0.3 + math.pi, 1.2, -1.9], (B, M))
    A = np.stack([np.cos(ang), np.sin(ang)], axis=2)
    ctr = np.einsum("bmi,bi->bm", A, C) + rng.uniform(-1, 1, (B, M))
    w = rng.uniform(0.3, 2.0, (B, M))
    lo, hi = ctr - w, ctr + w
    act = rng.random((B, M)) < 0.8
    mg = merge_parallel_strips_batch(C, P, A, lo, hi, act)
    cuts = sequential_cuts_batch(C, P, A, np.where(mg.active, mg.lo, 0.0),
                                 np.where(mg.active, mg.hi, 1.0), mg.active)
    for b in range(B):
        cols = np.flatnonzero(act[b])
        E = Ellipsoid(C[b], P[b])
        m = merge_parallel_strips([Strip(A[b, j], lo[b, j], hi[b, j]) for j in cols],
                                  ellipsoid=E)
        assert bool(mg.empty[b]) == m.empty
        if m.empty:
            assert tuple(cols[list(m.disjoint)]) == tuple(mg.disjoint[b])
            continue
        assert [tuple(cols[list(g)]) for g in m.groups] == [
            tuple(np.flatnonzero(mg.group[b] == r)) for r in np.flatnonzero(mg.active[b])]
        ref = sequential_cuts(E, list(m.strips))
        if ref.ellipsoid is not None and cuts.status[b] <= 1:
            np.testing.assert_allclose(cuts.shapes[b], ref.ellipsoid.shape, rtol=1e-12,
                                       atol=1e-12)


def test_area_a_cycle_grows_x_by_at_most_sqrt2() -> None:
    """Corridor y = 23 of the paper map: the two x-parallel walls (normals ±y) are merged into
    one strip, so one cycle grows the x semi-axis by at most √2 (the thin-rectangle factor).

    Measured before the merge (sequential cuts of the two strips): 1.40-1.69 on these cycles
    (up to 2 when the second strip is much thinner than the first)."""
    world = load_paper_map()
    sensor = paper_sensor()
    est = CEstimator(world, sensor)
    bounds = OdometryErrorBounds(0.015, 0.1, 0.00015, 0.006, 0.003, 0.002)
    rng = np.random.default_rng(12)
    ex = np.array([1.0, 0.0])
    X = np.array([40.0, 23.0, 0.0])
    cons = Consensus.around(X, 2.0, 0.01)
    n_two_walls = 0
    for x in np.linspace(40.0, 140.0, 6):  # (a) disk priors at points of the centre line
        Xd = np.array([x, 23.0, rng.uniform(-0.3, 0.3)])
        prior = Consensus(Ellipsoid.ball(Xd[:2] + rng.uniform(-1, 1, 2), 4.0),
                          AngleInterval(float(Xd[2]) + rng.uniform(-0.01, 0.01), 0.03))
        res = est.estimate(prior, sensor.measure(world, Xd, rng))
        assert res.status.fused and res.consensus.contains(Xd)
        ratio = res.consensus.location.halfwidth(ex) / prior.location.halfwidth(ex)
        assert ratio <= math.sqrt(2) * (1 + 1e-6), (x, ratio)
        n_two_walls += len({round(c.strip.normal[1]) for c in res.constraints}) == 2
        assert len(res.location_fusion.constraint_status) == len(res.constraints)
    for _ in range(5):  # (b) maintained priors along the corridor (10 in per step)
        cmd = MotionCommand(0.0, 10.0)
        X = apply_motion(X, cmd, sample_errors(bounds, rng))
        prior = maintain(cons, cmd, bounds)
        res = est.estimate(prior, sensor.measure(world, X, rng))
        assert res.status.fused and res.consensus.contains(X)
        ratio = res.consensus.location.halfwidth(ex) / prior.location.halfwidth(ex)
        assert ratio <= math.sqrt(2) * (1 + 1e-6), (X, ratio)
        n_two_walls += len({round(c.strip.normal[1]) for c in res.constraints}) == 2
        cons = res.consensus
    assert n_two_walls >= 8  # the cycles did see both walls


def test_disjoint_parallel_strips_are_an_inconsistency_naming_both() -> None:
    """Shift the lower wall's returns 2.5 in up: each wall alone fits the prior, together their
    parallel strips are disjoint; both are rejected and nothing is fused."""
    world = load_paper_map()
    sensor = paper_sensor()
    rng = np.random.default_rng(3)
    X = np.array([90.0, 23.0, 0.0])
    prior = Consensus(Ellipsoid.ball(X[:2], 4.0), AngleInterval(0.0, 0.02))
    scan = sensor.measure(world, X, rng)
    normal = world.segments.normal[:, 1]
    lower = np.isin(scan.true_segment, np.flatnonzero(normal < -0.99))  # walls below, normal −y
    assert lower.sum() > 20
    wall_y = -world.segments.distance[scan.true_segment[lower][0]]  # line −y = r
    D = X[1] - wall_y
    ranges = scan.ranges.copy()
    ranges[lower] *= (D - 2.5) / D  # the wall seen 2.5 in closer
    res = CEstimator(world, sensor).estimate(prior, dataclasses.replace(scan, ranges=ranges))
    assert res.status is EstimationStatus.INCONSISTENT and res.consensus is prior
    inc = [r for r in res.rejected if r.reason is RejectionReason.JOINTLY_INCONSISTENT]
    assert len(inc) == 2
    segs = sorted(r.segment for r in inc)
    for r in inc:
        assert f"segments {segs[0]} and {segs[1]}: their parallel strips are disjoint" in r.message
