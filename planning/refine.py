"""Continuous refinement of a grid path with CasADi + IPOPT.

The graph path is a chain of grid moves (headings in steps of ~22.5°, corners at cell
centres). Refinement moves the vertices of that very polyline continuously (start and goal
fixed) to minimize the graph search's objective,

    J = Σᵢ Lᵢ · (1 + λ · f̄ᵢ),   Lᵢ = ‖pᵢ₊₁ − pᵢ‖,

f̄ᵢ the trapezoid mean of f along segment i (f: a cubic B-spline interpolant, ``casadi.
interpolant``, of the min-over-θ field; cells in collision take the field's largest value),
subject to the robot disk of the planner's radius R swept along every segment being free.

Formulation
-----------
*Variables.* The vertices of the graph path itself (its corners; straight runs split into
pieces of at most ``spacing``), as offsets from their graph positions in units of the grid
step, ``pᵢ = p⁰ᵢ + h·uᵢ``, boxed by ``‖uᵢ‖∞ ≤ δ/h`` (a trust region of radius δ). The graph
path is feasible, so the initial point ``u = 0`` is feasible.

*Clearance, exactly.* A segment's swept disk misses the obstacles iff the segment is at
distance ≥ R from every obstacle and boundary edge. For two segments that do not cross, that
distance is the least of the four end-point-to-segment distances, so the constraints are

    d²(pᵢ, e) ≥ R²              for every vertex and every nearby edge e,
    d²(q, [pᵢ, pᵢ₊₁]) ≥ R²      for every segment and every nearby edge end point q,

each C¹ (squared distance to a convex set), scaled by 1/R². Inside the trust region no segment
can cross an edge: a point of the moved segment is within √2·δ of the same point of the
graph segment, which is at distance ≥ R from every edge, so with √2·δ < R the moved segment
stays at distance > 0 from every edge; along the homotopy u ↦ s·u it never meets one, so it
stays in the free region. By the same bound, edges farther than R + √2·δ from a graph segment
can never come within R of it and are left out ("nearby" above). The feasible set of the NLP is
therefore exactly the set of polylines in the trust region whose swept disk is free.

*Rounds.* When the solution lies on the trust region's boundary the box is re-centred there
and the problem solved again (at most ``max_rounds`` times), so the path can move farther
than δ in all.

The result is accepted only if (a) IPOPT reports success, (b) the swept disk of every
segment is free by the exact check of the collision model (an independent test of the
argument above) and (c) its objective, evaluated by :func:`planning.graph.path_objective`
exactly as for the graph path, is no larger. That evaluator samples f bilinearly where the NLP
uses a B-spline; when the two disagree on a solution, shorter steps from the graph path
towards it are tried first (``BACKTRACK_STEPS``). Otherwise the graph path is kept and the
reason is reported. The certified planner (:mod:`planning.certified`) adds (d): the refined
path's waypoint legs certify under the predicted sets (docs/certified_motion.md).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
import shapely

from setfusion._typing import ArrayLike, FloatArray
from setfusion.errors import SolverError, ValidationError
from setfusion.validation import check_finite_scalar, check_positive, check_shape

from .graph import CollisionChecker, GridField2D, path_objective

if TYPE_CHECKING:
    from setfusion.world.maps import WorldMap

IPOPT_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT return statuses treated as a solved problem."""

LENGTH_SMOOTHING: float = 1e-6
"""ε in the smooth segment length √(‖Δp‖² + ε²) (in), so the objective is differentiable at
coincident points."""

CLEARANCE_SLACK: float = 1e-6
"""Distance (in) added to the planner's radius in the NLP's clearance constraints, so that a
solution within IPOPT's constraint tolerance still passes the exact swept-disk check at the
radius itself (IPOPT's ``constr_viol_tol`` is set far below it)."""

TRUST_FRACTION: float = 0.5
"""Default trust radius δ as a fraction of the planner's radius R (capped at two grid steps):
the soundness argument of the module docstring needs √2·δ < R; δ = R/2 gives √2·δ ≈ 0.71 R."""

BACKTRACK_STEPS: tuple[float, ...] = (0.5, 0.25, 0.125)
"""Fractions s of the step from the graph path to IPOPT's solution tried, in order, when the
solution's objective by :func:`planning.graph.path_objective` (bilinear f) is larger than the
graph path's although the NLP's (B-spline f) is smaller; the first that is collision-free
(exact check) and no worse is taken."""

