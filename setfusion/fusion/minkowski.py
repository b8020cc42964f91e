"""Ellipsoidal outer bounds of Minkowski sums (odometric maintenance of the consensus).

For every ``p > 0``, ``E(c₁, Q₁) ⊕ E(c₂, Q₂) ⊆ E(c₁ + c₂, (1 + 1/p)Q₁ + (1 + p)Q₂)``
(``docs/theory.md``, "Minkowski sums"). Two members of this family are offered:

* minimum trace: ``p = √(tr Q₁ / tr Q₂)``;
* minimum volume: ``p`` is the positive root of ``Σᵢ 1/(p + λᵢ) = n/(p(p + 1))``, ``λᵢ`` the
  eigenvalues of ``Q₂⁻¹Q₁`` (in 2-D: ``2p³ + s·p² − s·p − 2d = 0``, ``s = tr Q₂⁻¹Q₁``,
  ``d = det Q₁/det Q₂``).

For K ellipsoids the family is ``Σᵢ Qᵢ/βᵢ`` with ``βᵢ > 0``, ``Σβᵢ = 1`` (the two-ellipsoid case
is ``β₁ = p/(1 + p)``). Minimum trace: ``βᵢ ∝ √tr Qᵢ``. Minimum volume: the stationarity
condition ``βᵢ ∝ √tr(Q(β)⁻¹Qᵢ)`` solved by fixed-point iteration ([Hal18] in
``docs/theory.md``, "References"). ``log det Σᵢ Qᵢ/βᵢ`` is convex in ``tᵢ = −log βᵢ`` (the
determinant is a polynomial with non-negative coefficients in ``1/βᵢ``), so the stationary point is
the global minimum; every iterate is a sound outer bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
import scipy.linalg
import scipy.optimize

from .._typing import FloatArray, Matrix
from ..errors import ValidationError
from ..sets import Ellipsoid
from ..tolerances import MINKOWSKI_FIXED_POINT_TOL, MINKOWSKI_MAX_ITER, MINKOWSKI_ROOT_RTOL
from ..validation import check_same_dim
from .batch import certified_lambda_min

__all__ = ["minkowski_parameter", "minkowski_sum", "minkowski_sum_many", "minkowski_weights",
           "outward_sum"]

Criterion = Literal["volume", "trace"]
_CRITERIA = ("volume", "trace")


def _check_criterion(criterion: str) -> str:
    if criterion not in _CRITERIA:
        raise ValidationError(f"criterion: expected 'volume' or 'trace', found {criterion!r}")
    return criterion


def _check_ellipsoid(value: object, name: str) -> Ellipsoid:
    if not isinstance(value, Ellipsoid):
        raise ValidationError(f"{name}: expected an Ellipsoid, found {type(value).__name__}")
    return value


def _volume_root(lam: FloatArray, rtol: float) -> float:
    """Positive root of ``Σᵢ 1/(p + λᵢ) = n/(p(p + 1))``, i.e. of ``Σᵢ (p² − λᵢ)/(p + λᵢ) = 0``.

    The left side ``g(p) = Σᵢ p(p + 1)/(p + λᵢ) − n`` is strictly increasing, and
    ``g(√λ_min) ≤ 0 ≤ g(√λ_max)``: the root is unique and bracketed.
    """
    lo, hi = math.sqrt(float(lam.min())), math.sqrt(float(lam.max()))
    if hi - lo <= rtol * hi:
        return 0.5 * (lo + hi)

    def g(p: float) -> float:  # Σ (p² − λᵢ)/(p + λᵢ): d/dp log det of the family, times p(1+p)
        return float(np.sum((p * p - lam) / (p + lam)))

    return float(scipy.optimize.brentq(g, lo, hi, xtol=rtol * lo, rtol=4 * np.finfo(float).eps))


def minkowski_parameter(
    first: Ellipsoid, second: Ellipsoid, criterion: Criterion = "volume",
    *, rtol: float = MINKOWSKI_ROOT_RTOL,
) -> float:
    """Return the ``p`` of the chosen member of ``(1 + 1/p)Q₁ + (1 + p)Q₂``.

    Parameters
    ----------
    first, second : Ellipsoid
        ``E(c₁, Q₁)`` and ``E(c₂, Q₂)``, same dimension.
    criterion : {"volume", "trace"}
        Minimize the volume (determinant) or the trace of the bound.
    rtol : float
        Relative tolerance of the volume root, see
        :data:`~setfusion.tolerances.MINKOWSKI_ROOT_RTOL`.

    Returns
    -------
    float
        ``p > 0``.

    Notes
    -----
    Minimum trace: ``p = √(tr Q₁/tr Q₂)``. Minimum volume: root of
    ``Σᵢ 1/(p + λᵢ) = n/(p(p + 1))``, λᵢ = eig(Q₂⁻¹Q₁) (``docs/theory.md``, "Minkowski sums";
    used by the odometric maintenance of the consensus, paper section 3).
    """
    E1 = _check_ellipsoid(first, "first")
    E2 = _check_ellipsoid(second, "second")
    check_same_dim(E1.n, E2.n, "second")
    if _check_criterion(criterion) == "trace":
        return math.sqrt(float(np.trace(E1.shape)) / float(np.trace(E2.shape)))  # √(trQ₁/trQ₂)
    lam = scipy.linalg.eigh(E1.shape, E2.shape, eigvals_only=True)  # eig(Q₂⁻¹Q₁)
    return _volume_root(np.maximum(lam, np.finfo(float).tiny), rtol)


def minkowski_sum(
    first: Ellipsoid, second: Ellipsoid, *, criterion: Criterion = "volume"
) -> Ellipsoid:
    """Bound ``first ⊕ second`` by an ellipsoid (minimum-volume or minimum-trace member).

    Parameters
    ----------
    first, second : Ellipsoid
        Summands, same dimension.
    criterion : {"volume", "trace"}
        Which member of the family ``(1 + 1/p)Q₁ + (1 + p)Q₂`` to return.

    Returns
    -------
    Ellipsoid
        ``E(c₁ + c₂, (1 + 1/p)Q₁ + (1 + p)Q₂)`` with ``p`` from :func:`minkowski_parameter`.

    Notes
    -----
    ``docs/theory.md``, "Minkowski sums"; the minimum-trace member was up to 17 % larger in
    area than the minimum-volume one on random 2-D cases.
    """
    p = minkowski_parameter(first, second, criterion)
    # (1 + 1/p)Q₁ + (1 + p)Q₂, outward-rounded
    return outward_sum([first, second], np.array([1.0 + 1.0 / p, 1.0 + p]))


def outward_sum(ellipsoids: Sequence[Ellipsoid], coefs: FloatArray) -> Ellipsoid:
    """``E(Σcᵢ, Σ kᵢQᵢ)``, rounded outward so that it contains the exact family member.

    ``coefs`` are ``kᵢ = 1/βᵢ`` of a member with ``Σβᵢ = 1`` (computed in floating point).

    Notes
    -----
    The coefficients are first scaled by ``Σβᵢ·(1 + 4Ku)`` (``K`` summands, ``u = 2⁻⁵³``), so
    that they are those of a member with ``Σβᵢ ≤ 1`` (a valid, larger bound). The computed sum
    ``Q̃`` differs from the exact one by ``ε ≤ 1.01(K + 1)u·T`` in spectral norm
    (``T = Σkᵢ tr Qᵢ``, the terms being positive semi-definite), and the computed centre from
    ``Σcᵢ`` by ``d ≤ 1.01·Ku·Σᵢ‖cᵢ‖₁``. The stored shape is ``f·(Q̃ + βI)`` with
    ``β = 2.1(ε + 2.1u·T)`` (which also absorbs the final roundings) and
    ``f = (1 + d/√λ)²(1 + 8u)``, ``λ = β/2 + max(0, λ_P − ε)`` with ``λ_P`` a certified lower
    bound of ``λ_min(Q̃)`` (2-D: ``det/tr`` with the determinant rounded down; else by a
    Cholesky test): the argument of the n-D closed form (``docs/rounding.md``, "The n-D
    parallel cut", steps 5 and 6).
    """
    u = 2.0**-53
    K = len(ellipsoids)
    n = ellipsoids[0].n
    k = np.asarray(coefs, dtype=np.float64)
    k = k * (float(np.sum(1.0 / k)) * (1.0 + 4.0 * (K + 2) * u))  # Σβᵢ ≤ 1 after this
    Q = np.asarray(sum(ki * E.shape for ki, E in zip(k, ellipsoids, strict=True)))
    Q = 0.5 * (Q + Q.T)
    c = np.sum([E.center for E in ellipsoids], axis=0)
    T = float(sum(ki * np.trace(E.shape) for ki, E in zip(k, ellipsoids, strict=True))) * \
        (1.0 + (K + n + 2) * u)
    eps = 1.01 * (K + 1) * u * T
    beta = 2.1 * (eps + 2.1 * u * T)
    d = 1.01 * K * u * float(np.sum([np.abs(E.center) for E in ellipsoids])) * (1.0 + 4.0 * u)
    if n == 2:  # λ_min ≥ det/tr, det rounded down (3 roundings): no factorization needed
        q00, q01, q11 = float(Q[0, 0]), float(Q[0, 1]), float(Q[1, 1])
        det_lo = q00 * q11 - q01 * q01 - 4.0 * u * (q00 * q11 + q01 * q01)
        lam_p = max(0.0, det_lo / ((q00 + q11) * (1.0 + 4.0 * u)))
    else:
        lam_p = float(certified_lambda_min(Q[None])[0])
    lam = (0.5 * beta + max(0.0, lam_p - eps)) * (1.0 - 4.0 * u)
    f = (1.0 + d / math.sqrt(lam) * (1.0 + 4.0 * u)) ** 2 * (1.0 + 8.0 * u)
    return Ellipsoid(c, f * (Q + beta * np.eye(n)))


def _family(shapes: Sequence[Matrix], beta: FloatArray) -> Matrix:
    Q = np.asarray(sum(S / b for S, b in zip(shapes, beta, strict=True)))  # Q(β) = Σ Qᵢ/βᵢ
    return 0.5 * (Q + Q.T)


def minkowski_weights(
    shapes: Sequence[Matrix],
    criterion: Criterion = "volume",
    *,
    tol: float = MINKOWSKI_FIXED_POINT_TOL,
    max_iter: int = MINKOWSKI_MAX_ITER,
) -> FloatArray:
    """Compute the weights ``βᵢ`` (``Σβᵢ = 1``) of the bound ``Σᵢ Qᵢ/βᵢ`` of ``⊕ᵢ E(cᵢ, Qᵢ)``.

    Parameters
    ----------
    shapes : sequence of ndarray
        Shape matrices ``Qᵢ`` (symmetric positive definite, validated by the caller).
    criterion : {"volume", "trace"}
        Minimum volume (fixed point ``βᵢ ∝ √tr(Q(β)⁻¹Qᵢ)``) or minimum trace (``βᵢ ∝ √tr Qᵢ``).
    tol : float
        Stop when the weights change by less than this,
        :data:`~setfusion.tolerances.MINKOWSKI_FIXED_POINT_TOL`.
    max_iter : int
        Iteration cap, :data:`~setfusion.tolerances.MINKOWSKI_MAX_ITER`.

    Returns
    -------
    ndarray, shape (K,)
        The weights; for volume, those of the smallest volume met by the iteration.
    """
    _check_criterion(criterion)
    s = np.array([math.sqrt(float(np.trace(S))) for S in shapes])
    beta = s / s.sum()  # minimum trace: βᵢ ∝ √tr Qᵢ
    if criterion == "trace" or len(shapes) == 1:
        return beta
    best, best_logdet = beta, np.linalg.slogdet(_family(shapes, beta))[1]
    for _ in range(int(max_iter)):
        Q = _family(shapes, beta)
        r = np.array([math.sqrt(max(float(np.trace(np.linalg.solve(Q, S))), 0.0))
                      for S in shapes])  # βᵢ ∝ √tr(Q⁻¹Qᵢ)
        new = r / r.sum()
        if float(np.max(np.abs(new - beta))) < tol:
            return new  # converged: the stationary point, i.e. the global minimum
        logdet = np.linalg.slogdet(_family(shapes, new))[1]
        if logdet < best_logdet:
            best, best_logdet = new, logdet
        beta = new
    return best  # not converged within max_iter: the smallest volume met (still sound)


def minkowski_sum_many(
    ellipsoids: Sequence[Ellipsoid], criterion: Criterion = "volume"
) -> Ellipsoid:
    """Bound ``E₁ ⊕ E₂ ⊕ … ⊕ E_K`` by an ellipsoid (minimum-volume or minimum-trace member).

    Parameters
    ----------
    ellipsoids : sequence of Ellipsoid
        At least one, all of the same dimension.
    criterion : {"volume", "trace"}
        Which member of the family ``Σᵢ Qᵢ/βᵢ`` (``Σβᵢ = 1``) to return.

    Returns
    -------
    Ellipsoid
        ``E(Σcᵢ, Σ Qᵢ/βᵢ)`` with the weights of :func:`minkowski_weights`. For K = 2 this is
        :func:`minkowski_sum` (``β₁ = p/(1 + p)``); for volume and K = 2 the root is used
        directly.

    Notes
    -----
    ``docs/theory.md``, "Minkowski sums" ([Hal18] in its references, for the fixed point).
    """
    items = list(ellipsoids)
    if not items:
        raise ValidationError("ellipsoids: expected at least one Ellipsoid, found none")
    for i, E in enumerate(items):
        _check_ellipsoid(E, f"ellipsoids[{i}]")
        check_same_dim(items[0].n, E.n, f"ellipsoids[{i}]")
    _check_criterion(criterion)
    if len(items) == 1:
        return items[0]
    if len(items) == 2:
        return minkowski_sum(items[0], items[1], criterion=criterion)
    beta = minkowski_weights([E.shape for E in items], criterion)
    return outward_sum(items, 1.0 / beta)  # Σ Qᵢ/βᵢ, outward-rounded
