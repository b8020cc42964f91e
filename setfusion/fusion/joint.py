"""Normalization and screening shared by the joint fusion methods (SDP and exact 2-D).

Both methods work in the prior's normalized coordinates ``z = L⁻¹(x − c)`` (``P = LLᵀ``; the prior
is the unit ball, strip i is ``α₋ᵢ ≤ uᵢᵀz ≤ α₊ᵢ``): :func:`normalize` expresses the strips there,
:func:`screen` settles the outcomes that need no optimization (a strip that misses the prior, one
that touches it, none that cuts), :func:`chebyshev_radius` measures the region's inscribed ball,
:func:`confirm_empty` declares emptiness only once a Farkas certificate passes an exact check,
and :func:`sequential_fallback` returns the certified sequential closed form where a joint
method has nothing sound or better (a touching strip, empty interior, a solver failure).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from .._typing import FloatArray, Matrix, Vector
from ..errors import SolverError
from ..sets import Ellipsoid, Strip
from ..tolerances import (
    CUT_TOL,
)
from .closed_form import sequential_cuts
from .conic import (
    ACCEPTED_STATUSES,
    CompiledConicProblem,
    ConicSolution,
    SolverStatus,
)
from .result import Certificate, FusionResult, FusionStatus
from .rigorous import exact_region, farkas_certifies_empty

__all__ = [
    "NormalizedProblem",
    "Screening",
    "chebyshev_radius",
    "confirm_empty",
    "normalize",
    "screen",
    "sequential_fallback",
]

_CACHE_SIZE = 32  # compiled (n, M) problems kept (a fixed implementation constant)

@dataclass(frozen=True)
class NormalizedProblem:
    """The prior and the strips in the prior's normalized coordinates ``z = L⁻¹(x − c)``.

    Attributes
    ----------
    prior : Ellipsoid
        ``E(c, P)``; in ``z`` it is the unit ball.
    chol : ndarray, shape (n, n)
        ``L`` with ``P = LLᵀ``.
    normals : ndarray, shape (M, n)
        Unit normals ``uᵢ = Lᵀaᵢ/τᵢ``, ``τᵢ = √(aᵢᵀPaᵢ)``.
    alpha_lo, alpha_hi : ndarray, shape (M,)
        Raw normalized edges ``α∓ᵢ = (lo|hi − aᵢᵀc)/τᵢ`` (±inf for a half-space).
    taus : ndarray, shape (M,)
        ``τᵢ``.

    Notes
    -----
    The closed form uses the same normalized edges (``docs/rounding.md``).
    """

    prior: Ellipsoid
    chol: Matrix
    normals: FloatArray
    alpha_lo: FloatArray
    alpha_hi: FloatArray
    taus: FloatArray

    @property
    def n(self) -> int:
        """Dimension."""
        return self.prior.n

    @property
    def m(self) -> int:
        """Number of strips."""
        return int(self.normals.shape[0])

    def clipped(self, index: Sequence[int] | None = None) -> tuple[FloatArray, FloatArray]:
        """Edges clipped to the unit ball: ``max(α₋, −1)``, ``min(α₊, 1)``.

        ``docs/theory.md``, "The parallel cut with clipping".
        """
        idx = slice(None) if index is None else np.asarray(index, dtype=np.int64)
        return np.maximum(self.alpha_lo[idx], -1.0), np.minimum(self.alpha_hi[idx], 1.0)

    @property
    def volume_factor(self) -> float:
        """``det L``: volumes in ``x`` are ``det L`` times volumes in ``z``."""
        return float(np.prod(np.diag(self.chol)))


def normalize(ellipsoid: Ellipsoid, strips: Sequence[Strip]) -> NormalizedProblem:
    """Express the strips in the prior's normalized coordinates (see :class:`NormalizedProblem`)."""
    n = ellipsoid.n
    L = np.asarray(np.linalg.cholesky(ellipsoid.shape), dtype=np.float64)
    m = len(strips)
    U = np.empty((m, n))
    lo = np.empty(m)
    hi = np.empty(m)
    taus = np.empty(m)
    for i, s in enumerate(strips):
        w = L.T @ s.normal  # Lᵀa
        tau = float(np.linalg.norm(w))  # τ = √(aᵀPa)
        ac = float(s.normal @ ellipsoid.center)
        U[i] = w / tau  # u = Lᵀa/τ
        lo[i] = (s.lo - ac) / tau  # α₋ = (lo − aᵀc)/τ
        hi[i] = (s.hi - ac) / tau  # α₊ = (hi − aᵀc)/τ
        taus[i] = tau
    return NormalizedProblem(ellipsoid, L, U, lo, hi, taus)


