"""Read ROS 1 and ROS 2 bags through ``rosbags`` (pure Python, no ROS install); write ROS 2 bags.

Topics (metres, radians, ROS conventions):

* the scan topic (default ``/scan``), ``sensor_msgs/LaserScan``: bearings ``angle_min +
  i·angle_increment``; a reading is a return iff finite, positive and in
  ``[range_min, range_max)`` (:meth:`setfusion.world.laser.Scan.from_readings`);
* the odometry topic (default ``/odom``; ``None`` for none), ``nav_msgs/Odometry``;
* a reference topic (default none), ``geometry_msgs/PoseStamped`` or ``nav_msgs/Odometry``.

A pose's heading is the yaw of its quaternion, ``atan2(2(w z + x y), 1 − 2(y² + z²))``. Times
are the messages' header stamps (the bag's record time where a stamp is zero); the scans keep
the bag's order (its record times). Each scan takes
the odometry and reference poses at its time, interpolated between the records around it
(:meth:`~setfusion.io.records.PoseTrack.at`); a scan outside a track's time span has none, and
is counted (``scans without odometry``, ``scans without reference``).

The laser's mount is the chain of ``/tf_static`` transforms from the odometry's
``child_frame_id`` (the robot's base frame) to the scan's ``frame_id``, flattened to the plane
(translation x, y and the yaw); without such a chain the laser is taken at the robot's origin,
and a note says so. A bag without an asked topic, or with one of another type, is refused with
the list of its topics.

:func:`carmen_to_rosbag2` writes a CARMEN log as a ROS 2 bag that reads back to the same
stream: ``/scan``, ``/odom`` (the odometry at each scan), a reference topic (the reference pose
at each scan) and ``/tf_static`` (the mount).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .._typing import FloatArray
from ..errors import ConfigError
from ..world.laser import Scan
from ..world.odometry import compose_pose
from ..world.rosmap import INCHES_PER_METRE
from .carmen import read_carmen
from .records import MAX_POSES, MAX_SCANS, LaserLog, LogScan, PoseTrack

__all__ = ["carmen_to_rosbag2", "read_rosbag", "yaw_of"]

_SCAN = "sensor_msgs/msg/LaserScan"
_ODOM = "nav_msgs/msg/Odometry"
_POSE = "geometry_msgs/msg/PoseStamped"
_TF = "tf2_msgs/msg/TFMessage"
_TF_STATIC = "/tf_static"
_MAX_TF_DEPTH = 16


def yaw_of(x: float, y: float, z: float, w: float) -> float:
    """The yaw of the quaternion ``(x, y, z, w)``: ``atan2(2(w z + x y), 1 − 2(y² + z²))``."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _pose2d(position: Any, orientation: Any) -> tuple[float, float, float]:
    """A ROS position and quaternion as ``(x, y, yaw)`` in metres and radians."""
    o = orientation
    return (float(position.x), float(position.y), yaw_of(o.x, o.y, o.z, o.w))


def _stamp(msg: Any, record_ns: int) -> float:
    """The header stamp (seconds), or the bag's record time where the stamp is zero."""
    st = msg.header.stamp
    return st.sec + st.nanosec * 1e-9 if (st.sec or st.nanosec) else record_ns * 1e-9


def _normal(msgtype: str | None) -> str:
    """``pkg/msg/Name`` for ``pkg/Name`` or ``pkg/msg/Name``."""
    if msgtype is None:
        return ""
    pkg, _, name = msgtype.rpartition("/")
    return f"{pkg.split('/')[0]}/msg/{name}"


def _topic_list(topics: dict[str, Any]) -> str:
    return ", ".join(f"{t} ({_normal(i.msgtype)}, {i.msgcount})" for t, i in sorted(topics.items()))


def _mount(tf: dict[str, tuple[str, tuple[float, float, float]]], base: str | None,
           frame: str) -> tuple[float, float, float] | None:
    """The pose of ``frame`` in ``base`` (metres) by the static transforms, or None."""
    pose = np.zeros(3)
    node = frame
    for _ in range(_MAX_TF_DEPTH):
        if node == base:
            return (float(pose[0]), float(pose[1]), float(pose[2]))
        if node not in tf:
            return (float(pose[0]), float(pose[1]), float(pose[2])) if base is None and \
                node != frame else None
        parent, local = tf[node]
        pose = compose_pose(np.array(local), pose)  # parent ← node ← … ← frame
        node = parent
    return None


