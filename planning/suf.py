"""The SUF planner: graph search on the field, refinement, waypoints (paper section 3).

The planner
-----------
:func:`plan_path`: graph search on the (x, y) grid of the min-over-θ field
(:mod:`planning.graph`), CasADi refinement (:mod:`planning.refine`), waypoints by the rule
Δε > W of section 3 (:mod:`planning.waypoints`). :func:`plan_paper_paths` does it for λ = 0
(path a, the shortest) and λ > 0 (path b, the SUF path) on the paper's map.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from setfusion._typing import ArrayLike, FloatArray
from setfusion.errors import ValidationError
from setfusion.validation import check_finite_scalar, check_positive

from .cache import FieldCache
from .field import (
    FieldMeasure,
    GridSpec,
    SufField,
    compute_suf_field,
)
from .graph import (
    CollisionChecker,
    GraphPath,
    GridGraph,
    WorldCollisionChecker,
    build_grid_graph,
    path_objective,
    sensing_headings,
    shortest_path,
)
from .refine import RefineConfig, RefinementResult, refine_path
from .waypoints import WaypointConfig, WaypointPlan, place_waypoints

if TYPE_CHECKING:
    from setfusion.world.laser import LaserSensor
    from setfusion.world.maps import WorldMap
    from setfusion.world.odometry import OdometryErrorBounds

# --------------------------------------------------------------------------- planner
def default_odometry_bounds() -> OdometryErrorBounds:
    """Return the declared odometry bounds used when none are given (Nomad-200-like).

    2 % of distance plus 0.1 in, 0.05°/in heading drift while driving, 1 % of a turn plus
    0.25°, 0.1° of heading noise after a drive. The experiments pass their own.
    """
    from setfusion.world.odometry import OdometryErrorBounds

    return OdometryErrorBounds(distance_scale=0.02, distance_noise=0.1,
                               drift_per_inch=math.radians(0.05), turn_scale=0.01,
                               turn_noise=math.radians(0.25), heading_noise=math.radians(0.1))


@dataclass(frozen=True)
class PlannerConfig:
    """Every parameter of the SUF planner (documented defaults).

    Attributes
    ----------
    grid : GridSpec
        Field resolution (default 1 in × 1 in × 5°, the benchmark's).
    measure : FieldMeasure
        The field's scalar (default the largest semi-axis of the predicted location set).
    prior : PriorModel, optional
        The field's nominal prior (default :func:`default_prior`).
    robot_radius : float, optional
        Robot radius (in); default the map's, else 9 in.
    connectivity : {8, 16}
        Grid neighbourhood (16: king + knight moves).
    path_margin : float
        Clearance (in) beyond the robot radius kept by the planned path (graph and
        refinement). The robot moves on straight legs between waypoints; a path that touches
        an obstacle's corner at exactly the robot radius cannot be followed by straight legs
        between points of it, one with a margin δ can (a chord of an arc of radius r + δ stays
        at ≥ r over a length 2√(2(r + δ)δ)). Waypoint legs keep the same margin (checked with
        ``plan_checker``), so the "farthest admissible point" rule cannot make legs that
        graze obstacles at the bare robot radius.
    lam_suf : float
        λ of the SUF path (path b), in 1/in: J = length + λ ∫ f ds. On the paper map (default
        field) the optimal path stays in area A for λ ≤ 0.2 and goes through area B from
        λ = 0.5 on; the default 1.0 is well past the switch.
    refine : bool
        Run the CasADi refinement.
    refine_config : RefineConfig
        Its parameters.
    waypoints : WaypointConfig
        The waypoint rule's parameters.
    odometry : OdometryErrorBounds, optional
        Declared odometry bounds for Δε (default :func:`default_odometry_bounds`).
    """

    grid: GridSpec = field(default_factory=GridSpec)
    measure: FieldMeasure = field(default_factory=FieldMeasure)
    prior: Any = None
    robot_radius: float | None = None
    connectivity: int = 16
    path_margin: float = 2.0
    lam_suf: float = 1.0
    refine: bool = True
    refine_config: RefineConfig = field(default_factory=RefineConfig)
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)
    odometry: Any = None

    def __post_init__(self) -> None:
        if self.connectivity not in (8, 16):
            raise ValidationError(f"connectivity: expected 8 or 16, found {self.connectivity!r}")
        lam = check_finite_scalar(self.lam_suf, "lam_suf")
        if lam < 0:
            raise ValidationError(f"lam_suf: expected a number >= 0, found {lam}")
        if self.robot_radius is not None:
            check_positive(self.robot_radius, "robot_radius")
        check_positive(self.path_margin, "path_margin", strict=False)


@dataclass(frozen=True)
class PlannedPath:
    """A planned C-path and its waypoints.

    Attributes
    ----------
    lam : float
        λ used.
    graph : GraphPath
        The grid path.
    refinement : RefinementResult or None
        The refinement's outcome (``None`` if not run).
    path : ndarray, shape (m, 2)
        The final path (refined if accepted, else the graph path).
    objective, length, field_integral : float
        ``J = length + λ ∫ f ds`` of :attr:`path` by :func:`planning.graph.path_objective`.
    waypoints : WaypointPlan
        Where the robot localizes (section 3).
    timings : mapping of str to float
        Seconds: ``search``, ``refine``, ``waypoints``, ``total``.
    """

    lam: float
    graph: GraphPath
    refinement: RefinementResult | None
    path: FloatArray
    objective: float
    length: float
    field_integral: float
    waypoints: WaypointPlan
    timings: Mapping[str, float]


def plan_path(
    suf: SufField,
    graph: GridGraph,
    start: ArrayLike,
    goal: ArrayLike,
    checker: CollisionChecker,
    *,
    lam: float,
    config: PlannerConfig | None = None,
    plan_checker: CollisionChecker | None = None,
    sense_at_min: bool = False,
    on_stage: Callable[[str, str], None] | None = None,
) -> PlannedPath:
    """Plan one path: graph search, refinement, waypoints.

    Parameters
    ----------
    suf : SufField
        The field.
    graph : GridGraph
        The free grid graph (:func:`~planning.graph.build_grid_graph` on the field's grid,
        built with ``plan_checker``).
    start, goal : array_like, shape (3,) or (2,)
        Configurations (the start heading, if given, is the first waypoint's).
    checker : CollisionChecker
        Exact collision model at the robot radius (the default of ``plan_checker``).
    lam : float
        λ ≥ 0 (0: the shortest path).
    config : PlannerConfig, optional
        Parameters.
    plan_checker : CollisionChecker, optional
        Collision model at the robot radius plus ``config.path_margin`` (search, refinement
        and the waypoint legs); default ``checker``.
    sense_at_min : bool
        The robot turns at each waypoint to θ* = argmin_θ f before it scans (a partial
        field-of-view laser, :func:`planning.graph.sensing_headings`): the waypoint rule then
        counts the turn from θ* toward the next waypoint.
    on_stage : callable, optional
        ``on_stage(stage, detail)`` as the planner enters ``"searching the graph"`` and
        ``"refining the path"`` (detail ``"off"`` when ``config.refine`` is False), for
        progress displays.

    Returns
    -------
    PlannedPath

    Raises
    ------
    PlanningError
        Start/goal in collision or unreachable.
    """
    t0 = time.perf_counter()
    cfg = PlannerConfig() if config is None else config
    pc = checker if plan_checker is None else plan_checker
    f2 = suf.field2d()
    stage = on_stage if on_stage is not None else (lambda _s, _d: None)
    stage("searching the graph", f"{graph.n_nodes} nodes, λ = {lam:g}")
    gp = shortest_path(graph, start, goal, pc, cost_field=suf.min_over_theta(), lam=lam)
    t1 = time.perf_counter()
    ref = None
    path = gp.points
    stage("refining the path", "CasADi + IPOPT on the graph path's vertices" if cfg.refine
          else "off")
    if cfg.refine:
        ref = refine_path(gp.points, f2, lam, pc, config=cfg.refine_config)
        path = ref.path
    t2 = time.perf_counter()
    J, L, integ = path_objective(path, f2, lam)
    s = np.asarray(start, dtype=np.float64).ravel()
    odo = default_odometry_bounds() if cfg.odometry is None else cfg.odometry
    wp = place_waypoints(path, suf.component2d(cfg.waypoints.uncertainty), odo, pc,
                         theta_halfwidth=suf.component2d("theta_halfwidth"),
                         start_heading=float(s[2]) if s.shape[0] == 3 else None,
                         sensing_heading=(lambda q: sensing_headings(suf, q)) if sense_at_min
                         else None,
                         config=cfg.waypoints)
    t3 = time.perf_counter()
    return PlannedPath(lam=float(lam), graph=gp, refinement=ref, path=path, objective=J,
                       length=L, field_integral=integ, waypoints=wp,
                       timings={"search": t1 - t0, "refine": t2 - t1, "waypoints": t3 - t2,
                                "total": t3 - t0})


def sample_queries(
    graph: GridGraph,
    rng: np.random.Generator,
    n: int,
    *,
    min_distance: float = 0.0,
    max_tries: int = 1000,
) -> list[tuple[FloatArray, FloatArray]]:
    """Draw ``n`` connected start/goal pairs among the graph's nodes, ``min_distance`` apart.

    For benchmarks and tests of the planner on random maps.

    Parameters
    ----------
    graph : GridGraph
        The free grid graph (its nodes are free at the planner's radius).
    rng : numpy.random.Generator
        Source of randomness (seeded by the caller).
    n : int
        Pairs wanted.
    min_distance : float
        Least Euclidean distance between start and goal (in).
    max_tries : int
        Draws before giving up (fewer pairs are returned then).

    Returns
    -------
    list of (start, goal)
        Points (2,) of connected nodes.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = graph.n_nodes
    adj = coo_matrix((np.ones(graph.edge_u.shape[0]), (graph.edge_u, graph.edge_v)),
                     shape=(m, m))
    _, label = connected_components(adj, directed=False)
    out: list[tuple[FloatArray, FloatArray]] = []
    for _ in range(max_tries):
        if len(out) >= n or m < 2:
            break
        i, j = (int(v) for v in rng.integers(0, m, 2))
        a, b = graph.points[i], graph.points[j]
        if label[i] == label[j] and float(np.linalg.norm(b - a)) >= min_distance:
            out.append((a.copy(), b.copy()))
    return out


@dataclass(frozen=True)
class PaperPaths:
    """The paper's two C-paths from s to g (section 5, Figure 3).

    Attributes
    ----------
    field : SufField
        The field.
    graph : GridGraph
        The grid graph both searches used.
    shortest : PlannedPath
        Path a: λ = 0.
    suf : PlannedPath
        Path b: λ = ``config.lam_suf``.
    areas_visited : mapping of str to tuple of str
        For ``"shortest"`` and ``"suf"``: the named map areas each path enters.
    config : PlannerConfig
        Parameters used.
    timings : mapping of str to float
        Seconds: ``field``, ``graph``, ``shortest``, ``suf``, ``total``.
    """

    field: SufField
    graph: GridGraph
    shortest: PlannedPath
    suf: PlannedPath
    areas_visited: Mapping[str, tuple[str, ...]]
    config: PlannerConfig
    timings: Mapping[str, float]


def areas_entered(world: WorldMap, path: ArrayLike, *, min_length: float = 1.0) -> tuple[str, ...]:
    """Named areas of the map that a polyline runs through for at least ``min_length`` in."""
    import shapely

    line = shapely.LineString(np.asarray(path, dtype=np.float64))
    return tuple(name for name, poly in world.areas.items()
                 if line.intersection(poly).length >= min_length)


def plan_paper_paths(
    world: WorldMap,
    sensor: LaserSensor,
    *,
    config: PlannerConfig | None = None,
    start: str | ArrayLike = "s",
    goal: str | ArrayLike = "g",
    cache: FieldCache | None = None,
    use_cache: bool = True,
    progress: bool = False,
) -> PaperPaths:
    """Plan the shortest path (λ = 0, path a) and the SUF path (λ = ``lam_suf``, path b).

    Parameters
    ----------
    world : WorldMap
        The map (e.g. ``setfusion.world.maps.load_paper_map()``).
    sensor : LaserSensor
        The laser (e.g. ``setfusion.world.laser.paper_sensor()``).
    config : PlannerConfig, optional
        Parameters.
    start, goal : str or array_like
        Configuration names in ``world.configurations`` or poses (default ``"s"``, ``"g"``).
    cache : FieldCache, optional
        Field cache (default directory: ``$SETFUSION_CACHE`` or ``~/.cache/setfusion``).
    use_cache : bool
        Read/write the field cache.
    progress : bool
        Progress bar for the field.

    Returns
    -------
    PaperPaths

    Notes
    -----
    Paper section 5: path a (7 waypoints) crosses area A, path b (9 waypoints), the SUF
    planner's, area B. What this returns is computed, not imposed: ``areas_visited`` says where
    each path went and the waypoint counts are whatever the rule of section 3 gives.
    """
    t0 = time.perf_counter()
    cfg = PlannerConfig() if config is None else config
    s = world.configuration(start) if isinstance(start, str) else np.asarray(start, float)
    g = world.configuration(goal) if isinstance(goal, str) else np.asarray(goal, float)
    radius = (cfg.robot_radius if cfg.robot_radius is not None
              else (world.robot_radius if world.robot_radius is not None else 9.0))
    checker = WorldCollisionChecker(world, radius)
    pc = WorldCollisionChecker(world, radius + cfg.path_margin)
    suf = compute_suf_field(world, sensor, cfg.grid, cfg.prior, robot_radius=radius,
                            measure=cfg.measure, cache=cache, use_cache=use_cache,
                            progress=progress, checker=checker)
    t1 = time.perf_counter()
    graph = build_grid_graph(suf.xs, suf.ys, pc, connectivity=cfg.connectivity,
                             free=suf.free & (suf.clearance >= pc.radius),
                             clearance=suf.clearance)
    t2 = time.perf_counter()
    a = plan_path(suf, graph, s, g, checker, lam=0.0, config=cfg, plan_checker=pc)
    t3 = time.perf_counter()
    b = plan_path(suf, graph, s, g, checker, lam=cfg.lam_suf, config=cfg, plan_checker=pc)
    t4 = time.perf_counter()
    visited = {"shortest": areas_entered(world, a.path), "suf": areas_entered(world, b.path)}
    return PaperPaths(field=suf, graph=graph, shortest=a, suf=b, areas_visited=visited,
                      config=cfg, timings={"field": t1 - t0, "graph": t2 - t1,
                                           "shortest": t3 - t2, "suf": t4 - t3,
                                           "total": t4 - t0})
