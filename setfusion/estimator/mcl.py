"""Monte Carlo localization (a particle filter) on the same scans and the same error bounds.

The baseline most users would pick instead of a set-membership estimator. It knows what the
C-estimator knows, and nothing more:

* **motion**: every particle moves by the odometry motion model
  (:func:`setfusion.world.odometry.apply_motion`) with its own errors drawn uniformly within
  the *declared* bounds (:func:`setfusion.world.odometry.sample_errors`), the bounds the
  C-estimator's maintenance uses; for a general increment ``u°`` with
  :class:`~setfusion.world.odometry.IncrementBounds`, by ``u° + e`` with ``e`` uniform in the box
  of its :meth:`~setfusion.world.odometry.IncrementBounds.limits`;
* **sensor**: the same laser bounds and beams (any bearing layout and mount: the particles'
  rays are cast from the laser's pose, :meth:`setfusion.world.laser.LaserSensor.ideal_scans`).
  A uniform bounded error has a likelihood that is zero outside its bounds, which would kill
  every particle whose ray-cast range misses the reading by more than the bound — with
  finitely many particles, all of them, sooner or later (the true pose is almost never a
  particle). The likelihood used is therefore a *bounded-support
  likelihood with a floor*: a beam whose reading ``ρ`` and the particle's ray-cast range
  ``r̂`` satisfy ``|ρ − r̂| ≤ w`` has likelihood 1, any other beam ``floor`` (default 0.05),
  with the box widened to ``w = widening · (ε_ρ + ρ·ε_β)`` (default ``widening = 2``; the
  ``ρ·ε_β`` term is the lateral displacement of a bearing error at range ρ). A particle's
  weight is ``floor^(number of beams outside their box)``; beams with no return count as
  inside when the particle's ray also has none or ends within ``w`` of the maximum range;
* **workspace prior** (``workspace_prior``, on by default, as the C-estimator's): particles
  whose centre leaves the half-planes ``C`` of
  :func:`setfusion.estimator.constraints.workspace_strips` get weight 0 (unless all do).

Its uncertainty set is the **particle hull**: the convex hull of the particles' positions ×
the smallest arc holding their headings (:meth:`ParticleSet.contains`). Unlike the
C-estimator's set it carries no guarantee: the hull can miss the true pose, and the
comparisons count how often it does.

Notes
-----
Not in the paper (section 2 discusses probabilistic approaches); the sensor model is the
paper's bounded one (section 4.1), the motion model its odometry (section 3). The likelihood
choice and the hull are documented in ``docs/robustness.md``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely

from .._typing import ArrayLike, FloatArray, Pose
from ..errors import ConfigError, ValidationError
from ..sets import AngleInterval, Ellipsoid, wrap_angle
from ..validation import check_finite_scalar, check_instance, check_shape
from ..world.laser import LaserSensor, Scan
from ..world.maps import WorldMap
from ..world.odometry import (
    IncrementBounds,
    MotionCommand,
    OdometryErrorBounds,
    OdometryIncrement,
    apply_motion,
    compose_pose,
    sample_errors,
)
from .constraints import workspace_strips
from .maintenance import Motion, MotionBounds

__all__ = ["MclConfig", "MclLocalizer", "MclUpdateResult", "ParticleSet"]

MIN_SET_VARIANCE = 1e-6
"""Variance (in², rad²) added to the particles' covariance so that the 3σ ellipse stays proper."""


