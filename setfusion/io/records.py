"""The one stream every log reader returns: timestamped scans, odometry and reference poses.

Units are the toolkit's: inches and radians (a reader converts metres with
:data:`setfusion.world.rosmap.INCHES_PER_METRE`), times in seconds. A :class:`LaserLog` holds

* ``scans``: one :class:`LogScan` per laser scan read, in time order, each with the odometry
  and the reference pose of the robot at the scan's time (``None`` where the log has none);
* ``odometry`` and ``reference``: every odometry and reference record read, as
  :class:`PoseTrack` s;
* ``counts``: how many lines or messages of each kind were read, used, skipped or not
  understood, and ``notes``: one line per choice the reader made that the user should know
  (the maximum range it took, a parameter it applied, records it set aside). Nothing is
  dropped without being counted here.

:attr:`LaserLog.odometry_is_reference` flags a log whose odometry equals its reference poses
at every scan (the corrected CARMEN logs: their odometry fields hold the corrected pose), with
the one-line :attr:`LaserLog.odometry_note`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._typing import ArrayLike, FloatArray, Pose
from ..errors import ConfigError
from ..sets import wrap_angle
from ..world.laser import Scan

__all__ = ["MAX_POSES", "MAX_SCANS", "LaserLog", "LogScan", "PoseTrack"]

MAX_SCANS = 500_000
"""At most this many scans in one log (a few GB of memory; the Radish logs hold < 30,000)."""
MAX_POSES = 5_000_000
"""At most this many odometry or reference records in one log (about 160 MB)."""
SAME_POSE_TOLERANCE = 1e-9
"""Odometry equals the reference when every coordinate differs by at most this (in, rad)."""


@dataclass(frozen=True, eq=False)
class PoseTrack:
    """Timestamped poses, in time order.

    Attributes
    ----------
    times : ndarray, shape (N,)
        Seconds, non-decreasing.
    poses : ndarray, shape (N, 3)
        ``(x, y, θ)`` in inches and radians.
    """

    times: FloatArray
    poses: FloatArray

    @classmethod
    def from_records(cls, times: ArrayLike, poses: ArrayLike) -> PoseTrack:
        """A track from records in any order (sorted by time, stably)."""
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        order = np.argsort(t, kind="stable")
        t, p = t[order], p[order]
        t.setflags(write=False)
        p.setflags(write=False)
        return cls(t, p)

    def __len__(self) -> int:
        return int(self.times.shape[0])

    def at(self, time: float) -> Pose | None:
        """The pose at ``time``: linear between the two records around it, ``None`` outside.

        The heading turns along the shorter arc between the two records; a time equal to a
        record's gives that record (the first of equal times).
        """
        t = self.times
        if t.shape[0] == 0 or not t[0] <= time <= t[-1]:
            return None
        i = int(np.searchsorted(t, time, side="left"))
        if t[i] == time:
            return self.poses[i].copy()
        t0, t1 = t[i - 1], t[i]
        p0, p1 = self.poses[i - 1], self.poses[i]
        w = (time - t0) / (t1 - t0)  # w = (t − t₀)/(t₁ − t₀)
        xy = p0[:2] + w * (p1[:2] - p0[:2])  # p = p₀ + w (p₁ − p₀)
        th = p0[2] + w * float(wrap_angle(p1[2] - p0[2]))  # θ = θ₀ + w·wrap(θ₁ − θ₀)
        return np.array([xy[0], xy[1], float(wrap_angle(th))])


@dataclass(frozen=True, eq=False)
class LogScan:
    """One scan of a log, with the robot's poses at its time.

    Attributes
    ----------
    index : int
        Position among the log's scans (0, 1, …): what ``split`` even/odd selects by.
    time : float
        Seconds (the log's clock).
    scan : Scan
        Bearings, ranges (inches), validity, the laser's mount and range limits.
    odometry, reference : ndarray (3,) or None
        The robot's odometry pose and reference pose at ``time`` (inches, radians).
    """

    index: int
    time: float
    scan: Scan
    odometry: Pose | None
    reference: Pose | None


@dataclass(frozen=True, eq=False)
class LaserLog:
    """A laser log read into the toolkit's types (see the module docstring).

    Attributes
    ----------
    source : str
        The file or bag read.
    format : str
        ``"carmen"``, ``"ros1"`` or ``"ros2"``.
    scans : tuple of LogScan
        In time order.
    odometry, reference : PoseTrack
        Every odometry and reference record read (empty when the log has none).
    counts : mapping of str to int
        Lines or messages by kind (read, used, skipped, not understood).
    notes : tuple of str
        One line per choice the reader made, and per record kind it read but did not use.
    """

    source: str
    format: str
    scans: tuple[LogScan, ...]
    odometry: PoseTrack
    reference: PoseTrack
    counts: Mapping[str, int]
    notes: tuple[str, ...]

    def __post_init__(self) -> None:
        if not self.scans:
            raise ConfigError(f"{self.source}: expected laser scans, found none "
                              f"({self.count_line()})")

    def count_line(self) -> str:
        """The counts as one line, ``kind n, kind n, …``."""
        return ", ".join(f"{k} {v}" for k, v in self.counts.items())

    def _pose_differences(self) -> tuple[int, float, float]:
        """Scans with both poses, and the largest position and heading differences."""
        both = [(s.odometry, s.reference) for s in self.scans
                if s.odometry is not None and s.reference is not None]
        if not both:
            return 0, math.nan, math.nan
        o = np.array([b[0] for b in both])
        r = np.array([b[1] for b in both])
        return (len(both), float(np.max(np.abs(o[:, :2] - r[:, :2]))),
                float(np.max(np.abs(wrap_angle(o[:, 2] - r[:, 2])))))

    @property
    def odometry_is_reference(self) -> bool:
        """Whether the odometry equals the reference pose at every scan (no raw odometry)."""
        n, dxy, dth = self._pose_differences()
        return (n == len(self.scans) and dxy <= SAME_POSE_TOLERANCE
                and dth <= SAME_POSE_TOLERANCE)

    @property
    def odometry_note(self) -> str:
        """One line on how the odometry relates to the reference poses."""
        n, dxy, dth = self._pose_differences()
        total = len(self.scans)
        if n == 0:
            return (f"no scan has both an odometry and a reference pose (of {total}): odometry "
                    "and reference cannot be compared")
        diff = f"max difference {dxy:.3g} in, {math.degrees(dth):.3g} deg"
        if self.odometry_is_reference:
            return (f"odometry equals the reference poses at all {total} scans ({diff}): the "
                    "log holds no raw odometry")
        return f"odometry differs from the reference poses ({n} of {total} scans, {diff})"
