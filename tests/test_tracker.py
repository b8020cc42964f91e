"""The path tracker (section 3): waypoint navigation, records, collisions, failures."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from experiments.config import load_config
from experiments.localizers import Belief, Correction, DeadReckoningLocalizer, make_localizer
from experiments.report import drift_table
from experiments.robot import OdometryErrorModel, SimulatedRobot
from experiments.runner import prepare, simulate
from experiments.tracker import PathTracker, collision_reason, command_toward, leg_order
from setfusion.errors import SolverError, ValidationError
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import load_paper_map
from setfusion.world.odometry import MotionErrors, OdometryErrorBounds, apply_motion

# a path through area B of the paper map (collision-free for the 9 in robot)
AREA_B = [[30.0, 62.0], [60.0, 72.0], [92.0, 72.0], [124.0, 72.0], [150.0, 62.0]]


def _waypoint_config(**over):
    data = {"path": {"kind": "waypoints", "waypoints": AREA_B}, "legs": 2, "seed": 3,
            "output": {"figures": False}}
    for k, v in over.items():
        data[k] = v
    return load_config("test1", data)


def test_leg_order_goes_back_and_forth():
    assert leg_order(4, 1) == [0, 1, 2, 3]
    assert leg_order(4, 2) == [3, 2, 1, 0]
    assert leg_order(4, 3) == [0, 1, 2, 3]


def test_command_toward_reaches_the_target_without_errors():
    rng = np.random.default_rng(0)
    for _ in range(200):
        pose = np.array([*rng.uniform(-50, 50, 2), rng.uniform(-math.pi, math.pi)])
        target = rng.uniform(-50, 50, 2)
        cmd = command_toward(pose, target)
        # oracle: the motion model with every error zero lands on the target
        end = apply_motion(pose, cmd, MotionErrors.zero())
        np.testing.assert_allclose(end[:2], target, atol=1e-9)
        assert -math.pi <= cmd.turn < math.pi and cmd.distance >= 0


def test_fewer_than_two_waypoints_is_a_validation_error():
    world = load_paper_map()
    wp = np.array(AREA_B[:1])
    robot = SimulatedRobot(world, paper_sensor(), np.array([*wp[0], 0.0]),
                           OdometryErrorModel.zero(), seed=0)
    with pytest.raises(ValidationError, match="waypoints: expected at least 2 .* found 1"):
        PathTracker(robot, DeadReckoningLocalizer(OdometryErrorBounds.zero()), wp)


def test_perfect_odometry_dead_reckoning_has_zero_drift():
    world = load_paper_map()
    wp = np.array(AREA_B)
    start = np.array([*wp[0], 0.0])
    robot = SimulatedRobot(world, paper_sensor(), start, OdometryErrorModel.zero(), seed=0)
    tracker = PathTracker(robot, DeadReckoningLocalizer(OdometryErrorBounds.zero()), wp)
    result = tracker.run(3)
    assert result.status == "completed" and result.legs_completed == 3
    m = wp.shape[0]
    # leg 1 records every waypoint (s included), later legs all but their start
    assert len(result.records) == m + 2 * (m - 1)
    assert [r.waypoint for r in result.records[:m]] == list(range(1, m + 1))
    assert [r.waypoint for r in result.records[m:2 * m - 1]] == list(range(m - 1, 0, -1))
    assert max(r.drift for r in result.records) < 1e-9


def test_true_pose_inside_every_set_when_noise_is_within_bounds():
    # the C-estimator's guarantee, end to end: errors within the declared bounds
    # (checked at config load) -> the true pose is inside the maintained and the estimated set
    for tau in (0.0, 6.0):
        cfg = _waypoint_config(delay={"distance": tau})
        result = simulate(prepare(cfg))
        assert result.status == "completed"
        for r in result.records:
            assert r.inside_predicted is True, (tau, r.leg, r.waypoint)
            assert r.inside_estimated is True, (tau, r.leg, r.waypoint)
            # independent check of the containment flag with the sets themselves
            assert r.estimated.location.contains(r.true_pose[:2])
            assert r.estimated.orientation.contains(r.true_pose[2])
        # the estimator actually localizes in area B: sets stay small
        assert max(r.estimated.location.area for r in result.records) < 20.0


def test_drift_is_the_distance_to_the_waypoint():
    result = simulate(prepare(_waypoint_config()))
    for r in result.records:
        assert r.drift == pytest.approx(float(np.hypot(*(r.true_pose[:2] - r.target))))
        assert r.drift == pytest.approx(math.hypot(r.drift_x, r.drift_y))


def test_collision_ends_the_run_and_is_recorded():
    # true errors far beyond the declared bounds: the robot drifts into an obstacle
    cfg = _waypoint_config(
        legs=6,
        localization={"kind": "dead_reckoning"},
        odometry={"true": {"systematic": {"drift_per_inch": 0.004}, "exceed_declared": True}},
    )
    result = simulate(prepare(cfg))
    assert result.status == "collided" and result.collided
    c = result.collision
    assert result.where == {"leg": c.leg, "waypoint": c.waypoint}
    assert result.legs_completed == c.leg - 1
    # nothing is recorded after the collision
    last = result.records[-1]
    assert (last.leg, last.waypoint) != (c.leg, c.waypoint)
    table = drift_table(result)
    assert table[c.waypoint - 1][c.leg - 1] == "C"


def test_collision_reason_says_whether_an_obstacle_or_the_workspace_edge_was_touched():
    # the simulator records what the disk touched (an obstacle's index, -1 the boundary):
    # the run's reason names the obstacle, or says the robot left the workspace
    world = load_paper_map()
    target = world.obstacles[0].representative_point()
    cases = {"obstacle": [[30.0, 62.0], [target.x, target.y]],
             "boundary": [[30.0, 62.0], [-40.0, 62.0]]}
    reasons = {}
    for kind, wp in cases.items():
        wp = np.array(wp)
        robot = SimulatedRobot(world, paper_sensor(), np.array([*wp[0], 0.0]),
                               OdometryErrorModel.zero(), seed=0)
        result = PathTracker(robot, DeadReckoningLocalizer(OdometryErrorBounds.zero()),
                             wp).run(1)
        assert result.status == "collided", kind
        reasons[kind] = (result.reason, result.collision.obstacle)
    assert reasons["obstacle"][1] >= 0  # the first obstacle on the way
    name = world.obstacle_names[reasons["obstacle"][1]]
    assert reasons["obstacle"][0] == f"the robot's disk touched obstacle '{name}'"
    assert reasons["boundary"][1] == -1
    assert reasons["boundary"][0].startswith("the robot's disk left the workspace")
    assert "hit an obstacle" not in reasons["boundary"][0]
    assert collision_reason(world, None) == (
        "the robot's disk touched an obstacle or left the workspace")


@dataclass
class _FailingLocalizer:
    """A localizer whose estimation raises a solver failure at the third waypoint."""

    calls: int = 0
    name: str = "failing"

    def initial(self, pose):
        return Belief(np.asarray(pose, float), None, None, None)

    def predict(self, belief, command):
        from setfusion.world.odometry import odometer_pose

        return Belief(odometer_pose(belief.pose, command), None, None, None)

    def correct(self, belief, scan):
        self.calls += 1
        if self.calls == 3:
            raise SolverError("fusion solver did not converge", status="max_iter")
        return Correction(belief=belief, status="none")


def test_a_localizer_failure_is_a_failed_status_with_where():
    world = load_paper_map()
    wp = np.array(AREA_B)
    robot = SimulatedRobot(world, paper_sensor(), np.array([*wp[0], 0.0]), seed=0)
    result = PathTracker(robot, _FailingLocalizer(), wp).run(2)
    assert result.status == "failed"
    assert "SolverError" in result.reason and "converge" in result.reason
    assert result.where == {"leg": 1, "waypoint": 3}
    assert len(result.records) == 2


def test_ekf_baseline_tracks_with_its_3_sigma_sets():
    cfg = _waypoint_config(localization={"kind": "ekf"}, legs=1)
    setup = prepare(cfg)
    assert make_localizer(setup).name == "ekf"
    result = simulate(setup)
    assert result.status == "completed"
    for r in result.records:
        assert r.estimated.location is not None and r.inside_estimated is not None
    err = [float(np.hypot(*(r.true_pose[:2] - r.estimated.pose[:2]))) for r in result.records]
    assert max(err) < 3.0  # it localizes in area B
