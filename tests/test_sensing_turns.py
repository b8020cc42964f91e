"""Sensing turns (turns in place at a waypoint) are certified and recorded like any motion.

A turn in place is the command ``(φ, 0)``; the simulator executes a distance of ``η_d``
(``|η_d| ≤`` the distance noise), so next to a wall it can collide. The oracle of the
clearance is the geometry of the scene: a disk of radius ρ whose centre lies within ``r`` of
the start, translated by at most ``η`` toward a wall at distance ``gap + ρ``, keeps a clearance
of at least ``gap − r − η``, and exactly that in the worst case.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from shapely.geometry import box

from experiments.checkpoint import checkpoint_from_json, checkpoint_to_json
from experiments.localizers import DeadReckoningLocalizer
from experiments.monitor import MotionAction, SafetyMonitor
from experiments.records import HALT_REASON, MotionKind, TrackerStatus
from experiments.report import summary_dict
from experiments.robot import OdometryErrorModel, SimulatedRobot
from experiments.tracker import PathTracker
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import OdometryErrorBounds

RHO = 9.0
ETA = 0.1  # distance noise (in): how far a turn in place may translate the robot
R0 = 0.01  # radius of the start set (in)
START = (30.0, 30.0)
BOUNDS = OdometryErrorBounds(0.004, ETA, 0.00005, 0.004, 0.003, 0.002)
# the true errors: the whole declared box (the adversary picks its worst vertex)
MODEL = OdometryErrorModel(np.zeros(6), np.array([0.004, ETA, 0.00005, 0.004, 0.003, 0.002]),
                           mode="adversarial")


def _world(gap: float) -> WorldMap:
    """A 120 × 60 in room with a wall ``gap`` in above the robot's disk at the start."""
    wall = box(20.0, START[1] + RHO + gap, 40.0, START[1] + RHO + gap + 5.0)
    return WorldMap(box(0.0, 0.0, 120.0, 60.0), [wall], name="wall")


def _run(gap: float, monitor: SafetyMonitor | None, legs: int = 1):
    world = _world(gap)
    robot = SimulatedRobot(world, paper_sensor(), np.array([*START, 0.0]), MODEL, radius=RHO,
                           seed=7)
    waypoints = np.array([START, [30.0, 14.0]])  # away from the wall
    heads = np.array([math.pi / 2, np.nan])  # face the wall at the start, scan
    loc = DeadReckoningLocalizer(BOUNDS, position_radius=R0, heading_halfwidth=0.001)
    return PathTracker(robot, loc, waypoints, sensing_headings=heads, monitor=monitor).run(legs)


def test_a_sensing_turn_next_to_a_wall_collides_without_the_monitor() -> None:
    r = _run(0.05, None)
    assert r.status is TrackerStatus.COLLIDED and r.collided
    assert (r.collision.leg, r.collision.waypoint) == (1, 1)
    assert [m.kind for m in r.motions] == [MotionKind.SENSING_TURN]
    assert r.motions[0].certificate is None
    s = summary_dict(r)
    assert s["motions"] == [{"kind": "sensing_turn", "leg": 1, "waypoint": 1,
                             "certificate": None}]


def test_an_uncertified_sensing_turn_is_refused_and_the_robot_halts_without_moving() -> None:
    r = _run(0.05, SafetyMonitor(BOUNDS))
    assert r.status is TrackerStatus.HALTED_SAFELY and not r.collided
    assert r.reason.startswith(HALT_REASON) and "sensing turn at waypoint 1" in r.reason
    assert r.where == {"leg": 1, "waypoint": 1}
    assert r.trajectory.shape[0] == 1 and r.motions == ()  # it never moved
    (cert,) = r.certificates
    assert cert.action is MotionAction.REFUSED and not cert.executed and not cert.certified
    assert cert.min_clearance <= 0.05 - R0 - ETA  # the oracle's worst case is negative
    assert len(r.records) == 1  # it still scanned and localized at the start


@pytest.mark.parametrize(("gap", "legs"), [(0.5, 1), (2.0, 2)])
def test_a_sensing_turn_that_certifies_is_executed_and_recorded(gap: float, legs: int) -> None:
    r = _run(gap, SafetyMonitor(BOUNDS), legs=legs)
    assert r.status is TrackerStatus.COMPLETED and not r.collided
    turn = r.certificates[0]
    assert turn.action is MotionAction.SENSING_TURN and turn.executed and turn.certified
    worst = gap - R0 - ETA  # the oracle: the least clearance the errors allow
    assert worst - 0.05 <= turn.min_clearance <= worst  # sound, and tight to 0.05 in
    kinds = [m.kind.value for m in r.motions]
    # start: sensing turn; leg 1: turn + drive away from the wall; leg 2: turn + drive back,
    # then the sensing turn at the start again
    expected = ["sensing_turn", "turn", "drive", "turn", "drive", "sensing_turn"]
    assert kinds == expected[:1 + 2 * legs + (legs == 2)]
    assert [m.waypoint for m in r.motions] == [1, 2, 2, 1, 1, 1][:len(kinds)]
    assert [m.leg for m in r.motions] == [1, 1, 1, 2, 2, 2][:len(kinds)]
    assert all(m.certificate is not None and m.certificate.certified for m in r.motions)
    n_commands = len(kinds) - kinds.count("turn")  # a turn and its drive are one command
    assert r.trajectory.shape[0] == 1 + n_commands  # one true pose per executed command
    s = summary_dict(r)
    assert [m["kind"] for m in s["motions"]] == kinds
    assert all(m["certificate"]["certified"] and m["certificate"]["min_clearance"] >= 0.0
               for m in s["motions"])


def test_executed_motions_survive_the_checkpoint_round_trip() -> None:
    world = _world(2.0)
    robot = SimulatedRobot(world, paper_sensor(), np.array([*START, 0.0]), MODEL, radius=RHO,
                           seed=7)
    loc = DeadReckoningLocalizer(BOUNDS, position_radius=R0, heading_halfwidth=0.001)
    cps = []
    r = PathTracker(robot, loc, np.array([START, [30.0, 14.0]]),
                    sensing_headings=np.array([math.pi / 2, np.nan]),
                    monitor=SafetyMonitor(BOUNDS), on_checkpoint=cps.append).run(2)
    back = [checkpoint_from_json(json.loads(json.dumps(checkpoint_to_json(cp)))) for cp in cps]
    assert tuple(m for cp in back for m in cp.motions) == r.motions
    assert len(r.motions) == 6
