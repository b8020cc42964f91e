"""CARMEN logs in: FLASER, ROBOTLASER1, ODOM and PARAM lines, plain and gzip, counted reading."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from setfusion.errors import ConfigError
from setfusion.io import carmen, read_carmen, read_log
from setfusion.sets import wrap_angle
from setfusion.world import compose_pose
from setfusion.world.rosmap import INCHES_PER_METRE

ROOT = Path(__file__).resolve().parents[1]
ROOM_R = 6.0  # metres: the synthetic logs are recorded inside a circular room


def room_ranges(laser_pose, bearings, radius=ROOM_R):
    """Ranges (m) from a laser pose inside a circle of ``radius`` about the origin (exact)."""
    x, y, th = laser_pose
    a = th + np.asarray(bearings)
    pd = x * np.cos(a) + y * np.sin(a)  # p·d
    return -pd + np.sqrt(pd * pd - (x * x + y * y - radius * radius))  # |p + t d| = R


def room_path(n, seed=0):
    """Robot poses (m, rad) wandering inside the room."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n),
                            rng.uniform(-3.1, 3.1, n)])


def flaser_line(n, ranges, pose, odom, t):
    vals = " ".join(f"{r:.6f}" for r in ranges)
    p = " ".join(f"{v:.9f}" for v in pose)
    o = " ".join(f"{v:.9f}" for v in odom)
    return f"FLASER {n} {vals} {p} {o} {t:.6f} testhost {t:.6f}"


def robotlaser_line(start, res, max_range, ranges, laser, robot, t, n_rem=2):
    vals = " ".join(f"{r:.6f}" for r in ranges)
    rem = " ".join("0.5" for _ in range(n_rem))
    lp = " ".join(f"{v:.9f}" for v in laser)
    rp = " ".join(f"{v:.9f}" for v in robot)
    return (f"ROBOTLASER1 0 {start:.9f} {math.pi:.9f} {res:.9f} {max_range} 0.01 0 "
            f"{len(ranges)} {vals} {n_rem} {rem} {lp} {rp} 0.0 0.0 0.5 0.3 0.0 "
            f"{t:.6f} testhost {t:.6f}")


MOUNT_M = (0.12, -0.03, math.radians(2.0))  # forward, side (m), angular (rad)


def write_flaser_log(path, poses, *, n_beams=180, mount=MOUNT_M, odom_noise=0.0,
                     extra_lines=(), gz=False, max_param=None):
    """A CARMEN log recorded in the room: PARAM offsets, ODOM lines, FLASER lines."""
    start = -math.pi / 2
    step = carmen._guess_increment(n_beams, math.pi)
    bearings = start + step * np.arange(n_beams)
    lines = ["# CARMEN Laser Message File", "# message formats defined: PARAM ODOM FLASER",
             f"PARAM robot_frontlaser_offset {mount[0]} nohost 0",
             f"PARAM robot_frontlaser_side_offset {mount[1]} nohost 0",
             f"PARAM robot_frontlaser_angular_offset {mount[2]} nohost 0"]
    if max_param is not None:
        lines.append(f"PARAM robot_front_laser_max {max_param} nohost 0")
    rng = np.random.default_rng(5)
    for i, p in enumerate(poses):
        t = 10.0 + i
        odom = p + rng.uniform(-odom_noise, odom_noise, 3)
        lines.append(f"ODOM {odom[0]:.6f} {odom[1]:.6f} {odom[2]:.6f} 0 0 0 {t - 0.5:.6f} h "
                     f"{t - 0.5:.6f}")
        r = room_ranges(compose_pose(p, np.array(mount)), bearings)
        lines.append(flaser_line(n_beams, r, p, odom, t))
        lines.append(f"NEFF {i} {t:.6f} h {t:.6f}")
    lines.extend(extra_lines)
    text = "\n".join(lines) + "\n"
    if gz:
        with gzip.open(path, "wt", encoding="ascii") as fh:
            fh.write(text)
    else:
        Path(path).write_text(text, encoding="ascii")
    return bearings


def world_points(log_scan):
    """The scan's returns in the map frame (inches), through its reference pose."""
    pts = log_scan.scan.points()
    return compose_pose(log_scan.reference, np.column_stack([pts, np.zeros(len(pts))]))[:, :2]


