"""Real laser layouts in the estimators: partial and irregular bearings, a mount, real scans.

On the paper map (and the doorways map for a laser ahead of a wall that the robot's centre is
behind), with scans simulated at a true pose by the sensor's own model: the C-estimator's set
contains the true pose, the EKF's and MCL's estimates stay near it, and real scans
(:meth:`Scan.from_readings`, no truth, invalid readings) are read as no returns everywhere.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from setfusion.errors import ValidationError
from setfusion.estimator import (
    CEstimator,
    CEstimatorConfig,
    Consensus,
    EkfLocalizer,
    PointCode,
    maintain,
)
from setfusion.estimator.mcl import MclConfig, MclLocalizer
from setfusion.estimator.prediction import rotation_step
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world import (
    IncrementBounds,
    LaserSensor,
    OdometryErrorBounds,
    OdometryIncrement,
    Scan,
    WorldMap,
    free_mask,
    load_paper_map,
    paper_sensor,
    relative_pose,
)
from setfusion.world.loader import load_map

ERRORS = {"range_error": 0.4, "bearing_error": math.radians(0.2), "range_bias": 0.1,
          "bearing_bias": math.radians(0.05)}


def _irregular_bearings() -> tuple[float, ...]:
    rng = np.random.default_rng(11)
    return tuple(np.sort(rng.uniform(-2.7, 2.7, 150)).tolist())  # 150 beams over ~310°


SENSORS = {
    # a CARMEN laser: 180 beams at −90° + i·1°, 10 in ahead of the robot's centre
    "carmen": LaserSensor.uniform(-0.5 * math.pi, math.radians(1.0), 180, max_range=200.0,
                                  mount=(10.0, 0.0, 0.0), **ERRORS),
    # 270° at 1°, off the axis and turned
    "wide": LaserSensor.uniform(-0.75 * math.pi, math.radians(1.0), 271, max_range=120.0,
                                mount=(-4.0, 3.0, 0.3), **ERRORS),
    # an irregular list, a minimum range
    "irregular": LaserSensor(bearings=_irregular_bearings(), max_range=150.0, min_range=3.0,
                             mount=(6.0, -2.0, -0.2), **ERRORS),
}


@pytest.fixture(scope="module")
def world() -> WorldMap:
    return load_paper_map()


def _cases(world: WorldMap, sensor: LaserSensor, n: int, seed: int):
    """True poses (the laser in free space too), priors around them, scans measured there."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        xy = rng.uniform([0, 0], [180, 120])
        if not free_mask(world, xy[None], 15.0)[0]:  # the centre and the laser, with room
            continue
        X = np.array([xy[0], xy[1], rng.uniform(-math.pi, math.pi)])
        E = Ellipsoid.from_axes([0, 0], rng.uniform(1.0, 5.0, 2), rng.uniform(0, math.pi))
        w = rng.uniform(0.01, 0.05)
        prior = Consensus(Ellipsoid(X[:2] - E.sample(rng, 1)[0], E.shape),
                          AngleInterval(X[2] + rng.uniform(-w, w), w))
        out.append((X, prior, sensor.measure(world, X, rng)))
    return out


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_the_c_estimator_contains_the_true_pose(world: WorldMap, name: str) -> None:
    sensor = SENSORS[name]
    est = CEstimator(world, sensor)
    n_reduced = 0
    for X, prior, scan in _cases(world, sensor, 25, seed=len(name)):
        res = est.estimate(prior, scan)
        assert res.consensus.contains(X), (name, X, res.message)
        n_reduced += res.consensus.area < 0.5 * prior.area
    assert n_reduced >= 15


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_ekf_and_mcl_stay_near_the_true_pose(world: WorldMap, name: str) -> None:
    sensor = SENSORS[name]
    odo = OdometryErrorBounds(distance_scale=0.02, distance_noise=0.2)
    errs_ekf, errs_mcl = [], []
    for k, (X, prior, scan) in enumerate(_cases(world, sensor, 8, seed=100 + len(name))):
        a = prior.max_semi_axis
        P = np.diag([a * a / 9, a * a / 9, prior.orientation.halfwidth ** 2 / 9])
        ekf = EkfLocalizer(world, sensor, odo, prior.pose, P)
        ekf.update(scan)
        errs_ekf.append(np.hypot(*(ekf.mean[:2] - X[:2])))
        mcl = MclLocalizer(world, sensor, odo, MclConfig(n_particles=300, beam_stride=3, seed=k))
        mcl.initialize(prior.pose, a, prior.orientation.halfwidth)
        for _ in range(3):
            mcl.update(sensor.measure(world, X, np.random.default_rng(k)))
        errs_mcl.append(np.hypot(*(mcl.particles.mean[:2] - X[:2])))
    assert np.median(errs_ekf) < 1.0 and max(errs_ekf) < 3.0
    assert np.median(errs_mcl) < 2.0 and max(errs_mcl) < 5.0


