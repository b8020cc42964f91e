"""Odometric maintenance of the consensus (the paper's section 3).

Between two estimations the consensus ``X̂`` is moved by the odometer's displacement and grown
by the motion's bounded error, giving the maintained consensus ``X̃``:
``X̃^{t+τ} = X̂^t + ΔX̃^{t,t+τ}``, ``ΔX̃ = X̌^{t+τ} − X̃^t`` (section 3).

Two motion vocabularies (``setfusion.world.odometry``), one construction: each gives the final
heading interval and a set of points whose convex hull contains every displacement; the hull
is enclosed in an ellipse ``E_S`` (:func:`displacement_ellipse`, :func:`increment_ellipse`,
both through one enclosure rule) and the new location set is ``ω ⊕ E_S``.

* A **command** (:class:`~setfusion.world.odometry.MotionCommand`, the paper's robot) with
  :class:`~setfusion.world.odometry.OdometryErrorBounds`: turn in place by ``u(1 + e_u) + n_u``,
  then an arc of length ``s = d(1 + e_d) + n_d`` with constant curvature ``κ`` (the heading
  drift per inch), then an additive heading error ``n_h``, each error within its declared bound
  (``turn_scale``, ``turn_noise``, ``distance_scale``, ``distance_noise``, ``drift_per_inch``,
  ``heading_noise``). Its displacement set is an annular sector (below). This is the exact
  case of a command, kept as such: the general increment's box (next item) is axis-aligned in
  the robot frame and cannot express errors along and across the command's direction (the
  smallest box holding a command's sector gives up to about twice its ellipse's area,
  ``docs/theory.md``, "Maintenance").
* A general **increment** (:class:`~setfusion.world.odometry.OdometryIncrement`) with
  :class:`~setfusion.world.odometry.IncrementBounds` (a logged robot: backwards, sideways,
  turning while driving), or a command read as its increment
  (:meth:`~setfusion.world.odometry.MotionCommand.increment`) under such bounds.

Sound construction for a command (every reachable end pose is inside the result)
-------------------------------------------------------------------------------
For a start pose ``(t, θ)`` with ``t ∈ ω`` (ellipse) and ``θ ∈ [θ̂ − w, θ̂ + w]``:

* heading after the turn: ``ψ₀ ∈ θ̂ + u ± w₀``, ``w₀ = w + |u|·turn_scale + turn_noise``;
* arc length: ``s ∈ [s₋, s₊] = [d(1 − distance_scale) − distance_noise,
  d(1 + distance_scale) + distance_noise]``, ``s̄ = max(|s₋|, |s₊|)``;
* final heading: ``ψ₀ + κs + n_h ∈ θ̂ + u ± (w₀ + κ_max·s̄ + heading_noise)``;
* displacement: the chord of the arc, ``D = ℓ·u(ψ₀ + κs/2)`` with ``ℓ = 2 sin(κs/2)/κ``. For
  ``κ_max·s̄ < π``, ``ℓ`` increases with ``s`` and its magnitude decreases with ``|κ|``, so
  ``ℓ ∈ [ℓ₋, ℓ₊]`` (``ℓ₋ = s₋·sinc(κ_max s₋/2)`` if ``s₋ > 0`` else ``s₋``;
  ``ℓ₊ = s₊`` if ``s₊ > 0`` else ``s₊·sinc(κ_max s₊/2)``) and the direction lies in
  ``θ̂ + u ± w_D``, ``w_D = w₀ + κ_max·s̄/2``. The displacement set is contained in the
  annular sector ``S = {ℓ·u(φ) : ℓ ∈ [ℓ₋, ℓ₊], |φ − θ̂ − u| ≤ w_D}`` (two opposite sectors when
  ``s₋ < 0``). Otherwise (``κ_max·s̄ ≥ π``) ``|D| ≤ |s| ≤ s̄`` (a chord is never longer than
  its arc) gives a disk.
* ``S`` is enclosed in a polygon (its arcs replaced by circumscribed polylines, so the polygon
  contains ``S``).

Sound construction for an increment
-----------------------------------
For the reported increment ``u° = (dx°, dy°, dθ°)`` the true one is ``u = u° + e`` with
``|e_x| ≤ b_x``, ``|e_y| ≤ b_y``, ``|e_θ| ≤ b_θ``
(:meth:`~setfusion.world.odometry.IncrementBounds.limits`). From ``(t, θ)``,
``θ ∈ [θ̂ − w, θ̂ + w]``, the end pose is ``(t + R(θ)v, θ + dθ)`` with ``v = (dx, dy)`` in the box
``V = [dx° ± b_x] × [dy° ± b_y]``:

* final heading: ``θ̂ + dθ° ± (w + b_θ)``;
* displacement: ``D = R(θ)v ∈ ⋃_{|φ − θ̂| ≤ w} R(φ)V``. Since ``R(φ)V`` is the convex hull of
  the rotated corners ``R(φ)cⱼ``, the convex hull of that union is the hull of the four arcs
  ``{R(φ)cⱼ : |φ − θ̂| ≤ w}`` (radius ``|cⱼ|``); each arc is replaced by a circumscribed
  polyline (as the sector's arcs), and the hull of the vertices is enclosed as below (the disk
  of radius ``maxⱼ |cⱼ|`` for a wide heading interval). With ``w = 0`` the vertices are the
  box's corners rotated by θ̂.

Enclosure (both constructions)
------------------------------
The vertices are enclosed in their minimum-area ellipse
(:func:`setfusion.fusion.mvee.khachiyan_mvee`, which contains every vertex exactly whatever its
convergence) and, for a wide direction interval (half-width ``≥ π/4``), in the disk of the
largest radius (``max(|ℓ₋|, |ℓ₊|)``, ``maxⱼ |cⱼ|``); the smaller candidate is used (the polygon
alone below ``π/4``, the disk alone from ``π/2``). The new location set is ``ω ⊕ E_S``, bounded
by the minimum-volume outer ellipse of the Minkowski sum
(``setfusion.fusion.minkowski.minkowski_sum``, ``docs/theory.md``, "Maintenance").

The estimation delay τ: the motion performed while an estimate is being computed is applied
with :func:`maintain` to the estimate once it is available (see
:meth:`setfusion.estimator.cestimator.CEstimator.estimate`, argument ``delay``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._typing import FloatArray
from ..errors import ValidationError
from ..fusion.minkowski import Criterion, minkowski_sum
from ..fusion.mvee import khachiyan_mvee
from ..sets import AngleInterval, Ellipsoid
from ..tolerances import CONTAINS_TOL, MOTION_MVEE_TOL, MOTION_SET_PAD
from ..world.odometry import (
    IncrementBounds,
    MotionCommand,
    OdometryErrorBounds,
    OdometryIncrement,
)
from .state import Consensus

__all__ = [
    "DisplacementSet",
    "Motion",
    "MotionBounds",
    "displacement_ellipse",
    "displacement_set",
    "enclosing_ellipse",
    "increment_ellipse",
    "increment_points",
    "maintain",
    "maintain_many",
    "sector_polygon_points",
]

Motion = MotionCommand | OdometryIncrement
"""What the odometer reports: a turn-then-drive command or a robot-frame increment."""
MotionBounds = OdometryErrorBounds | IncrementBounds
"""The declared bounds of a motion: a command's (:class:`OdometryErrorBounds`) or an
increment's (:class:`IncrementBounds`, which also read a command as its increment)."""


