"""Loading a map file of either format: a polygon map or a ROS ``map_server`` map.

:func:`load_map` reads the YAML once, as untrusted input, and dispatches on its keys
(:func:`setfusion.world.rosmap.is_ros_map`): a ROS map goes to
:func:`setfusion.world.rosmap.load_ros_map`, anything else to
:meth:`setfusion.world.maps.WorldMap.from_dict` (the schema of :mod:`setfusion.world.maps`).
"""

from __future__ import annotations

from pathlib import Path

from ..yamlio import load_yaml
from .maps import WorldMap
from .rosmap import is_ros_map, load_ros_map

__all__ = ["load_map"]


def load_map(path: str | Path) -> WorldMap:
    """Load a map from a YAML file: a polygon map, or a ROS ``map_server`` map.

    The file is read as untrusted input by :func:`setfusion.yamlio.load_yaml` (size and depth
    bounded, duplicate keys and aliases refused). A YAML with ``image`` and ``resolution`` is a
    ROS map (:func:`~setfusion.world.rosmap.load_ros_map`); any other is a polygon map (schema
    in :mod:`setfusion.world.maps`).

    Raises
    ------
    ConfigError
        Unreadable, oversized or non-UTF-8 file, YAML syntax error, duplicate key, alias, or a
        schema/validation error (with the key path).
    """
    p = Path(path)
    data = load_yaml(p)
    if is_ros_map(data):
        return load_ros_map(p)
    return WorldMap.from_dict(data, source=str(p))
