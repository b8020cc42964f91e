"""Joint fusion of an ellipsoid with M strips: the S-procedure SDP (relation (6)).

The paper (section 4.2, relation (6)) fuses the prior ω̃ with M strips C′ᵢ by choosing weights αᵢ
in ``ω̃ + Σ αᵢ C′ᵢ ≤ κ + Σ αᵢ`` that minimize the area. Written as an S-procedure
([BV04] §8.4.1 in ``docs/theory.md``, "References"), every set is a quadratic
``qᵢ(x) = xᵀFᵢx + 2gᵢᵀx + hᵢ ≤ 0`` and the smallest ellipsoid ``{x : (x − c)ᵀX(x − c) ≤ 1}``
certified to contain the intersection solves

    maximize log det X   over X ≻ 0, b̃, tᵢ ≥ 0
    subject to  [[X − ΣtᵢFᵢ, b̃ − Σtᵢgᵢ, 0], [(b̃ − Σtᵢgᵢ)ᵀ, −1 − Σtᵢhᵢ, b̃ᵀ], [0, b̃, −X]] ⪯ 0,

with centre ``c = −X⁻¹b̃`` and shape ``X⁻¹``. It is exact for one strip and a relaxation for two or
more (``docs/theory.md``, "The S-procedure SDP"; the accuracy comparison,
``setfusion.comparison``, measures the gap).

Strips are first screened and clipped in the prior's normalized coordinates
``z = L⁻¹(x − c)`` (``P = LLᵀ``; the prior is the unit ball, strip i is ``α₋ᵢ ≤ uᵢᵀz ≤ α₊ᵢ``):
a strip that misses the prior means EMPTY (once certified), one that touches it TANGENT, one that
contains it is dropped, and the edges of the others are clipped to [−1, 1] (``docs/theory.md``,
"The parallel cut with clipping"; without it the relaxation is loose). Clipping also makes a
half-space a finite strip (its infinite side moves to the prior's support value, which leaves
the intersection unchanged). The SDP itself is then
posed in the coordinates ``w`` of the smallest single-strip parallel cut, a well-conditioned
frame for the optimum (the S-procedure optimum is affine-invariant, its conditioning is not).

Speed: the cvxpy problem is built once per (n, M) with :class:`cvxpy.Parameter` objects
(DPP), canonicalized once (:meth:`cvxpy.Problem.get_problem_data`), and each call evaluates the
affine map parameters → conic data with one small matrix product and calls Clarabel's Python
API directly (:class:`CompiledConicProblem`). The compiled problems are kept in a small LRU cache.

Certified statuses (every solve). The solver's point is used only after an exact check
(:mod:`setfusion.fusion.rigorous`): the candidate ``E(c⁺, P⁺)`` is inflated to
``E(c⁺, (1 + δ)P⁺)`` and returned only if the S-procedure inequality with the solver's
multipliers (slightly increased) holds for that stored ellipsoid and the given doubles in exact
rational arithmetic; δ starts from the LMI residual of the solver's point
(:func:`lmi_violation_bound`) and is increased a few times if the check fails. Clarabel's
``Solved`` (``"optimal"``) and ``AlmostSolved`` (``"optimal_inaccurate"``) points both go
through this check (the certificate records which it was); a point that fails it raises
:class:`~setfusion.errors.SolverError`, as does any other status and any solver exception
(``from`` the original). Joint emptiness is declared only when a Farkas certificate passes an
exact check (:func:`~setfusion.fusion.joint.confirm_empty`), never from the primal Chebyshev
radius alone. ``docs/rounding.md``, section "The joint methods: checked certificates".
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from .._typing import FloatArray, Matrix, Vector
from ..errors import SolverError, ValidationError
from ..sets import Ellipsoid, Strip, as_strip_list
from ..tolerances import (
    CONTAINS_TOL,
    CUT_TOL,
    EMPTY_RADIUS_TOL,
    SDP_CERT_MAX_PAD,
    SDP_CERT_PAD,
    SDP_CERT_TRIES,
    SOLVER_FEAS_TOL,
    SOLVER_GAP_TOL,
    UNCHANGED_VOLUME_RTOL,
)
from .closed_form import parallel_cut, sequential_cuts
from .conic import (
    ACCEPTED_STATUSES,
    CompiledConicProblem,
    ConicSolution,
    SolverStatus,
    sym_from_svec,
    sym_matrix,
)
from .joint import (
    NormalizedProblem,
    chebyshev_radius,
    confirm_empty,
    normalize,
    screen,
    sequential_fallback,
)
from .result import Certificate, FusionResult, FusionStatus
from .rigorous import exact_region, s_procedure_certifies

__all__ = [
    "CompiledConicProblem",
    "ConicSolution",
    "NormalizedProblem",
    "QuadraticData",
    "SdpFusion",
    "certified_inflation",
    "chebyshev_radius",
    "compiled_sdp",
    "lmi_violation_bound",
    "normalize",
    "screen",
    "sdp_fusion",
    "sdp_quadratic_data",
    "SDP_BACKENDS",
]

SDP_BACKENDS: tuple[str, ...] = ("compiled", "cvxpy", "rebuild")
"""``"compiled"``: canonicalized once, Clarabel called directly (default, fastest);
``"cvxpy"``: the same parametrized problem re-solved through :meth:`cvxpy.Problem.solve`;
``"rebuild"``: a new cvxpy problem with constant data built and solved on every call (the naive
baseline of the benchmark)."""

_CACHE_SIZE = 32  # compiled (n, M) problems kept (a fixed implementation constant)

@dataclass(frozen=True)
class QuadraticData:
    """The sets of one SDP as quadratics ``qᵢ(w) = wᵀFᵢw + 2gᵢᵀw + hᵢ ≤ 0`` (i = 0: the prior).

    Attributes
    ----------
    F0, g0, h0 : arrays
        The prior ``(w − d)ᵀF₀(w − d) ≤ 1``: ``g₀ = −F₀d``, ``h₀ = dᵀF₀d − 1``.
    U : ndarray, shape (M, n)
        Unit strip normals; strip i is ``(uᵢᵀw − loᵢ)(uᵢᵀw − hiᵢ) ≤ 0``, i.e.
        ``Fᵢ = uᵢuᵢᵀ``, ``gᵢ = −½(loᵢ + hiᵢ)uᵢ``, ``hᵢ = loᵢ·hiᵢ``.
    lo, hi : ndarray, shape (M,)
        Finite (clipped) strip edges.
    """

    F0: Matrix
    g0: Vector
    h0: float
    U: FloatArray
    lo: FloatArray
    hi: FloatArray

    def parameter_values(self) -> dict[str, FloatArray]:
        """Values of the parameters of :class:`SdpFusion`, by name."""
        m = self.U.shape[0]
        data: dict[str, FloatArray] = {
            "F0": self.F0, "g0": self.g0, "h0": np.asarray(self.h0, dtype=np.float64),
        }
        for i in range(m):
            data[f"F{i + 1}"] = np.outer(self.U[i], self.U[i])  # Fᵢ = uᵢuᵢᵀ
        data["G"] = (-0.5 * (self.lo + self.hi))[None, :] * self.U.T  # gᵢ = −½(loᵢ + hiᵢ)uᵢ
        data["h"] = self.lo * self.hi  # hᵢ = loᵢ·hiᵢ
        return data


def _sdp_problem(
    n: int, m: int, data: dict[str, cp.Parameter] | dict[str, FloatArray]
) -> tuple[cp.Problem, dict[str, cp.Variable]]:
    """Build the S-procedure problem; data (Parameters or constants) named as in QuadraticData."""
    s = cp.Variable(n * (n + 1) // 2)  # svec of X
    bt = cp.Variable(n)  # b̃
    t = cp.Variable(m + 1)  # t₀ (the prior) and tᵢ (the strips)
    X = sym_matrix(s, n)
    SF = t[0] * data["F0"]  # Σ tᵢFᵢ
    for i in range(m):
        SF = SF + t[i + 1] * data[f"F{i + 1}"]
    Sg = t[0] * data["g0"] + data["G"] @ t[1:]  # Σ tᵢgᵢ
    Sh = t[0] * data["h0"] + data["h"] @ t[1:]  # Σ tᵢhᵢ
    col = cp.reshape(bt - Sg, (n, 1), order="F")
    zero = np.zeros((n, n))
    Z = cp.bmat([
        [X - SF, col, zero],  # [X − ΣtᵢFᵢ, b̃ − Σtᵢgᵢ, 0]
        [col.T, cp.reshape(-1.0 - Sh, (1, 1), order="F"),
         cp.reshape(bt, (1, n), order="F")],  # [(b̃ − Σtᵢgᵢ)ᵀ, −1 − Σtᵢhᵢ, b̃ᵀ]
        [zero, cp.reshape(bt, (n, 1), order="F"), -X],  # [0, b̃, −X]
    ])
    cons = [0.5 * (Z + Z.T) << 0, t >= 0]  # LMI ⪯ 0, tᵢ ≥ 0
    prob = cp.Problem(cp.Maximize(cp.log_det(X)), cons)  # maximize log det X
    return prob, {"s": s, "bt": bt, "t": t}


def lmi_violation_bound(
    X: Matrix, bt: Vector, t: FloatArray, quad: QuadraticData, radius_sq: float
) -> float:
    """Rigorous bound on ``max over the region of (w − c)ᵀX(w − c) − 1`` from the LMI residual.

    Parameters
    ----------
    X, bt, t : arrays
        The SDP's returned point (t = (t₀, t₁, …, t_M)); t is clipped to ≥ 0 here.
    quad : QuadraticData
        The data of the SDP.
    radius_sq : float
        A bound on ``‖w‖²`` over the region.

    Returns
    -------
    float
        ``ε·(radius_sq + 1 + ‖c‖²)`` with ``ε = max(0, λ_max(Z))`` and ``c = −X⁻¹b̃``.

    Notes
    -----
    For ``v = (w, 1, X⁻¹b̃)``, ``vᵀZv = (w − c)ᵀX(w − c) − 1 − Σtᵢqᵢ(w) ≤ ε‖v‖²``; on the
    region every ``qᵢ(w) ≤ 0`` and ``tᵢ ≥ 0``, hence
    ``(w − c)ᵀX(w − c) ≤ 1 + ε(‖w‖² + 1 + ‖c‖²)``.
    """
    n = X.shape[0]
    tp = np.maximum(t, 0.0)
    U, lo, hi = quad.U, quad.lo, quad.hi
    SF = tp[0] * quad.F0 + np.einsum("i,ij,ik->jk", tp[1:], U, U)  # ΣtᵢFᵢ
    Sg = tp[0] * quad.g0 + U.T @ (tp[1:] * (-0.5) * (lo + hi))  # Σtᵢgᵢ
    Sh = tp[0] * quad.h0 + float(tp[1:] @ (lo * hi))  # Σtᵢhᵢ
    Z = np.zeros((2 * n + 1, 2 * n + 1))
    Z[:n, :n] = X - SF
    Z[:n, n] = bt - Sg
    Z[n, :n] = bt - Sg
    Z[n, n] = -1.0 - Sh
    Z[n, n + 1:] = bt
    Z[n + 1:, n] = bt
    Z[n + 1:, n + 1:] = -X
    eps = max(0.0, float(np.linalg.eigvalsh(0.5 * (Z + Z.T))[-1]))
    c = -np.linalg.solve(X, bt)
    return eps * (radius_sq + 1.0 + float(c @ c))


class SdpFusion:
    """The S-procedure SDP for dimension ``n`` and ``m`` (clipped, cutting) strips, built once.

    Parameters
    ----------
    n : int
        Dimension (≥ 1).
    m : int
        Number of strips (≥ 1).

    Notes
    -----
    Paper: relation (6) with one weight αᵢ per strip; [BV04] §8.4.1. The problem is
    parametrized by the quadratic data of :class:`QuadraticData` (``F₀, g₀, h₀, Fᵢ = uᵢuᵢᵀ,
    G = [g₁ … g_M], h``): each parameter multiplies a variable only linearly, so the problem is
    DPP, and it is compiled once with :class:`CompiledConicProblem`. Use :func:`compiled_sdp`
    to get the cached instance.
    """

    def __init__(self, n: int, m: int) -> None:
        if int(n) < 1 or int(m) < 1:
            raise ValidationError(f"n, m: expected integers >= 1, found n={n}, m={m}")
        self.n, self.m = int(n), int(m)
        init = QuadraticData(np.eye(n), np.zeros(n), -1.0, np.tile(np.eye(n)[:1], (m, 1)),
                             -0.5 * np.ones(m), 0.5 * np.ones(m)).parameter_values()
        self._params: dict[str, cp.Parameter] = {}
        for name, value in init.items():
            p = cp.Parameter(np.shape(value), name=name)
            p.value = value
            self._params[name] = p
        self._problem, self._vars = _sdp_problem(n, m, self._params)
        self._compiled = CompiledConicProblem(self._problem, self._params, self._vars)

    def solve_quadratic(
        self, quad: QuadraticData, *, backend: str = "compiled"
    ) -> tuple[Matrix, Vector, FloatArray, SolverStatus]:
        """Solve the SDP for the given data; return ``(X, b̃, t, status)``.

        Raises
        ------
        SolverError
            Solver failure (``from`` the original) or a status not in
            :data:`ACCEPTED_STATUSES`.
        """
        data = quad.parameter_values()
        n = self.n
        if backend == "compiled":
            sol = self._compiled.solve(data)
            status, values = sol.status, sol.values
        elif backend in ("cvxpy", "rebuild"):
            if backend == "cvxpy":
                prob, variables = self._problem, self._vars
                for name, p in self._params.items():
                    p.value = data[name]
            else:  # the naive baseline: a new problem with constant data
                prob, variables = _sdp_problem(n, self.m, data)
            try:
                prob.solve(solver=cp.CLARABEL, tol_feas=SOLVER_FEAS_TOL,
                           tol_gap_abs=SOLVER_GAP_TOL, tol_gap_rel=SOLVER_GAP_TOL)
            except cp.error.SolverError as exc:
                raise SolverError(f"SDP fusion: cvxpy/Clarabel failed: {exc}",
                                  status=SolverStatus.SOLVER_ERROR) from exc
            status = SolverStatus.from_name(str(prob.status))
            values = {k: np.asarray(v.value, dtype=np.float64) for k, v in variables.items()}
        else:
            raise ValidationError(f"backend: expected one of {SDP_BACKENDS}, found {backend!r}")
        if status not in ACCEPTED_STATUSES:
            raise SolverError(f"SDP fusion: solver status {status}", status=status)
        X = sym_from_svec(values["s"], n)
        return X, values["bt"], values["t"], status


@functools.lru_cache(maxsize=_CACHE_SIZE)
def compiled_sdp(n: int, m: int) -> SdpFusion:
    """Return the cached :class:`SdpFusion` for dimension ``n`` and ``m`` strips (LRU)."""
    return SdpFusion(n, m)


def _preconditioner(ellipsoid: Ellipsoid, strips: Sequence[Strip]) -> tuple[Ellipsoid, float]:
    """Return the smallest single-strip parallel cut (an outer bound of the region), its volume.

    For several strips the sequential cuts are tried too: when the region is much smaller than
    every single cut (a thin wedge at the prior's boundary), their smaller ellipse gives the
    SDP a far better conditioned frame. The returned volume is the single cuts' best (for one
    strip it is the exact optimum, used as the lower bound of the certificate).
    """
    best, best_vol = ellipsoid, ellipsoid.volume
    for s in strips:
        r = parallel_cut(ellipsoid, s)
        if r.ellipsoid is not None and r.ellipsoid.volume < best_vol:
            best, best_vol = r.ellipsoid, r.ellipsoid.volume
    frame = best
    if len(strips) > 1:
        seq = sequential_cuts(ellipsoid, strips)
        if seq.ellipsoid is not None and seq.ellipsoid.volume < best_vol:
            frame = seq.ellipsoid
    return frame, best_vol


def sdp_quadratic_data(
    norm: NormalizedProblem, index: Sequence[int], reference: Ellipsoid
) -> tuple[QuadraticData, Matrix, Vector]:
    """Return the SDP data in the coordinates ``w = L_r⁻¹(x − c_r)`` of a reference ellipsoid.

    Returns the data, ``L_r`` and ``c_r``. Strip edges are clipped to the prior first
    (``docs/theory.md``, "The parallel cut with clipping"), which also makes half-spaces finite.
    """
    prior = norm.prior
    Lr = np.asarray(np.linalg.cholesky(reference.shape), dtype=np.float64)
    cr = reference.center
    F0 = Lr.T @ prior.information @ Lr  # F₀ = L_rᵀP⁻¹L_r
    d = np.linalg.solve(Lr, prior.center - cr)  # prior centre in w
    g0 = -F0 @ d  # g₀ = −F₀d
    h0 = float(d @ F0 @ d) - 1.0  # h₀ = dᵀF₀d − 1
    lo_z, hi_z = norm.clipped(index)
    m = len(index)
    U = np.empty((m, prior.n))
    lo = np.empty(m)
    hi = np.empty(m)
    for k, i in enumerate(index):
        # in z = L⁻¹(x − c) strip i is lo_z ≤ uᵢᵀz ≤ hi_z, and z = L⁻¹(c_r − c + L_r w)
        v = np.linalg.solve(norm.chol, Lr).T @ norm.normals[i]  # (L⁻¹L_r)ᵀuᵢ
        off = float(norm.normals[i] @ np.linalg.solve(norm.chol, cr - prior.center))
        nv = float(np.linalg.norm(v))
        U[k] = v / nv
        lo[k] = (lo_z[k] - off) / nv
        hi[k] = (hi_z[k] - off) / nv
    return QuadraticData(F0, g0, h0, U, lo, hi), Lr, cr


def sdp_fusion(
    ellipsoid: Ellipsoid,
    strips: Strip | Sequence[Strip],
    *,
    backend: str = "compiled",
    cut_tol: float = CUT_TOL,
    empty_tol: float = EMPTY_RADIUS_TOL,
    unchanged_rtol: float = UNCHANGED_VOLUME_RTOL,
) -> FusionResult:
    """Fuse an ellipsoid with strips jointly by the S-procedure SDP (relation (6)).

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior ``E(c, P)``, any dimension n ≥ 1.
    strips : Strip or sequence of Strip
        Constraints (half-spaces allowed).
    backend : str
        One of :data:`SDP_BACKENDS` (the default is the fast compiled path).
    cut_tol : float
        Slack on normalized edges, :data:`~setfusion.tolerances.CUT_TOL`.
    empty_tol : float
        The region is empty when its Chebyshev radius (normalized units) is below
        ``−empty_tol``, :data:`~setfusion.tolerances.EMPTY_RADIUS_TOL`.
    unchanged_rtol : float
        The result is the prior (``UNCHANGED``) when the SDP's volume is not below the prior's
        by this relative margin, :data:`~setfusion.tolerances.UNCHANGED_VOLUME_RTOL`.

    Returns
    -------
    FusionResult
        Method ``"sdp"``. The ``certificate`` holds the solver status; ``max_violation``, a
        rigorous bound on the violation of the solver's candidate (from the LMI residual, see
        :func:`lmi_violation_bound`; the returned ellipsoid is the candidate inflated by
        ``√(1 + max_violation)``, so it contains the region); ``volume_upper``, the returned
        volume; ``volume_lower``: for one cutting strip the closed-form (exact, [Tod82])
        minimum volume, for several the volume of the largest ball inside the region (valid,
        weak).

    Raises
    ------
    SolverError
        The conic solver failed or returned an unaccepted status, or its point could not be
        certified (``fuse`` returns the sequential closed form instead, by default).

    Notes
    -----
    Paper §4.2 relation (6) (one weight per strip); ``docs/theory.md``, "The S-procedure SDP".
    A strip that misses the prior gives ``EMPTY`` at once; for several strips that each meet
    it, a small SOCP (:func:`chebyshev_radius`) screens for joint emptiness before the SDP is
    solved. Either ``EMPTY`` is returned only with a Farkas certificate checked in exact
    arithmetic (:func:`~setfusion.fusion.joint.confirm_empty`); a non-empty result is the
    certified inflation of the solver's point (:func:`certified_inflation`). The SDP is
    posed in the coordinates of the smallest single-strip parallel cut (affine invariance: the
    optimum does not depend on the coordinates, but the conditioning does; in the prior's own
    coordinates thin strips in 5-D lose ~1e-6 of relative accuracy, here ~1e-10). That cut
    contains the region, so ``‖w‖² ≤ 1`` there (used by the violation bound).
    """
    t0 = time.perf_counter()
    items = as_strip_list(ellipsoid, strips)
    norm = normalize(ellipsoid, items)
    scr = screen(norm, items, "sdp", t0, cut_tol=cut_tol)
    if scr.final is not None:
        return scr.final
    idx = list(scr.active)
    lo_z, hi_z = norm.clipped(idx)
    n, m = norm.n, len(idx)
    # inscribed-ball radius (normalized units): a witness of non-emptiness and a volume bound
    if m == 1 or (np.all(lo_z < 0.0) and np.all(hi_z > 0.0)):
        radius = float(min(1.0, np.min(-lo_z), np.min(hi_z)))  # ball about z = 0
        if m == 1:
            radius = 0.5 * float(hi_z[0] - lo_z[0])
        radius_status = SolverStatus.OPTIMAL
    else:
        radius, _zc, radius_status = chebyshev_radius(norm.normals[idx], lo_z, hi_z)
        if radius < -empty_tol:
            return confirm_empty(ellipsoid, items, norm, "sdp", t0, scr.constraint_status,
                                 f"strips {idx} have no common point in the ellipsoid "
                                 f"(Chebyshev radius {radius:.3g})")
        if radius <= empty_tol:
            return sequential_fallback(ellipsoid, items, "sdp", t0, scr.constraint_status,
                                       f"the region has (numerically) empty interior "
                                       f"(inscribed radius {radius:.3g} in normalized units)")
    active = [items[i] for i in idx]
    reference, ref_vol = _preconditioner(ellipsoid, active)
    quad, Lr, cr = sdp_quadratic_data(norm, idx, reference)
    X, bt, t, status = compiled_sdp(n, m).solve_quadratic(quad, backend=backend)
    try:
        np.linalg.cholesky(X)
    except np.linalg.LinAlgError as exc:
        raise SolverError("SDP fusion: returned X is not positive definite",
                          status=status) from exc
    viol = lmi_violation_bound(X, bt, t, quad, 1.0 + CONTAINS_TOL)
    c_w = -np.linalg.solve(X, bt)  # centre −X⁻¹b̃
    P_w = np.linalg.inv(X)  # shape X⁻¹
    P_x = Lr @ P_w @ Lr.T
    try:
        candidate = Ellipsoid(cr + Lr @ c_w, 0.5 * (P_x + P_x.T))
    except ValidationError:  # an ellipse thinner than float64 resolves (eigenvalue ratio)
        return sequential_fallback(ellipsoid, items, "sdp", t0, scr.constraint_status,
                                   "the SDP's ellipse is not positive definite to working "
                                   "precision (a region too thin)")
    fused, pad = certified_inflation(ellipsoid, active, candidate, t, quad, Lr, viol)
    if fused is None:
        raise SolverError(
            f"SDP fusion: the solver's point (status {status}) could not be certified to "
            f"contain the region in exact arithmetic (LMI residual bound {viol:.3g})",
            status=status)
    note = "" if status is SolverStatus.OPTIMAL else (
        f"solver status {status}: accepted after the exact containment check")
    prior_vol = ellipsoid.volume
    vol = fused.volume
    if m == 1:
        lower = min(ref_vol, vol)
    elif radius_status is SolverStatus.OPTIMAL:
        lower = max(radius, 0.0) ** n * prior_vol
    else:
        lower = 0.0  # an inaccurate inscribed radius is no certain bound
    if vol >= prior_vol * (1.0 - unchanged_rtol):
        cert = Certificate(max_violation=0.0, volume_lower=min(lower, prior_vol),
                           volume_upper=prior_vol, solver_status=status)
        return FusionResult(status=FusionStatus.UNCHANGED, ellipsoid=ellipsoid, method="sdp",
                            solve_time=time.perf_counter() - t0, certificate=cert,
                            constraint_status=scr.constraint_status,
                            message="the SDP does not reduce the ellipsoid"
                                    + (f"; {note}" if note else ""))
    cert = Certificate(max_violation=pad, volume_lower=lower, volume_upper=vol,
                       solver_status=status)
    return FusionResult(status=FusionStatus.REDUCED, ellipsoid=fused, method="sdp",
                        solve_time=time.perf_counter() - t0, certificate=cert,
                        constraint_status=scr.constraint_status, message=note)


def certified_inflation(
    prior: Ellipsoid,
    strips: Sequence[Strip],
    candidate: Ellipsoid,
    t: FloatArray,
    quad: QuadraticData,
    Lr: Matrix,
    violation: float,
    *,
    tries: int = SDP_CERT_TRIES,
) -> tuple[Ellipsoid | None, float]:
    """Inflate the SDP's candidate until an exact S-procedure check proves containment.

    Parameters
    ----------
    prior, strips : Ellipsoid, sequence of Strip
        The given problem (the strips that cut the prior).
    candidate : Ellipsoid
        The solver's ellipsoid ``E(c⁺, P⁺)`` in ``x``.
    t : ndarray, shape (M + 1,)
        The solver's multipliers in the SDP's coordinates ``w = L_r⁻¹(x − c_r)``.
    quad : QuadraticData
        The SDP's data (for the strips' half-widths in ``w``).
    Lr : ndarray
        ``L_r`` of those coordinates.
    violation : float
        :func:`lmi_violation_bound` of the candidate (the first inflation tried exceeds it).
    tries : int
        Attempts, each with a 16 times larger inflation, :data:`SDP_CERT_TRIES`, while the
        inflation stays below :data:`SDP_CERT_MAX_PAD`.

    Returns
    -------
    ellipsoid : Ellipsoid or None
        ``E(c⁺, fl((1 + δ)P⁺))``, certified to contain ``prior ∩ strips``; None if no attempt
        passed (a solver fault: the caller raises ``SolverError``).
    delta : float
        The inflation δ used.

    Notes
    -----
    In ``w``, with multipliers ``tⱼ + η`` and the form divided by ``1 + δ``, the S-procedure
    matrix becomes ``(M₀ − δe eᵀ − ηΣⱼMⱼ)/(1 + δ)``; the added part is negative definite when
    ``δ > η(1 + Σᵢwᵢ²)`` (``wᵢ`` the strips' half-widths in ``w``: ``−qⱼ ≤`` 1 resp. ``wᵢ²``),
    which absorbs the solver's residual ``M₀`` and the rounding of the map to ``x``. The
    multipliers in ``x`` are ``τ₀ = (t₀ + η)/(1 + δ)`` and ``τᵢ = (tᵢ + η)/(κᵢ²(1 + δ))`` with
    ``κᵢ = ‖L_rᵀaᵢ‖`` (strip i's quadratic in ``w`` is ``lᵢ(x)/κᵢ²``). The decision is the exact
    check :func:`~setfusion.fusion.rigorous.s_procedure_certifies` of the stored ellipsoid.
    """
    region = exact_region(prior, strips)
    if region is None:
        return None, math.inf
    tp = np.maximum(np.asarray(t, dtype=np.float64), 0.0)
    half_sq = float(np.sum((0.5 * (quad.hi - quad.lo)) ** 2))  # Σᵢwᵢ²
    kappa_sq = np.array([float(np.sum((Lr.T @ s.normal) ** 2)) for s in strips])  # κᵢ²
    delta = 2.0 * max(violation, 0.0) + SDP_CERT_PAD
    for _ in range(int(tries)):
        if delta > SDP_CERT_MAX_PAD:
            break
        eta = delta / (2.0 * (1.0 + half_sq))  # δ = 2η(1 + Σwᵢ²)
        shape = (1.0 + delta) * candidate.shape
        shape = 0.5 * (shape + shape.T)
        tau0 = (tp[0] + eta) / (1.0 + delta)
        tau = (tp[1:] + eta) / (kappa_sq * (1.0 + delta))
        if s_procedure_certifies(region, candidate.center, shape, tau0, tau.tolist()):
            return Ellipsoid(candidate.center, shape), delta
        delta *= 16.0
    return None, delta
