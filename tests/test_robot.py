"""The simulated robot: exact motion without errors, bounded errors, collisions, seeding."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from odometry_oracle import displacement_bounds

from experiments.config import TrueErrorModel
from experiments.robot import ERROR_FIELDS, OdometryErrorModel, SimulatedRobot, SimulationError
from setfusion.errors import SetFusionError, ValidationError
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import WorldMap, load_paper_map
from setfusion.world.odometry import (
    MotionCommand,
    OdometryErrorBounds,
    within_bounds,
)

BOUNDS = OdometryErrorBounds(
    distance_scale=0.02, distance_noise=0.2, drift_per_inch=3e-4, turn_scale=0.01,
    turn_noise=0.005, heading_noise=0.003,
)


def _open_world() -> WorldMap:
    """A 400 x 400 in room with one square obstacle (collision tests)."""
    return WorldMap.from_dict(
        {
            "name": "room",
            "boundary": {"rectangle": [0, 0, 400, 400]},
            "boundary_visible": True,
            "obstacles": [{"name": "box", "rectangle": [200, 150, 260, 250]}],
            "configurations": {"s": [50, 200, 0]},
        }
    )


def _model(worst_fraction: float = 1.0) -> OdometryErrorModel:
    """Biases + noise whose worst case is ``worst_fraction`` of BOUNDS, per field."""
    declared = np.array([getattr(BOUNDS, f) for f in ERROR_FIELDS])
    bias = 0.4 * declared * worst_fraction
    bias[ERROR_FIELDS.index("distance_noise")] = 0.0
    noise = declared * worst_fraction - np.abs(bias)
    return OdometryErrorModel(bias * np.array([1, 1, -1, 1, 1, 1]), noise)


def test_zero_errors_execute_the_command_exactly():
    world = _open_world()
    robot = SimulatedRobot(world, paper_sensor(), np.array([50.0, 200.0, 0.3]), seed=1)
    cmd = MotionCommand(turn=0.4, distance=60.0)
    out = robot.move(cmd)
    # oracle: plane geometry of "turn in place, then drive straight"
    heading = 0.3 + 0.4
    expected = np.array([50 + 60 * math.cos(heading), 200 + 60 * math.sin(heading), heading])
    np.testing.assert_allclose(out.end, expected, atol=1e-12)
    np.testing.assert_allclose(out.odometer, expected, atol=1e-12)
    assert not out.collided


def test_bounded_errors_stay_within_the_declared_bounds():
    model = _model()
    assert model.within(BOUNDS)
    rng = np.random.default_rng(2)
    for k in range(2000):
        e = model.draw(rng, heading=rng.uniform(-math.pi, math.pi))
        assert within_bounds(e, BOUNDS), (k, e)


def test_true_displacement_lies_in_the_declared_displacement_bounds():
    # independent oracle: setfusion.world.odometry.displacement_bounds (the sound intervals the
    # estimator's maintenance relies on), evaluated on many seeded motions
    world = _open_world()
    for seed in range(200):
        robot = SimulatedRobot(world, paper_sensor(), np.array([100.0, 100.0, 0.0]), _model(),
                               seed=seed)
        rng = np.random.default_rng(seed)
        cmd = MotionCommand(turn=float(rng.uniform(-2.5, 2.5)),
                            distance=float(rng.uniform(1.0, 80.0)))
        out = robot.move(cmd)
        assert not out.collided
        db = displacement_bounds(cmd, BOUNDS)
        d = out.end[:2] - out.start[:2]
        assert db.distance.lo - 1e-9 <= float(np.hypot(*d)) <= db.distance.hi + 1e-9
        direction = math.atan2(d[1], d[0]) - out.start[2]
        dev = math.remainder(direction - db.chord_angle.center, 2 * math.pi)
        assert abs(dev) <= 0.5 * db.chord_angle.width + 1e-9
        turn = math.remainder(out.end[2] - out.start[2] - db.heading.center, 2 * math.pi)
        assert abs(turn) <= 0.5 * db.heading.width + 1e-9


def test_slope_bias_depends_on_the_drive_direction():
    cfg = TrueErrorModel.model_validate(
        {"systematic": {"slope_scale": 0.01, "slope_veer": 2e-4, "slope_direction": 0.5}}
    )
    model = OdometryErrorModel.from_config(cfg)
    rng = np.random.default_rng(0)
    for psi in (0.5, 0.5 + math.pi, 0.5 + math.pi / 2, -1.0):
        e = model.draw(rng, heading=psi)
        # ε_d = c·cos(ψ − φ), κ = k·sin(φ − ψ) (no random part here)
        assert e.distance_scale == pytest.approx(0.01 * math.cos(psi - 0.5), abs=1e-15)
        assert e.drift_per_inch == pytest.approx(2e-4 * math.sin(0.5 - psi), abs=1e-15)
    worst = model.worst_case()
    assert worst[ERROR_FIELDS.index("distance_scale")] == pytest.approx(0.01)
    assert worst[ERROR_FIELDS.index("drift_per_inch")] == pytest.approx(2e-4)


def test_collision_stops_the_robot_at_first_contact():
    world = _open_world()
    robot = SimulatedRobot(world, paper_sensor(), np.array([100.0, 200.0, 0.0]), radius=9.0,
                           seed=0)
    out = robot.move(MotionCommand(turn=0.0, distance=200.0))  # straight into the box at x=200
    assert out.collided and robot.stopped
    # oracle: shapely distance from the stopping centre to the obstacle equals the radius
    stop = shapely.Point(*out.end[:2])
    assert stop.distance(world.obstacles[0]) == pytest.approx(9.0, abs=1e-6)
    assert out.end[0] == pytest.approx(191.0, abs=1e-6)
    assert out.collision.fraction == pytest.approx(91.0 / 200.0, abs=1e-6)
    # the odometer registered the distance actually driven
    assert out.odometer[0] == pytest.approx(191.0, abs=1e-6)
    with pytest.raises(SimulationError, match="expected a robot that has not collided"):
        robot.move(MotionCommand(turn=0.0, distance=1.0))
    assert issubclass(SimulationError, SetFusionError) and issubclass(SimulationError, RuntimeError)


def test_an_arc_that_clips_an_obstacle_only_off_its_chord_is_detected():
    # a strong heading drift bends the drive; the straight chord from start to end misses the
    # box, the true arc does not (oracle: shapely buffer of a densely sampled arc)
    world = _open_world()
    kappa, s = 0.01, 150.0  # rad/in, left-turning arc of length s
    # heading −κs/2 makes the chord horizontal (y = 269, 19 in above the box's top edge)
    # while the arc sags (1 − cos(κs/2))/κ = 26.8 in below it, into the box
    start = np.array([230.0 - math.sin(0.5 * kappa * s) / kappa, 269.0, -0.5 * kappa * s])
    errors = _errors(drift=kappa)
    robot = SimulatedRobot(world, paper_sensor(), start, radius=9.0, seed=0)
    t = np.linspace(0.0, s, 3001)
    psi = start[2] + kappa * t  # heading along the arc
    arc = np.stack([start[0] + (np.sin(psi) - np.sin(start[2])) / kappa,
                    start[1] - (np.cos(psi) - np.cos(start[2])) / kappa], axis=1)
    chord = shapely.LineString([arc[0], arc[-1]]).buffer(9.0)
    assert not chord.intersects(world.obstacles[0])
    assert shapely.LineString(arc).buffer(9.0).intersects(world.obstacles[0])
    out = robot.execute(MotionCommand(turn=0.0, distance=s), errors)
    assert out.collided
    assert shapely.Point(*out.end[:2]).distance(world.obstacles[0]) == pytest.approx(9.0, abs=0.05)


def _errors(drift: float):
    from setfusion.world.odometry import MotionErrors

    return MotionErrors(drift_per_inch=drift)


def test_leaving_the_boundary_is_a_collision():
    world = load_paper_map()
    robot = SimulatedRobot(world, paper_sensor(), world.configurations["g"], seed=0)
    out = robot.move(MotionCommand(turn=0.0, distance=30.0))  # g is 17 in from the right edge
    assert out.collided
    assert out.end[0] == pytest.approx(180.0 - 9.0, abs=1e-6)


def test_seeded_streams_are_reproducible_and_independent():
    world = load_paper_map()
    pose = world.configurations["s"]
    cmd = MotionCommand(turn=0.0, distance=20.0)
    a = SimulatedRobot(world, paper_sensor(), pose, _model(0.5), seed=5)
    b = SimulatedRobot(world, paper_sensor(), pose, _model(0.5), seed=5)
    c = SimulatedRobot(world, paper_sensor(), pose, _model(0.5), seed=5)
    b.scan()  # taking a scan must not change the motion noise
    for _ in range(3):
        ea, eb, ec = a.move(cmd).errors, b.move(cmd).errors, c.move(cmd).errors
        assert ea == eb == ec
    np.testing.assert_array_equal(a.scan().ranges, c.scan().ranges)
    d = SimulatedRobot(world, paper_sensor(), pose, _model(0.5), seed=6)
    assert d.move(cmd).errors != SimulatedRobot(world, paper_sensor(), pose, _model(0.5),
                                                seed=5).move(cmd).errors


def test_drives_draw_heading_histories_within_the_model():
    """Each drive's heading history lies in the model's box; the six errors are unchanged."""
    world = _open_world()
    model = _model()
    i = ERROR_FIELDS.index("heading_noise")
    lo, hi = model.bias[i] - model.noise[i], model.bias[i] + model.noise[i]
    robot = SimulatedRobot(world, paper_sensor(), np.array([100.0, 100.0, 0.0]), model, seed=3)
    # the motion stream is the first child of the seed, as before the histories existed
    former = np.random.default_rng(np.random.SeedSequence(3).spawn(2)[0])
    switches = []
    for _ in range(50):
        cmd = MotionCommand(turn=0.1, distance=2.0)
        out = robot.move(cmd)
        e = out.errors
        ref = model.draw(former, float(out.start[2] + cmd.turn))
        assert all(getattr(e, f) == getattr(ref, f) for f in ERROR_FIELDS)
        (f0, early), (f1, late) = e.drive_heading
        assert f0 == 0.0 and 0.0 <= f1 <= 1.0 and late == e.heading_noise
        assert lo <= early <= hi and within_bounds(e, BOUNDS)
        switches.append(f1)
    assert min(switches) < 0.2 and max(switches) > 0.8  # anywhere along the drive
    assert "drive_rng" in robot.state()


def test_a_heading_history_that_turns_into_an_obstacle_midway_is_detected():
    """No error for half the drive, then the heading error toward the box: contact on arc 2.

    Oracle: the path integrated here (two straight pieces) sampled every 1e-3 in and shapely's
    distance to the box; the contact is the first sample within the radius.
    """
    from setfusion.world.odometry import MotionErrors

    world = _open_world()
    box = world.obstacles[0]  # [200, 260] × [150, 250]
    start = np.array([150.0, 262.0, 0.0])  # 12 in above the box's top edge: free going straight
    h = -0.1  # toward the box, from half of the 100 in drive on
    errors = MotionErrors(heading_noise=h, drive_heading=((0.5, h),))
    free = SimulatedRobot(world, paper_sensor(), start, radius=9.0, seed=0)
    assert not free.execute(MotionCommand(0.0, 100.0), MotionErrors(heading_noise=h)).collided
    robot = SimulatedRobot(world, paper_sensor(), start, radius=9.0, seed=0)
    out = robot.execute(MotionCommand(0.0, 100.0), errors)
    sig = np.arange(0.0, 100.0, 1e-3)
    mid = start[:2] + [50.0, 0.0]
    pts = np.where((sig < 50.0)[:, None], start[:2] + np.outer(sig, [1.0, 0.0]),
                   mid + np.outer(sig - 50.0, [math.cos(h), math.sin(h)]))
    dist = shapely.distance(box, shapely.points(pts))
    first = int(np.argmax(dist <= 9.0))
    assert out.collided and first > 50_000  # on the second arc
    assert out.collision.fraction == pytest.approx(sig[first] / 100.0, abs=2e-5)
    assert shapely.Point(*out.end[:2]).distance(box) == pytest.approx(9.0, abs=1e-6)
    assert out.end[2] == pytest.approx(h)


def test_bad_inputs_are_named():
    with pytest.raises(ValidationError, match="noise"):
        OdometryErrorModel(np.zeros(6), -np.ones(6))
    with pytest.raises(ValidationError, match="pose"):
        SimulatedRobot(load_paper_map(), paper_sensor(), np.array([1.0, 2.0]))
    with pytest.raises(ValidationError, match="radius"):
        SimulatedRobot(load_paper_map(), paper_sensor(), np.zeros(3), radius=-1.0)