def read_rosbag(
    path: str | Path,
    *,
    scan_topic: str = "/scan",
    odom_topic: str | None = "/odom",
    reference_topic: str | None = None,
) -> LaserLog:
    """Read a ROS 1 bag (``.bag`` file) or ROS 2 bag (directory) (module docstring).

    Raises
    ------
    ConfigError
        Not a bag; a missing topic or one of another type (the message lists the bag's
        topics); a scan without beams; too many messages.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    p = Path(path)
    src = str(p)
    wanted = {"scan": (scan_topic, (_SCAN,)), "odometry": (odom_topic, (_ODOM,)),
              "reference": (reference_topic, (_POSE, _ODOM))}
    counts: Counter[str] = Counter()
    notes: list[str] = []
    scans: list[tuple[float, Any]] = []
    tracks: dict[str, tuple[list[float], list[tuple[float, float, float]]]] = {
        "odometry": ([], []), "reference": ([], [])}
    tf: dict[str, tuple[str, tuple[float, float, float]]] = {}
    base: str | None = None
    try:
        with AnyReader([p], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            topics = reader.topics
            for role, (topic, types) in wanted.items():
                if topic is None:
                    continue
                if topic not in topics:
                    raise ConfigError(f"{src}: {role} topic {topic}: not in the bag; its "
                                      f"topics: {_topic_list(topics)}")
                if _normal(topics[topic].msgtype) not in types:
                    raise ConfigError(
                        f"{src}: {role} topic {topic}: expected {' or '.join(types)}, found "
                        f"{_normal(topics[topic].msgtype)}")
            role_of = {topic: role for role, (topic, _) in wanted.items() if topic is not None}
            read = set(role_of) | ({_TF_STATIC} if _TF_STATIC in topics else set())
            for t in sorted(set(topics) - read):
                notes.append(f"topic {t}: {topics[t].msgcount} messages not read")
            conns = [c for c in reader.connections if c.topic in read]
            for conn, record_ns, raw in reader.messages(connections=conns):
                counts[f"messages {conn.topic}"] += 1
                msg: Any = reader.deserialize(raw, conn.msgtype)
                if conn.topic == _TF_STATIC and _normal(conn.msgtype) == _TF:
                    for t in msg.transforms:
                        tr = t.transform
                        tf[t.child_frame_id] = (t.header.frame_id,
                                                _pose2d(tr.translation, tr.rotation))
                    continue
                role = role_of[conn.topic]
                time = _stamp(msg, record_ns)
                if role == "scan":
                    scans.append((time, msg))
                    if len(scans) > MAX_SCANS:
                        raise ConfigError(f"{src}: expected at most {MAX_SCANS} scans, found "
                                          "more")
                    continue
                pose = msg.pose.pose if _normal(conn.msgtype) == _ODOM else msg.pose
                if role == "odometry" and base is None:
                    base = msg.child_frame_id or None
                times, poses = tracks[role]
                times.append(time)
                poses.append(_pose2d(pose.position, pose.orientation))
                if len(times) > MAX_POSES:
                    raise ConfigError(f"{src}: expected at most {MAX_POSES} {role} messages, "
                                      "found more")
    except AnyReaderError as exc:
        raise ConfigError(f"{src}: cannot read the bag ({exc})") from exc
    k = INCHES_PER_METRE
    track = {role: PoseTrack.from_records(t, [(x * k, y * k, th) for x, y, th in ps])
             for role, (t, ps) in tracks.items()}
    return LaserLog(src, "ros1" if p.suffix == ".bag" else "ros2",
                    _log_scans(scans, track, tf, base, counts, notes, src),
                    track["odometry"], track["reference"], dict(counts), tuple(notes))


def _log_scans(scans: list[tuple[float, Any]], track: dict[str, PoseTrack],
               tf: dict[str, tuple[str, tuple[float, float, float]]], base: str | None,
               counts: Counter[str], notes: list[str], src: str) -> tuple[LogScan, ...]:
    """The scans in the bag's order, each with its poses and its mount."""
    k = INCHES_PER_METRE
    mounts: dict[str, tuple[float, float, float]] = {}
    out = []
    for i, (time, msg) in enumerate(scans):
        frame = msg.header.frame_id
        if frame not in mounts:
            m = _mount(tf, base, frame)
            if m is None:
                notes.append(f"no /tf_static chain from {base or 'the robot base'} to {frame}: "
                             "the laser is taken at the robot's origin")
                m = (0.0, 0.0, 0.0)
            mounts[frame] = (m[0] * k, m[1] * k, m[2])
        n = len(msg.ranges)
        if n == 0:
            raise ConfigError(f"{src}: scan {i} at {time:.6f} s: expected ranges, found none")
        angles: FloatArray = float(msg.angle_min) + float(msg.angle_increment) * np.arange(n)
        scan = Scan.from_readings(angles, k * np.asarray(msg.ranges, dtype=np.float64),
                                  min_range=max(k * float(msg.range_min), 0.0),
                                  max_range=k * float(msg.range_max), mount=mounts[frame])
        odo, ref = track["odometry"].at(time), track["reference"].at(time)
        counts["scans without odometry"] += odo is None
        counts["scans without reference"] += ref is None
        out.append(LogScan(i, time, scan, odo, ref))
    counts["scans"] = len(out)
    return tuple(out)


