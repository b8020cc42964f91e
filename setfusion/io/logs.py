"""Which reader a path needs: a CARMEN log, a ROS 1 bag or a ROS 2 bag, by its content."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from ..errors import ConfigError
from .carmen import is_carmen, read_carmen
from .records import LaserLog
from .rosbag import read_rosbag

__all__ = ["log_format", "read_log"]

_ROS1_MAGIC = b"#ROSBAG V2.0"


def log_format(path: str | Path) -> Literal["carmen", "ros1", "ros2"] | None:
    """The format of a log by its content, or None (never raises).

    ``"ros2"`` for a directory with a ``metadata.yaml``, ``"ros1"`` for a file that starts as
    a ROS 1 bag, ``"carmen"`` for a CARMEN log (plain or gzip).
    """
    p = Path(path)
    if p.is_dir():
        return "ros2" if (p / "metadata.yaml").is_file() else None
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(_ROS1_MAGIC))
    except OSError:
        return None
    if head == _ROS1_MAGIC:
        return "ros1"
    return "carmen" if is_carmen(p) else None


def read_log(
    path: str | Path,
    *,
    scan_topic: str = "/scan",
    odom_topic: str | None = "/odom",
    reference_topic: str | None = None,
    laser: Literal["front", "rear"] = "front",
    max_range_m: float | None = None,
) -> LaserLog:
    """Read a CARMEN log or a ROS bag, whichever ``path`` holds.

    The topics are for bags (:func:`~setfusion.io.rosbag.read_rosbag`), ``laser`` and
    ``max_range_m`` for CARMEN logs (:func:`~setfusion.io.carmen.read_carmen`).

    Raises
    ------
    ConfigError
        A path that is none of the formats (or a ROS 1 bag not named ``*.bag``), or the
        reader's own errors.
    """
    p = Path(path)
    fmt = log_format(p)
    if fmt is None:
        raise ConfigError(f"{p}: expected a CARMEN log (.log, .log.gz), a ROS 1 bag (.bag) or "
                          "a ROS 2 bag directory, found none of these")
    if fmt == "carmen":
        return read_carmen(p, laser=laser, max_range_m=max_range_m)
    if fmt == "ros1" and p.suffix != ".bag":
        raise ConfigError(f"{p}: a ROS 1 bag: expected a name ending in .bag")
    return read_rosbag(p, scan_topic=scan_topic, odom_topic=odom_topic,
                       reference_topic=reference_topic)