@dataclass(frozen=True)
class DisplacementSet:
    """Bounds on one motion's effect, independent of the start location.

    Attributes
    ----------
    heading_center, heading_halfwidth : float
        Final heading ∈ ``heading_center ± heading_halfwidth``.
    direction_center, direction_halfwidth : float
        Direction of the chord ``φ ∈ direction_center ± direction_halfwidth``.
    length_lo, length_hi : float
        Signed chord length ``ℓ ∈ [length_lo, length_hi]`` (negative: backwards).
    disk_radius : float or None
        Set when the curvature can close the arc (``κ_max·s̄ ≥ π``): then only ``|D| ≤ s̄``.
    """

    heading_center: float
    heading_halfwidth: float
    direction_center: float
    direction_halfwidth: float
    length_lo: float
    length_hi: float
    disk_radius: float | None

    def contains(self, displacement: FloatArray, tol: float = CONTAINS_TOL) -> bool:
        """Whether a displacement vector lies in the (exact, polar) set ``S``."""
        v = np.asarray(displacement, dtype=np.float64)
        r = float(np.hypot(v[0], v[1]))
        if self.disk_radius is not None:
            return r <= self.disk_radius + tol
        if r <= tol:
            return self.length_lo <= tol and self.length_hi >= -tol
        a = math.atan2(v[1], v[0])
        for sign in (1.0, -1.0):  # ℓ > 0 along φ, ℓ < 0 along φ + π
            d = math.remainder(a - self.direction_center - (0.0 if sign > 0 else math.pi),
                               2 * math.pi)
            if abs(d) <= self.direction_halfwidth + tol:
                ell = sign * r
                if self.length_lo - tol <= ell <= self.length_hi + tol:
                    return True
        return False


