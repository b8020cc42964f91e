"""The paper's own single-strip update (Appendix, relations (8)-(12)): Fogel–Huang / Deller form.

The paper fuses the prior ``ω̃ : (x − x̃)ᵀẼ(x − x̃) ≤ 1`` with one strip ``|Aᵀx − b| ≤ 1`` through
the family (8) ``(x − x̃)ᵀẼ(x − x̃) + α(b − Aᵀx)² ≤ 1 + α``, α ≥ 0, and picks the α of minimum
area by Deller's quadratic (10). As printed, the Appendix is garbled (``docs/theory.md``,
"The corrected appendix"): the constant K of (11)-(12) has its fraction bar in the wrong place,
and the emptiness test and the clipping of the strip to the ellipsoid are missing. This module
implements the corrected form, with the emptiness test, and with clipping unless ``clip=False``:

* translate to the prior centre and normalize the strip to ``|b − Aᵀx| ≤ 1`` (innovation ``b``);
* ``G = AᵀPA`` (P = Ẽ⁻¹); no reduction when ``n(1 − b²) ≥ G``; empty when ``|b| > 1 + √G``;
* α is the positive root of ``(n − 1)G²α² + (2n − 1 − G + b²)Gα + n(1 − b²) − G = 0``
  (for n = 2 exactly the printed (10): ``G²α² + (3 + b² − G)Gα + 2(1 − b²) − G = 0``);
* ``B = P − α/(1 + αG)·PAAᵀP`` (12) ``= (Ẽ + αAAᵀ)⁻¹``, ``x̂ = αbBA`` (11),
  ``K = 1 + α − αb²/(1 + αG)`` (corrected), ``Ê = B⁻¹/K``, i.e. shape ``P⁺ = K·B``.

With clipping it agrees with :func:`setfusion.fusion.closed_form.parallel_cut` (to ~1e-15 in
exact-arithmetic terms; the tests check 1e-10). Without clipping an edge of the strip that misses
the ellipsoid still pulls the result, which comes out larger (still a valid outer bound).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from .._typing import FloatArray
from ..errors import ShapeError, ValidationError
from ..sets import Ellipsoid, Strip, check_compatible
from ..tolerances import CUT_TOL, SHAPE_PAD_RTOL
from .result import FusionResult, FusionStatus

__all__ = ["deller_update"]


class NormalizedStrip(NamedTuple):
    """The strip normalized to ``|b − Aᵀ(x − c)| ≤ 1`` around the prior centre ``c``."""

    A: FloatArray  # normal scaled by 1/r (r = half-width of the (clipped) strip in aᵀx units)
    b: float  # innovation: (mid − aᵀc)/r
    G: float  # AᵀPA


def normalize_strip(ellipsoid: Ellipsoid, strip: Strip, clip: bool) -> NormalizedStrip:
    """Translate to the prior centre and normalize the (clipped) strip to ``|b − Aᵀx| ≤ 1``."""
    P, c, a = ellipsoid.shape, ellipsoid.center, strip.normal
    tau = math.sqrt(float(a @ P @ a))  # τ = √(aᵀPa): half-width of E along a
    ac = float(a @ c)
    lo, hi = strip.lo, strip.hi
    if clip:  # clip the edges that miss the ellipsoid (docs/theory.md, the parallel cut)
        lo, hi = max(lo, ac - tau), min(hi, ac + tau)
    r = 0.5 * (hi - lo)  # half-width of the strip in aᵀx units
    mid = 0.5 * (hi + lo)
    A = a / r  # A: |Aᵀx − mid/r| ≤ 1
    b = (mid - ac) / r  # innovation b = y − Aᵀx̃ (the paper's b after translation)
    G = float(A @ P @ A)  # G = AᵀẼ⁻¹A
    return NormalizedStrip(A, b, G)


def deller_alpha(G: float, b: float, n: int) -> float:
    """Return the positive root α of ``(n − 1)G²α² + (2n − 1 − G + b²)Gα + n(1 − b²) − G = 0``.

    Returns 0 when ``n(1 − b²) − G ≥ 0`` (no positive root: the strip does not reduce).
    For n = 2 this is the paper's relation (10).
    """
    qa = (n - 1) * G * G  # (n − 1)G²
    qb = (2 * n - 1 - G + b * b) * G  # (2n − 1 − G + b²)G
    qc = n * (1.0 - b * b) - G  # n(1 − b²) − G
    if qc >= 0.0:
        return 0.0
    sq = math.sqrt(qb * qb - 4.0 * qa * qc)  # qc < 0 < qa: real roots of opposite signs
    if qb >= 0.0:
        return -2.0 * qc / (qb + sq)  # stable form of (−qb + √Δ)/(2qa)
    return (-qb + sq) / (2.0 * qa)


def deller_update(
    ellipsoid: Ellipsoid,
    strip: Strip,
    *,
    clip: bool = True,
    cut_tol: float = CUT_TOL,
    pad_rtol: float = SHAPE_PAD_RTOL,
) -> FusionResult:
    """Fuse by the paper's Appendix update, corrected: the minimum-volume Fogel–Huang member.

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior ``E(c, P)`` (the paper's ω̃ with Ẽ = P⁻¹), dimension n ≥ 2.
    strip : Strip
        The constraint (the paper's C′₁, relation (2)).
    clip : bool
        Clip the strip to the ellipsoid's extent along its normal first (default). With
        ``clip=False`` the form is applied to the strip as given (the paper's Appendix as
        printed, K corrected): a larger, still valid, ellipsoid; the strip must then be finite.
    cut_tol : float
        Slack of the emptiness and tangency tests, as in ``parallel_cut``.
    pad_rtol : float
        Padding of the fused shape, as in ``parallel_cut``
        (:data:`~setfusion.tolerances.SHAPE_PAD_RTOL`).

    Returns
    -------
    FusionResult
        Method ``"deller"``; statuses as :func:`~setfusion.fusion.closed_form.parallel_cut`.

    Raises
    ------
    ShapeError
        Dimension 1 or mismatched dimensions.
    ValidationError
        ``clip=False`` with a half-space.

    Notes
    -----
    Paper: Appendix, relations (8)-(12), with α of (10) generalized to n dimensions, the
    corrected ``K = 1 + α − αb²/(1 + αG)`` (the printed K's fraction bar covers only its first
    term; as printed the ellipse does not contain the intersection) and ``Ê = B⁻¹/K``; plus the
    emptiness test ``|b| > 1 + √G`` and the clipping the Appendix omits (``docs/theory.md``,
    "The corrected appendix").
    """
    t0 = time.perf_counter()
    check_compatible(ellipsoid, strip)
    n = ellipsoid.n
    if n < 2:
        raise ShapeError(f"ellipsoid: expected dimension >= 2 for the Deller form, found {n}")
    if not clip and strip.is_half_space:
        raise ValidationError(
            f"strip: expected a finite strip with clip=False, found lo={strip.lo}, hi={strip.hi}")
    c, P, a = ellipsoid.center, ellipsoid.shape, strip.normal

    def done(status: FusionStatus, E: Ellipsoid | None, point: FloatArray | None = None,
             message: str = "") -> FusionResult:
        return FusionResult(status=status, ellipsoid=E, method="deller",
                            solve_time=time.perf_counter() - t0, point=point,
                            constraint_status=(status,), message=message)

    tau = math.sqrt(float(a @ P @ a))
    ac = float(a @ c)
    alpha_lo, alpha_hi = (strip.lo - ac) / tau, (strip.hi - ac) / tau
    # emptiness (omitted by the Appendix): |b| > 1 + √G  <=>  α₋ > 1 or α₊ < −1
    if alpha_lo > 1.0 + cut_tol or alpha_hi < -1.0 - cut_tol:
        return done(FusionStatus.EMPTY, None,
                    message=f"strip misses the ellipsoid (alpha- = {alpha_lo:.6g}, "
                            f"alpha+ = {alpha_hi:.6g})")
    if alpha_lo >= 1.0 - cut_tol:
        return done(FusionStatus.TANGENT, None, point=c + P @ a / tau,
                    message="tangent at alpha = +1")
    if alpha_hi <= -1.0 + cut_tol:
        return done(FusionStatus.TANGENT, None, point=c - P @ a / tau,
                    message="tangent at alpha = -1")
    A, b, G = normalize_strip(ellipsoid, strip, clip)
    alpha = deller_alpha(G, b, n)  # relation (10), n-D
    if alpha <= 0.0:
        return done(FusionStatus.UNCHANGED, ellipsoid,
                    message="no positive root of (10): the strip does not reduce the ellipsoid")
    PA = P @ A
    g = alpha / (1.0 + alpha * G)  # α/(1 + αG)
    B = P - g * np.outer(PA, PA)  # B = Ẽ⁻¹ − α/(1 + αG)·Ẽ⁻¹AAᵀẼ⁻¹   (12)
    x_hat = alpha * b * (B @ A)  # x̂ = αbBA   (11), in coordinates centred at x̃
    K = 1.0 + alpha - alpha * b * b / (1.0 + alpha * G)  # K = 1 + α − αb²/(1 + αG) (corrected)
    P_new = K * B  # Ê = B⁻¹/K  =>  shape Ê⁻¹ = K·B
    P_new = 0.5 * (P_new + P_new.T)
    P_new = P_new + pad_rtol * float(np.trace(P_new)) * np.eye(n)  # SHAPE_PAD_RTOL padding
    return done(FusionStatus.REDUCED, Ellipsoid(c + x_hat, P_new))
