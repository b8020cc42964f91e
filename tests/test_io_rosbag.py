"""ROS 1 and ROS 2 bags in (through rosbags), and CARMEN logs out as ROS 2 bags."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation
from test_io_carmen import room_path, room_ranges, world_points, write_flaser_log

from setfusion.errors import ConfigError
from setfusion.io import carmen_to_rosbag2, log_format, read_carmen, read_log, read_rosbag, yaw_of
from setfusion.sets import wrap_angle
from setfusion.world import compose_pose
from setfusion.world.rosmap import INCHES_PER_METRE

K = INCHES_PER_METRE
SCAN = "sensor_msgs/msg/LaserScan"
ODOM = "nav_msgs/msg/Odometry"
POSE = "geometry_msgs/msg/PoseStamped"
TF = "tf2_msgs/msg/TFMessage"
N_BEAMS, ANGLE_MIN, ANGLE_INC = 271, -math.radians(135.0), math.radians(1.0)
MOUNT = np.array([0.25, 0.1, math.radians(-3.0)])  # base_link -> laser (m, rad)


class Msgs:
    """Message builders for one typestore (ROS 1 headers have a ``seq``)."""

    def __init__(self, store: Stores) -> None:
        self.ts = get_typestore(store)
        self.T = self.ts.types
        self.ros1 = store == Stores.ROS1_NOETIC

    def header(self, t: float, frame: str):
        sec, ns = divmod(round(t * 1e9), 10**9)
        stamp = self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns)
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def pose(self, x: float, y: float, th: float):
        q = Rotation.from_euler("z", th).as_quat()  # (x, y, z, w)
        T = self.T
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))

    def scan(self, t: float, ranges: np.ndarray, frame: str = "laser"):
        return self.T[SCAN](header=self.header(t, frame), angle_min=ANGLE_MIN,
                            angle_max=ANGLE_MIN + ANGLE_INC * (N_BEAMS - 1),
                            angle_increment=ANGLE_INC, time_increment=0.0, scan_time=0.1,
                            range_min=0.1, range_max=20.0, ranges=ranges.astype(np.float32),
                            intensities=np.zeros(0, dtype=np.float32))

    def odom(self, t: float, pose):
        T = self.T
        v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        return T[ODOM](header=self.header(t, "odom"), child_frame_id="base_link",
                       pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(*pose),
                                                                       covariance=np.zeros(36)),
                       twist=T["geometry_msgs/msg/TwistWithCovariance"](
                           twist=T["geometry_msgs/msg/Twist"](linear=v, angular=v),
                           covariance=np.zeros(36)))

    def stamped(self, t: float, pose):
        return self.T[POSE](header=self.header(t, "map"), pose=self.pose(*pose))

    def tf(self, t: float, parent: str, child: str, pose):
        T = self.T
        p = self.pose(*pose)
        return T[TF](transforms=[T["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent), child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=p.position.x, y=p.position.y,
                                                           z=0.0),
                rotation=p.orientation))])

    def raw(self, msg, msgtype: str) -> bytes:
        return (self.ts.serialize_ros1 if self.ros1 else self.ts.serialize_cdr)(msg, msgtype)


def _scan_times(n: int) -> np.ndarray:
    return 100.0 + 0.1 * np.arange(n)


def write_room_bag(path: Path, store: Stores, poses: np.ndarray, *, tf: bool = True) -> Path:
    """A bag recorded in the room: scans at 10 Hz, odometry at 4 Hz between them, a reference
    pose per scan, the laser mounted by ``/tf_static`` (ROS 2) and an unread topic."""
    m = Msgs(store)
    bearings = ANGLE_MIN + ANGLE_INC * np.arange(N_BEAMS)
    times = _scan_times(len(poses))
    w = Writer2(path, version=9) if store != Stores.ROS1_NOETIC else Writer1(path)
    with w:
        add = w.add_connection
        c_scan = add("/scan", SCAN, typestore=m.ts)
        c_odom = add("/odom", ODOM, typestore=m.ts)
        c_ref = add("/ground_truth", POSE, typestore=m.ts)
        c_str = add("/chatter", "std_msgs/msg/String", typestore=m.ts)
        if tf:
            c_tf = add("/tf_static", TF, typestore=m.ts)
            w.write(c_tf, 1, m.raw(m.tf(0.0, "base_link", "laser", MOUNT), TF))
        events = []
        for t, p in zip(times, poses, strict=True):
            r = room_ranges(compose_pose(p, MOUNT), bearings)
            r[0], r[1], r[2], r[3] = np.nan, np.inf, 25.0, 0.05  # no returns of four kinds
            events.append((t, c_scan, m.raw(m.scan(t, r), SCAN)))
            events.append((t, c_ref, m.raw(m.stamped(t, p), POSE)))
        # odometry: the true motion, at 4 Hz and shifted by 0.02 s: interpolated at the scans
        for t in np.arange(times[0] - 0.02, times[-1] + 0.25, 0.25):
            events.append((t, c_odom, m.raw(m.odom(t, _true_pose(t, times, poses)), ODOM)))
        events.append((times[0], c_str, m.raw(m.T["std_msgs/msg/String"](data="hi"),
                                              "std_msgs/msg/String")))
        for t, c, raw in sorted(events, key=lambda e: e[0]):
            w.write(c, round(t * 1e9), raw)
    return path


def _true_pose(t, times, poses):
    """The robot's pose at time t on the linear path through the poses (extrapolated)."""
    w = (t - times[0]) / (times[-1] - times[0])
    p = poses[0] + w * (poses[-1] - poses[0])
    return (float(p[0]), float(p[1]), float(wrap_angle(p[2])))


