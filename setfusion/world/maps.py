"""Polygon maps of the workspace: boundary, obstacles, named configurations and areas.

A map is the paper's 𝓜 (section 4.1): the set of segments mᵢ a range reading can be matched
against. Collision geometry and laser-visible geometry are kept apart: every obstacle (and the
boundary) is forbidden to the robot, but only *visible* ones (``visible: true``, the default)
give segments the laser can hit and the estimator can match. An invisible obstacle stands for
what a planar laser does not see: a glass wall, a box below the scan plane. Each visible edge
is exposed in :class:`SegmentSet` with the angle αₘ of its outward normal (pointing into free
space) and its signed distance rₘ from the origin, so that the edge's line is
``{X : cos αₘ·X_x + sin αₘ·X_y = rₘ}``.

YAML schema (inches; headings in degrees)
-----------------------------------------
Every key other than these is refused with a :class:`~setfusion.errors.ConfigError` naming its
key path (e.g. ``obstacles[2].polgon: unknown key``)::

    name: paper                       # required, str
    boundary:                         # required: the navigable surface, one of
      rectangle: [x0, y0, x1, y1]     #   an axis-aligned rectangle
      # or a vertex list [[x, y], ...]
    boundary_visible: false           # optional (default true): does the laser see the
                                      #   boundary's edges as walls? Leaving the boundary is a
                                      #   collision either way.
    robot_radius: 9.0                 # optional (> 0): if given, every configuration must be
                                      #   collision-free for a disk of this radius.
    obstacles:                        # optional list; each item has a unique `name` and
      - name: bar                     #   exactly one of `polygon`, `rectangle`, `regular`
        rectangle: [x0, y0, x1, y1]
      - name: desk                    # rotated rectangle: width w along the direction a deg,
        rectangle: {center: [x, y], size: [w, h], rotation_deg: a}   # height h across it
      - name: wedge
        polygon: [[x, y], [x, y], [x, y]]
      - name: pentagon                # regular polygon: vertex k at angle
        regular: {center: [x, y], radius: r, sides: n, rotation_deg: a}   # a + 360·k/n deg
      - name: glass                   # optional `visible` (default true): false = the laser
        rectangle: [x0, y0, x1, y1]   #   neither sees it nor is blocked by it (no segments),
        visible: false                #   but touching it is a collision like any obstacle
    configurations:                   # optional: named poses [x, y, theta_deg]
      s: [17, 23, 0]
    areas:                            # optional: named regions (plots/tests), polygon or
      A: {rectangle: [0, 0, 180, 46]} #   {rectangle: [...]}, each inside the boundary

Validation (shapely): every polygon is valid (a self-intersecting polygon is refused with
shapely's reason and the obstacle's key path), has positive area and lies inside the boundary.
**Overlapping obstacles are refused** (not merged) with an error naming both: a merged union
would silently change the obstacle list that the laser's segments, the matching and the plots
refer to. Obstacles that only touch (share an edge or a vertex) are accepted. Every
configuration lies in free space (inside the boundary, outside every obstacle, visible or
not; with ``robot_radius``, at clearance ≥ the radius). Repeated and collinear vertices are
removed. ``visible`` must be ``true`` or ``false`` (not a string or a number).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from types import MappingProxyType
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from .._typing import FloatArray, IntArray
from ..errors import ConfigError, ShapeError, ValidationError
from ..tolerances import COLLINEAR_TOL
from ..validation import check_finite_scalar, check_shape
from ..yamlio import parse_yaml

__all__ = ["SegmentSet", "WorldMap", "load_paper_map", "polygon_edges", "random_map"]

_TOP_KEYS = (
    "name",
    "boundary",
    "boundary_visible",
    "robot_radius",
    "obstacles",
    "configurations",
    "areas",
)
_OBSTACLE_KEYS = ("name", "polygon", "rectangle", "regular", "visible")
_SHAPE_KEYS = ("polygon", "rectangle", "regular")
_REGULAR_KEYS = ("center", "radius", "sides", "rotation_deg")
MAX_REGULAR_SIDES: int = 1024
"""Most sides of a ``regular`` polygon (a disk is well drawn with far fewer)."""
_ROTATED_RECT_KEYS = ("center", "size", "rotation_deg")


# --------------------------------------------------------------------------- segments
@dataclass(frozen=True, eq=False)
class SegmentSet:
    """The K map segments the laser can see (the paper's mᵢ).

    Attributes
    ----------
    p0, p1 : ndarray, shape (K, 2)
        End points. Every segment is oriented so that free space lies on its right: the
        outward normal is ``(e_y, −e_x)/|e|`` with ``e = p1 − p0``.
    normal_angle : ndarray, shape (K,)
        αₘ, angle of the outward unit normal (pointing into free space), in ``[-π, π)``.
    distance : ndarray, shape (K,)
        rₘ, signed: the segment's line is ``{X : cos αₘ·X_x + sin αₘ·X_y = rₘ}``.
    owner : ndarray of int, shape (K,)
        Index of the obstacle the edge belongs to, ``-1`` for the boundary. Only visible
        obstacles have edges here (:attr:`WorldMap.obstacle_visible`).

    Notes
    -----
    Paper section 4.1: 𝓜 is the map, mᵢ a segment composing it; a matched LS-line's
    normal angle and distance are compared with (αₘ, rₘ).
    """

    p0: FloatArray
    p1: FloatArray
    normal_angle: FloatArray
    distance: FloatArray
    owner: IntArray

    def __post_init__(self) -> None:
        p0 = check_shape(self.p0, (None, 2), "p0")
        k = p0.shape[0]
        arrays = {
            "p0": p0,
            "p1": check_shape(self.p1, (k, 2), "p1"),
            "normal_angle": check_shape(self.normal_angle, (k,), "normal_angle"),
            "distance": check_shape(self.distance, (k,), "distance"),
        }
        owner = np.asarray(self.owner)
        if owner.shape != (k,) or not np.issubdtype(owner.dtype, np.integer):
            raise ShapeError(f"owner: expected an integer array of shape ({k},), found {owner!r}")
        arrays["owner"] = owner.astype(np.int64)
        for name, arr in arrays.items():
            arr = np.ascontiguousarray(arr).copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def from_endpoints(cls, p0: FloatArray, p1: FloatArray, owner: IntArray) -> SegmentSet:
        """Build from end points oriented with free space on the right.

        ``n = (e_y, −e_x)/|e|``, ``αₘ = atan2(n_y, n_x)``, ``rₘ = n·p0``.
        """
        p0 = check_shape(p0, (None, 2), "p0")
        p1 = check_shape(p1, (p0.shape[0], 2), "p1")
        e = p1 - p0
        length = np.hypot(e[:, 0], e[:, 1])
        if (length <= 0).any():
            raise ValidationError("p0, p1: expected segments of positive length, found a zero one")
        n = np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None]  # outward normal
        alpha = np.arctan2(n[:, 1], n[:, 0])  # αₘ
        alpha = np.where(alpha >= math.pi, alpha - 2.0 * math.pi, alpha)
        r = np.einsum("ij,ij->i", n, p0)  # rₘ = n·p0
        return cls(p0, p1, alpha, r, np.asarray(owner, dtype=np.int64))

    def __len__(self) -> int:
        return int(self.p0.shape[0])

    @cached_property
    def edge_vectors(self) -> FloatArray:
        """``e = p1 − p0``, shape (K, 2) (read-only, contiguous)."""
        e = np.ascontiguousarray(self.p1 - self.p0)
        e.setflags(write=False)
        return e

    @property
    def normal(self) -> FloatArray:
        """Outward unit normals ``(cos αₘ, sin αₘ)``, shape (K, 2)."""
        return np.stack([np.cos(self.normal_angle), np.sin(self.normal_angle)], axis=1)

    @property
    def length(self) -> FloatArray:
        """Segment lengths, shape (K,)."""
        e = self.p1 - self.p0
        return np.hypot(e[:, 0], e[:, 1])


# --------------------------------------------------------------------------- polygons
def _clean_ring(coords: FloatArray) -> FloatArray:
    """Drop the closing vertex, repeated vertices and collinear vertices of a ring."""
    pts = [np.asarray(p, dtype=np.float64) for p in coords]
    if len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    changed = True
    while changed and len(pts) >= 3:
        changed = False
        m = len(pts)
        for i in range(m):
            a, b, c = pts[i - 1], pts[i], pts[(i + 1) % m]
            e1, e2 = b - a, c - b
            n1, n2 = float(np.hypot(*e1)), float(np.hypot(*e2))
            cross = e1[0] * e2[1] - e1[1] * e2[0]
            if n1 == 0.0 or n2 == 0.0 or (
                abs(cross) <= COLLINEAR_TOL * n1 * n2 and float(e1 @ e2) > 0.0
            ):
                del pts[i]
                changed = True
                break
    return np.array(pts, dtype=np.float64).reshape(-1, 2)


def _normalized_polygon(poly: Polygon, label: str) -> Polygon:
    """Validate a polygon (valid, no holes, positive area) and return it CCW and cleaned."""
    if not isinstance(poly, Polygon):
        raise ValidationError(f"{label}: expected a shapely Polygon, found {type(poly).__name__}")
    if not poly.is_valid:
        raise ValidationError(
            f"{label}: invalid polygon ({shapely.is_valid_reason(poly)}), "
            "e.g. self-intersecting; expected a simple polygon"
        )
    if len(poly.interiors) > 0:
        raise ValidationError(f"{label}: expected a polygon without holes, found {poly.interiors}")
    if not poly.area > 0.0:
        raise ValidationError(f"{label}: expected a polygon of positive area, found {poly.area}")
    ring = _clean_ring(np.asarray(orient(poly, sign=1.0).exterior.coords))
    if ring.shape[0] < 3:
        raise ValidationError(f"{label}: expected at least 3 distinct vertices, found {ring}")
    return Polygon(ring)


def polygon_edges(poly: Polygon) -> tuple[FloatArray, FloatArray]:
    """Return the edges ``(p0, p1)`` of a polygon's exterior ring, in ring order, each (m, 2)."""
    ring = np.asarray(poly.exterior.coords, dtype=np.float64)[:-1]
    return ring, np.roll(ring, -1, axis=0)


def _as_mapping(value: Mapping[str, Any] | None, name: str) -> dict[str, Any]:
    return {} if value is None else dict(value)


# --------------------------------------------------------------------------- the map
@dataclass(frozen=True, eq=False, init=False)
class WorldMap:
    """A validated polygonal workspace.

    Parameters
    ----------
    boundary : shapely.geometry.Polygon
        The navigable surface; leaving it is a collision.
    obstacles : iterable of Polygon
        Obstacles, inside the boundary, pairwise non-overlapping (touching is allowed).
    name : str
        Map name.
    boundary_visible : bool
        Whether the laser sees the boundary's edges (walls) or not (the edge of a surface).
    configurations : mapping of str to array_like (3,), optional
        Named poses ``(x, y, θ)`` (radians), e.g. ``"s"`` and ``"g"``.
    areas : mapping of str to Polygon, optional
        Named regions (plots, tests), e.g. the paper's areas ``"A"`` and ``"B"``.
    obstacle_names : iterable of str, optional
        One unique name per obstacle (default ``obstacle0``, ...).
    robot_radius : float, optional
        If given (> 0), every configuration must be collision-free for a disk of this radius.
    obstacle_visible : iterable of bool, optional
        One flag per obstacle (default all ``True``): whether the laser sees it. An invisible
        obstacle has no segments (the laser's rays pass through it, the estimator cannot match
        it) but is a collision like any other (:attr:`collision_edges`, :attr:`free_space`).

    Attributes
    ----------
    segments : SegmentSet
        Every edge the laser can see: the edges of the visible obstacles, and the boundary's
        edges when ``boundary_visible``. Oriented with free space on the right.

    Raises
    ------
    ValidationError
        Naming the offending item (``obstacles[i] ('name')``, ``configurations.s``, ...).

    Notes
    -----
    Paper section 4.1 (the map 𝓜 and its segments mᵢ) and section 5 (the workspace).
    """

    name: str
    boundary: Polygon
    obstacles: tuple[Polygon, ...]
    obstacle_names: tuple[str, ...]
    boundary_visible: bool
    configurations: Mapping[str, FloatArray]
    areas: Mapping[str, Polygon]
    robot_radius: float | None
    obstacle_visible: tuple[bool, ...]
    segments: SegmentSet

    def __init__(
        self,
        boundary: Polygon,
        obstacles: Iterable[Polygon] = (),
        *,
        name: str = "map",
        boundary_visible: bool = True,
        configurations: Mapping[str, Any] | None = None,
        areas: Mapping[str, Polygon] | None = None,
        obstacle_names: Iterable[str] | None = None,
        robot_radius: float | None = None,
        obstacle_visible: Iterable[bool] | None = None,
    ) -> None:
        if not isinstance(name, str) or not name:
            raise ValidationError(f"name: expected a non-empty string, found {name!r}")
        if not isinstance(boundary_visible, bool):
            raise ValidationError(
                f"boundary_visible: expected true or false, found {boundary_visible!r}"
            )
        bnd = _normalized_polygon(boundary, "boundary")
        obs_in = list(obstacles)
        names = (
            [f"obstacle{i}" for i in range(len(obs_in))]
            if obstacle_names is None
            else [str(n) for n in obstacle_names]
        )
        if len(names) != len(obs_in):
            raise ValidationError(
                f"obstacle_names: expected {len(obs_in)} names, found {len(names)}"
            )
        seen: dict[str, int] = {}
        for i, n in enumerate(names):
            if n in seen:
                raise ValidationError(
                    f"obstacles[{i}].name: expected a unique name, found {n!r} "
                    f"(also obstacles[{seen[n]}])"
                )
            seen[n] = i
        labels = [f"obstacles[{i}] ({n!r})" for i, n in enumerate(names)]
        visible = [True] * len(obs_in) if obstacle_visible is None else list(obstacle_visible)
        if len(visible) != len(obs_in):
            raise ValidationError(
                f"obstacle_visible: expected {len(obs_in)} flags, found {len(visible)}"
            )
        for v, lab in zip(visible, labels, strict=True):
            if not isinstance(v, bool | np.bool_):
                raise ValidationError(f"{lab}.visible: expected true or false, found {v!r}")
        obs = [_normalized_polygon(p, lab) for p, lab in zip(obs_in, labels, strict=True)]
        for p, lab in zip(obs, labels, strict=True):
            if not bnd.covers(p):
                outside = p.difference(bnd).area
                raise ValidationError(
                    f"{lab}: expected an obstacle inside the boundary, found "
                    f"{outside:.6g} in² of it outside"
                )
        if obs:
            tree = shapely.STRtree(obs)
            left, right = tree.query(obs, predicate="intersects")
            for i, j in zip(left.tolist(), right.tolist(), strict=True):
                if i < j and shapely.relate_pattern(obs[i], obs[j], "2********"):
                    raise ValidationError(
                        f"{labels[i]} and {labels[j]}: overlapping obstacles are refused "
                        f"(overlap area {obs[i].intersection(obs[j]).area:.6g} in²); "
                        "merge them into one polygon or separate them"
                    )
        if robot_radius is not None:
            robot_radius = check_finite_scalar(robot_radius, "robot_radius")
            if robot_radius <= 0.0:
                raise ValidationError(f"robot_radius: expected a number > 0, found {robot_radius}")

        object.__setattr__(self, "name", name)
        object.__setattr__(self, "boundary", bnd)
        object.__setattr__(self, "obstacles", tuple(obs))
        object.__setattr__(self, "obstacle_names", tuple(names))
        object.__setattr__(self, "boundary_visible", boundary_visible)
        object.__setattr__(self, "robot_radius", robot_radius)
        object.__setattr__(self, "obstacle_visible", tuple(bool(v) for v in visible))

        confs: dict[str, FloatArray] = {}
        for key, pose in _as_mapping(configurations, "configurations").items():
            label = f"configurations.{key}"
            q = check_shape(pose, (3,), label).copy()
            q.setflags(write=False)
            free = self._point_free(q[:2], robot_radius or 0.0)
            if not free:
                what = (
                    f"collision-free for a disk of radius {robot_radius}"
                    if robot_radius
                    else "inside the boundary and outside every obstacle"
                )
                raise ValidationError(
                    f"{label}: expected a pose {what}, found {q.tolist()} "
                    f"(clearance {self._point_clearance(q[:2]):.6g})"
                )
            confs[str(key)] = q
        object.__setattr__(self, "configurations", MappingProxyType(confs))

        ars: dict[str, Polygon] = {}
        for key, poly in _as_mapping(areas, "areas").items():
            label = f"areas.{key}"
            a = _normalized_polygon(poly, label)
            if not bnd.buffer(1e-9 * max(1.0, math.sqrt(bnd.area))).covers(a):
                raise ValidationError(f"{label}: expected an area inside the boundary")
            ars[str(key)] = a
        object.__setattr__(self, "areas", MappingProxyType(ars))
        object.__setattr__(self, "segments", self._build_segments())

    # ----------------------------------------------------------------- construction
    def _build_segments(self) -> SegmentSet:
        p0s, p1s, owners = [], [], []
        for i, poly in enumerate(self.obstacles):
            if not self.obstacle_visible[i]:
                continue  # invisible to the laser: no segment (still a collision)
            a, b = polygon_edges(poly)  # CCW ring: interior on the left, free on the right
            p0s.append(a)
            p1s.append(b)
            owners.append(np.full(a.shape[0], i, dtype=np.int64))
        if self.boundary_visible:
            a, b = polygon_edges(self.boundary)  # CCW: free inside, i.e. on the left
            p0s.append(b)  # reversed, so free space is on the right
            p1s.append(a)
            owners.append(np.full(a.shape[0], -1, dtype=np.int64))
        if not p0s:
            empty = np.zeros((0, 2))
            return SegmentSet(empty, empty, np.zeros(0), np.zeros(0), np.zeros(0, np.int64))
        return SegmentSet.from_endpoints(
            np.concatenate(p0s), np.concatenate(p1s), np.concatenate(owners)
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | None = None) -> WorldMap:
        """Build a map from a parsed YAML mapping (schema in the module docstring).

        Raises
        ------
        ConfigError
            With the key path of the offending entry (``obstacles[2].polgon: unknown key``);
            prefixed by ``source`` (a file name) when given.
        """
        prefix = f"{source}: " if source else ""
        try:
            return cls._from_dict(data)
        except ConfigError as exc:
            raise ConfigError(prefix + str(exc)) from exc
        except ValidationError as exc:
            raise ConfigError(prefix + str(exc)) from exc

    @classmethod
    def _from_dict(cls, data: Mapping[str, Any]) -> WorldMap:
        if not isinstance(data, Mapping):
            raise ConfigError(f"<root>: expected a mapping, found {type(data).__name__}")
        _check_keys(data, _TOP_KEYS, "")
        for key in ("name", "boundary"):
            if key not in data:
                raise ConfigError(f"{key}: missing required key")
        name = data["name"]
        if not isinstance(name, str) or not name:
            raise ConfigError(f"name: expected a non-empty string, found {name!r}")
        boundary = _parse_region(data["boundary"], "boundary")
        visible = data.get("boundary_visible", True)
        if not isinstance(visible, bool):
            raise ConfigError(f"boundary_visible: expected true or false, found {visible!r}")
        radius = data.get("robot_radius")
        if radius is not None:
            radius = _number(radius, "robot_radius")
            if radius <= 0:
                raise ConfigError(f"robot_radius: expected a number > 0, found {radius}")
        obstacles_raw = data.get("obstacles") or []
        if not isinstance(obstacles_raw, list):
            raise ConfigError(f"obstacles: expected a list, found {type(obstacles_raw).__name__}")
        polys, names, flags = [], [], []
        for i, item in enumerate(obstacles_raw):
            path = f"obstacles[{i}]"
            if not isinstance(item, Mapping):
                raise ConfigError(f"{path}: expected a mapping, found {item!r}")
            _check_keys(item, _OBSTACLE_KEYS, path)
            if "name" not in item or not isinstance(item["name"], str) or not item["name"]:
                raise ConfigError(f"{path}.name: expected a non-empty string")
            shapes = [k for k in _SHAPE_KEYS if k in item]
            if len(shapes) != 1:
                raise ConfigError(
                    f"{path}: expected exactly one of {', '.join(_SHAPE_KEYS)}, found "
                    f"{shapes or 'none'}"
                )
            polys.append(_parse_shape(shapes[0], item[shapes[0]], f"{path}.{shapes[0]}"))
            names.append(item["name"])
            flag = item.get("visible", True)
            if not isinstance(flag, bool):
                raise ConfigError(f"{path}.visible: expected true or false, found {flag!r}")
            flags.append(flag)
        confs_raw = data.get("configurations") or {}
        if not isinstance(confs_raw, Mapping):
            raise ConfigError("configurations: expected a mapping of name to [x, y, theta_deg]")
        confs = {}
        for key, value in confs_raw.items():
            path = f"configurations.{key}"
            v = _numbers(value, 3, path)
            confs[str(key)] = np.array([v[0], v[1], math.radians(v[2])])
        areas_raw = data.get("areas") or {}
        if not isinstance(areas_raw, Mapping):
            raise ConfigError("areas: expected a mapping of name to a polygon")
        areas = {str(k): _parse_region(v, f"areas.{k}") for k, v in areas_raw.items()}
        return cls(
            boundary,
            polys,
            name=name,
            boundary_visible=visible,
            configurations=confs,
            areas=areas,
            obstacle_names=names,
            robot_radius=radius,
            obstacle_visible=flags,
        )

    # ----------------------------------------------------------------- geometry helpers
    @cached_property
    def obstacle_union(self) -> shapely.Geometry:
        """Union of the obstacles (an empty polygon when there are none)."""
        return shapely.union_all(list(self.obstacles)) if self.obstacles else Polygon()

    @cached_property
    def free_space(self) -> shapely.Geometry:
        """The boundary minus the obstacles."""
        return self.boundary.difference(self.obstacle_union)

    @cached_property
    def collision_edges(self) -> tuple[FloatArray, FloatArray, IntArray]:
        """All edges (obstacles, then the boundary, visible to the laser or not) ``(a, b, owner)``.

        Owners: obstacle index, ``-1`` for the boundary. Used by the collision kernels.
        """
        a_s, b_s, o_s = [], [], []
        for i, poly in enumerate([*self.obstacles, self.boundary]):
            a, b = polygon_edges(poly)
            a_s.append(a)
            b_s.append(b)
            o_s.append(np.full(a.shape[0], i if i < len(self.obstacles) else -1, np.int64))
        return (
            np.ascontiguousarray(np.concatenate(a_s)),
            np.ascontiguousarray(np.concatenate(b_s)),
            np.concatenate(o_s),
        )

    def _point_clearance(self, p: FloatArray) -> float:
        pt = shapely.Point(float(p[0]), float(p[1]))
        if not self.boundary.covers(pt) or (
            self.obstacles and self.obstacle_union.intersects(pt)
        ):
            return 0.0
        d = self.boundary.exterior.distance(pt)
        if self.obstacles:
            d = min(d, self.obstacle_union.distance(pt))
        return float(d)

    def _point_free(self, p: FloatArray, radius: float) -> bool:
        c = self._point_clearance(p)
        return c > 0.0 and c >= radius

    def configuration(self, key: str) -> FloatArray:
        """Return the named pose ``(x, y, θ)``.

        Raises
        ------
        ValidationError
            If the map has no configuration of that name.
        """
        if key not in self.configurations:
            raise ValidationError(
                f"key: expected one of {sorted(self.configurations)}, found {key!r}"
            )
        return self.configurations[key].copy()

    def obstacle_index(self, name: str) -> int:
        """Index of the obstacle named ``name``."""
        try:
            return self.obstacle_names.index(name)
        except ValueError as exc:
            raise ValidationError(
                f"name: expected one of {list(self.obstacle_names)}, found {name!r}"
            ) from exc

    def with_visible_segments(self, index: IntArray) -> WorldMap:
        """Return the map as a laser would see it that sees only the segments ``index``.

        Everything else (boundary, obstacles, collision geometry, configurations, robot radius)
        is this map's; :attr:`segments` is ``segments[index]``. ``index`` must be strictly
        increasing, so the subset keeps the segment order that the estimator's sequential
        fusion follows. The SUF field computes each tile of cells with the segments that can
        matter there (:func:`planning.field.compute_suf_field`).

        Raises
        ------
        ValidationError
            ``index`` is not a strictly increasing 1-D integer array in ``[0, K)``.
        """
        idx = np.asarray(index)
        k = len(self.segments)
        if (idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer))
                or (idx.size and (idx[0] < 0 or idx[-1] >= k or (np.diff(idx) <= 0).any()))):
            raise ValidationError(f"index: expected strictly increasing segment indices in "
                                  f"[0, {k}), found {idx!r}")
        idx = idx.astype(np.int64)
        seg = self.segments
        out = object.__new__(WorldMap)
        out.__dict__.update(self.__dict__)  # the same validated (immutable) geometry, shared
        object.__setattr__(out, "segments", SegmentSet(seg.p0[idx], seg.p1[idx],
                                                       seg.normal_angle[idx], seg.distance[idx],
                                                       seg.owner[idx]))
        return out

    def __getstate__(self) -> dict[str, Any]:
        """Pickle the fields (mapping proxies as dicts; cached geometry is recomputed)."""
        state = {name: getattr(self, name) for name in self.__dataclass_fields__}
        state["configurations"] = dict(self.configurations)
        state["areas"] = dict(self.areas)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickled map (for worker processes, e.g. the field's tiles on Dask)."""
        for name, value in state.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "configurations", MappingProxyType(dict(state["configurations"])))
        object.__setattr__(self, "areas", MappingProxyType(dict(state["areas"])))

    def __repr__(self) -> str:
        hidden = sum(not v for v in self.obstacle_visible)
        invisible = f" ({hidden} invisible to the laser)" if hidden else ""
        return (
            f"WorldMap(name={self.name!r}, {len(self.obstacles)} obstacles{invisible}, "
            f"{len(self.segments)} visible segments, boundary_visible={self.boundary_visible}, "
            f"configurations={sorted(self.configurations)})"
        )


