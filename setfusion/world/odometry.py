"""Odometry: turn-then-drive commands, general robot-frame increments, bounded errors.

**Turn then drive** (the paper's robot). A command ``(φ, d)`` turns the robot in place by φ, then
drives it straight ahead by ``d ≥ 0`` (the Nomad-200 turns in place, section 5 of the paper). The
true motion differs by one realization of the errors (:class:`MotionErrors`), each bounded by the
declared :class:`OdometryErrorBounds` that the estimator reads:

    θ₁ = θ₀ + φ (1 + ε_φ) + η_φ                       (turn with scale and additive error)
    s  = d (1 + ε_d) + η_d                            (arc length with wheel-scale error)
    θ₂ = θ₁ + κ s,   κ = drift_per_inch               (heading drift while driving)
    p₂ = p₀ + s · sinc(κ s / 2) · (cos(θ₁ + κs/2), sin(θ₁ + κs/2))   (exact arc)
    θ₃ = θ₂ + η_θ                                     (heading error after the drive)

with ``sinc(x) = sin(x)/x``. The odometer believes the error-free motion
(:func:`odometer_pose`). The sets these errors can reach are built by the estimator's
maintenance (:func:`setfusion.estimator.maintenance.displacement_set`).

*Heading error anywhere along the drive.* The heading error need not wait for the end of the
drive: during it the heading is

    θ(σ) = θ₁ + κσ + η(σ),   0 ≤ σ ≤ s,   η any measurable function with |η(σ)| ≤ η̄_θ

(η̄_θ the declared ``heading_noise``), and the drive is the integral
``p(σ) = p₀ + ∫₀^σ (cos θ(τ), sin θ(τ)) dτ``; the heading after the drive is still
``θ₃ = θ₁ + κs + η_θ``, ``|η_θ| ≤ η̄_θ``. A realization carries η as a piecewise-constant
history (:attr:`MotionErrors.drive_heading`: from the fraction ``f_j`` of the arc on,
``η = v_j``; 0 before the first switch), so each piece is an exact arc
(:func:`drive_arcs`). The empty history (no heading error until the drive ends) is the
formula above; ``((0, η_θ),)`` is the heading error applied before the drive, and
``((0, −η_θ), (½, η_θ))`` switches midway. ``docs/certified_motion.md`` proves the leg
certificate for every history (:mod:`planning.certify`).

**General increments** (a logged robot: it may move backwards, sideways, and turn while
driving). An increment ``u = (dx, dy, dθ)`` is a motion in the frame of the robot's pose
before it (:class:`OdometryIncrement`); from the pose ``p = (x, y, θ)`` it leads to

    p ⊕ u = (x + dx cos θ − dy sin θ,  y + dx sin θ + dy cos θ,  θ + dθ)     (:func:`compose_pose`)

and the increment between two poses is ``u = p₀⁻¹ ⊕ p₁`` (:func:`relative_pose`, θ wrapped to
``[-π, π)``). A turn-then-drive command is the increment ``(d cos φ, d sin φ, φ)``
(:meth:`MotionCommand.increment`): the odometer's belief of it, one case of the vocabulary.

*Error model of an increment (the definition the maintenance relies on).* The odometer reports
``u° = (dx°, dy°, dθ°)``, with translation length ``d = √(dx°² + dy°²)``. The true increment is

    dx = dx° + e_x,     dy = dy° + e_y,     dθ = dθ° + e_θ      (robot frame of the pose before)

with, per increment and independently of every other increment (the declared
:class:`IncrementBounds`, all ≥ 0),

    |e_x| ≤ dx_noise + dx_scale · d                                   (forward axis)
    |e_y| ≤ dy_noise + dy_scale · d                                   (left axis)
    |e_θ| ≤ dtheta_noise + dtheta_scale · |dθ°| + dtheta_per_inch · d  (heading)

(:meth:`IncrementBounds.limits`). A wheel-scale error of a forward drive is ``e_x``; the lateral
slip and the drift it causes, ``e_y`` and ``e_θ``; each grows with the distance driven.

The bounds are functions of the *reported* increment only, so the estimator can evaluate them.
Nothing else is assumed: no distribution, no correlation between increments or components.
:func:`synthetic_odometry` turns reference poses into odometry that obeys this model: each
reported increment is the reference increment minus errors drawn uniformly inside these bounds
(deterministic given the seed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .._typing import ArrayLike, FloatArray, Pose
from ..errors import ValidationError
from ..sets import wrap_angle
from ..tolerances import SINC_TAYLOR_CUTOFF
from ..validation import check_finite_scalar, check_shape

__all__ = [
    "ERROR_FIELDS",
    "HeadingHistory",
    "IncrementBounds",
    "MotionCommand",
    "MotionErrors",
    "OdometryErrorBounds",
    "OdometryErrors",
    "OdometryIncrement",
    "apply_motion",
    "drive_arcs",
    "motion_path",
    "compose_pose",
    "odometer_pose",
    "relative_pose",
    "sample_errors",
    "synthetic_odometry",
    "within_bounds",
]


def compose_pose(pose: ArrayLike, local: ArrayLike) -> FloatArray:
    """``pose ⊕ local``: the pose reached by the robot-frame motion ``local`` from ``pose``.

    Parameters
    ----------
    pose, local : array_like, shape (..., 3)
        ``(x, y, θ)`` and ``(dx, dy, dθ)``, broadcast against each other.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(x + dx cos θ − dy sin θ, y + dx sin θ + dy cos θ, θ + dθ)``, θ wrapped to ``[-π, π)``
        (module docstring).
    """
    p = np.asarray(pose, dtype=np.float64)
    u = np.asarray(local, dtype=np.float64)
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    x = p[..., 0] + c * u[..., 0] - s * u[..., 1]  # x + dx cos θ − dy sin θ
    y = p[..., 1] + s * u[..., 0] + c * u[..., 1]  # y + dx sin θ + dy cos θ
    return np.stack([x, y, wrap_angle(p[..., 2] + u[..., 2])], axis=-1)  # θ + dθ


def relative_pose(start: ArrayLike, end: ArrayLike) -> FloatArray:
    """``start⁻¹ ⊕ end``: the robot-frame motion from ``start`` to ``end``, shape (..., 3).

    ``dx = cos θ₀ Δx + sin θ₀ Δy``, ``dy = −sin θ₀ Δx + cos θ₀ Δy``, ``dθ = θ₁ − θ₀`` wrapped to
    ``[-π, π)`` (a turn of more than half a circle between the poses is not recoverable); the
    inverse of :func:`compose_pose`.
    """
    p0 = np.asarray(start, dtype=np.float64)
    p1 = np.asarray(end, dtype=np.float64)
    c, s = np.cos(p0[..., 2]), np.sin(p0[..., 2])
    ddx, ddy = p1[..., 0] - p0[..., 0], p1[..., 1] - p0[..., 1]
    return np.stack([c * ddx + s * ddy, -s * ddx + c * ddy,  # R(θ₀)ᵀ (Δx, Δy)
                     wrap_angle(p1[..., 2] - p0[..., 2])], axis=-1)


@dataclass(frozen=True)
class OdometryIncrement:
    """A robot-frame motion ``(dx, dy, dθ)``: inches forward and left, radians (module docstring).

    Backward (``dx < 0``) and sideways motions are single increments.
    """

    dx: float
    dy: float
    dtheta: float

    def __post_init__(self) -> None:
        for name in ("dx", "dy", "dtheta"):
            object.__setattr__(self, name, check_finite_scalar(getattr(self, name), name))

    @classmethod
    def between(cls, start: ArrayLike, end: ArrayLike) -> OdometryIncrement:
        """The increment ``start⁻¹ ⊕ end`` between two poses (3,) (:func:`relative_pose`)."""
        u = relative_pose(check_shape(start, (3,), "start"), check_shape(end, (3,), "end"))
        return cls(float(u[0]), float(u[1]), float(u[2]))

    @property
    def distance(self) -> float:
        """Translation length ``d = √(dx² + dy²)``."""
        return math.hypot(self.dx, self.dy)

    def as_array(self) -> FloatArray:
        """``(dx, dy, dθ)`` as an array of shape (3,)."""
        return np.array([self.dx, self.dy, self.dtheta])

    def apply(self, pose: ArrayLike) -> Pose:
        """The pose ``pose ⊕ self`` reached from ``pose`` (3,) (:func:`compose_pose`)."""
        return compose_pose(check_shape(pose, (3,), "pose"), self.as_array())


@dataclass(frozen=True)
class IncrementBounds:
    """Declared bounds on the errors of a reported increment (all ≥ 0; module docstring).

    Attributes
    ----------
    dx_noise, dx_scale : float
        ``|e_x| ≤ dx_noise + dx_scale · d`` (inches; inches per inch).
    dy_noise, dy_scale : float
        ``|e_y| ≤ dy_noise + dy_scale · d``.
    dtheta_noise, dtheta_scale, dtheta_per_inch : float
        ``|e_θ| ≤ dtheta_noise + dtheta_scale · |dθ°| + dtheta_per_inch · d`` (radians; radians
        per radian; radians per inch).
    """

    dx_noise: float = 0.0
    dx_scale: float = 0.0
    dy_noise: float = 0.0
    dy_scale: float = 0.0
    dtheta_noise: float = 0.0
    dtheta_scale: float = 0.0
    dtheta_per_inch: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = check_finite_scalar(getattr(self, f.name), f.name)
            if v < 0.0:
                raise ValidationError(f"{f.name}: expected a number >= 0, found {v}")
            object.__setattr__(self, f.name, v)

    def limits(self, reported: OdometryIncrement) -> tuple[float, float, float]:
        """The bounds ``(b_x, b_y, b_θ)`` on ``|e_x|, |e_y|, |e_θ|`` for a reported increment."""
        d = reported.distance
        return (self.dx_noise + self.dx_scale * d,  # b_x = dx_noise + dx_scale·d
                self.dy_noise + self.dy_scale * d,  # b_y = dy_noise + dy_scale·d
                # b_θ = dtheta_noise + dtheta_scale·|dθ°| + dtheta_per_inch·d
                self.dtheta_noise + self.dtheta_scale * abs(reported.dtheta)
                + self.dtheta_per_inch * d)

    def contain(self, reported: OdometryIncrement, true: OdometryIncrement) -> bool:
        """Whether ``true − reported`` lies within :meth:`limits` of ``reported``."""
        b = self.limits(reported)
        e = (true.dx - reported.dx, true.dy - reported.dy,
             float(wrap_angle(true.dtheta - reported.dtheta)))
        return all(abs(ei) <= bi for ei, bi in zip(e, b, strict=True))


_FIXED_POINT_STEPS = 100  # the reported increment solves u° = u − f·b(u°); it converges in a few


def _reported_increment(true: FloatArray, f: FloatArray, bounds: IncrementBounds,
                        ) -> OdometryIncrement:
    """The increment ``u°`` with ``u = u° + f ⊙ b(u°)`` (``|f| < 1``), or ``u`` if none is found.

    ``b(u°)`` depends on ``u°`` only through ``d`` and ``|dθ°|``, so the fixed-point iteration
    contracts when the scale bounds are small; its result is accepted only if
    :meth:`IncrementBounds.contain` holds, otherwise the error-free ``u° = u`` (always
    within the bounds) is returned.
    """
    u = OdometryIncrement(*true)
    rep = u
    for _ in range(_FIXED_POINT_STEPS):
        b = np.array(bounds.limits(rep))
        nxt = OdometryIncrement(*(true - f * b))  # u° = u − f ⊙ b(u°)
        done = nxt == rep
        rep = nxt
        if done:
            break
    return rep if bounds.contain(rep, u) else u


def synthetic_odometry(reference: ArrayLike, bounds: IncrementBounds, seed: int) -> FloatArray:
    """Odometry poses made from reference poses with seeded errors inside the declared bounds.

    For each pair of consecutive reference poses, the true increment is
    ``u_k = relative_pose(p_k, p_{k+1})``; the reported one is ``u°_k`` with
    ``u_k − u°_k = f_k ⊙ b(u°_k)``, ``f_k`` uniform in ``(−1, 1)³`` (shrunk by 10⁻⁹ so that
    the recomposed poses stay inside despite rounding) and ``b`` = :meth:`IncrementBounds.limits`.
    The odometry starts at the first reference pose: ``o₀ = p₀``, ``o_{k+1} = o_k ⊕ u°_k``.

    Parameters
    ----------
    reference : array_like, shape (N, 3)
        Reference poses, in order (inches, radians).
    bounds : IncrementBounds
        The declared bounds the errors stay within.
    seed : int
        Seed of the error draws (``numpy.random.default_rng(seed)``: N − 1 draws of 3).

    Returns
    -------
    ndarray, shape (N, 3)
        The odometry poses; :func:`relative_pose` of consecutive ones gives back ``u°_k`` up to
        rounding (≈ 10⁻¹² of the coordinates).
    """
    p = check_shape(reference, (None, 3), "reference")
    if not isinstance(bounds, IncrementBounds):
        raise ValidationError(
            f"bounds: expected IncrementBounds, found {type(bounds).__name__}")
    rng = np.random.default_rng(seed)
    fracs = rng.uniform(-1.0, 1.0, (max(p.shape[0] - 1, 0), 3)) * (1.0 - 1e-9)
    true = relative_pose(p[:-1], p[1:])
    out = np.empty_like(p)
    if p.shape[0]:
        out[0] = p[0]
    for k in range(true.shape[0]):
        out[k + 1] = _reported_increment(true[k], fracs[k], bounds).apply(out[k])
    return out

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

    def increment(self) -> OdometryIncrement:
        """The robot-frame increment the odometer believes: ``(d cos φ, d sin φ, φ)``."""
        return OdometryIncrement(self.distance * math.cos(self.turn),
                                 self.distance * math.sin(self.turn), self.turn)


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
        η_θ, the additive heading error after a drive (rad); its bound also bounds the heading
        error at every instant of the drive (:attr:`MotionErrors.drive_heading`).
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
        for f in fields(OdometryErrors):  # the schema's fields (a realization adds a history)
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


HeadingHistory = tuple[tuple[float, float], ...]
"""A heading history during a drive: ``(fraction, value)`` pairs (:class:`MotionErrors`)."""


@dataclass(frozen=True)
class MotionErrors(OdometryErrors):
    """One realization of the odometry errors (signed; the fields of :class:`OdometryErrors`).

    Attributes
    ----------
    drive_heading : tuple of (float, float)
        The heading error during the drive, η(σ) (module docstring): pairs ``(f_j, v_j)``,
        fractions ``0 ≤ f₀ < f₁ < … ≤ 1`` of the arc length ``s``; ``η = v_j`` from ``f_j·s``
        to the next switch, 0 before ``f₀``. Empty (the default): no heading error until the
        drive ends, where ``heading_noise`` applies. Not a field of the schema
        (:data:`ERROR_FIELDS`): its values are bounded by the same ``heading_noise`` bound
        (:func:`within_bounds`).
    """

    drive_heading: HeadingHistory = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        pairs = tuple((check_finite_scalar(f, "drive_heading fraction"),
                       check_finite_scalar(v, "drive_heading value"))
                      for f, v in self.drive_heading)
        fr = [f for f, _ in pairs]
        steps = zip(fr[:-1], fr[1:], strict=True)
        if any(not 0.0 <= f <= 1.0 for f in fr) or any(a >= b for a, b in steps):
            raise ValidationError(f"drive_heading: expected fractions increasing in [0, 1], "
                                  f"found {fr}")
        object.__setattr__(self, "drive_heading", pairs)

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
        The realized errors (and the heading history during the drive).

    Returns
    -------
    ndarray, shape (3,)
        ``(x, y, θ)`` after the motion, θ wrapped to ``[-π, π)`` (module docstring formulas:
        turn, then the drive of :func:`motion_path`, then the heading error).
    """
    q = _pose(pose)
    c = _check_command(command)
    if not isinstance(errors, MotionErrors):
        raise ValidationError(f"errors: expected MotionErrors, found {type(errors).__name__}")
    # θ₁ = θ₀ + φ(1 + ε_φ) + η_φ
    theta1 = q[2] + c.turn * (1.0 + errors.turn_scale) + errors.turn_noise
    s = c.distance * (1.0 + errors.distance_scale) + errors.distance_noise  # s = d(1+ε_d) + η_d
    # p₂ = p₀ + ∫₀^s u(θ(τ)) dτ: the drive's end
    x, y = motion_path(q, c, errors, (1.0,))[0]
    theta3 = theta1 + errors.drift_per_inch * s + errors.heading_noise  # θ₃ = θ₁ + κs + η_θ
    return np.array([x, y, float(wrap_angle(theta3))])


