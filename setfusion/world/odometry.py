"""The odometry motion model: turn in place, then drive an arc; errors are bounded.

A command ``(φ, d)`` turns the robot in place by φ, then drives it straight ahead by ``d ≥ 0``
(the Nomad-200 turns in place, section 5 of the paper). The true motion differs by one
realization of the errors (:class:`MotionErrors`), each bounded by the declared
:class:`OdometryErrorBounds` that the estimator reads:

    θ₁ = θ₀ + φ (1 + ε_φ) + η_φ                       (turn with scale and additive error)
    s  = d (1 + ε_d) + η_d                            (arc length with wheel-scale error)
    θ₂ = θ₁ + κ s,   κ = drift_per_inch               (heading drift while driving)
    p₂ = p₀ + s · sinc(κ s / 2) · (cos(θ₁ + κs/2), sin(θ₁ + κs/2))   (exact arc)
    θ₃ = θ₂ + η_θ                                     (heading error after the drive)

with ``sinc(x) = sin(x)/x``. The odometer believes the error-free motion
(:func:`odometer_pose`). The sets these errors can reach are built by the estimator's
maintenance (:func:`setfusion.estimator.maintenance.displacement_set`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .._typing import ArrayLike, Pose
from ..errors import ValidationError
from ..sets import wrap_angle
from ..tolerances import SINC_TAYLOR_CUTOFF
from ..validation import check_finite_scalar, check_shape

__all__ = [
    "ERROR_FIELDS",
    "MotionCommand",
    "MotionErrors",
    "OdometryErrorBounds",
    "OdometryErrors",
    "apply_motion",
    "odometer_pose",
    "sample_errors",
    "within_bounds",
]

@dataclass(frozen=True)
class MotionCommand:
    """Turn in place by ``turn`` (rad), then drive straight ``distance`` (in, ≥ 0)."""

    turn: float
    distance: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "turn", check_finite_scalar(self.turn, "turn"))
        d = check_finite_scalar(self.distance, "distance")
        if d < 0.0:
            raise ValidationError(f"distance: expected a number >= 0, found {d}")
        object.__setattr__(self, "distance", d)

    @classmethod
    def toward(cls, pose: ArrayLike, target: ArrayLike) -> MotionCommand:
        """Return the command taking the (believed) ``pose`` (3,) straight to ``target`` (2,)."""
        q = check_shape(pose, (3,), "pose")
        t = check_shape(target, (2,), "target")
        dx, dy = t - q[:2]
        d = math.hypot(dx, dy)
        turn = float(wrap_angle(math.atan2(dy, dx) - q[2])) if d > 0.0 else 0.0
        return cls(turn, d)


@dataclass(frozen=True)
class OdometryErrors:
    """The odometry error schema: one value per error of the motion model (the one schema).

    The declared bounds (:class:`OdometryErrorBounds`), one realization (:class:`MotionErrors`),
    the simulated robot's error model and the EKF's noise are all read field by field in the
    order of :data:`ERROR_FIELDS`, the fields of this class.

    Attributes
    ----------
    distance_scale : float
        ε_d, the relative distance error (wheel scale).
    distance_noise : float
        η_d, the additive distance error (in).
    drift_per_inch : float
        κ, the heading drift rate while driving (rad/in).
    turn_scale : float
        ε_φ, the relative turn error.
    turn_noise : float
        η_φ, the additive turn error (rad).
    heading_noise : float
        η_θ, the additive heading error after a drive (rad).
    """

    # The YAML models of experiments/config.py (DeclaredBounds, SystematicErrors, RandomErrors)
    # repeat these names as static pydantic fields, to validate files and name the key path in
    # errors; tests/test_odometry_schema.py checks them against ERROR_FIELDS, and they are read
    # only through experiments.config.error_values, which iterates ERROR_FIELDS.
    distance_scale: float = 0.0
    distance_noise: float = 0.0
    drift_per_inch: float = 0.0
    turn_scale: float = 0.0
    turn_noise: float = 0.0
    heading_noise: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, check_finite_scalar(getattr(self, f.name), f.name))


@dataclass(frozen=True)
class OdometryErrorBounds(OdometryErrors):
    """Declared bounds on the odometry errors (all ≥ 0), read by the estimator.

    Each field of :class:`OdometryErrors` is the bound on the absolute value of that error
    (``|ε_d| ≤ distance_scale``, …).
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        for f in fields(self):
            v = getattr(self, f.name)
            if v < 0.0:
                raise ValidationError(f"{f.name}: expected a number >= 0, found {v}")

    @classmethod
    def zero(cls) -> OdometryErrorBounds:
        """Perfect odometry."""
        return cls()


