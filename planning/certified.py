"""The certified planner: SUF paths whose every leg certifies under the predicted sets.

A planned path is followed as straight legs between waypoints (:mod:`planning.waypoints`);
at each waypoint the robot localizes. At planning time the set it will hold there is the
*predicted* fused set (:func:`setfusion.estimator.prediction.predict_uncertainty` with the
estimator's own :class:`~setfusion.estimator.cestimator.CEstimatorConfig`, on the ideal scan):
its largest semi-axis ``a`` and heading half-width ``w``. The planner takes as the set at a
waypoint ``q`` the disk of radius ``a`` around ``q`` × ``[θ − w, θ + w]`` (it contains the
predicted ellipse centred at ``q``; the configured initial set at the start), and certifies
the leg to the next waypoint from it with :func:`planning.certify.certify_leg` (swept set,
robot disk, guaranteed clearance). A leg that does not certify is repaired, a bounded number
of times:

1. *split*: a waypoint is inserted at the point of the path halfway (in arc length) between
   the leg's ends — the two shorter legs follow the path's corridor more closely and sweep
   less drift;
2. *shift*: when the leg is already shorter than ``2 · min_leg``, its end waypoint is moved
   away from the nearest point of the forbidden region (by ``shift_step``, up to
   ``max_shift``), kept only if the robot's disk there is free.

Among the candidate paths — the SUF path of :func:`planning.suf.plan_path` (refined when the
refinement was accepted) and the graph path — the planner returns the certified one of least
objective ``J = length + λ ∫ f ds`` of its waypoint polyline
(:func:`planning.graph.path_objective`).
When none certifies it returns the best uncertified candidate, ``certified = False`` and the
reason (which leg, its clearance). The margin of such a path is a certified clearance, not a
radius offset.

Notes
-----
The planning-time certificate is a prediction: it holds for the predicted sets. The guarantee
at run time is the safety monitor's (``docs/certified_motion.md``), which certifies each motion
again with the set the robot actually holds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
import shapely.ops

from setfusion._typing import ArrayLike, FloatArray
from setfusion.errors import ValidationError
from setfusion.estimator.state import Consensus
from setfusion.validation import check_positive, check_shape

from .certify import CertifyConfig, ForbiddenRegion, LegCertificate, certify_leg
from .graph import CollisionChecker, path_objective

if TYPE_CHECKING:
    from setfusion.estimator.cestimator import CEstimatorConfig
    from setfusion.estimator.prediction import PriorModel
    from setfusion.world.laser import LaserSensor
    from setfusion.world.maps import WorldMap
    from setfusion.world.odometry import OdometryErrorBounds

    from .field import SufField
    from .graph import GridGraph
    from .suf import PlannedPath, PlannerConfig

__all__ = [
    "CertifiedPath",
    "CertifiedPlannerConfig",
    "certify_waypoints",
    "plan_certified",
    "predicted_sets",
]


@dataclass(frozen=True)
class CertifiedPlannerConfig:
    """Parameters of the certified planner.

    Attributes
    ----------
    initial_radius, initial_halfwidth : float
        The set at the start: a disk of this radius (in) × an arc of this half-width (rad)
        around the start configuration (the tracker's initial set).
    max_repairs : int
        At most this many waypoint insertions and shifts in all.
    min_leg : float
        A leg shorter than ``2 · min_leg`` (in) is not split but its end is shifted.
    shift_step, max_shift : float
        Shift increments and largest shift (in) of a waypoint away from the obstacles.
    certify : CertifyConfig
        Resolution of the leg certificates.
    estimator : CEstimatorConfig, optional
        The estimator's configuration for the predicted sets (default the estimator's).
    """

    initial_radius: float = 2.0
    initial_halfwidth: float = math.radians(2.0)
    max_repairs: int = 40
    min_leg: float = 6.0
    shift_step: float = 2.0
    max_shift: float = 12.0
    certify: CertifyConfig = field(default_factory=CertifyConfig)
    estimator: Any = None

    def __post_init__(self) -> None:
        check_positive(self.initial_radius, "initial_radius")
        check_positive(self.initial_halfwidth, "initial_halfwidth", strict=False)
        check_positive(self.min_leg, "min_leg")
        check_positive(self.shift_step, "shift_step")
        check_positive(self.max_shift, "max_shift", strict=False)
        if int(self.max_repairs) != self.max_repairs or self.max_repairs < 0:
            raise ValidationError(
                f"max_repairs: expected an integer >= 0, found {self.max_repairs!r}")


@dataclass(frozen=True)
class CertifiedPath:
    """Waypoints and the certificate of each leg.

    Attributes
    ----------
    waypoints : ndarray, shape (k, 3)
        (x, y, θ), θ the heading of the leg arriving (the start's given heading).
    certificates : tuple of LegCertificate
        Leg ``i`` from waypoint ``i`` to ``i + 1``, from the predicted set at waypoint ``i``.
    certified : bool
        Every leg certified.
    reason : str
        Empty when certified, else which leg failed (numbered from 1, leg k ending at waypoint
        k + 1) and its guaranteed clearance.
    repairs : int
        Waypoints inserted or shifted.
    objective, length, field_integral : float
        ``J = length + λ ∫ f ds`` of the waypoint polyline.
    source : str
        The candidate it came from (``"refined"`` or ``"graph"``).
    seconds : float
        Wall time.
    """

    waypoints: FloatArray
    certificates: tuple[LegCertificate, ...]
    certified: bool
    reason: str
    repairs: int
    objective: float = math.nan
    length: float = math.nan
    field_integral: float = math.nan
    source: str = ""
    seconds: float = 0.0

    @property
    def min_clearance(self) -> float:
        """The least guaranteed clearance over the legs (in)."""
        return min((c.min_clearance for c in self.certificates), default=math.inf)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (``certificates`` per leg)."""
        return {
            "certified": bool(self.certified),
            "reason": self.reason,
            "repairs": int(self.repairs),
            "source": self.source,
            "objective": float(self.objective),
            "min_clearance": float(self.min_clearance),
            "certificates": [c.to_dict() for c in self.certificates],
        }


def _headings(xy: FloatArray, start_heading: float | None) -> FloatArray:
    """θ at each waypoint: the heading of the leg arriving (the start's given or first leg's)."""
    d = np.diff(xy, axis=0)
    th = np.empty(xy.shape[0])
    th[1:] = np.arctan2(d[:, 1], d[:, 0])  # atan2 of the arriving leg
    th[0] = th[1] if start_heading is None else start_heading
    return th


Predictor = Callable[[FloatArray], list[Consensus]]
"""Poses (m, 3) → the predicted set at each (a :class:`Consensus` each)."""


def predicted_sets(
    world: WorldMap,
    sensor: LaserSensor,
    prior: PriorModel,
    *,
    estimator: CEstimatorConfig | None = None,
) -> Predictor:
    """The predictor of the sets held after localizing at given poses.

    The disk of the predicted fused ellipse's largest semi-axis around each pose, × the
    predicted heading arc (:func:`~setfusion.estimator.prediction.predict_uncertainty`); the
    prior's disk and arc where the prediction is tangent or empty (status ≥ 2).
    """
    from setfusion.estimator.prediction import predict_uncertainty

    def predict(poses: FloatArray) -> list[Consensus]:
        q = check_shape(poses, (None, 3), "poses")
        pu = predict_uncertainty(world, sensor, q, prior, config=estimator)
        out = []
        for i in range(q.shape[0]):
            bad = int(pu.status[i]) >= 2 or not pu.max_semi_axis[i] > 0.0
            r = prior.location_radius if bad else float(pu.max_semi_axis[i])
            w = prior.theta_halfwidth if bad else float(pu.theta_halfwidth[i])
            out.append(Consensus.around(q[i], r, max(w, 0.0)))
        return out

    return predict


def _arclength(path: FloatArray) -> FloatArray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])


