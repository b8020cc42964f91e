"""The workspace prior and the directed gate: exact support of E ∩ C, front-hit test, area A lock.

Oracles: shapely (the eroded surface; a dense polygon of the ellipse intersected with C), a
brute-force maximum over that polygon's vertices, and ray geometry for the front-hit test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from setfusion.errors import ConfigError, ValidationError
from setfusion.estimator import CEstimator, CEstimatorConfig, Consensus
from setfusion.estimator.constraints import workspace_strips
from setfusion.estimator.matching import (
    clipped_support,
    facing_segments,
    front_hittable,
    front_threshold,
)
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world import WorldMap, load_paper_map, paper_sensor

N_POLY = 4000  # vertices of the inscribed polygon of an ellipse (brute-force oracle)
NO_PRIOR = (np.zeros((0, 2)), np.zeros(0))  # no workspace half-plane: the ellipse alone


@pytest.fixture(scope="module")
def world() -> WorldMap:
    return load_paper_map()


def _ab(strips) -> tuple[np.ndarray, np.ndarray]:
    return (np.ascontiguousarray([h.normal for h in strips]),
            np.ascontiguousarray([h.hi for h in strips]))


def _ellipse_polygon(E: Ellipsoid, n: int = N_POLY, outer: bool = False) -> Polygon:
    """Inscribed polygon of E (``outer``: circumscribed, the unit n-gon scaled by 1/cos(π/n))."""
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    L = np.linalg.cholesky(E.shape)
    s = 1.0 / math.cos(math.pi / n) if outer else 1.0
    return Polygon(E.center + s * np.c_[np.cos(t), np.sin(t)] @ L.T)


def test_workspace_strips_are_the_eroded_surface(world: WorldMap) -> None:
    strips = workspace_strips(world, 9.0)
    A, b = _ab(strips)
    eroded = world.boundary.buffer(-9.0, join_style="mitre")
    rng = np.random.default_rng(0)
    pts = rng.uniform([-5, -5], [185, 125], (20000, 2))
    inside = (pts @ A.T <= b + 1e-12).all(axis=1)
    np.testing.assert_array_equal(inside, shapely.contains_xy(eroded, pts[:, 0], pts[:, 1]))
    np.testing.assert_allclose(np.linalg.norm(A, axis=1), 1.0, atol=1e-15)
    # a non-convex (L-shaped) surface: its eroded region lies in the hull's half-planes
    ell = WorldMap(Polygon([(0, 0), (100, 0), (100, 40), (40, 40), (40, 100), (0, 100)]))
    A2, b2 = _ab(workspace_strips(ell, 5.0))
    er = ell.boundary.buffer(-5.0, join_style="mitre")
    p2 = rng.uniform([0, 0], [100, 100], (20000, 2))
    in_er = shapely.contains_xy(er, p2[:, 0], p2[:, 1])
    assert in_er.sum() > 1000
    assert (p2[in_er] @ A2.T <= b2 + 1e-12).all()
    with pytest.raises(ValidationError, match="radius"):
        workspace_strips(world, -1.0)
    with pytest.raises(ValidationError, match="radius"):
        workspace_strips(world, 61.0)


def test_clipped_support_is_exact_and_sound_against_brute_force() -> None:
    rng = np.random.default_rng(1)
    n_clipped = 0
    n_empty = 0
    for _ in range(300):
        E = Ellipsoid.from_axes(rng.uniform(-20, 20, 2), rng.uniform(0.2, 60.0, 2),
                                rng.uniform(0, math.pi))
        hull = shapely.MultiPoint(rng.uniform(-40, 40, (rng.integers(3, 9), 2))).convex_hull
        if hull.area < 1.0:
            continue
        w = WorldMap(hull)
        A, b = _ab(workspace_strips(w, 0.0))
        a = rng.uniform(-math.pi, math.pi)
        n = np.array([math.cos(a), math.sin(a)])
        P = E.shape
        got = clipped_support(float(E.center[0]), float(E.center[1]), float(P[0, 0]),
                              float(P[0, 1]), float(P[1, 1]), float(n[0]), float(n[1]), A, b)
        full = float(n @ E.center) + math.sqrt(float(n @ P @ n))
        inter = _ellipse_polygon(E).intersection(w.boundary)
        if inter.is_empty or inter.area == 0.0:
            n_empty += 1
            assert got == pytest.approx(full, abs=1e-9)  # conservative fallback
            continue
        brute = max(float(n @ v) for v in np.asarray(inter.exterior.coords))
        outer = _ellipse_polygon(E, outer=True).intersection(w.boundary)
        brute_out = max(float(n @ v) for v in np.asarray(outer.exterior.coords))
        # inscribed ⊂ E ⊂ circumscribed: brute ≤ true support ≤ brute_out
        assert got >= brute - 1e-9  # sound: never below the true support
        assert got <= brute_out + 1e-6  # exact, up to round-off in the chord roots
        assert got <= full + 1e-12
        n_clipped += got < full - 1e-6
    assert n_clipped > 50 and n_empty > 5  # both branches exercised


def test_clipped_support_without_half_planes_is_the_ellipse_support() -> None:
    E = Ellipsoid.from_axes([3.0, -2.0], [5.0, 1.0], 0.4)
    P = E.shape
    n = np.array([0.6, 0.8])
    got = clipped_support(3.0, -2.0, P[0, 0], P[0, 1], P[1, 1], 0.6, 0.8, np.zeros((0, 2)),
                          np.zeros(0))
    assert got == pytest.approx(float(n @ E.center) + math.sqrt(float(n @ P @ n)), abs=1e-12)


def test_clipped_facing_is_a_subset_and_kills_the_bar_end_faces(world: WorldMap) -> None:
    seg = world.segments
    p0, p1 = np.ascontiguousarray(seg.p0), np.ascontiguousarray(seg.p1)
    A, b = _ab(workspace_strips(world, 9.0))
    rng = np.random.default_rng(2)
    for _ in range(200):
        E = Ellipsoid.from_axes(rng.uniform([20, 10], [160, 100]), rng.uniform(0.5, 300, 2),
                                rng.uniform(0, math.pi))
        P = E.shape
        c = E.center
        f0 = facing_segments(c[0], c[1], P[0, 0], P[0, 1], P[1, 1], p0, p1, *NO_PRIOR)
        f1 = facing_segments(c[0], c[1], P[0, 0], P[0, 1], P[1, 1], p0, p1, A, b)
        assert not (f1 & ~f0).any()
        # oracle: a segment is facing from E ∩ C iff some sampled point of it is in front
        X = E.sample(rng, 3000)
        X = X[(X @ A.T <= b).all(axis=1)]
        front = (X @ seg.normal.T > seg.distance).any(axis=0)
        assert not (front & ~f1).any()  # sound: never misses a facing segment
    # the test-3 situation: x semi-axis 150 centred at x = 47 (far beyond x = 9 and 171)
    for hy, killed, kept in ((0.05, [1, 3, 5, 7], []), (0.5, [1, 3], [5, 7])):
        E = Ellipsoid.from_axes([47.0, 23.0], [150.0, hy], 0.0)
        P = E.shape
        f0 = facing_segments(47.0, 23.0, P[0, 0], P[0, 1], P[1, 1], p0, p1, *NO_PRIOR)
        f1 = facing_segments(47.0, 23.0, P[0, 0], P[0, 1], P[1, 1], p0, p1, A, b)
        assert f0[[1, 3, 5, 7]].all()  # the bars' slanted / undercut end faces
        assert not f1[killed].any()
        # the upper bar's end faces are in front of the surface's corners for y > 23.08
        # (their lines cross x = 9 and x = 171 there): facing from E ∩ C once y + hy > 23.08
        assert f1[kept].all()
        assert f1[[2, 4]].all()  # the two x-parallel edges facing the corridor


def _front_hittable(phi: float, h: float, alpha: np.ndarray, facing: np.ndarray) -> np.ndarray:
    """The gate's rule for one beam direction ``φ ± h``, as the gate calls it."""
    out = np.empty(alpha.shape[0], dtype=np.bool_)
    front_hittable(math.cos(phi), math.sin(phi), front_threshold(h), np.cos(alpha),
                   np.sin(alpha), facing, out)
    return out


