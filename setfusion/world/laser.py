"""A laser range sensor with bounded errors, and the scans it (or a real laser) produces.

**Beam layout.** The sensor casts its beams at bearings β relative to the laser's heading:
``n_beams`` beams spread symmetrically over a field of view ``fov`` (the default layout), or
explicit ``bearings`` (:meth:`LaserSensor.uniform` for ``angle_min + i · angle_increment``, the
layout of ROS ``LaserScan`` and CARMEN logs). The laser sits at ``mount = (x, y, θ)`` in the
robot frame (inches, radians; default the robot's origin and heading): from the robot pose p
it scans from ``p ⊕ mount`` (:func:`~setfusion.world.odometry.compose_pose`).

**Returns.** A beam either returns (valid, a finite range ρ ≥ 0) or does not (invalid, range
``inf``). Real readings are classified by :meth:`Scan.from_readings`: a reading is a return iff
it is finite, positive, ``≥ min_range`` and ``< max_range`` (at or above the maximum, NaN, inf,
zero or below the minimum: no return). A scan needs no ground truth; simulated scans carry the
index of the segment each beam hit (:attr:`Scan.true_segment`), for tests and diagnostics.

**Errors.** The simulated errors are *bounded* (the set-membership premise of the paper): each
measured range is ``r + e_r`` with ``e_r = u_r + range_bias``, ``|u_r| ≤ range_error`` uniform,
and each beam is cast along ``β + e_β`` with ``e_β = u_β + bearing_bias``,
``|u_β| ≤ bearing_error`` uniform, while it is reported at its nominal bearing β. The bounds the
estimator may rely on are
:attr:`LaserSensor.range_bound` ``= range_error + |range_bias|`` and
:attr:`LaserSensor.bearing_bound` ``= bearing_error + |bearing_bias|``. A beam with no return
within ``max_range`` (or a true range below ``min_range``) is marked invalid (range ``inf``),
never given a fake value.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .._typing import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import ShapeError, ValidationError
from ..tolerances import BEAM_PHASE_TOL
from ..validation import as_float_array, check_finite_scalar, check_shape
from .odometry import compose_pose
from .raycast import beam_table, cast_scan, scan_one

if TYPE_CHECKING:
    from .maps import WorldMap

__all__ = ["LaserSensor", "RayShare", "Scan", "paper_sensor"]

_TWO_PI = 2.0 * math.pi
_NO_MOUNT = (0.0, 0.0, 0.0)
_UNIFORM_RTOL = 1e-9  # explicit bearings within this (relative to the step) are uniform
_SAME_LAYOUT_TOL = 1e-12  # a scan's bearings and mount match its sensor's to this (rad, in)


def _mount3(mount: object, name: str = "mount") -> tuple[float, float, float]:
    """``mount`` as a tuple of 3 finite floats ``(x, y, θ)``."""
    m = check_shape(mount, (3,), name)  # type: ignore[arg-type]
    return (float(m[0]), float(m[1]), float(m[2]))


def _pose3(pose: ArrayLike) -> FloatArray:
    """``pose`` as a finite float array of shape (3,) (a light check on the hot path)."""
    q = np.asarray(pose, dtype=np.float64)
    if q.shape != (3,):
        raise ShapeError(f"pose: expected shape (3,), found {q.shape}")
    if not (math.isfinite(q[0]) and math.isfinite(q[1]) and math.isfinite(q[2])):
        raise ValidationError(f"pose: expected finite values, found {q.tolist()}")
    return q


@dataclass(frozen=True, eq=False)
class Scan:
    """One laser scan.

    Attributes
    ----------
    angles : ndarray, shape (B,)
        Nominal bearings β of the beams in the laser's frame (radians).
    ranges : ndarray, shape (B,)
        Measured ranges (inches), ``inf`` where no return.
    valid : ndarray of bool, shape (B,)
        Whether the beam returned.
    true_segment : ndarray of int64, shape (B,), or None
        Ground truth of a simulated scan: index into ``world.segments`` of the segment hit,
        ``-1`` for none; ``None`` for a real scan. For tests and diagnostics only: the
        estimator must not use it.
    mount : (float, float, float)
        Pose ``(x, y, θ)`` of the laser in the robot frame (inches, radians).
    min_range, max_range : float
        The readings' limits (inches; ``max_range`` may be ``inf``): how the beams were
        classified (:meth:`from_readings`), or the simulated sensor's. A simulated valid range
        may exceed ``max_range`` by the sensor's range bound.

    Notes
    -----
    An invalid beam's range is stored as ``inf`` whatever was given (NaN included); a valid
    beam must have a finite range ρ ≥ 0.
    """

    angles: FloatArray
    ranges: FloatArray
    valid: BoolArray
    true_segment: IntArray | None = None
    mount: tuple[float, float, float] = _NO_MOUNT
    min_range: float = 0.0
    max_range: float = math.inf

    def __post_init__(self) -> None:
        names = ("angles", "ranges", "valid") + (() if self.true_segment is None
                                                  else ("true_segment",))
        raw = {name: np.asarray(getattr(self, name)) for name in names}
        kinds = {"angles": "iuf", "ranges": "iuf", "valid": "b", "true_segment": "iu"}
        expected = {"angles": "real numbers", "ranges": "real numbers", "valid": "booleans",
                    "true_segment": "integers"}
        for name, arr in raw.items():
            if arr.dtype.kind not in kinds[name]:
                raise ValidationError(
                    f"{name}: expected an array of {expected[name]}, found dtype {arr.dtype}"
                )
        angles = check_shape(raw["angles"], (None,), "angles")
        b = angles.shape[0]
        for name in names[2:]:
            if raw[name].shape != (b,):
                raise ShapeError(
                    f"{name}: expected shape ({b},) (one entry per beam), found {raw[name].shape}"
                )
        valid = raw["valid"].copy()
        if raw["ranges"].shape == (b,):  # NaN means no return on an invalid beam
            raw["ranges"] = np.where(valid, raw["ranges"], math.inf)
        ranges = check_shape(raw["ranges"], (b,), "ranges", allow_inf=True)
        # a returned beam has a finite range ρ ≥ 0; a beam without return has ρ = inf
        bad = valid & ~(np.isfinite(ranges) & (ranges >= 0.0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValidationError(
                f"ranges[{i}]: expected a finite range >= 0 for a valid beam, found {ranges[i]}"
            )
        arrays = {"angles": angles.copy(), "ranges": ranges, "valid": valid}
        if self.true_segment is not None:
            segment = raw["true_segment"].astype(np.int64)
            if (segment < -1).any():
                i = int(np.flatnonzero(segment < -1)[0])
                raise ValidationError(
                    f"true_segment[{i}]: expected a segment index >= -1, found {segment[i]}"
                )
            arrays["true_segment"] = segment
        for name, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "mount", _mount3(self.mount))
        lo = check_finite_scalar(self.min_range, "min_range")
        hi = check_finite_scalar(self.max_range, "max_range", allow_inf=True)
        if not 0.0 <= lo < hi:
            raise ValidationError(
                f"min_range, max_range: expected 0 <= min_range < max_range, found {lo} and {hi}")
        object.__setattr__(self, "min_range", lo)
        object.__setattr__(self, "max_range", hi)

    @classmethod
    def from_readings(
        cls,
        angles: ArrayLike,
        readings: ArrayLike,
        *,
        min_range: float = 0.0,
        max_range: float = math.inf,
        mount: ArrayLike = _NO_MOUNT,
    ) -> Scan:
        """A real scan from raw readings (no ground truth).

        Parameters
        ----------
        angles : array_like, shape (B,)
            Bearings in the laser's frame (radians).
        readings : array_like, shape (B,)
            Raw ranges (inches); NaN and ±inf are allowed (no return).
        min_range, max_range : float
            A reading ``r`` is a return iff ``r`` is finite, ``r > 0`` and
            ``min_range <= r < max_range``; every other beam is invalid (range ``inf``).
        mount : array_like, shape (3,)
            The laser's pose in the robot frame (inches, radians).
        """
        r = as_float_array(readings, "readings")
        with np.errstate(invalid="ignore"):  # NaN compares false: no return
            valid = np.isfinite(r) & (r > 0.0) & (r >= min_range) & (r < max_range)
        return cls(angles, np.where(valid, r, math.inf), valid, None, mount,  # type: ignore[arg-type]
                   min_range, max_range)

    @classmethod
    def _from_fresh(
        cls, angles: FloatArray, ranges: FloatArray, valid: BoolArray, segment: IntArray,
        mount: tuple[float, float, float] = _NO_MOUNT, min_range: float = 0.0,
        max_range: float = math.inf,
    ) -> Scan:
        """Wrap arrays the caller has just created (no copies; they are made read-only)."""
        obj = object.__new__(cls)
        for name, arr in (("angles", angles), ("ranges", ranges), ("valid", valid),
                          ("true_segment", segment)):
            if arr.flags.writeable:
                arr.setflags(write=False)
            object.__setattr__(obj, name, arr)
        object.__setattr__(obj, "mount", mount)
        object.__setattr__(obj, "min_range", min_range)
        object.__setattr__(obj, "max_range", max_range)
        return obj

    @property
    def n_valid(self) -> int:
        """Number of beams with a return."""
        return int(np.count_nonzero(self.valid))

    def points(self) -> FloatArray:
        """Robot-frame points of the valid beams, shape (n_valid, 2).

        ``m + R(m_θ) ρ (cos β, sin β)`` for the mount ``m``; ``ρ (cos β, sin β)`` without one.
        """
        r = self.ranges[self.valid]
        b = self.angles[self.valid]
        if self.mount == _NO_MOUNT:
            return np.stack([r * np.cos(b), r * np.sin(b)], axis=1)
        mx, my, mt = self.mount
        return np.stack([mx + r * np.cos(b + mt), my + r * np.sin(b + mt)], axis=1)


class RayShare(NamedTuple):
    """Poses grouped by the world rays they cast (:meth:`LaserSensor.shared_rays`).

    Pose r is group ``group[r]``'s reference pose (``poses``, (G, 3)) turned by ``offset[r]``
    lattice steps, so its beam i is the group's lattice ray ``offset[r] + i``
    (:meth:`LaserSensor.lattice_angles`). ``n`` lattice rays are cast per group, ``n_beams``
    per pose.
    """

    group: IntArray
    offset: IntArray
    poses: FloatArray
    n: int
    n_beams: int

    def chunks(self, max_rows: int) -> Iterator[tuple[IntArray, RayShare]]:
        """The poses in chunks of whole groups (about ``max_rows`` each, at least one group).

        Yields the chunk's pose indices (grouped, ascending within a group) and its own
        :class:`RayShare` (groups renumbered). A pose's group, offset and reference never
        depend on the chunking, so neither do the rays it reads.
        """
        order = np.argsort(self.group, kind="stable")
        counts = np.bincount(self.group, minlength=self.poses.shape[0])
        ends = np.cumsum(counts)
        g0 = 0
        while g0 < counts.shape[0]:
            start = ends[g0] - counts[g0]
            g1 = max(g0 + 1, int(np.searchsorted(ends, start + max_rows, side="right")))
            rows = order[start:ends[g1 - 1]]
            offset = self.offset[rows]
            yield rows, RayShare(self.group[rows] - g0, offset, self.poses[g0:g1],
                                 int(offset.max()) + self.n_beams, self.n_beams)
            g0 = g1

    def gather(self, *per_group: np.ndarray) -> list[np.ndarray]:
        """The (P, n_beams) per-pose arrays of (G, n) per-group ones (each pose's window)."""
        cols = (self.group * self.n + self.offset)[:, None] + np.arange(self.n_beams)[None, :]
        return [np.take(a.reshape(-1), cols) for a in per_group]


@dataclass(frozen=True)
class LaserSensor:
    """A planar laser range finder with bounded range and bearing errors.

    Parameters
    ----------
    n_beams : int
        Number of beams B (≥ 1). Derived from ``bearings`` when those are given.
    fov : float
        Field of view (radians, 0 < fov ≤ 2π). A full circle has beams at
        ``−π + 2πi/B``; a partial one spreads B beams from ``−fov/2`` to ``+fov/2``. Derived
        from ``bearings`` when those are given (:attr:`beam_angles`).
    max_range : float
        Maximum range (inches, > 0).
    range_error : float
        Bound on the random range error (uniform in ``±range_error``), inches, ≥ 0.
    bearing_error : float
        Bound on the random bearing error (uniform in ``±bearing_error``), radians, ≥ 0.
    range_bias : float
        Systematic range error (inches), counted inside :attr:`range_bound`.
    bearing_bias : float
        Systematic bearing error (radians), counted inside :attr:`bearing_bound`.
    bearings : tuple of float, optional
        Explicit bearings (radians, B ≥ 2, spanning at most a circle), in the laser's frame;
        see :meth:`uniform`. ``n_beams`` and ``fov`` are then derived: leave them at their
        defaults or give the derived values.
    min_range : float
        Minimum range (inches, ≥ 0, < max_range): a true range below it gives no return.
    mount : (float, float, float)
        The laser's pose ``(x, y, θ)`` in the robot frame (inches, radians).

    Notes
    -----
    Paper section 4.1 (the sensed vector sˢ and its error model); section 5 (a laser range
    sensor on a Nomad-200; the paper gives no figures for it, see :func:`paper_sensor`).
    """

    n_beams: int = 360
    fov: float = _TWO_PI
    max_range: float = 60.0
    range_error: float = 0.0
    bearing_error: float = 0.0
    range_bias: float = 0.0
    bearing_bias: float = 0.0
    bearings: tuple[float, ...] | None = None
    min_range: float = 0.0
    mount: tuple[float, float, float] = _NO_MOUNT

    def __post_init__(self) -> None:
        if self.bearings is not None:
            self._derive_layout()
        nb = self.n_beams
        if isinstance(nb, bool) or not isinstance(nb, int | np.integer) or nb < 1:
            raise ValidationError(f"n_beams: expected an integer >= 1, found {nb!r}")
        object.__setattr__(self, "n_beams", int(nb))
        fov = check_finite_scalar(self.fov, "fov")
        if not 0.0 < fov <= _TWO_PI:
            raise ValidationError(f"fov: expected a number in (0, 2π], found {fov}")
        object.__setattr__(self, "fov", fov)
        mr = check_finite_scalar(self.max_range, "max_range")
        if mr <= 0.0:
            raise ValidationError(f"max_range: expected a number > 0, found {mr}")
        object.__setattr__(self, "max_range", mr)
        for name in ("range_error", "bearing_error"):
            v = check_finite_scalar(getattr(self, name), name)
            if v < 0.0:
                raise ValidationError(f"{name}: expected a number >= 0, found {v}")
            object.__setattr__(self, name, v)
        for name in ("range_bias", "bearing_bias"):
            object.__setattr__(self, name, check_finite_scalar(getattr(self, name), name))
        if self.bearing_bound >= math.pi:
            raise ValidationError(
                f"bearing_error + |bearing_bias|: expected < π, found {self.bearing_bound}"
            )
        lo = check_finite_scalar(self.min_range, "min_range")
        if not 0.0 <= lo < mr:
            raise ValidationError(
                f"min_range: expected a number in [0, max_range = {mr}), found {lo}")
        object.__setattr__(self, "min_range", lo)
        object.__setattr__(self, "mount", _mount3(self.mount))

    def _derive_layout(self) -> None:
        """Set ``n_beams`` and ``fov`` from explicit ``bearings`` (refusing other values)."""
        beta = check_shape(np.asarray(self.bearings, dtype=np.float64), (None,), "bearings")
        b = beta.shape[0]
        if b < 2:
            raise ShapeError(f"bearings: expected at least 2 bearings, found {b}")
        span = float(beta.max() - beta.min())
        steps = np.diff(beta)
        step = span / (b - 1)  # the mean spacing
        uniform = float(np.max(np.abs(np.abs(steps) - step))) <= _UNIFORM_RTOL * step
        # a uniform layout covers b steps (a circle when b·δ = 2π); any other its span
        fov = min(b * step, _TWO_PI) if uniform and b * step >= _TWO_PI * (1 - _UNIFORM_RTOL) \
            else span
        if not 0.0 < span < _TWO_PI:
            raise ValidationError(
                f"bearings: expected distinct bearings spanning less than 2π, found a span of "
                f"{span}")
        for name, derived, default in (("n_beams", b, 360), ("fov", fov, _TWO_PI)):
            given = getattr(self, name)
            if given != default and not math.isclose(given, derived, rel_tol=1e-12):
                raise ValidationError(
                    f"{name}: derived from bearings ({derived}), found {given}; leave it out")
        object.__setattr__(self, "bearings", tuple(beta.tolist()))
        object.__setattr__(self, "n_beams", b)
        object.__setattr__(self, "fov", fov)

    @classmethod
    def uniform(cls, angle_min: float, angle_increment: float, n_beams: int,
                **kwargs: Any) -> LaserSensor:
        """A sensor with bearings ``angle_min + i · angle_increment``, ``i = 0 … n_beams − 1``.

        The layout of a ROS ``LaserScan`` and of a CARMEN laser line; ``kwargs`` are the other
        parameters of :class:`LaserSensor`.
        """
        a0 = check_finite_scalar(angle_min, "angle_min")
        da = check_finite_scalar(angle_increment, "angle_increment")
        if isinstance(n_beams, bool) or not isinstance(n_beams, int | np.integer) or n_beams < 2:
            raise ValidationError(f"n_beams: expected an integer >= 2, found {n_beams!r}")
        if da == 0.0:
            raise ValidationError("angle_increment: expected a non-zero number, found 0.0")
        return cls(bearings=tuple((a0 + da * np.arange(int(n_beams))).tolist()), **kwargs)

    # ----------------------------------------------------------------- geometry
    @cached_property
    def beam_angles(self) -> FloatArray:
        """Nominal beam bearings β relative to the laser's heading, shape (B,)."""
        b = self.n_beams
        if self.bearings is not None:
            out = np.array(self.bearings, dtype=np.float64)
        elif self.fov >= _TWO_PI:
            out = -math.pi + _TWO_PI * np.arange(b) / b  # β_i = −π + 2πi/B
        elif b == 1:
            out = np.zeros(1)
        else:
            out = -0.5 * self.fov + self.fov * np.arange(b) / (b - 1)  # −fov/2 … +fov/2
        out.setflags(write=False)
        return out

    @cached_property
    def _beam_table(self) -> tuple[float | None, FloatArray, FloatArray, FloatArray]:
        return beam_table(self.beam_angles)

    @property
    def beam_step(self) -> float:
        """Angle between consecutive beams (radians); the mean spacing of explicit bearings."""
        if self.bearings is not None:
            return float(np.ptp(self.beam_angles)) / (self.n_beams - 1)
        if self.fov >= _TWO_PI:
            return _TWO_PI / self.n_beams
        return self.fov / (self.n_beams - 1) if self.n_beams > 1 else 0.0

    @property
    def lattice_step(self) -> float | None:
        """δ if the beams lie on a lattice ``βᵢ = β₀ + iδ``, else None.

        The generated layouts (a full circle, or ``fov`` spread over ``n_beams ≥ 2``) are
        uniform by construction; explicit bearings count when their spacings agree with their
        mean within 1e-9 of it. A lattice is what lets poses at one position whose headings
        differ by multiples of δ share their world rays (:meth:`shared_rays`).
        """
        if self.n_beams < 2:
            return None
        step = self.beam_step
        if self.bearings is not None:
            gaps = np.diff(self.beam_angles)
            if not (step > 0.0 and float(np.max(np.abs(gaps - step))) <= _UNIFORM_RTOL * step):
                return None
        return step

    def shared_rays(self, poses: FloatArray) -> RayShare | None:
        """Group robot poses by the world rays they cast, or None if that saves little.

        With the beams on a lattice ``βᵢ = β₀ + iδ`` (:attr:`lattice_step`) and the laser on
        the rotation axis (mount ``x = y = 0``), poses ``(x, y, θ)`` and ``(x, y, θ + kδ)``
        cast the same world rays, the second's beam i being the first's beam ``i + k``. Poses
        are grouped by exact position and beam phase ``(θ mod δ)/δ`` (within
        :data:`~setfusion.tolerances.BEAM_PHASE_TOL`); a group's reference is its smallest
        heading. None when there is no lattice, the laser is off the axis, a group's headings
        span more than a turn, or the groups would cast at least half as many rays as the
        poses' beams.
        """
        q = check_shape(poses, (None, 3), "poses")
        step = self.lattice_step
        P, B = q.shape[0], self.n_beams
        if step is None or self.mount[0] != 0.0 or self.mount[1] != 0.0 or P < 2:
            return None
        ph = np.mod(q[:, 2], step) / step  # beam phase in [0, 1)
        ph_key = np.round(ph / BEAM_PHASE_TOL)
        ph_key[ph_key >= round(1.0 / BEAM_PHASE_TOL)] = 0.0  # a phase of 1 is a phase of 0
        keys = np.column_stack([q[:, :2], ph_key])
        _, first, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        inv = inv.reshape(-1).astype(np.int64)
        ref = np.full(first.shape[0], np.inf)
        np.minimum.at(ref, inv, q[:, 2])  # a group's smallest heading
        offset = np.rint((q[:, 2] - ref[inv]) / step).astype(np.int64)
        n = int(offset.max()) + B
        if n - B > _TWO_PI / step + 1.0 or 2 * first.shape[0] * n >= P * B:
            return None
        return RayShare(inv, offset, np.column_stack([q[first, :2], ref]), n, B)

    def lattice_angles(self, n: int) -> FloatArray:
        """The first ``n`` bearings of the beams' lattice ``β₀ + jδ`` (:attr:`lattice_step`).

        For ``j < n_beams`` these are :attr:`beam_angles` (the same expression, bit for bit,
        for the generated layouts); further ones continue the lattice past the last beam (they
        may wrap past 2π: a direction is a direction).
        """
        step = self.lattice_step
        if step is None:
            raise ValidationError("lattice_angles: the sensor's beams are not uniformly "
                                  "spaced (lattice_step is None)")
        if n < self.n_beams:
            raise ValidationError(f"n: expected at least n_beams = {self.n_beams}, found {n}")
        j = np.arange(n)
        if self.bearings is not None:
            return self.beam_angles[0] + step * j
        if self.fov >= _TWO_PI:
            return -math.pi + _TWO_PI * j / self.n_beams  # β_j = −π + 2πj/B
        return -0.5 * self.fov + self.fov * j / (self.n_beams - 1)  # −fov/2 + j·fov/(B − 1)

    @property
    def range_bound(self) -> float:
        """Declared bound on the total range error: ``range_error + |range_bias|``."""
        return self.range_error + abs(self.range_bias)

    @property
    def bearing_bound(self) -> float:
        """Declared bound on the total bearing error: ``bearing_error + |bearing_bias|``."""
        return self.bearing_error + abs(self.bearing_bias)

    # ----------------------------------------------------------------- scans
    def laser_poses(self, poses: FloatArray) -> FloatArray:
        """The laser's poses ``p ⊕ mount`` for robot poses ``p`` (..., 3) (``p`` itself if none)."""
        return poses if self.mount == _NO_MOUNT else compose_pose(poses, self.mount)

    def scan_ranges(self, scan: Scan) -> FloatArray:
        """The ranges of ``scan`` (``inf``: no return), once it is checked to be this sensor's.

        The estimators read a scan with this sensor's layout and bounds, so the scan must have
        its beams: the same number, the same bearings (to 1e-12 rad each, NaN failing) and the
        same mount (to 1e-12 in or rad). A real scan (:meth:`Scan.from_readings`) needs no
        truth; its invalid beams are no returns.
        """
        if not isinstance(scan, Scan):
            raise ValidationError(f"scan: expected a Scan, found {type(scan).__name__}")
        beta = self.beam_angles
        if scan.ranges.shape != beta.shape:
            raise ValidationError(
                f"scan: expected {beta.shape[0]} beams (the sensor's), found "
                f"{scan.ranges.shape[0]}")
        # |Δβ| ≤ 1e-12 per beam (np.allclose with rtol = 0, atol = 1e-12, without its overhead)
        diff = np.abs(scan.angles - beta)
        if not float(np.max(diff)) <= _SAME_LAYOUT_TOL:
            i = int(np.argmax(~(diff <= _SAME_LAYOUT_TOL)))
            raise ValidationError(
                f"scan: expected the sensor's bearings, found angles[{i}] = {scan.angles[i]!r} "
                f"where the sensor has {beta[i]!r}")
        if scan.mount != self.mount and not all(abs(a - b) <= _SAME_LAYOUT_TOL for a, b in
                                                zip(scan.mount, self.mount, strict=True)):
            raise ValidationError(
                f"scan: expected the sensor's mount {self.mount}, found {scan.mount}")
        return np.where(scan.valid, scan.ranges, math.inf)

    def _drop_short(self, r: FloatArray, s: IntArray) -> None:
        """Mark the true ranges below ``min_range`` as no return, in place."""
        if self.min_range > 0.0:
            short = r < self.min_range
            r[short], s[short] = math.inf, -1

    def _scan(self, ranges: FloatArray, valid: BoolArray, segment: IntArray) -> Scan:
        return Scan._from_fresh(self.beam_angles, ranges, valid, segment, self.mount,
                                self.min_range, self.max_range)

    def ideal_scans(self, world: WorldMap, poses: ArrayLike, *,
                    beams: IntArray | slice | None = None, angles: FloatArray | None = None,
                    parallel: bool | None = None) -> tuple[FloatArray, IntArray]:
        """Error-free scans from many poses.

        Parameters
        ----------
        world : WorldMap
            The map.
        poses : array_like, shape (P, 3)
            Robot poses ``(x, y, θ)`` in free space (the laser scans from ``p ⊕ mount``).
        beams : array of int or slice, optional
            The beams to cast (indices into :attr:`beam_angles`); default all.
        angles : ndarray, shape (B,), optional
            Bearings to cast instead of the beams (relative to the laser's heading, for
            example :meth:`lattice_angles`); not with ``beams``.
        parallel : bool or None
            Kernel choice of :func:`~setfusion.world.raycast.cast_scan` (None: automatic).

        Returns
        -------
        ranges : ndarray, shape (P, B)
            ``inf`` where no return (B the number of beams cast).
        segment : ndarray of int64, shape (P, B)
            Index into ``world.segments``, ``-1`` where no return.
        """
        q = self.laser_poses(check_shape(poses, (None, 3), "poses"))
        if angles is not None:
            if beams is not None:
                raise ValidationError("ideal_scans: give beams or angles, not both")
            angles = check_shape(np.asarray(angles, dtype=np.float64), (None,), "angles")
        else:
            angles = self.beam_angles if beams is None else self.beam_angles[beams]
        r, s = cast_scan(world, q, angles, self.max_range, parallel=parallel)
        self._drop_short(r, s)
        return r, s

    def ideal_scan(self, world: WorldMap, pose: ArrayLike) -> Scan:
        """Return the error-free scan from one robot pose ``(x, y, θ)``."""
        q = self.laser_poses(_pose3(pose))
        r, s = scan_one(world, q, self.beam_angles, self._beam_table, self.max_range)
        self._drop_short(r, s)
        return self._scan(r, s >= 0, s)

    def measure(self, world: WorldMap, pose: ArrayLike, rng: np.random.Generator) -> Scan:
        """Return a noisy scan from the true pose: bounded uniform errors plus the biases.

        Each beam i is cast along ``θ + βᵢ + u_βi + bearing_bias`` (θ the laser's heading) and
        reported at the nominal βᵢ; its range is ``rᵢ + u_ri + range_bias`` (clipped at 0), with
        ``u_β ~ U(±bearing_error)``, ``u_r ~ U(±range_error)``. A beam is valid when the true
        cast returns within ``max_range`` and not below ``min_range``; a measured range may then
        exceed ``max_range`` by at most :attr:`range_bound`.

        Parameters
        ----------
        world : WorldMap
            The map.
        pose : array_like, shape (3,)
            The true robot pose (the laser scans from ``pose ⊕ mount``).
        rng : numpy.random.Generator
            Source of the random errors (draws B bearing errors, then B range errors).
        """
        q = self.laser_poses(_pose3(pose))
        if not isinstance(rng, np.random.Generator):
            raise ValidationError(f"rng: expected a numpy Generator, found {type(rng).__name__}")
        b = self.n_beams
        e_beta = rng.uniform(-self.bearing_error, self.bearing_error, b) + self.bearing_bias
        e_r = rng.uniform(-self.range_error, self.range_error, b) + self.range_bias
        r, s = cast_scan(world, q, self.beam_angles + e_beta, self.max_range)
        self._drop_short(r, s)
        valid = np.isfinite(r)
        ranges = np.where(valid, np.maximum(r + e_r, 0.0), math.inf)  # ρ = r + e_r ≥ 0
        return self._scan(ranges, valid, s)


def paper_sensor() -> LaserSensor:
    """Return the laser of the paper's experiments (section 5), with our documented figures.

    The paper names a laser range sensor on a Nomad-200 but gives none of its figures; these
    are our choices:

    * ``n_beams = 360`` over ``fov = 2π`` (1° spacing);
    * ``max_range = 60`` in: short enough that nothing of area B of the paper map is in range
      of path a (area B's obstacles are ≥ 73 in from it), long enough that both of area A's
      bars are seen from the corridor and that area B's obstacles are seen from its channel;
    * ``range_error = 0.5`` in (uniform ±0.5 in), ``bearing_error = 0.25°`` (uniform), no bias.
    """
    return LaserSensor(
        n_beams=360,
        fov=_TWO_PI,
        max_range=60.0,
        range_error=0.5,
        bearing_error=math.radians(0.25),
        range_bias=0.0,
        bearing_bias=0.0,
    )