@pytest.mark.parametrize("gz", [False, True])
def test_flaser_log_reads_into_inches_bearings_and_mount(tmp_path, gz) -> None:
    poses = room_path(12)
    path = tmp_path / ("room.log.gz" if gz else "room.log")
    bearings = write_flaser_log(path, poses, odom_noise=0.01, gz=gz)
    log = read_carmen(path)
    assert log.format == "carmen" and len(log.scans) == 12
    assert log.counts["FLASER"] == 12 and log.counts["ODOM"] == 12
    assert log.counts["PARAM"] == 3 and log.counts["comments"] == 2
    assert log.counts["NEFF"] == 12 and log.counts["skipped"] == 0
    assert any("NEFF: 12 lines of a message type not read" in n for n in log.notes)
    k = INCHES_PER_METRE
    s = log.scans[3]
    np.testing.assert_allclose(s.scan.angles, np.radians(-90.0 + np.arange(180)), atol=1e-12)
    np.testing.assert_allclose(s.scan.angles, bearings, atol=0)
    np.testing.assert_allclose(s.scan.mount, (MOUNT_M[0] * k, MOUNT_M[1] * k, MOUNT_M[2]),
                               atol=1e-12)
    np.testing.assert_allclose(s.reference[:2], poses[3, :2] * k, atol=1e-6)
    assert s.time == pytest.approx(13.0)
    # every return, carried by the reference pose and the mount, lies on the room's wall
    for ls in log.scans:
        assert ls.scan.n_valid == 180
        np.testing.assert_allclose(np.hypot(*world_points(ls).T), ROOM_R * k, atol=1e-3)
    assert len(log.odometry) == 12 and len(log.reference) == 12
    assert not log.odometry_is_reference
    assert "odometry differs from the reference poses" in log.odometry_note


def test_gzip_and_plain_give_the_same_stream(tmp_path) -> None:
    poses = room_path(5, seed=3)
    write_flaser_log(tmp_path / "a.log", poses)
    write_flaser_log(tmp_path / "a.log.gz", poses, gz=True)
    a, b = read_carmen(tmp_path / "a.log"), read_carmen(tmp_path / "a.log.gz")
    assert a.counts == b.counts
    for x, y in zip(a.scans, b.scans, strict=True):
        np.testing.assert_array_equal(x.scan.ranges, y.scan.ranges)
        np.testing.assert_array_equal(x.reference, y.reference)


def test_equal_odometry_and_reference_are_flagged(tmp_path) -> None:
    write_flaser_log(tmp_path / "c.log", room_path(6))  # odom fields = x y θ (a corrected log)
    log = read_carmen(tmp_path / "c.log")
    assert log.odometry_is_reference
    assert log.odometry_note.startswith("odometry equals the reference poses at all 6 scans")


@pytest.mark.parametrize(("n", "step_deg", "last_deg"),
                         [(181, 1.0, 90.0), (361, 0.5, 90.0), (360, 0.5, 89.5), (90, 2.0225, 90.0)])
def test_beam_layouts_follow_carmen(tmp_path, n, step_deg, last_deg) -> None:
    write_flaser_log(tmp_path / "b.log", room_path(2), n_beams=n)
    a = read_carmen(tmp_path / "b.log").scans[0].scan.angles
    assert a.shape == (n,) and a[0] == pytest.approx(-math.pi / 2)
    assert math.degrees(a[-1]) == pytest.approx(last_deg, abs=1e-3)
    if n != 90:
        assert math.degrees(a[1] - a[0]) == pytest.approx(step_deg)