@dataclass(frozen=True)
class Screening:
    """Outcome of the per-strip screening that precedes every joint method.

    Attributes
    ----------
    constraint_status : tuple of FusionStatus
        Per strip against the prior: ``EMPTY`` (misses it), ``TANGENT`` (touches it in one
        point), ``UNCHANGED`` (contains it), ``REDUCED`` (cuts it).
    active : tuple of int
        Indices of the strips that cut the prior.
    final : FusionResult or None
        Set when screening alone decides the outcome (empty, tangent, or no strip cuts).
    """

    constraint_status: tuple[FusionStatus, ...]
    active: tuple[int, ...]
    final: FusionResult | None


def screen(
    norm: NormalizedProblem, strips: Sequence[Strip], method: str, t0: float, *,
    cut_tol: float = CUT_TOL,
) -> Screening:
    """Classify each strip against the prior and settle the trivial outcomes.

    Parameters
    ----------
    norm : NormalizedProblem
        The normalized problem.
    strips : sequence of Strip
        The given strips (for the closed form of a strip that touches the prior).
    method : str
        Method name written into a final result.
    t0 : float
        ``time.perf_counter()`` at the start of the fusion (for ``solve_time``).
    cut_tol : float
        Slack on the normalized edges, see :data:`~setfusion.tolerances.CUT_TOL`.

    Returns
    -------
    Screening
        ``final`` is :func:`confirm_empty`'s result if a strip misses the prior; the
        sequential closed form with that strip first (:func:`sequential_fallback`) if a strip
        touches it; the prior (``UNCHANGED``) if no strip cuts it.

    Notes
    -----
    Strip i misses the prior iff ``α₋ᵢ > 1`` or ``α₊ᵢ < −1``, and touches it when an edge is
    within ``cut_tol`` of ±1. The edges here are plain floats, so a touching strip is settled
    by the closed form, whose edges carry an error bound and whose TANGENT ball is rounded
    outward (``docs/rounding.md``, "The joint methods: a strip that touches the prior").
    """
    status: list[FusionStatus] = []
    for i in range(norm.m):
        a_lo, a_hi = norm.alpha_lo[i], norm.alpha_hi[i]
        if a_lo > 1.0 + cut_tol or a_hi < -1.0 - cut_tol:
            status.append(FusionStatus.EMPTY)
        elif a_lo >= 1.0 - cut_tol or a_hi <= -1.0 + cut_tol:
            status.append(FusionStatus.TANGENT)
        elif a_lo <= -1.0 and a_hi >= 1.0:
            status.append(FusionStatus.UNCHANGED)
        else:
            status.append(FusionStatus.REDUCED)
    cs = tuple(status)
    active = tuple(i for i, s in enumerate(cs) if s is FusionStatus.REDUCED)
    if FusionStatus.EMPTY in cs:
        i = cs.index(FusionStatus.EMPTY)
        return Screening(cs, active, confirm_empty(
            norm.prior, strips, norm, method, t0, cs,
            f"strip {i} misses the ellipsoid (alpha- = {norm.alpha_lo[i]:.6g}, "
            f"alpha+ = {norm.alpha_hi[i]:.6g})"))
    if FusionStatus.TANGENT in cs:
        i = cs.index(FusionStatus.TANGENT)
        return Screening(cs, active, sequential_fallback(
            norm.prior, strips, method, t0, cs, f"strip {i} touches the ellipsoid", first=i))
    if not active:
        return Screening(cs, active, FusionResult(
            status=FusionStatus.UNCHANGED, ellipsoid=norm.prior, method=method,
            solve_time=time.perf_counter() - t0, constraint_status=cs,
            message="no strip cuts the ellipsoid" if norm.m else "no strips"))
    return Screening(cs, active, None)


