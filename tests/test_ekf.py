"""The EKF baseline: Jacobians, the time update, the line update and its consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from setfusion.errors import ValidationError
from setfusion.estimator import EkfLocalizer
from setfusion.estimator.ekf import increment_jacobians, line_measurement, motion_jacobians
from setfusion.world import (
    IncrementBounds,
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    OdometryIncrement,
    apply_motion,
    compose_pose,
    free_mask,
    load_paper_map,
    odometer_pose,
    paper_sensor,
)

BOUNDS = OdometryErrorBounds(distance_scale=0.03, distance_noise=0.3, drift_per_inch=0.002,
                             turn_scale=0.03, turn_noise=0.02, heading_noise=0.01)
FIELDS = ("distance_scale", "distance_noise", "drift_per_inch", "turn_scale", "turn_noise",
          "heading_noise")


def test_motion_jacobians_match_finite_differences() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-3, 3)])
        cmd = MotionCommand(rng.uniform(-2, 2), rng.uniform(0, 40))
        F, G = motion_jacobians(q, cmd)
        h = 1e-6
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = h
            num = (odometer_pose(q + dq, cmd) - odometer_pose(q - dq, cmd)) / (2 * h)
            num[2] = math.remainder(num[2] * 2 * h, 2 * math.pi) / (2 * h)
            np.testing.assert_allclose(F[:, j], num, atol=1e-6)
        for j, f in enumerate(FIELDS):
            e_plus = MotionErrors(**{f: h})
            e_minus = MotionErrors(**{f: -h})
            num = (apply_motion(q, cmd, e_plus) - apply_motion(q, cmd, e_minus)) / (2 * h)
            num[2] = math.remainder(num[2] * 2 * h, 2 * math.pi) / (2 * h)
            np.testing.assert_allclose(G[:, j], num, atol=1e-5)


def test_increment_jacobians_match_finite_differences() -> None:
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(20):
        q = np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-3, 3)])
        u = rng.uniform([-30, -10, -1], [30, 10, 1])
        F, G = increment_jacobians(q, OdometryIncrement(*u))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            for M, num in ((F, compose_pose(q + e, u) - compose_pose(q - e, u)),
                           (G, compose_pose(q, u + e) - compose_pose(q, u - e))):
                num[2] = math.remainder(num[2], 2 * math.pi)
                np.testing.assert_allclose(M[:, j], num / (2 * h), atol=1e-6)


def test_line_measurement_is_the_line_seen_from_the_laser() -> None:
    # oracle: the laser's world position s = t + R(θ)m; the line is (αₘ − θ, rₘ − n(αₘ)ᵀs)
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(20):
        q = np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-3, 3)])
        a, r = rng.uniform(-3, 3), rng.uniform(-40, 40)
        m = tuple(rng.uniform(-12, 12, 2)) if rng.uniform() < 0.8 else (0.0, 0.0)
        z, H = line_measurement(q, a, r, m)
        s = compose_pose(q, [m[0], m[1], 0.0])[:2]
        np.testing.assert_allclose(z, [a - q[2], r - math.cos(a) * s[0] - math.sin(a) * s[1]],
                                   atol=1e-12)
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = h
            num = (line_measurement(q + dq, a, r, m)[0]
                   - line_measurement(q - dq, a, r, m)[0]) / (2 * h)
            np.testing.assert_allclose(H[:, j], num, atol=1e-6)


def test_time_update_with_an_increment() -> None:
    world, sensor = load_paper_map(), paper_sensor()
    b = IncrementBounds(dx_noise=0.5, dx_scale=0.03, dy_noise=0.3, dtheta_noise=0.01)
    ekf = EkfLocalizer(world, sensor, b, [90.0, 71.0, 0.3], np.diag([1.0, 1.0, 1e-3]))
    u = OdometryIncrement(-12.0, 4.0, 0.2)  # backwards and sideways, in one increment
    mean, cov = ekf.predict(u)
    np.testing.assert_allclose(mean, compose_pose([90.0, 71.0, 0.3], u.as_array()), atol=1e-12)
    F, G = increment_jacobians([90.0, 71.0, 0.3], u)
    var = np.array(b.limits(u)) ** 2 / 3.0  # uniform ±b → b²/3
    np.testing.assert_allclose(cov, F @ np.diag([1.0, 1.0, 1e-3]) @ F.T + G @ np.diag(var) @ G.T,
                               atol=1e-12)
    # a command under increment bounds is its increment
    ekf2 = EkfLocalizer(world, sensor, b, [90.0, 71.0, 0.3], np.diag([1.0, 1.0, 1e-3]))
    cmd = MotionCommand(0.4, 10.0)
    np.testing.assert_allclose(ekf2.predict(cmd)[0], compose_pose([90.0, 71.0, 0.3],
                                                                  cmd.increment().as_array()))
    with pytest.raises(ValidationError, match="command: expected a MotionCommand"):
        EkfLocalizer(world, sensor, BOUNDS, [90, 71, 0], np.eye(3)).predict(u)


def test_time_update_moves_the_mean_and_grows_the_covariance() -> None:
    world, sensor = load_paper_map(), paper_sensor()
    ekf = EkfLocalizer(world, sensor, BOUNDS, [90.0, 71.0, 0.3], np.diag([1.0, 1.0, 1e-3]))
    cmd = MotionCommand(0.2, 20.0)
    mean, cov = ekf.predict(cmd)
    np.testing.assert_allclose(mean, odometer_pose(np.array([90.0, 71.0, 0.3]), cmd))
    assert np.linalg.det(cov) > np.linalg.det(np.diag([1.0, 1.0, 1e-3]))
    # Monte Carlo oracle: sample errors with the variances b²/3 (uniform), compare spreads
    rng = np.random.default_rng(1)
    ends = []
    for _ in range(3000):
        x0 = rng.multivariate_normal([90.0, 71.0, 0.3], np.diag([1.0, 1.0, 1e-3]))
        e = MotionErrors(**{f: rng.uniform(-getattr(BOUNDS, f), getattr(BOUNDS, f))
                            for f in FIELDS})
        ends.append(apply_motion(x0, cmd, e))
    emp = np.cov(np.array(ends).T)
    np.testing.assert_allclose(np.sqrt(np.diag(emp)), np.sqrt(np.diag(cov)), rtol=0.1)


def test_update_is_consistent_on_seeded_scans() -> None:
    world, sensor = load_paper_map(), paper_sensor()
    rng = np.random.default_rng(2)
    poly = world.areas["B"]
    inside = 0
    trials = 0
    for _ in range(2000):
        xy = rng.uniform([0, 46], [180, 120])
        if not (shapely.contains_xy(poly, xy[0], xy[1]) and free_mask(world, xy[None], 9.0)[0]):
            continue
        X = np.array([xy[0], xy[1], rng.uniform(-math.pi, math.pi)])
        P0 = np.diag([4.0, 4.0, 4e-4])
        mean0 = rng.multivariate_normal(X, P0)
        ekf = EkfLocalizer(world, sensor, BOUNDS, mean0, P0)
        res = ekf.update(sensor.measure(world, X, rng))
        if not res.used:
            continue
        trials += 1
        assert np.trace(res.covariance[:2, :2]) < np.trace(P0[:2, :2])
        if ekf.consensus(3.0).contains(X):
            inside += 1
        assert set(res.timings) == {"prediction", "assignment", "fitting", "fusion", "total"}
        if trials >= 80:
            break
    assert trials >= 60
    assert inside >= 0.85 * trials  # the 3σ set holds the truth most of the time


def test_validation() -> None:
    world, sensor = load_paper_map(), paper_sensor()
    with pytest.raises(ValidationError, match="covariance"):
        EkfLocalizer(world, sensor, BOUNDS, [0, 0, 0], -np.eye(3))
    with pytest.raises(ValidationError, match="odometry"):
        EkfLocalizer(world, sensor, None, [0, 0, 0], np.eye(3))  # type: ignore[arg-type]
    ekf = EkfLocalizer(world, sensor, BOUNDS, [90, 71, 0], np.eye(3))
    with pytest.raises(ValidationError, match="command"):
        ekf.predict((0.0, 1.0))  # type: ignore[arg-type]
