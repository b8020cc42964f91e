"""Odometric maintenance of the consensus (the paper's section 3).

Between two estimations the consensus ``X̂`` is moved by the odometer's displacement and grown
by the motion's bounded error, giving the maintained consensus ``X̃``:
``X̃^{t+τ} = X̂^t + ΔX̃^{t,t+τ}``, ``ΔX̃ = X̌^{t+τ} − X̃^t`` (section 3).

The motion model is ``setfusion.world.odometry``: turn in place by ``u(1 + e_u) + n_u``, then an
arc of length ``s = d(1 + e_d) + n_d`` with constant curvature ``κ`` (the heading drift per
inch), then an additive heading error ``n_h``, each error within its declared bound
(``turn_scale``, ``turn_noise``, ``distance_scale``, ``distance_noise``, ``drift_per_inch``,
``heading_noise``).

Sound construction (every reachable end pose is inside the result)
-------------------------------------------------------------------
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
  contains ``S``), the polygon in the minimum-area ellipse of its vertices
  (:func:`setfusion.fusion.mvee.khachiyan_mvee`, which contains every vertex exactly whatever
  its convergence), and for a wide heading interval (``w_D ≥ π/2``) in the disk of radius
  ``max(|ℓ₋|, |ℓ₊|)``; the smaller of the candidates is used.
* new location set: ``ω ⊕ E_S`` bounded by the minimum-volume outer ellipse of the Minkowski
  sum (``setfusion.fusion.minkowski.minkowski_sum``, ``docs/theory.md``, "Maintenance").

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
from ..world.odometry import MotionCommand, OdometryErrorBounds
from .state import Consensus

__all__ = [
    "DisplacementSet",
    "displacement_ellipse",
    "displacement_set",
    "enclosing_ellipse",
    "maintain",
    "maintain_many",
    "sector_polygon_points",
]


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


def displacement_ellipse(ds: DisplacementSet) -> Ellipsoid:
    """An ellipse that provably contains the displacement set ``S`` (module docstring)."""
    r_disk = max(abs(ds.length_lo), abs(ds.length_hi))
    if ds.disk_radius is not None:
        return Ellipsoid.ball(np.zeros(2), max(ds.disk_radius, MOTION_SET_PAD))
    candidates: list[Ellipsoid] = []
    if ds.direction_halfwidth < 0.5 * math.pi:
        candidates.append(enclosing_ellipse(sector_polygon_points(ds)))
    if ds.direction_halfwidth >= 0.25 * math.pi:
        candidates.append(Ellipsoid.ball(np.zeros(2), max(r_disk, MOTION_SET_PAD)))
    return min(candidates, key=lambda e: e.area)


def maintain(
    consensus: Consensus,
    command: MotionCommand,
    bounds: OdometryErrorBounds,
    *,
    criterion: Criterion = "volume",
) -> Consensus:
    """Maintained consensus ``X̃`` after one odometry command (sound outer bound).

    Parameters
    ----------
    consensus : Consensus
        Consensus before the motion (``X̂`` or an earlier ``X̃``).
    command : MotionCommand
        Turn in place then drive straight (what the odometer reports).
    bounds : OdometryErrorBounds
        Declared bounds of the odometry errors.
    criterion : {"volume", "trace"}
        Minkowski-sum criterion (``docs/theory.md``, "Maintenance"), default minimum volume.

    Returns
    -------
    Consensus
        Contains every end pose ``apply_motion(X, command, e)`` with ``X`` in ``consensus`` and
        the errors ``e`` within ``bounds`` (construction in the module docstring).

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
    ds = displacement_set(consensus.orientation, command, bounds)
    E_S = displacement_ellipse(ds)
    location = minkowski_sum(consensus.location, E_S, criterion=criterion)  # ω ⊕ E_S
    return Consensus(location, AngleInterval(ds.heading_center, ds.heading_halfwidth))


def maintain_many(
    consensus: Consensus,
    commands: Sequence[MotionCommand],
    bounds: OdometryErrorBounds,
    *,
    criterion: Criterion = "volume",
) -> Consensus:
    """Apply :func:`maintain` for each command in turn."""
    out = consensus
    for cmd in commands:
        out = maintain(out, cmd, bounds, criterion=criterion)
    return out
