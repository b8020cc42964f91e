"""Line maps from occupancy grids: known polygons rasterized, rebuilt, and checked cell by cell.

The oracle is independent of :mod:`setfusion.world.linemap`: the raster's boundary is found
here from the cells themselves (every edge between a free cell of the kept region and a
non-free cell), sampled densely with points on the cell corners, and its distance to the map's
walls is taken by shapely's exact point-to-line distance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, MultiLineString, Point, Polygon

from setfusion.errors import ConfigError, ValidationError
from setfusion.world.linemap import (
    SAMPLE_SPACING_CELLS,
    free_region,
    grid_line_map,
    hausdorff_bound,
)
from setfusion.world.rosmap import INCHES_PER_METRE, OccupancyGrid

RES = 0.05  # m per cell
CELL = RES * INCHES_PER_METRE  # inches per cell


def _grid(boundary: Polygon, obstacles: list[Polygon], shape: tuple[int, int]) -> OccupancyGrid:
    """Free = cell centre inside ``boundary`` and outside every obstacle (cell units)."""
    h, w = shape
    rows, cols = np.mgrid[0:h, 0:w]
    x, y = cols + 0.5, h - rows - 0.5  # image row 0 is the top
    pts = shapely.points(x.ravel(), y.ravel())
    free = shapely.contains(boundary, pts)
    for o in obstacles:
        free &= ~shapely.intersects(o, pts)
    return OccupancyGrid(free.reshape(h, w), RES, (0.0, 0.0, 0.0))


def _walls(world) -> MultiLineString:
    rings = [world.boundary.exterior, *(o.exterior for o in world.obstacles)]
    return MultiLineString([LineString(r.coords) for r in rings])


def _boundary_edge_points(free: np.ndarray, keep: np.ndarray, n: int = 8) -> np.ndarray:
    """Points (inches) on every cell edge between a kept free cell and a non-free cell.

    ``n + 1`` points per edge, its two corners among them.
    """
    h, w = free.shape
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = keep
    other = np.ones((h + 2, w + 2), dtype=bool)
    other[1:-1, 1:-1] = ~free
    t = np.linspace(0.0, 1.0, n + 1)
    out = []
    for r, c in np.argwhere(pad):
        x0, y1 = c - 1, h - (r - 1)  # the cell's left x and top y (cell units)
        y0 = y1 - 1
        if other[r - 1, c]:  # above: the top edge
            out.append(np.stack([x0 + t, np.full_like(t, y1)], axis=1))
        if other[r + 1, c]:
            out.append(np.stack([x0 + t, np.full_like(t, y0)], axis=1))
        if other[r, c - 1]:
            out.append(np.stack([np.full_like(t, x0), y0 + t], axis=1))
        if other[r, c + 1]:
            out.append(np.stack([np.full_like(t, x0 + 1), y0 + t], axis=1))
    return np.concatenate(out) * CELL


def _kept_cells(grid: OccupancyGrid, region: Polygon) -> np.ndarray:
    h, w = grid.free.shape
    rows, cols = np.mgrid[0:h, 0:w]
    pts = shapely.points((cols + 0.5).ravel(), (h - rows - 0.5).ravel())
    return grid.free & shapely.contains(region, pts).reshape(h, w)


def _check_error(grid: OccupancyGrid, tolerance: float, min_hole_area: float = 0.0):
    lm = grid_line_map(grid, tolerance=tolerance, min_hole_area=min_hole_area)
    region = free_region(grid.free)
    # the oracle: the kept cells' edges against non-free cells, minus the dropped holes' cells
    filled = Polygon(region.exterior, [r for r in region.interiors
                                      if Polygon(r).area >= min_hole_area])
    keep = _kept_cells(grid, region)
    pts = _boundary_edge_points(grid.free, keep)
    on_kept = shapely.distance(filled.boundary, shapely.points(pts / CELL)) <= 1e-9
    d = shapely.distance(_walls(lm.world), shapely.points(pts[on_kept]))
    # (a) every boundary cell-edge point within H (hence ε − 1 cell) of the walls
    assert float(d.max()) <= lm.raster_error + 1e-9
    assert lm.error == pytest.approx(lm.raster_error + CELL)
    # a point anywhere in a non-free cell sharing such an edge: within one more cell
    assert lm.raster_error + CELL <= lm.error + 1e-9
    # (b) the a-priori bound: tolerance + 1 cell + the sampling slack
    assert lm.error <= (tolerance + 1.0 + SAMPLE_SPACING_CELLS / 2) * CELL + 1e-9
    assert lm.error <= lm.a_priori_error + 1e-9
    return lm, d


def test_rectangle_is_four_walls_and_exact():
    grid = _grid(Polygon([(3, 3), (83, 3), (83, 43), (3, 43)]), [], (48, 88))
    lm, d = _check_error(grid, tolerance=2.0)
    assert lm.segments == 4  # (c) each straight wall one segment
    assert float(d.max()) <= 1e-9  # axis-aligned walls on cell edges: recovered exactly
    assert lm.raster_error <= SAMPLE_SPACING_CELLS / 2 * CELL + 1e-9


def test_l_shaped_room():
    room = Polygon([(2, 2), (70, 2), (70, 30), (35, 30), (35, 60), (2, 60)])
    lm, _ = _check_error(_grid(room, [], (64, 74)), tolerance=1.5)
    assert lm.segments == 6


def test_room_with_a_pillar_and_clutter_dropped():
    room = Polygon([(2, 2), (90, 2), (90, 60), (2, 60)])
    c, s = math.cos(0.4), math.sin(0.4)
    pillar = Polygon([(45 + 6 * (a * c - b * s), 30 + 6 * (a * s + b * c))
                      for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]])  # tilted 12 × 12
    chair = Point(20.5, 45.5).buffer(1.2)  # a few cells
    grid = _grid(room, [pillar, chair], (64, 94))
    keep_all, _ = _check_error(grid, tolerance=1.0, min_hole_area=0.0)
    assert len(keep_all.world.obstacles) == 2 and not keep_all.dropped_holes
    lm, _ = _check_error(grid, tolerance=1.0, min_hole_area=20.0)
    assert len(lm.world.obstacles) == 1 and len(lm.dropped_holes) == 1
    assert lm.dropped_holes[0].distance(Point(20.5 * CELL, 45.5 * CELL)) <= 2 * CELL
    # the kept pillar: few edges, not its staircase of cell edges
    assert len(lm.world.obstacles[0].exterior.coords) - 1 <= 8


def test_long_slanted_wall_is_one_segment():
    # a room whose bottom wall rises 9 cells over 150: a staircase of cell edges in the raster
    room = Polygon([(2, 2), (152, 11), (152, 50), (2, 50)])
    grid = _grid(room, [], (54, 156))
    fine, _ = _check_error(grid, tolerance=0.0)
    assert fine.segments > 20  # the staircase
    lm, _ = _check_error(grid, tolerance=1.0)  # a staircase lies within one cell of its line
    assert lm.segments == 4


def test_slightly_curved_wall_within_the_error():
    # the top wall bows by 3 cells over 120: chords within the tolerance, error still bounded
    xs = np.linspace(4, 124, 61)
    top = np.stack([xs, 50 + 3 * np.sin(np.pi * (xs - 4) / 120)], axis=1)
    room = Polygon([(4, 4), (124, 4), *top[::-1].tolist()])
    grid = _grid(room, [], (58, 128))
    for tol in (0.5, 2.0, 4.0):
        lm, _ = _check_error(grid, tolerance=tol)
        assert lm.segments < 40


def test_random_rooms_seeded():
    rng = np.random.default_rng(24)
    for _ in range(3):
        pillars = []
        for _k in range(4):
            cx, cy = rng.uniform(15, 85), rng.uniform(12, 48)
            pillars.append(Point(cx, cy).buffer(rng.uniform(1.5, 5.0), quad_segs=3))
        grid = _grid(Polygon([(2, 2), (98, 2), (98, 58), (2, 58)]), pillars, (62, 102))
        _check_error(grid, tolerance=float(rng.uniform(0.5, 4.0)),
                     min_hole_area=float(rng.uniform(0, 30)))


def test_hausdorff_bound_brackets_the_distance():
    a = MultiLineString([[(0, 0), (10, 0)]])
    b = MultiLineString([[(0, 1), (5, 3), (10, 1)]])
    h = hausdorff_bound(a, b, spacing=0.1)
    exact = 3.0  # the apex (5, 3) is 3 from a; every point of a is within 3 of b
    assert exact <= h <= exact + 0.05 + 1e-12


def test_free_point_and_orientation():
    two = np.zeros((20, 40), dtype=bool)
    two[2:18, 2:15] = True
    two[2:18, 20:38] = True  # larger: chosen by default
    grid = OccupancyGrid(two, RES, (1.0, -2.0, math.pi / 2))
    big = grid_line_map(grid)
    assert big.world.boundary.area == pytest.approx(16 * 18 * CELL**2)
    ox, oy = 1.0 * INCHES_PER_METRE, -2.0 * INCHES_PER_METRE
    # cell (x, y) = (8, 10) of the small room, rotated by 90° about the origin
    small = grid_line_map(grid, free_point=(ox - 10 * CELL, oy + 8 * CELL))
    assert small.world.boundary.area == pytest.approx(16 * 13 * CELL**2)
    with pytest.raises(ValidationError, match="free_point"):
        grid_line_map(grid, free_point=(ox + 1e4, oy))


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"tolerance": -1.0}, "tolerance"),
    ({"tolerance": 51.0}, "tolerance"),
    ({"tolerance": True}, "tolerance"),
    ({"tolerance": float("nan")}, "tolerance"),
    ({"min_hole_area": -0.5}, "min_hole_area"),
    ({"min_hole_area": float("inf")}, "min_hole_area"),
])
def test_bad_settings_name_the_key(kwargs, key):
    grid = _grid(Polygon([(2, 2), (20, 2), (20, 20), (2, 20)]), [], (24, 24))
    with pytest.raises(ValidationError, match=rf"^{key}: expected .* found"):
        grid_line_map(grid, **kwargs)


def test_no_free_cell():
    with pytest.raises(ValidationError, match="free: expected at least one free cell"):
        grid_line_map(OccupancyGrid(np.zeros((5, 5), dtype=bool), RES, (0.0, 0.0, 0.0)))


@pytest.mark.parametrize(("value", "message"), [
    ({"tolerance_cells": -1.0}, "replay.map.tolerance_cells"),
    ({"tolerance_cells": 60.0}, "replay.map.tolerance_cells"),
    ({"tolerance_cells": "two"}, "replay.map.tolerance_cells"),
    ({"min_hole_area_m2": -0.1}, "replay.map.min_hole_area_m2"),
    ({"error_cells": 1.5}, "replay.map.error_cells"),
    ({"simplify": 0.5}, "replay.map.simplify"),
])
def test_replay_map_settings_refused_naming_the_key(value, message):
    from experiments.config import load_config

    base = load_config("replay_default").model_dump(mode="json")
    base["replay"]["map"].update(value)
    from experiments.config import _validate

    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        _validate(base, "replay_test")


def test_replay_tolerance_derived_from_the_laser_bound():
    from experiments.config import load_config

    cfg = load_config("replay_default")
    assert cfg.replay.map.tolerance_cells is None
    # 1 cell of quantization + 0.06 m of range error in 5 cm cells
    assert cfg.replay.map.tolerance_for(0.05, 0.06) == pytest.approx(2.2)
    assert cfg.replay.map.tolerance_for(0.10, 0.06) == pytest.approx(1.6)
