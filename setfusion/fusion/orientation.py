"""Fusion of orientation intervals on the circle (the paper's relation (7)).

The prior orientation interval ε̃ = [θ̃ − σθ̃, θ̃ + σθ̃] (relation (5)) is intersected with each
constraint γᵢ = [θᵢ − σθᵢ, θᵢ + σθᵢ] (relation (3)) in turn; the new consensus θ̂ is the centre
of the result (relation (7)). One implementation serves every caller: :func:`fuse_arcs`, compiled,
writes the arcs relative to a reference angle ``c₀`` (the prior's centre, or the first
constraint's when the prior is the whole circle) and intersects them with
:func:`setfusion.sets.intersect_arc`; the estimation cycle (:mod:`setfusion.estimator.core`, the
C-estimator's subset tests) calls it on its lines, :func:`fuse_orientation` on
:class:`~setfusion.sets.AngleInterval` objects, and :func:`orientation_result` turns its output
into the :class:`OrientationFusionResult` both report (``docs/theory.md``, "Orientation fusion").

Policy for inconsistent data. The paper fuses γᵢ "only if γᵢ ∩ ε̃ is not empty". A constraint
whose intersection with the *current* interval is empty is rejected (its index is reported in
``rejected``) and the others are still fused. The overall status is

* ``EMPTY`` when there is at least one constraint and every one was rejected (then ``interval``
  is the prior: nothing was fused);
* ``TANGENT`` when the fused interval has shrunk to a single angle (width ≤ ``tol``);
* ``REDUCED`` when some constraint narrowed the interval by more than ``tol``;
* ``UNCHANGED`` otherwise (no constraints, or each contained the current interval).

The outcome depends on the order when constraints are mutually inconsistent: an early wrong
constraint consistent with the prior can cause a later right one to be rejected. The caller
(the C-estimator) decides what rejections mean (e.g. a mismatched line).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .._typing import FloatArray
from ..errors import ValidationError
from ..sets import AngleInterval, arc_offset, intersect_arc
from ..tolerances import ANGLE_TOL
from .result import FusionStatus

__all__ = ["OrientationFusionResult", "fuse_arcs", "fuse_orientation", "orientation_result"]

ARC_REDUCED, ARC_UNCHANGED, ARC_TANGENT, ARC_EMPTY = 0, 1, 2, 3
"""Per-constraint codes written by :func:`fuse_arcs` (the :class:`FusionStatus` of each)."""
_STATUS = (FusionStatus.REDUCED, FusionStatus.UNCHANGED, FusionStatus.TANGENT, FusionStatus.EMPTY)


@njit(cache=True)
def fuse_arcs(prior_c: float, prior_w: float, centers: FloatArray, halves: FloatArray,
              tol: float, codes: np.ndarray) -> tuple[float, float, float]:
    """ε̃ ∩ γ₁ ∩ … ∩ γₙ in order on the circle, as ``c₀ + [lo, hi]`` (relation (7)).

    ``prior_c ± prior_w`` is ε̃ (``prior_w ≥ π``: the whole circle); constraint ``i`` is
    ``centers[i] ± halves[i]`` (a NaN half-width: no constraint, e.g. a segment without a
    line). ``c₀`` is ``prior_c``, or the first constraint's centre when ε̃ is the whole
    circle. Writes ``codes[i]`` for each constraint: ``ARC_EMPTY`` when it misses the current
    arc by more than ``tol`` (rejected, the arc is kept), else ``ARC_UNCHANGED`` (narrowed by
    at most ``tol``), ``ARC_TANGENT`` (down to a single angle) or ``ARC_REDUCED``. Returns
    ``(c₀, lo, hi)``; with the whole circle and no constraint ``[lo, hi] = [−π, π]``.

    Notes
    -----
    Paper section 4.2, relation (7), via :func:`setfusion.sets.intersect_arc`;
    ``docs/theory.md``, "Orientation fusion".
    """
    c0 = prior_c
    lo = -prior_w
    hi = prior_w
    if prior_w >= math.pi:  # the whole circle: relative to the first constraint's centre
        lo = -math.inf
        hi = math.inf
        for i in range(centers.shape[0]):
            if halves[i] >= 0.0:
                c0 = centers[i]
                break
    for i in range(centers.shape[0]):
        if not halves[i] >= 0.0:  # NaN: no constraint
            continue
        lo2, hi2, ok = intersect_arc(lo, hi, arc_offset(centers[i], c0), halves[i], tol)
        if not ok:
            codes[i] = ARC_EMPTY  # misses the orientation fused before it
            continue
        if 0.5 * (hi2 - lo2) >= 0.5 * (hi - lo) - tol:
            codes[i] = ARC_UNCHANGED  # γᵢ contains the current arc
        else:
            codes[i] = ARC_TANGENT if 0.5 * (hi2 - lo2) <= tol else ARC_REDUCED
        lo = lo2
        hi = hi2
    if not math.isfinite(lo):  # the whole circle and no constraint
        lo = -math.pi
        hi = math.pi
    return c0, lo, hi


@dataclass(frozen=True)
class OrientationFusionResult:
    """The result of fusing an orientation interval with constraint intervals.

    Attributes
    ----------
    status : FusionStatus
        REDUCED, UNCHANGED, TANGENT or EMPTY (see the module docstring).
    interval : AngleInterval
        The fused interval ε̂ (the prior itself when nothing could be fused).
    constraint_status : tuple of FusionStatus
        Per constraint, in input order, what it did to the interval current at its turn
        (EMPTY = rejected as inconsistent).
    rejected : tuple of int
        Indices of the rejected (inconsistent) constraints.
    solve_time : float
        Wall time in seconds.
    message : str
        Human-readable detail.
    """

    status: FusionStatus
    interval: AngleInterval
    constraint_status: tuple[FusionStatus, ...] = field(default_factory=tuple)
    rejected: tuple[int, ...] = field(default_factory=tuple)
    solve_time: float = 0.0
    message: str = ""

    @property
    def theta(self) -> float:
        """The new orientation consensus θ̂: the centre of the fused interval (relation (7))."""
        return self.interval.center

    @property
    def is_empty(self) -> bool:
        """Whether every constraint was inconsistent."""
        return self.status is FusionStatus.EMPTY


def orientation_result(prior: AngleInterval, c0: float, lo: float, hi: float,
                       codes: Sequence[int], solve_time: float = 0.0,
                       tol: float = ANGLE_TOL) -> OrientationFusionResult:
    """The :class:`OrientationFusionResult` of a :func:`fuse_arcs` run on ``prior``.

    ``codes`` are the per-constraint codes :func:`fuse_arcs` wrote; the fused interval is
    ``c₀ + [lo, hi]`` (``θ̂ = c₀ + (lo + hi)/2``, relation (7)), or ``prior`` when every
    constraint was rejected.
    """
    statuses = tuple(_STATUS[c] for c in codes)
    rejected = tuple(i for i, c in enumerate(codes) if c == ARC_EMPTY)
    if statuses and len(rejected) == len(statuses):
        return OrientationFusionResult(
            FusionStatus.EMPTY, prior, statuses, rejected, solve_time,
            f"all {len(statuses)} constraints are inconsistent with the prior")
    interval = AngleInterval.from_trusted(c0 + 0.5 * (lo + hi), 0.5 * (hi - lo))  # θ̂ ± σθ̂
    if interval.halfwidth <= tol < prior.halfwidth:
        status, message = FusionStatus.TANGENT, "the fused interval is a single angle"
    elif any(c in (ARC_REDUCED, ARC_TANGENT) for c in codes):
        status, message = FusionStatus.REDUCED, ""
    else:
        status, message = FusionStatus.UNCHANGED, "no constraint narrows the interval"
    if rejected:
        message = (message + "; " if message else "") + f"rejected constraints {list(rejected)}"
    return OrientationFusionResult(status, interval, statuses, rejected, solve_time, message)


def fuse_orientation(
    prior: AngleInterval,
    constraints: Sequence[AngleInterval],
    *,
    tol: float = ANGLE_TOL,
) -> OrientationFusionResult:
    """Intersect the prior orientation interval with constraint intervals on the circle.

    Parameters
    ----------
    prior : AngleInterval
        ε̃, the current orientation interval (relation (5)).
    constraints : sequence of AngleInterval
        γᵢ (relation (3)), fused in order.
    tol : float
        Angular slack (radians) of the intersection and of the UNCHANGED / TANGENT tests,
        :data:`~setfusion.tolerances.ANGLE_TOL`.

    Returns
    -------
    OrientationFusionResult
        See the module docstring for the policy on inconsistent constraints.

    Raises
    ------
    ValidationError
        ``prior`` or a constraint is not an :class:`~setfusion.sets.AngleInterval`.

    Notes
    -----
    Paper: section 4.2, relation (7): ε̂ = [max(θᵢ − σθᵢ, θ̃ − σθ̃), min(θᵢ + σθᵢ, θ̃ + σθ̃)],
    evaluated on the circle by :func:`fuse_arcs`, the estimation cycle's own.
    """
    t0 = time.perf_counter()
    if not isinstance(prior, AngleInterval):
        raise ValidationError(f"prior: expected an AngleInterval, found {type(prior).__name__}")
    items = tuple(constraints)
    for i, g in enumerate(items):
        if not isinstance(g, AngleInterval):
            raise ValidationError(
                f"constraints[{i}]: expected an AngleInterval, found {type(g).__name__}")
    n = len(items)
    codes = np.full(n, ARC_UNCHANGED, dtype=np.int64)
    c0, lo, hi = fuse_arcs(prior.center, prior.halfwidth,
                           np.array([g.center for g in items], dtype=np.float64),
                           np.array([g.halfwidth for g in items], dtype=np.float64), tol, codes)
    return orientation_result(prior, c0, lo, hi, codes.tolist(), time.perf_counter() - t0, tol)