# ----------------------------------------------------------------------------- compiled conic
@functools.lru_cache(maxsize=_CACHE_SIZE)
def _compiled_chebyshev(n: int, m: int) -> CompiledConicProblem:
    z = cp.Variable(n)
    r = cp.Variable()
    U = cp.Parameter((m, n))
    lo = cp.Parameter(m)
    hi = cp.Parameter(m)
    c_lo = U @ z >= lo + r  # uᵢᵀz − r ≥ α₋ᵢ
    c_hi = U @ z <= hi - r  # uᵢᵀz + r ≤ α₊ᵢ
    cons = [
        cp.SOC(1.0 - r, z),  # ‖z‖ ≤ 1 − r: the ball of radius r about z is in the unit ball
        c_lo,
        c_hi,
    ]
    U.value = np.tile(np.eye(n)[:1], (m, 1))
    lo.value = -0.5 * np.ones(m)
    hi.value = 0.5 * np.ones(m)
    prob = cp.Problem(cp.Maximize(r), cons)
    return CompiledConicProblem(prob, {"U": U, "lo": lo, "hi": hi}, {"z": z, "r": r},
                                {"lo": c_lo, "hi": c_hi})


def _chebyshev_solve(normals: FloatArray, lo: FloatArray, hi: FloatArray
                     ) -> tuple[ConicSolution, CompiledConicProblem]:
    m, n = normals.shape
    prob = _compiled_chebyshev(n, m)
    sol = prob.solve({"U": normals, "lo": lo, "hi": hi})
    if sol.status not in ACCEPTED_STATUSES:
        raise SolverError(f"feasibility SOCP: solver status {sol.status}", status=sol.status)
    return sol, prob


