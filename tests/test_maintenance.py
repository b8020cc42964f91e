"""Odometric maintenance: soundness over seeded motions, tightness, agreement with the world."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from odometry_oracle import displacement_bounds

from setfusion.errors import ValidationError
from setfusion.estimator import Consensus, maintain, maintain_many
from setfusion.estimator.maintenance import (
    displacement_ellipse,
    displacement_set,
    sector_polygon_points,
)
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world.odometry import (
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    apply_motion,
    odometer_pose,
)

_FIELDS = ("distance_scale", "distance_noise", "drift_per_inch", "turn_scale", "turn_noise",
           "heading_noise")


def _random_bounds(rng: np.random.Generator) -> OdometryErrorBounds:
    return OdometryErrorBounds(
        distance_scale=rng.uniform(0, 0.1), distance_noise=rng.uniform(0, 1.0),
        drift_per_inch=rng.uniform(0, 0.01), turn_scale=rng.uniform(0, 0.1),
        turn_noise=rng.uniform(0, 0.05), heading_noise=rng.uniform(0, 0.05))


def _random_errors(rng: np.random.Generator, b: OdometryErrorBounds) -> MotionErrors:
    # extremes and interior values: the worst cases sit at the bounds
    return MotionErrors(**{f: getattr(b, f) * float(rng.choice([-1.0, 1.0, rng.uniform(-1, 1)]))
                           for f in _FIELDS})


def _random_consensus(rng: np.random.Generator) -> Consensus:
    E = Ellipsoid.from_axes(rng.uniform(-50, 50, 2), rng.uniform(0.2, 6.0, 2),
                            rng.uniform(0, math.pi))
    return Consensus(E, AngleInterval(rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.3)))


def test_maintenance_is_sound_over_many_seeded_motions() -> None:
    rng = np.random.default_rng(0)
    n_checked = 0
    for _ in range(150):
        b = _random_bounds(rng)
        d = float(rng.choice([0.0, rng.uniform(0, 2), rng.uniform(0, 80)]))
        cmd = MotionCommand(rng.uniform(-3, 3), d)
        prior = _random_consensus(rng)
        out = maintain(prior, cmd, b)
        starts = np.concatenate([prior.location.sample(rng, 20),
                                 prior.location.sample(rng, 20, boundary=True)])
        for xy in starts:
            w = prior.orientation.halfwidth
            th = prior.orientation.center + w * float(rng.choice([-1.0, 1.0, rng.uniform(-1, 1)]))
            end = apply_motion(np.array([xy[0], xy[1], th]), cmd, _random_errors(rng, b))
            assert out.contains(end), (cmd, b, prior, end)
            n_checked += 1
    assert n_checked == 150 * 40


def test_displacement_ellipse_contains_the_exact_set_and_is_tight() -> None:
    rng = np.random.default_rng(1)
    for _ in range(30):
        b = _random_bounds(rng)
        cmd = MotionCommand(rng.uniform(-2, 2), rng.uniform(5, 60))
        heading = AngleInterval(rng.uniform(-3, 3), rng.uniform(0.0, 0.2))
        ds = displacement_set(heading, cmd, b)
        E = displacement_ellipse(ds)
        # the polygon's vertices are inside, and so are sampled true displacements
        assert E.contains(sector_polygon_points(ds), tol=1e-9).all()
        disp = []
        for _ in range(200):
            th = heading.center + heading.halfwidth * rng.uniform(-1, 1)
            q = apply_motion(np.array([0.0, 0.0, th]), cmd, _random_errors(rng, b))
            assert ds.contains(q[:2]) and E.contains(q[:2])
            disp.append(q[:2])
        # tightness oracle (shapely): the convex hull of the exact annular sector (dense arcs);
        # the minimum-area ellipse of a rectangle is π/2 times its area, allow 1.8
        a = ds.direction_center + np.linspace(-1, 1, 200) * ds.direction_halfwidth
        arcs = np.concatenate([ds.length_lo * np.stack([np.cos(a), np.sin(a)], 1),
                               ds.length_hi * np.stack([np.cos(a), np.sin(a)], 1)])
        hull = shapely.MultiPoint(arcs).convex_hull
        assert hull.buffer(1e-3 * ds.length_hi).contains(shapely.MultiPoint(np.array(disp)))
        assert E.area <= 1.8 * hull.area


def test_heading_interval_agrees_with_the_world_models_bounds() -> None:
    # independent derivation: the test oracle odometry_oracle.displacement_bounds
    rng = np.random.default_rng(2)
    for _ in range(50):
        b = _random_bounds(rng)
        cmd = MotionCommand(rng.uniform(-3, 3), rng.uniform(2, 80))
        heading = AngleInterval(rng.uniform(-1, 1), rng.uniform(0, 0.2))
        ds = displacement_set(heading, cmd, b)
        db = displacement_bounds(cmd, b)
        assert ds.heading_halfwidth == pytest.approx(heading.halfwidth + db.heading.halfwidth,
                                                     abs=1e-12)
        assert ds.length_hi == pytest.approx(db.distance.hi, abs=1e-12)
        if db.chord_angle is not None:
            assert ds.direction_halfwidth == pytest.approx(
                heading.halfwidth + db.chord_angle.halfwidth, abs=1e-12)
            assert ds.length_lo == pytest.approx(db.distance.lo, abs=1e-9)


def test_zero_errors_give_the_odometer_pose() -> None:
    prior = Consensus(Ellipsoid.ball([10.0, 5.0], 1e-3), AngleInterval(0.3, 0.0))
    cmd = MotionCommand(0.5, 20.0)
    out = maintain(prior, cmd, OdometryErrorBounds.zero())
    q = odometer_pose(prior.pose, cmd)
    np.testing.assert_allclose(out.pose, q, atol=1e-6)
    assert out.max_semi_axis < 2e-3  # the prior's radius, moved
    assert out.orientation.halfwidth == pytest.approx(0.0, abs=1e-15)


def test_backward_motion_possible_when_noise_exceeds_distance() -> None:
    rng = np.random.default_rng(3)
    b = OdometryErrorBounds(distance_scale=0.05, distance_noise=2.0, drift_per_inch=0.005,
                            turn_noise=0.02)
    cmd = MotionCommand(0.2, 1.0)  # s ∈ [−1.05, 3.05]
    prior = Consensus(Ellipsoid.ball([0.0, 0.0], 0.5), AngleInterval(1.0, 0.05))
    out = maintain(prior, cmd, b)
    for _ in range(500):
        xy = prior.location.sample(rng, 1)[0]
        th = 1.0 + 0.05 * rng.uniform(-1, 1)
        end = apply_motion(np.array([xy[0], xy[1], th]), cmd, _random_errors(rng, b))
        assert out.contains(end)


def test_maintain_many_is_sequential_and_grows_the_set() -> None:
    b = OdometryErrorBounds(distance_scale=0.02, distance_noise=0.2, drift_per_inch=0.001,
                            turn_scale=0.02, turn_noise=0.01)
    prior = Consensus(Ellipsoid.ball([0.0, 0.0], 1.0), AngleInterval(0.0, 0.01))
    cmds = [MotionCommand(0.0, 30.0), MotionCommand(1.0, 20.0)]
    a = maintain_many(prior, cmds, b)
    c = maintain(maintain(prior, cmds[0], b), cmds[1], b)
    np.testing.assert_allclose(a.location.shape, c.location.shape)
    assert a.area > prior.area and a.orientation.halfwidth > prior.orientation.halfwidth


def test_validation() -> None:
    prior = Consensus(Ellipsoid.ball([0.0, 0.0], 1.0), AngleInterval(0.0, 0.01))
    with pytest.raises(ValidationError, match="consensus"):
        maintain("not a consensus", MotionCommand(0, 1), OdometryErrorBounds())  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="criterion"):
        maintain(prior, MotionCommand(0, 1), OdometryErrorBounds(), criterion="area")


def test_a_tiny_motion_from_a_wide_heading_interval_is_maintained_not_raised():
    """Regression: from the warehouse planner (a 0.09 in leg from an 84 in set, ±38°).

    The sector's polygon is numerically singular for the MVEE; the disk of the largest length
    holds the displacement set. Oracle: end poses of the command from the start set's boundary
    and centre, with errors at the box's vertices (``apply_motion``), all inside the result.
    """
    import itertools

    from setfusion.sets import AngleInterval, Ellipsoid
    from setfusion.world.odometry import ERROR_FIELDS, MotionCommand, MotionErrors, apply_motion

    start = Consensus(Ellipsoid(np.array([378.45452931, 385.83682172]),
                                np.array([[5719.39536716, -2399.80767359],
                                          [-2399.80767359, 2209.86223576]])),
                      AngleInterval(-2.182715745425998, 0.6654743156845977))
    cmd = MotionCommand(turn=0.06262388818072928, distance=0.08696089541201858)
    b = OdometryErrorBounds(distance_scale=0.02, distance_noise=0.1, drift_per_inch=0.0005,
                            turn_scale=0.01, turn_noise=0.005, heading_noise=0.003)
    out = maintain(start, cmd, b)
    pts = np.vstack([start.location.boundary_points(16), start.location.center[None, :]])
    lim = np.array([getattr(b, f) for f in ERROR_FIELDS])
    for signs in itertools.product((-1.0, 1.0), repeat=len(ERROR_FIELDS)):
        e = MotionErrors(**dict(zip(ERROR_FIELDS, np.array(signs) * lim, strict=True)))
        for p in pts:
            for th in (start.orientation.lo, start.orientation.hi):
                end = apply_motion([p[0], p[1], th], cmd, e)
                assert out.location.contains(end[:2], tol=1e-9)