def test_a_laser_ahead_of_a_wall_the_centre_is_behind() -> None:
    # in a doorway of the doors map, the centre (80, 94) is 4 in behind the line x = 84 of the
    # wall faces of room B, which the laser 10 in ahead (x = 90) sees from their front: the
    # lines are fitted about the laser, the strips bound the centre beyond the line
    world = load_map(Path(__file__).parents[1] / "setfusion" / "world" / "maps" / "doors.yaml")
    sensor = LaserSensor.uniform(-0.75 * math.pi, math.radians(1.0), 271, max_range=200.0,
                                 mount=(10.0, 0.0, 0.0), **ERRORS)
    X = np.array([80.0, 94.0, 0.0])
    rng = np.random.default_rng(3)
    prior = Consensus(Ellipsoid.from_axes([81.0, 93.5], [2.0, 2.0], 0.0), AngleInterval(0.01, 0.03))
    est = CEstimator(world, sensor)
    res = est.estimate(prior, sensor.measure(world, X, rng))
    assert res.consensus.contains(X) and res.status.fused
    seg = world.segments
    behind = [c for c in res.constraints
              if abs(math.cos(seg.normal_angle[c.segment]) - 1.0) < 1e-12
              and abs(seg.distance[c.segment] - 84.0) < 1e-9]  # faces x = 84 looking at +x
    assert behind, res.message
    for c in behind:
        assert c.line.p_hi < 0.0  # the line is in front of the laser ...
        assert c.strip.hi < 84.0  # ... and its strip puts the centre behind it (x < 84)
        assert c.strip.contains(X[:2])


def test_real_scans_mean_no_return_where_the_readings_are_invalid(world: WorldMap) -> None:
    sensor = SENSORS["irregular"]
    X, prior, sim = _cases(world, sensor, 1, seed=5)[0]
    readings = np.where(sim.valid, sim.ranges, sensor.max_range)
    bad = {3: math.nan, 17: math.inf, 40: 0.0, 41: -2.0, 60: sensor.max_range,
           61: sensor.max_range + 5.0, 80: 0.5 * sensor.min_range}
    for i, v in bad.items():
        readings[i] = v
    real = Scan.from_readings(sensor.beam_angles, readings, min_range=sensor.min_range,
                              max_range=sensor.max_range, mount=sensor.mount)
    assert real.true_segment is None and not real.valid[list(bad)].any()
    res = CEstimator(world, sensor).estimate(prior, real)
    assert res.consensus.contains(X) and res.status.fused
    assert (res.match.codes[~real.valid] == PointCode.NO_RETURN).all()
    # the same scan built from arrays, the same invalid beams: the same estimate
    same = Scan(sensor.beam_angles, np.where(real.valid, readings, math.nan), real.valid,
                mount=sensor.mount)
    res2 = CEstimator(world, sensor).estimate(prior, same)
    np.testing.assert_array_equal(res2.consensus.location.shape, res.consensus.location.shape)
    a = prior.max_semi_axis
    ekf = EkfLocalizer(world, sensor, OdometryErrorBounds(), prior.pose,
                       np.diag([a * a / 9, a * a / 9, prior.orientation.halfwidth ** 2 / 9]))
    up = ekf.update(real)
    assert (up.match.codes[~real.valid] == PointCode.NO_RETURN).all()
    assert np.hypot(*(ekf.mean[:2] - X[:2])) < 3.0
    mcl = MclLocalizer(world, sensor, OdometryErrorBounds(), MclConfig(beam_stride=1))
    mcl.initialize(prior.pose, a, prior.orientation.halfwidth)
    assert np.isfinite(mcl.outside_counts(real)).all()