def drive_arcs(pose: ArrayLike, command: MotionCommand, errors: MotionErrors,
               ) -> list[tuple[FloatArray, float, float, float]]:
    """The true drive as a chain of arcs of curvature κ, one per piece of its heading history.

    Parameters
    ----------
    pose : array_like, shape (3,)
        Pose before the motion.
    command : MotionCommand
        The commanded turn and distance.
    errors : MotionErrors
        The realized errors; ``drive_heading`` cuts the arc (module docstring).

    Returns
    -------
    list of (ndarray, float, float, float)
        For each piece, in order: the pose ``(x, y, θ)`` at its start (θ the heading there,
        ``θ₁ + κσ_a + v``), its signed arc length, and the fractions ``[f_a, f_b]`` of ``s`` it
        covers. Along a piece the heading is ``θ₁ + v + κσ``, so its positions are the arc
        ``p(σ_a) + (σ − σ_a)·sinc(κ(σ − σ_a)/2)·u(θ₁ + v + κ(σ_a + σ)/2)``.

    Notes
    -----
    The model and what covers it: ``docs/certified_motion.md``, "Heading error anywhere along
    the drive". The simulator checks each arc for collision in turn.
    """
    q = _pose(pose)
    c = _check_command(command)
    theta1 = q[2] + c.turn * (1.0 + errors.turn_scale) + errors.turn_noise  # θ₁
    s = c.distance * (1.0 + errors.distance_scale) + errors.distance_noise  # s = d(1+ε_d) + η_d
    kappa = errors.drift_per_inch  # κ
    out = []
    x, y = float(q[0]), float(q[1])
    for fa, fb, v in _history_pieces(errors.drive_heading):
        sa = fa * s  # σ_a
        length = (s if fb == 1.0 else fb * s) - sa  # σ_b − σ_a
        out.append((np.array([x, y, theta1 + v + kappa * sa]), length, fa, fb))
        x, y = _arc_end(x, y, theta1 + v, kappa, sa, length)
    return out


