"""Extended Kalman filter baseline on the same lines (the probabilistic approach of the paper).

Same sensor model, read as Gaussian: every bounded error is replaced by a zero-mean Gaussian of
the variance of the uniform distribution on its bound interval (``±b → b²/3``). So

* each range error has variance ``range_bound²/3``, each bearing error ``bearing_bound²/3``,
  independent (the bias inside the declared bound is treated as random: the EKF cannot know it);
* the line ``(φ̂, p̂)`` of a segment is the same weighted TLS fit as the C-estimator's
  (:mod:`setfusion.estimator.lines`, same matching and trimming), with its first-order covariance
  (:func:`setfusion.estimator.lines.line_covariance`, Pfister et al. 2003);
* the odometry errors are independent with variances ``bound²/3``: a command's
  ``(ε_d, η_d, κ, ε_φ, η_φ, η_θ)``, propagated through the motion model's Jacobian
  (:func:`motion_jacobians`), or an increment's ``(e_x, e_y, e_θ)`` within its declared
  :meth:`~setfusion.world.odometry.IncrementBounds.limits`, through the Jacobians of the pose
  composition (:func:`increment_jacobians`).

Measurement model of a line matched to map segment ``m`` (``docs/theory.md``, "Line bounds"):
the line ``(φ̂, p̂)`` is fitted to the points seen from the laser (the robot's axes, the laser's
origin ``m = (m_x, m_y)`` in the robot frame), so
``h(x, y, θ) = (αₘ − θ, rₘ − cos αₘ·x − sin αₘ·y − n(αₘ − θ)ᵀm)`` and
``H = [[0, 0, −1], [−cos αₘ, −sin αₘ, n′(αₘ − θ)ᵀm]]`` (``n′(a) = (−sin a, cos a)``; the last
terms vanish for a laser at the robot's origin).
Lines whose normalized innovation ``νᵀS⁻¹ν`` exceeds ``chi2_gate`` are rejected. The filter's
uncertainty is reported as the 3σ ellipse ``{(t − t̂)ᵀΣ_xy⁻¹(t − t̂) ≤ 9}`` and ``θ̂ ± 3σ_θ``
(:meth:`EkfLocalizer.consensus`), which is what the matching uses as its search set.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._typing import ArrayLike, FloatArray, Matrix, Pose
from ..errors import ConfigError, ValidationError
from ..sets import AngleInterval, Ellipsoid, wrap_angle
from ..validation import check_finite_scalar, check_instance, check_shape, check_spd
from ..world.laser import LaserSensor, Scan
from ..world.maps import WorldMap
from ..world.odometry import (
    ERROR_FIELDS,
    IncrementBounds,
    MotionCommand,
    OdometryErrorBounds,
    OdometryIncrement,
    compose_pose,
    odometer_pose,
)
from .core import fit_segment_lines, workspace_record
from .lines import (
    LineBoundConfig,
    LineStatus,
    line_covariance,
    point_error_bound,
)
from .maintenance import Motion, MotionBounds
from .matching import MatchingConfig, MatchResult, PointCode, match_scan, serial_predictor
from .records import WorkspacePrior, laser_record, line_params, segment_table
from .state import Consensus

__all__ = ["EkfConfig", "EkfLocalizer", "EkfUpdateResult", "increment_jacobians",
           "line_measurement", "motion_jacobians", "project_to_halfplanes"]


@dataclass(frozen=True)
class EkfConfig:
    """Parameters of the EKF baseline.

    Parameters
    ----------
    lines, matching : LineBoundConfig, MatchingConfig
        As the C-estimator's (same matching, same ``min_points``).
    sigma_gate : float
        The matching searches the ``sigma_gate``-σ set (default 3).
    chi2_gate : float
        Innovation gate on ``νᵀS⁻¹ν`` (2 degrees of freedom; default 13.8, the 0.999 quantile).
    trim_threshold, max_trim_fraction : float
        Outlier trimming of the lines, as the C-estimator's.
    workspace_prior : bool
        Give the EKF the C-estimator's workspace prior (default False): the robot's centre lies
        in the half-planes ``C`` of :func:`setfusion.estimator.constraints.workspace_strips`.
        The matching's facing test then uses the 3σ ellipse ∩ ``C`` (as the C-estimator's
        gate uses X̃ ∩ ``C``), and a mean that leaves ``C`` is projected back onto it
        (:func:`project_to_halfplanes`, the estimate-projection form of a constrained Kalman
        filter; the covariance is kept).
    directed_gate : bool
        The C-estimator's directed gate (default False): a beam's candidate segments are those
        whose front it can hit.
    robot_radius : float or None
        Erosion radius of the workspace prior; None: the map's ``robot_radius`` (0 if none).
    """

    lines: LineBoundConfig = field(default_factory=LineBoundConfig)
    matching: MatchingConfig = field(default_factory=MatchingConfig)
    sigma_gate: float = 3.0
    chi2_gate: float = 13.8
    trim_threshold: float = 1.5
    max_trim_fraction: float = 0.25
    workspace_prior: bool = False
    directed_gate: bool = False
    robot_radius: float | None = None

    def __post_init__(self) -> None:
        for name in ("sigma_gate", "chi2_gate", "trim_threshold"):
            v = check_finite_scalar(getattr(self, name), name)
            if v <= 0:
                raise ConfigError(f"{name}: expected a number > 0, found {v}")
        f = check_finite_scalar(self.max_trim_fraction, "max_trim_fraction")
        if not 0.0 <= f < 1.0:
            raise ConfigError(f"max_trim_fraction: expected a number in [0, 1), found {f}")
        for name in ("workspace_prior", "directed_gate"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: expected true or false, found {getattr(self, name)!r}")


@dataclass(frozen=True)
class EkfUpdateResult:
    """Outcome of one EKF measurement update.

    Attributes
    ----------
    mean : ndarray, shape (3,)
        Posterior mean ``(x, y, θ)``.
    covariance : ndarray, shape (3, 3)
        Posterior covariance.
    used : tuple of int
        Segments whose line was fused.
    rejected : tuple of (int, str)
        Segments rejected, with the reason (``"gate"`` with its NIS, or a line status).
    match : MatchResult
        The matching (hypotheses over the 3σ set).
    timings : dict
        ``prediction``, ``assignment``, ``fitting``, ``fusion``, ``total`` (s).
    """

    mean: Pose
    covariance: Matrix
    used: tuple[int, ...]
    rejected: tuple[tuple[int, str], ...]
    match: MatchResult
    timings: dict[str, float]


def motion_jacobians(pose: ArrayLike, command: MotionCommand) -> tuple[Matrix, FloatArray]:
    """Jacobians of the motion model at zero error: ``F = ∂x′/∂x`` (3×3), ``G = ∂x′/∂e`` (3×6).

    Error order ``e = (ε_d, η_d, κ, ε_φ, η_φ, η_θ)``, that of
    :data:`~setfusion.world.odometry.ERROR_FIELDS`.
    With ``θ₁ = θ + u``, ``s = d``: ``x′ = x + s cos θ₁``, ``y′ = y + s sin θ₁``, and the chord
    direction ``θ₁ + κs/2`` gives ``∂(x′, y′)/∂κ = (s²/2)(−sin θ₁, cos θ₁)``.
    """
    q = check_shape(pose, (3,), "pose")
    u, s = command.turn, command.distance
    th1 = q[2] + u  # θ₁ = θ + u
    c, sn = math.cos(th1), math.sin(th1)
    F = np.array([[1.0, 0.0, -s * sn], [0.0, 1.0, s * c], [0.0, 0.0, 1.0]])
    G = np.array([
        [s * c, c, -0.5 * s * s * sn, -s * sn * u, -s * sn, 0.0],  # ∂x′/∂e
        [s * sn, sn, 0.5 * s * s * c, s * c * u, s * c, 0.0],  # ∂y′/∂e
        [0.0, 0.0, s, u, 1.0, 1.0],  # ∂θ′/∂e
    ])
    return F, G


def increment_jacobians(pose: ArrayLike, increment: OdometryIncrement
                        ) -> tuple[Matrix, Matrix]:
    """Jacobians of ``x′ = x ⊕ u``: ``F = ∂x′/∂x`` (3×3) and ``G = ∂x′/∂u`` (3×3).

    ``x′ = (x + dx cos θ − dy sin θ, y + dx sin θ + dy cos θ, θ + dθ)``
    (:func:`~setfusion.world.odometry.compose_pose`), so ``∂(x′, y′)/∂θ = (−dx sin θ − dy cos θ,
    dx cos θ − dy sin θ)`` and ``G = [[R(θ), 0], [0, 1]]``.
    """
    q = check_shape(pose, (3,), "pose")
    c, sn = math.cos(q[2]), math.sin(q[2])
    dx, dy = increment.dx, increment.dy
    F = np.array([[1.0, 0.0, -dx * sn - dy * c], [0.0, 1.0, dx * c - dy * sn], [0.0, 0.0, 1.0]])
    G = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
    return F, G


def line_measurement(pose: FloatArray, alpha: float, r: float,
                     mount: tuple[float, float] = (0.0, 0.0)) -> tuple[FloatArray, Matrix]:
    """The line ``h(x)`` of map segment ``(αₘ, rₘ)`` seen from ``pose`` and its Jacobian ``H``.

    ``h = (αₘ − θ, rₘ − n(αₘ)ᵀt − n(αₘ − θ)ᵀm)``: the normal angle relative to the robot's
    heading and the distance from the laser at ``m`` (robot frame; the module docstring).
    """
    ca, sa = math.cos(alpha), math.sin(alpha)
    h = np.array([alpha - pose[2], r - ca * pose[0] - sa * pose[1]])  # the laser at 0
    H = np.array([[0.0, 0.0, -1.0], [-ca, -sa, 0.0]])
    mx, my = mount
    if mx != 0.0 or my != 0.0:  # the laser at m: − n(αₘ − θ)ᵀm, and its θ-derivative
        cr, sr = math.cos(alpha - pose[2]), math.sin(alpha - pose[2])
        h[1] -= cr * mx + sr * my
        H[1, 2] = cr * my - sr * mx  # ∂/∂θ of −n(αₘ − θ)ᵀm = n′(αₘ − θ)ᵀm
    return h, H


PROJECTION_SWEEPS = 8
"""Sweeps of successive projections onto the violated half-planes (exact after one sweep for a
rectangle's half-planes; a bound on the work otherwise)."""


def project_to_halfplanes(t: ArrayLike, A: FloatArray, b: FloatArray) -> FloatArray:
    """A point of ``{t : At ≤ b}`` near ``t``: successive projections onto violated half-planes.

    Notes
    -----
    Each step ``t ← t − (aᵀt − b) a / |a|²`` for a violated ``aᵀt > b``. For the workspace of
    a rectangular surface (two pairs of parallel half-planes) one sweep gives the Euclidean
    projection; ``t`` is returned unchanged when it already lies in the set.
    """
    q = np.asarray(t, dtype=float).copy()
    for _ in range(PROJECTION_SWEEPS):
        moved = False
        for a, hi in zip(A, b, strict=True):
            v = float(a @ q) - float(hi)
            if v > 0.0:
                q -= (v / float(a @ a)) * a  # t ← t − (aᵀt − b)a/|a|²
                moved = True
        if not moved:
            break
    return q


class EkfLocalizer:
    """EKF localizer with the C-estimator's matching and lines.

    Parameters
    ----------
    world : WorldMap
        The map.
    sensor : LaserSensor
        The laser (its declared bounds give the variances; any bearing layout and mount).
    odometry : OdometryErrorBounds or IncrementBounds
        Declared odometry bounds (give the process noise): a command's, or an increment's
        (:meth:`predict`).
    mean : array_like, shape (3,)
        Initial mean.
    covariance : array_like, shape (3, 3)
        Initial covariance.
    config : EkfConfig, optional
        Parameters.
    """

    def __init__(self, world: WorldMap, sensor: LaserSensor,
                 odometry: OdometryErrorBounds | IncrementBounds,
                 mean: ArrayLike, covariance: ArrayLike, config: EkfConfig | None = None) -> None:
        check_instance(world, WorldMap, "world")
        check_instance(sensor, LaserSensor, "sensor")
        if not isinstance(odometry, OdometryErrorBounds | IncrementBounds):
            raise ValidationError(f"odometry: expected OdometryErrorBounds or IncrementBounds, "
                                  f"found {type(odometry).__name__}")
        self.world = world
        self.sensor = sensor
        self.odometry: MotionBounds = odometry
        self.config = config if config is not None else EkfConfig()
        m = check_shape(mean, (3,), "mean").copy()
        m[2] = float(wrap_angle(m[2]))
        self.mean: Pose = m
        self.covariance: Matrix = check_spd(covariance, "covariance", n=3)
        seg = world.segments
        self._seg = segment_table(world)
        cfg = self.config
        self._lp = line_params(cfg.lines, cfg.trim_threshold, cfg.max_trim_fraction)
        self._alpha = np.asarray(seg.normal_angle)
        self._r = np.asarray(seg.distance)
        laser = laser_record(sensor)  # β̃ = β + m_θ and the mount m
        self._beam_angles = laser.bearings
        self._mount = (laser.mount_x, laser.mount_y)
        self._predict = serial_predictor(world, sensor)
        # uniform ±b → b²/3, in the error order of motion_jacobians (the schema's)
        self._var_e = (np.array([getattr(odometry, n) ** 2 / 3.0 for n in ERROR_FIELDS])
                       if isinstance(odometry, OdometryErrorBounds) else None)
        self._var_range = sensor.range_bound ** 2 / 3.0
        self._var_bearing = sensor.bearing_bound ** 2 / 3.0
        # the same workspace prior as the C-estimator's (one construction: core.workspace_record)
        self._gate_workspace: WorkspacePrior | None = None
        self._workspace: tuple[FloatArray, FloatArray] | None = None
        if self.config.workspace_prior:
            ws = workspace_record(world, True, self.config.robot_radius)
            self._gate_workspace, self._workspace = ws, (ws.A, ws.b)

    # ----------------------------------------------------------------- views
    def consensus(self, sigma: float = 3.0) -> Consensus:
        """The ``sigma``-σ sets: ellipse ``(t − t̂)ᵀΣ_xy⁻¹(t − t̂) ≤ σ²`` and ``θ̂ ± σσ_θ``."""
        s = check_finite_scalar(sigma, "sigma")
        if s <= 0:
            raise ValidationError(f"sigma: expected a number > 0, found {s}")
        P = self.covariance
        return Consensus(Ellipsoid(self.mean[:2], (s * s) * P[:2, :2]),
                         AngleInterval(float(self.mean[2]), s * math.sqrt(P[2, 2])))

    # ----------------------------------------------------------------- steps
    def predict(self, command: Motion) -> tuple[Pose, Matrix]:
        """Time update: ``x̂ ← odometer(x̂, u)``, ``Σ ← FΣFᵀ + G diag(σ²) Gᵀ``.

        A :class:`MotionCommand` with the command bounds (:func:`motion_jacobians`,
        ``σ² = b²/3``); an :class:`OdometryIncrement` (or a command, read as its increment)
        with :class:`IncrementBounds` (:func:`increment_jacobians`, ``σ² = b²/3`` of its
        :meth:`~setfusion.world.odometry.IncrementBounds.limits`).
        """
        b = self.odometry
        if isinstance(b, OdometryErrorBounds):
            if not isinstance(command, MotionCommand):
                raise ValidationError(
                    f"command: expected a MotionCommand with OdometryErrorBounds, found "
                    f"{type(command).__name__}")
            F, G = motion_jacobians(self.mean, command)
            assert self._var_e is not None  # built with the OdometryErrorBounds of self.odometry
            var = self._var_e
            mean = odometer_pose(self.mean, command)
        else:
            u = command.increment() if isinstance(command, MotionCommand) else command
            if not isinstance(u, OdometryIncrement):
                raise ValidationError(f"command: expected an OdometryIncrement or a "
                                      f"MotionCommand, found {type(command).__name__}")
            F, G = increment_jacobians(self.mean, u)
            var = np.array(b.limits(u)) ** 2 / 3.0  # uniform ±b → b²/3
            mean = compose_pose(self.mean, u.as_array())  # x̂ ⊕ u°
        Q = (G * var) @ G.T  # G diag(σ²) Gᵀ
        P = F @ self.covariance @ F.T + Q  # Σ′ = FΣFᵀ + Q
        self.mean = mean
        self.covariance = 0.5 * (P + P.T)
        return self.mean.copy(), self.covariance.copy()

    def update(self, scan: Scan) -> EkfUpdateResult:
        """Measurement update with the lines of ``scan`` (matching as the C-estimator's)."""
        cfg = self.config
        t_start = time.perf_counter()
        ranges = self.sensor.scan_ranges(scan)
        d_all = point_error_bound(ranges, self.sensor.range_bound, self.sensor.bearing_bound)
        search = self.consensus(cfg.sigma_gate)

        eb = self.sensor.bearing_bound if cfg.directed_gate else None
        match = match_scan(search, ranges, self._beam_angles, self._predict, self._seg,
                           d_all, cfg.matching, self._gate_workspace, eb, self._mount)
        t_fit0 = time.perf_counter()
        acc = match.codes == PointCode.ACCEPTED
        assigned = np.ascontiguousarray(match.assigned, dtype=np.int64)
        sl = fit_segment_lines(ranges, self._beam_angles, d_all,
                               np.where(acc, assigned, 0), acc, self._seg.alpha,
                               self._lp)  # the C-estimator's lines: trimmed, bounded
        measurements: list[tuple[int, FloatArray, Matrix]] = []
        rejected: list[tuple[int, str]] = []
        for k in np.flatnonzero(sl.n > 0).tolist():
            st = LineStatus(int(sl.status[k]))
            if st is not LineStatus.OK:
                rejected.append((k, st.name))
                continue
            idx = np.flatnonzero(sl.keep & (assigned == k))  # its kept points
            phi, p, R = line_covariance(ranges[idx], self._beam_angles[idx], self._var_range,
                                        self._var_bearing, weights=1.0 / d_all[idx] ** 2)
            measurements.append((k, np.array([phi, p]), R))
        t_fuse0 = time.perf_counter()
        used: list[int] = []
        x_hat = self.mean.copy()
        P = self.covariance.copy()
        for k, z, R in measurements:
            h, H = line_measurement(x_hat, float(self._alpha[k]), float(self._r[k]),
                                    self._mount)
            nu = z - h
            nu[0] = float(wrap_angle(nu[0]))  # innovation on the circle
            S = H @ P @ H.T + R
            nis = float(nu @ np.linalg.solve(S, nu))
            if nis > cfg.chi2_gate:
                rejected.append((k, f"gate (NIS {nis:.3g})"))
                continue
            Kg = np.linalg.solve(S, H @ P).T  # K = PHᵀS⁻¹
            x_hat = x_hat + Kg @ nu
            x_hat[2] = float(wrap_angle(x_hat[2]))
            IKH = np.eye(3) - Kg @ H
            P = IKH @ P @ IKH.T + Kg @ R @ Kg.T  # Joseph form
            P = 0.5 * (P + P.T)
            used.append(k)
        if self._workspace is not None:
            x_hat[:2] = project_to_halfplanes(x_hat[:2], *self._workspace)
        self.mean = x_hat
        self.covariance = P
        t_end = time.perf_counter()
        t_pred, t_assign = match.timings
        return EkfUpdateResult(
            mean=x_hat.copy(), covariance=P.copy(), used=tuple(used),
            rejected=tuple(sorted(rejected)), match=match,
            timings={"prediction": t_pred, "assignment": t_assign, "fitting": t_fuse0 - t_fit0,
                     "fusion": t_end - t_fuse0, "total": t_end - t_start})
