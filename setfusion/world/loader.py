"""Loading a map file of either format: a polygon map or a ROS ``map_server`` map.

:func:`load_map` reads the YAML once, as untrusted input, and dispatches on its keys
(:func:`setfusion.world.rosmap.is_ros_map`): a ROS map goes through :class:`MapOptions`
(the ring import of :func:`setfusion.world.rosmap.load_ros_map`, or the line map of
:func:`setfusion.world.linemap.grid_line_map`), anything else to
:meth:`setfusion.world.maps.WorldMap.from_dict` (the schema of :mod:`setfusion.world.maps`),
read as drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, ValidationError
from ..yamlio import load_yaml
from .linemap import grid_line_map
from .maps import WorldMap
from .rosmap import INCHES_PER_METRE, is_ros_map, load_ros_map, read_occupancy

__all__ = ["MapOptions", "load_map"]


@dataclass(frozen=True)
class MapOptions:
    """How a ROS map becomes the world model (a polygon map is read as drawn).

    Attributes
    ----------
    min_obstacle_area : float
        Speckle filter: obstacles (holes of the free region) of a smaller area (in²) are
        dropped; they become free space for the ray casting, the estimator and the collision
        model alike. Default 0 (none dropped).
    simplify : float
        The ring import's Douglas–Peucker tolerance (cells, ``[0, 1]``), when ``line_tolerance``
        is ``None``.
    line_tolerance : float, optional
        Build the line map instead (:func:`setfusion.world.linemap.grid_line_map`): wall lines
        merged at this Douglas–Peucker tolerance (cells), with a computed map error ε.
    free_point : (float, float), optional
        Region selection: the free region (inches, map frame) that holds this point; default
        the largest one.
    """

    min_obstacle_area: float = 0.0
    simplify: float = 0.5
    line_tolerance: float | None = None
    free_point: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        a = self.min_obstacle_area
        if not (isinstance(a, (int, float)) and math.isfinite(a) and a >= 0.0):
            raise ValidationError(f"min_obstacle_area: expected a number >= 0 (in²), found {a!r}")


def load_map(path: str | Path, options: MapOptions | None = None) -> WorldMap:
    """Load a map from a YAML file: a polygon map, or a ROS ``map_server`` map.

    The file is read as untrusted input by :func:`setfusion.yamlio.load_yaml` (size and depth
    bounded, duplicate keys and aliases refused). A YAML with ``image`` and ``resolution`` is a
    ROS map, imported with ``options`` (default :class:`MapOptions`: rings at half a cell,
    nothing dropped); any other is a polygon map (schema in :mod:`setfusion.world.maps`),
    which ``options`` do not change.

    Raises
    ------
    ConfigError
        Unreadable, oversized or non-UTF-8 file, YAML syntax error, duplicate key, alias, or a
        schema/validation error (with the key path), prefixed by the file name for a ROS map.
    """
    p = Path(path)
    data = load_yaml(p)
    if not is_ros_map(data):
        return WorldMap.from_dict(data, source=str(p))
    opts = MapOptions() if options is None else options
    if opts.line_tolerance is None:
        return load_ros_map(p, free_point=opts.free_point, simplify=opts.simplify,
                            min_obstacle_area=opts.min_obstacle_area)
    grid = read_occupancy(p)
    try:
        cell_in2 = (grid.resolution * INCHES_PER_METRE) ** 2  # one cell's area (in²)
        return grid_line_map(grid, tolerance=opts.line_tolerance,
                             min_hole_area=opts.min_obstacle_area / cell_in2,
                             name=p.stem or "ros_map",
                             free_point=opts.free_point).world
    except (ConfigError, ValidationError) as exc:
        raise ConfigError(f"{p}: {exc}") from exc
