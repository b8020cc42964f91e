"""Fusion of orientation intervals on the circle (the paper's relation (7)).

The prior orientation interval ε̃ = [θ̃ − σθ̃, θ̃ + σθ̃] (relation (5)) is intersected with each
constraint γᵢ = [θᵢ − σθᵢ, θᵢ + σθᵢ] (relation (3)); the new consensus θ̂ is the centre of the
result (relation (7)). Angles live on the circle, so the intersection is done on the circle by
:meth:`setfusion.sets.AngleInterval.intersect` (never on raw numbers).

:func:`arc_offset` and :func:`intersect_arc` are the same relation as compiled scalar functions,
on arcs written relative to a reference angle ``c₀`` (the estimation cycle of
:mod:`setfusion.estimator.core` and the C-estimator's subset tests both use them, so the
orientation an estimator reports and the one the planner predicts are computed by one function;
see ``docs/theory.md``, "Orientation fusion").

Policy for inconsistent data. The paper fuses γᵢ "only if γᵢ ∩ ε̃ is not empty". Constraints are
applied one after the other; a constraint whose intersection with the *current* interval is
empty is rejected (its index is reported in ``rejected``) and the others are still fused. The
overall status is

* ``EMPTY`` when there is at least one constraint and every one was rejected (then ``interval``
  is the prior: nothing was fused);
* ``TANGENT`` when the fused interval has shrunk to a single angle (width ≤ ``tol``);
* ``REDUCED`` when some constraint narrowed the interval;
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

from numba import njit

from ..errors import ValidationError
from ..sets import AngleInterval
from ..tolerances import ANGLE_TOL
from .result import FusionStatus

__all__ = ["OrientationFusionResult", "arc_offset", "fuse_orientation", "intersect_arc"]

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def arc_offset(center: float, c0: float) -> float:
    """``center − c₀`` brought to ``[−π, π]``: an arc's centre relative to the reference ``c₀``."""
    d = center - c0
    return d - TWO_PI * round(d / TWO_PI)  # the representative nearest 0 (mod 2π)


@njit(cache=True)
def intersect_arc(lo: float, hi: float, rel: float, half: float,
                  tol: float) -> tuple[float, float, bool]:
    """Relation (7) on arcs relative to ``c₀``: ``[lo, hi] ∩ [rel − half, rel + half]``.

    ``[lo, hi]`` is the current arc (``c₀ + [lo, hi]``, ``−π ≤ lo ≤ hi ≤ π``, or ``∓inf`` for
    the whole circle) and ``rel = arc_offset(θᵢ, c₀)``, ``half = σθᵢ`` the constraint's. Returns
    ``(lo', hi', ok)``: ``ok`` is False when the arcs miss each other by more than ``tol``; a
    meeting within ``tol`` gives the single angle ``lo' = hi'``.

    Notes
    -----
    Paper section 4.2, relation (7): ``ε̂ = [max(θᵢ − σθᵢ, θ̃ − σθ̃), min(θᵢ + σθᵢ, θ̃ + σθ̃)]``,
    evaluated on one branch of the circle (exact when the two arcs' widths add to less than
    2π, see ``docs/theory.md``, "Orientation fusion").
    """
    g_lo = rel - half
    g_hi = rel + half
    if g_lo > hi + tol or g_hi < lo - tol:
        return lo, hi, False
    new_lo = max(lo, g_lo)  # max(θᵢ − σθᵢ, θ̃ − σθ̃)
    new_hi = max(new_lo, min(hi, g_hi))  # min(θᵢ + σθᵢ, θ̃ + σθ̃), never below new_lo
    return new_lo, new_hi, True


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
    evaluated on the circle.
    """
    t0 = time.perf_counter()
    if not isinstance(prior, AngleInterval):
        raise ValidationError(f"prior: expected an AngleInterval, found {type(prior).__name__}")
    items = tuple(constraints)
    for i, g in enumerate(items):
        if not isinstance(g, AngleInterval):
            raise ValidationError(
                f"constraints[{i}]: expected an AngleInterval, found {type(g).__name__}")
    current = prior
    statuses: list[FusionStatus] = []
    rejected: list[int] = []
    for i, g in enumerate(items):
        inter = current.intersect(g, tol)  # relation (7), on the circle
        if inter is None:
            statuses.append(FusionStatus.EMPTY)
            rejected.append(i)
            continue
        if inter.halfwidth >= current.halfwidth - tol:
            statuses.append(FusionStatus.UNCHANGED)  # g contains the current interval
            continue
        statuses.append(FusionStatus.TANGENT if inter.halfwidth <= tol else FusionStatus.REDUCED)
        current = inter
    if items and len(rejected) == len(items):
        status = FusionStatus.EMPTY
        message = f"all {len(items)} constraints are inconsistent with the prior"
    elif current.halfwidth <= tol and prior.halfwidth > tol:
        status = FusionStatus.TANGENT
        message = "the fused interval is a single angle"
    elif current is not prior:
        status = FusionStatus.REDUCED
        message = ""
    else:
        status = FusionStatus.UNCHANGED
        message = "no constraint narrows the interval"
    if rejected and status is not FusionStatus.EMPTY:
        message = (message + "; " if message else "") + f"rejected constraints {rejected}"
    return OrientationFusionResult(
        status=status,
        interval=current,
        constraint_status=tuple(statuses),
        rejected=tuple(rejected),
        solve_time=time.perf_counter() - t0,
        message=message,
    )
