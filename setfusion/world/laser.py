"""A laser range sensor with bounded errors.

The sensor casts ``n_beams`` beams over a field of view ``fov`` around the robot's heading.
Its errors are *bounded* (the set-membership premise of the paper): each measured range is
``r + e_r`` with ``e_r = u_r + range_bias``, ``|u_r| ≤ range_error`` uniform, and each beam is
cast along ``β + e_β`` with ``e_β = u_β + bearing_bias``, ``|u_β| ≤ bearing_error`` uniform,
while it is reported at its nominal bearing β. The bounds the estimator may rely on are
:attr:`LaserSensor.range_bound` ``= range_error + |range_bias|`` and
:attr:`LaserSensor.bearing_bound` ``= bearing_error + |bearing_bias|``. A beam with no return
within ``max_range`` is marked invalid (range ``inf``), never given a fake value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .._typing import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import ShapeError, ValidationError
from ..validation import check_finite_scalar, check_shape
from .raycast import beam_table, cast_scan, scan_one

if TYPE_CHECKING:
    from .maps import WorldMap

__all__ = ["LaserSensor", "Scan", "paper_sensor"]

_TWO_PI = 2.0 * math.pi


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
        Nominal robot-frame bearings β of the beams.
    ranges : ndarray, shape (B,)
        Measured ranges (inches), ``inf`` where no return.
    valid : ndarray of bool, shape (B,)
        Whether the beam returned.
    true_segment : ndarray of int64, shape (B,)
        Ground truth: index into ``world.segments`` of the segment hit, ``-1`` for none. For
        tests and diagnostics only: the estimator must not use it.
    """

    angles: FloatArray
    ranges: FloatArray
    valid: BoolArray
    true_segment: IntArray

    def __post_init__(self) -> None:
        raw = {name: np.asarray(getattr(self, name)) for name in
               ("angles", "ranges", "valid", "true_segment")}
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
        ranges = check_shape(raw["ranges"], (b,), "ranges", allow_inf=True)
        for name in ("valid", "true_segment"):
            if raw[name].shape != (b,):
                raise ShapeError(
                    f"{name}: expected shape ({b},) (one entry per beam), found {raw[name].shape}"
                )
        valid = raw["valid"].copy()
        segment = raw["true_segment"].astype(np.int64)
        # a returned beam has a finite range ρ ≥ 0; a beam without return has ρ = inf
        bad = valid & ~(np.isfinite(ranges) & (ranges >= 0.0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValidationError(
                f"ranges[{i}]: expected a finite range >= 0 for a valid beam, found {ranges[i]}"
            )
        if (segment < -1).any():
            i = int(np.flatnonzero(segment < -1)[0])
            raise ValidationError(
                f"true_segment[{i}]: expected a segment index >= -1, found {segment[i]}"
            )
        for name, arr in (("angles", angles.copy()), ("ranges", ranges.copy()),
                          ("valid", valid), ("true_segment", segment)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def _from_fresh(
        cls, angles: FloatArray, ranges: FloatArray, valid: BoolArray, segment: IntArray
    ) -> Scan:
        """Wrap arrays the caller has just created (no copies; they are made read-only)."""
        obj = object.__new__(cls)
        for name, arr in (("angles", angles), ("ranges", ranges), ("valid", valid),
                          ("true_segment", segment)):
            if arr.flags.writeable:
                arr.setflags(write=False)
            object.__setattr__(obj, name, arr)
        return obj

    @property
    def n_valid(self) -> int:
        """Number of beams with a return."""
        return int(np.count_nonzero(self.valid))

    def points(self) -> FloatArray:
        """Robot-frame points ``ρ (cos β, sin β)`` of the valid beams, shape (n_valid, 2)."""
        r = self.ranges[self.valid]
        b = self.angles[self.valid]
        return np.stack([r * np.cos(b), r * np.sin(b)], axis=1)


@dataclass(frozen=True)
class LaserSensor:
    """A planar laser range finder with bounded range and bearing errors.

    Parameters
    ----------
    n_beams : int
        Number of beams B (≥ 1).
    fov : float
        Field of view (radians, 0 < fov ≤ 2π). A full circle has beams at
        ``−π + 2πi/B``; a partial one spreads B beams from ``−fov/2`` to ``+fov/2``.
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

    def __post_init__(self) -> None:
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

    # ----------------------------------------------------------------- geometry
    @cached_property
    def beam_angles(self) -> FloatArray:
        """Nominal beam bearings β relative to the heading, shape (B,)."""
        b = self.n_beams
        if self.fov >= _TWO_PI:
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
        """Angle between consecutive beams (radians)."""
        if self.fov >= _TWO_PI:
            return _TWO_PI / self.n_beams
        return self.fov / (self.n_beams - 1) if self.n_beams > 1 else 0.0

    @property
    def range_bound(self) -> float:
        """Declared bound on the total range error: ``range_error + |range_bias|``."""
        return self.range_error + abs(self.range_bias)

    @property
    def bearing_bound(self) -> float:
        """Declared bound on the total bearing error: ``bearing_error + |bearing_bias|``."""
        return self.bearing_error + abs(self.bearing_bias)

    # ----------------------------------------------------------------- scans
    def ideal_scans(self, world: WorldMap, poses: ArrayLike) -> tuple[FloatArray, IntArray]:
        """Error-free scans from many poses.

        Parameters
        ----------
        world : WorldMap
            The map.
        poses : array_like, shape (P, 3)
            Poses ``(x, y, θ)`` in free space.

        Returns
        -------
        ranges : ndarray, shape (P, B)
            ``inf`` where no return.
        segment : ndarray of int64, shape (P, B)
            Index into ``world.segments``, ``-1`` where no return.
        """
        q = check_shape(poses, (None, 3), "poses")
        return cast_scan(world, q, self.beam_angles, self.max_range)

    def ideal_scan(self, world: WorldMap, pose: ArrayLike) -> Scan:
        """Return the error-free scan from one pose ``(x, y, θ)``."""
        q = _pose3(pose)
        r, s = scan_one(world, q, self.beam_angles, self._beam_table, self.max_range)
        return Scan._from_fresh(self.beam_angles, r, s >= 0, s)

    def measure(self, world: WorldMap, pose: ArrayLike, rng: np.random.Generator) -> Scan:
        """Return a noisy scan from the true pose: bounded uniform errors plus the biases.

        Each beam i is cast along ``θ + βᵢ + u_βi + bearing_bias`` and reported at the
        nominal βᵢ; its range is ``rᵢ + u_ri + range_bias`` (clipped at 0), with
        ``u_β ~ U(±bearing_error)``, ``u_r ~ U(±range_error)``. A beam is valid when the true
        cast returns within ``max_range``; a measured range may then exceed ``max_range`` by at
        most :attr:`range_bound`.

        Parameters
        ----------
        world : WorldMap
            The map.
        pose : array_like, shape (3,)
            The true pose.
        rng : numpy.random.Generator
            Source of the random errors (draws B bearing errors, then B range errors).
        """
        q = _pose3(pose)
        if not isinstance(rng, np.random.Generator):
            raise ValidationError(f"rng: expected a numpy Generator, found {type(rng).__name__}")
        b = self.n_beams
        e_beta = rng.uniform(-self.bearing_error, self.bearing_error, b) + self.bearing_bias
        e_r = rng.uniform(-self.range_error, self.range_error, b) + self.range_bias
        r, s = cast_scan(world, q, self.beam_angles + e_beta, self.max_range)
        valid = np.isfinite(r)
        ranges = np.where(valid, np.maximum(r + e_r, 0.0), math.inf)  # ρ = r + e_r ≥ 0
        return Scan._from_fresh(self.beam_angles, ranges, valid, s)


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