def _point_at(path: FloatArray, cum: FloatArray, s: float) -> FloatArray:
    """The point of the polyline at arc length ``s``."""
    return np.array([np.interp(s, cum, path[:, 0]), np.interp(s, cum, path[:, 1])])


def _project(path: FloatArray, cum: FloatArray, p: FloatArray) -> float:
    """Arc length of the point of the polyline nearest to ``p``."""
    a, b = path[:-1], path[1:]
    ab = b - a
    L2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / L2, 0.0, 1.0)  # foot of p on each segment
    foot = a + t[:, None] * ab
    k = int(np.argmin(np.linalg.norm(foot - p, axis=1)))
    return float(cum[k] + t[k] * math.sqrt(L2[k]))


def certify_waypoints(
    world: WorldMap,
    waypoints: ArrayLike,
    predictor: Predictor,
    bounds: OdometryErrorBounds,
    radius: float,
    checker: CollisionChecker,
    *,
    path: ArrayLike | None = None,
    start_heading: float | None = None,
    config: CertifiedPlannerConfig | None = None,
) -> CertifiedPath:
    """Certify every leg of a waypoint sequence, repairing the legs that do not certify.

    Parameters
    ----------
    world : WorldMap
        The map.
    waypoints : array_like, shape (k, 2) or (k, 3)
        Start, intermediate waypoints, goal (only x, y are used).
    predictor : callable
        Poses (m, 3) → the set held there after localizing (:func:`predicted_sets`).
    bounds : OdometryErrorBounds
        Declared odometry bounds.
    radius : float
        Robot radius (in).
    checker : CollisionChecker
        Collision model at the robot radius (a shifted waypoint must be free).
    path : array_like, shape (m, 2), optional
        The path the waypoints lie on (splits insert its points); default the waypoints'.
    start_heading : float, optional
        The start's heading (rad).
    config : CertifiedPlannerConfig, optional
        Parameters.

    Returns
    -------
    CertifiedPath
        Its ``objective`` fields are left NaN (:func:`plan_certified` fills them).
    """
    t0 = time.perf_counter()
    cfg = CertifiedPlannerConfig() if config is None else config
    wp = np.asarray(waypoints, dtype=np.float64)
    if wp.ndim != 2 or wp.shape[0] < 2 or wp.shape[1] not in (2, 3):
        raise ValidationError(f"waypoints: expected shape (k >= 2, 2 or 3), found {wp.shape}")
    xy = [p for p in wp[:, :2].copy()]
    line = np.asarray(xy if path is None else path, dtype=np.float64)
    cum = _arclength(line)
    region = ForbiddenRegion.of(world)
    cache: dict[tuple[float, ...], Consensus] = {}

    def set_at(i: int, th: FloatArray) -> Consensus:
        q = np.array([xy[i][0], xy[i][1], th[i]])
        if i == 0:
            return Consensus.around(q, cfg.initial_radius, cfg.initial_halfwidth)
        key = tuple(np.round(q, 9))
        if key not in cache:
            cache[key] = predictor(q[None, :])[0]
        return cache[key]

    repairs = 0
    i = 0
    certs: list[LegCertificate] = []
    while i < len(xy) - 1:
        th = _headings(np.asarray(xy), start_heading)
        cert = certify_leg(world, set_at(i, th), xy[i + 1], bounds, radius,
                           config=cfg.certify)
        if cert.certified or repairs >= cfg.max_repairs:
            certs.append(cert)
            i += 1
            continue
        a, b = xy[i], xy[i + 1]
        if float(np.linalg.norm(b - a)) >= 2.0 * cfg.min_leg:  # split at the path's midpoint
            sa, sb = _project(line, cum, a), _project(line, cum, b)
            mid = _point_at(line, cum, 0.5 * (sa + sb)) if sb > sa else 0.5 * (a + b)
            if min(np.linalg.norm(mid - a), np.linalg.norm(mid - b)) < 0.25 * cfg.min_leg:
                mid = 0.5 * (a + b)
            xy.insert(i + 1, mid)
            repairs += 1
            continue
        # shift the far end (not the goal: then the near end) away from the forbidden region
        j = i + 1 if i + 1 < len(xy) - 1 else i
        if j == 0:
            certs.append(cert)
            i += 1
            continue
        p = shapely.Point(xy[j])
        near = np.asarray(shapely.ops.nearest_points(region.geometry, p)[0].coords[0])
        away = xy[j] - near
        n = float(np.linalg.norm(away))
        moved = False
        if n > 0.0:
            u = away / n
            for s in np.arange(cfg.shift_step, cfg.max_shift + 1e-9, cfg.shift_step):
                cand = xy[j] + s * u
                if bool(np.asarray(checker.points_free(cand[None, :]))[0]):
                    xy[j] = cand
                    moved = True
                    break
        repairs += 1
        if not moved:
            certs.append(cert)
            i += 1
        elif j < i + 1:  # the near end moved: certify its incoming leg again
            certs.pop()
            i -= 1
    bad = [k for k, c in enumerate(certs) if not c.certified]
    reason = "" if not bad else (
        f"leg {bad[0] + 1} (of {len(certs)}, to waypoint {bad[0] + 2}) does not certify under "
        f"the predicted sets: "
        f"guaranteed clearance {certs[bad[0]].min_clearance:.2f} in after {repairs} repairs")
    pts = np.asarray(xy)
    out = np.column_stack([pts, _headings(pts, start_heading)])
    return CertifiedPath(waypoints=out, certificates=tuple(certs), certified=not bad,
                         reason=reason, repairs=repairs, seconds=time.perf_counter() - t0)


