"""Read CARMEN laser logs (``.log``, ``.log.gz``, any name; gzip is recognized by its bytes).

One message per line, ``NAME fields… ipc_timestamp ipc_hostname logger_timestamp``, metres and
radians, as CARMEN's logger writes them:

* ``FLASER n r₁ … rₙ x y θ odom_x odom_y odom_θ …`` (old format; ``RLASER`` for the rear
  laser): ``x y θ`` is taken as the robot's reference pose (in a corrected log it is the
  SLAM-corrected pose), ``odom_*`` as its odometry. The beams are at ``−fov/2 + i·δ`` with
  ``fov`` = PARAM ``laser_{front,rear}_laser_fov`` (degrees, default 180) and δ = PARAM
  ``laser_{front,rear}_laser_resolution`` (degrees), or else CARMEN's own guess from the
  number of beams: 1° for 180 and 181 beams, 0.5° for 360 and 361, 0.25° for 400 and 401,
  otherwise ``fov/(n − 1)``. The laser's mount is PARAM
  ``robot_{front,rear}laser_offset`` (forward, m), ``…_side_offset`` (left, m) and
  ``…_angular_offset`` (rad), each 0 when not declared.
* ``ROBOTLASER1 laser_type start_angle fov angular_resolution maximum_range accuracy
  remission_mode n r₁ … rₙ n_rem e₁ … e_nrem laser_x laser_y laser_θ robot_x robot_y robot_θ
  tv rv forward_safety_dist side_safety_dist turn_axis …`` (``ROBOTLASER2`` for the second
  laser): bearings ``start_angle + i·angular_resolution``; the robot pose is the reference and
  also the odometry (the line has no other pose: such a log is flagged as having no raw
  odometry); the mount is ``robot⁻¹ ⊕ laser`` from the line, or the PARAM offsets when the
  line writes one pose twice.
* ``ODOM x y θ tv rv accel …``: odometry records (:attr:`LaserLog.odometry`); the scans take
  their odometry from their own line.
* ``PARAM name value …``: parameters, applied to the whole log.
* Empty lines and ``#`` comments are counted; any other message name is counted under its
  name and not read.

The scans keep the log's line order (in the corrected logs it is the trajectory's, even where
an ``ipc_timestamp`` is earlier than the line before: the notes count such lines); headings are
wrapped to ``[-π, π)``.

**No return.** A reading at or above the maximum range is no return, as are NaN, inf, zero and
negative readings (:meth:`setfusion.world.laser.Scan.from_readings`). The maximum range is the
``max_range_m`` argument; else ROBOTLASER's own ``maximum_range``, or for FLASER/RLASER the
PARAM ``robot_{front,rear}_laser_max``; else the log's largest reading when at least two
readings equal it (a laser reports its maximum where nothing returns: 81.83 m in the Intel
log, 50 m in ACES); else none (every finite positive reading is a return). The choice made is
one of :attr:`LaserLog.notes`.

**Malformed lines** (wrong field count, a field that is not a number, a non-finite pose, a
line over :data:`MAX_LINE_BYTES`, bytes that are not text) are skipped and counted under
``skipped``; the first :data:`MAX_REPORTED` are named in the notes as ``file:line: reason``.
A file with no scan at all is refused (:class:`~setfusion.errors.ConfigError`). Reading is one
pass over the lines, gzip included, with at most :data:`~setfusion.io.records.MAX_SCANS` scans
and :data:`~setfusion.io.records.MAX_POSES` odometry records.
"""

from __future__ import annotations

import gzip
import math
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal, cast

import numpy as np

from .._typing import ArrayLike, FloatArray
from ..errors import ConfigError
from ..sets import wrap_angle
from ..world.laser import Scan
from ..world.odometry import relative_pose
from ..world.rosmap import INCHES_PER_METRE
from .records import MAX_POSES, MAX_SCANS, LaserLog, LogScan, PoseTrack

__all__ = ["MAX_BEAMS", "MAX_LINE_BYTES", "MAX_REPORTED", "is_carmen", "read_carmen"]

MAX_LINE_BYTES = 1 << 20
"""A longer line is skipped (a 361-beam ROBOTLASER1 line with remissions is ~10 kB)."""
MAX_BEAMS = 65_536
"""A laser line with more beams is malformed."""
MAX_REPORTED = 10
"""The first this many skipped lines are named in the notes."""
_GZIP_MAGIC = b"\x1f\x8b"
_TRAILER = 3  # ipc_timestamp ipc_hostname logger_timestamp
_OLD = {"front": "FLASER", "rear": "RLASER"}
_NEW = {"front": "ROBOTLASER1", "rear": "ROBOTLASER2"}
_KNOWN = ("PARAM", "ODOM", *_OLD.values(), *_NEW.values())
_MIN_SATURATED = 2  # the largest reading is the no-return value when this many equal it


