"""Continuous refinement of a grid path with CasADi + IPOPT.

The graph path is a chain of grid moves (headings in steps of ~22.5°, corners at cell
centres). Refinement moves its interior points continuously (start and goal fixed) to
minimize the same objective as the graph search,

    J = Σᵢ Lᵢ · (1 + λ · (f(pᵢ) + f(pᵢ₊₁)) / 2),   Lᵢ = ‖pᵢ₊₁ − pᵢ‖,

with f a cubic B-spline interpolant (``casadi.interpolant``) of the min-over-θ field (cells
in collision given the field's largest value), subject to clearance constraints
``c(p) ≥ r + margin`` at every vertex and at interior sample points of every segment
(c: B-spline interpolant of the clearance map), and ``Lᵢ ≤ max_segment``.

The result is accepted only if (a) IPOPT reports success, (b) the robot disk swept along every
segment is free (exact check, ``setfusion.world.collision`` through the checker) and (c) its
objective, evaluated by :func:`planning.graph.path_objective` exactly as for the graph path,
is no larger. Otherwise the graph path is kept and the reason is reported.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from setfusion._typing import ArrayLike, FloatArray
from setfusion.errors import SolverError, ValidationError
from setfusion.validation import check_finite_scalar, check_positive, check_shape

from .graph import CollisionChecker, GridField2D, path_objective
from .waypoints import resample_path

IPOPT_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT return statuses treated as a solved problem."""

LENGTH_SMOOTHING: float = 1e-6
"""ε in the smooth segment length √(‖Δp‖² + ε²) (in), so the objective is differentiable at
coincident points."""


@dataclass(frozen=True)
class RefineConfig:
    """Parameters of the refinement.

    Attributes
    ----------
    spacing : float, optional
        Vertex spacing of the optimized polyline (in); default the grid step.
    max_segment_factor : float
        Upper bound on each segment, as a multiple of ``spacing``.
    margin : float, optional
        Clearance margin beyond the robot radius (in) demanded at the clearance samples.
        Default a quarter of the grid step (the interpolated clearance is accurate to a small
        fraction of the step away from obstacles, and a segment whose samples have clearance
        c dips below c by only about ℓ²/(8c) between samples ℓ apart past a convex corner).
        The exact check decides; if it fails the solve is repeated with the margin doubled,
        up to ``max_retries`` times.
    clearance_samples : int
        Clearance is constrained at every vertex and at this many evenly spaced interior
        points of every segment.
    max_retries : int
        Re-solves with a doubled margin after a failed exact collision check.
    max_iter : int
        IPOPT iteration limit.
    tol : float
        IPOPT convergence tolerance.
    acceptable_tol : float
        IPOPT's "acceptable" tolerance (10 consecutive acceptable iterates end the solve with
        ``Solved_To_Acceptable_Level``, which counts as solved).
    """

    spacing: float | None = None
    max_segment_factor: float = 1.5
    margin: float | None = None
    clearance_samples: int = 3
    max_retries: int = 3
    max_iter: int = 500
    tol: float = 1e-7
    acceptable_tol: float = 1e-5

    def __post_init__(self) -> None:
        if self.spacing is not None:
            check_positive(self.spacing, "spacing")
        check_positive(self.max_segment_factor, "max_segment_factor")
        if self.max_segment_factor < 1.0:
            raise ValidationError(
                f"max_segment_factor: expected a number >= 1, found {self.max_segment_factor}")
        if self.margin is not None:
            check_positive(self.margin, "margin", strict=False)
        if int(self.clearance_samples) < 1:
            raise ValidationError(
                f"clearance_samples: expected an integer >= 1, found {self.clearance_samples}")
        if int(self.max_retries) < 0:
            raise ValidationError(
                f"max_retries: expected an integer >= 0, found {self.max_retries}")
        if int(self.max_iter) < 1:
            raise ValidationError(f"max_iter: expected an integer >= 1, found {self.max_iter}")
        check_positive(self.tol, "tol")
        check_positive(self.acceptable_tol, "acceptable_tol")