def _sinc(x: float) -> float:
    return 1.0 if x == 0.0 else math.sin(x) / x


def displacement_set(
    heading: AngleInterval, command: MotionCommand, bounds: OdometryErrorBounds
) -> DisplacementSet:
    """The exact bounds of the module docstring for one command from a heading interval.

    Parameters
    ----------
    heading : AngleInterval
        Heading before the command, ``[θ̂ − w, θ̂ + w]``.
    command : MotionCommand
        Turn ``u`` (rad) then drive ``d ≥ 0`` (in).
    bounds : OdometryErrorBounds
        Declared error bounds.

    Returns
    -------
    DisplacementSet
        Final heading interval and the polar box containing the chord.
    """
    u, d = float(command.turn), float(command.distance)
    w0 = heading.halfwidth + abs(u) * bounds.turn_scale + bounds.turn_noise  # w₀
    s_lo = d * (1.0 - bounds.distance_scale) - bounds.distance_noise  # s₋
    s_hi = d * (1.0 + bounds.distance_scale) + bounds.distance_noise  # s₊
    s_abs = max(abs(s_lo), abs(s_hi))  # s̄
    kmax = bounds.drift_per_inch
    psi = heading.center + u
    w_final = w0 + kmax * s_abs + bounds.heading_noise  # w₀ + κ_max·s̄ + heading_noise
    if kmax * s_abs >= math.pi:
        return DisplacementSet(psi, w_final, psi, math.pi, -s_abs, s_abs, s_abs)
    ell_lo = s_lo * _sinc(0.5 * kmax * s_lo) if s_lo > 0 else s_lo  # ℓ₋
    ell_hi = s_hi if s_hi > 0 else s_hi * _sinc(0.5 * kmax * s_hi)  # ℓ₊
    w_d = w0 + 0.5 * kmax * s_abs  # w_D = w₀ + κ_max·s̄/2
    return DisplacementSet(psi, w_final, psi, w_d, ell_lo, ell_hi, None)


def _arc_points(radius: float, center: float, halfwidth: float, max_step: float) -> FloatArray:
    """Vertices of a polyline circumscribing the arc ``radius·u(φ)``, ``|φ − center| ≤ hw``."""
    m = max(1, math.ceil(2.0 * halfwidth / max_step))
    step = 2.0 * halfwidth / m
    ends = center + np.array([-halfwidth, halfwidth])
    mids = center - halfwidth + (np.arange(m) + 0.5) * step
    r_mid = radius / math.cos(0.5 * step)  # tangent lines at the ends of a piece meet here
    pts = [radius * np.stack([np.cos(ends), np.sin(ends)], axis=1),
           r_mid * np.stack([np.cos(mids), np.sin(mids)], axis=1)]
    return np.concatenate(pts)


def sector_polygon_points(ds: DisplacementSet, max_step: float = 0.2) -> FloatArray:
    """Points whose convex hull contains the displacement set (no disk case), shape (m, 2)."""
    c, w = ds.direction_center, ds.direction_halfwidth
    pts: list[FloatArray] = []
    if ds.length_hi > 0:  # forward part, radii [max(ℓ₋, 0), ℓ₊]
        pts.append(_arc_points(ds.length_hi, c, w, max_step))
        if ds.length_lo > 0:
            e = c + np.array([-w, w])
            pts.append(ds.length_lo * np.stack([np.cos(e), np.sin(e)], axis=1))
    if ds.length_lo < 0:  # backward part, along φ + π, radii [max(−ℓ₊, 0), −ℓ₋]
        pts.append(_arc_points(-ds.length_lo, c + math.pi, w, max_step))
        if ds.length_hi < 0:
            e = c + math.pi + np.array([-w, w])
            pts.append(-ds.length_hi * np.stack([np.cos(e), np.sin(e)], axis=1))
    if ds.length_lo <= 0.0 <= ds.length_hi:
        pts.append(np.zeros((1, 2)))
    return np.concatenate(pts)