def test_front_hittable_against_ray_geometry(world: WorldMap) -> None:
    seg = world.segments
    rng = np.random.default_rng(3)
    alpha = np.ascontiguousarray(seg.normal_angle)
    facing = np.ones(len(seg), dtype=np.bool_)
    for _ in range(2000):
        k = int(rng.integers(len(seg)))
        q = seg.p0[k] + rng.uniform() * (seg.p1[k] - seg.p0[k])  # a point of segment k
        t = q + rng.uniform(0.5, 60.0) * np.array([math.cos(a := rng.uniform(0, 2 * math.pi)),
                                                   math.sin(a)])
        u = q - t
        phi = math.atan2(u[1], u[0])
        in_front = float(seg.normal[k] @ (t - seg.p0[k])) > 0.0
        h = rng.uniform(0.0, 0.2)
        got = _front_hittable(phi + rng.uniform(-h, h), h, alpha, facing)
        if in_front:  # the ray from t really hits k's front: never excluded
            assert got[k]
        elif float(seg.normal[k] @ u) > math.sin(2 * h) * np.linalg.norm(u) + 1e-9:
            assert not got[k]  # from behind, and the interval (≤ 2h from φ) cannot reach
    none = _front_hittable(0.3, 0.1, alpha, np.zeros(len(seg), dtype=np.bool_))
    assert not none.any()