@dataclass(frozen=True)
class RefinementResult:
    """Outcome of :func:`refine_path`.

    Attributes
    ----------
    path : ndarray, shape (m, 2)
        The refined polyline if accepted, else the input (graph) path.
    candidate : ndarray, shape (k, 2)
        IPOPT's polyline (whether accepted or not; the initial guess if the solve failed).
    objective_before, objective_after : float
        J of the input path and of the candidate, by :func:`planning.graph.path_objective`.
    length_before, length_after : float
        Their lengths (in).
    accepted : bool
        Whether :attr:`path` is the candidate.
    reason : str
        Why it was accepted or rejected.
    solver_status : str
        IPOPT's return status.
    iterations : int
        IPOPT iterations.
    time : float
        Wall time (s).
    """

    path: FloatArray
    candidate: FloatArray
    objective_before: float
    objective_after: float
    length_before: float
    length_after: float
    accepted: bool
    reason: str
    solver_status: str
    iterations: int
    time: float


def _interpolant(name: str, grid: GridField2D) -> ca.Function:
    """Cubic B-spline interpolant of a :class:`GridField2D` (undefined cells filled)."""
    values = grid.filled
    return ca.interpolant(name, "bspline", [grid.xs.tolist(), grid.ys.tolist()],
                          values.ravel(order="F").tolist())  # CasADi: first axis fastest


