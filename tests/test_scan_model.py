"""The real scan model: explicit bearings, a mounting offset, invalid beams, no ground truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from shapely.geometry import Point

from setfusion.errors import ShapeError, ValidationError
from setfusion.world import LaserSensor, Scan, cast_scan, compose_pose, load_paper_map

CARMEN_180 = np.radians(-90.0 + np.arange(180))  # the shared CARMEN logs' layout


def test_a_real_scan_needs_no_truth_and_classifies_its_readings() -> None:
    angles = np.linspace(-1.0, 1.0, 8)
    readings = np.array([10.0, np.nan, np.inf, 80.0, 81.5, 0.0, 0.4, 79.99])
    s = Scan.from_readings(angles, readings, min_range=0.5, max_range=80.0)
    assert s.true_segment is None
    # finite, > 0, >= min_range, < max_range: only 10 and 79.99 return
    np.testing.assert_array_equal(s.valid, [True, False, False, False, False, False, False,
                                            True])
    assert np.isinf(s.ranges[~s.valid]).all()
    np.testing.assert_array_equal(s.ranges[s.valid], [10.0, 79.99])
    assert (s.min_range, s.max_range) == (0.5, 80.0) and s.n_valid == 2
    assert not s.ranges.flags.writeable


def test_the_positional_constructor_keeps_working_and_nan_means_no_return() -> None:
    angles = np.linspace(-1.0, 1.0, 4)
    s = Scan(angles, np.array([1.0, np.nan, 2.0, np.inf]),
             np.array([True, False, True, False]), np.array([3, -1, 0, -1]))
    np.testing.assert_array_equal(s.true_segment, [3, -1, 0, -1])
    assert np.isinf(s.ranges[1]) and s.mount == (0.0, 0.0, 0.0) and s.max_range == math.inf
    with pytest.raises(ValidationError, match="ranges"):
        Scan(angles, np.array([1.0, np.nan, 2.0, 3.0]), np.ones(4, dtype=bool))


def test_mounted_points_are_the_beams_in_the_robot_frame() -> None:
    angles = np.radians([-30.0, 0.0, 45.0])
    mount = (12.0, -3.0, 0.25)
    s = Scan.from_readings(angles, [5.0, 7.0, 9.0], mount=mount)
    # each point is the laser pose composed with the beam's own offset (ρ, 0) turned by β
    local = np.stack([[5.0, 7.0, 9.0], np.zeros(3), angles], axis=1)
    laser_frame = np.stack([local[:, 0] * np.cos(angles), local[:, 0] * np.sin(angles),
                            np.zeros(3)], axis=1)
    expect = compose_pose(np.array(mount), laser_frame)[:, :2]
    np.testing.assert_allclose(s.points(), expect, atol=1e-12)
    plain = Scan.from_readings(angles, [5.0, 7.0, 9.0])
    np.testing.assert_allclose(np.hypot(*plain.points().T), [5.0, 7.0, 9.0], atol=1e-12)


def test_uniform_bearings_give_the_carmen_layout_and_a_full_circle() -> None:
    s = LaserSensor.uniform(math.radians(-90.0), math.radians(1.0), 180, max_range=3000.0)
    np.testing.assert_allclose(s.beam_angles, CARMEN_180, atol=1e-12)
    assert s.n_beams == 180 and s.fov == pytest.approx(math.radians(179.0))
    assert s.beam_step == pytest.approx(math.radians(1.0))
    full = LaserSensor.uniform(0.0, 2 * math.pi / 72, 72)
    assert full.fov == 2 * math.pi and full.beam_angles[0] == 0.0
    listed = LaserSensor(bearings=(-0.5, -0.1, 0.0, 0.7))  # any list
    np.testing.assert_array_equal(listed.beam_angles, [-0.5, -0.1, 0.0, 0.7])
    assert listed.n_beams == 4 and listed.fov == pytest.approx(1.2)
    # the symmetric spread is still the default layout, unchanged
    np.testing.assert_allclose(LaserSensor(n_beams=5, fov=math.pi).beam_angles,
                               np.linspace(-math.pi / 2, math.pi / 2, 5), atol=0)


def test_a_mounted_sensor_scans_from_the_laser_pose() -> None:
    w = load_paper_map()
    mount = (6.0, 2.0, math.radians(10.0))
    s = LaserSensor.uniform(math.radians(-90.0), math.radians(1.0), 180, max_range=60.0,
                            mount=mount)
    pose = np.array([60.0, 23.0, 0.4])
    scan = s.ideal_scan(w, pose)
    laser = compose_pose(pose, np.array(mount))
    r, seg = cast_scan(w, laser, CARMEN_180, 60.0)  # the caster from the laser pose itself
    np.testing.assert_array_equal(scan.ranges, r)
    np.testing.assert_array_equal(scan.true_segment, seg)
    assert scan.mount == mount and scan.max_range == 60.0
    # the robot-frame points, carried to the world by the robot pose, lie on the map's walls
    pts = scan.points()
    world = compose_pose(pose, np.column_stack([pts, np.zeros(len(pts))]))[:, :2]
    walls = w.boundary.exterior.union(w.obstacle_union.boundary)
    assert max(walls.distance(Point(p)) for p in world) < 1e-9
    batch, _ = s.ideal_scans(w, pose[None, :])
    np.testing.assert_array_equal(batch[0], r)
    noisy = s.measure(w, pose, np.random.default_rng(0))  # zero errors: the ideal scan
    np.testing.assert_array_equal(noisy.ranges, r)


def test_min_range_drops_short_returns() -> None:
    w = load_paper_map()
    pose = np.array([60.0, 23.0, 0.4])
    far = LaserSensor(n_beams=90, max_range=60.0)
    near = LaserSensor(n_beams=90, max_range=60.0, min_range=15.0)
    a, b = far.ideal_scan(w, pose), near.ideal_scan(w, pose)
    short = a.valid & (a.ranges < 15.0)
    assert short.any()
    np.testing.assert_array_equal(b.valid, a.valid & ~short)
    assert (b.true_segment[short] == -1).all() and np.isinf(b.ranges[short]).all()
    r, seg = near.ideal_scans(w, pose[None, :])
    np.testing.assert_array_equal(r[0], b.ranges)
    assert not near.measure(w, pose, np.random.default_rng(1)).valid[short].any()


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: LaserSensor(bearings=(0.1,)), ShapeError, "bearings: expected at least 2"),
        (lambda: LaserSensor(bearings=(0.0, 7.0)), ValidationError,
         "bearings: expected distinct bearings spanning less than 2π"),
        (lambda: LaserSensor(bearings=(0.0, math.nan)), ValidationError, "bearings"),
        (lambda: LaserSensor(n_beams=3, bearings=(0.0, 0.1)), ValidationError,
         r"n_beams: derived from bearings \(2\), found 3"),
        (lambda: dataclasses.replace(LaserSensor.uniform(0.0, 0.1, 10), n_beams=5),
         ValidationError, r"n_beams: derived from bearings \(10\)"),
        (lambda: LaserSensor.uniform(0.0, 0.0, 10), ValidationError, "angle_increment"),
        (lambda: LaserSensor(min_range=70.0), ValidationError,
         r"min_range: expected a number in \[0, max_range"),
        (lambda: LaserSensor(mount=(0.0, 1.0)), ShapeError, r"mount: expected shape \(3,\)"),
        (lambda: Scan.from_readings([0.0, 1.0], [1.0, 2.0], min_range=3.0, max_range=2.0),
         ValidationError, "min_range, max_range: expected 0 <= min_range < max_range"),
        (lambda: Scan.from_readings([0.0, 1.0], ["a", "b"]), ValidationError,
         "readings: expected a real numeric array"),
    ],
)
def test_bad_layouts_and_scans_name_the_argument(call, error, pattern) -> None:
    with pytest.raises(error, match=pattern):
        call()