def _smooth_path(n: int) -> np.ndarray:
    """A straight drive while turning steadily: linear in time, so interpolation is exact."""
    s = np.linspace(0, 1, n)
    return np.column_stack([-1.5 + 3.0 * s, -1.0 + 2.2 * s, 0.5 + 2.0 * s])


@pytest.mark.parametrize("store", [Stores.ROS2_HUMBLE, Stores.ROS1_NOETIC])
def test_a_bag_reads_into_the_same_stream(tmp_path, store) -> None:
    poses = _smooth_path(20)
    ros1 = store == Stores.ROS1_NOETIC
    path = write_room_bag(tmp_path / ("room.bag" if ros1 else "room"), store, poses, tf=not ros1)
    assert log_format(path) == ("ros1" if ros1 else "ros2")
    log = read_log(path, reference_topic="/ground_truth")
    assert log.format == ("ros1" if ros1 else "ros2") and len(log.scans) == 20
    assert log.counts["messages /scan"] == 20 and log.counts["messages /ground_truth"] == 20
    assert log.counts["scans without odometry"] == 0
    assert any(n.startswith("topic /chatter: 1 messages not read") for n in log.notes)
    times = _scan_times(20)
    for ls, t, p in zip(log.scans, times, poses, strict=True):
        s = ls.scan
        assert ls.time == pytest.approx(t, abs=1e-9)
        np.testing.assert_allclose(s.angles, ANGLE_MIN + ANGLE_INC * np.arange(N_BEAMS),
                                   atol=1e-6)  # float32 in the message
        assert not s.valid[:4].any() and s.valid[4:].all()  # NaN, inf, >= range_max, < range_min
        assert s.max_range == pytest.approx(20.0 * K) and s.min_range == pytest.approx(0.1 * K)
        np.testing.assert_allclose(ls.reference[:2], p[:2] * K, atol=1e-9)
        assert abs(float(wrap_angle(ls.reference[2] - p[2]))) < 1e-12
        # odometry: interpolated between the 4 Hz records (exact on a linear path)
        np.testing.assert_allclose(ls.odometry[:2], p[:2] * K, atol=1e-9)
        assert abs(float(wrap_angle(ls.odometry[2] - p[2]))) < 1e-9
    if not ros1:  # the mount comes from /tf_static, and the returns land on the room's wall
        np.testing.assert_allclose(log.scans[0].scan.mount, MOUNT * (K, K, 1.0), atol=1e-9)
        for ls in log.scans:
            np.testing.assert_allclose(np.hypot(*world_points(ls).T), 6.0 * K, atol=1e-4 * K)
    else:
        assert any("no /tf_static chain from base_link to laser" in n for n in log.notes)
        assert log.scans[0].scan.mount == (0.0, 0.0, 0.0)
    assert log.odometry_is_reference  # this odometry is exact: it equals the reference