def enclosing_ellipse(points: FloatArray, *, pad: float = MOTION_SET_PAD,
                      tol: float = MOTION_MVEE_TOL) -> Ellipsoid:
    """A near-minimum-area ellipse that provably contains the planar ``points`` (m, 2).

    Every point is first replaced by its four neighbours at distance ``pad·max(1, |points|)``
    along the axes (so that a degenerate set still gives a proper ellipse), then
    :func:`setfusion.fusion.mvee.khachiyan_mvee` gives an ellipse containing every one of them
    exactly, whatever its convergence.
    """
    pts = np.asarray(points, dtype=np.float64)
    scale = max(1.0, float(np.max(np.abs(pts))))
    p = pad * scale
    offs = np.array([[p, 0.0], [-p, 0.0], [0.0, p], [0.0, -p]])
    P_all = (pts[:, None, :] + offs[None, :, :]).reshape(-1, 2)
    return khachiyan_mvee(P_all, tol=tol).ellipsoid


def _enclosure(points: FloatArray | None, radius: float, halfwidth: float) -> Ellipsoid:
    """The smaller of the ellipse of ``points`` and the disk of ``radius`` (module docstring).

    ``halfwidth`` is the direction interval's: the polygon's ellipse is a candidate below π/2
    (``points`` then given), the disk from π/4, and the disk alone when the polygon's ellipse
    cannot be computed (a numerically singular point set: a very short motion from a wide
    heading interval). The disk of the largest length holds the displacement set in every case.
    """
    candidates: list[Ellipsoid] = []
    singular = False  # the polygon's MVEE could not be computed: the disk must stand in
    if halfwidth < 0.5 * math.pi and points is not None:
        try:
            candidates.append(enclosing_ellipse(points))
        except np.linalg.LinAlgError:  # a numerically degenerate polygon: the disk holds it
            singular = True
    if halfwidth >= 0.25 * math.pi or singular or not candidates:
        candidates.append(Ellipsoid.ball(np.zeros(2), max(radius, MOTION_SET_PAD)))
    return min(candidates, key=lambda e: e.area)


def displacement_ellipse(ds: DisplacementSet) -> Ellipsoid:
    """An ellipse that provably contains the displacement set ``S`` (module docstring)."""
    if ds.disk_radius is not None:
        return Ellipsoid.ball(np.zeros(2), max(ds.disk_radius, MOTION_SET_PAD))
    w = ds.direction_halfwidth
    return _enclosure(sector_polygon_points(ds) if w < 0.5 * math.pi else None,
                      max(abs(ds.length_lo), abs(ds.length_hi)), w)


def increment_points(heading: AngleInterval, increment: OdometryIncrement,
                     bounds: IncrementBounds, max_step: float = 0.2
                     ) -> tuple[AngleInterval, FloatArray]:
    """The final heading and points whose hull contains every displacement of an increment.

    Parameters
    ----------
    heading : AngleInterval
        Heading before the motion, ``[θ̂ − w, θ̂ + w]``.
    increment : OdometryIncrement
        The reported increment ``u° = (dx°, dy°, dθ°)``.
    bounds : IncrementBounds
        Declared bounds of its errors.
    max_step : float
        Angular step of the polylines circumscribing the corners' arcs (rad).

    Returns
    -------
    heading : AngleInterval
        ``θ̂ + dθ° ± (w + b_θ)``.
    points : ndarray, shape (m, 2)
        Vertices of the circumscribed arcs of the box's corners (module docstring).
    """
    bx, by, bt = bounds.limits(increment)
    w = heading.halfwidth
    corners = np.array([[increment.dx + sx * bx, increment.dy + sy * by]
                        for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)])  # cⱼ = (dx° ± b_x, dy° ± b_y)
    radii = np.hypot(corners[:, 0], corners[:, 1])  # |cⱼ|
    angles = heading.center + np.arctan2(corners[:, 1], corners[:, 0])  # ∠R(θ̂)cⱼ
    arc_w = min(w, math.pi)
    pts = np.concatenate([_arc_points(float(r), float(a), arc_w, max_step)
                          for r, a in zip(radii, angles, strict=True)])
    return AngleInterval(heading.center + increment.dtheta, w + bt), pts  # θ̂ + dθ° ± (w + b_θ)


