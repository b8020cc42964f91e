"""Closed-form minimum-volume ellipsoid of an ellipsoid ∩ strip (the parallel cut).

The exact minimum-volume ellipsoid containing ``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}`` in dimension
n ≥ 2 is the "parallel cut" of the ellipsoid method (Bland, Goldfarb & Todd 1981; Todd 1982).
It is the paper's relation (6) with M = 1, solved by the Appendix, relations (8)-(12), once the
Appendix is corrected and clipped (see ``setfusion.fusion.deller`` for the paper's own form).

References
----------
R. G. Bland, D. Goldfarb, M. J. Todd, "The ellipsoid method: a survey", Operations Research
29(6), 1981. M. J. Todd, "On minimum volume ellipsoids containing part of a given ellipsoid",
Mathematics of Operations Research 7(2), 1982.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .._typing import FloatArray
from ..sets import Ellipsoid, Strip, check_compatible
from ..tolerances import CUT_TOL, THIN_STRIP_SWITCH
from .result import FusionResult, FusionStatus


def parallel_cut(
    ellipsoid: Ellipsoid,
    strip: Strip,
    *,
    cut_tol: float = CUT_TOL,
    thin_switch: float = THIN_STRIP_SWITCH,
) -> FusionResult:
    """Minimum-volume ellipsoid containing ``ellipsoid ∩ strip`` (closed form, exact).

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior set ``E(c, P)``, dimension n ≥ 1.
    strip : Strip
        Constraint ``{lo ≤ aᵀx ≤ hi}`` of the same dimension.
    cut_tol : float
        Slack on the normalized offsets, see :data:`~setfusion.tolerances.CUT_TOL`.
    thin_switch : float
        Switch to the information form when ``1 − σ`` is below it,
        see :data:`~setfusion.tolerances.THIN_STRIP_SWITCH`.

    Returns
    -------
    FusionResult
        ``REDUCED`` with the new ellipsoid, ``UNCHANGED`` with the prior, ``TANGENT`` with the
        single common point, or ``EMPTY``.

    Notes
    -----
    With τ = √(aᵀPa), u = Pa/τ, α∓ = (lo|hi − aᵀc)/τ clipped to [−1, 1]:
    m = (α₋+α₊)/2, p = α₋α₊, η = 1 + n·p (η ≤ 0: unchanged),
    h = (1+p)/2 + n·m², √D = √(h² − (n+1)·η·m²), σ = η/(h+√D),
    δ = 1 − σ·m² + (√D − h + η)/(n − 1), c⁺ = c + σ·m·u, P⁺ = δ·(P − σ·u·uᵀ).
    This equals the paper's Appendix (8)-(12) with the corrected K and with clipping.
    For n = 1 the result is the interval intersection.
    """
    check_compatible(ellipsoid, strip)
    t0 = time.perf_counter()
    n = ellipsoid.n
    c, P, a = ellipsoid.center, ellipsoid.shape, strip.normal
    Pa = P @ a
    tau = math.sqrt(float(a @ Pa))  # τ = √(aᵀPa)
    ac = float(a @ c)
    alpha_lo = (strip.lo - ac) / tau  # α₋ = (lo − aᵀc)/τ
    alpha_hi = (strip.hi - ac) / tau  # α₊ = (hi − aᵀc)/τ

    def done(status: FusionStatus, E: Ellipsoid | None, point: FloatArray | None = None,
             message: str = "") -> FusionResult:
        return FusionResult(status=status, ellipsoid=E, method="closed_form",
                            solve_time=time.perf_counter() - t0, point=point,
                            constraint_status=(status,), message=message)

    # empty: the strip misses the ellipsoid
    if alpha_lo > 1.0 + cut_tol or alpha_hi < -1.0 - cut_tol:
        return done(FusionStatus.EMPTY, None,
                    message=f"strip misses the ellipsoid (alpha- = {alpha_lo:.6g}, "
                            f"alpha+ = {alpha_hi:.6g})")
    u = Pa / tau  # u = Pa/τ
    # tangent: the strip touches the ellipsoid in one point
    if alpha_lo >= 1.0 - cut_tol:
        return done(FusionStatus.TANGENT, None, point=c + u, message="tangent at alpha = +1")
    if alpha_hi <= -1.0 + cut_tol:
        return done(FusionStatus.TANGENT, None, point=c - u, message="tangent at alpha = -1")
    # clip the edges that miss the ellipsoid (essential, see the notes)
    alpha_lo = max(alpha_lo, -1.0)
    alpha_hi = min(alpha_hi, 1.0)
    if n == 1:
        if alpha_lo <= -1.0 and alpha_hi >= 1.0:
            return done(FusionStatus.UNCHANGED, ellipsoid)
        lo, hi = ac + tau * alpha_lo, ac + tau * alpha_hi  # in units of aᵀx
        a0 = float(a[0])
        x_lo, x_hi = sorted((lo / a0, hi / a0))
        half = 0.5 * (x_hi - x_lo)
        return done(FusionStatus.REDUCED,
                    Ellipsoid([0.5 * (x_lo + x_hi)], [[half * half]]))
    m = 0.5 * (alpha_lo + alpha_hi)  # m = (α₋ + α₊)/2
    p = alpha_lo * alpha_hi  # p = α₋α₊
    eta = 1.0 + n * p  # η = 1 + n·p
    if eta <= 0.0:
        return done(FusionStatus.UNCHANGED, ellipsoid,
                    message="strip does not reduce the minimum-volume ellipsoid")
    w = 0.5 * (alpha_hi - alpha_lo)  # normalized half-width
    h = 0.5 * (1.0 + p) + n * m * m  # h = (1 + p)/2 + n·m²
    sqrt_d = math.sqrt(max(h * h - (n + 1) * eta * m * m, 0.0))  # √D = √(h² − (n+1)ηm²)
    sigma = eta / (h + sqrt_d)  # σ = η/(h + √D)
    delta = 1.0 - sigma * m * m + (sqrt_d - h + eta) / (n - 1)  # δ
    c_new = c + sigma * m * u  # c⁺ = c + σ·m·u
    one_minus_sigma = (n - 1) * eta * w * w / ((h + sqrt_d) * (sqrt_d - h + eta))
    if one_minus_sigma < thin_switch:
        # information form: P⁺⁻¹ = (P⁻¹ + σ/(1 − σ)·aaᵀ/τ²)/δ
        info = ellipsoid.information + (sigma / one_minus_sigma) * np.outer(a, a) / (tau * tau)
        P_new = delta * np.linalg.inv(info)
    else:
        P_new = delta * (P - sigma * np.outer(u, u))  # P⁺ = δ·(P − σuuᵀ)
    return done(FusionStatus.REDUCED, Ellipsoid(c_new, 0.5 * (P_new + P_new.T)))
