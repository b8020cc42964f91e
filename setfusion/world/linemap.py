"""A line map from an occupancy grid, with a computed map error ε.

:func:`~setfusion.world.rosmap.occupancy_to_map` keeps the pixel boundary almost as it is (a
Douglas–Peucker tolerance of at most one cell): on a map built from a laser log that is
thousands of edges a few inches long, and nearly every laser point is ambiguous between them.
:func:`grid_line_map` builds a coarser map whose walls merge collinear pieces, and *measures*
how far its walls lie from the raster:

1. **The free region, exactly.** The free cells, merged row by row into runs, are united
   (shapely) into polygons whose edges are the cells' edges: each part is a 4-connected
   component of free cells (cells touching only at a corner are separate parts). The part
   holding ``free_point`` (default: the largest) is kept: its outer ring is the boundary, its
   holes the obstacles. This is the *raster boundary* R.
2. **Clutter dropped.** Holes of area below ``min_hole_area`` (square cells) are dropped: chair
   legs, people, bins seen in a few scans.
3. **Walls merged.** The rings are simplified by shapely's topology-preserving Douglas–Peucker
   at ``tolerance`` cells: a staircase of cell edges along a straight wall becomes one segment.
4. **The error measured.** ε = H + 1 cell, with H an upper bound on the Hausdorff distance
   between the kept raster boundary R' (R without the dropped holes) and the map's walls M
   (:func:`hausdorff_bound`).

Units: cells inside the construction, inches in the returned map (as for the ROS import).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.geometry.polygon import orient

from ..errors import ValidationError
from .maps import WorldMap
from .rosmap import INCHES_PER_METRE, OccupancyGrid

__all__ = [
    "MAX_TOLERANCE_CELLS",
    "SAMPLE_SPACING_CELLS",
    "LineMap",
    "free_region",
    "grid_line_map",
    "hausdorff_bound",
]

SAMPLE_SPACING_CELLS = 1.0 / 16.0
"""Spacing (cells) of the points at which :func:`hausdorff_bound` measures the distances."""
MAX_TOLERANCE_CELLS = 50.0
"""The largest Douglas–Peucker tolerance accepted (cells): beyond it a room loses its walls."""


@dataclass(frozen=True)
class LineMap:
    """A line map built from an occupancy grid and its measured map error.

    Attributes
    ----------
    world : WorldMap
        The map (inches): boundary = the kept free region's simplified outer ring, obstacles =
        its kept, simplified holes.
    error : float
        ε (inches): every point of a cell sharing an edge with the kept free region, except the
        cells of the dropped holes, lies within ε of the map's walls (Notes of
        :func:`grid_line_map`).
    raster_error : float
        H (inches): the bound on the Hausdorff distance between the kept raster boundary (the
        cells' edges) and the map's walls; ``error = raster_error + cell``.
    cell : float
        The cell size (inches).
    tolerance : float
        The Douglas–Peucker tolerance (cells).
    min_hole_area : float
        Holes of smaller area (square cells) were dropped.
    dropped_holes : tuple of Polygon
        The dropped holes (inches, map frame): their walls are *not* within ε of the map.
    raster_segments : int
        Edges of the kept raster boundary (collinear cell edges merged), for comparison.
    """

    world: WorldMap
    error: float
    raster_error: float
    cell: float
    tolerance: float
    min_hole_area: float
    dropped_holes: tuple[Polygon, ...]
    raster_segments: int

    @property
    def error_cells(self) -> float:
        """ε in cells."""
        return self.error / self.cell

    @property
    def segments(self) -> int:
        """The number of wall segments of the map (boundary and obstacle edges)."""
        rings = [self.world.boundary.exterior, *(o.exterior for o in self.world.obstacles)]
        return sum(len(r.coords) - 1 for r in rings)

    @property
    def a_priori_error(self) -> float:
        """The error the construction promises before measuring (inches): Notes."""
        return (self.tolerance + 1.0 + SAMPLE_SPACING_CELLS / 2.0) * self.cell


def free_region(free: np.ndarray, free_point: tuple[float, float] | None = None) -> Polygon:
    """The 4-connected free region of a grid as an exact polygon of cell edges (cell units).

    Parameters
    ----------
    free : ndarray of bool, shape (H, W)
        ``free[r, c]``: image row ``r`` (0 at the top), column ``c`` is free.
    free_point : (float, float), optional
        A point (cell units: x = column, y = rows from the bottom) in the region to keep;
        default: the region of largest area.

    Returns
    -------
    Polygon
        The union of the closed cell squares of one 4-connected component of free cells
        (cell ``(r, c)`` is the square ``[c, c + 1] × [H − r − 1, H − r]``); valid, its holes
        may touch each other or the shell at single corners.

    Raises
    ------
    ValidationError
        No free cell, or ``free_point`` in none of the regions.
    """
    up = np.asarray(free, dtype=bool)[::-1, :]  # row 0 at the bottom: y grows upwards
    boxes: list[Polygon] = []
    for y, row in enumerate(up):
        d = np.diff(np.concatenate(([0], row.astype(np.int8), [0])))
        starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)  # runs [s, e) of free
        boxes.extend((s, y, e, y + 1) for s, e in zip(starts, ends, strict=True))
    if not boxes:
        raise ValidationError("free: expected at least one free cell, found none")
    union = shapely.union_all(shapely.box(*np.asarray(boxes, dtype=np.float64).T))
    parts = [g for g in getattr(union, "geoms", [union]) if isinstance(g, Polygon)]
    if free_point is None:
        return max(parts, key=lambda p: p.area)
    pt = Point(float(free_point[0]), float(free_point[1]))
    for p in parts:
        if p.covers(pt):
            return p
    raise ValidationError(f"free_point: expected a point in a free region, found {free_point}")


def _rings(poly: Polygon) -> list[LineString]:
    return [LineString(poly.exterior.coords), *(LineString(r.coords) for r in poly.interiors)]


def _directed_bound(a: MultiLineString, b: MultiLineString, spacing: float) -> float:
    """An upper bound on ``sup over p in a of d(p, b)``: sampled at ``spacing``, + half of it."""
    dense = shapely.segmentize(a, spacing)
    pts = shapely.points(shapely.get_coordinates(dense))
    segs = _segments(b)
    tree = shapely.STRtree(segs)
    _, dist = tree.query_nearest(pts, return_distance=True, all_matches=False)
    return float(np.max(dist)) + spacing / 2.0  # d(·, b) is 1-Lipschitz along a


def _segments(lines: MultiLineString) -> np.ndarray:
    out = []
    for line in lines.geoms:
        c = np.asarray(line.coords)
        out.append(np.stack([c[:-1], c[1:]], axis=1))
    return shapely.linestrings(np.concatenate(out))


def hausdorff_bound(a: MultiLineString, b: MultiLineString,
                    spacing: float = SAMPLE_SPACING_CELLS) -> float:
    """An upper bound on the Hausdorff distance between two sets of polylines.

    Parameters
    ----------
    a, b : MultiLineString
        The polylines.
    spacing : float
        Largest distance between consecutive sample points along a segment (> 0).

    Returns
    -------
    float
        ``max(sup_{p∈a} d(p, b), sup_{q∈b} d(q, a))``, bounded from above.

    Notes
    -----
    Each segment is cut into pieces of length at most ``spacing`` (shapely ``segmentize``) and
    the exact distance from each cut point to the other set's segments is taken (an STR tree's
    nearest segment). A point of a piece lies within ``spacing / 2`` of one of the piece's ends
    and ``d(·, b)`` is 1-Lipschitz, so the largest sampled distance plus ``spacing / 2`` bounds
    the supremum. The bound exceeds the true distance by at most ``spacing / 2``.
    """
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValidationError(f"spacing: expected a number > 0, found {spacing}")
    return max(_directed_bound(a, b, spacing), _directed_bound(b, a, spacing))


_MIN_PIECE = 8  # vertices: a smaller piece that still conflicts gets a smaller tolerance
_MAX_ROUNDS = 60


def _simplify(poly: Polygon, tolerance: float) -> Polygon:
    """Douglas–Peucker of each ring of ``poly``, repaired locally where rings would cross.

    Each ring starts as one piece simplified at ``tolerance`` (its ends kept). While the
    polygon they make is invalid, every piece that crosses another (or touches a piece it does
    not follow), or whose ring collapses, is split in two at an original vertex, or, once it has
    at most ``_MIN_PIECE`` vertices, simplified at half its tolerance (at last: not at all).
    Every piece keeps the Douglas–Peucker guarantee at a tolerance ≤ ``tolerance``; if the
    polygon is still invalid, shapely repairs it (its largest part is kept) and the measured
    error says what that cost.
    """
    if tolerance <= 0:
        return orient(poly, sign=1.0)
    rings = [np.asarray(r.coords) for r in [poly.exterior, *poly.interiors]]
    # a piece: (ring, first vertex, last vertex, tolerance)
    pieces = [(k, 0, len(c) - 1, tolerance) for k, c in enumerate(rings)]
    candidate = poly
    for _ in range(_MAX_ROUNDS):
        lines = shapely.simplify(
            np.array([LineString(rings[k][a : b + 1]) for k, a, b, _t in pieces]),
            np.array([t for *_r, t in pieces]), preserve_topology=False)
        out: list[list[np.ndarray]] = [[] for _ in rings]
        for (k, _a, _b, _t), line in zip(pieces, lines, strict=True):
            c = shapely.get_coordinates(line)
            out[k].append(c if not out[k] else c[1:])
        coords = [np.concatenate(parts) for parts in out]
        collapsed = {k for k, c in enumerate(coords)
                     if len(c) < 4 or abs(shapely.area(Polygon(c))) <= 0}
        if not collapsed:
            candidate = Polygon(coords[0], coords[1:])
            if candidate.is_valid:
                return orient(candidate, sign=1.0)
        bad = _conflicts(pieces, lines, collapsed)
        if not bad:
            break
        nxt = []
        for i, (k, a, b, t) in enumerate(pieces):
            if i not in bad or t == 0.0:
                nxt.append((k, a, b, t))
            elif b - a > _MIN_PIECE:
                m = (a + b) // 2
                nxt.extend([(k, a, m, t), (k, m, b, t)])
            else:
                nxt.append((k, a, b, t / 2 if t / 2 >= SAMPLE_SPACING_CELLS else 0.0))
        pieces = nxt
    if not candidate.is_valid:  # left to shapely: the measured error accounts for it
        parts = shapely.make_valid(candidate)
        polys = [g for g in getattr(parts, "geoms", [parts]) if isinstance(g, Polygon)]
        candidate = max(polys, key=lambda p: p.area)
    return orient(candidate, sign=1.0)


def _conflicts(pieces: list[tuple[int, int, int, float]], lines: np.ndarray,
               collapsed: set[int]) -> set[int]:
    """Pieces that cross another, touch one they do not follow, or belong to a collapsed ring."""
    bad = {i for i, p in enumerate(pieces) if p[0] in collapsed}
    bad |= {int(i) for i in np.flatnonzero(~shapely.is_simple(lines))}
    tree = shapely.STRtree(lines)
    left, right = tree.query(lines, predicate="intersects")
    last: dict[int, int] = {}
    for k, _a, b, _t in pieces:
        last[k] = max(last.get(k, 0), b)
    for i, j in zip(left.tolist(), right.tolist(), strict=True):
        if i >= j:
            continue
        (ki, ai, bi, _), (kj, aj, bj, _) = pieces[i], pieces[j]
        follows = ki == kj and (bi == aj or bj == ai or (ai == 0 and bj == last[kj])
                                or (aj == 0 and bi == last[ki]))
        if not follows or not shapely.touches(lines[i], lines[j]):
            bad.update((i, j))
    return bad


def _check(tolerance: float, min_hole_area: float) -> None:
    bad_t = isinstance(tolerance, bool) or not isinstance(tolerance, int | float)
    if bad_t or not (0.0 <= tolerance <= MAX_TOLERANCE_CELLS):
        raise ValidationError(f"tolerance: expected a number in [0, {MAX_TOLERANCE_CELLS:g}] "
                              f"(cells), found {tolerance!r}")
    bad_a = isinstance(min_hole_area, bool) or not isinstance(min_hole_area, int | float)
    if bad_a or not (math.isfinite(min_hole_area) and min_hole_area >= 0):
        raise ValidationError(f"min_hole_area: expected a number >= 0 (square cells), found "
                              f"{min_hole_area!r}")


def grid_line_map(
    grid: OccupancyGrid,
    *,
    tolerance: float = 2.0,
    min_hole_area: float = 0.0,
    name: str = "line_map",
    free_point: tuple[float, float] | None = None,
    configurations: Mapping[str, Any] | None = None,
    robot_radius: float | None = None,
) -> LineMap:
    """Build the line map of an occupancy grid and measure its map error ε.

    Parameters
    ----------
    grid : OccupancyGrid
        The classified grid (unknown cells are not free).
    tolerance : float
        Douglas–Peucker tolerance in cells, in ``[0, MAX_TOLERANCE_CELLS]``.
    min_hole_area : float
        Holes of the kept free region with a smaller area (square cells) are dropped (≥ 0).
    name : str
        Map name.
    free_point : (float, float), optional
        A point (inches, map frame) in the free region to keep; default: the largest region.
    configurations, robot_radius
        As for :class:`~setfusion.world.maps.WorldMap`.

    Returns
    -------
    LineMap
        The map and ε (inches), computed.

    Raises
    ------
    ValidationError
        A tolerance or hole area out of range (naming it), no free cell, or ``free_point`` in
        no free region.

    Notes
    -----
    **What ε bounds.** Let K be the kept free region: the union of the closed squares of a
    4-connected component of free cells, R' its boundary without the dropped holes (a union of
    cell edges) and M the map's walls (its rings). ε = H + 1 cell, where H ≥ d_H(R', M) is
    measured by :func:`hausdorff_bound`. Then:

    * every point of R' lies within H of M, and every point of M within H of R';
    * every point of a non-free cell that shares an edge with K, other than the cells of the
      dropped holes, lies within ε of M: it is within one cell of that shared edge, which lies
      in R'. A surface the laser hits in such a cell is within ε of a wall of the map.

    **A-priori bound.** Douglas–Peucker moves no vertex of a ring farther than ``tolerance``
    from the simplified chain, and the chain's chord between two kept vertices is covered by
    the projection of the piece of ring it replaces, so d_H(R', M) ≤ ``tolerance`` cells when
    the simplified polygon is valid; the measurement adds at most half of
    :data:`SAMPLE_SPACING_CELLS`: ε ≤ (tolerance + 1 + 1/32) cells
    (:attr:`LineMap.a_priori_error`). When shapely has to repair the simplified polygon (its
    largest valid part is kept), H is still measured against all of R', so ε stays a bound
    but may exceed the a-priori one.

    **What ε does not bound.** The dropped holes' walls are not in M: a beam that hits one
    reads short of the map, an outlier that the gate must leave unexplained (the replay's
    ``max_unexplained`` fraction). Occupied cells touching K only at a corner lie within
    √2 cells of R', not one. Free regions other than K are not in the map. Nothing here says
    how far the raster is from the building: that is the map-building's error (a hit is
    marked in the cell it falls in, through the reference pose).
    """
    _check(tolerance, min_hole_area)
    scale = grid.resolution * INCHES_PER_METRE  # inches per cell
    ox, oy, yaw = grid.origin
    c, s = math.cos(yaw), math.sin(yaw)
    # cell units -> inches in the map frame: X = o + R(yaw)·(scale·u)
    matrix = [scale * c, -scale * s, scale * s, scale * c, ox * INCHES_PER_METRE,
              oy * INCHES_PER_METRE]
    fp_cells = None
    if free_point is not None:  # inches -> cell units: u = R(−yaw)·(X − o) / scale
        dx = float(free_point[0]) - ox * INCHES_PER_METRE
        dy = float(free_point[1]) - oy * INCHES_PER_METRE
        fp_cells = ((c * dx + s * dy) / scale, (-s * dx + c * dy) / scale)
    try:
        region = free_region(grid.free, fp_cells)
    except ValidationError as exc:
        if free_point is not None and "free_point" in str(exc):
            raise ValidationError(f"free_point: expected a point in a free region, found "
                                  f"{tuple(free_point)}") from None
        raise
    kept = [r for r in region.interiors if Polygon(r).area >= min_hole_area]
    dropped = [Polygon(r) for r in region.interiors if Polygon(r).area < min_hole_area]
    raster = Polygon(region.exterior, kept).simplify(0.0)  # R': collinear cell edges merged
    simple = _simplify(raster, float(tolerance))
    simple = orient(simple, sign=1.0)
    h = hausdorff_bound(MultiLineString(_rings(raster)), MultiLineString(_rings(simple)))
    world_poly = shapely.affinity.affine_transform(simple, matrix)
    boundary = Polygon(world_poly.exterior)
    obstacles = [orient(Polygon(r), sign=1.0) for r in world_poly.interiors]
    obstacles = [o for o in obstacles if o.is_valid and o.area > 0]
    world = WorldMap(boundary, obstacles, name=name, boundary_visible=True,
                     configurations=configurations, robot_radius=robot_radius)
    raster_segments = sum(len(r.coords) - 1 for r in _rings(raster))
    return LineMap(
        world=world,
        error=(h + 1.0) * scale,  # ε = H + 1 cell
        raster_error=h * scale,
        cell=scale,
        tolerance=float(tolerance),
        min_hole_area=float(min_hole_area),
        dropped_holes=tuple(shapely.affinity.affine_transform(d, matrix) for d in dropped),
        raster_segments=int(raster_segments),
    )