def test_max_range_readings_are_no_return(tmp_path) -> None:
    poses = room_path(4)
    bearings = write_flaser_log(tmp_path / "m.log", poses, mount=(0, 0, 0))
    text = (tmp_path / "m.log").read_text().splitlines()
    # saturate some beams at 81.83 m: the log's largest reading, repeated -> no return
    out = []
    for line in text:
        if line.startswith("FLASER"):
            f = line.split()
            f[2 + 10] = f[2 + 20] = "81.83"
            line = " ".join(f)
        out.append(line)
    (tmp_path / "m.log").write_text("\n".join(out) + "\n")
    log = read_carmen(tmp_path / "m.log")
    assert any("max range 81.83 m: the log's largest reading, 8 times" in n for n in log.notes)
    for s in log.scans:
        assert not s.scan.valid[10] and not s.scan.valid[20] and s.scan.n_valid == 178
    assert log.counts["no-return beams"] == 8
    # the PARAM max range, then the argument, take precedence
    write_flaser_log(tmp_path / "p.log", poses, mount=(0, 0, 0), max_param=5.0)
    capped = read_carmen(tmp_path / "p.log")
    r = room_ranges(poses[0], bearings)
    np.testing.assert_array_equal(capped.scans[0].scan.valid, r < 5.0 - 5e-7)
    assert any("PARAM robot_front_laser_max" in n for n in capped.notes)
    given = read_carmen(tmp_path / "p.log", max_range_m=7.0)
    assert given.scans[0].scan.n_valid == 180 and given.scans[0].scan.max_range == pytest.approx(
        7.0 * INCHES_PER_METRE)
    # a unique largest reading is a return
    plain = read_carmen(tmp_path / "m.log", max_range_m=None)
    assert plain.scans[0].scan.max_range == pytest.approx(81.83 * INCHES_PER_METRE)


def test_robotlaser1_lines_carry_their_layout_mount_and_max_range(tmp_path) -> None:
    robot = np.array([1.0, -0.5, 0.7])
    mount = np.array([0.2, 0.05, -0.1])
    laser = compose_pose(robot, mount)
    start, res, n = math.radians(-120.0), math.radians(0.5), 481
    bearings = start + res * np.arange(n)
    r = room_ranges(laser, bearings)
    r[7] = 30.0  # at the line's maximum_range: no return
    line = robotlaser_line(start, res, 30.0, r, laser, robot, 5.0, n_rem=3)
    (tmp_path / "r.log").write_text(line + "\n" + line.replace("5.000000", "6.000000") + "\n")
    log = read_carmen(tmp_path / "r.log")
    s = log.scans[0]
    k = INCHES_PER_METRE
    np.testing.assert_allclose(s.scan.angles, bearings, rtol=0, atol=1e-6)  # %.9f in the text
    np.testing.assert_allclose(s.scan.mount, mount * (k, k, 1.0), atol=1e-5)
    assert s.scan.max_range == pytest.approx(30.0 * k) and not s.scan.valid[7]
    assert s.scan.n_valid == n - 1
    np.testing.assert_allclose(np.hypot(*world_points(s).T), ROOM_R * k, atol=1e-3)
    assert log.odometry_is_reference  # one pose on the line: no raw odometry
    assert log.counts["ROBOTLASER1"] == 2


