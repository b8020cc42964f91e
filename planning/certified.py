"""The certified planner: SUF paths whose every leg certifies under the predicted sets.

A planned path is followed as straight legs between waypoints (:mod:`planning.waypoints`);
at each waypoint the robot localizes. At planning time the sets it will hold are *predicted*
along the path, leg after leg, as the tracker will compute them (:func:`predicted_sets`):

* at the start, the configured initial set;
* leg i is certified from the set held at waypoint i with :func:`planning.certify.certify_leg`
  (swept set, robot disk, guaranteed clearance), which also gives the set maintained on
  arrival at waypoint i + 1 (the odometry's growth over the leg);
* the set held at waypoint i + 1 is one cycle of the C-estimator, with its own configuration,
  on the ideal scan from the waypoint, from that arriving set: the fused set, or the arriving
  set itself where the scan fuses nothing.

So a waypoint whose scan fuses nothing hands its growth on to the next leg, and a waypoint
reached with a large set is gated with it. (A fixed prior at every waypoint, such as the SUF
field's disk, would miss both: on depot it predicted 3 in at three waypoints in a row where the
robot's sets grew to 7 × 19 in.) A leg that does not certify is repaired, a bounded number of
times:

1. *split*: a waypoint is inserted at the point of the path halfway (in arc length) between
   the ends of a leg — the two shorter legs follow the path's corridor more closely, sweep
   less drift, and give one more scan. The leg split is, in this order: the longest of the
   legs since the last waypoint where localizing reduced the set (its growth comes from
   those legs: a waypoint between gives a scan before the set grew), else the leg arriving
   at the failing leg's start when the failing leg's first sub-step already fails (the set
   held there is too large for any part of it), else the failing leg itself. The sets from
   the split on are predicted again;
2. *shift*: when the leg is already shorter than ``2 · min_leg`` (or its end was shifted
   before), its end waypoint is moved away from the nearest point of the forbidden region (by
   ``shift_step``, up to ``max_shift``), kept only if the robot's disk there is free, the
   waypoint stays within ``max_shift`` of where it was placed (shifts add up), and it stays
   ``min_leg / 4`` or more from the waypoints before and after it. A leg whose end was
   shifted is not split again: split, shift away, split again would march a chain of ever
   closer waypoints towards the next one, each costing repairs.

Every candidate is certified as the tracker follows it, to the goal and back
(:func:`certify_round_trip`): each way from the sets the other way left there. Among the
candidate paths — the SUF path of :func:`planning.suf.plan_path` (refined when the refinement
was accepted) and the graph path — the planner returns the certified one of least objective
``J = length + λ ∫ f ds`` of its waypoint polyline (:func:`planning.graph.path_objective`).
When none certifies and the field has *blind* cells (no heading there fuses a constraint), the
path is planned once more with the *weak* cells (those whose predicted set is nowhere smaller
than the prior along its longest axis, blind ones included) made expensive
(:data:`BLIND_COST_FACTOR`, :func:`avoiding_weak_cells`), and its candidates certified the same way:
the field's fixed prior values a weak cell like a poor fix, but a path through several of them
grows its set leg after leg. When none certifies then either, it returns the best uncertified
candidate (:func:`uncertified_rank`: one whose way there certifies first, then the one that
certifies farthest along its way there, then the largest clearance),
``certified = False`` and the reason (which leg, its clearance). The margin of such
a path is a certified clearance, not a radius offset. The repairs are a bounded search, not a
completeness result: a certified path may exist that they do not find.

Notes
-----
The planning-time certificate is a prediction: it holds for the predicted sets. The guarantee
at run time is the safety monitor's (``docs/certified_motion.md``), which certifies each motion
again with the set the robot actually holds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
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
    from setfusion.world.laser import LaserSensor
    from setfusion.world.maps import WorldMap
    from setfusion.world.odometry import OdometryErrorBounds

    from .field import SufField
    from .graph import GridGraph
    from .suf import PlannedPath, PlannerConfig

__all__ = [
    "BLIND_COST_FACTOR",
    "CertifiedPath",
    "CertifiedPlannerConfig",
    "avoiding_weak_cells",
    "certify_round_trip",
    "certify_waypoints",
    "plan_certified",
    "predicted_sets",
    "uncertified_rank",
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
        Shift increments and largest shift (in) of a waypoint away from the obstacles, in all
        (shifts add up from where the waypoint was placed).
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
    held : Consensus or None
        The set predicted at the last waypoint (after the way back too, for a round trip).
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
    held: Consensus | None = None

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


Predictor = Callable[[FloatArray, Sequence[Consensus]], list[Consensus]]
"""Poses (m, 3) and the sets held on arriving there → the sets held after localizing there."""


def predicted_sets(
    world: WorldMap,
    sensor: LaserSensor,
    *,
    estimator: CEstimatorConfig | None = None,
) -> Predictor:
    """The predictor of the sets held after localizing at given poses, from the arriving sets.

    At each pose ``q`` the C-estimator (:class:`~setfusion.estimator.cestimator.CEstimator`
    with ``estimator``) runs one cycle on the ideal scan from ``q``, from the set held on
    arrival (the maintained set of the leg that ends there, :func:`certify_waypoints`): the
    result is the fused set, or the arriving set itself where nothing fuses. So a waypoint
    whose scan fuses nothing passes its growth on to the next leg, and a waypoint reached with
    a large set is gated with it, as at run time.
    """
    from setfusion.estimator.cestimator import CEstimator

    est = CEstimator(world, sensor, estimator)

    def predict(poses: FloatArray, arriving: Sequence[Consensus]) -> list[Consensus]:
        q = check_shape(poses, (None, 3), "poses")
        if len(arriving) != q.shape[0]:
            raise ValidationError(f"arriving: expected {q.shape[0]} sets (one per pose), found "
                                  f"{len(arriving)}")
        return [est.estimate(x, sensor.ideal_scan(world, p)).consensus
                for p, x in zip(q, arriving, strict=True)]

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
    start_set: Consensus | None = None,
) -> CertifiedPath:
    """Certify every leg of a waypoint sequence, repairing the legs that do not certify.

    Parameters
    ----------
    world : WorldMap
        The map.
    waypoints : array_like, shape (k, 2) or (k, 3)
        Start, intermediate waypoints, goal (only x, y are used).
    predictor : callable
        Poses (m, 3) and the sets held on arriving there → the sets held after localizing
        there (:func:`predicted_sets`).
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
    start_set : Consensus, optional
        The set held at the first waypoint (default: the configured initial set around it).

    Returns
    -------
    CertifiedPath
        Its ``objective`` fields are left NaN (:func:`plan_certified` fills them); ``held``
        is the set predicted at the last waypoint.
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
    start = wp[0, :2]
    first = np.array([start[0], start[1], _headings(wp[:, :2], start_heading)[0]])
    held = [Consensus.around(first, cfg.initial_radius, cfg.initial_halfwidth)
            if start_set is None else start_set]  # the set held at waypoint i
    origin = [p.copy() for p in xy]  # where each waypoint was placed (shifts add up from it)
    shifted = [False] * len(xy)  # whether a shift moved waypoint i
    reduced = [True]  # whether localizing at waypoint i shrank its arriving set's extent
    repairs = 0
    i = 0
    certs: list[LegCertificate] = []

    def back_to(j: int) -> None:  # waypoints from j + 1 on changed: their sets and legs too
        del held[j + 1:]
        del reduced[j + 1:]
        del certs[j:]

    def accept(cert: LegCertificate) -> None:  # leg i as it is, and the set held at i + 1
        assert cert.end is not None
        certs.append(cert)
        q = np.array([xy[i + 1][0], xy[i + 1][1], cert.end.pose[2]])
        held.append(predictor(q[None, :], [cert.end])[0])
        # smaller along its longest axis: a fused set may have less area but a longer axis
        # (a strip across a disk), and the clearance is lost along that axis
        reduced.append(held[-1].max_semi_axis < cert.end.max_semi_axis)

    def long_leg(k: int) -> bool:
        return float(np.linalg.norm(xy[k + 1] - xy[k])) >= 2.0 * cfg.min_leg

    def leg_to_split(cert: LegCertificate) -> int | None:
        """The leg whose split may let leg i certify (module docstring), or None."""
        last = max(j for j in range(i + 1) if reduced[j])  # last waypoint that localized
        blind = [k for k in range(last, i) if long_leg(k)]  # legs arriving where nothing fused
        if blind:
            return max(blind, key=lambda k: float(np.linalg.norm(xy[k + 1] - xy[k])))
        if i > 0 and cert.clearances[0] < 0.0 and long_leg(i - 1):
            return i - 1  # the set held at i fails at once: localize before it grew
        return i if long_leg(i) and not shifted[i + 1] else None

    while i < len(xy) - 1:
        cert = certify_leg(world, held[i], xy[i + 1], bounds, radius, config=cfg.certify,
                           end_set=True)
        if cert.certified or repairs >= cfg.max_repairs:
            accept(cert)
            i += 1
            continue
        k = leg_to_split(cert)
        if k is not None:  # split leg k at the path's midpoint
            a, b = xy[k], xy[k + 1]
            sa, sb = _project(line, cum, a), _project(line, cum, b)
            mid = _point_at(line, cum, 0.5 * (sa + sb)) if sb > sa else 0.5 * (a + b)
            if min(np.linalg.norm(mid - a), np.linalg.norm(mid - b)) < 0.25 * cfg.min_leg:
                mid = 0.5 * (a + b)
            xy.insert(k + 1, mid)
            origin.insert(k + 1, mid.copy())
            shifted.insert(k + 1, False)
            repairs += 1
            back_to(k)
            i = k
            continue
        # shift the far end (not the goal: then the near end) away from the forbidden region
        j = i + 1 if i + 1 < len(xy) - 1 else i
        if j == 0:
            accept(cert)
            i += 1
            continue
        cand = _shifted_waypoint(xy, j, origin[j], region, checker, cfg)
        moved = cand is not None
        if cand is not None:
            xy[j] = cand
            shifted[j] = True
        repairs += 1
        if not moved:
            accept(cert)
            i += 1
        else:  # waypoint j moved: its set and the legs from j − 1 on again
            back_to(j - 1)
            i = j - 1
    bad = [k for k, c in enumerate(certs) if not c.certified]
    reason = "" if not bad else (
        f"leg {bad[0] + 1} (of {len(certs)}, to waypoint {bad[0] + 2}) does not certify under "
        f"the predicted sets: "
        f"guaranteed clearance {certs[bad[0]].min_clearance:.2f} in after {repairs} repairs")
    pts = np.asarray(xy)
    out = np.column_stack([pts, _headings(pts, start_heading)])
    return CertifiedPath(waypoints=out, certificates=tuple(certs), certified=not bad,
                         reason=reason, repairs=repairs, seconds=time.perf_counter() - t0,
                         held=held[-1])