def test_a_scan_must_be_of_the_estimators_sensor(world: WorldMap) -> None:
    sensor = SENSORS["carmen"]
    X, prior, scan = _cases(world, sensor, 1, seed=6)[0]
    est = CEstimator(world, sensor)
    shifted = Scan(scan.angles + 1e-9, scan.ranges, scan.valid, mount=scan.mount)
    with pytest.raises(ValidationError, match=r"angles\[0\]"):
        est.estimate(prior, shifted)
    moved = Scan(scan.angles, scan.ranges, scan.valid, mount=(9.0, 0.0, 0.0))
    with pytest.raises(ValidationError, match="mount"):
        est.estimate(prior, moved)
    with pytest.raises(ValidationError, match="180 beams"):
        est.estimate(prior, paper_sensor().ideal_scan(world, X))


def test_rotation_step_only_for_a_full_circle_on_the_axis() -> None:
    full = paper_sensor()
    assert rotation_step(full) == full.beam_step
    step = 2 * math.pi / 90
    explicit = LaserSensor.uniform(-math.pi + 0.1, step, 90)
    assert rotation_step(explicit) == pytest.approx(step, rel=1e-12)
    turned = LaserSensor(mount=(0.0, 0.0, 0.7))  # a turned mount keeps the invariance
    assert rotation_step(turned) == turned.beam_step
    assert rotation_step(LaserSensor(mount=(5.0, 0.0, 0.0))) is None  # a turn moves the laser
    for name in SENSORS:
        assert rotation_step(SENSORS[name]) is None


INCREMENT_BOUNDS = IncrementBounds(dx_noise=0.5, dx_scale=0.03, dy_noise=0.3, dy_scale=0.02,
                                   dtheta_noise=0.01, dtheta_scale=0.02, dtheta_per_inch=0.001)


def test_increments_in_the_delay_and_the_particle_filter(world: WorldMap) -> None:
    sensor = SENSORS["carmen"]
    X, prior, scan = _cases(world, sensor, 1, seed=7)[0]
    u = OdometryIncrement(-6.0, 2.5, 0.15)  # backwards and sideways: one increment
    est = CEstimator(world, sensor, CEstimatorConfig(odometry=INCREMENT_BOUNDS))
    res = est.estimate(prior, scan, delay=u)
    expected = maintain(res.consensus, u, INCREMENT_BOUNDS)
    assert res.propagated is not None
    np.testing.assert_array_equal(res.propagated.location.shape, expected.location.shape)
    # MCL: every particle moves by an increment within the declared bounds of u
    mcl = MclLocalizer(world, sensor, INCREMENT_BOUNDS, MclConfig(n_particles=200, seed=1))
    before = mcl.initialize(prior.pose, 3.0, 0.05).particles
    after = mcl.predict(u).particles
    moved = relative_pose(before, after)
    assert all(INCREMENT_BOUNDS.contain(u, OdometryIncrement(*m)) for m in moved)
    lim = np.array(INCREMENT_BOUNDS.limits(u))
    spread = np.abs(moved - u.as_array()).max(axis=0)
    assert (spread > 0.8 * lim).all()  # the errors fill the box, not just its centre
    with pytest.raises(ValidationError, match="command: expected a MotionCommand"):
        MclLocalizer(world, sensor, OdometryErrorBounds()).predict(u)
