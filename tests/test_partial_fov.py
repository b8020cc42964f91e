"""Partial field-of-view lasers (180°, 270°): sensor, planner heading rule, tracker."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from experiments.localizers import DeadReckoningLocalizer
from experiments.robot import OdometryErrorModel, SimulatedRobot
from experiments.tracker import PathTracker
from planning.graph import sensing_headings
from planning.suf import GridSpec, compute_suf_field
from setfusion.sets import wrap_angle
from setfusion.world.laser import LaserSensor
from setfusion.world.maps import load_paper_map
from setfusion.world.odometry import OdometryErrorBounds

AREA_B = [[30.0, 62.0], [60.0, 72.0], [92.0, 72.0], [124.0, 72.0], [150.0, 62.0]]
FOVS = [math.pi, 1.5 * math.pi]  # 180° and 270°


def _sensor(fov: float, n_beams: int = 181) -> LaserSensor:
    return LaserSensor(n_beams=n_beams, fov=fov, max_range=200.0, range_error=0.2,
                       bearing_error=0.002)


@pytest.mark.parametrize("fov", FOVS)
def test_partial_scan_sees_only_its_cone_and_matches_shapely(fov):
    world = load_paper_map()
    sensor = _sensor(fov, 31)
    pose = np.array([90.0, 72.0, 0.7])
    scan = sensor.ideal_scan(world, pose)
    assert scan.angles.min() == pytest.approx(-fov / 2) and scan.angles.max() == pytest.approx(
        fov / 2)
    rings = [o.exterior for o in world.obstacles]
    if world.boundary_visible:
        rings.append(world.boundary.exterior)
    walls = shapely.union_all(rings)  # what the laser can see
    for b, r, ok in zip(scan.angles, scan.ranges, scan.valid, strict=True):
        a = pose[2] + b  # world bearing of the beam
        far = pose[:2] + 400.0 * np.array([math.cos(a), math.sin(a)])
        hit = shapely.LineString([pose[:2], far]).intersection(walls)
        d = shapely.Point(pose[:2]).distance(hit)  # nearest wall along the ray (oracle)
        assert ok == (d <= sensor.max_range)
        if ok:
            assert r == pytest.approx(d, abs=1e-9)


@pytest.fixture(scope="module")
def half_field(tmp_path_factory):
    from planning.cache import FieldCache

    world = load_paper_map()
    cache = FieldCache(tmp_path_factory.mktemp("fov-field"))
    return compute_suf_field(world, _sensor(math.pi, 61), GridSpec(dx=10.0, dy=10.0,
                             dtheta_deg=45.0), cache=cache, progress=False, robot_radius=9.0)


def test_heading_matters_and_sensing_headings_pick_the_minimum(half_field):
    f = half_field
    free = f.free
    spread = f.values[free].max(axis=-1) - f.values[free].min(axis=-1)
    assert (spread > 0).mean() > 0.5  # a 180° laser: the field depends on θ in most cells
    ii, jj = np.nonzero(free)
    pts = np.column_stack([f.xs[ii], f.ys[jj]])
    th = sensing_headings(f, pts)
    for n, (i, j) in enumerate(zip(ii, jj, strict=True)):
        k = int(np.flatnonzero(np.isclose(f.thetas, th[n]))[0])
        # brute force over θ: the chosen heading attains the minimum the planner uses
        assert f.values[i, j, k] == np.min(f.values[i, j])
        assert f.values[i, j, k] == f.min_over_theta()[i, j]


@pytest.mark.parametrize("fov", FOVS)
def test_tracker_turns_to_the_sensing_heading_before_each_scan(fov):
    world = load_paper_map()
    wp = np.array(AREA_B)
    heads = np.array([0.3, -1.0, 2.0, 3.0, -2.5])
    robot = SimulatedRobot(world, _sensor(fov), np.array([*wp[0], 0.0]),
                           OdometryErrorModel.zero(), seed=0)
    tracker = PathTracker(robot, DeadReckoningLocalizer(OdometryErrorBounds.zero()), wp,
                          sensing_headings=heads)
    result = tracker.run(3)
    assert result.status == "completed" and len(result.records) == 1 + 3 * 4
    for r in result.records:
        k = r.waypoint - 1
        assert abs(float(wrap_angle(r.true_pose[2] - heads[k]))) < 1e-9
        assert r.drift < 1e-9
    # without the rule the robot scans at its arrival heading, which differs per direction
    robot2 = SimulatedRobot(world, _sensor(fov), np.array([*wp[0], 0.0]),
                            OdometryErrorModel.zero(), seed=0)
    plain = PathTracker(robot2, DeadReckoningLocalizer(OdometryErrorBounds.zero()), wp).run(2)
    at_3 = [r.true_pose[2] for r in plain.records if r.waypoint == 3]
    assert abs(float(wrap_angle(at_3[0] - at_3[1]))) > 3.0  # opposite directions
