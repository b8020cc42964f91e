"""Waypoints by the rule Δε > W of the paper's section 3 (planning.waypoints).

Oracles: the exact motion model of setfusion.world.odometry (sampled errors, corners of the
error box) for the drift bound; a root of Δε(d) = W found by scipy's brentq for the spacing on
a straight corridor; shapely for the legs; the rule's defining properties checked sample by
sample.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from shapely.geometry import Polygon, box

from planning.graph import WorldCollisionChecker
from planning.waypoints import (
    REASON_DRIFT,
    REASON_GOAL,
    REASON_LEG_END,
    REASON_START,
    WaypointConfig,
    WaypointReason,
    drift_growth,
    place_waypoints,
    turn_error,
)
from setfusion.errors import ValidationError
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import (
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    apply_motion,
    odometer_pose,
    sample_errors,
)

BOUNDS = OdometryErrorBounds(distance_scale=0.02, distance_noise=0.1,
                             drift_per_inch=math.radians(0.05), turn_scale=0.01,
                             turn_noise=math.radians(0.25), heading_noise=math.radians(0.1))


@settings(derandomize=True, deadline=None, max_examples=60)
@given(d=st.floats(0.0, 300.0), turn=st.floats(-math.pi, math.pi),
       theta0=st.floats(0.0, 0.1), seed=st.integers(0, 2**31 - 1))
def test_drift_growth_bounds_the_true_position_error(d, turn, theta0, seed):
    rng = np.random.default_rng(seed)
    cmd = MotionCommand(turn, d)
    bound = float(drift_growth(d, BOUNDS, theta0 + turn_error(turn, BOUNDS)))
    nominal = odometer_pose(np.zeros(3), cmd)[:2]
    names = ("distance_scale", "distance_noise", "drift_per_inch", "turn_scale", "turn_noise")
    corners = [MotionErrors(**{n: sgn * getattr(BOUNDS, n) for n, sgn in zip(names, signs,
                                                                              strict=True)},
                            heading_noise=0.0)
               for signs in itertools.product((-1.0, 1.0), repeat=len(names))]
    samples = [sample_errors(BOUNDS, rng) for _ in range(20)]
    for err in corners + samples:
        for delta in (-theta0, 0.0, theta0, rng.uniform(-theta0, theta0)):
            true = apply_motion(np.array([0.0, 0.0, delta]), cmd, err)[:2]
            assert np.hypot(*(true - nominal)) <= bound + 1e-9


def _corridor() -> tuple[WorldMap, WorldCollisionChecker]:
    world = WorldMap(box(0, 0, 200, 40), [], name="corridor")
    return world, WorldCollisionChecker(world, 9.0)


def test_spacing_on_a_straight_corridor_matches_the_analytic_root():
    world, chk = _corridor()
    path = np.array([[10.0, 20.0], [190.0, 20.0]])
    W = 1.0
    cfg = WaypointConfig(sample_step=0.5, window=0.0)
    plan = place_waypoints(path, lambda q: np.full(len(q), W), BOUNDS, chk, start_heading=0.0,
                           config=cfg)
    # heading error on each leg: the turn error of a zero turn (no estimate term here)
    root = brentq(lambda d: float(drift_growth(d, BOUNDS, turn_error(0.0, BOUNDS))) - W, 0, 180)
    legs = np.diff(plan.arclength)
    assert plan.reasons[0] == REASON_START and plan.reasons[-1] == REASON_GOAL
    assert all(r == REASON_DRIFT for r in plan.reasons[1:-1])
    assert all(type(r) is WaypointReason for r in plan.reasons)  # an enum, no bare strings
    # what the run files record: the enum's value, unchanged from the string vocabulary
    assert json.loads(json.dumps(list(plan.reasons))) == (
        ["start"] + ["drift_exceeds_uncertainty"] * (plan.n - 2) + ["goal"])
    assert len(legs) >= 3
    assert np.all(legs[:-1] > root) and np.all(legs[:-1] <= root + cfg.sample_step + 1e-9)
    assert np.all(plan.drift[1:-1] > W)
    assert np.allclose(plan.waypoints[:, 2], 0.0)  # headings along the path


def test_larger_uncertainty_means_fewer_waypoints():
    world, chk = _corridor()
    path = np.array([[10.0, 20.0], [190.0, 20.0]])
    counts = [place_waypoints(path, lambda q, c=c: np.full(len(q), c), BOUNDS, chk,
                              start_heading=0.0).n for c in (0.5, 1.0, 2.0, 4.0, 50.0)]
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]
    assert counts[-1] == 2  # Δε never exceeds W: only start and goal


def test_rule_properties_with_a_varying_field():
    world, chk = _corridor()
    path = np.array([[10.0, 20.0], [100.0, 20.0], [190.0, 30.0]])

    def field(q):
        return 1.0 + 0.6 * np.sin(q[:, 0] / 7.0)

    cfg = WaypointConfig(sample_step=1.0, window=10.0)
    plan = place_waypoints(path, field, BOUNDS, chk, start_heading=0.0, config=cfg)
    q, s = plan.samples, np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(plan.samples,
                                                                           axis=0).T))])
    W = field(q)
    heading = 0.0
    for k in range(1, plan.n):
        a, b = plan.indices[k - 1], plan.indices[k]
        j = np.arange(a + 1, q.shape[0])
        v = q[j] - q[a]
        turn = np.angle(np.exp(1j * (np.arctan2(v[:, 1], v[:, 0]) - heading)))
        de = drift_growth(np.hypot(v[:, 0], v[:, 1]), BOUNDS, turn_error(turn, BOUNDS))
        hit = np.flatnonzero(de > W[j])
        if plan.reasons[k] == REASON_DRIFT:
            first = j[hit[0]]
            assert np.all(de[: hit[0]] <= W[j[: hit[0]]])  # Δε > W first holds at `first`
            assert de[b - a - 1] > W[b]  # Δε > W at the waypoint
            win = j[(s[j] >= s[first]) & (s[j] <= s[first] + cfg.window) & (de > W[j])]
            assert W[b] == pytest.approx(W[win].min())  # lowest field value in the window
        else:
            assert plan.reasons[k] == REASON_GOAL and b == q.shape[0] - 1
        heading = math.atan2(*(q[b] - q[a])[::-1])


def test_legs_are_collision_free_and_corners_end_legs():
    world = WorldMap(Polygon([(0, 0), (120, 0), (120, 120), (80, 120), (80, 40), (0, 40)]), [],
                     name="L")
    chk = WorldCollisionChecker(world, 9.0)
    path = np.array([[10.0, 20.0], [95.0, 25.0], [100.0, 110.0]])  # around the inner corner
    # W so large that Δε > W never holds: interior waypoints can only come from blocked legs
    plan = place_waypoints(path, lambda q: np.full(len(q), 50.0), BOUNDS, chk, start_heading=0.0)
    assert not shapely.LineString([path[0], path[-1]]).within(world.boundary.buffer(-9.0))
    assert plan.n >= 3 and all(r == REASON_LEG_END for r in plan.reasons[1:-1])
    walls = world.boundary.exterior
    for a, b in zip(plan.waypoints[:-1, :2], plan.waypoints[1:, :2], strict=True):
        leg = shapely.LineString([a, b])
        assert world.boundary.contains(leg) and leg.distance(walls) >= 9.0 - 1e-9
    assert np.allclose(plan.waypoints[0, :2], path[0])
    assert np.allclose(plan.waypoints[-1, :2], path[-1])


def test_a_colliding_path_is_refused():
    world, chk = _corridor()
    with pytest.raises(ValidationError, match="collision-free"):
        place_waypoints(np.array([[10.0, 20.0], [10.0, 39.0]]), lambda q: np.ones(len(q)),
                        BOUNDS, chk)
    with pytest.raises(ValidationError, match="uncertainty"):
        WaypointConfig(uncertainty="area")