def test_bags_without_the_topics_list_theirs(tmp_path) -> None:
    path = write_room_bag(tmp_path / "room", Stores.ROS2_HUMBLE, _smooth_path(3))
    with pytest.raises(ConfigError, match=r"scan topic /laser: not in the bag; its topics: "
                                          r"/chatter \(std_msgs/msg/String, 1\), /ground_truth"):
        read_rosbag(path, scan_topic="/laser")
    with pytest.raises(ConfigError, match="reference topic /chatter: expected "
                                          "geometry_msgs/msg/PoseStamped or "
                                          "nav_msgs/msg/Odometry, found std_msgs/msg/String"):
        read_rosbag(path, reference_topic="/chatter")
    with pytest.raises(ConfigError, match="odometry topic /wheel_odom: not in the bag"):
        read_rosbag(path, odom_topic="/wheel_odom")
    bare = read_rosbag(path, odom_topic=None)  # no odometry asked: the scans have none
    assert all(s.odometry is None and s.reference is None for s in bare.scans)
    assert bare.counts["scans without odometry"] == 3
    assert "cannot be compared" in bare.odometry_note
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="expected a CARMEN log"):
        read_log(tmp_path / "empty")
    (tmp_path / "renamed").write_bytes(b"#ROSBAG V2.0\n")
    with pytest.raises(ConfigError, match="a ROS 1 bag: expected a name ending in .bag"):
        read_log(tmp_path / "renamed")


def test_yaw_is_the_rotation_about_z() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        yaw, pitch, roll = rng.uniform(-math.pi, math.pi), rng.uniform(-0.3, 0.3), \
            rng.uniform(-0.3, 0.3)
        q = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
        assert yaw_of(*q) == pytest.approx(yaw, abs=1e-12)
    assert yaw_of(0.0, 0.0, math.sin(1.0), math.cos(1.0)) == pytest.approx(2.0)


def test_a_carmen_log_converts_to_a_ros2_bag_that_reads_back_the_same(tmp_path) -> None:
    poses = room_path(15, seed=4)
    write_flaser_log(tmp_path / "room.log", poses, odom_noise=0.02)
    bag = carmen_to_rosbag2(tmp_path / "room.log", tmp_path / "room_bag")
    a = read_carmen(tmp_path / "room.log")
    b = read_log(bag, reference_topic="/reference")
    assert b.format == "ros2" and len(a.scans) == len(b.scans) == 15
    assert a.odometry_is_reference == b.odometry_is_reference is False
    for x, y in zip(a.scans, b.scans, strict=True):
        assert x.time == pytest.approx(y.time, abs=1e-9)
        np.testing.assert_allclose(x.scan.angles, y.scan.angles, atol=1e-6)
        np.testing.assert_array_equal(x.scan.valid, y.scan.valid)
        np.testing.assert_allclose(x.scan.ranges[x.scan.valid], y.scan.ranges[y.scan.valid],
                                   rtol=1e-6)
        np.testing.assert_allclose(x.scan.mount, y.scan.mount, atol=1e-9)
        for u, v in ((x.odometry, y.odometry), (x.reference, y.reference)):
            np.testing.assert_allclose(u[:2], v[:2], atol=1e-9)
            assert abs(float(wrap_angle(u[2] - v[2]))) < 1e-12
    write_flaser_log(tmp_path / "c.log", poses)  # a corrected log: still flagged as a bag
    flagged = read_log(carmen_to_rosbag2(tmp_path / "c.log", tmp_path / "c_bag"),
                       reference_topic="/reference")
    assert flagged.odometry_is_reference