class _Malformed(Exception):
    """A line that cannot be read (the message is its reason)."""


@dataclass
class _RawScan:
    """A laser line as read (metres), turned into a :class:`LogScan` once the log is read."""

    time: float
    readings: FloatArray
    reference: tuple[float, float, float]
    odometry: tuple[float, float, float]
    bearings: tuple[float, float] | None  # (start, increment) of ROBOTLASER; None: FLASER
    max_range: float | None  # ROBOTLASER's maximum_range
    mount: tuple[float, float, float] | None  # from a ROBOTLASER line; None: the PARAM offsets


def _open(path: Path) -> IO[bytes]:
    with open(path, "rb") as fh:
        gz = fh.read(2) == _GZIP_MAGIC
    return cast(IO[bytes], gzip.open(path, "rb")) if gz else open(path, "rb")


def is_carmen(path: str | Path) -> bool:
    """Whether a file's first message line names a CARMEN message (never raises)."""
    try:
        with _open(Path(path)) as fh:
            for _ in range(100):
                line = fh.readline(MAX_LINE_BYTES)
                if not line:
                    return False
                words = line.split(maxsplit=1)
                if words and not words[0].startswith(b"#"):
                    return words[0].decode("ascii", "replace") in (*_KNOWN, "RAWLASER1",
                                                                    "TRUEPOS", "SYNC")
    except (OSError, EOFError, gzip.BadGzipFile):
        return False
    return False


def _lines(fh: IO[bytes]) -> Iterator[tuple[int, list[str] | str]]:
    """``(line number, tokens)`` per line, or ``(line number, reason)`` for an unreadable one."""
    no = 0
    while True:
        raw = fh.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        no += 1
        if len(raw) > MAX_LINE_BYTES:
            while raw and not raw.endswith(b"\n"):  # drop the rest of the long line
                raw = fh.readline(MAX_LINE_BYTES)
            yield no, f"longer than {MAX_LINE_BYTES} bytes"
            continue
        try:
            yield no, raw.decode("ascii").split()
        except UnicodeDecodeError:
            yield no, "not ASCII text"


