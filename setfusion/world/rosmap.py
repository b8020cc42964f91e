"""Import ROS ``map_server`` occupancy grids as polygon maps.

A ROS map is a YAML file naming an image (PGM or PNG) and how to read it::

    image: lab.pgm              # required: path, relative to the YAML file
    resolution: 0.05            # required: metres per pixel (> 0)
    origin: [-10.0, -10.0, 0.0] # required: pose (x, y, yaw) of the lower-left pixel, metres/rad
    negate: 0                   # optional (default 0): 1 swaps white and black
    occupied_thresh: 0.65       # optional (default 0.65): p > this is occupied
    free_thresh: 0.196          # optional (default 0.196): p < this is free
    mode: trinary               # optional (default trinary): trinary, scale or raw

Each pixel's occupancy is ``p = (255 − x)/255`` (``x/255`` with ``negate: 1``), ``x`` the mean of
the colour channels; in ``raw`` mode ``p = x/100`` and ``x > 100`` is unknown. A pixel is free
when ``p < free_thresh``, occupied when ``p > occupied_thresh`` and unknown otherwise (also when
a PNG's alpha is 0). **Unknown counts as an obstacle**: only cells known to be free are
navigable.

The free cells are traced by marching squares (contourpy, matplotlib's contour engine) into
polygons whose edges run along the pixels' edges (corners cut by at most half a cell), and the
connected free region that holds ``free_point`` (default: the largest) becomes the map: its
outer ring is the boundary (a wall), each of its holes an obstacle. Rings are simplified with
shapely's topology-preserving Douglas–Peucker at tolerance ``simplify × resolution`` (default
half a cell), so every simplified edge lies within one cell of the pixel boundary. Metres become
inches (the toolkit's unit). For a coarser map whose walls merge collinear pieces, with a
computed map error, see :func:`setfusion.world.linemap.grid_line_map`.

Both files are untrusted: the YAML is read by :func:`setfusion.yamlio.load_yaml` (at most
:data:`MAX_YAML_BYTES`, duplicate keys and aliases refused, unknown keys refused), the image
with Pillow (at
most :data:`MAX_PIXELS` pixels), and every error is a :class:`~setfusion.errors.ConfigError`
naming the file and the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient

from .._typing import BoolArray
from ..errors import ConfigError, ValidationError
from ..yamlio import load_yaml
from .maps import WorldMap

__all__ = [
    "INCHES_PER_METRE",
    "MAX_PIXELS",
    "MAX_YAML_BYTES",
    "OccupancyGrid",
    "is_ros_map",
    "load_ros_map",
    "occupancy_to_map",
    "read_occupancy",
]

INCHES_PER_METRE = 1.0 / 0.0254  # exact: 1 in = 25.4 mm
MAX_YAML_BYTES = 64 * 1024  # a map_server YAML is a few hundred bytes
MAX_PIXELS = 25_000_000  # 5000 × 5000 cells: 250 m × 250 m at 5 cm
_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode")
_MODES = ("trinary", "scale", "raw")


def is_ros_map(data: Any) -> bool:
    """Whether parsed YAML ``data`` is a ROS ``map_server`` map (``image`` and ``resolution``)."""
    return isinstance(data, Mapping) and "image" in data and "resolution" in data


class OccupancyGrid:
    """A classified occupancy grid in the map frame.

    Parameters
    ----------
    free : ndarray of bool, shape (H, W)
        ``free[r, c]``: the cell in image row ``r`` (0 at the top), column ``c`` is known free.
    resolution : float
        Cell size in metres (> 0).
    origin : (float, float, float)
        Pose ``(x, y, yaw)`` of the lower-left corner of the lower-left cell, metres and radians.
    """

    def __init__(
        self, free: BoolArray, resolution: float, origin: tuple[float, float, float]
    ) -> None:
        free = np.asarray(free)
        if free.ndim != 2 or free.dtype != np.bool_ or min(free.shape) < 1:
            raise ValidationError(f"free: expected a 2-D boolean array, found {free.shape}")
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValidationError(f"resolution: expected a number > 0, found {resolution}")
        self.free = free
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]), float(origin[2]))


def _number(data: Mapping[str, Any], key: str, default: float | None, src: str) -> float:
    if key not in data:
        if default is None:
            raise ConfigError(f"{src}: {key}: missing required key")
        return default
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{src}: {key}: expected a finite number, found {v!r}")
    return float(v)


def read_occupancy(path: str | Path) -> OccupancyGrid:
    """Read a ROS ``map_server`` YAML and its image into an :class:`OccupancyGrid`.

    Raises
    ------
    ConfigError
        Naming the file and the key: unreadable or oversized file, unknown or missing key, a
        value out of range, an image that cannot be decoded or has more than
        :data:`MAX_PIXELS` pixels.
    """
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    src = str(p)
    data = load_yaml(p, max_bytes=MAX_YAML_BYTES)  # untrusted: size, depth, duplicates, aliases
    if not isinstance(data, Mapping):
        raise ConfigError(f"{src}: expected a mapping, found {type(data).__name__}")
    for key in data:
        if key not in _KEYS:
            raise ConfigError(f"{src}: {key}: unknown key (expected one of {', '.join(_KEYS)})")
    image = data.get("image")
    if not isinstance(image, str) or not image:
        raise ConfigError(f"{src}: image: expected a file name, found {image!r}")
    resolution = _number(data, "resolution", None, src)
    if resolution <= 0:
        raise ConfigError(f"{src}: resolution: expected a number > 0 (m/cell), found {resolution}")
    origin = data.get("origin")
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in origin
        )
    ):
        raise ConfigError(f"{src}: origin: expected [x, y, yaw] (3 numbers), found {origin!r}")
    negate = data.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise ConfigError(f"{src}: negate: expected 0 or 1, found {negate!r}")
    occ = _number(data, "occupied_thresh", 0.65, src)
    free_t = _number(data, "free_thresh", 0.196, src)
    if not (0.0 <= free_t <= occ <= 1.0):
        raise ConfigError(
            f"{src}: free_thresh, occupied_thresh: expected 0 <= free_thresh <= occupied_thresh "
            f"<= 1, found {free_t} and {occ}"
        )
    mode = data.get("mode", "trinary")
    if mode not in _MODES:
        raise ConfigError(f"{src}: mode: expected one of {', '.join(_MODES)}, found {mode!r}")

    img_path = Path(image) if Path(image).is_absolute() else p.parent / image
    try:
        with Image.open(img_path) as im:
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise ConfigError(
                    f"{src}: image: expected at most {MAX_PIXELS} pixels, found {w} x {h}"
                )
            has_alpha = im.mode in ("LA", "RGBA", "PA") or "transparency" in im.info
            px = np.asarray(im.convert("RGBA" if has_alpha else "L"), dtype=np.float64)
    except (OSError, UnidentifiedImageError, Image.DecompressionBombError) as exc:
        raise ConfigError(f"{src}: image: cannot read {img_path} ({exc})") from exc
    alpha = px[..., 3] if has_alpha else None
    x = px[..., :3].mean(axis=-1) if has_alpha else px
    if mode == "raw":
        prob = x / 100.0  # raw: the pixel is the occupancy in percent
        unknown = x > 100.0
    else:
        prob = x / 255.0 if negate else (255.0 - x) / 255.0  # p = (255 − x)/255
        unknown = np.zeros(x.shape, dtype=bool)
    if alpha is not None:
        unknown |= alpha == 0.0
    free = (prob < free_t) & ~unknown  # occupied (p > occupied_thresh) and unknown: obstacles
    return OccupancyGrid(free, resolution, (float(origin[0]), float(origin[1]), float(origin[2])))


def _free_polygons(free: BoolArray) -> list[Polygon]:
    """Free regions of a grid as polygons in cell units (x = column, y = rows from the bottom)."""
    from contourpy import FillType, contour_generator

    h, w = free.shape
    z = np.zeros((h + 2, w + 2))
    z[1:-1, 1:-1] = free[::-1, :]  # flip rows so that y grows upwards; a 1-cell obstacle frame
    xs = np.arange(w + 2) - 0.5  # cell centres: cell c spans [c, c + 1] in x
    ys = np.arange(h + 2) - 0.5
    gen = contour_generator(xs, ys, z, fill_type=FillType.OuterOffset, corner_mask=False)
    filled = gen.filled(0.5, 1.5)  # OuterOffset: (points, offsets) per outer ring
    points, offsets = filled[0], filled[1]
    polys = []
    for pts_any, offs_any in zip(points, offsets, strict=True):
        pts, offs = np.asarray(pts_any), np.asarray(offs_any)
        rings = [pts[offs[i] : offs[i + 1]] for i in range(len(offs) - 1)]
        poly = Polygon(rings[0], rings[1:])
        if not poly.is_valid:
            poly = shapely.make_valid(poly)
        polys.extend(_polygons_of(poly))
    return polys


def _polygons_of(geom: shapely.Geometry) -> list[Polygon]:
    if isinstance(geom, Polygon):
        return [geom] if geom.area > 0 else []
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if g.area > 0]
    if hasattr(geom, "geoms"):
        return [g for part in geom.geoms for g in _polygons_of(part)]
    return []


def occupancy_to_map(
    grid: OccupancyGrid,
    *,
    name: str = "ros_map",
    free_point: tuple[float, float] | None = None,
    simplify: float = 0.5,
    configurations: Mapping[str, Any] | None = None,
    robot_radius: float | None = None,
    min_obstacle_area: float = 0.0,
) -> WorldMap:
    """Turn an occupancy grid into a :class:`~setfusion.world.maps.WorldMap` in inches.

    Parameters
    ----------
    grid : OccupancyGrid
        The classified grid (unknown cells are not free).
    name : str
        Map name.
    free_point : (float, float), optional
        A point (inches, map frame) inside the free region to keep; default: the largest one.
    simplify : float
        Douglas–Peucker tolerance in cells (``0 <= simplify <= 1``; default half a cell).
    configurations : mapping, optional
        Named poses ``(x, y, θ)`` in inches and radians, as for :class:`WorldMap`.
    robot_radius : float, optional
        As for :class:`WorldMap`.
    min_obstacle_area : float
        Obstacles (holes of the free region) of a smaller area (in²) are dropped as speckle
        (default 0: none). A dropped obstacle is free space for everything: the ray casting,
        the estimator and the collision model.

    Returns
    -------
    WorldMap
        Boundary = the free region's outer ring (visible: it is a wall or unknown space),
        obstacles = its holes, named ``obstacle0``, ...

    Notes
    -----
    Accuracy against the polygons that were rasterized (measured in ``tests/test_rosmap.py``):
    away from the vertices, edges are recovered within one cell; a vertex sharper than 90°
    loses up to one cell of its tip in the raster itself, so whole rings are within
    ``1 + simplify`` cells (Douglas–Peucker moves no point by more than its tolerance).
    """
    if not (0.0 <= simplify <= 1.0):
        raise ValidationError(f"simplify: expected a number in [0, 1] (cells), found {simplify}")
    if not (math.isfinite(min_obstacle_area) and min_obstacle_area >= 0.0):
        raise ValidationError(
            f"min_obstacle_area: expected a number >= 0 (in²), found {min_obstacle_area}")
    regions = _free_polygons(grid.free)
    if not regions:
        raise ConfigError("image: expected at least one free cell, found none")
    scale = grid.resolution * INCHES_PER_METRE  # inches per cell
    ox, oy, yaw = grid.origin
    c, s = math.cos(yaw), math.sin(yaw)
    # cell units -> inches in the map frame: X = o + R(yaw)·(scale·u)
    matrix = [scale * c, -scale * s, scale * s, scale * c, ox * INCHES_PER_METRE,
              oy * INCHES_PER_METRE]
    regions = [shapely.affinity.affine_transform(r, matrix) for r in regions]
    if free_point is not None:
        pt = Point(float(free_point[0]), float(free_point[1]))
        chosen = [r for r in regions if r.covers(pt)]
        if not chosen:
            raise ValidationError(
                f"free_point: expected a point in a free region, found {tuple(free_point)}"
            )
        region = chosen[0]
    else:
        region = max(regions, key=lambda r: r.area)
    if simplify > 0:
        region = region.simplify(simplify * scale, preserve_topology=True)
    region = _polygons_of(shapely.make_valid(region)) if not region.is_valid else [region]
    region = orient(max(region, key=lambda r: r.area), sign=1.0)
    boundary = Polygon(region.exterior)
    obstacles = [orient(Polygon(ring), sign=1.0) for ring in region.interiors]
    obstacles = [o for o in obstacles if o.is_valid and o.area > max(0.0, min_obstacle_area)]
    return WorldMap(
        boundary,
        obstacles,
        name=name,
        boundary_visible=True,
        configurations=configurations,
        robot_radius=robot_radius,
    )


def load_ros_map(
    path: str | Path,
    *,
    name: str | None = None,
    free_point: tuple[float, float] | None = None,
    simplify: float = 0.5,
    configurations: Mapping[str, Any] | None = None,
    robot_radius: float | None = None,
    min_obstacle_area: float = 0.0,
) -> WorldMap:
    """Load a ROS ``map_server`` map (YAML + PGM/PNG) as a polygon map in inches.

    Parameters
    ----------
    path : str or Path
        The map's YAML file (format in the module docstring).
    name : str, optional
        Map name (default: the YAML file's stem).
    free_point, simplify, configurations, robot_radius, min_obstacle_area
        As for :func:`occupancy_to_map`.

    Raises
    ------
    ConfigError
        A bad file or key (see :func:`read_occupancy`), prefixed by the file name; also a
        map that fails validation.
    """
    grid = read_occupancy(path)
    try:
        return occupancy_to_map(
            grid,
            name=name or Path(path).stem or "ros_map",
            free_point=free_point,
            simplify=simplify,
            configurations=configurations,
            robot_radius=robot_radius,
            min_obstacle_area=min_obstacle_area,
        )
    except (ConfigError, ValidationError) as exc:
        raise ConfigError(f"{path}: {exc}") from exc