def increment_ellipse(heading: AngleInterval, increment: OdometryIncrement,
                      bounds: IncrementBounds) -> tuple[AngleInterval, Ellipsoid]:
    """The final heading and an ellipse containing every displacement of an increment."""
    final, pts = increment_points(heading, increment, bounds)
    bx, by, _ = bounds.limits(increment)
    radius = math.hypot(abs(increment.dx) + bx, abs(increment.dy) + by)  # maxⱼ |cⱼ|
    w = heading.halfwidth
    return final, _enclosure(pts if w < 0.5 * math.pi else None, radius, w)


def _motion_set(heading: AngleInterval, motion: Motion, bounds: MotionBounds
                ) -> tuple[AngleInterval, Ellipsoid]:
    """Final heading interval and displacement ellipse ``E_S`` of one motion (checked)."""
    if isinstance(bounds, OdometryErrorBounds):
        if not isinstance(motion, MotionCommand):
            raise ValidationError(
                f"command: expected a MotionCommand with OdometryErrorBounds (IncrementBounds "
                f"bound an increment), found {type(motion).__name__}")
        ds = displacement_set(heading, motion, bounds)
        return (AngleInterval(ds.heading_center, ds.heading_halfwidth),
                displacement_ellipse(ds))
    if not isinstance(bounds, IncrementBounds):
        raise ValidationError(f"bounds: expected OdometryErrorBounds or IncrementBounds, found "
                              f"{type(bounds).__name__}")
    if isinstance(motion, MotionCommand):
        motion = motion.increment()
    if not isinstance(motion, OdometryIncrement):
        raise ValidationError(f"command: expected an OdometryIncrement or a MotionCommand, "
                              f"found {type(motion).__name__}")
    return increment_ellipse(heading, motion, bounds)


def maintain(
    consensus: Consensus,
    command: Motion,
    bounds: MotionBounds,
    *,
    criterion: Criterion = "volume",
) -> Consensus:
    """Maintained consensus ``X̃`` after one odometry motion (sound outer bound).

    Parameters
    ----------
    consensus : Consensus
        Consensus before the motion (``X̂`` or an earlier ``X̃``).
    command : MotionCommand or OdometryIncrement
        What the odometer reports: a turn in place then a straight drive, or a robot-frame
        increment ``(dx, dy, dθ)``.
    bounds : OdometryErrorBounds or IncrementBounds
        Declared bounds of the odometry errors: a command's (then ``command`` must be a
        :class:`MotionCommand`), or an increment's (a command is then read as its increment,
        :meth:`MotionCommand.increment`).
    criterion : {"volume", "trace"}
        Minkowski-sum criterion (``docs/theory.md``, "Maintenance"), default minimum volume.

    Returns
    -------
    Consensus
        Contains every end pose reachable from a pose of ``consensus`` with errors within
        ``bounds``: ``apply_motion(X, command, e)`` for a command, ``X ⊕ (u° + e)`` for an
        increment (constructions in the module docstring).

    Notes
    -----
    Paper, section 3: ``X̃^{t+τ} = X̂^t + ΔX̃^{t,t+τ}`` with the odometric error Δε bounded by
    the declared error bounds.
    """
    if not isinstance(consensus, Consensus):
        raise ValidationError(
            f"consensus: expected a Consensus, found {type(consensus).__name__}"
        )
    if criterion not in ("volume", "trace"):
        raise ValidationError(f"criterion: expected 'volume' or 'trace', found {criterion!r}")
    heading, E_S = _motion_set(consensus.orientation, command, bounds)
    location = minkowski_sum(consensus.location, E_S, criterion=criterion)  # ω ⊕ E_S
    return Consensus(location, heading)


def maintain_many(
    consensus: Consensus,
    commands: Sequence[Motion],
    bounds: MotionBounds,
    *,
    criterion: Criterion = "volume",
) -> Consensus:
    """Apply :func:`maintain` for each motion in turn."""
    out = consensus
    for cmd in commands:
        out = maintain(out, cmd, bounds, criterion=criterion)
    return out
