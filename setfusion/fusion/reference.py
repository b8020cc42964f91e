"""Reference fusion problems with known answers, and seeded random problems.

Shared by the tests, the benchmarks, the accuracy comparison and the notebooks. Each known
answer cites where it comes from; the hand derivations are in the docstrings below.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._typing import FloatArray
from ..errors import ValidationError
from ..sets import Ellipsoid, Strip
from .result import FusionStatus

__all__ = [
    "ReferenceProblem",
    "affine_image",
    "random_cases",
    "reference_problems",
]


@dataclass(frozen=True)
class ReferenceProblem:
    """A fusion problem and, where known, its answer.

    Attributes
    ----------
    name : str
        Short identifier.
    ellipsoid : Ellipsoid
        The prior.
    strips : tuple of Strip
        The constraints.
    expected_area : float or None
        Area of the minimum-area ellipse containing ``ellipsoid ∩ strips`` when known (for an
        ``UNCHANGED`` problem the prior's area), else ``None`` (also for empty/tangent ones).
    source : str
        Where the answer comes from.
    expected_status : FusionStatus or None
        The status every exact method must report (``None``: not fixed, e.g. random cases).
    """

    name: str
    ellipsoid: Ellipsoid
    strips: tuple[Strip, ...]
    expected_area: float | None
    source: str
    expected_status: FusionStatus | None = None

    @property
    def n_strips(self) -> int:
        """Number of strips M."""
        return len(self.strips)


def affine_image(
    problem: ReferenceProblem, T: FloatArray, t: FloatArray, name: str
) -> ReferenceProblem:
    """Map a problem by ``x ↦ Tx + t`` (areas scale by ``|det T|``).

    The minimum-area enclosing ellipse is affine-equivariant (Löwner–John), so the answer maps
    along: ``E(c, P) ↦ E(Tc + t, TPTᵀ)``; a strip ``lo ≤ aᵀx ≤ hi`` becomes
    ``lo + a′ᵀt ≤ a′ᵀx′ ≤ hi + a′ᵀt`` with ``a′ = T⁻ᵀa``.
    """
    T = np.asarray(T, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    det = abs(float(np.linalg.det(T)))
    if det == 0.0:
        raise ValidationError("T: expected an invertible matrix, found a singular one")
    E = problem.ellipsoid.affine_map(T, t)
    strips = []
    for s in problem.strips:
        a2 = np.linalg.solve(T.T, s.normal)  # a′ = T⁻ᵀa
        shift = float(a2 @ t)
        strips.append(Strip(a2, s.lo + shift, s.hi + shift))
    area = None if problem.expected_area is None else problem.expected_area * det
    return ReferenceProblem(name, E, tuple(strips), area,
                            f"affine image of '{problem.name}' (Löwner–John equivariance); "
                            + problem.source, problem.expected_status)


def _unit_disk() -> Ellipsoid:
    return Ellipsoid(np.zeros(2), np.eye(2))


def reference_problems() -> tuple[ReferenceProblem, ...]:
    """Return the reference problems (2-D).

    Returns
    -------
    tuple of ReferenceProblem
        See each problem's ``source``. The derivations:

        * Half-space ``y ≤ 0.25`` of the unit disk (deep cut, depth α = −0.25): the deep-cut
          formula (``docs/theory.md``, "Reference problems with known answers") gives
          ``P⁺ = n²(1−α²)/(n²−1)·(I − 2(1+nα)/((n+1)(1+α))·e₂e₂ᵀ)``, ``√det P⁺ = 0.93169499``.
        * Symmetric strip of normalized half-width w: area ratio ``2w√(1 − w²)`` (same section),
          no reduction for ``w ≥ 1/√2``; a half-space shallower than ``1/n`` does not reduce.
        * Rectangle ``[−w₁, w₁] × [−w₂, w₂]`` inside the unit disk (``w₁² + w₂² ≤ 1``, so the
          region is the rectangle): the Löwner–John ellipse is unique, hence invariant under
          the rectangle's reflections, hence axis-aligned and centred; among
          ``x²/a² + y²/b² ≤ 1`` through the corners (``w₁²/a² + w₂²/b² ≤ 1``) the area πab is
          smallest at ``a = √2 w₁``, ``b = √2 w₂`` (AM–GM), area ``2πw₁w₂`` (a square:
          its circumscribed circle).
    """
    D = _unit_disk()
    ex2, ey2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    notes = "docs/theory.md, Reference problems with known answers (parallel/deep cut)"
    probs = [
        ReferenceProblem("disk_halfplane_y<=0.25", D, (Strip.half_space(ey2, 0.25),),
                         0.93169499 * math.pi, notes + "; reference value 0.93169499·π",
                         FusionStatus.REDUCED),
        ReferenceProblem("disk_strip_-3<=y<=0.25_clipped", D, (Strip(ey2, -3.0, 0.25),),
                         0.93169499 * math.pi,
                         notes + "; same set as y <= 0.25 (the lower edge misses the disk)",
                         FusionStatus.REDUCED),
        ReferenceProblem("disk_symmetric_strip_w0.5", D, (Strip.centered(ey2, 0.0, 0.5),),
                         2 * 0.5 * math.sqrt(1 - 0.25) * math.pi,
                         notes + "; ratio 2w√(1−w²) = 0.8660254", FusionStatus.REDUCED),
        ReferenceProblem("disk_symmetric_strip_w0.75", D, (Strip.centered(ey2, 0.0, 0.75),),
                         math.pi, notes + "; no reduction past w = 1/√2",
                         FusionStatus.UNCHANGED),
        ReferenceProblem("disk_shallow_halfplane_y<=0.6", D, (Strip.half_space(ey2, 0.6),),
                         math.pi, notes + "; a deep cut shallower than 1/n does not reduce",
                         FusionStatus.UNCHANGED),
        ReferenceProblem("ellipse_strip_contains", Ellipsoid([1.0, 2.0], np.diag([4.0, 1.0])),
                         (Strip(ex2, -5.0, 5.0),), 2.0 * math.pi,
                         "the strip contains the ellipse: the prior itself (area π·2·1)",
                         FusionStatus.UNCHANGED),
        ReferenceProblem("disk_disjoint_strip", D, (Strip(ex2, 1.5, 2.0),), None,
                         "the strip misses the disk", FusionStatus.EMPTY),
        ReferenceProblem("disk_tangent_halfplane_y>=1", D, (Strip(ey2, 1.0, math.inf),), None,
                         "the half-plane touches the disk at (0, 1) only", FusionStatus.TANGENT),
        ReferenceProblem("disk_jointly_disjoint_strips", D,
                         (Strip(ex2, 0.5, 0.9), Strip(ex2, -0.9, -0.5)), None,
                         "each strip meets the disk, they do not meet each other",
                         FusionStatus.EMPTY),
        ReferenceProblem("disk_jointly_disjoint_crossing", D,
                         (Strip(np.array([1.0, 1.0]) / math.sqrt(2), 1.1 / math.sqrt(2),
                                2.0), Strip(ex2, -1.0, -0.2)), None,
                         "x + y >= 1.1 and x <= -0.2 do not meet inside the unit disk "
                         "(there y >= 1.3)", FusionStatus.EMPTY),
        ReferenceProblem("square_in_disk_w0.5", D,
                         (Strip.centered(ex2, 0.0, 0.5), Strip.centered(ey2, 0.0, 0.5)),
                         2 * math.pi * 0.25,
                         "Löwner–John ellipse of a square = circumscribed circle, area 2πw² "
                         "(hand derivation in reference_problems)", FusionStatus.REDUCED),
        ReferenceProblem("rectangle_in_disk_0.6x0.3", D,
                         (Strip.centered(ex2, 0.0, 0.6), Strip.centered(ey2, 0.0, 0.3)),
                         2 * math.pi * 0.6 * 0.3,
                         "Löwner–John ellipse of a rectangle: area 2πw₁w₂ (hand derivation)",
                         FusionStatus.REDUCED),
    ]
    T = np.array([[3.0, 1.0], [0.5, 2.0]])
    probs.append(affine_image(probs[-1], T, np.array([10.0, -4.0]), "affine_rectangle"))
    probs.append(affine_image(probs[0], np.array([[2.0, 0.0], [1.0, 0.75]]),
                              np.array([-3.0, 7.0]), "affine_halfplane"))
    return tuple(probs)


def random_cases(
    seed: int,
    n_cases: int,
    n_strips: int | Sequence[int],
    *,
    n: int = 2,
    halfspace_probability: float = 0.2,
) -> tuple[ReferenceProblem, ...]:
    """Seeded random problems whose region is nonempty (every strip contains a common point).

    Parameters
    ----------
    seed : int
        Seed of ``np.random.default_rng``.
    n_cases : int
        Number of cases per value of ``n_strips``.
    n_strips : int or sequence of int
        Number(s) of strips M.
    n : int
        Dimension.
    halfspace_probability : float
        Probability that a constraint is a half-space rather than a strip.

    Returns
    -------
    tuple of ReferenceProblem
        ``expected_area`` None. Prior: semi-axes in [1, 5] (second ≥ 0.2 × first), random
        orientation, centre in [−10, 10]ⁿ. A point x₀ is drawn uniformly in the prior; each
        strip has a random normal a, normalized half-width w ∈ [0.05, 0.6] (units of the
        prior's half-width τ = √(aᵀPa)) and contains x₀; a half-space has its edge at
        ``aᵀx₀ + τ·U(0, 0.6)``.
    """
    Ms = [int(n_strips)] if isinstance(n_strips, int | np.integer) else [int(m) for m in n_strips]
    if int(n_cases) < 0 or any(m < 0 for m in Ms):
        raise ValidationError(
            f"n_cases, n_strips: expected nonnegative integers, found {n_cases}, {Ms}")
    if int(n) < 1:
        raise ValidationError(f"n: expected an integer >= 1, found {n}")
    rng = np.random.default_rng(seed)
    out = []
    for M in Ms:
        for k in range(int(n_cases)):
            axes = rng.uniform(1.0, 5.0) * np.concatenate([[1.0], rng.uniform(0.2, 1.0, n - 1)])
            Qm, _ = np.linalg.qr(rng.standard_normal((n, n)))
            P = Qm @ np.diag(axes**2) @ Qm.T
            E = Ellipsoid(rng.uniform(-10.0, 10.0, n), 0.5 * (P + P.T))
            x0 = E.sample(rng, 1)[0]
            strips = []
            for _ in range(M):
                a = rng.standard_normal(n)
                a /= np.linalg.norm(a)
                tau = math.sqrt(float(a @ E.shape @ a))
                if rng.random() < halfspace_probability:
                    strips.append(Strip.half_space(a, float(a @ x0) + tau * rng.uniform(0.0, 0.6)))
                else:
                    w = tau * rng.uniform(0.05, 0.6)
                    off = float(a @ x0) + rng.uniform(-w, w)
                    strips.append(Strip(a, off - w, off + w))
            out.append(ReferenceProblem(f"random_s{seed}_M{M}_{k}", E, tuple(strips), None,
                                        f"random_cases(seed={seed})"))
    return tuple(out)
