"""The paper's workspace (section 5) has the character the paper states.

Area A: from path a (the straight corridor s → g) the laser sees only two obstacles, and only
edges parallel to the x axis; nothing of area B. Area B: obstacles of ≥ 3 orientations, and
from its interior at least two non-parallel edges are seen. s, g and the gaps admit the robot;
an x drift of 8 in at s or g makes the robot leave the surface; the corridor leaves 4 in of
lateral clearance mid-way (a y drift of 4.5 in there hits a bar).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from setfusion.world import (
    clearance,
    free_mask,
    load_paper_map,
    paper_sensor,
    swept_disk_collision,
    swept_free_mask,
)

ROBOT_RADIUS = 9.0  # Nomad-200: about 18 in across (paper section 5)
MIN_POINTS = 5  # returns on an edge for it to count as "seen" (a line can be fitted)


@pytest.fixture(scope="module")
def world():
    return load_paper_map()


@pytest.fixture(scope="module")
def sensor():
    return paper_sensor()


def _orientation_classes(world, segments: np.ndarray) -> np.ndarray:
    """Edge line directions modulo π, in degrees, of the given segment indices."""
    return np.degrees(np.mod(world.segments.normal_angle[segments] + math.pi / 2, math.pi))


def _seen(segment_row: np.ndarray) -> np.ndarray:
    segs, counts = np.unique(segment_row[segment_row >= 0], return_counts=True)
    return segs[counts >= MIN_POINTS]


def _path_a(world, n: int) -> np.ndarray:
    s, g = world.configurations["s"][:2], world.configurations["g"][:2]
    return s + np.linspace(0.0, 1.0, n)[:, None] * (g - s)


def test_layout_basics(world) -> None:
    assert world.boundary.bounds == (0.0, 0.0, 180.0, 120.0)
    assert not world.boundary_visible
    a, b = world.areas["A"], world.areas["B"]
    assert a.intersection(b).area == pytest.approx(0.0, abs=1e-9)
    assert a.union(b).symmetric_difference(world.boundary).area == pytest.approx(0.0, abs=1e-9)
    for key in ("s", "g"):
        q = world.configurations[key]
        assert q[2] == 0.0
        assert a.contains(shapely.Point(q[0], q[1]))
        assert free_mask(world, q[:2], ROBOT_RADIUS)[0]
    # area B holds obstacles with at least three distinct edge orientations
    in_b = [i for i, p in enumerate(world.obstacles) if b.contains(p)]
    assert len(in_b) >= 4
    orient = np.round(_orientation_classes(world, np.flatnonzero(np.isin(world.segments.owner,
                                                                         in_b))), 6)
    assert len(np.unique(np.mod(orient, 180.0))) >= 3


def test_path_a_sees_only_edges_parallel_to_x(world, sensor) -> None:
    """Dense poses along the corridor, many headings (not only whole beam steps)."""
    pts = _path_a(world, 147)  # every inch from s to g
    headings = np.linspace(-math.pi, math.pi, 13)[:-1] + 0.123
    poses = np.array([[x, y, h] for x, y in pts for h in headings])
    ranges, seg = sensor.ideal_scans(world, poses)
    hit = seg >= 0
    assert hit.sum(axis=1).min() >= 40  # the bars are always in view (49 returns at s, g)
    alpha = world.segments.normal_angle[seg[hit]]
    # every return lies on an edge whose normal is ±y, i.e. parallel to the x axis
    np.testing.assert_allclose(np.abs(np.sin(alpha)), 1.0, atol=1e-12)
    owners = {world.obstacle_names[o] for o in np.unique(world.segments.owner[seg[hit]])}
    assert owners == {"bottom_bar", "upper_bar"}  # only two obstacles, nothing of area B


def test_nothing_of_area_b_in_range_of_path_a(world, sensor) -> None:
    b_obstacles = shapely.union_all(
        [p for p in world.obstacles if world.areas["B"].contains(p)])
    line = shapely.LineString(_path_a(world, 2))
    assert line.distance(b_obstacles) > sensor.max_range + 10.0
    # and the bars' slanted ends (the upper bar's facing up and out, the bottom bar's
    # undercut) are back-facing from path a, with a margin of 5 in of x drift at s and g
    seg = world.segments
    bars = [world.obstacle_index("upper_bar"), world.obstacle_index("bottom_bar")]
    slanted = np.flatnonzero(
        np.isin(seg.owner, bars) & (np.abs(np.sin(seg.normal_angle)) < 1 - 1e-9))
    assert len(slanted) == 4
    s, g = world.configurations["s"][:2], world.configurations["g"][:2]
    wider = np.linspace(s - [5.0, 0.0], g + [5.0, 0.0], 60)
    for k in slanted:
        n = seg.normal[k]
        for p in wider:
            assert n @ (p - seg.p0[k]) < 0.0  # the path is behind the face


def test_area_b_interior_sees_two_non_parallel_edges(world, sensor) -> None:
    """Every point of area B with ≥ 11 in of clearance for the robot (centre clearance ≥ 20)."""
    xs, ys = np.meshgrid(np.arange(1.0, 180.0, 3.0), np.arange(37.0, 120.0, 3.0))
    pts = np.c_[xs.ravel(), ys.ravel()]
    inside = shapely.contains_xy(world.areas["B"], pts[:, 0], pts[:, 1])
    pts = pts[inside & (clearance(world, pts) >= 20.0)]
    assert len(pts) > 200
    _, seg = sensor.ideal_scans(world, np.c_[pts, np.full(len(pts), 0.3)])
    for i in range(len(pts)):
        ori = _orientation_classes(world, _seen(seg[i]))
        d = np.abs(ori[:, None] - ori[None, :])
        d = np.minimum(d, 180.0 - d)
        assert (d >= 20.0).any(), pts[i]


def test_reference_path_b_is_free_with_clearance_and_well_observed(world, sensor) -> None:
    s, g = world.configurations["s"][:2], world.configurations["g"][:2]
    # s → up the left gap → along the channel of area B → down the right gap → g
    way = np.array([s, [17.0, 47.0], [30.0, 71.0], [150.0, 71.0], [163.0, 47.0], g])
    assert swept_free_mask(world, way[:-1], way[1:], ROBOT_RADIUS).all()
    middle = np.linspace([30.0, 71.0], [150.0, 71.0], 60)
    assert clearance(world, middle).min() - ROBOT_RADIUS >= 15.0
    _, seg = sensor.ideal_scans(world, np.c_[middle, np.zeros(len(middle))])
    for i in range(len(middle)):
        ori = _orientation_classes(world, _seen(seg[i]))
        d = np.abs(ori[:, None] - ori[None, :])
        assert (np.minimum(d, 180.0 - d) >= 20.0).any(), middle[i]


def test_gaps_admit_the_robot(world) -> None:
    for x in (17.0, 163.0):  # straight up from s and from g into area B
        assert not swept_disk_collision(world, [x, 23.0], [x, 75.0], ROBOT_RADIUS).collided
    # each gap is at least 26 in wide at its narrowest (the upper bar's lower corners, y = 36)
    ub = world.obstacles[world.obstacle_index("upper_bar")]
    x0, _, x1, _ = ub.bounds
    assert x0 - 0.0 >= 26.0 and 180.0 - x1 >= 26.0


def test_path_a_is_the_corridor_with_tight_clearances(world) -> None:
    s, g = world.configurations["s"][:2], world.configurations["g"][:2]
    assert not swept_disk_collision(world, s, g, ROBOT_RADIUS).collided
    lateral = clearance(world, _path_a(world, 100)) - ROBOT_RADIUS
    # 4 in each side between the bars (y = 10 and y = 36), more in the bays at s and g
    assert lateral.min() == pytest.approx(4.0, abs=1e-9) and lateral.max() <= 10.0
    mid = _path_a(world, 7)[1:-1]  # x = 41 ... 139: both bars' x-parallel edges span it
    np.testing.assert_allclose(clearance(world, mid) - ROBOT_RADIUS, 4.0, atol=1e-9)
    # an x drift between 6 and 10 in at s or g makes the robot leave the surface
    for q, sign in ((s, -1.0), (g, 1.0)):
        assert free_mask(world, q + sign * np.array([6.0, 0.0]), ROBOT_RADIUS)[0]
        assert not free_mask(world, q + sign * np.array([8.5, 0.0]), ROBOT_RADIUS)[0]
    # and a lateral (y) drift of 4.5 in mid-corridor hits a bar, one of 3.5 in does not
    for dy in (4.5, -4.5):
        assert not free_mask(world, mid + [0.0, dy], ROBOT_RADIUS).any()
    for dy in (3.5, -3.5):
        assert free_mask(world, mid + [0.0, dy], ROBOT_RADIUS).all()