def _history_pieces(history: HeadingHistory) -> list[tuple[float, float, float]]:
    """``(f_a, f_b, v)`` of each piece of a heading history, covering ``[0, 1]`` in order."""
    marks = [(0.0, 0.0)] if not history or history[0][0] > 0.0 else []  # η = 0 before f₀
    marks += list(history)
    ends = [f for f, _ in marks[1:]] + [1.0]
    return [(f, e, v) for (f, v), e in zip(marks, ends, strict=True)]


def _arc_end(x: float, y: float, theta: float, kappa: float, sa: float,
             length: float) -> tuple[float, float]:
    """End of the arc of heading ``theta + κσ`` from ``(x, y)`` at ``σ_a`` over ``length``."""
    half = 0.5 * kappa * (sa + sa + length)  # κ(σ_a + σ_b)/2
    chord = length * _sinc(0.5 * kappa * length)  # |p(σ_b) − p(σ_a)| = ℓ·sinc(κℓ/2)
    return x + chord * math.cos(theta + half), y + chord * math.sin(theta + half)


def motion_path(pose: ArrayLike, command: MotionCommand, errors: MotionErrors,
                fractions: ArrayLike) -> FloatArray:
    """Positions along the true motion of :func:`apply_motion`, at fractions of its arc.

    Parameters
    ----------
    pose : array_like, shape (3,)
        Pose before the motion.
    command : MotionCommand
        The commanded turn and distance.
    errors : MotionErrors
        The realized errors (the heading history during the drive included).
    fractions : array_like, shape (k,)
        Fractions ``t ∈ [0, 1]`` of the true arc length ``s`` (after the turn, which keeps the
        position).

    Returns
    -------
    ndarray, shape (k, 2)
        ``p(t·s)``: the chain of arcs of :func:`drive_arcs` from the turned pose (``t = 1``:
        the end position of :func:`apply_motion`, bit for bit).
    """
    q = _pose(pose)
    c = _check_command(command)
    theta1 = q[2] + c.turn * (1.0 + errors.turn_scale) + errors.turn_noise  # θ₁
    s = c.distance * (1.0 + errors.distance_scale) + errors.distance_noise  # s = d(1+ε_d) + η_d
    kappa = errors.drift_per_inch  # κ
    pieces = _history_pieces(errors.drive_heading)
    out = []
    for t in np.asarray(fractions, dtype=np.float64).ravel():
        st = s if t == 1.0 else float(t) * s  # arc length travelled
        x, y = float(q[0]), float(q[1])
        for fa, fb, v in pieces:  # the arcs of drive_arcs, the last one cut at σ = t·s
            sa = fa * s
            sb = st if fb >= t else (s if fb == 1.0 else fb * s)
            x, y = _arc_end(x, y, theta1 + v, kappa, sa, sb - sa)
            if fb >= t:
                break
        out.append((x, y))
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def odometer_pose(pose: ArrayLike, command: MotionCommand) -> Pose:
    """Return what the odometer believes: the pose after ``command`` with zero errors."""
    return apply_motion(pose, command, MotionErrors.zero())


def within_bounds(errors: MotionErrors, bounds: OdometryErrorBounds) -> bool:
    """Whether every ``|error| ≤ bound``, the heading error during the drive included."""
    return (all(abs(getattr(errors, n)) <= getattr(bounds, n) for n in ERROR_FIELDS)
            and all(abs(v) <= bounds.heading_noise for _, v in errors.drive_heading))


def sample_errors(bounds: OdometryErrorBounds, rng: np.random.Generator) -> MotionErrors:
    """Errors drawn uniformly and independently within ``±bounds`` (field order of the class)."""
    if not isinstance(rng, np.random.Generator):
        raise ValidationError(f"rng: expected a numpy Generator, found {type(rng).__name__}")
    vals: dict[str, Any] = {n: float(rng.uniform(-getattr(bounds, n), getattr(bounds, n)))
                            for n in ERROR_FIELDS}
    return MotionErrors(**vals)