def _shifted_waypoint(xy: list[FloatArray], j: int, origin: FloatArray,
                      region: ForbiddenRegion, checker: CollisionChecker,
                      cfg: CertifiedPlannerConfig) -> FloatArray | None:
    """Waypoint j moved away from the forbidden region (repair 2), or None if it cannot be.

    The first of ``xy[j] + s·u``, ``s = shift_step, 2·shift_step, … ≤ max_shift`` (``u`` the unit
    vector from the region's nearest point to the waypoint), whose robot disk is free, that
    lies within ``max_shift`` of ``origin`` (where the waypoint was placed) and at least
    ``min_leg / 4`` from the waypoints before and after j (module docstring).
    """
    p = shapely.Point(xy[j])
    near = np.asarray(shapely.ops.nearest_points(region.geometry, p)[0].coords[0])
    away = xy[j] - near
    n = float(np.linalg.norm(away))
    if n == 0.0:
        return None
    u = away / n
    gap = 0.25 * cfg.min_leg
    neighbours = [xy[k] for k in (j - 1, j + 1) if 0 <= k < len(xy)]
    for s in np.arange(cfg.shift_step, cfg.max_shift + 1e-9, cfg.shift_step):
        cand = xy[j] + s * u
        if float(np.linalg.norm(cand - origin)) > cfg.max_shift + 1e-9:
            return None  # |xy[j] + s·u − origin| is convex in s and ≤ max_shift at s = 0
        if any(float(np.linalg.norm(cand - q)) < gap for q in neighbours):
            continue
        if bool(np.asarray(checker.points_free(cand[None, :]))[0]):
            return cand
    return None