def plan_certified(
    world: WorldMap,
    suf: SufField,
    graph: GridGraph,
    start: ArrayLike,
    goal: ArrayLike,
    checker: CollisionChecker,
    predictor: Predictor,
    bounds: OdometryErrorBounds,
    *,
    lam: float,
    config: PlannerConfig | None = None,
    plan_checker: CollisionChecker | None = None,
    certified: CertifiedPlannerConfig | None = None,
    planned: PlannedPath | None = None,
) -> tuple[CertifiedPath, PlannedPath]:
    """Plan a SUF path whose legs certify under the predicted sets (module docstring).

    Parameters
    ----------
    world : WorldMap
        The map (obstacles for the certificates).
    suf, graph, start, goal, checker, lam, config, plan_checker
        As in :func:`planning.suf.plan_path`.
    predictor : callable
        The predicted sets (:func:`predicted_sets`).
    bounds : OdometryErrorBounds
        Declared odometry bounds.
    certified : CertifiedPlannerConfig, optional
        The certified planner's parameters.
    planned : PlannedPath, optional
        An already planned SUF path between ``start`` and ``goal`` (else planned here).

    Returns
    -------
    certified_path : CertifiedPath
        The certified path of least objective, or the best uncertified one with the reason.
    planned : PlannedPath
        The SUF planner's record; its refinement is accepted only if the refined waypoints'
        legs certify and their objective is no larger than the certified graph waypoints'
        (otherwise ``accepted`` is False with the reason, ``certified`` says which).

    Raises
    ------
    PlanningError
        Start or goal in collision, or unreachable (as :func:`planning.suf.plan_path`).
    """
    from .suf import PlannerConfig, default_odometry_bounds, plan_path
    from .waypoints import place_waypoints

    pp = planned if planned is not None else plan_path(
        suf, graph, start, goal, checker, lam=lam, config=config, plan_checker=plan_checker)
    cfg = config if config is not None else PlannerConfig()
    pc = checker if plan_checker is None else plan_checker
    s = np.asarray(start, dtype=np.float64).ravel()
    heading = float(s[2]) if s.shape[0] == 3 else None
    radius = float(checker.radius)
    f2 = suf.field2d()
    cands: list[tuple[str, FloatArray, FloatArray]] = [("refined" if pp.refinement is not None
                                                        and pp.refinement.accepted else "graph",
                                                        pp.path, pp.waypoints.waypoints)]
    gw = None
    if pp.refinement is not None and pp.refinement.accepted:
        odo = default_odometry_bounds() if cfg.odometry is None else cfg.odometry
        gw = place_waypoints(pp.graph.points, suf.component2d(cfg.waypoints.uncertainty), odo,
                             pc, theta_halfwidth=suf.component2d("theta_halfwidth"),
                             start_heading=heading, config=cfg.waypoints)
        cands.append(("graph", pp.graph.points, gw.waypoints))
    results = []
    for source, line, wps in cands:
        cp = certify_waypoints(world, wps, predictor, bounds, radius,
                               checker, path=line, start_heading=heading, config=certified)
        J, L, integ = path_objective(cp.waypoints[:, :2], f2, lam)
        results.append(CertifiedPath(cp.waypoints, cp.certificates, cp.certified, cp.reason,
                                     cp.repairs, J, L, integ, source, cp.seconds))
    ref = pp.refinement
    refined = results[0] if gw is not None else None
    if refined is not None and not refined.certified:  # an uncertified refinement is not kept
        results = results[1:]
    ok = [r for r in results if r.certified]
    pool = ok if ok else results
    best = min(pool, key=lambda r: (r.objective if ok else -r.min_clearance))
    if not ok:
        best = CertifiedPath(best.waypoints, best.certificates, False,
                             "no certified path: " + best.reason, best.repairs, best.objective,
                             best.length, best.field_integral, best.source, best.seconds)
    if ref is not None and refined is not None and gw is not None:
        if best.source == "refined":  # the refinement counts only if its legs certify
            pp = replace(pp, refinement=replace(ref, certified=True,
                                                reason=ref.reason + "; waypoint legs certified"))
        else:
            other = results[-1]
            why = (f"refined waypoints do not certify ({refined.reason})"
                   if not refined.certified
                   else f"certified refined waypoints' objective {refined.objective:.6g} > "
                        f"certified graph waypoints' {other.objective:.6g}")
            J, L, integ = path_objective(pp.graph.points, f2, lam)
            pp = replace(pp, path=pp.graph.points, objective=J, length=L, field_integral=integ,
                         waypoints=gw, refinement=replace(ref, accepted=False,
                                                          certified=bool(refined.certified),
                                                          reason=why + "; graph path kept"))
    return best, pp

