"""Test oracle: interval bounds on one motion's outcome, derived independently of maintenance.

``setfusion.estimator.maintenance`` builds its displacement set from the motion model; this module
derives the same quantities as plain intervals (a second derivation), and the tests check the
maintained sets and the simulated robot against it. It is not part of the toolkit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from setfusion.errors import ValidationError
from setfusion.sets import Interval
from setfusion.world.odometry import MotionCommand, OdometryErrorBounds


def _check_command(command: MotionCommand) -> MotionCommand:
    if not isinstance(command, MotionCommand):
        raise ValidationError(f"command: expected a MotionCommand, found {type(command).__name__}")
    return command


@dataclass(frozen=True)
class DisplacementBounds:
    """Sound bounds on one motion's outcome, relative to the starting pose.

    All angles are changes relative to the initial heading θ₀ on the real line (not wrapped).

    Attributes
    ----------
    path_length : Interval
        Arc length ``s = d(1+ε_d) + η_d`` ∈ ``[d(1−Δ_d) − Δ_η, d(1+Δ_d) + Δ_η]``.
    turn : Interval
        Realized turn ``θ₁ − θ₀ = φ(1+ε_φ) + η_φ`` ∈ ``φ ± (|φ|Δ_φ + Δ_ηφ)``.
    arc_heading : Interval
        Heading change while driving, ``κ s`` ∈ ``±Δ_κ · max|s|``.
    heading : Interval
        Total heading change ``θ₃ − θ₀`` = turn + κs + η_θ.
    distance : Interval
        Length of the displacement ``|p₂ − p₀| = |s|·|sinc(κs/2)|``: at most ``max|s|``; at
        least ``2 sin(Δ_κ s_min/2)/Δ_κ`` when ``s`` keeps its sign and
        ``Δ_κ·max|s| ≤ π`` (else 0).
    chord_angle : Interval or None
        Direction of the displacement relative to θ₀, ``θ₁ − θ₀ + κs/2`` ∈
        ``turn ± Δ_κ·max|s|/2`` when ``s > 0`` surely; ``None`` when ``s`` may be ≤ 0 (the
        direction is then unconstrained).

    Notes
    -----
    The displacement lies in the annular sector ``{ρ(cos ψ, sin ψ) : ρ ∈ distance, ψ − θ₀ ∈
    chord_angle}``: a sound (outer) description, since ρ and ψ are coupled through κs.
    """

    path_length: Interval
    turn: Interval
    arc_heading: Interval
    heading: Interval
    distance: Interval
    chord_angle: Interval | None


def displacement_bounds(
    command: MotionCommand, bounds: OdometryErrorBounds
) -> DisplacementBounds:
    """Intervals containing every outcome of ``command`` under errors within ``bounds``.

    See :class:`DisplacementBounds` for each interval's formula.
    """
    c = _check_command(command)
    if not isinstance(bounds, OdometryErrorBounds):
        raise ValidationError(
            f"bounds: expected OdometryErrorBounds, found {type(bounds).__name__}"
        )
    d, phi = c.distance, c.turn
    s_lo = d * (1.0 - bounds.distance_scale) - bounds.distance_noise  # d(1−Δ_d) − Δ_η
    s_hi = d * (1.0 + bounds.distance_scale) + bounds.distance_noise  # d(1+Δ_d) + Δ_η
    s_abs_max = max(abs(s_lo), abs(s_hi))
    turn_w = abs(phi) * bounds.turn_scale + bounds.turn_noise  # |φ|Δ_φ + Δ_ηφ
    arc_w = bounds.drift_per_inch * s_abs_max  # |κ s| ≤ Δ_κ max|s|
    turn = Interval(phi - turn_w, phi + turn_w)
    arc = Interval(-arc_w, arc_w)
    head_w = arc_w + bounds.heading_noise  # |κs| + |η_θ|
    heading = Interval(turn.lo - head_w, turn.hi + head_w)
    if s_lo > 0.0:
        s_min = s_lo
        if bounds.drift_per_inch == 0.0:
            rho_lo = s_min
        elif arc_w <= math.pi:
            k = bounds.drift_per_inch
            rho_lo = 2.0 * math.sin(0.5 * k * s_min) / k  # min over |κ| ≤ Δ_κ of chord at s_min
        else:
            rho_lo = 0.0
        chord = Interval(turn.lo - 0.5 * arc_w, turn.hi + 0.5 * arc_w)
    else:
        rho_lo = 0.0
        chord = None
    return DisplacementBounds(
        path_length=Interval(s_lo, s_hi),
        turn=turn,
        arc_heading=arc,
        heading=heading,
        distance=Interval(min(rho_lo, s_abs_max), s_abs_max),
        chord_angle=chord,
    )