CROSSING_GUARD: float = 0.99
"""A user's trust radius must satisfy √2·δ ≤ CROSSING_GUARD · R (the no-crossing argument)."""


@dataclass(frozen=True)
class RefineConfig:
    """Parameters of the refinement.

    Attributes
    ----------
    spacing : float, optional
        Longest segment (in) of the optimized polyline at the start: the graph path's straight
        runs are split into pieces no longer than this. Default two grid steps (with the
        default ``clearance_samples`` f is then sampled every half step, as
        :func:`planning.graph.path_objective` does).
    max_segment_factor : float
        Upper bound on each refined segment, as a multiple of ``spacing``.
    trust_radius : float, optional
        δ (in): each vertex moves by at most δ per coordinate in one round. Default
        ``min(2 h, R/2)`` (h the grid step, R the planner's radius); √2·δ must stay below R.
    max_rounds : int
        Successful solves in all: after one whose solution touches the trust region's boundary
        the region is re-centred there and the problem solved again. Default 1: on the
        benchmark's cases a second round changed the objective by < 0.1 % at twice the time
        (the refinement study, experiments/refine_study.py).
    clearance_samples : int
        Interior points per segment at which f is sampled for the objective's ∫ f ds (the
        trapezoid rule over ``clearance_samples + 1`` pieces; the clearance itself is
        constrained exactly, not at samples).
    max_retries : int
        Re-solves with the trust radius halved after a failed exact collision check.
    max_iter : int
        IPOPT iteration limit per solve.
    max_cpu_time : float
        IPOPT's time limit per solve (s); the status is then ``Maximum_CpuTime_Exceeded``.
    tol : float
        IPOPT convergence tolerance.
    acceptable_tol : float
        IPOPT's "acceptable" tolerance (10 consecutive acceptable iterates end the solve with
        ``Solved_To_Acceptable_Level``, which counts as solved).
    """

    spacing: float | None = None
    max_segment_factor: float = 1.5
    trust_radius: float | None = None
    max_rounds: int = 1
    clearance_samples: int = 3
    max_retries: int = 3
    max_iter: int = 500
    max_cpu_time: float = 10.0
    tol: float = 1e-7
    acceptable_tol: float = 1e-5

    def __post_init__(self) -> None:
        if self.spacing is not None:
            check_positive(self.spacing, "spacing")
        if self.trust_radius is not None:
            check_positive(self.trust_radius, "trust_radius")
        check_positive(self.max_segment_factor, "max_segment_factor")
        if self.max_segment_factor < 1.0:
            raise ValidationError(
                f"max_segment_factor: expected a number >= 1, found {self.max_segment_factor}")
        for name, low in (("max_rounds", 1), ("clearance_samples", 1), ("max_retries", 0),
                          ("max_iter", 1)):
            v = getattr(self, name)
            if int(v) != v or v < low:
                raise ValidationError(f"{name}: expected an integer >= {low}, found {v!r}")
        check_positive(self.max_cpu_time, "max_cpu_time")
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
        IPOPT's return status (of the last solve that counted).
    iterations : int
        IPOPT iterations, all solves.
    time : float
        Wall time (s).
    rounds : int
        Solves that succeeded (trust-region rounds).
    certified : bool or None
        Whether the refined path's waypoint legs certify (set by the certified planner;
        ``None`` when not checked).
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
    rounds: int = 0
    certified: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (``path.refinement`` of a run)."""
        return {"status": self.solver_status, "accepted": bool(self.accepted),
                "graph_objective": float(self.objective_before),
                "refined_objective": float(self.objective_after),
                "reason": self.reason, "certified": self.certified,
                "iterations": int(self.iterations), "rounds": int(self.rounds),
                "seconds": float(self.time)}


def _interpolant(name: str, grid: GridField2D) -> ca.Function:
    """Cubic B-spline interpolant of a :class:`GridField2D` (undefined cells filled)."""
    values = grid.filled
    return ca.interpolant(name, "bspline", [grid.xs.tolist(), grid.ys.tolist()],
                          values.ravel(order="F").tolist())  # CasADi: first axis fastest


def polyline_vertices(path: ArrayLike, spacing: float) -> FloatArray:
    """The corners of a polyline, its straight runs split into pieces of at most ``spacing``.

    The result traces the same curve as ``path`` (every point lies on it, and every point of
    it between two consecutive results is on the segment joining them).
    """
    p = check_shape(path, (None, 2), "path")
    keep = [p[0]]
    for k in range(1, p.shape[0] - 1):
        a, b = p[k] - keep[-1], p[k + 1] - p[k]
        if abs(a[0] * b[1] - a[1] * b[0]) > 1e-9 * (np.linalg.norm(a) * np.linalg.norm(b)) \
                or float(a @ b) < 0.0:  # a corner (cross ≠ 0) or a reversal
            keep.append(p[k])
    keep.append(p[-1])
    out = [keep[0]]
    for a, b in zip(keep[:-1], keep[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing - 1e-12))
        out += [a + (b - a) * t for t in np.arange(1, n + 1) / n]
    pts = np.asarray(out)
    dup = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.0]
    return pts[dup]


def _sqdist_point_segment(q: Any, a: Any, b: Any) -> Any:
    """Column-wise ‖q − (a + t(b − a))‖², t = clip(((q − a)·(b − a)) / ‖b − a‖², 0, 1).

    ``q``, ``a``, ``b``: 2 × m CasADi matrices (symbolic or numeric); returns 1 × m.
    """
    ab = b - a
    t = ca.fmin(1.0, ca.fmax(0.0, ca.sum1((q - a) * ab) / (ca.sum1(ab * ab)
                                                          + LENGTH_SMOOTHING**2)))
    r = q - a - ca.repmat(t, 2, 1) * ab
    return ca.sum1(r * r)


def refine_path(
    path: ArrayLike,
    field: GridField2D,
    lam: float,
    checker: CollisionChecker,
    *,
    world: WorldMap | None = None,
    config: RefineConfig | None = None,
) -> RefinementResult:
    """Refine a collision-free polyline by IPOPT (start and goal fixed; module docstring).

    Parameters
    ----------
    path : array_like, shape (m, 2)
        The graph path (its swept disk free at ``checker.radius``).
    field : GridField2D
        The min-over-θ field f.
    lam : float
        λ ≥ 0 of ``J = length + λ ∫ f ds``.
    checker : CollisionChecker
        Exact collision model at the planner's radius R (robot radius plus margin): the
        radius of the constraints and of the acceptance check.
    world : WorldMap, optional
        The map whose edges the constraints use; default ``checker.world``.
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
    ValidationError
        Bad arguments (λ < 0, no map, a trust radius that breaks √2·δ < R).

    Notes
    -----
    Takeda & Latombe's criterion (paper section 1): minimize the sum of the field along the
    path, here its length-weighted line integral, traded against length by λ
    (docs/certified_motion.md, "The refinement").
    """
    t0 = time.perf_counter()
    cfg = RefineConfig() if config is None else config
    p0 = check_shape(path, (None, 2), "path")
    lam = check_finite_scalar(lam, "lam")
    if lam < 0:
        raise ValidationError(f"lam: expected a number >= 0, found {lam}")
    wm = world if world is not None else getattr(checker, "world", None)
    if wm is None:
        raise ValidationError("world: expected the map (or a checker with .world), found None")
    h = float(min(field.xs[1] - field.xs[0], field.ys[1] - field.ys[0]))
    R = float(checker.radius)
    spacing = 2.0 * h if cfg.spacing is None else float(cfg.spacing)
    delta = min(2.0 * h, TRUST_FRACTION * R) if cfg.trust_radius is None \
        else float(cfg.trust_radius)
    if math.sqrt(2.0) * delta > CROSSING_GUARD * R:
        most = CROSSING_GUARD * R / math.sqrt(2.0)
        raise ValidationError(f"trust_radius: expected at most {most:.4g} in (√2·δ < R = "
                              f"{R:g}), found {delta:g}")
    J0, L0, _ = path_objective(p0, field, lam)
    init = polyline_vertices(p0, spacing)
    n = init.shape[0]
    if n <= 2:
        return RefinementResult(p0, p0, J0, J0, L0, L0, False, "no interior points to move",
                                "not_run", 0, time.perf_counter() - t0)
    ea, eb, _ = wm.collision_edges
    F = _interpolant("f", field)
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": int(cfg.max_iter), "ipopt.tol": float(cfg.tol),
            "ipopt.acceptable_tol": float(cfg.acceptable_tol), "ipopt.acceptable_iter": 10,
            "ipopt.max_cpu_time": float(cfg.max_cpu_time),
            "ipopt.constr_viol_tol": 1e-2 * CLEARANCE_SLACK / R,
            "ipopt.acceptable_constr_viol_tol": 1e-2 * CLEARANCE_SLACK / R}
    status, iters, rounds, notes = "not_run", 0, 0, []
    centre = init.copy()  # the trust region's centre (feasible: the graph path, then solutions)
    best = init.copy()
    problem = _Problem(h=h, r_c=R + CLEARANCE_SLACK, max_seg=spacing * cfg.max_segment_factor,
                       ea=ea, eb=eb, F=F, lam=lam, J0=J0, samples=int(cfg.clearance_samples),
                       opts=opts)
    retries = 0
    J_best = J0
    while rounds < int(cfg.max_rounds):
        sol_pts, st, it, on_edge = _solve_round(problem, centre, delta)
        iters += it
        if st not in IPOPT_SUCCESS:
            status = st if rounds == 0 else status
            if rounds:
                notes.append(f"round {rounds + 1}: {st}, previous round kept")
            break
        free = np.asarray(checker.segments_free(sol_pts[:-1], sol_pts[1:]), dtype=bool)
        if not free.all():
            j = int(np.argmin(free))
            notes.append(f"trust radius {delta:.3g} in: segment {j} collides")
            if retries >= int(cfg.max_retries):
                if rounds == 0:
                    status = "collision"
                break
            retries += 1
            delta *= 0.5
            continue
        J_round = path_objective(sol_pts, field, lam)[0]
        if rounds and not J_round < J_best:
            notes.append(f"round {rounds + 1} did not lower J, previous round kept")
            break
        status, rounds, best, J_best = st, rounds + 1, sol_pts, J_round
        if not on_edge:
            break
        centre = sol_pts
    cand = best
    J1, L1, _ = path_objective(cand, field, lam)
    if rounds and not J1 <= J0:  # the B-spline's J and the evaluator's disagree: back off
        for s in BACKTRACK_STEPS:
            trial = init + s * (best - init)  # pᵢ = p⁰ᵢ + s (p*ᵢ − p⁰ᵢ), the same vertices
            Jt, Lt, _ = path_objective(trial, field, lam)
            if Jt <= J0 and bool(np.all(checker.segments_free(trial[:-1], trial[1:]))):
                notes.append(f"evaluated J {J1:.6g} > {J0:.6g} at the solution, step {s:g} "
                             "towards it taken")
                cand, J1, L1 = trial, Jt, Lt
                break

    def result(accepted: bool, reason: str) -> RefinementResult:
        return RefinementResult(cand if accepted else p0, cand, J0, J1, L0, L1, accepted, reason,
                                status, iters, time.perf_counter() - t0, rounds)

    extra = f" ({'; '.join(notes)})" if notes else ""
    if status == "collision":
        return result(False, f"refined path collides (exact swept-disk check){extra}; "
                             "graph path kept")
    if status not in IPOPT_SUCCESS:
        return result(False, f"IPOPT did not converge (status {status}){extra}; graph path kept")
    if not (J1 <= J0) or not math.isfinite(J1):
        return result(False, f"refined objective {J1:.6g} > graph objective {J0:.6g}; "
                             f"graph path kept")
    return result(True, f"accepted: objective {J0:.6g} → {J1:.6g} in {rounds} round(s), "
                        f"swept disk free at {R:g} in{extra}")


@dataclass(frozen=True)
class _Problem:
    """What every trust-region round shares.

    Grid step h, constraint radius r_c, longest segment, the map's edges (ea → eb), the
    field's interpolant F, λ, the graph path's J₀ (the objective's scale), f samples per
    segment, IPOPT's options.
    """

    h: float
    r_c: float
    max_seg: float
    ea: FloatArray
    eb: FloatArray
    F: ca.Function
    lam: float
    J0: float
    samples: int
    opts: dict[str, Any]


def _solve_round(pb: _Problem, centre: FloatArray,
                 delta: float) -> tuple[FloatArray, str, int, bool]:
    """One trust-region solve around ``centre``: (solution, status, iterations, on the box)."""
    h, r_c, ea, eb, F, lam = pb.h, pb.r_c, pb.ea, pb.eb, pb.F, pb.lam
    n = centre.shape[0]
    # nearby edges: distance from the centre segment ≤ r_c + √2·δ (others cannot come within r_c)
    reach = r_c + math.sqrt(2.0) * delta + 1e-9
    segs = shapely.linestrings(np.stack([centre[:-1], centre[1:]], axis=1))
    edges = shapely.linestrings(np.stack([ea, eb], axis=1))
    near = shapely.distance(segs[:, None], edges[None, :]) <= reach  # (n − 1) × E
    u = ca.SX.sym("u", 2, n - 2)
    C = ca.DM(centre.T)
    P = ca.horzcat(C[:, 0], C[:, 1:-1] + h * u, C[:, -1])  # pᵢ = p⁰ᵢ + h uᵢ
    D = P[:, 1:] - P[:, :-1]
    L = ca.sqrt(ca.sum1(D * D) + LENGTH_SMOOTHING**2)  # Lᵢ = ‖pᵢ₊₁ − pᵢ‖
    k = pb.samples + 1
    ts = np.linspace(0.0, 1.0, k + 1)
    w = np.full(k + 1, 1.0 / k)
    w[0] = w[-1] = 0.5 / k  # trapezoid weights on [0, 1]
    Fm = F.map(n - 1)
    fbar = 0
    for t, wt in zip(ts, w, strict=True):
        fbar = fbar + wt * Fm(P[:, :-1] + t * D)  # f̄ᵢ = Σ wₜ f(pᵢ + t(pᵢ₊₁ − pᵢ))
    J = ca.sum2(L * (1.0 + lam * fbar)) / pb.J0  # Σ Lᵢ(1 + λ f̄ᵢ), scaled by the graph's J
    inv = 1.0 / (r_c * r_c)
    # d²(pᵥ, e) ≥ r²: interior vertices v and the edges near either adjacent segment
    nv = near[:-1] | near[1:]  # row v − 1 ↔ vertex v
    vv, ee = np.nonzero(nv)
    g = [_sqdist_point_segment(P[:, (vv + 1).tolist()], ca.DM(ea[ee].T), ca.DM(eb[ee].T)) * inv]
    # d²(q, [pᵢ, pᵢ₊₁]) ≥ r²: the end points q of the edges near segment i
    pts_q = np.vstack([ea, eb])
    keys, inverse = np.unique(np.round(pts_q, 12), axis=0, return_inverse=True)
    seg_i, q_i = [], []
    for i in range(n - 1):
        idx = np.flatnonzero(near[i])
        if idx.size:
            qs = np.unique(inverse.ravel()[np.r_[idx, idx + ea.shape[0]]])
            seg_i.append(np.full(qs.size, i))
            q_i.append(qs)
    if seg_i:
        si, qi = np.concatenate(seg_i), np.concatenate(q_i)
        g.append(_sqdist_point_segment(ca.DM(keys[qi].T), P[:, si.tolist()],
                                       P[:, (si + 1).tolist()]) * inv)
    n_clear = sum(int(x.shape[1]) for x in g)
    g.append(L)
    nlp = {"x": ca.vec(u), "f": J, "g": ca.horzcat(*g).T}
    try:
        solver = ca.nlpsol("refine", "ipopt", nlp, pb.opts)
        b = delta / h
        sol = solver(x0=np.zeros(2 * (n - 2)), lbx=-b, ubx=b,
                     lbg=np.r_[np.ones(n_clear), np.zeros(n - 1)],
                     ubg=np.r_[np.full(n_clear, np.inf), np.full(n - 1, pb.max_seg)])
    except RuntimeError as exc:
        raise SolverError(f"refine_path: IPOPT failed: {exc}", status="exception") from exc
    stats = solver.stats()
    us = np.asarray(sol["x"], dtype=np.float64).reshape(n - 2, 2)  # rows (uₓ, u_y)
    pts = centre.copy()
    pts[1:-1] += h * us
    on_edge = bool(np.any(np.abs(us) >= 0.999 * b))
    return pts, str(stats.get("return_status", "unknown")), int(stats.get("iter_count", 0)), \
        on_edge
