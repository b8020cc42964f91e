"""Test oracle: the paper's Appendix evaluated exactly as printed (its misprint).

Kept outside the library: the toolkit uses only the corrected form,
:func:`setfusion.fusion.deller.deller_update`.
"""

from __future__ import annotations

import numpy as np

from setfusion._typing import FloatArray
from setfusion.fusion.deller import deller_alpha, normalize_strip
from setfusion.sets import Ellipsoid, Strip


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
