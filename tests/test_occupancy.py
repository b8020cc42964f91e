"""Occupancy grids from scans at known poses: ray carving, splits, the ROS map round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from setfusion.errors import ValidationError
from setfusion.world import LaserSensor, WorldMap, compose_pose
from setfusion.world.laser import Scan
from setfusion.world.occupancy import FREE, OCCUPIED, UNKNOWN, build_occupancy, split_indices
from setfusion.world.rosmap import INCHES_PER_METRE, load_ros_map, read_occupancy

K = INCHES_PER_METRE
CELL_M = 0.05
CELL = CELL_M * K  # inches


def _room() -> WorldMap:
    """A 6 m x 4 m room (inches) with a pillar and a box, its walls off the cell lattice."""
    o = 0.37  # no wall on a cell edge, where a hit's cell would be a matter of rounding
    boundary = Polygon([(o, o), (236 + o, o), (236 + o, 157 + o), (o, 157 + o)])
    pillar = Polygon([(80.3, 60.3), (100.3, 60.3), (100.3, 80.3), (80.3, 80.3)])
    box = Polygon([(160.3, 100.3), (190.3, 100.3), (190.3, 120.3), (160.3, 120.3)])
    return WorldMap(boundary, [pillar, box], name="room")


def _survey(n: int = 60, seed: int = 0):
    """Ideal scans of the room from poses spread over its free space (CARMEN layout, mounted)."""
    world = _room()
    sensor = LaserSensor.uniform(math.radians(-90.0), math.radians(1.0), 180, max_range=400.0,
                                 mount=(8.0, 1.5, math.radians(1.0)))
    rng = np.random.default_rng(seed)
    poses, scans = [], []
    while len(poses) < n:
        q = np.array([rng.uniform(15, 221), rng.uniform(15, 142), rng.uniform(-math.pi, math.pi)])
        if any(o.buffer(12.0).contains(Point(q[0], q[1])) for o in world.obstacles):
            continue
        poses.append(q)
        scans.append(sensor.ideal_scan(world, q))
    return world, scans, np.array(poses)


def _hit_points(scans, poses):
    pts = []
    for s, p in zip(scans, poses, strict=True):
        local = s.points()
        pts.append(compose_pose(p, np.column_stack([local, np.zeros(len(local))]))[:, :2])
    return np.concatenate(pts)


def test_the_written_map_reads_back_and_its_walls_are_where_the_scans_hit(tmp_path) -> None:
    world, scans, poses = _survey()
    grid = build_occupancy(scans, poses, resolution_m=CELL_M)
    assert grid.scans_used == len(scans) and grid.resolution == CELL_M
    yaml_path = grid.write_ros_map(tmp_path / "out")
    assert yaml_path == tmp_path / "out" / "map.yaml"
    img = grid.trinary()
    assert set(np.unique(img)) == {OCCUPIED, FREE, UNKNOWN}
    occ = read_occupancy(yaml_path)  # the toolkit's own ROS import
    np.testing.assert_array_equal(occ.free, img == FREE)
    assert occ.resolution == CELL_M and occ.origin == (*grid.origin, 0.0)
    # every hit lies in an occupied cell of the written image (image rows from the top)
    hits = _hit_points(scans, poses) / K  # metres
    col = np.floor((hits[:, 0] - grid.origin[0]) / CELL_M).astype(int)
    row = img.shape[0] - 1 - np.floor((hits[:, 1] - grid.origin[1]) / CELL_M).astype(int)
    on = img[row, col]
    assert not np.any(on == UNKNOWN)  # a hit's cell was reached
    assert np.mean(on == OCCUPIED) > 0.99  # and it is a wall's (grazing misses rarely win)
    # the imported polygon map's walls run along the hits: a hit is inside its cell (1 cell from
    # the free cells' edge), which the import traces with corners cut by half a cell and
    # simplifies by half a cell (setfusion.world.rosmap): within 2 cells of every hit ...
    imported = load_ros_map(yaml_path)
    edges = imported.boundary.exterior.union(imported.obstacle_union.boundary)
    d_hits = np.array([edges.distance(Point(p)) for p in hits * K])
    assert d_hits.max() <= 2.0 * CELL and np.median(d_hits) <= 1.1 * CELL
    # ... and every imported vertex lies within 2 cells of the room's true walls
    true_walls = world.boundary.exterior.union(world.obstacle_union.boundary)
    verts = np.concatenate([np.asarray(imported.boundary.exterior.coords)]
                           + [np.asarray(o.exterior.coords) for o in imported.obstacles])
    d_verts = np.array([true_walls.distance(Point(v)) for v in verts])
    assert d_verts.max() <= 2.0 * CELL
    assert len(imported.obstacles) == 2  # the pillar and the box


def test_each_beam_misses_the_cells_of_its_digital_line_and_hits_its_end() -> None:
    angles = np.array([0.3, 1.9, -2.6, math.pi])
    ranges = np.array([55.0, 31.0, 80.0, 12.5])
    scan = Scan.from_readings(angles, ranges)
    pose = np.array([3.3, -7.1, 0.4])
    for b in range(4):
        one = Scan.from_readings(angles[b:b + 1], ranges[b:b + 1])
        g = build_occupancy([one], pose[None, :], resolution_m=CELL_M)
        img_rows = g.hits.shape[0]
        start = pose[:2] / K
        end = (pose[:2] + ranges[b] * np.array([math.cos(pose[2] + angles[b]),
                                                math.sin(pose[2] + angles[b])])) / K
        c0, c1 = (np.floor((np.asarray(p) - g.origin) / CELL_M).astype(int) for p in (start, end))
        assert g.hits.sum() == 1
        r, c = np.argwhere(g.hits == 1)[0]
        assert (c, img_rows - 1 - r) == tuple(c1)
        n = int(np.max(np.abs(c1 - c0)))
        assert g.misses.sum() == n and g.misses.max() == 1  # one cell per step, none twice
        assert g.misses[r, c] == 0  # the end cell is not a miss
        # each miss cell is on the line between the end cells' centres (half a cell across), so
        # within half a cell more of the segment itself, whose ends are inside those cells
        for r, c in np.argwhere(g.misses == 1):
            centre = (np.array([c, img_rows - 1 - r]) + 0.5) * CELL_M + g.origin
            t = np.clip(np.dot(centre - start, end - start) / np.dot(end - start, end - start),
                        0, 1)
            gap = np.hypot(*(centre - (start + t * (end - start))))
            assert gap <= (0.5 + 0.5 * math.sqrt(2)) * CELL_M + 1e-12
    assert build_occupancy([scan], pose[None, :]).hits.sum() == 4


def test_no_return_beams_carve_up_to_the_cap_and_hit_nothing() -> None:
    angles = np.radians(np.arange(0.0, 360.0, 10.0))
    scan = Scan.from_readings(angles, np.full(angles.shape, np.nan))
    g = build_occupancy([scan], np.zeros((1, 3)), resolution_m=CELL_M, no_return_free_m=1.0)
    assert g.hits.sum() == 0 and g.misses.sum() > 0
    r, c = np.nonzero(g.misses)
    centres = np.column_stack([c + 0.5, g.hits.shape[0] - 1 - r + 0.5]) * CELL_M + g.origin
    dist = np.hypot(centres[:, 0], centres[:, 1])
    assert dist.max() <= 1.0 + CELL_M and dist.max() > 1.0 - 2 * CELL_M
    assert set(np.unique(g.trinary())) == {FREE, UNKNOWN}
    none = build_occupancy([scan], np.zeros((1, 3)), no_return_free_m=0.0)
    assert none.misses.sum() == 0


def test_splits_partition_the_scans_and_their_counts() -> None:
    _, scans, poses = _survey(21, seed=3)
    np.testing.assert_array_equal(split_indices(5, "even"), [0, 2, 4])
    np.testing.assert_array_equal(split_indices(5, "odd"), [1, 3])
    grids = {s: build_occupancy(scans, poses, split=s) for s in ("even", "odd", "all")}
    assert [grids[s].scans_used for s in ("even", "odd", "all")] == [11, 10, 21]
    for counts in ("hits", "misses"):  # the cells lie on one lattice: the counts add up
        total = sum(int(getattr(grids[s], counts).sum()) for s in ("even", "odd"))
        assert total == int(getattr(grids["all"], counts).sum())
    only_even = build_occupancy(scans[::2], poses[::2])
    np.testing.assert_array_equal(only_even.hits, grids["even"].hits)
    poses_missing = poses.copy()
    poses_missing[0] = np.nan  # a scan without a pose is not used
    assert build_occupancy(scans, poses_missing, split="even").scans_used == 10


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"split": "first"}, "split: expected 'even', 'odd' or 'all'"),
        ({"resolution_m": 0.0}, "resolution_m: expected a number > 0"),
        ({"resolution_m": 1e-4}, "resolution_m: the scans span .* use a coarser resolution"),
        ({"no_return_free_m": -1.0}, "no_return_free_m: expected a number >= 0"),
    ],
)
def test_bad_arguments_name_themselves(kwargs, pattern) -> None:
    _, scans, poses = _survey(2)
    with pytest.raises(ValidationError, match=pattern):
        build_occupancy(scans, poses, **kwargs)


def test_bad_poses_are_refused() -> None:
    _, scans, poses = _survey(2)
    with pytest.raises(ValidationError, match=r"poses: expected shape \(2, 3\)"):
        build_occupancy(scans, poses[:1])
    with pytest.raises(ValidationError, match="expected at least one scan with a pose"):
        build_occupancy(scans, np.full((2, 3), np.nan))
    with pytest.raises(ValidationError, match="occupied_ratio"):
        build_occupancy(scans, poses).trinary(occupied_ratio=0.0)
