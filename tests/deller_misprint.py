"""Test oracles: the paper's Appendix in its own variables, and evaluated as printed (misprint).

Kept outside the library: the toolkit uses only the corrected form,
:func:`setfusion.fusion.deller.deller_update`, evaluated by the n-D kernel in normalized units.
"""

from __future__ import annotations

import math

import numpy as np

from setfusion._typing import FloatArray
from setfusion.fusion.batch import deller_lambda
from setfusion.sets import Ellipsoid, Strip


def normalize_strip(ellipsoid: Ellipsoid, strip: Strip, clip: bool
                    ) -> tuple[FloatArray, float, float]:
    """``(A, b, G)``: the (clipped) strip as ``|b − Aᵀ(x − c)| ≤ 1`` around the prior centre ``c``.

    ``A`` the normal scaled by ``1/r`` (``r`` the strip's half-width in ``aᵀx`` units), ``b`` the
    innovation ``(mid − aᵀc)/r``, ``G = AᵀPA``.
    """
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
    return A, b, float(A @ P @ A)  # G = AᵀẼ⁻¹A


def deller_alpha(G: float, b: float, n: int) -> float:
    """The toolkit's α of relation (10): ``λ/G`` with ``λ`` of the kernel's ``deller_lambda``.

    The positive root of ``(n − 1)G²α² + (2n − 1 − G + b²)Gα + n(1 − b²) − G = 0`` (0 when
    ``n(1 − b²) − G ≥ 0``: no positive root, the strip does not reduce); the kernel solves the
    same equation in normalized units (``m = b/√G``, ``w = 1/√G``).
    """
    if n * (1.0 - b * b) - G >= 0.0:
        return 0.0
    w = 1.0 / math.sqrt(G)  # G = 1/w², b = m/w
    return float(deller_lambda(b * w, w, n)) / G


def deller_misprinted(ellipsoid: Ellipsoid, strip: Strip) -> tuple[FloatArray, FloatArray]:
    """Evaluate the Appendix exactly as printed (the paper's misprint), to show it is wrong.

    Relations (11)-(12) as printed: ``Ê = K·B⁻¹`` with ``K = 1/(1 + α(1 − b²)) + x̂ᵀB⁻¹x̂``
    (fraction bar over the first term only), α and B as in :func:`deller_update` (clipped).
    The correct constant is ``1 + α(1 − b²) + x̂ᵀB⁻¹x̂ = 1 + α − αb²/(1 + αG)`` used as
    ``Ê = B⁻¹/K``. Returns ``(centre, shape)`` of the printed ellipse ``(x − x̂)ᵀÊ(x − x̂) ≤ 1``;
    it is smaller than the truth whenever ``b ≠ 0`` and then does NOT contain the intersection.
    A test oracle only (moved out of the library: nothing in the toolkit uses it).
    """
    n = ellipsoid.n
    P, c = ellipsoid.shape, ellipsoid.center
    A, b, G = normalize_strip(ellipsoid, strip, True)
    alpha = deller_alpha(G, b, n)
    PA = P @ A
    B = P - alpha / (1.0 + alpha * G) * np.outer(PA, PA)  # (12)
    x_hat = alpha * b * (B @ A)  # (11)
    K_printed = 1.0 / (1.0 + alpha * (1.0 - b * b)) + float(x_hat @ np.linalg.solve(B, x_hat))
    E_hat = K_printed * np.linalg.inv(B)  # Ê = K·B⁻¹ as printed
    shape = np.linalg.inv(E_hat)
    return c + x_hat, 0.5 * (shape + shape.T)