def uncertified_rank(cp: CertifiedPath) -> tuple[bool, float, float]:
    """The order of uncertified candidates in :func:`plan_certified` (smaller is better).

    First those whose way there certifies; among the others, the one whose legs certify
    farthest along it (the fraction of its length before the first uncertified leg: the
    monitor lets the robot drive that far before it halts); then the largest least clearance.
    The clearance alone does not order paths that fail badly: it stops at minus the robot's
    radius once a set overlaps an obstacle.
    """
    there = all(c.certified for c in cp.certificates)
    legs = np.linalg.norm(np.diff(np.asarray(cp.waypoints)[:, :2], axis=0), axis=1)
    first = next((k for k, c in enumerate(cp.certificates) if not c.certified), len(legs))
    total = float(legs.sum())
    reach = float(legs[:first].sum()) / total if total > 0.0 else 0.0
    return (not there, 0.0 if there else -reach, -cp.min_clearance)


ROUND_TRIPS = 3
"""At most this many passes there and back in :func:`certify_round_trip`."""


def certify_round_trip(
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
    """Certify the legs of a waypoint sequence there and back, as the tracker follows it.

    The tracker drives the waypoints to the goal and back, so each leg is certified in both
    directions: there (:func:`certify_waypoints`, from the initial set), then back from the
    set predicted at the goal, and there again while the way back inserted or moved waypoints
    (at most :data:`ROUND_TRIPS` round trips). The final waypoints
    are then certified both ways without repairs. Each pass has its own budget of
    ``max_repairs``. Returns the way there's certificates,
    ``certified`` only when both ways certify, and the first failing leg of either way in
    ``reason``.
    """
    cfg = CertifiedPlannerConfig() if config is None else config
    line = None if path is None else np.asarray(path, dtype=np.float64)
    rev = None if line is None else line[::-1]
    spent = 0

    def there(wp: FloatArray, repairs: int) -> CertifiedPath:
        return certify_waypoints(world, wp, predictor, bounds, radius, checker, path=line,
                                 start_heading=start_heading,
                                 config=replace(cfg, max_repairs=repairs))

    def back(cp: CertifiedPath, repairs: int) -> CertifiedPath:
        return certify_waypoints(world, cp.waypoints[::-1, :2], predictor, bounds, radius,
                                 checker, path=rev, config=replace(cfg, max_repairs=repairs),
                                 start_set=cp.held)

    wp = np.asarray(waypoints, dtype=np.float64)[:, :2]
    for _ in range(ROUND_TRIPS):  # repair each way, from the sets the other way left
        go = there(wp, cfg.max_repairs)
        spent += go.repairs
        ret = back(go, cfg.max_repairs)
        spent += ret.repairs
        wp = ret.waypoints[::-1, :2]
        if ret.repairs == 0:
            break
    go = there(wp, 0)  # the final waypoints, both ways, as they are
    ret = back(go, 0)
    ok = go.certified and ret.certified
    reason = go.reason if not go.certified else (
        "" if ret.certified else "on the way back: " + ret.reason)
    return CertifiedPath(waypoints=go.waypoints, certificates=go.certificates,
                         certified=ok, reason=reason, repairs=spent,
                         seconds=go.seconds + ret.seconds, held=ret.held)


BLIND_COST_FACTOR = 10.0
"""A weak cell's field value when planning around them (:func:`avoiding_weak_cells`): this many
times the field's largest value elsewhere. A choice, not a calibration: large enough that the
search pays for a detour rather than cross a few such cells, finite so that a goal reached only
through them is still planned."""


def avoiding_weak_cells(suf: SufField) -> SufField | None:
    """The field with its weak cells made expensive, or None if it has no blind cell.

    A cell is *blind* when no heading there fuses a constraint (``n_constraints == 0`` at every
    θ): its predicted set is the field's prior disk, of radius ``R₀``. A cell is *weak* when
    at no heading its predicted set's largest semi-axis is below ``R₀`` (blind cells, and cells
    whose constraints are all parallel: the set is not reduced along the wall). A path through
    several of them grows its set leg after leg along that direction, which the field's fixed
    prior does not show.
    """
    free = suf.free
    blind = free & np.all(suf.n_constraints <= 0, axis=-1)
    if not blind.any():
        return None
    r0 = float(np.median(np.nanmin(suf.max_semi_axis[blind], axis=-1)))  # the prior's radius
    weak = free & (np.nanmin(np.where(free[:, :, None], suf.max_semi_axis, np.inf), axis=-1)
                   >= r0 * (1.0 - 1e-9))
    if weak.sum() == free.sum():
        return None
    top = float(np.nanmax(suf.values[free & ~weak]))
    values = np.where(weak[:, :, None], BLIND_COST_FACTOR * max(top, 1e-12), suf.values)
    return replace(suf, values=values)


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
    _avoiding: bool = False,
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
        cp = certify_round_trip(world, wps, predictor, bounds, radius, checker, path=line,
                                start_heading=heading, config=certified)
        J, L, integ = path_objective(cp.waypoints[:, :2], f2, lam)
        results.append(CertifiedPath(cp.waypoints, cp.certificates, cp.certified, cp.reason,
                                     cp.repairs, J, L, integ, source, cp.seconds, cp.held))
    ref = pp.refinement
    refined = results[0] if gw is not None else None
    if refined is not None and not refined.certified and any(r.certified for r in results[1:]):
        results = results[1:]  # an uncertified refinement is not kept over a certified path
    ok = [r for r in results if r.certified]
    pool = ok if ok else results
    best = min(pool, key=lambda r: r.objective) if ok else min(pool, key=uncertified_rank)
    if not ok and not _avoiding:
        avoid = avoiding_weak_cells(suf)
        if avoid is not None:  # plan again around the configurations that localize nothing
            again, pp_again = plan_certified(
                world, avoid, graph, start, goal, checker, predictor, bounds, lam=lam,
                config=config, plan_checker=plan_checker, certified=certified,
                _avoiding=True)
            if again.certified or uncertified_rank(again) < uncertified_rank(best):
                return replace(again, source=again.source + ", avoiding weak cells"), pp_again
    if not ok:
        best = replace(best, reason="no certified path: " + best.reason)
    if ref is not None and refined is not None and gw is not None:
        if best.source == "refined":  # the refinement counts only if its legs certify
            pp = replace(pp, refinement=replace(
                ref, certified=bool(best.certified),
                reason=ref.reason + ("; waypoint legs certified" if best.certified
                                     else "; no candidate's legs certify")))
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

