"""Minimum-volume enclosing ellipsoid (MVEE, Löwner–John) of a finite point set.

Two independent solvers:

* :func:`mvee` — the log-det program of [BV04] §8.4.1 (``docs/theory.md``, "References"):
  ``maximize log det A  s.t.  ‖A pⱼ + b‖ ≤ 1`` (the ellipsoid ``{x : ‖Ax + b‖ ≤ 1}``), solved by
  cvxpy + Clarabel. The problem is compiled once per (n, capacity) with the points as a
  :class:`cvxpy.Parameter` (padded by repeating a point), so the cutting planes of the exact
  fusion do not recompile it.
* :func:`khachiyan_mvee` — the Khachiyan / Todd–Yildirim first-order method with Wolfe–Atwood
  away steps ([TY07], [KY05]),
  used as an independent cross-check.

Both report a lower bound on the optimal volume from dual weights ``u`` (any ``u ≥ 0`` with
``Σu = 1``): ``vol(MVEE) ≥ V_n·√det(n·Σ(u))`` with ``Σ(u) = Σuⱼpⱼpⱼᵀ − c(u)c(u)ᵀ`` and
``c(u) = Σuⱼpⱼ`` (weak duality of the MVEE problem, [Tod16] ch. 2), see :func:`dual_volume_bound`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import cvxpy as cp
import numpy as np

from .._typing import ArrayLike, FloatArray
from ..errors import SolverError, ValidationError
from ..sets import Ellipsoid
from ..tolerances import MVEE_KHACHIYAN_TOL
from ..validation import check_shape
from .conic import (
    ACCEPTED_STATUSES,
    CompiledConicProblem,
    SolverStatus,
    sym_from_svec,
    sym_matrix,
)

__all__ = ["MveeResult", "dual_volume_bound", "khachiyan_mvee", "mvee"]

_CACHE_SIZE = 16  # compiled (n, capacity) problems kept
_MIN_CAPACITY = 8


@dataclass(frozen=True)
class MveeResult:
    """The minimum-volume ellipsoid of a point set, with a dual lower bound.

    Attributes
    ----------
    ellipsoid : Ellipsoid
        The computed enclosing ellipsoid (for ``khachiyan`` inflated so that it contains every
        point; for ``logdet`` the solver's point, feasible to the solver tolerance).
    weights : ndarray, shape (K,)
        Dual weights ``u`` (``u ≥ 0``, ``Σu = 1``) of the points.
    volume_lower : float
        ``V_n·√det(n·Σ(u)) ≤`` the optimal volume (valid for any weights).
    status : SolverStatus
        Solver status (``logdet``), or ``OPTIMAL`` / ``MAX_ITERATIONS`` (``khachiyan``).
    iterations : int
        Solver iterations.
    method : str
        ``"logdet"`` or ``"khachiyan"``.
    """

    ellipsoid: Ellipsoid
    weights: FloatArray
    volume_lower: float
    status: SolverStatus
    iterations: int
    method: str


def _check_points(points: ArrayLike) -> FloatArray:
    P = check_shape(points, (None, None), "points")
    K, n = P.shape
    if n < 1 or K < n + 1:
        raise ValidationError(
            f"points: expected at least n + 1 points in dimension n >= 1, found shape {P.shape}")
    return P


def _whiten(P: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Affine map ``p̃ = W⁻¹(p − μ)`` with ``WWᵀ`` the points' covariance (MVEE is equivariant)."""
    mu = P.mean(axis=0)
    C = np.cov((P - mu).T, bias=True).reshape(P.shape[1], P.shape[1])
    try:
        W = np.linalg.cholesky(C)
    except np.linalg.LinAlgError as exc:
        raise ValidationError(
            "points: expected points that span the space (affinely independent), found a "
            "degenerate set") from exc
    return np.linalg.solve(W, (P - mu).T).T, mu, W


def dual_volume_bound(points: ArrayLike, weights: ArrayLike) -> float:
    """Lower bound ``V_n·√det(n·Σ(u))`` on the volume of the MVEE of ``points``.

    Parameters
    ----------
    points : array_like, shape (K, n)
        The points.
    weights : array_like, shape (K,)
        Any nonnegative weights (normalized here to sum 1).

    Returns
    -------
    float
        The bound (0 when ``Σ(u)`` is singular).

    Notes
    -----
    Weak duality of the MVEE problem ([Tod16] ch. 2, ``docs/theory.md``, "References"): for
    every ``u`` in the simplex,
    ``ln det P* ≥ ln det(n·Σ(u))`` where ``P*`` is the optimal shape matrix.
    """
    P = _check_points(points)
    K, n = P.shape
    u = check_shape(weights, (K,), "weights")
    u = np.maximum(u, 0.0)
    total = float(u.sum())
    if total <= 0.0:
        raise ValidationError(f"weights: expected a nonzero nonnegative vector, found sum {total}")
    u = u / total
    c = u @ P  # c(u) = Σuⱼpⱼ
    S = (P * u[:, None]).T @ P - np.outer(c, c)  # Σ(u) = Σuⱼpⱼpⱼᵀ − ccᵀ
    det = float(np.linalg.det(n * S))
    unit = math.pi ** (n / 2.0) / math.gamma(n / 2.0 + 1.0)
    return unit * math.sqrt(det) if det > 0.0 else 0.0  # V_n √det(nΣ(u))


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _compiled_mvee(n: int, capacity: int) -> CompiledConicProblem:
    s = cp.Variable(n * (n + 1) // 2)  # svec of A
    b = cp.Variable(n)
    pts = cp.Parameter((n, capacity), name="points")
    A = sym_matrix(s, n)
    soc = cp.SOC(np.ones(capacity), A @ pts + cp.reshape(b, (n, 1), order="F"),
                 axis=0)  # ‖A pⱼ + b‖ ≤ 1 for every j
    prob = cp.Problem(cp.Maximize(cp.log_det(A)), [soc])  # maximize log det A
    rng = np.random.default_rng(0)
    pts.value = rng.standard_normal((n, capacity))
    return CompiledConicProblem(prob, {"points": pts}, {"s": s, "b": b}, {"soc": soc})


def mvee(points: ArrayLike) -> MveeResult:
    """Minimum-volume enclosing ellipsoid by the log-det program (cvxpy + Clarabel).

    Parameters
    ----------
    points : array_like, shape (K, n)
        At least n + 1 affinely independent points.

    Returns
    -------
    MveeResult
        Method ``"logdet"``; ``weights`` are the SOC multipliers (normalized) and
        ``volume_lower`` the dual bound they give.

    Raises
    ------
    SolverError
        Solver failure (``from`` the original) or a status not in ``ACCEPTED_STATUSES``
        (``optimal``, ``optimal_inaccurate``: the caller checks what it uses — the exact fusion
        bounds the candidate's violation by exact separation and pads it for rounding, and the
        dual bound is valid for any nonnegative weights).

    Notes
    -----
    [BV04] §8.4.1: the ellipsoid ``{x : ‖Ax + b‖ ≤ 1}`` has centre ``−A⁻¹b`` and
    shape ``A⁻²``. The points are whitened first (affine equivariance) for conditioning.
    """
    P = _check_points(points)
    K, n = P.shape
    Pw, mu, W = _whiten(P)
    capacity = max(_MIN_CAPACITY, 1 << (K - 1).bit_length())
    padded = np.concatenate([Pw, np.repeat(Pw[:1], capacity - K, axis=0)], axis=0)
    prob = _compiled_mvee(n, capacity)
    sol = prob.solve({"points": padded.T})
    if sol.status not in ACCEPTED_STATUSES:
        raise SolverError(f"MVEE: solver status {sol.status}", status=sol.status)
    A = sym_from_svec(sol.values["s"], n)
    b = sol.values["b"]
    try:
        Ainv = np.linalg.inv(A)
        np.linalg.cholesky(A)
    except np.linalg.LinAlgError as exc:
        raise SolverError("MVEE: solver returned a singular A", status=sol.status) from exc
    center_w = -Ainv @ b  # centre −A⁻¹b
    shape_w = Ainv @ Ainv  # shape A⁻²
    shape = W @ shape_w @ W.T
    E = Ellipsoid(mu + W @ center_w, 0.5 * (shape + shape.T))
    off = prob.dual_offset("soc")
    lam = sol.z[off: off + capacity * (n + 1): n + 1]  # t-components of the SOC multipliers
    u = np.maximum(lam, 0.0)
    u_pts = u[:K].copy()
    u_pts[0] += float(u[K:].sum())  # the padding repeats point 0
    if u_pts.sum() <= 0.0:
        raise SolverError("MVEE: the solver returned no usable dual weights", status=sol.status)
    u_pts /= u_pts.sum()
    return MveeResult(E, u_pts, dual_volume_bound(P, u_pts), sol.status, sol.iterations,
                      "logdet")


def khachiyan_mvee(
    points: ArrayLike, *, tol: float = MVEE_KHACHIYAN_TOL, max_iter: int = 20_000
) -> MveeResult:
    """Minimum-volume enclosing ellipsoid by Todd–Yildirim's method (Wolfe–Atwood away steps).

    Parameters
    ----------
    points : array_like, shape (K, n)
        At least n + 1 affinely independent points.
    tol : float
        Stop when ``max ωⱼ ≤ (n+1)(1+tol)`` and ``ωⱼ ≥ (n+1)(1−tol)`` on the support,
        :data:`~setfusion.tolerances.MVEE_KHACHIYAN_TOL`.
    max_iter : int
        Iteration cap (the method converges linearly, slowly when many points are nearly
        active, e.g. a dense sampling of a smooth curve; the result and its bound stay valid).

    Returns
    -------
    MveeResult
        Method ``"khachiyan"``; the ellipsoid ``E(c(u), (n + (n+1)ε₊)·Σ(u))`` contains every
        point (ε₊ the final positive-side gap); the stored doubles are checked to hold every
        point (scaled up by ``1 + 1e-9``, the points near the boundary then checked in exact
        rational arithmetic); ``volume_lower`` is the dual bound of ``u``.

    Notes
    -----
    Lifted points ``q̄ⱼ = (pⱼ, 1)``, ``Λ(u) = Σuⱼq̄ⱼq̄ⱼᵀ``, ``ωⱼ = q̄ⱼᵀΛ⁻¹q̄ⱼ``, ``d = n + 1``.
    Step on coordinate j: ``u ← (1 − β)u + βeⱼ`` with ``β = (ωⱼ − d)/(d(ωⱼ − 1))`` (exact line
    search of ``ln det Λ``), clipped at ``−uⱼ/(1 − uⱼ)`` for an away step. Kumar–Yildirim
    initialization.
    """
    P = _check_points(points)
    K, n = P.shape
    if tol <= 0.0:
        raise ValidationError(f"tol: expected a number > 0, found {tol}")
    Pw, mu, W = _whiten(P)
    d = n + 1
    Q = np.hstack([Pw, np.ones((K, 1))])  # q̄ⱼ = (pⱼ, 1)
    # Kumar–Yildirim initialization: extreme points along ±coordinate directions
    init = set()
    for k in range(n):
        init.add(int(np.argmax(Pw[:, k])))
        init.add(int(np.argmin(Pw[:, k])))
    u = np.zeros(K)
    u[list(init)] = 1.0 / len(init)
    eps_plus = math.inf
    status = SolverStatus.MAX_ITERATIONS
    it = 0
    for it in range(1, int(max_iter) + 1):  # noqa: B007 (it is reported)
        Lam = (Q * u[:, None]).T @ Q  # Λ(u) = Σuⱼq̄ⱼq̄ⱼᵀ
        omega = np.einsum("ij,ij->i", Q, np.linalg.solve(Lam, Q.T).T)  # ωⱼ = q̄ⱼᵀΛ⁻¹q̄ⱼ
        j_plus = int(np.argmax(omega))
        eps_plus = omega[j_plus] / d - 1.0
        support = u > 0.0
        j_minus = int(np.flatnonzero(support)[np.argmin(omega[support])])
        eps_minus = 1.0 - omega[j_minus] / d
        if eps_plus <= tol and eps_minus <= tol:
            status = SolverStatus.OPTIMAL
            break
        j = j_plus if eps_plus >= eps_minus else j_minus
        wj = omega[j]
        beta = (wj - d) / (d * (wj - 1.0))  # exact line search on ln det Λ
        drop = False
        if j == j_minus and eps_plus < eps_minus:
            beta_min = -u[j] / (1.0 - u[j])  # away step keeps u ≥ 0
            if beta <= beta_min:
                beta, drop = beta_min, True
        u = (1.0 - beta) * u
        u[j] += beta
        if drop:
            u[j] = 0.0  # a drop step removes the point from the support exactly
        u = np.maximum(u, 0.0)
        u /= u.sum()
    c = u @ Pw  # c(u)
    S = (Pw * u[:, None]).T @ Pw - np.outer(c, c)  # Σ(u)
    q = np.einsum("ij,ij->i", Pw - c, np.linalg.solve(S, (Pw - c).T).T)  # (p − c)ᵀΣ⁻¹(p − c)
    shape_w = max(float(q.max()), float(n)) * S  # contains every point (in exact arithmetic)
    shape = W @ shape_w @ W.T
    E = _holding_all(P, mu + W @ c, 0.5 * (shape + shape.T))
    return MveeResult(E, u, dual_volume_bound(P, u), status, it, "khachiyan")


def _exact_max_form(points: FloatArray, center: FloatArray, shape: FloatArray) -> Fraction:
    """``max (p − c)ᵀS⁻¹(p − c)`` over the points, exactly (the doubles read as rationals)."""
    n = center.shape[0]
    S = [[Fraction(float(shape[i, j])) for j in range(n)] for i in range(n)]
    c = [Fraction(float(v)) for v in center]
    # LDLᵀ of S in exact rational arithmetic (S is positive definite)
    L = [[Fraction(0)] * n for _ in range(n)]
    D = [Fraction(0)] * n
    for j in range(n):
        D[j] = S[j][j] - sum(L[j][k] * L[j][k] * D[k] for k in range(j))
        L[j][j] = Fraction(1)
        for i in range(j + 1, n):
            L[i][j] = (S[i][j] - sum(L[i][k] * L[j][k] * D[k] for k in range(j))) / D[j]
    worst = Fraction(0)
    for p in points:
        y: list[Fraction] = []
        for i in range(n):  # L y = p − c
            y.append(Fraction(float(p[i])) - c[i] - sum(L[i][k] * y[k] for k in range(i)))
        worst = max(worst, sum((y[i] * y[i] / D[i] for i in range(n)), Fraction(0)))
    return worst


def _holding_all(points: FloatArray, center: FloatArray, shape: FloatArray) -> Ellipsoid:
    """``E(center, t·shape)`` with ``t ≥ 1`` so that every point is inside, checked exactly.

    The shape was computed in floating point (whitening, the map back). It is first scaled by
    the largest quadratic form of the points evaluated in floating point times ``1 + 1e-9``;
    a point whose float form is then below ``1 − 1e-6`` is inside when the float evaluation
    errs by less than that (``100·n·u·κ < 1e-7``, else every point is checked); the others —
    the few on the boundary — are evaluated exactly in rational arithmetic, and the shape scaled
    up (rounded up, re-checked) until every one has form ≤ 1.
    """
    n = center.shape[0]
    d = points - center
    q = np.einsum("ij,ij->i", d, np.linalg.solve(shape, d.T).T)
    shape = shape * (max(1.0, float(q.max())) * (1.0 + 1e-9))
    q = q / (max(1.0, float(q.max())) * (1.0 + 1e-9))
    lam = np.linalg.eigvalsh(shape)
    kappa = float(lam[-1] / lam[0]) if lam[0] > 0.0 else math.inf
    near = points if 100.0 * n * 2.0**-53 * kappa >= 1e-7 else points[q > 1.0 - 1e-6]
    for _ in range(4):
        worst = _exact_max_form(near, center, shape)
        if worst <= 1:
            return Ellipsoid(center, shape)
        shape = shape * (float(worst) * (1.0 + 2.0**-50))  # rounded up; checked again
    raise SolverError("MVEE: the enclosing ellipsoid could not be certified to hold every point",
                      status=SolverStatus.MAX_ITERATIONS)