def test_area_a_keeps_the_lock_with_a_long_x_prior(world: WorldMap) -> None:
    """200 seeded cases: x semi-axis 40-80 in centred near x = 150, y and θ tight."""
    sensor = paper_sensor()
    est = CEstimator(world, sensor)
    old = CEstimator(world, sensor, CEstimatorConfig(clip_to_workspace=False,
                                                     directed_gate=False))
    rng = np.random.default_rng(11)
    ey = np.array([0.0, 1.0])
    kept_old = 0
    for _ in range(200):
        E = Ellipsoid.from_axes([150.0 + rng.uniform(-10, 10), 23.0 + rng.uniform(-0.5, 0.5)],
                                [rng.uniform(40, 80), rng.uniform(0.3, 3.0)], 0.0)
        while True:  # a true pose in the prior and in the corridor's free part
            X = E.sample(rng, 1)[0]
            if 30.0 <= X[0] <= 171.0 and abs(X[1] - 23.0) < 3.5:
                break
        th = float(rng.choice([0.0, math.pi]) + rng.uniform(-0.05, 0.05))
        w = float(rng.uniform(0.01, 0.05))
        prior = Consensus(E, AngleInterval(th + rng.uniform(-w, w), w))
        scan = sensor.measure(world, np.array([X[0], X[1], th]), rng)
        res = est.estimate(prior, scan)
        assert res.consensus.contains(np.array([X[0], X[1], th])), res.message
        assert len(res.constraints) >= 1, res.message
        assert all(abs(c.strip.normal[0]) < 1e-12 for c in res.constraints)  # y only
        assert res.consensus.location.halfwidth(ey) <= prior.location.halfwidth(ey) * (1 + 1e-12)
        kept_old += len(old.estimate(prior, scan).constraints) >= 1
    # the gate without the workspace prior and the beam test loses every line here: the
    # bars' end faces count as facing and reachable (measured 0 of 200 kept, seed 11)
    assert kept_old <= 20


def test_config_fields(world: WorldMap) -> None:
    with pytest.raises(ConfigError, match="clip_to_workspace"):
        CEstimatorConfig(clip_to_workspace=1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="directed_gate"):
        CEstimatorConfig(directed_gate="yes")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="robot_radius"):
        CEstimatorConfig(robot_radius=-1.0)
    est = CEstimator(world, paper_sensor())
    xs = sorted(h.hi for h in est.workspace if abs(h.normal[0]) > 0.5)
    assert xs == [-9.0, 171.0]  # the map's robot_radius (9 in) is the default
    assert CEstimator(world, paper_sensor(), CEstimatorConfig(clip_to_workspace=False)
                      ).workspace == ()
    e0 = CEstimator(world, paper_sensor(), CEstimatorConfig(robot_radius=0.0))
    assert sorted(h.hi for h in e0.workspace if abs(h.normal[0]) > 0.5) == [0.0, 180.0]
    # the centred clip keeps the centre and contains E ∩ C
    cons = Consensus(Ellipsoid.from_axes([150.0, 23.0], [400.0, 0.2], 0.0),
                     AngleInterval(0.0, 0.02))
    cl = est.clip(cons)
    np.testing.assert_allclose(cl.location.center, cons.location.center, atol=1e-9)
    assert cl.location.halfwidth(np.array([1.0, 0.0])) < 400.0
    pts = cons.location.sample(np.random.default_rng(5), 5000)
    pts = pts[(pts[:, 0] >= 9.0) & (pts[:, 0] <= 171.0)]
    assert cl.location.contains(pts).all()