def chebyshev_radius(
    normals: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[float, Vector, SolverStatus]:
    """Largest ball inside ``unit ball ∩ {lo ≤ Uz ≤ hi}`` (unit rows ``U``): radius and centre.

    A negative radius means the region is empty (by that margin). ``lo``/``hi`` must be finite
    (clip half-spaces to ±1 first). The radius is the solver's: it decides only between
    outcomes that are each sound (emptiness is declared by :func:`confirm_empty`, which checks
    a certificate exactly).

    Returns
    -------
    r : float
        Chebyshev radius (negative: empty).
    z : ndarray
        Its centre.
    status : SolverStatus
        Solver status.

    Raises
    ------
    SolverError
        Solver failure or a status not in :data:`ACCEPTED_STATUSES`.
    """
    sol, _prob = _chebyshev_solve(normals, lo, hi)
    return float(sol.values["r"]), sol.values["z"], sol.status


def _farkas_candidates(norm: NormalizedProblem) -> list[FloatArray]:
    """Multipliers to try, per half-space ``hi₀, lo₀, hi₁, lo₁, …`` of the x-space region.

    Each single edge first (a strip that misses the prior), then the duals of the feasibility
    SOCP over all strips: its dual is ``min ‖Uᵀ(μ₊ − μ₋)‖ + μ₊ᵀα₊ − μ₋ᵀα₋`` over multipliers
    summing (with the ball's) to one, negative exactly when ``(μ₊, μ₋)`` is a Farkas
    certificate in ``z``; dividing by ``τᵢ`` expresses it in ``x``.
    """
    m = norm.m
    out: list[FloatArray] = []
    for k in range(2 * m):
        e = np.zeros(2 * m)
        e[k] = 1.0
        out.append(e)
    if m >= 2:
        lo, hi = norm.clipped()
        try:
            sol, prob = _chebyshev_solve(norm.normals, lo, hi)
        except SolverError:
            return out
        mu_lo = np.maximum(sol.z[prob.dual_offset("lo"): prob.dual_offset("lo") + m], 0.0)
        mu_hi = np.maximum(sol.z[prob.dual_offset("hi"): prob.dual_offset("hi") + m], 0.0)
        tau = norm.taus
        mu = np.empty(2 * m)
        mu[0::2] = mu_hi / tau  # aᵢᵀx ≤ hiᵢ is τᵢ·(uᵢᵀz ≤ α₊ᵢ)
        mu[1::2] = mu_lo / tau
        out.append(mu)
        # the same with negligible multipliers dropped (they only add rounding)
        out.append(np.where(mu > 1e-9 * float(mu.max(initial=0.0)), mu, 0.0))
    return out


def confirm_empty(
    ellipsoid: Ellipsoid,
    strips: Sequence[Strip],
    norm: NormalizedProblem,
    method: str,
    t0: float,
    constraint_status: tuple[FusionStatus, ...],
    message: str,
) -> FusionResult:
    """Return ``EMPTY`` only if a Farkas certificate of emptiness passes an exact check.

    Parameters
    ----------
    ellipsoid, strips : Ellipsoid, sequence of Strip
        The given problem (its doubles are read exactly).
    norm : NormalizedProblem
        The same, normalized (for finding the multipliers).
    method : str
        Method name of the result.
    t0 : float
        ``time.perf_counter()`` at the start of the fusion.
    constraint_status : tuple of FusionStatus
        Per-strip statuses of the screening.
    message : str
        Why the floating-point computation found the region empty.

    Returns
    -------
    FusionResult
        ``EMPTY`` when one of the candidate multipliers (see :func:`_farkas_candidates`)
        proves it by :func:`~setfusion.fusion.rigorous.farkas_certifies_empty`; otherwise the
        sequential closed-form bound (:func:`sequential_fallback`: in 2-D its own
        statuses are certified, see ``docs/rounding.md``), or, in n-D when that bound is
        ``EMPTY`` too, the prior (``UNCHANGED``): a sound answer that claims nothing.

    Notes
    -----
    ``docs/rounding.md``, section "The joint methods: checked certificates".
    """
    region = exact_region(ellipsoid, strips)
    if region is not None:
        for mu in _farkas_candidates(norm):
            if farkas_certifies_empty(region, mu.tolist()):
                return FusionResult(
                    status=FusionStatus.EMPTY, ellipsoid=None, method=method,
                    solve_time=time.perf_counter() - t0, constraint_status=constraint_status,
                    message=f"{message} (certified: Farkas multipliers checked in exact "
                            f"arithmetic)")
    note = f"emptiness not certified ({message})"
    seq = sequential_fallback(ellipsoid, strips, method, t0, constraint_status, note)
    if seq.status is FusionStatus.EMPTY and ellipsoid.n != 2:
        return FusionResult(status=FusionStatus.UNCHANGED, ellipsoid=ellipsoid, method=method,
                            solve_time=time.perf_counter() - t0,
                            constraint_status=constraint_status,
                            message=note + "; returned the prior")
    return seq


def sequential_fallback(
    ellipsoid: Ellipsoid,
    strips: Sequence[Strip],
    method: str,
    t0: float,
    constraint_status: tuple[FusionStatus, ...] | None,
    reason: str,
    *,
    first: int = 0,
    solver_status: str | None = None,
) -> FusionResult:
    """Return the certified sequential closed form as the joint method's result, saying why.

    Parameters
    ----------
    ellipsoid, strips : Ellipsoid, sequence of Strip
        The given problem.
    method : str
        Method name of the result.
    t0 : float
        ``time.perf_counter()`` at the start of the fusion.
    constraint_status : tuple of FusionStatus or None
        Per-strip statuses of the screening; None: those of the sequential cuts.
    reason : str
        Why the joint method returns it (the message starts with it).
    first : int
        The strip cut first: one that touches the prior, so that the closed form's certified
        TANGENT ball (or thin cap) of the prior and that strip is the starting set.
    solver_status : str, optional
        The status of a solver that failed; recorded in the result's ``certificate``.

    Returns
    -------
    FusionResult
        The :func:`~setfusion.fusion.closed_form.sequential_cuts` result, which contains
        ``ellipsoid ∩ strips`` for the given doubles and is EMPTY only if certain
        (``docs/rounding.md``, "Summary").

    Notes
    -----
    Used where the joint method has nothing sound (or nothing better) to return: a strip that
    touches the prior, a region with (numerically) empty interior, whose minimum-volume
    ellipsoid is not attained (its infimum is 0), an emptiness that no certificate confirms,
    an SDP point that is not positive definite, a solver failure (``fuse``'s
    ``on_solver_error="fallback"``). ``docs/rounding.md``, "The joint methods: a strip that
    touches the prior".
    """
    order = [first] + [j for j in range(len(strips)) if j != first]
    seq = sequential_cuts(ellipsoid, [strips[j] for j in order])
    if constraint_status is None:
        constraint_status = tuple(seq.constraint_status[order.index(j)]
                                  for j in range(len(strips)))
    cert = None if solver_status is None else Certificate(
        max_violation=0.0, volume_lower=0.0, volume_upper=seq.volume or 0.0,
        solver_status=solver_status)
    detail = f": {seq.message}" if first == 0 else f" (strip {first} first)"
    return FusionResult(status=seq.status, ellipsoid=seq.ellipsoid, method=method,
                        solve_time=time.perf_counter() - t0, certificate=cert, point=seq.point,
                        constraint_status=constraint_status, radius=seq.radius,
                        message=f"{reason}; returned the sequential closed-form bound{detail}")