def test_malformed_lines_are_skipped_counted_and_named(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(carmen, "MAX_LINE_BYTES", 20_000)
    bad = ["FLASER 3 1.0 2.0 0 0 0 0 0 0 1.0 h 1.0",  # 3 readings announced, 2 given
           "FLASER 2 1.0 abc 0 0 0 0 0 0 1.0 h 1.0",
           "FLASER 2 1.0 2.0 0 nan 0 0 0 0 1.0 h 1.0",
           "ODOM 1 2",
           "FLASER " + "1.0 " * 6000,  # longer than the limit
           "RLASER 2 1.0 2.0 0 0 0 0 0 0 1.0 h 1.0"]
    write_flaser_log(tmp_path / "x.log", room_path(3), extra_lines=bad)
    log = read_carmen(tmp_path / "x.log")
    assert len(log.scans) == 3 and log.counts["skipped"] == 5
    assert "skipped 5 malformed lines" in log.notes
    named = [n for n in log.notes if n.startswith(f"{tmp_path / 'x.log'}:")]
    assert len(named) == 5
    first = 5 + 3 * 3 + 1  # header lines, 3 × (ODOM, FLASER, NEFF), then the bad lines
    assert named[0].startswith(f"{tmp_path / 'x.log'}:{first}: expected 14 fields")
    assert "readings and poses: expected numbers" in named[1]
    assert "expected a finite pose" in named[2]
    assert "ODOM: expected 10 fields" in named[3]
    assert "longer than 20000 bytes" in named[4]
    assert log.counts["RLASER"] == 1
    assert any("RLASER: 1 lines of the rear laser not read" in n for n in log.notes)
    rear = read_carmen(tmp_path / "x.log", laser="rear")
    assert len(rear.scans) == 1 and rear.scans[0].scan.n_valid == 2


def test_files_that_are_not_carmen_logs_are_refused(tmp_path) -> None:
    (tmp_path / "notes.txt").write_text("hello world\nthis is not a log\n")
    with pytest.raises(ConfigError, match="expected laser scans, found none"):
        read_carmen(tmp_path / "notes.txt")
    with pytest.raises(ConfigError, match="expected a CARMEN log .*found none of these"):
        read_log(tmp_path / "notes.txt")
    (tmp_path / "bin.log").write_bytes(b"\x1f\x8b not really gzip")
    with pytest.raises(ConfigError, match="cannot read the log"):
        read_carmen(tmp_path / "bin.log")
    write_flaser_log(tmp_path / "v.log", room_path(2),
                     extra_lines=["PARAM laser_front_laser_resolution fine"])
    with pytest.raises(ConfigError, match=r"v\.log:\d+: PARAM laser_front_laser_resolution: "
                                          r"expected a number, found 'fine'"):
        read_carmen(tmp_path / "v.log")
    with pytest.raises(ConfigError, match="laser: expected 'front' or 'rear'"):
        read_carmen(tmp_path / "v.log", laser="left")  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- the Intel log
def _intel_head(tmp_path: Path) -> Path:
    """The first 400 lines of the shared Intel log, or a log of the same form if it is absent."""
    out = tmp_path / "intel_head.log"
    for parent in ROOT.parents:  # ../shared/real from the repository root (or a worktree's)
        real = parent / "shared" / "real" / "logs" / "intel.log.gz"
        if real.is_file():
            with gzip.open(real, "rt", encoding="ascii") as fh:
                out.write_text("".join(next(fh) for _ in range(400)), encoding="ascii")
            return out
    poses = room_path(25, seed=11)
    write_flaser_log(out, poses, mount=(0.0, 0.0, 0.0))  # same form: odom = reference
    lines = out.read_text().splitlines()
    lines += [f"ODOM 0 0 0 0 0 0 {t:.3f} pippo {t:.3f}" for t in range(300)]
    out.write_text("\n".join(lines) + "\n")
    return out


def test_the_head_of_the_intel_log(tmp_path) -> None:
    path = _intel_head(tmp_path)
    text = path.read_text().splitlines()
    flaser = [ln.split() for ln in text if ln.startswith("FLASER")]
    log = read_carmen(path)
    # the counts are those of the text, line by line
    assert len(log.scans) == len(flaser) > 0
    assert log.counts["ODOM"] == sum(ln.startswith("ODOM") for ln in text)
    assert log.counts["lines"] == len(text) and log.counts["skipped"] == 0
    n = int(flaser[0][1])
    assert n == 180
    np.testing.assert_allclose(log.scans[0].scan.angles, np.radians(-90.0 + np.arange(n)),
                               atol=1e-12)
    readings = np.array([[float(v) for v in f[2:2 + n]] for f in flaser])
    top = readings.max()
    saturated = readings == top
    for ls, row, sat in zip(log.scans, readings, saturated, strict=True):
        expect = row * INCHES_PER_METRE
        valid = ~sat if saturated.sum() >= 2 else np.ones(n, dtype=bool)
        np.testing.assert_array_equal(ls.scan.valid, valid)
        np.testing.assert_allclose(ls.scan.ranges[valid], expect[valid], rtol=1e-15)
    refs = np.array([[float(v) for v in f[2 + n:5 + n]] for f in flaser])
    got = np.array([ls.reference for ls in log.scans])
    np.testing.assert_allclose(got[:, :2], refs[:, :2] * INCHES_PER_METRE, rtol=1e-15)
    np.testing.assert_allclose(wrap_angle(got[:, 2] - refs[:, 2]), 0.0, atol=1e-15)
    odo_equal = all(f[2 + n:5 + n] == f[5 + n:8 + n] for f in flaser)
    assert log.odometry_is_reference == odo_equal