def _ros_pose(types: Any, pose: Iterable[float]) -> Any:
    """A ``geometry_msgs/Pose`` (metres) from ``(x, y, θ)`` in inches and radians."""
    x, y, th = pose
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=x / INCHES_PER_METRE,
                                                  y=y / INCHES_PER_METRE, z=0.0),
        orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(th / 2),
                                                          w=math.cos(th / 2)))


def carmen_to_rosbag2(
    log_path: str | Path,
    bag_dir: str | Path,
    *,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    reference_topic: str = "/reference",
    max_range_m: float | None = None,
) -> Path:
    """Write a CARMEN log as a ROS 2 bag directory (which must not exist yet).

    The log is read by :func:`~setfusion.io.carmen.read_carmen`; each scan becomes a
    ``LaserScan`` on ``scan_topic`` (no-return beams as ``inf``, ``range_max`` the log's
    maximum range), its odometry an ``Odometry`` on ``odom_topic`` and its reference pose a
    ``PoseStamped`` on ``reference_topic``, all stamped with the scan's time and recorded in
    the log's order (a record time is at least 1 ns after the one before); ``/tf_static``
    holds ``base_link → laser`` (the first scan's mount: a CARMEN log's laser has one).
    :func:`read_rosbag` with these topics gives back the same scans and poses (to float32
    precision for the bearings and ranges).

    Returns
    -------
    Path
        ``bag_dir``.
    """
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    log = read_carmen(log_path, max_range_m=max_range_m)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    out = Path(bag_dir)

    def header(time: float, frame: str) -> Any:
        sec, nanosec = divmod(round(time * 1e9), 1_000_000_000)
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame)

    with Writer(out, version=9) as w:
        c_scan = w.add_connection(scan_topic, _SCAN, typestore=ts)
        c_odom = w.add_connection(odom_topic, _ODOM, typestore=ts)
        c_ref = w.add_connection(reference_topic, _POSE, typestore=ts)
        c_tf = w.add_connection(_TF_STATIC, _TF, typestore=ts)
        t0 = log.scans[0].time
        mx, my, mt = log.scans[0].scan.mount
        tf = T[_TF](transforms=[T["geometry_msgs/msg/TransformStamped"](
            header=header(t0, "base_link"), child_frame_id="laser",
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=mx / INCHES_PER_METRE,
                                                           y=my / INCHES_PER_METRE, z=0.0),
                rotation=_ros_pose(T, (0.0, 0.0, mt)).orientation))])
        w.write(c_tf, round(t0 * 1e9), ts.serialize_cdr(tf, _TF))
        zero6 = np.zeros(36)
        ns = round(t0 * 1e9)
        for s in log.scans:
            ns = max(ns + 1, round(s.time * 1e9))  # record times keep the log's order
            a = s.scan.angles
            step = float(a[1] - a[0]) if a.shape[0] > 1 else 0.0
            ranges = np.where(s.scan.valid, s.scan.ranges / INCHES_PER_METRE, math.inf)
            msg = T[_SCAN](header=header(s.time, "laser"), angle_min=float(a[0]),
                           angle_max=float(a[-1]), angle_increment=step, time_increment=0.0,
                           scan_time=0.0, range_min=s.scan.min_range / INCHES_PER_METRE,
                           range_max=s.scan.max_range / INCHES_PER_METRE,
                           ranges=ranges.astype(np.float32),
                           intensities=np.zeros(0, dtype=np.float32))
            w.write(c_scan, ns, ts.serialize_cdr(msg, _SCAN))
            if s.odometry is not None:
                odo = T[_ODOM](
                    header=header(s.time, "odom"), child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=_ros_pose(T, s.odometry), covariance=zero6),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=T["geometry_msgs/msg/Twist"](
                            linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                        covariance=zero6))
                w.write(c_odom, ns, ts.serialize_cdr(odo, _ODOM))
            if s.reference is not None:
                ref = T[_POSE](header=header(s.time, "map"), pose=_ros_pose(T, s.reference))
                w.write(c_ref, ns, ts.serialize_cdr(ref, _POSE))
    return out