@dataclass(frozen=True)
class MotionErrors(OdometryErrors):
    """One realization of the odometry errors (signed; the fields of :class:`OdometryErrors`)."""

    @classmethod
    def zero(cls) -> MotionErrors:
        """No error: the true motion is the commanded one."""
        return cls()


ERROR_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(OdometryErrors))
"""The field names of the schema :class:`OdometryErrors` (shared by the bounds and the errors)."""


def _pose(pose: ArrayLike) -> Pose:
    return check_shape(pose, (3,), "pose")


def _check_command(command: MotionCommand) -> MotionCommand:
    if not isinstance(command, MotionCommand):
        raise ValidationError(
            f"command: expected a MotionCommand, found {type(command).__name__}"
        )
    return command


def _sinc(x: float) -> float:
    """``sin(x)/x`` with its limit 1 at 0 (Taylor below :data:`SINC_TAYLOR_CUTOFF`)."""
    if abs(x) < SINC_TAYLOR_CUTOFF:
        return 1.0 - x * x / 6.0
    return math.sin(x) / x


def apply_motion(pose: ArrayLike, command: MotionCommand, errors: MotionErrors) -> Pose:
    """Return the true pose after ``command`` under the error realization ``errors``.

    Parameters
    ----------
    pose : array_like, shape (3,)
        Pose ``(x, y, θ)`` before the motion.
    command : MotionCommand
        The commanded turn and distance.
    errors : MotionErrors
        The realized errors.

    Returns
    -------
    ndarray, shape (3,)
        ``(x, y, θ)`` after the motion, θ wrapped to ``[-π, π)`` (module docstring formulas:
        turn, then an exact arc of length ``s`` and curvature κ, then the heading error).
    """
    q = _pose(pose)
    c = _check_command(command)
    if not isinstance(errors, MotionErrors):
        raise ValidationError(f"errors: expected MotionErrors, found {type(errors).__name__}")
    # θ₁ = θ₀ + φ(1 + ε_φ) + η_φ
    theta1 = q[2] + c.turn * (1.0 + errors.turn_scale) + errors.turn_noise
    s = c.distance * (1.0 + errors.distance_scale) + errors.distance_noise  # s = d(1+ε_d) + η_d
    kappa = errors.drift_per_inch  # κ
    half = 0.5 * kappa * s  # κs/2
    chord = s * _sinc(half)  # |p₂ − p₀| = s·sinc(κs/2) (signed)
    x = q[0] + chord * math.cos(theta1 + half)  # p₂ = p₀ + chord·(cos(θ₁+κs/2), sin(θ₁+κs/2))
    y = q[1] + chord * math.sin(theta1 + half)
    theta3 = theta1 + kappa * s + errors.heading_noise  # θ₃ = θ₁ + κs + η_θ
    return np.array([x, y, float(wrap_angle(theta3))])


def odometer_pose(pose: ArrayLike, command: MotionCommand) -> Pose:
    """Return what the odometer believes: the pose after ``command`` with zero errors."""
    return apply_motion(pose, command, MotionErrors.zero())


def within_bounds(errors: MotionErrors, bounds: OdometryErrorBounds) -> bool:
    """Whether every ``|error| ≤ bound``."""
    return all(abs(getattr(errors, n)) <= getattr(bounds, n) for n in ERROR_FIELDS)


def sample_errors(bounds: OdometryErrorBounds, rng: np.random.Generator) -> MotionErrors:
    """Errors drawn uniformly and independently within ``±bounds`` (field order of the class)."""
    if not isinstance(rng, np.random.Generator):
        raise ValidationError(f"rng: expected a numpy Generator, found {type(rng).__name__}")
    vals = {n: float(rng.uniform(-getattr(bounds, n), getattr(bounds, n))) for n in ERROR_FIELDS}
    return MotionErrors(**vals)
