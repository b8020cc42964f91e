"""Constraints on the configuration from matched lines (the paper's 𝓗, relations (2)-(3)).

A robot-frame line ``{q : n(φ)ᵀq = p}`` matched to the map segment ``m`` (outward normal angle
αₘ, line ``n(αₘ)ᵀX = rₘ``) gives, exactly (``docs/theory.md``, "Line bounds"; no linearization):

* orientation: ``θ = αₘ − φ``, so ``φ* ∈ [φ₋, φ₊]`` gives ``θ ∈ γ = [αₘ − φ₊, αₘ − φ₋]``
  (relation (3));
* location: ``p = rₘ − n(αₘ)ᵀt``, so ``p* ∈ [p₋, p₊]`` gives the strip
  ``C′ : rₘ − p₊ ≤ n(αₘ)ᵀt ≤ rₘ − p₋`` whose normal is the MAP's outward normal (relation (2),
  written as ``lo ≤ aᵀx ≤ hi``; see :class:`setfusion.sets.Strip`).

The estimation cycle builds both in its shared core: γ by
:func:`setfusion.estimator.core.line_interval`, C′ (its distance bound over the fused
orientation) by :func:`setfusion.estimator.core.line_strip`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import shapely

from ..errors import ValidationError
from ..sets import AngleInterval, Ellipsoid, Strip
from ..tolerances import CUT_TOL
from ..validation import check_finite_scalar
from ..world.maps import WorldMap
from .lines import LineFit

__all__ = [
    "LineConstraint",
    "RejectedConstraint",
    "RejectionReason",
    "strip_misses",
    "workspace_strips",
]


class RejectionReason(enum.Enum):
    """Why a segment gave no constraint, or why its constraint was not used.

    Attributes
    ----------
    TOO_FEW_POINTS
        Fewer accepted points than ``min_points``.
    LINE_TOO_SHORT
        No pair of points far enough apart to bound the orientation.
    LINE_INCONSISTENT
        The points cannot lie on one line within their bounds.
    NEAR_SENSOR
        The line's distance bound reaches the sensor (normal sign undecidable).
    ORIENTATION_MISSES
        The orientation interval misses the maintained orientation arc.
    STRIP_MISSES
        The strip misses the maintained location ellipse.
    JOINTLY_INCONSISTENT
        Consistent alone, but not in every maximal consistent subset of the constraints
        (dropped by the q-relaxed fusion), or the final fusion is empty.
    TOO_MANY_REJECTED
        More than ``max_rejected`` constraints were inconsistent: none was used.
    """

    TOO_FEW_POINTS = "too few points"
    LINE_TOO_SHORT = "line too short"
    LINE_INCONSISTENT = "points not collinear within their bounds"
    NEAR_SENSOR = "line too close to the sensor"
    ORIENTATION_MISSES = "orientation interval misses the maintained orientation"
    STRIP_MISSES = "strip misses the maintained location set"
    JOINTLY_INCONSISTENT = "empties the fused location set"
    TOO_MANY_REJECTED = "too many inconsistent constraints"


@dataclass(frozen=True)
class LineConstraint:
    """The constraint one matched line puts on the configuration.

    Attributes
    ----------
    segment : int
        Index of the map segment (into ``world.segments``).
    line : LineFit
        The fitted, bounded robot-frame line; its ``phi_lo, phi_hi`` are the orientation bound
        narrowed by the fused orientation (the interval the distance bound ``p_lo, p_hi`` is
        computed over); the line's own orientation bound is ``orientation`` (γ).
    orientation : AngleInterval
        γ: ``θ ∈ [αₘ − φ₊, αₘ − φ₋]`` (relation (3)), from the line alone.
    strip : Strip
        C′: ``rₘ − p₊ ≤ n(αₘ)ᵀt ≤ rₘ − p₋`` (relation (2)), with the distance bound computed
        over the line's orientation bound narrowed by the fused orientation.
    n_points : int
        Points used.
    """

    segment: int
    line: LineFit
    orientation: AngleInterval
    strip: Strip
    n_points: int


@dataclass(frozen=True)
class RejectedConstraint:
    """A segment that did not contribute, with the reason.

    Attributes
    ----------
    segment : int
        Map segment index.
    reason : RejectionReason
        Why.
    message : str
        Details (numbers).
    constraint : LineConstraint or None
        The constraint the line forms with X̃ alone (its strip over X̃'s arc ∩ γ), if its
        orientation interval meets X̃'s arc and its distance bound could be computed.
    n_points : int
        Points assigned to the segment.
    """

    segment: int
    reason: RejectionReason
    message: str
    constraint: LineConstraint | None = None
    n_points: int = 0


def strip_misses(ellipse: Ellipsoid, strip: Strip, cut_tol: float = CUT_TOL) -> bool:
    """Whether ``strip ∩ ellipse`` is empty: ``α₋ > 1 + cut_tol`` or ``α₊ < −1 − cut_tol``.

    ``α∓ = (lo|hi − aᵀc)/√(aᵀPa)`` are the strip's edges in units of the ellipse's half-width
    (``docs/theory.md``, "The parallel cut with clipping"). The C-estimator's test of a
    constraint alone against X̃'s ellipse.
    """
    a = strip.normal
    tau = math.sqrt(float(a @ ellipse.shape @ a))  # τ = √(aᵀPa)
    ac = float(a @ ellipse.center)
    return (strip.lo - ac) / tau > 1.0 + cut_tol or (strip.hi - ac) / tau < -1.0 - cut_tol


def workspace_strips(world: WorldMap, radius: float) -> tuple[Strip, ...]:
    """Half-planes ``{t : nⱼᵀt ≤ nⱼᵀvⱼ}`` bounding where the robot's centre can be (a prior).

    A robot whose disk (radius ``radius``) left the navigable surface has collided (the
    simulation stops there), so the centre of a robot still moving lies in ``world.boundary``
    eroded by ``radius``, and hence in its convex hull ``C``. ``C`` is computed as the convex
    hull of the boundary eroded with mitred joins (``buffer(−radius, join_style="mitre")``; for
    a convex boundary exactly the eroded polygon); each edge ``vⱼ → vⱼ₊₁`` of the CCW hull
    gives the outward unit normal ``nⱼ = (e_y, −e_x)/|e|`` and the half-plane
    ``Strip.half_space(nⱼ, nⱼᵀvⱼ)``. ``C`` is the intersection of the returned half-planes.

    Parameters
    ----------
    world : WorldMap
        The map (its ``boundary``).
    radius : float
        Robot radius (in, ≥ 0); 0 gives the hull of the boundary itself.

    Returns
    -------
    tuple of Strip
        One half-space per hull edge, counter-clockwise.

    Raises
    ------
    ValidationError
        If ``radius`` is negative or erodes the surface to nothing.

    Notes
    -----
    Not in the paper: a sound prior used by the C-estimator's gate (section 4.1, step 3) and,
    optionally, fused with X̃ (section 4.2); a point outside ``C`` is not a pose the robot can
    have without having collided.
    """
    r = check_finite_scalar(radius, "radius")
    if r < 0.0:
        raise ValidationError(f"radius: expected a number >= 0, found {r}")
    region = world.boundary.buffer(-r, join_style="mitre") if r > 0.0 else world.boundary
    if region.is_empty or region.area <= 0.0:
        raise ValidationError(
            f"radius: expected a radius that leaves part of the surface free, found {r} "
            "(the eroded surface is empty)"
        )
    hull = shapely.geometry.polygon.orient(region.convex_hull, sign=1.0)  # CCW
    v = np.asarray(hull.exterior.coords)[:-1]
    out = []
    for j in range(v.shape[0]):
        e = v[(j + 1) % v.shape[0]] - v[j]
        n = np.array([e[1], -e[0]]) / math.hypot(e[0], e[1])  # outward normal of a CCW edge
        out.append(Strip.half_space(n, float(n @ v[j])))  # nⱼᵀt ≤ nⱼᵀvⱼ
    return tuple(out)
