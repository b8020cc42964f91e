"""An occupancy map from a laser log: ``python -m experiments map-from-log LOG --out DIR``.

The log (a CARMEN log or a ROS 1/2 bag, :func:`setfusion.io.read_log`) gives scans and the
robot's reference pose at each; :func:`setfusion.world.occupancy.build_occupancy` counts the
hits and ray-carved misses of the scans of the chosen split at their reference poses, and the
grid is written as a ROS ``map_server`` map (``map.yaml`` + ``map.pgm``, which
:func:`setfusion.world.rosmap.load_ros_map` reads back), with

* ``map.png``: the grid (occupied black, free white, unknown grey) and the reference poses of
  the scans used;
* ``map.json``: the log, the split, the grid's size and cell counts, the scans read, in the
  split, used and without a reference pose, the reader's own counts and notes, the time of
  each stage, the command and the provenance.

``--split even`` builds the map from the even-numbered scans only, so that the odd ones can be
replayed (:mod:`experiments.replay`) against a map that does not contain them. A log without
any reference pose is refused (:class:`~setfusion.errors.ConfigError`): a map needs the poses
the scans were taken at.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from setfusion.errors import ConfigError
from setfusion.io import LaserLog, read_log
from setfusion.world.occupancy import FREE, OCCUPIED, UNKNOWN, build_occupancy, split_indices

from .provenance import provenance
from .report import write_json

__all__ = ["LogTopics", "build_log_map", "read_replay_log", "reference_poses"]

Split = Literal["even", "odd", "all"]


@dataclass(frozen=True)
class LogTopics:
    """The topics of a bag (ignored for a CARMEN log): scan, odometry (or none), reference.

    Attributes
    ----------
    scan : str
        The ``sensor_msgs/LaserScan`` topic.
    odometry, reference : str or None
        The odometry and reference pose topics; ``None`` (also given as ``""`` or ``"none"``)
        for none.
    """

    scan: str = "/scan"
    odometry: str | None = "/odom"
    reference: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "odometry", _topic(self.odometry))
        object.__setattr__(self, "reference", _topic(self.reference))


def _topic(name: str | None) -> str | None:
    return None if name is None or name.strip().lower() in ("", "none") else name


def read_replay_log(path: str | Path, topics: LogTopics | None = None) -> LaserLog:
    """Read a CARMEN log or a ROS bag (:func:`setfusion.io.read_log`) with ``topics``.

    Raises
    ------
    ConfigError
        A path that is none of the formats, a bag without the topics (the message lists its
        topics), or the reader's other refusals.
    """
    t = topics if topics is not None else LogTopics()
    return read_log(path, scan_topic=t.scan, odom_topic=t.odometry, reference_topic=t.reference)


def reference_poses(log: LaserLog) -> np.ndarray:
    """The reference pose of each scan, shape (N, 3), NaN where the log has none."""
    return np.array([s.reference if s.reference is not None else np.full(3, np.nan)
                     for s in log.scans], dtype=np.float64)


def _no_reference(log: LaserLog) -> ConfigError:
    hint = (" (a bag's reference poses come from --reference-topic)"
            if log.format in ("ros1", "ros2") else "")
    return ConfigError(f"{log.source}: expected reference poses, found none in its "
                       f"{len(log.scans)} scans{hint}")


def build_log_map(
    log_path: str | Path,
    out_dir: str | Path,
    *,
    resolution_m: float = 0.05,
    split: Split = "all",
    topics: LogTopics | None = None,
    argv: Sequence[str] = (),
) -> dict[str, Any]:
    """Build the occupancy map of a log and write it into ``out_dir`` (module docstring).

    Parameters
    ----------
    log_path : str or Path
        The log.
    out_dir : str or Path
        Where ``map.yaml``, ``map.pgm``, ``map.png`` and ``map.json`` go (it must exist).
    resolution_m : float
        Cell size (metres).
    split : {"even", "odd", "all"}
        Which scans (by position in the log) make the map.
    topics : LogTopics, optional
        A bag's topics.
    argv : sequence of str
        The command, recorded in ``map.json``.

    Returns
    -------
    dict
        The content of ``map.json``.

    Raises
    ------
    ConfigError
        A log that cannot be read or has no reference pose; a bad resolution or split (also
        a grid too large for the resolution).
    """
    from setfusion.errors import ValidationError

    from .replay_plots import save_log_map_figure

    out = Path(out_dir)
    t0 = time.perf_counter()
    log = read_replay_log(log_path, topics)
    t_read = time.perf_counter()
    poses = reference_poses(log)
    has_ref = np.isfinite(poses).all(axis=1)
    if not has_ref.any():
        raise _no_reference(log)
    try:
        chosen = split_indices(len(log.scans), split)
        counts = build_occupancy([s.scan for s in log.scans], poses,
                                 resolution_m=resolution_m, split=split)
    except ValidationError as exc:
        raise ConfigError(f"--resolution-m, --split: {exc}") from None
    t_build = time.perf_counter()
    yaml_path = counts.write_ros_map(out)
    img = counts.trinary()
    used = chosen[has_ref[chosen]]
    save_log_map_figure(out / "map.png", img, counts.resolution, counts.origin, poses[used],
                        title=f"{Path(log.source).name}: {split} scans ({len(used)}), "
                              f"{counts.resolution:g} m cells")
    t_write = time.perf_counter()
    h, w = img.shape
    data = {
        "log": log.source,
        "format": log.format,
        "split": split,
        "map": str(yaml_path),
        "resolution_m": counts.resolution,
        "origin_m": list(counts.origin),
        "size_cells": {"width": w, "height": h},
        "cells": {"occupied": int(np.count_nonzero(img == OCCUPIED)),
                  "free": int(np.count_nonzero(img == FREE)),
                  "unknown": int(np.count_nonzero(img == UNKNOWN))},
        "scans": {"read": len(log.scans), "in_split": int(chosen.shape[0]),
                  "used": counts.scans_used,
                  "without_reference": int(chosen.shape[0] - used.shape[0])},
        "beams_used": int(sum(log.scans[i].scan.angles.shape[0] for i in used)),
        "log_counts": dict(log.counts),
        "log_notes": list(log.notes),
        "seconds": {"read": t_read - t0, "build": t_build - t_read, "write": t_write - t_build,
                    "total": t_write - t0},
        "command": list(argv),
        "provenance": provenance(),
    }
    write_json(out / "map.json", data)
    return data