# --------------------------------------------------------------------------- YAML parsing
def _check_keys(d: Mapping[str, Any], allowed: tuple[str, ...], path: str) -> None:
    for key in d:
        if key not in allowed:
            where = f"{path}.{key}" if path else str(key)
            raise ConfigError(f"{where}: unknown key (expected one of {', '.join(allowed)})")


def _number(value: Any, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{path}: expected a number, found {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f"{path}: expected a finite number, found {value!r}")
    return x


def _numbers(value: Any, n: int, path: str) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise ConfigError(f"{path}: expected a list of {n} numbers, found {value!r}")
    return [_number(v, f"{path}[{i}]") for i, v in enumerate(value)]


def _parse_vertices(value: Any, path: str) -> Polygon:
    if not isinstance(value, list) or len(value) < 3:
        raise ConfigError(f"{path}: expected a list of at least 3 [x, y] vertices, found {value!r}")
    return Polygon([_numbers(v, 2, f"{path}[{i}]") for i, v in enumerate(value)])


def _parse_rectangle(value: Any, path: str) -> Polygon:
    if isinstance(value, Mapping):
        return _parse_rotated_rectangle(value, path)
    x0, y0, x1, y1 = _numbers(value, 4, path)
    if not (x1 > x0 and y1 > y0):
        raise ConfigError(f"{path}: expected [x0, y0, x1, y1] with x1 > x0 and y1 > y0, found "
                          f"{value!r}")
    return Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def _parse_rotated_rectangle(value: Mapping[str, Any], path: str) -> Polygon:
    """``{center: [x, y], size: [w, h], rotation_deg: a}``: a w × h rectangle turned by a."""
    _check_keys(value, _ROTATED_RECT_KEYS, path)
    for key in ("center", "size"):
        if key not in value:
            raise ConfigError(f"{path}.{key}: missing required key")
    cx, cy = _numbers(value["center"], 2, f"{path}.center")
    w, h = _numbers(value["size"], 2, f"{path}.size")
    if not (w > 0 and h > 0):
        raise ConfigError(f"{path}.size: expected [w, h] with w > 0 and h > 0, found "
                          f"{value['size']!r}")
    rot = math.radians(_number(value.get("rotation_deg", 0.0), f"{path}.rotation_deg"))
    u = np.array([math.cos(rot), math.sin(rot)])  # the width's direction
    v = np.array([-math.sin(rot), math.cos(rot)])  # the height's direction
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    # vertex = c ± (w/2)·u ± (h/2)·v, counter-clockwise
    return Polygon([np.array([cx, cy]) + a * 0.5 * w * u + b * 0.5 * h * v for a, b in corners])


def _parse_regular(value: Any, path: str) -> Polygon:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{path}: expected a mapping with keys {', '.join(_REGULAR_KEYS)}")
    _check_keys(value, _REGULAR_KEYS, path)
    for key in ("center", "radius", "sides"):
        if key not in value:
            raise ConfigError(f"{path}.{key}: missing required key")
    cx, cy = _numbers(value["center"], 2, f"{path}.center")
    radius = _number(value["radius"], f"{path}.radius")
    if radius <= 0:
        raise ConfigError(f"{path}.radius: expected a number > 0, found {radius}")
    sides = value["sides"]
    if isinstance(sides, bool) or not isinstance(sides, int) or not 3 <= sides <= MAX_REGULAR_SIDES:
        raise ConfigError(
            f"{path}.sides: expected an integer in [3, {MAX_REGULAR_SIDES}], found {sides!r}"
        )
    rot = math.radians(_number(value.get("rotation_deg", 0.0), f"{path}.rotation_deg"))
    k = np.arange(sides)
    ang = rot + 2.0 * math.pi * k / sides  # vertex k at rotation + 2πk/n
    return Polygon(np.stack([cx + radius * np.cos(ang), cy + radius * np.sin(ang)], axis=1))


def _parse_shape(kind: str, value: Any, path: str) -> Polygon:
    if kind == "polygon":
        return _parse_vertices(value, path)
    if kind == "rectangle":
        return _parse_rectangle(value, path)
    return _parse_regular(value, path)


def _parse_region(value: Any, path: str) -> Polygon:
    if isinstance(value, Mapping):
        _check_keys(value, ("rectangle",), path)
        if "rectangle" not in value:
            raise ConfigError(f"{path}.rectangle: missing required key")
        return _parse_rectangle(value["rectangle"], f"{path}.rectangle")
    return _parse_vertices(value, path)


# --------------------------------------------------------------------------- loaders
def load_paper_map() -> WorldMap:
    """Load the paper's 180 × 120 in workspace (``setfusion/world/maps/paper.yaml``).

    Notes
    -----
    Paper section 5 and Figure 3 (the figure is not in the text: the layout is ours and is
    described in the YAML file). Area A: a corridor between two bars whose visible edges are
    parallel to the x axis; area B: obstacles of several orientations.
    """
    ref = resources.files("setfusion.world").joinpath("maps/paper.yaml")
    return WorldMap.from_dict(parse_yaml(ref.read_text(encoding="utf-8"), "paper.yaml"),
                              source="paper.yaml")


def random_map(
    rng: np.random.Generator,
    *,
    n_obstacles: int = 6,
    size: tuple[float, float] = (100.0, 80.0),
    boundary_visible: bool = True,
    max_sides: int = 7,
) -> WorldMap:
    """Draw a random map of non-overlapping obstacles in a rectangle (tests, benchmarks).

    Obstacles are random convex polygons (random regular polygons, randomly stretched and
    rotated) placed by rejection so that they do not overlap and stay inside the boundary.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    n_obstacles : int
        Number of obstacles wanted (fewer if they do not fit after many tries).
    size : (float, float)
        Width and height of the rectangular boundary with its corner at the origin.
    boundary_visible : bool
        Whether the boundary is a wall.
    max_sides : int
        Largest number of polygon sides (≥ 3).
    """
    w, h = (check_finite_scalar(v, "size") for v in size)
    if w <= 0 or h <= 0:
        raise ValidationError(f"size: expected two numbers > 0, found {size}")
    if max_sides < 3:
        raise ValidationError(f"max_sides: expected an integer >= 3, found {max_sides}")
    bnd = Polygon([(0, 0), (w, 0), (w, h), (0, h)])
    obs: list[Polygon] = []
    scale = 0.12 * min(w, h)
    for _ in range(200 * max(1, n_obstacles)):
        if len(obs) >= n_obstacles:
            break
        n = int(rng.integers(3, max_sides + 1))
        ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        rad = scale * rng.uniform(0.5, 1.5)
        pts = np.stack([np.cos(ang), np.sin(ang) * rng.uniform(0.4, 1.0)], axis=1) * rad
        rot = rng.uniform(0.0, 2.0 * math.pi)
        c, s = math.cos(rot), math.sin(rot)
        pts = pts @ np.array([[c, s], [-s, c]]) + rng.uniform([0, 0], [w, h])
        poly = shapely.convex_hull(shapely.MultiPoint(pts))
        if not isinstance(poly, Polygon) or poly.area < 1e-3 * scale * scale:
            continue
        if not bnd.buffer(-0.02 * min(w, h)).covers(poly):
            continue
        if any(poly.buffer(0.01 * min(w, h)).intersects(o) for o in obs):
            continue
        obs.append(poly)
    return WorldMap(bnd, obs, name="random", boundary_visible=boundary_visible)