def refine_path(
    path: ArrayLike,
    field: GridField2D,
    clearance: GridField2D,
    lam: float,
    checker: CollisionChecker,
    *,
    config: RefineConfig | None = None,
) -> RefinementResult:
    """Refine a collision-free polyline by IPOPT (start and goal fixed).

    Parameters
    ----------
    path : array_like, shape (m, 2)
        The graph path.
    field : GridField2D
        The min-over-θ field f.
    clearance : GridField2D
        The clearance map of the same grid.
    lam : float
        λ ≥ 0 of ``J = length + λ ∫ f ds``.
    checker : CollisionChecker
        Exact collision model (radius = robot radius) for the acceptance check.
    config : RefineConfig, optional
        Parameters.

    Returns
    -------
    RefinementResult

    Raises
    ------
    SolverError
        If CasADi/IPOPT raises (re-raised from the original exception). A non-success
        status is not an exception: the graph path is kept and the status reported.

    Notes
    -----
    Takeda & Latombe's criterion (paper section 1): minimize the sum of the field along the
    path, here its length-weighted line integral, traded against length by λ.
    """
    t0 = time.perf_counter()
    cfg = RefineConfig() if config is None else config
    p0 = check_shape(path, (None, 2), "path")
    lam = check_finite_scalar(lam, "lam")
    if lam < 0:
        raise ValidationError(f"lam: expected a number >= 0, found {lam}")
    h = float(min(field.xs[1] - field.xs[0], field.ys[1] - field.ys[0]))
    spacing = h if cfg.spacing is None else float(cfg.spacing)
    max_seg = cfg.max_segment_factor * spacing
    margin = 0.25 * h if cfg.margin is None else float(cfg.margin)
    J0, L0, _ = path_objective(p0, field, lam)

    init, _ = resample_path(p0, spacing)
    n = init.shape[0]
    if n <= 2:
        return RefinementResult(p0, p0, J0, J0, L0, L0, False, "no interior points to move",
                                "not_run", 0, time.perf_counter() - t0)
    F = _interpolant("f", field)
    C = _interpolant("c", clearance)
    z = ca.MX.sym("z", 2, n - 2)
    P = ca.horzcat(ca.DM(init[0]), z, ca.DM(init[-1]))  # 2 × n: p₀ … pₙ₋₁
    D = P[:, 1:] - P[:, :-1]
    L = ca.sqrt(ca.sum1(D * D) + LENGTH_SMOOTHING**2)  # Lᵢ = ‖pᵢ₊₁ − pᵢ‖
    fv = F.map(n)(P)  # f(pᵢ)
    J = ca.sum2(L * (1.0 + lam * 0.5 * (fv[:, :-1] + fv[:, 1:])))  # Σ Lᵢ(1 + λ(fᵢ + fᵢ₊₁)/2)
    k = int(cfg.clearance_samples)
    samples = [ca.vec(C.map(n - 2)(z))]  # c(pᵢ), interior vertices
    for t in np.arange(1, k + 1) / (k + 1):
        samples.append(ca.vec(C.map(n - 1)(P[:, :-1] + t * D)))  # c(pᵢ + t(pᵢ₊₁ − pᵢ))
    n_clear = (n - 2) + k * (n - 1)
    g = ca.vertcat(*samples, ca.vec(L))
    ubg = np.concatenate([np.full(n_clear, np.inf), np.full(n - 1, max_seg)])
    lo = np.array([field.xs[0], field.ys[0]])
    hi = np.array([field.xs[-1], field.ys[-1]])
    nlp = {"x": ca.vec(z), "f": J, "g": g}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": int(cfg.max_iter), "ipopt.tol": float(cfg.tol),
            "ipopt.acceptable_tol": float(cfg.acceptable_tol), "ipopt.acceptable_iter": 10}
    try:
        solver = ca.nlpsol("s", "ipopt", nlp, opts)  # type: ignore[arg-type]
    except RuntimeError as exc:
        raise SolverError(f"refine_path: building the NLP failed: {exc}",
                          status="exception") from exc
    x0 = init[1:-1].T.ravel(order="F")  # (x₁, y₁, x₂, y₂, …), the layout of vec(z)
    notes: list[str] = []
    status, iters, cand, J1, L1 = "not_run", 0, init, math.inf, math.inf
    for attempt in range(int(cfg.max_retries) + 1):
        r_need = float(checker.radius) + margin
        lbg = np.concatenate([np.full(n_clear, r_need), np.zeros(n - 1)])
        try:
            sol = solver(x0=x0, lbg=lbg, ubg=ubg,
                         lbx=np.tile(lo, n - 2), ubx=np.tile(hi, n - 2))
        except RuntimeError as exc:
            raise SolverError(f"refine_path: IPOPT failed: {exc}", status="exception") from exc
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        iters += int(stats.get("iter_count", 0))
        zs = np.asarray(sol["x"], dtype=np.float64).reshape(n - 2, 2)  # rows (xᵢ, yᵢ)
        cand = np.vstack([init[0], zs, init[-1]])
        J1, L1, _ = path_objective(cand, field, lam)
        if status not in IPOPT_SUCCESS:
            break
        free = np.asarray(checker.segments_free(cand[:-1], cand[1:]), dtype=bool)
        if free.all():
            break
        j = int(np.argmin(free))
        notes.append(f"attempt {attempt}: margin {margin:.3g} in, segment {j} collides")
        margin *= 2.0
    else:
        status = "collision"

    def result(accepted: bool, reason: str) -> RefinementResult:
        return RefinementResult(cand if accepted else p0, cand, J0, J1, L0, L1, accepted, reason,
                                status, iters, time.perf_counter() - t0)

    if status == "collision":
        return result(False, "refined path collides (exact swept-disk check) after "
                             f"{len(notes)} attempts ({'; '.join(notes)}); graph path kept")
    if status not in IPOPT_SUCCESS:
        extra = f" (after {'; '.join(notes)})" if notes else ""
        return result(False, f"IPOPT did not converge (status {status}){extra}; graph path kept")
    if not (J1 <= J0) or not math.isfinite(J1):
        return result(False, f"refined objective {J1:.6g} > graph objective {J0:.6g}; "
                             f"graph path kept")
    extra = f" (after {'; '.join(notes)})" if notes else ""
    return result(True, f"accepted: objective {J0:.6g} → {J1:.6g}, collision-free, margin "
                        f"{margin:.3g} in{extra}")
