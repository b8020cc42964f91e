"""The shared prediction path: equality with the estimator, θ-invariance, grouping, the grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from setfusion.errors import ConfigError, ValidationError
from setfusion.estimator import (
    CEstimator,
    CEstimatorConfig,
    Consensus,
    PriorModel,
    predict_constraints,
    predict_uncertainty,
    predict_uncertainty_grid,
)
from setfusion.estimator.prediction import LINE_ACTIVE, LINE_NOT_SEEN
from setfusion.world import (
    LaserSensor,
    WorldMap,
    free_mask,
    load_paper_map,
    paper_sensor,
)
from setfusion.world.maps import random_map


@pytest.fixture(scope="module")
def world() -> WorldMap:
    return load_paper_map()


def _free_poses(world: WorldMap, n: int, rng: np.random.Generator,
                clearance: float = 9.0) -> np.ndarray:
    out = []
    while len(out) < n:
        xy = rng.uniform([0, 0], [180, 120], (4 * n, 2))
        out.extend(xy[free_mask(world, xy, clearance)].tolist())
    xy = np.array(out[:n])
    return np.column_stack([xy, rng.uniform(-math.pi, math.pi, n)])


def _assert_prediction_equals_estimate(world: WorldMap, sensor: LaserSensor,
                                       poses: np.ndarray, rng: np.random.Generator,
                                       config: CEstimatorConfig | None = None) -> int:
    """Default estimator vs default prediction on ideal scans; returns the number fused."""
    est = CEstimator(world, sensor, config)  # default: workspace prior and directed gate on
    n_fused = 0
    for X in poses:
        prior = PriorModel(rng.uniform(1.0, 6.0), rng.uniform(0.005, 0.08))
        res = est.estimate(Consensus.around(X, prior.location_radius, prior.theta_halfwidth),
                           sensor.ideal_scan(world, X))
        pc = predict_constraints(world, sensor, X[None], prior=prior, config=config)
        pu = predict_uncertainty(world, sensor, X[None], prior, config=config)
        assert [c.segment for c in res.constraints] == np.flatnonzero(pc.active[0]).tolist()
        for c in res.constraints:
            assert c.strip.lo == pytest.approx(pc.lo[0, c.segment], abs=1e-9)
            assert c.strip.hi == pytest.approx(pc.hi[0, c.segment], abs=1e-9)
            np.testing.assert_allclose(c.strip.normal, pc.normals[0, c.segment], atol=1e-15)
            assert c.orientation.lo == pytest.approx(
                pc.theta_lo[0, c.segment] + 2 * math.pi * round(
                    (c.orientation.lo - pc.theta_lo[0, c.segment]) / (2 * math.pi)), abs=1e-9)
        assert pu.n_constraints[0] == len(res.constraints)
        assert res.consensus.area == pytest.approx(pu.area[0], rel=1e-9)
        assert res.consensus.max_semi_axis == pytest.approx(pu.max_semi_axis[0], rel=1e-9)
        assert res.consensus.orientation.halfwidth == pytest.approx(pu.theta_halfwidth[0],
                                                                    abs=1e-12)
        n_fused += bool(res.status.fused)
    return n_fused


def test_default_prediction_equals_default_estimator_on_the_paper_map(world: WorldMap) -> None:
    # one configuration describes both: CEstimatorConfig() on each side, nothing switched off
    rng = np.random.default_rng(0)
    poses = _free_poses(world, 60, rng)
    assert _assert_prediction_equals_estimate(world, paper_sensor(), poses, rng) >= 40


@pytest.mark.parametrize("fov_deg", [180.0, 270.0])
def test_default_prediction_equals_default_estimator_partial_fov(world: WorldMap,
                                                                  fov_deg: float) -> None:
    sensor = LaserSensor(n_beams=int(fov_deg) + 1, fov=math.radians(fov_deg), max_range=80.0,
                         range_error=0.5, bearing_error=math.radians(0.25))
    rng = np.random.default_rng(int(fov_deg))
    poses = _free_poses(world, 20, rng)
    assert _assert_prediction_equals_estimate(world, sensor, poses, rng) >= 10


@pytest.mark.parametrize("layout", ["carmen", "irregular"])
def test_default_prediction_equals_default_estimator_for_real_layouts(world: WorldMap,
                                                                      layout: str) -> None:
    # explicit bearings and a mount off the robot's axis (the laser 10 in ahead of the centre;
    # an irregular list, turned, with a minimum range): every pose its own prediction
    eb = math.radians(0.25)
    if layout == "carmen":
        sensor = LaserSensor.uniform(-0.5 * math.pi, math.radians(1.0), 180, max_range=80.0,
                                     range_error=0.5, bearing_error=eb, mount=(10.0, 0.0, 0.0))
    else:
        beta = np.sort(np.random.default_rng(9).uniform(-2.5, 2.5, 140))
        sensor = LaserSensor(bearings=tuple(beta.tolist()), max_range=80.0, min_range=4.0,
                             range_error=0.5, bearing_error=eb, mount=(-5.0, 3.0, 0.4))
    rng = np.random.default_rng(len(layout))
    poses = _free_poses(world, 20, rng, clearance=15.0)  # the laser in free space too
    assert _assert_prediction_equals_estimate(world, sensor, poses, rng) >= 10


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_prediction_equals_default_estimator_on_random_maps(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    w = random_map(rng, n_obstacles=5)
    out: list[list[float]] = []
    while len(out) < 15:
        xy = rng.uniform([5.0, 5.0], [95.0, 75.0], (60, 2))
        out.extend(xy[free_mask(w, xy, 4.0)].tolist())
    poses = np.column_stack([np.array(out[:15]), rng.uniform(-math.pi, math.pi, 15)])
    assert _assert_prediction_equals_estimate(w, paper_sensor(), poses, rng) >= 5


@pytest.mark.parametrize("where", ["paper", "random"])
def test_keep_prior_is_the_same_in_the_prediction_and_bounds_the_pose(world: WorldMap,
                                                                      where: str) -> None:
    # keep_prior: the estimator and the prediction compute the same held set, it holds the
    # pose of the ideal scan, its trace is never above the fused set's, and it is smaller
    # than the fused set along its longest axis somewhere on the paper map (not vacuous)
    rng = np.random.default_rng(7)
    w = world if where == "paper" else random_map(np.random.default_rng(11), n_obstacles=5)
    hi = [180.0, 120.0] if where == "paper" else [95.0, 75.0]
    out: list[list[float]] = []
    while len(out) < 25:
        xy = rng.uniform([5.0, 5.0], hi, (80, 2))
        out.extend(xy[free_mask(w, xy, 9.0)].tolist())
    poses = np.column_stack([np.array(out[:25]), rng.uniform(-math.pi, math.pi, 25)])
    keep = CEstimatorConfig(keep_prior=True)
    assert _assert_prediction_equals_estimate(w, paper_sensor(), poses, rng, keep) >= 5
    sensor, shorter = paper_sensor(), 0
    for X in poses:
        start = Consensus.around(X, 8.0, 0.05)
        a = CEstimator(w, sensor).estimate(start, sensor.ideal_scan(w, X)).consensus
        b = CEstimator(w, sensor, keep).estimate(start, sensor.ideal_scan(w, X)).consensus
        assert b.location.contains(X[:2])
        assert np.trace(b.location.shape) <= np.trace(a.location.shape) * (1 + 1e-9)
        shorter += b.max_semi_axis < a.max_semi_axis - 1e-6
    assert shorter >= (1 if where == "paper" else 0)  # the paper map's corridors: some


def test_keep_prior_is_the_same_in_the_prediction_with_a_270_degree_laser() -> None:
    # a partial field of view: every pose is its own prediction (no shared headings)
    rng = np.random.default_rng(2027)
    w = random_map(np.random.default_rng(4242), n_obstacles=6)
    sensor = LaserSensor(n_beams=271, fov=math.radians(270.0), max_range=80.0,
                         range_error=0.5, bearing_error=math.radians(0.25))
    out: list[list[float]] = []
    while len(out) < 30:
        xy = rng.uniform([5.0, 5.0], [95.0, 75.0], (80, 2))
        out.extend(xy[free_mask(w, xy, 9.0)].tolist())
    poses = np.column_stack([np.array(out[:30]), rng.uniform(-math.pi, math.pi, 30)])
    keep = CEstimatorConfig(keep_prior=True)
    assert _assert_prediction_equals_estimate(w, sensor, poses, rng, keep) >= 20


def test_prediction_takes_the_estimators_config(world: WorldMap) -> None:
    sensor = paper_sensor()
    X = np.array([[60.0, 23.0, 0.1]])
    prior = PriorModel(4.0, 0.03)
    plain = CEstimatorConfig(clip_to_workspace=False, directed_gate=False)
    est = CEstimator(world, sensor, plain)
    res = est.estimate(Consensus.around(X[0], 4.0, 0.03), sensor.ideal_scan(world, X[0]))
    pu = predict_uncertainty(world, sensor, X, prior, config=plain)
    assert res.consensus.area == pytest.approx(pu.area[0], rel=1e-9)
    with pytest.raises(ConfigError, match="config"):
        predict_uncertainty(world, sensor, X, prior, config=plain.lines)  # type: ignore[arg-type]


def test_theta_invariance_for_a_full_circle_laser(world: WorldMap) -> None:
    # rotating by whole beam steps changes nothing but the orientation interval's position
    sensor = paper_sensor()
    prior = PriorModel(3.0, 0.04)
    rng = np.random.default_rng(1)
    base = _free_poses(world, 15, rng)
    k = rng.integers(-180, 180, 15)
    rot = base.copy()
    rot[:, 2] += k * sensor.beam_step
    a = predict_constraints(world, sensor, base, prior=prior)
    b = predict_constraints(world, sensor, rot, prior=prior)
    np.testing.assert_array_equal(a.active, b.active)
    np.testing.assert_array_equal(a.n_points, b.n_points)
    act = a.active
    np.testing.assert_allclose(a.lo[act], b.lo[act], atol=1e-9)
    np.testing.assert_allclose(a.hi[act], b.hi[act], atol=1e-9)
    dt = (b.theta_lo - a.theta_lo)[act] - np.repeat(k * sensor.beam_step, act.sum(1))
    np.testing.assert_allclose(np.remainder(dt + math.pi, 2 * math.pi) - math.pi, 0, atol=1e-9)
    ua = predict_uncertainty(world, sensor, base, prior)
    ub = predict_uncertainty(world, sensor, rot, prior)
    np.testing.assert_allclose(ua.area, ub.area, rtol=1e-9)
    np.testing.assert_allclose(ua.theta_halfwidth, ub.theta_halfwidth, atol=1e-12)


def test_grouping_any_order_equals_per_pose_computation(world: WorldMap) -> None:
    sensor = paper_sensor()
    prior = PriorModel(4.0, 0.05)
    rng = np.random.default_rng(2)
    xy = _free_poses(world, 8, rng)[:, :2]
    thetas = np.concatenate([rng.uniform(-math.pi, math.pi, 3), [0.0, sensor.beam_step * 7]])
    poses = np.array([[x, y, t] for x, y in xy for t in thetas])
    poses = poses[rng.permutation(len(poses))]
    got = predict_uncertainty(world, sensor, poses, prior)
    for i, X in enumerate(poses):  # oracle: each pose alone, through the constraints
        X0 = X.copy()
        pc = predict_constraints(world, sensor, X[None], prior=prior)
        np.testing.assert_array_equal(X, X0)  # the caller's pose (a view here) is not written
        one = predict_uncertainty(world, sensor, X[None], prior)
        assert got.area[i] == pytest.approx(one.area[0], rel=1e-9)
        assert got.n_constraints[i] == pc.active[0].sum()
    grid = predict_uncertainty_grid(world, sensor, xy[:3, 0], xy[:2, 1], thetas, prior)
    assert grid.area.shape == (3, 2, thetas.size)
    flat = np.array([[x, y, t] for x in xy[:3, 0] for y in xy[:2, 1] for t in thetas])
    ok = free_mask(world, flat[:, :2], 9.0)
    ref = predict_uncertainty(world, sensor, flat[ok], prior)
    np.testing.assert_allclose(grid.area.reshape(-1)[ok], ref.area, rtol=1e-12)


def test_partial_fov_is_computed_per_heading(world: WorldMap) -> None:
    sensor = LaserSensor(n_beams=181, fov=math.pi, max_range=60.0, range_error=0.5,
                         bearing_error=math.radians(0.25))
    prior = PriorModel(3.0, 0.03)
    X = np.array([[90.0, 71.0, 0.0], [90.0, 71.0, math.pi]])
    pc = predict_constraints(world, sensor, X, prior=prior)
    assert (pc.active[0] != pc.active[1]).any()  # looking up or down sees different edges
    pu = predict_uncertainty(world, sensor, X, prior)
    for i in range(2):
        one = predict_uncertainty(world, sensor, X[i:i + 1], prior)
        assert pu.area[i] == pytest.approx(one.area[0], rel=1e-12)


def test_without_prior_every_ideal_point_keeps_its_segment(world: WorldMap) -> None:
    sensor = paper_sensor()
    rng = np.random.default_rng(3)
    poses = _free_poses(world, 30, rng)
    free = predict_constraints(world, sensor, poses)
    gated = predict_constraints(world, sensor, poses, prior=PriorModel(6.0, 0.08))
    assert (free.n_points >= gated.n_points).all()
    assert (free.active.sum(1) >= gated.active.sum(1)).all()
    assert np.all((free.code == LINE_NOT_SEEN) == (free.n_points == 0))
    # ideal scans: each point's segment is the one the ray caster reports
    ranges, segs = sensor.ideal_scans(world, poses)
    for i in range(len(poses)):
        counts = np.bincount(segs[i][segs[i] >= 0], minlength=len(world.segments))
        np.testing.assert_array_equal(free.n_points[i], counts)
    assert np.any(free.code == LINE_ACTIVE)


def test_area_a_prediction_shrinks_y_only(world: WorldMap) -> None:
    sensor = paper_sensor()
    prior = PriorModel(4.0, 0.03)
    poses = np.column_stack([np.linspace(25, 155, 20), np.full(20, 23.0), np.zeros(20)])
    pc = predict_constraints(world, sensor, poses, prior=prior)
    normals = pc.normals[pc.active]
    np.testing.assert_allclose(np.abs(normals[:, 1]), 1.0, atol=1e-12)  # only y-strips
    pu = predict_uncertainty(world, sensor, poses, prior)
    assert (pu.min_semi_axis < 0.5 * prior.location_radius).all()
    assert (pu.max_semi_axis >= prior.location_radius - 1e-9).all()
    assert shapely.contains_xy(world.areas["A"], poses[:, 0], poses[:, 1]).all()


def test_validation(world: WorldMap) -> None:
    with pytest.raises(ValidationError, match="location_radius"):
        PriorModel(0.0, 0.1)
    with pytest.raises(ValidationError, match="prior"):
        predict_uncertainty(world, paper_sensor(), np.zeros((1, 3)), (1.0, 0.1))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="poses"):
        predict_constraints(world, paper_sensor(), np.zeros((2, 2)))
