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

The member of the family (8) picked by α is the S-procedure ellipse of weight ``λ = αG`` on the
strip, i.e. ``σ = αG/(1 + αG)``; it is evaluated, outward-rounded, by the same kernel as the
n-D closed form (:func:`setfusion.fusion.batch.cut_nd` with ``OMEGA_DELLER``, which
takes ``ω = 1/(1 + αG)`` from :func:`~setfusion.fusion.batch.deller_lambda`), so that the
result contains the exact intersection of the given doubles in floating point
(``docs/rounding.md``, "The n-D parallel cut", "The Deller form").
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import ShapeError, ValidationError
from ..sets import Ellipsoid, Strip, check_compatible
from ..tolerances import CUT_TOL, SHAPE_PAD_RTOL
from .batch import OMEGA_DELLER
from .closed_form import cut_sequence, cut_tols
from .result import FusionResult

__all__ = ["deller_update", "sequential_deller"]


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
    "The corrected appendix"). The chosen member is evaluated by the outward-rounded n-D kernel
    as the S-procedure ellipse of weight ``αG`` (``docs/rounding.md``, "The Deller form"): the
    result contains the exact intersection of the given doubles; ``rounding_pad`` reports the
    padding's size.
    """
    return sequential_deller(ellipsoid, [strip], clip=clip, cut_tol=cut_tol, pad_rtol=pad_rtol)


def sequential_deller(
    ellipsoid: Ellipsoid,
    strips: Sequence[Strip],
    *,
    clip: bool = True,
    cut_tol: float = CUT_TOL,
    pad_rtol: float = SHAPE_PAD_RTOL,
) -> FusionResult:
    """:func:`deller_update` strip after strip, each re-clipped against the current ellipse.

    The state machine of the sequential closed form (REDUCED, a TANGENT ball that later strips
    are tested against, EMPTY: :func:`~setfusion.fusion.closed_form.cut_sequence`), with the
    Deller form's weight for every cut. Parameters, errors and statuses as
    :func:`deller_update`; ``constraint_status[i]`` is what strip ``i`` did to the set current
    at its turn.
    """
    n = ellipsoid.n
    if n < 2:
        raise ShapeError(f"ellipsoid: expected dimension >= 2 for the Deller form, found {n}")
    for i, s in enumerate(strips):
        check_compatible(ellipsoid, s, "strip" if len(strips) == 1 else f"strips[{i}]")
        if not clip and s.is_half_space:
            raise ValidationError(f"strip: expected a finite strip with clip=False, found "
                                  f"lo={s.lo}, hi={s.hi}")
    return cut_sequence(ellipsoid, list(strips), "deller", cut_tols(cut_tol, pad_rtol),
                        rule=OMEGA_DELLER, clip=clip)