def _floats(tokens: list[str], what: str) -> list[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError as exc:
        raise _Malformed(f"{what}: expected numbers ({exc})") from None


def _pose(values: list[float], what: str) -> tuple[float, float, float]:
    if not all(math.isfinite(v) for v in values):
        raise _Malformed(f"{what}: expected a finite pose, found {values}")
    return (values[0], values[1], values[2])


def _count(tokens: list[str], at: int, what: str) -> int:
    try:
        n = int(tokens[at])
    except (IndexError, ValueError):
        raise _Malformed(f"{what}: expected a count at field {at}") from None
    if not 0 < n <= MAX_BEAMS:
        raise _Malformed(f"{what}: expected 1 to {MAX_BEAMS}, found {n}")
    return n


def _old_laser(tokens: list[str]) -> _RawScan:
    """``FLASER n r… x y θ odom_x odom_y odom_θ ipc_timestamp host logger_timestamp``."""
    n = _count(tokens, 1, "num_readings")
    if len(tokens) != 2 + n + 6 + _TRAILER:
        raise _Malformed(f"expected {2 + n + 6 + _TRAILER} fields for {n} readings, "
                         f"found {len(tokens)}")
    v = _floats(tokens[2:2 + n + 6], "readings and poses")
    time = _floats([tokens[-3]], "ipc_timestamp")[0]
    return _RawScan(time, np.array(v[:n]), _pose(v[n:n + 3], "x y theta"),
                    _pose(v[n + 3:n + 6], "odom_x odom_y odom_theta"), None, None, None)


def _robot_laser(tokens: list[str]) -> _RawScan:
    """``ROBOTLASER1 type start fov res max acc mode n r… n_rem e… laser(3) robot(3) 5 …``."""
    n = _count(tokens, 8, "num_readings")
    head = _floats(tokens[2:6], "start_angle field_of_view angular_resolution maximum_range")
    try:
        n_rem = int(tokens[9 + n])
    except (IndexError, ValueError):
        raise _Malformed("num_remissions: expected a count after the readings") from None
    expected = 9 + n + 1 + n_rem + 6 + 5 + _TRAILER
    if n_rem < 0 or len(tokens) != expected:
        raise _Malformed(f"expected {expected} fields for {n} readings and {n_rem} "
                         f"remissions, found {len(tokens)}")
    readings = np.array(_floats(tokens[9:9 + n], "readings"))
    poses = _floats(tokens[10 + n + n_rem:16 + n + n_rem], "laser and robot poses")
    laser, robot = _pose(poses[:3], "laser pose"), _pose(poses[3:], "robot pose")
    time = _floats([tokens[-3]], "ipc_timestamp")[0]
    start, res, max_range = head[0], head[2], head[3]
    if not (math.isfinite(start) and math.isfinite(res) and res != 0.0):
        raise _Malformed(f"start_angle, angular_resolution: expected finite numbers and a "
                         f"non-zero resolution, found {start}, {res}")
    offset = relative_pose(robot, laser)  # robot⁻¹ ⊕ laser
    mount = None if not np.any(offset) else (float(offset[0]), float(offset[1]),
                                             float(offset[2]))
    return _RawScan(time, readings, robot, robot, (start, res),
                    max_range if max_range > 0 else None, mount)


def _guess_increment(n: int, fov: float) -> float:
    """CARMEN's guess of the angle between beams (radians) for ``n`` beams over ``fov``."""
    for beams, step_deg in (((180, 181), 1.0), ((360, 361), 0.5), ((400, 401), 0.25)):
        if n in beams:
            return math.radians(step_deg)
    return fov / (n - 1) if n > 1 else 0.0


def read_carmen(
    path: str | Path,
    *,
    laser: Literal["front", "rear"] = "front",
    max_range_m: float | None = None,
) -> LaserLog:
    """Read a CARMEN log into a :class:`~setfusion.io.records.LaserLog` (module docstring).

    Parameters
    ----------
    path : str or Path
        The log, plain text or gzip.
    laser : {"front", "rear"}
        Which laser's scans to read: FLASER and ROBOTLASER1, or RLASER and ROBOTLASER2 (the
        other's lines are counted and named in the notes).
    max_range_m : float, optional
        The no-return threshold (metres), overriding the log's.

    Raises
    ------
    ConfigError
        An unreadable file, a bad PARAM value, too many records, or no scan of ``laser``.
    """
    p = Path(path)
    src = str(p)
    if laser not in _OLD:
        raise ConfigError(f"laser: expected 'front' or 'rear', found {laser!r}")
    if max_range_m is not None and not (math.isfinite(max_range_m) and max_range_m > 0):
        raise ConfigError(f"max_range_m: expected a number > 0, found {max_range_m}")
    counts: Counter[str] = Counter()
    skipped: list[str] = []
    params: dict[str, tuple[str, int]] = {}
    raws: list[_RawScan] = []
    odo_t: list[float] = []
    odo_p: list[tuple[float, float, float]] = []
    old, new = _OLD[laser], _NEW[laser]
    try:
        with _open(p) as fh:
            for no, item in _lines(fh):
                counts["lines"] += 1
                try:
                    if isinstance(item, str):
                        raise _Malformed(item)
                    if not item or item[0].startswith("#"):
                        counts["comments"] += 1
                        continue
                    kind = item[0]
                    if kind == "PARAM":
                        if len(item) < 3:
                            raise _Malformed("PARAM: expected a name and a value")
                        params[item[1]] = (item[2], no)
                    elif kind == "ODOM":
                        if len(item) != 7 + _TRAILER:
                            raise _Malformed(f"ODOM: expected {7 + _TRAILER} fields, found "
                                             f"{len(item)}")
                        odo_p.append(_pose(_floats(item[1:4], "x y theta"), "ODOM x y theta"))
                        odo_t.append(_floats([item[-3]], "ipc_timestamp")[0])
                        if len(odo_t) > MAX_POSES:
                            raise ConfigError(f"{src}: expected at most {MAX_POSES} ODOM "
                                              "lines, found more")
                    elif kind in (old, new):
                        raws.append(_old_laser(item) if kind == old else _robot_laser(item))
                        if len(raws) > MAX_SCANS:
                            raise ConfigError(f"{src}: expected at most {MAX_SCANS} scans, "
                                              "found more")
                    counts[kind] += 1
                except _Malformed as exc:
                    counts["skipped"] += 1
                    if len(skipped) < MAX_REPORTED:
                        skipped.append(f"{src}:{no}: {exc}")
    except (OSError, EOFError, gzip.BadGzipFile) as exc:
        raise ConfigError(f"{src}: cannot read the log ({exc})") from exc
    return _build(src, laser, raws, params, counts, skipped,
                  PoseTrack.from_records(odo_t, odo_p), max_range_m)


def _param(params: dict[str, tuple[str, int]], name: str, src: str) -> float | None:
    if name not in params:
        return None
    value, no = params[name]
    try:
        x = float(value)
    except ValueError:
        x = math.nan
    if not math.isfinite(x):
        raise ConfigError(f"{src}:{no}: PARAM {name}: expected a number, found {value!r}")
    return x


def _build(src: str, laser: str, raws: list[_RawScan], params: dict[str, tuple[str, int]],
           counts: Counter[str], skipped: list[str], odometry: PoseTrack,
           max_range_m: float | None) -> LaserLog:
    """Turn the lines read into scans, once the whole log (its PARAMs included) is known."""
    counts.setdefault("skipped", 0)
    notes = [f"skipped {counts['skipped']} malformed lines"] if counts["skipped"] else []
    notes += skipped
    other = "rear" if laser == "front" else "front"
    for kind in (_OLD[other], _NEW[other]):
        if counts[kind]:
            notes.append(f"{kind}: {counts[kind]} lines of the {other} laser not read "
                         f"(laser={other!r} reads them)")
    for kind in sorted(set(counts) - {"lines", "comments", "skipped", *_KNOWN}):
        notes.append(f"{kind}: {counts[kind]} lines of a message type not read")
    k = INCHES_PER_METRE
    side = "front" if laser == "front" else "rear"
    offsets = [_param(params, f"robot_{side}laser_{key}", src)
               for key in ("offset", "side_offset", "angular_offset")]
    declared = any(o is not None for o in offsets)
    param_mount = (k * (offsets[0] or 0.0), k * (offsets[1] or 0.0), offsets[2] or 0.0)
    if declared:
        notes.append(f"laser mount from PARAM robot_{side}laser_*: ({param_mount[0]:.4g} in, "
                     f"{param_mount[1]:.4g} in, {param_mount[2]:.4g} rad)")
    fov_deg = _param(params, f"laser_{side}_laser_fov", src)
    res_deg = _param(params, f"laser_{side}_laser_resolution", src)
    fov = math.radians(fov_deg) if fov_deg is not None else math.pi
    max_range = max_range_m if max_range_m is not None else _param(
        params, f"robot_{side}_laser_max", src)
    if max_range_m is not None:
        notes.append(f"max range {max_range_m:g} m (given)")
    elif max_range is not None:
        notes.append(f"max range {max_range:g} m (PARAM robot_{side}_laser_max)")
    elif any(r.bearings is None for r in raws):
        max_range = _saturation(raws, notes)
    if max_range_m is None and any(r.bearings is not None for r in raws):
        notes.append(f"max range of the {_NEW[laser]} scans: their own maximum_range field")
    angles: dict[tuple[int, float, float], FloatArray] = {}
    scans = []
    late = sum(1 for a, b in zip(raws, raws[1:], strict=False) if b.time < a.time)
    if late:
        notes.append(f"{late} scan lines stamped earlier than the line before: the scans keep "
                     "the log's line order")
    for i, r in enumerate(raws):
        n = r.readings.shape[0]
        start, step = r.bearings if r.bearings is not None else (
            -0.5 * fov, math.radians(res_deg) if res_deg is not None else _guess_increment(n, fov))
        key = (n, start, step)
        if key not in angles:
            angles[key] = start + step * np.arange(n)  # β_i = start + i·δ
            angles[key].setflags(write=False)
        limit = max_range if r.bearings is None or max_range_m is not None else r.max_range
        mount = tuple(_inches(r.mount)) if r.mount is not None else param_mount
        scan = Scan.from_readings(angles[key], k * r.readings, mount=mount,
                                  max_range=math.inf if limit is None else k * limit)
        odo, ref = _inches(r.odometry), _inches(r.reference)
        scans.append(LogScan(i, r.time, scan, odo, ref))
    counts["scans"] = len(scans)
    counts["beams"] = sum(s.scan.valid.shape[0] for s in scans)
    counts["no-return beams"] = sum(int(np.count_nonzero(~s.scan.valid)) for s in scans)
    reference = PoseTrack.from_records([r.time for r in raws], [_inches(r.reference) for r in raws])
    odometry = PoseTrack(odometry.times, _inches(odometry.poses))
    return LaserLog(src, "carmen", tuple(scans), odometry, reference, dict(counts),
                    tuple(notes))


def _inches(pose: ArrayLike) -> FloatArray:
    """Poses (..., 3) in metres and radians as inches and radians, θ wrapped to [-π, π)."""
    p = np.array(pose, dtype=np.float64)
    p[..., :2] *= INCHES_PER_METRE
    p[..., 2] = wrap_angle(p[..., 2])
    return p


def _saturation(raws: list[_RawScan], notes: list[str]) -> float | None:
    """The log's largest reading if at least :data:`_MIN_SATURATED` readings equal it."""
    finite = [r.readings[np.isfinite(r.readings)] for r in raws if r.bearings is None]
    values = np.concatenate(finite) if finite else np.empty(0)
    if values.size == 0:
        return None
    top = float(values.max())
    n = int(np.count_nonzero(values == top))
    if n >= _MIN_SATURATED:
        notes.append(f"max range {top:g} m: the log's largest reading, {n} times (no return)")
        return top
    notes.append(f"no max range: the largest reading ({top:g} m) occurs once, so every finite "
                 "positive reading is a return")
    return None

