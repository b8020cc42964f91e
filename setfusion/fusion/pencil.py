"""One ellipse holding the intersection of two: the pencil of their quadratic forms.

Two sets may each hold the pose: the set fused from a scan and the set held before it (the
prediction), or two fused sets of different scans. The pose is then in their intersection,
which no single ellipse represents. This module bounds it by the member of the *pencil* of the
two ellipses that has the least trace (the sum of its squared semi-axes).

Why not the least volume: the fused set of a disk cut by a thin strip has less area than the
disk but an axis up to √2 times longer along the strip (the minimum-area ellipse of a
rectangle has semi-axes √2 times its half-sides). A set fused again and again across the same
corridor then grows along it by √2 per scan while its area shrinks. The least-volume member of
the pencil is that long set; the least-trace member keeps the prior's extent along the strip.

The bound and its proof
-----------------------
Let ``Eᵢ = {x : qᵢ(x) ≤ 1}``, ``qᵢ(x) = (x − cᵢ)ᵀAᵢ(x − cᵢ)``, ``Aᵢ = Pᵢ⁻¹`` (i = 1, 2), and
``λ ∈ [0, 1]``. Every ``x`` in ``E₁ ∩ E₂`` has ``q_λ(x) = λq₁(x) + (1 − λ)q₂(x) ≤ 1``. Expanding,
with ``A = λA₁ + (1 − λ)A₂`` (positive definite), ``c = A⁻¹(λA₁c₁ + (1 − λ)A₂c₂)`` and
``d = c₁ − c₂``:

    q_λ(x) = (x − c)ᵀA(x − c) + λ(1 − λ)·dᵀA₁A⁻¹A₂d,

so ``q_λ(x) ≤ 1`` is ``(x − c)ᵀA(x − c) ≤ s``, ``s = 1 − λ(1 − λ)·dᵀA₁A⁻¹A₂d``. Hence:

* ``s > 0``: ``E₁ ∩ E₂ ⊆ E(c, s·A⁻¹)``;
* ``s < 0``: ``E₁ ∩ E₂`` is empty.

(The constant: ``λc₁ᵀA₁c₁ + (1 − λ)c₂ᵀA₂c₂ − cᵀAc = λ(1 − λ)dᵀA₁A⁻¹A₂d``; with the origin at
``c₂`` it is ``λdᵀA₁d − λ²dᵀA₁A⁻¹A₁d = λdᵀA₁A⁻¹(A − λA₁)d``, and ``A − λA₁ = (1 − λ)A₂``.) ∎

At ``λ = 1`` the member is ``E₁`` and at ``λ = 0`` it is ``E₂``, so the least-trace member is
never larger, by trace, than either ellipse. ``λ`` is found by a grid of
:data:`PENCIL_GRID` + 1 values and a golden-section refinement around the best; any ``λ`` gives
a sound bound, the search only makes it smaller.

Rounding
--------
Every member is computed with the origin at ``c₂`` (the centres enter as the difference
``d``, not as map coordinates), and the computed shape is padded: ``s`` is lowered by nothing
and raised by ``PAD·(1 + t)`` with ``t = λ(1 − λ)dᵀA₁A⁻¹A₂d``, and the shape is scaled by
``(1 + PAD)·(1 + e_c/√λ_min)²`` where ``e_c`` bounds the rounding of the centre and
``PAD = 64·u·κ(A)`` (``u = 2⁻⁵³``, ``κ`` the condition number of ``A``), far above the few
roundings of each 2 × 2 operation (``docs/rounding.md`` states the toolkit's padding rule).
Members with ``κ(A) > 10¹⁰`` are not used. The tests check the bound in 50-digit arithmetic on
the boundary points and the corners of the intersection (``tests/test_pencil.py``).

Notes
-----
Used by the C-estimator's ``keep_prior`` (``docs/theory.md``, "Keeping the prior") and by the
beam-set estimator's correction (``docs/real_data.md``, "The beam set").
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from .._typing import FloatArray
from ..errors import ShapeError
from ..sets import Ellipsoid
from ..validation import check_instance

__all__ = [
    "PENCIL_GRID",
    "PencilBound",
    "PencilStatus",
    "intersection_bound",
    "intersection_bound_rows",
]

PENCIL_GRID = 32
"""Intervals of the grid on ``λ`` before the golden-section refinement."""

_GOLDEN_STEPS = 24  # bracket shrinks by 0.618^24 ≈ 1e-5 of a grid interval
_MAX_COND = 1e10  # a member whose A is worse conditioned is not used
_U = 2.0 ** -53


class PencilStatus(enum.Enum):
    """What :func:`intersection_bound` returned.

    Attributes
    ----------
    FIRST, SECOND
        The first (``λ = 1``) or the second (``λ = 0``) ellipse itself has the least trace.
    PENCIL
        A member strictly between them.
    EMPTY
        Some member has ``s < 0``: the two ellipses do not intersect.
    """

    FIRST = "first"
    SECOND = "second"
    PENCIL = "pencil"
    EMPTY = "empty"


@dataclass(frozen=True)
class PencilBound:
    """The least-trace member of the pencil of two ellipses.

    Attributes
    ----------
    status : PencilStatus
        Which member, or ``EMPTY``.
    ellipsoid : Ellipsoid or None
        An ellipse holding ``first ∩ second`` (None when ``EMPTY``).
    weight : float
        ``λ`` of the member (1: the first ellipse, 0: the second; NaN when ``EMPTY``).
    """

    status: PencilStatus
    ellipsoid: Ellipsoid | None
    weight: float


def _members(lam: FloatArray, d: FloatArray, A1: FloatArray, A2: FloatArray
             ) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
    """Padded members at ``lam`` (rows, m): centre offsets from c₂, shapes, s, usable flags.

    ``lam`` (R, m), ``d`` (R, 2), ``A1``/``A2`` (R, 2, 2). Returns ``off`` (R, m, 2),
    ``P`` (R, m, 2, 2), ``s`` (R, m) (padded up) and ``ok`` (R, m).
    """
    L = lam[:, :, None, None]
    A = L * A1[:, None] + (1.0 - L) * A2[:, None]  # A = λA₁ + (1 − λ)A₂
    a, b, c = A[..., 0, 0], 0.5 * (A[..., 0, 1] + A[..., 1, 0]), A[..., 1, 1]
    det = a * c - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        Ai = np.stack([np.stack([c, -b], -1), np.stack([-b, a], -1)], -2) / det[..., None, None]
        w = np.einsum("rij,rj->ri", A1, d)  # A₁d
        v = np.einsum("rmij,rj->rmi", Ai, w)  # A⁻¹A₁d
        off = lam[..., None] * v  # c − c₂ = λA⁻¹A₁d
        t = lam * (1.0 - lam) * np.einsum("rmi,rij,rj->rm", v, A2, d)  # λ(1−λ)dᵀA₁A⁻¹A₂d
        tr2 = 0.5 * (a + c)
        disc = np.sqrt(np.maximum(0.25 * (a - c) ** 2 + b * b, 0.0))
        kappa = (tr2 + disc) / (tr2 - disc)
    pad = 64.0 * _U * kappa
    s = 1.0 - t + pad * (1.0 + np.abs(t))  # s raised by its rounding
    ok = (det > 0.0) & np.isfinite(kappa) & (kappa > 0.0) & (kappa <= _MAX_COND)
    P = s[..., None, None] * Ai * (1.0 + pad)[..., None, None]
    return off, P, s, ok


def _trace(P: FloatArray) -> FloatArray:
    return P[..., 0, 0] + P[..., 1, 1]


def intersection_bound_rows(c1: FloatArray, P1: FloatArray, c2: FloatArray, P2: FloatArray
                            ) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
    """:func:`intersection_bound` row by row: the one implementation.

    Parameters
    ----------
    c1, c2 : ndarray, shape (R, 2)
        Centres.
    P1, P2 : ndarray, shape (R, 2, 2)
        Symmetric positive-definite shapes.

    Returns
    -------
    centers : ndarray, shape (R, 2)
    shapes : ndarray, shape (R, 2, 2)
        Each row's least-trace member (the input ellipse itself where ``λ`` is 0 or 1).
    weights : ndarray, shape (R,)
        ``λ`` (NaN where empty).
    empty : ndarray of bool, shape (R,)
        Rows whose ellipses provably do not intersect.
    """
    c1 = np.asarray(c1, dtype=np.float64).reshape(-1, 2)
    c2 = np.asarray(c2, dtype=np.float64).reshape(-1, 2)
    P1 = np.asarray(P1, dtype=np.float64).reshape(-1, 2, 2)
    P2 = np.asarray(P2, dtype=np.float64).reshape(-1, 2, 2)
    R = c1.shape[0]
    A1 = np.asarray(np.linalg.inv(P1), dtype=np.float64)
    A2 = np.asarray(np.linalg.inv(P2), dtype=np.float64)
    d = c1 - c2
    grid = np.broadcast_to(np.linspace(0.0, 1.0, PENCIL_GRID + 1), (R, PENCIL_GRID + 1))
    _, Pg, sg, okg = _members(grid, d, A1, A2)
    empty = np.any(okg & (sg < 0.0), axis=1)
    score = np.where(okg & (sg > 0.0), _trace(Pg), np.inf)
    score[:, 0] = np.trace(P2, axis1=1, axis2=2)  # the inputs themselves at the ends
    score[:, -1] = np.trace(P1, axis1=1, axis2=2)
    k = np.argmin(score, axis=1)
    h = 1.0 / PENCIL_GRID
    lo = np.clip((k - 1) * h, 0.0, 1.0)
    hi = np.clip((k + 1) * h, 0.0, 1.0)
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(_GOLDEN_STEPS):  # golden section on [lo, hi] (any λ is sound)
        m1, m2 = hi - g * (hi - lo), lo + g * (hi - lo)
        _, Pm, sm, okm = _members(np.stack([m1, m2], axis=1), d, A1, A2)
        f = np.where(okm & (sm > 0.0), _trace(Pm), np.inf)
        left = f[:, 0] <= f[:, 1]
        hi = np.where(left, m2, hi)
        lo = np.where(left, lo, m1)
    lam_r = 0.5 * (lo + hi)
    off, Pr, sr, okr = _members(lam_r[:, None], d, A1, A2)
    f_r = np.where(okr[:, 0] & (sr[:, 0] > 0.0), _trace(Pr[:, 0]), np.inf)
    best = score[np.arange(R), k]
    use_r = f_r < best
    lam = np.where(use_r, lam_r, k * h)
    centers = np.where(lam[:, None] >= 1.0, c1, c2).copy()
    shapes = np.where(lam[:, None, None] >= 1.0, P1, P2).copy()
    mid = (lam > 0.0) & (lam < 1.0)
    if mid.any():
        offm, Pm, _, _ = _members(lam[mid, None], d[mid], A1[mid], A2[mid])
        offm, Pm = offm[:, 0], Pm[:, 0]
        cm = c2[mid] + offm
        # the centre's rounding: a few u of its magnitudes, covered by scaling the shape
        e_c = 8.0 * _U * (np.abs(c2[mid]).sum(axis=1) + np.abs(offm).sum(axis=1))
        tr2 = 0.5 * _trace(Pm)
        disc = np.sqrt(np.maximum(0.25 * (Pm[:, 0, 0] - Pm[:, 1, 1]) ** 2 + Pm[:, 0, 1] ** 2,
                                  0.0))
        lam_min = np.maximum(tr2 - disc, np.finfo(float).tiny)
        grow = (1.0 + e_c / np.sqrt(lam_min)) ** 2
        centers[mid] = cm
        shapes[mid] = 0.5 * (Pm + np.swapaxes(Pm, 1, 2)) * grow[:, None, None]
    weights = np.where(empty, np.nan, lam)
    return centers, shapes, weights, empty


def intersection_bound(first: Ellipsoid, second: Ellipsoid) -> PencilBound:
    """The least-trace ellipse of the pencil of two 2-D ellipses: it holds their intersection.

    Parameters
    ----------
    first, second : Ellipsoid
        Two 2-D ellipses (each holding the pose, say).

    Returns
    -------
    PencilBound
        ``EMPTY`` (no ellipse) when they provably do not intersect; otherwise an ellipse
        holding ``first ∩ second`` whose trace is at most either's.

    Raises
    ------
    ValidationError, ShapeError
        An argument that is not a 2-D :class:`~setfusion.sets.Ellipsoid`.

    Notes
    -----
    The bound and its rounding: the module docstring.
    """
    check_instance(first, Ellipsoid, "first", article=False)
    check_instance(second, Ellipsoid, "second", article=False)
    for name, e in (("first", first), ("second", second)):
        if e.n != 2:
            raise ShapeError(f"{name}: expected a 2-D ellipse, found dimension {e.n}")
    c, P, w, empty = intersection_bound_rows(first.center[None], first.shape[None],
                                             second.center[None], second.shape[None])
    if empty[0]:
        return PencilBound(PencilStatus.EMPTY, None, math.nan)
    lam = float(w[0])
    if lam >= 1.0:
        return PencilBound(PencilStatus.FIRST, first, 1.0)
    if lam <= 0.0:
        return PencilBound(PencilStatus.SECOND, second, 0.0)
    return PencilBound(PencilStatus.PENCIL, Ellipsoid(c[0], P[0]), lam)