@dataclass(frozen=True)
class MclConfig:
    """Parameters of the particle filter.

    Parameters
    ----------
    n_particles : int
        Number of particles (default 500).
    beam_stride : int
        Every ``beam_stride``-th beam of the scan is used, from the first (default 10: 36 of
        360 beams).
    floor : float
        Likelihood of a beam outside its box, relative to 1 inside (0 < floor < 1).
    widening : float
        Factor (≥ 1) on the box half-width ``ε_ρ + ρ·ε_β``.
    workspace_prior : bool
        Zero weight for particles outside the eroded workspace's half-planes.
    robot_radius : float or None
        Radius of that erosion; None: the map's ``robot_radius`` (0 if it has none).
    resample_fraction : float
        Resample (systematic) when the effective sample size falls below this fraction of
        ``n_particles``.
    seed : int
        Seed of the filter's own random generator.
    """

    n_particles: int = 500
    beam_stride: int = 10
    floor: float = 0.05
    widening: float = 2.0
    workspace_prior: bool = True
    robot_radius: float | None = None
    resample_fraction: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("n_particles", "beam_stride", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < (
                    0 if name == "seed" else 1):
                raise ConfigError(f"{name}: expected an integer >= {0 if name == 'seed' else 1}, "
                                  f"found {v!r}")
        f = check_finite_scalar(self.floor, "floor")
        if not 0.0 < f < 1.0:
            raise ConfigError(f"floor: expected a number in (0, 1), found {f}")
        w = check_finite_scalar(self.widening, "widening")
        if w < 1.0:
            raise ConfigError(f"widening: expected a number >= 1, found {w}")
        r = check_finite_scalar(self.resample_fraction, "resample_fraction")
        if not 0.0 < r <= 1.0:
            raise ConfigError(f"resample_fraction: expected a number in (0, 1], found {r}")
        if self.robot_radius is not None and check_finite_scalar(
                self.robot_radius, "robot_radius") < 0.0:
            raise ConfigError(f"robot_radius: expected a number >= 0, found {self.robot_radius}")


@dataclass(frozen=True)
class ParticleSet:
    """Equally or unequally weighted particles ``(x, y, θ)``.

    Attributes
    ----------
    particles : ndarray, shape (N, 3)
        The particles.
    weights : ndarray, shape (N,)
        Normalized weights (sum 1).
    """

    particles: FloatArray
    weights: FloatArray

    @property
    def mean(self) -> Pose:
        """Weighted mean position and circular mean heading."""
        w = self.weights
        p = self.particles
        th = math.atan2(float(w @ np.sin(p[:, 2])), float(w @ np.cos(p[:, 2])))
        return np.array([float(w @ p[:, 0]), float(w @ p[:, 1]), th])

    def covariance(self) -> FloatArray:
        """Weighted covariance of ``(x, y, θ − θ̄)`` (heading deviations wrapped)."""
        m = self.mean
        d = self.particles - m
        d[:, 2] = wrap_angle(d[:, 2])
        return (d * self.weights[:, None]).T @ d + MIN_SET_VARIANCE * np.eye(3)

    def ellipse(self, sigma: float = 3.0) -> Ellipsoid:
        """The ``sigma``-σ ellipse of the positions."""
        return Ellipsoid(self.mean[:2], (sigma * sigma) * self.covariance()[:2, :2])

    def heading_arc(self) -> AngleInterval:
        """The smallest arc about the mean heading holding every particle's heading."""
        th = self.mean[2]
        dev = np.abs(wrap_angle(self.particles[:, 2] - th))
        return AngleInterval(float(th), max(float(dev.max()), MIN_SET_VARIANCE))

    def hull(self):  # noqa: ANN201 - shapely geometry
        """Convex hull of the positions (a shapely geometry; a point or segment if degenerate)."""
        return shapely.MultiPoint(self.particles[:, :2]).convex_hull

    def hull_area(self) -> float:
        """Area of :meth:`hull` (in²)."""
        return float(self.hull().area)

    def contains(self, pose: ArrayLike) -> bool:
        """Whether ``pose`` lies in the particle hull × the heading arc (boundary included)."""
        import shapely

        q = check_shape(pose, (3,), "pose")
        inside_xy = bool(shapely.intersects(self.hull(), shapely.Point(q[0], q[1])))
        return inside_xy and bool(self.heading_arc().contains(float(q[2])))


@dataclass(frozen=True)
class MclUpdateResult:
    """Outcome of one measurement update.

    Attributes
    ----------
    particles : ParticleSet
        The posterior particles (after resampling, if it happened).
    effective_size : float
        ``1 / Σ wᵢ²`` before resampling.
    resampled : bool
        Whether the particles were resampled.
    mean_outside : float
        Mean (over particles, weighted) number of beams outside their box.
    seconds : float
        Wall time.
    """

    particles: ParticleSet
    effective_size: float
    resampled: bool
    mean_outside: float
    seconds: float


class MclLocalizer:
    """Particle filter with the odometry motion model and a floored bounded-box likelihood.

    Parameters
    ----------
    world : WorldMap
        The map.
    sensor : LaserSensor
        The laser (its bounds give the boxes; every ``beam_stride``-th beam is cast; any field
        of view, bearing layout and mount).
    odometry : OdometryErrorBounds or IncrementBounds
        Declared odometry bounds (the particles' errors are drawn within them): a command's,
        or an increment's (:meth:`predict`).
    config : MclConfig, optional
        Parameters.
    """

    def __init__(self, world: WorldMap, sensor: LaserSensor,
                 odometry: OdometryErrorBounds | IncrementBounds,
                 config: MclConfig | None = None) -> None:
        check_instance(world, WorldMap, "world")
        check_instance(sensor, LaserSensor, "sensor")
        if not isinstance(odometry, OdometryErrorBounds | IncrementBounds):
            raise ValidationError(f"odometry: expected OdometryErrorBounds or IncrementBounds, "
                                  f"found {type(odometry).__name__}")
        self.world = world
        self.sensor = sensor
        self.odometry: MotionBounds = odometry
        self.config = config if config is not None else MclConfig()
        cfg = self.config
        if cfg.beam_stride > sensor.n_beams:
            raise ConfigError(f"beam_stride: expected at most the sensor's {sensor.n_beams} "
                              f"beams, found {cfg.beam_stride}")
        self._beams = slice(None, None, cfg.beam_stride)  # the beams used
        self._rng = np.random.default_rng(cfg.seed)
        self._ws: tuple[FloatArray, FloatArray] | None = None
        if cfg.workspace_prior:
            rr = cfg.robot_radius
            if rr is None:
                rr = world.robot_radius if world.robot_radius is not None else 0.0
            hs = workspace_strips(world, float(rr))
            self._ws = (np.array([h.normal for h in hs]), np.array([h.hi for h in hs]))
        self.particles = ParticleSet(np.zeros((1, 3)), np.ones(1))

    # ----------------------------------------------------------------- steps
    def initialize(self, pose: ArrayLike, position_radius: float,
                   heading_halfwidth: float) -> ParticleSet:
        """Particles uniform in the disk of ``position_radius`` × ``θ ± heading_halfwidth``."""
        q = check_shape(pose, (3,), "pose")
        n = self.config.n_particles
        r = position_radius * np.sqrt(self._rng.uniform(0.0, 1.0, n))  # uniform in the disk
        a = self._rng.uniform(-math.pi, math.pi, n)
        th = q[2] + self._rng.uniform(-heading_halfwidth, heading_halfwidth, n)
        p = np.column_stack([q[0] + r * np.cos(a), q[1] + r * np.sin(a), wrap_angle(th)])
        self.particles = ParticleSet(p, np.full(n, 1.0 / n))
        return self.particles

    def initialize_global(self) -> ParticleSet:
        """Particles uniform over the map's free space × the whole circle (a global start).

        Positions are drawn uniformly in the bounding box of ``world.free_space`` and kept
        where they fall inside it, in rounds of ``n_particles`` draws, until ``n_particles``
        are kept (at most 1,000 rounds; a free space that small raises
        :class:`~setfusion.errors.ValidationError`). Headings are uniform on ``[−π, π)``.
        """
        n = self.config.n_particles
        free = self.world.free_space
        x0, y0, x1, y1 = free.bounds
        kept: list[FloatArray] = []
        count = 0
        for _ in range(1000):
            xy = np.column_stack([self._rng.uniform(x0, x1, n), self._rng.uniform(y0, y1, n)])
            xy = xy[shapely.contains_xy(free, xy[:, 0], xy[:, 1])]
            kept.append(xy)
            count += xy.shape[0]
            if count >= n:
                break
        else:
            raise ValidationError(f"world: expected a free space that uniform draws in its "
                                  f"bounding box hit, found {count} hits in {1000 * n} draws")
        xy = np.concatenate(kept)[:n]
        th = self._rng.uniform(-math.pi, math.pi, n)
        self.particles = ParticleSet(np.column_stack([xy, th]), np.full(n, 1.0 / n))
        return self.particles

    def predict(self, command: Motion) -> ParticleSet:
        """Move every particle with its own errors drawn within the declared bounds.

        A :class:`MotionCommand` with the command bounds (:func:`apply_motion`,
        :func:`sample_errors`); an :class:`OdometryIncrement` (or a command, read as its
        increment) with :class:`IncrementBounds`: ``p ⊕ (u° + e)``, ``e`` uniform in
        ``±limits(u°)``.
        """
        b = self.odometry
        p = self.particles.particles
        if isinstance(b, OdometryErrorBounds):
            if not isinstance(command, MotionCommand):
                raise ValidationError(
                    f"command: expected a MotionCommand with OdometryErrorBounds, found "
                    f"{type(command).__name__}")
            moved = np.array([apply_motion(q, command, sample_errors(b, self._rng)) for q in p])
        else:
            u = command.increment() if isinstance(command, MotionCommand) else command
            if not isinstance(u, OdometryIncrement):
                raise ValidationError(f"command: expected an OdometryIncrement or a "
                                      f"MotionCommand, found {type(command).__name__}")
            lim = np.array(b.limits(u))
            e = self._rng.uniform(-lim, lim, (p.shape[0], 3))  # e uniform in ±limits(u°)
            moved = compose_pose(p, u.as_array() + e)  # p ⊕ (u° + e)
        self.particles = ParticleSet(moved, self.particles.weights)
        return self.particles

    def outside_counts(self, scan: Scan) -> FloatArray:
        """Per particle, the number of used beams whose reading is outside its box."""
        rho = self.sensor.scan_ranges(scan)[self._beams]
        expected, _ = self.sensor.ideal_scans(self.world, self.particles.particles,
                                              beams=self._beams)
        s = self.sensor
        w = self.config.widening * (s.range_bound + np.where(np.isfinite(rho), rho, s.max_range)
                                    * s.bearing_bound)  # w = widening·(ε_ρ + ρ·ε_β)
        both_finite = np.isfinite(rho)[None, :] & np.isfinite(expected)
        zero = np.zeros_like(expected)
        diff = np.abs(np.where(both_finite, expected, zero)
                      - np.where(both_finite, rho[None, :], zero))  # |r̂ − ρ| where both exist
        inside = both_finite & (diff <= w[None, :])
        # no return read: inside if the particle's ray has none or ends near the maximum range
        no_read = ~np.isfinite(rho)[None, :]
        inside |= no_read & (~np.isfinite(expected) | (expected >= s.max_range - w[None, :]))
        # a return read where the particle's ray has none: inside only near the maximum range
        inside |= (np.isfinite(rho)[None, :] & ~np.isfinite(expected)
                   & (rho[None, :] >= s.max_range - w[None, :]))
        return (~inside).sum(axis=1).astype(float)

    def update(self, scan: Scan) -> MclUpdateResult:
        """Weight by ``floor^(beams outside)`` (× the workspace prior), resample when needed."""
        t0 = time.perf_counter()
        cfg = self.config
        out = self.outside_counts(scan)
        logw = np.log(self.particles.weights) + out * math.log(cfg.floor)
        if self._ws is not None:
            A, b = self._ws
            bad = (self.particles.particles[:, :2] @ A.T > b[None, :]).any(axis=1)
            if not bad.all():
                logw[bad] = -math.inf
        logw -= logw.max()
        w = np.exp(logw)
        w /= w.sum()
        ess = float(1.0 / np.sum(w * w))  # N_eff = 1 / Σ wᵢ²
        mean_out = float(w @ out)
        resampled = ess < cfg.resample_fraction * cfg.n_particles
        p = self.particles.particles
        if resampled:
            n = cfg.n_particles
            u = (self._rng.uniform() + np.arange(n)) / n  # systematic resampling
            idx = np.minimum(np.searchsorted(np.cumsum(w), u), n - 1)
            p, w = p[idx].copy(), np.full(n, 1.0 / n)
        self.particles = ParticleSet(p, w)
        return MclUpdateResult(self.particles, ess, resampled, mean_out,
                               time.perf_counter() - t0)
