"""From a config to a finished run: setup, tracking, outputs.

Build the world, the sensor, the path and the localizer, run the tracker, write the outputs.

* :func:`prepare` — everything a run needs that does not depend on the seed (the map, the
  sensor, the declared bounds, the waypoints from the planner or the config);
* :func:`simulate` — one seeded run of the tracker on a prepared setup;
* :func:`run_experiment` — :func:`prepare` + :func:`simulate` + the outputs of
  :mod:`experiments.report` and :mod:`experiments.plotting` in a directory; a failed run still
  writes ``run.json`` with where and why.

Notes
-----
Paper: section 5 (the experiments) and section 3 (the path tracker).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import sys
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from setfusion._typing import FloatArray, Pose
from setfusion.errors import ConfigError, SetFusionError
from setfusion.world.laser import LaserSensor, paper_sensor
from setfusion.world.loader import load_map
from setfusion.world.maps import WorldMap, load_paper_map
from setfusion.world.odometry import OdometryErrorBounds

from .checkpoint import LegCheckpoint, journal_provenance, leg_line, resume_checkpoints
from .config import (
    ExperimentConfig,
    SensorConfig,
    check_against_world,
    config_to_yaml,
    pose_of,
    shipped_map_names,
)
from .localizers import Localizer, cestimator_config, make_localizer
from .monitor import SafetyMonitor
from .persist import append_jsonl, atomic_write_text, read_jsonl
from .provenance import ResumeError, provenance
from .records import TrackerResult, WaypointRecord
from .report import clean_json, package_versions, record_dict, write_json, write_run_outputs
from .robot import OdometryErrorModel, SimulatedRobot
from .tracker import PathTracker


@dataclass(frozen=True)
class Setup:
    """The seed-independent part of a run.

    Attributes
    ----------
    config : ExperimentConfig
        The config (its ``sensor`` section filled with the sensor actually used).
    world : WorldMap
        The map.
    sensor : LaserSensor
        The laser.
    bounds : OdometryErrorBounds
        The declared odometry bounds.
    errors : OdometryErrorModel
        The true odometry error model.
    waypoints : ndarray, shape (m, 2)
        The path's waypoints (s first, g last).
    start_pose : ndarray, shape (3,)
        The robot's initial true configuration.
    path_info : dict
        Where the waypoints came from (kind, planner timings, areas visited).
    sensing_headings : ndarray, shape (m,), optional
        The heading (rad) the robot turns to at each waypoint before it scans: with a partial
        field-of-view laser θ* = argmin_θ f at the waypoint, or for explicit waypoints the
        config's heading where given (:func:`waypoint_headings`). NaN, or ``None`` for all:
        it scans at its arrival heading.
    """

    config: ExperimentConfig
    world: WorldMap
    sensor: LaserSensor
    bounds: OdometryErrorBounds
    errors: OdometryErrorModel
    waypoints: FloatArray
    start_pose: Pose
    path_info: dict[str, Any] = field(default_factory=dict)
    sensing_headings: FloatArray | None = None


FULL_CIRCLE_FOV_RTOL: float = 1e-12
"""Relative tolerance under which a field of view counts as the full circle 2π."""


def partial_fov(sensor: LaserSensor) -> bool:
    """Whether the laser sees less than the full circle (the field then depends on θ)."""
    return sensor.fov < 2.0 * math.pi * (1.0 - FULL_CIRCLE_FOV_RTOL)


StageCallback = Callable[[str, str], None]
"""``on_stage(stage, detail)``: a run entering a stage (:data:`STAGES`), for progress displays."""

PLANNING_STAGES = ("searching the graph", "refining the path", "certifying the legs")
"""The planner's stages (:func:`planning.suf.plan_path`'s graph search and refinement, then
the certified planner's leg certificates); a stage that is switched off is still reported,
with the key that switches it ("off: path.planner.refine is false")."""

STAGES = ("computing the field", *PLANNING_STAGES, "tracking", "writing outputs")
"""The stages a run reports through ``on_stage``, in order (numba's compilation, which happens
on a first run inside any of them, is reported by the CLI itself)."""


def _stage(on_stage: StageCallback | None, stage: str, detail: str = "") -> None:
    if on_stage is not None:
        on_stage(stage, detail)


# ----------------------------------------------------------------------------- building
def load_world(config: ExperimentConfig) -> WorldMap:
    """The config's map: ``"paper"`` (shipped) or a map file."""
    if config.map == "paper":
        return load_paper_map()
    if config.map in shipped_map_names():
        from importlib import resources

        ref = resources.files("setfusion.world") / "maps" / f"{config.map}.yaml"
        return load_map(Path(str(ref)))
    try:
        return load_map(config.map, config.map_options.to_options())
    except SetFusionError as exc:  # the map loader's message already names the file
        raise ConfigError(f"{config.name}: map: {exc}") from None


def build_sensor(config: ExperimentConfig) -> LaserSensor:
    """``paper_sensor()`` with the config's overrides."""
    import dataclasses

    try:
        return dataclasses.replace(paper_sensor(), **config.sensor.overrides())
    except SetFusionError as exc:
        raise ConfigError(f"{config.name}: sensor: {exc}") from None


def declared_bounds(config: ExperimentConfig) -> OdometryErrorBounds:
    """The declared odometry bounds of the config."""
    return config.odometry.declared.to_bounds()


def planner_config(config: ExperimentConfig) -> Any:
    """The ``planning.suf.PlannerConfig`` of the config's ``path.planner`` section."""
    from planning.field import GridSpec
    from planning.suf import PlannerConfig as SufPlannerConfig

    p = config.path.planner
    kwargs: dict[str, Any] = {
        "grid": GridSpec(dx=p.resolution_xy, dy=p.resolution_xy,
                         dtheta_deg=p.resolution_theta_deg),
        "refine": p.refine,
        "robot_radius": config.robot.radius,
        "odometry": declared_bounds(config),
    }
    if p.weight is not None:
        kwargs["lam_suf"] = p.weight
    if p.path_margin is not None:
        kwargs["path_margin"] = p.path_margin
    kwargs.update(p.planning_overrides())
    try:
        return SufPlannerConfig(**kwargs)
    except SetFusionError as exc:
        raise ConfigError(f"{config.name}: path.planner: {exc}") from None


def plan_key(config: ExperimentConfig) -> str:
    """What the field and graph depend on (map, sensor, robot, declared bounds, planner, ends)."""
    parts = {
        "map": config.map,
        "map_options": config.map_options.model_dump(),
        "sensor": config.sensor.model_dump(),
        "radius": config.robot.radius,
        "declared": config.odometry.declared.model_dump(),
        "planner": config.path.planner.model_dump(),
        "start": config.path.start,
        "goal": config.path.goal,
    }
    return repr(sorted(parts.items()))


def _planning_error(config: ExperimentConfig, exc: Exception, margin: float) -> ConfigError:
    """A planner failure as the user's keys: the robot radius and the margin, separately."""
    reason = getattr(exc, "reason", "")
    r = config.robot.radius
    disk = (f"a robot of radius {r:g} in (robot.radius) keeping a margin of {margin:g} in "
            f"(path.planner.path_margin)")
    if reason == "unreachable":
        return ConfigError(
            f"{config.name}: path.goal: expected a goal reachable from path.start, found none "
            f"for {disk} on the planner's grid (path.planner.resolution_xy "
            f"{config.path.planner.resolution_xy:g} in); lower the margin or refine the grid"
        )
    which = "start" if reason.startswith("start") else "goal"
    if reason.endswith("in_collision"):
        return ConfigError(
            f"{config.name}: path.{which}: expected a free configuration for {disk}, found one "
            f"in collision"
        )
    return ConfigError(f"{config.name}: path.{which}: {exc}")


def _certify_planned(config: ExperimentConfig, world: WorldMap, sensor: LaserSensor,
                     entry: dict[str, Any], planned: Any, s: Any, g: Any, checker: Any,
                     cfg: Any) -> tuple[Any, Any]:
    """The certified planner on an already planned path (``path.planner.certified``).

    Returns the certified path and the planner's record, whose refinement is accepted only if
    the refined waypoints certify (:func:`planning.certified.plan_certified`).
    """
    from planning.certified import CertifiedPlannerConfig, plan_certified, predicted_sets
    from planning.certify import CertifyConfig

    bounds = declared_bounds(config)
    init = config.localization.initial
    pred = predicted_sets(world, sensor, estimator=cestimator_config(config, bounds))
    ccfg = CertifiedPlannerConfig(initial_radius=init.position_radius,
                                  initial_halfwidth=init.heading_halfwidth,
                                  certify=CertifyConfig(step=config.monitor.step))
    return plan_certified(world, entry["field"], entry["graph"], s, g, checker, pred, bounds,
                          lam=planned.lam, config=cfg, certified=ccfg, planned=planned)


def certify_user_waypoints(config: ExperimentConfig, world: WorldMap,
                           sensor: LaserSensor) -> Any:
    """Certify each leg of the config's ``path.waypoints`` as given, under the predicted sets.

    The set at the first waypoint is the configured initial set; at every later one, the
    set the estimator is predicted to hold there, from the set maintained over the leg that
    arrives (:func:`planning.certified.predicted_sets`). Legs are
    not repaired (``max_repairs = 0``): the user's waypoints are the user's. Both ways are
    certified, as the tracker follows them there and back
    (:func:`planning.certified.certify_round_trip`).

    Returns
    -------
    planning.certified.CertifiedPath
        Waypoints, one certificate per leg, and the first uncertified leg in ``reason``.
    """
    from planning.certified import CertifiedPlannerConfig, certify_round_trip, predicted_sets
    from planning.certify import CertifyConfig
    from planning.graph import WorldCollisionChecker

    bounds = declared_bounds(config)
    init = config.localization.initial
    pred = predicted_sets(world, sensor, estimator=cestimator_config(config, bounds))
    ccfg = CertifiedPlannerConfig(initial_radius=init.position_radius,
                                  initial_halfwidth=init.heading_halfwidth, max_repairs=0,
                                  certify=CertifyConfig(step=config.monitor.step))
    given = [list(w) for w in config.path.waypoints or []]
    heading = math.radians(given[0][2]) if given and len(given[0]) > 2 else None
    wp = np.array([w[:2] for w in given], dtype=float)
    return certify_round_trip(world, wp, pred, bounds, config.robot.radius,
                              WorldCollisionChecker(world, config.robot.radius),
                              start_heading=heading, config=ccfg)


def plan_config_path(
    config: ExperimentConfig,
    world: WorldMap,
    sensor: LaserSensor,
    *,
    cache: dict[str, Any] | None = None,
    progress: bool = False,
    on_stage: StageCallback | None = None,
    executor: Any = None,
) -> tuple[FloatArray, dict[str, Any], Any]:
    """Plan the config's path (``shortest``: λ = 0; ``suf``: λ = the SUF weight).

    The field and its graph are computed once per :func:`plan_key` (``cache``) and shared by
    both kinds; each path is planned with the general ``planning.suf.plan_path`` between the
    config's start and goal (named or ``[x, y, heading_deg]``). ``on_stage`` is told when
    the field is computed (with its size) and when the path is planned. ``executor`` (a Dask
    client, a ``concurrent.futures`` executor) computes the field's tiles
    (:func:`planning.field.compute_suf_field`); the field is the same either way.

    Returns
    -------
    waypoints : ndarray, shape (m, 2)
        The planned waypoints.
    info : dict
        Kind, waypoint count and reasons, length, λ, areas visited, timings; with a partial
        field-of-view laser also ``sensing_headings`` (rad, one per waypoint: θ* there).
    planned : planning.suf.PlannedPath
        The planner's full record (graph path, refinement, waypoints).

    Raises
    ------
    ConfigError
        Start or goal in collision or unreachable, naming the robot radius and the margin.
    """
    from planning.errors import PlanningError
    from planning.graph import WorldCollisionChecker, build_grid_graph
    from planning.suf import areas_entered, compute_suf_field, plan_path

    cfg = planner_config(config)
    store = cache if cache is not None else {}
    key = plan_key(config)
    radius = config.robot.radius
    checker = WorldCollisionChecker(world, radius)
    pc = WorldCollisionChecker(world, radius + cfg.path_margin)
    t0 = time.perf_counter()
    if key not in store:
        g = cfg.grid
        x0, y0, x1, y1 = world.boundary.bounds
        cells = (math.ceil((x1 - x0) / g.dx) * math.ceil((y1 - y0) / g.dy)
                 * round(360.0 / g.dtheta_deg))  # x · y · θ grid cells (before the free mask)
        _stage(on_stage, "computing the field",
               f"about {cells} cells (x * y * theta); read from the field cache if computed before")
        suf = compute_suf_field(world, sensor, cfg.grid, cfg.prior, robot_radius=radius,
                                measure=cfg.measure, use_cache=config.path.planner.cache,
                                progress=progress, checker=checker, executor=executor)
        graph = build_grid_graph(suf.xs, suf.ys, pc, connectivity=cfg.connectivity,
                                 free=suf.free & (suf.clearance >= pc.radius),
                                 clearance=suf.clearance)
        store[key] = {"field": suf, "graph": graph, "field_seconds": time.perf_counter() - t0}
    entry = store[key]
    kind = config.path.kind
    if kind not in entry:
        lam = 0.0 if kind == "shortest" else cfg.lam_suf
        s, g = pose_of(config, "start", world), pose_of(config, "goal", world)
        try:
            planned = plan_path(entry["field"], entry["graph"], s, g, checker, lam=lam,
                                config=cfg, plan_checker=pc, sense_at_min=partial_fov(sensor),
                                on_stage=lambda st, d: _stage(
                                    on_stage, st, f"{kind} path: " + (
                                        "off: path.planner.refine is false" if d == "off"
                                        else d)))
        except PlanningError as exc:
            raise _planning_error(config, exc, cfg.path_margin) from exc
        wp = np.asarray(planned.waypoints.waypoints, dtype=float)[:, :2].copy()
        extra: dict[str, Any] = {}
        if config.path.planner.certified:  # legs certified under the predicted sets
            _stage(on_stage, "certifying the legs",
                   f"{kind} path: {planned.waypoints.waypoints.shape[0] - 1} legs under the "
                   "predicted sets")
            cp, planned = _certify_planned(config, world, sensor, entry, planned, s, g, checker,
                                           cfg)
            wp = np.asarray(cp.waypoints, dtype=float)[:, :2].copy()
            extra["certification"] = cp.to_dict()
        else:
            _stage(on_stage, "certifying the legs", "off: path.planner.certified is false")
        if planned.refinement is not None:  # status, accepted, both objectives, reason, time
            extra["refinement"] = planned.refinement.to_dict()
        info = {
            "kind": kind,
            "n_waypoints": int(wp.shape[0]),
            "length": float(planned.length),
            "lambda": float(planned.lam),
            "areas_visited": list(areas_entered(world, planned.path)),
            "reasons": list(planned.waypoints.reasons),
            "field_seconds": entry["field_seconds"],
            "planner_seconds": float(planned.timings["total"]),
            **extra,
        }
        if partial_fov(sensor):
            from planning.graph import sensing_headings

            # θ* = argmin_θ f(x, y, θ) at each waypoint: the heading the planner assumed
            info["sensing_headings"] = [float(h) for h in sensing_headings(entry["field"], wp)]
        entry[kind] = (wp, info, planned)
    wp, info, planned = entry[kind]
    return wp.copy(), dict(info), planned


HEADING_SOURCES = ("config", "field", "arrival")
"""Where a user waypoint's sensing heading comes from (``path.heading_sources`` in run.json):
the config's ``[x, y, heading_deg]``, the least predicted uncertainty over the heading grid, or
none (a full-circle laser scans at its arrival heading)."""


HEADING_TIE_RTOL = 1e-9
"""Two headings' field values within this (relative, at least absolute) are equal."""


def least_uncertain_headings(config: ExperimentConfig, world: WorldMap, sensor: LaserSensor,
                             points: FloatArray) -> FloatArray:
    """θ*(x, y) = argmin_k f(x, y, θ_k) at each point, over the planner's heading grid.

    Parameters
    ----------
    config : ExperimentConfig
        Its ``path.planner`` gives the heading grid θ_k = k·dθ (``resolution_theta_deg``) and
        the field's prior and measure.
    world, sensor : WorldMap, LaserSensor
        The map and the laser.
    points : ndarray, shape (m, 2)
        Positions (in).

    Returns
    -------
    ndarray, shape (m,)
        Headings (rad); the first of equal minima (equal within :data:`HEADING_TIE_RTOL`:
        symmetric scenes give exact ties, which the prediction's rounding, about 1e-14, would
        otherwise break at random).

    Notes
    -----
    f is the planner's field at the exact point (not its nearest grid cell): the estimator's
    predicted fused set for the ideal scan from (x, y, θ) and the field's prior
    (:func:`setfusion.estimator.prediction.predict_uncertainty`), reduced by the field's
    measure, f = base + w_θ σθ (:class:`planning.field.FieldMeasure`). It is the rule the
    planner applies at its own waypoints (:func:`planning.graph.sensing_headings`), evaluated
    at the point itself.
    """
    from setfusion.estimator.prediction import predict_uncertainty

    cfg = planner_config(config)
    thetas = np.arange(round(360.0 / cfg.grid.dtheta_deg)) * math.radians(cfg.grid.dtheta_deg)
    m, n = points.shape[0], thetas.shape[0]
    poses = np.column_stack([np.repeat(points, n, axis=0), np.tile(thetas, m)])
    pu = predict_uncertainty(world, sensor, poses, cfg.prior)
    f = cfg.measure.combine(pu.area, pu.max_semi_axis, pu.theta_halfwidth).reshape(m, n)
    low = f.min(axis=1, keepdims=True)
    tie = f <= low + HEADING_TIE_RTOL * np.maximum(1.0, np.abs(low))  # equal up to rounding
    return thetas[np.argmax(tie, axis=1)]  # θ* = the first k with f(x, y, θ_k) = min


def waypoint_headings(config: ExperimentConfig, world: WorldMap,
                      sensor: LaserSensor) -> tuple[FloatArray | None, list[str]]:
    """The sensing heading of each of ``path.waypoints`` and where it comes from.

    A waypoint ``[x, y, heading_deg]`` keeps its heading. A waypoint ``[x, y]`` gets the heading
    of least predicted uncertainty (:func:`least_uncertain_headings`) with a laser under 360°,
    and none (NaN: the arrival heading) with a full-circle laser.

    Returns
    -------
    headings : ndarray, shape (m,), or None
        Radians, NaN for none; ``None`` when no waypoint has one.
    sources : list of str
        One of :data:`HEADING_SOURCES` per waypoint.
    """
    wps = config.path.waypoints or []
    given = np.array([math.radians(w[2]) if len(w) == 3 else math.nan for w in wps])
    heads = given.copy()
    missing = np.isnan(given)
    if partial_fov(sensor) and missing.any():
        pts = np.array([w[:2] for w in wps], dtype=float)[missing]
        heads[missing] = least_uncertain_headings(config, world, sensor, pts)
    sources = ["config" if not g else ("field" if not np.isnan(h) else "arrival")
               for g, h in zip(missing, heads, strict=True)]
    if np.isnan(heads).all():
        return None, sources
    return heads, sources


PathCache = dict[str, dict[str, Any]]
"""Fields, graphs and planned paths keyed by :func:`plan_key` (plan once, share)."""



def prepare(
    config: ExperimentConfig,
    *,
    path_cache: PathCache | None = None,
    waypoints: FloatArray | None = None,
    sensing_headings: FloatArray | None = None,
    progress: bool = False,
    on_stage: StageCallback | None = None,
    executor: Any = None,
) -> Setup:
    """Build everything seed-independent: map, sensor, bounds, error model and waypoints.

    Parameters
    ----------
    config : ExperimentConfig
        A validated config.
    path_cache : dict, optional
        Planned paths shared between configs (filled on the first call).
    waypoints : ndarray, optional
        Use these waypoints instead of planning (e.g. a sweep's workers).
    sensing_headings : ndarray, optional
        With ``waypoints``: their sensing headings (see :class:`Setup`).
    progress : bool
        Progress bar while the planner computes its field.
    on_stage : callable, optional
        Told when the field is computed and the path planned (:data:`STAGES`).
    executor : object, optional
        Computes the field's tiles (a Dask client; :func:`plan_config_path`).

    Raises
    ------
    ConfigError
        Missing map, bad sensor values, unknown start/goal, a waypoint in collision, a goal
        the planner cannot reach.
    """
    world = load_world(config)
    check_against_world(config, world)
    sensor = build_sensor(config)
    bounds = declared_bounds(config)
    errors = OdometryErrorModel.from_config(config.odometry.true, bounds)
    info: dict[str, Any] = {"kind": config.path.kind}
    heads = None if sensing_headings is None else np.asarray(sensing_headings, dtype=float)
    if waypoints is not None:
        wp = np.asarray(waypoints, dtype=float)
        info["n_waypoints"] = int(wp.shape[0])
    elif config.path.kind == "waypoints":
        wp = np.array([w[:2] for w in config.path.waypoints or []], dtype=float)
        info["n_waypoints"] = int(wp.shape[0])
        heads, sources = waypoint_headings(config, world, sensor)
        if heads is not None:
            info["sensing_headings"] = [float(h) for h in heads]  # NaN: the arrival heading
            info["heading_sources"] = sources
    else:
        store = path_cache if path_cache is not None else {}
        wp, info, _ = plan_config_path(config, world, sensor, cache=store, progress=progress,
                                       on_stage=on_stage, executor=executor)
        if "sensing_headings" in info:
            heads = np.asarray(info["sensing_headings"], dtype=float)
    start = config.path.start
    if config.path.kind != "waypoints" and (not isinstance(start, str)
                                            or start in world.configurations):
        start_pose = pose_of(config, "start", world)
    else:
        heading = math.atan2(wp[1, 1] - wp[0, 1], wp[1, 0] - wp[0, 0])
        start_pose = np.array([wp[0, 0], wp[0, 1], heading])
    in_degrees = config.sensor.fov_deg is not None  # resolved in the unit the user wrote
    resolved = config.model_copy(
        update={
            "sensor": SensorConfig(
                n_beams=sensor.n_beams,
                fov_deg=config.sensor.fov_deg if in_degrees else None,
                fov=None if in_degrees else sensor.fov,
                max_range=sensor.max_range,
                range_error=sensor.range_error,
                bearing_error=sensor.bearing_error,
                range_bias=sensor.range_bias,
                bearing_bias=sensor.bearing_bias,
            )
        }
    )
    return Setup(resolved, world, sensor, bounds, errors, wp, start_pose, info, heads)


def simulate(
    setup: Setup,
    *,
    seed: int | None = None,
    legs: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_leg: Callable[[int, list[WaypointRecord]], None] | None = None,
    localizer: Localizer | None = None,
    on_checkpoint: Callable[[LegCheckpoint], None] | None = None,
    resume_from: Sequence[LegCheckpoint] = (),
) -> TrackerResult:
    """One seeded run of the tracker on ``setup`` (seed and legs default to the config's).

    ``on_leg(leg, records)`` is called after every leg (incremental outputs), then
    ``on_checkpoint(checkpoint)`` with the state a resumed run continues from. ``resume_from``
    holds the checkpoints of legs 1..k of an earlier run of the same setup and seed: the run
    continues with leg k + 1 from the last one (:meth:`PathTracker.run`). ``localizer``
    replaces the config's (:func:`experiments.localizers.make_localizer`), e.g. a baseline
    built with options the config does not expose.
    """
    cfg = setup.config
    robot = SimulatedRobot(
        world=setup.world,
        sensor=setup.sensor,
        pose=setup.start_pose,
        errors=setup.errors,
        radius=cfg.robot.radius,
        seed=cfg.seed if seed is None else seed,
    )
    delay = None
    if cfg.delay.distance > 0.0 or cfg.delay.fraction > 0.0:
        delay = cfg.delay.distance_on
    loc = make_localizer(setup) if localizer is None else localizer
    tracker = PathTracker(robot, loc, setup.waypoints, delay, progress, on_leg=on_leg,
                          sensing_headings=setup.sensing_headings, monitor=make_monitor(setup),
                          on_checkpoint=on_checkpoint)
    return tracker.run(cfg.legs if legs is None else legs, resume=resume_from)


def make_monitor(setup: Setup) -> SafetyMonitor | None:
    """The config's safety monitor (recording only when off; ``None`` off with the EKF)."""
    from planning.certify import CertifyConfig

    mon = setup.config.monitor
    if not mon.enabled and setup.config.localization.kind == "ekf":
        return None
    return SafetyMonitor(setup.bounds, enabled=mon.enabled, max_relocalize=mon.max_relocalize,
                         max_intermediate=mon.max_intermediate, min_leg=mon.min_leg,
                         certify=CertifyConfig(step=mon.step))


# ----------------------------------------------------------------------------- a whole run
@dataclass(frozen=True)
class RunOutcome:
    """What :func:`run_experiment` produced.

    Attributes
    ----------
    status : str
        ``completed``, ``collided`` or ``failed``.
    out_dir : Path
        The run's directory.
    result : TrackerResult or None
        The tracker's result (``None`` if the run failed before tracking).
    setup : Setup or None
        The setup (``None`` if preparing failed).
    files : dict of str to Path
        Files written.
    """

    status: str
    out_dir: Path
    result: TrackerResult | None
    setup: Setup | None
    files: dict[str, Path]


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _where_from_traceback(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    f = frames[-1]
    return f"{Path(f.filename).name}:{f.lineno} in {f.name}"


def path_label(config: ExperimentConfig) -> str:
    """The paper's name of the path: ``a`` (shortest), ``b`` (SUF), else ``waypoints``."""
    return {"shortest": "a", "suf": "b"}.get(config.path.kind, "waypoints")


LEGS_FILE = "legs.jsonl"
"""Per-leg journal of a run, one JSON line per finished leg (written as the run goes): the
leg's records as in ``summary.json`` and the checkpoint ``--resume`` continues from
(:mod:`experiments.checkpoint`)."""


def run_provenance(config: ExperimentConfig, config_text: str) -> dict[str, Any]:
    """What a run's journal lines belong to (:func:`experiments.checkpoint.journal_provenance`)."""
    return journal_provenance(config_text, config.model_dump(mode="json"), config.seed,
                      package_versions())


def _finished(out: Path, config_text: str) -> dict[str, Any] | None:
    """The ``run.json`` of a finished run of the same resolved config in ``out``, if any."""
    run_file, cfg_file = out / "run.json", out / "config.resolved.yaml"
    if not (run_file.is_file() and cfg_file.is_file()):
        return None
    try:
        run = json.loads(run_file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    same = cfg_file.read_text(encoding="utf-8") == config_text
    return run if same and run.get("status") in ("completed", "collided", "halted_safely") else None


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | Path,
    *,
    path_cache: PathCache | None = None,
    setup: Setup | None = None,
    progress: Callable[[int, int], None] | None = None,
    figures: bool | None = None,
    argv: list[str] | None = None,
    resume: bool = False,
    on_stage: StageCallback | None = None,
    field_progress: bool = False,
    on_tracking: Callable[[int, int], None] | None = None,
    executor: Any = None,
) -> RunOutcome:
    """Run one experiment and write its outputs in ``out_dir``, as it goes.

    Writes ``config.resolved.yaml`` and ``run.json`` first (status ``running``), one line of
    ``legs.jsonl`` per finished leg (``run.json`` is then replaced atomically with the legs
    done), and at the end ``summary.json``, ``timings.json``, ``table.md``, ``table.csv``,
    the figures and the final ``run.json``. A run killed at any point keeps its config, its
    finished legs and a ``run.json`` saying how far it got.

    Parameters
    ----------
    resume : bool
        Continue the run in ``out_dir``: a finished run of the same resolved config is not
        repeated (its outcome is returned with ``result=None``); an unfinished one continues
        from the checkpoint of the last complete line of ``legs.jsonl`` (a torn last line is
        skipped), without running the journalled legs again, and ends with exactly the legs
        and ``summary.json`` of an uninterrupted run. A journal of another config, seed or
        package versions, or an altered one, is refused before anything is written
        (:class:`~experiments.provenance.ResumeError`).
    on_stage : callable, optional
        Told as the run enters each of :data:`STAGES` (progress displays).
    field_progress : bool
        A progress bar (cells/s) while the planner computes its field.
    on_tracking : callable, optional
        ``on_tracking(total, done)``, told as tracking starts: the waypoint visits the run makes
        in all (legs × visits per leg) and those already done (a resumed run), so that a
        progress display can show a total; ``progress(leg, waypoint)`` then follows each visit.
    executor : object, optional
        Computes the field's tiles (a Dask client; :func:`plan_config_path`).

    Raises
    ------
    ConfigError
        A config problem found while preparing (``run.json`` is written first).
    ResumeError
        On ``resume``, a journal that is not this run's (nothing in ``out_dir`` is changed).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {"run": out / "run.json"}
    started = _now()
    t0 = time.perf_counter()
    run: dict[str, Any] = {
        "name": config.name,
        "seed": config.seed,
        "paper_test": config.paper_test,
        "command": argv if argv is not None else list(sys.argv),
        "start_time": started,
        "versions": package_versions(),
        "provenance": provenance(),
        "status": "running",
        "legs_done": 0,
    }
    result: TrackerResult | None = None
    stage = "prepare"
    try:
        if setup is None:
            setup = prepare(config, path_cache=path_cache, progress=field_progress,
                            on_stage=on_stage, executor=executor)
        config_text = config_to_yaml(setup.config)
        prov = run_provenance(setup.config, config_text)
        legs_file = out / LEGS_FILE
        restored: list[LegCheckpoint] = []
        if resume:
            done = _finished(out, config_text)
            if done is not None:
                return RunOutcome(str(done["status"]), out, None, setup, {
                    "run": files["run"], "config": out / "config.resolved.yaml"})
            stage = "resume"
            restored = resume_checkpoints(read_jsonl(legs_file), prov, legs_file, config.name)
            run["resumed_from_leg"] = len(restored)
        if not restored:
            legs_file.unlink(missing_ok=True)
        files["config"] = atomic_write_text(out / "config.resolved.yaml", config_text)
        run["path"] = setup.path_info
        run["legs_done"] = len(restored)
        write_json(files["run"], run)
        files["legs"] = legs_file

        def on_checkpoint(cp: LegCheckpoint) -> None:
            records = clean_json([record_dict(r) for r in cp.records])
            append_jsonl(legs_file, leg_line(records, cp, prov))
            run["legs_done"] = cp.leg
            write_json(files["run"], run)

        stage = "track"
        _stage(on_stage, "tracking",
               f"{config.legs} legs over {setup.waypoints.shape[0]} waypoints"
               + (f", resumed after leg {len(restored)}" if restored else ""))
        if on_tracking is not None:
            per_leg = max(setup.waypoints.shape[0] - 1, 0)
            on_tracking(config.legs * per_leg, len(restored) * per_leg)
        result = simulate(setup, progress=progress, on_checkpoint=on_checkpoint,
                          resume_from=restored)
        stage = "report"
        _stage(on_stage, "writing outputs", str(out))
        files.update(
            write_run_outputs(
                out,
                result,
                name=config.name,
                seed=config.seed,
                paper_test=config.paper_test,
                path_label=path_label(config),
                tables=config.output.table,
            )
        )
        if config.output.figures if figures is None else figures:
            from .plotting import save_run_figures

            files.update(
                save_run_figures(
                    out, setup.world, result, title=config.name, fmt=config.output.figure_format,
                    robot_radius=config.robot.radius,
                )
            )
        run.update(
            status=result.status,
            reason=result.reason,
            where=result.where,
            legs_completed=result.legs_completed,
            solver_fallbacks=result.solver_fallbacks,
            path=setup.path_info,
        )
    except ResumeError:
        raise  # refused before anything was written: the journal and run.json stay as they are
    except Exception as exc:
        run.update(
            status="failed",
            reason=f"{type(exc).__name__}: {exc}",
            where={"stage": stage, "code": _where_from_traceback(exc)},
        )
        if setup is not None:
            run["path"] = setup.path_info
        run.update(end_time=_now(), wall_seconds=time.perf_counter() - t0)
        write_json(files["run"], run)
        raise
    run.update(end_time=_now(), wall_seconds=time.perf_counter() - t0)
    write_json(files["run"], run)
    return RunOutcome(run["status"], out, result, setup, files)


def plan_record(planned: Any, info: Mapping[str, Any]) -> dict[str, Any]:
    """The planned path as JSON-ready data: path, waypoints and reasons, refinement record."""
    ref = planned.refinement
    wp = planned.waypoints
    return {
        **dict(info),
        "objective": float(planned.objective),
        "field_integral": float(planned.field_integral),
        "path": np.asarray(planned.path)[:, :2],
        "graph_path": np.asarray(planned.graph.points)[:, :2],
        "waypoints": [
            {"index": i, "x": float(w[0]), "y": float(w[1]), "heading": float(w[2]),
             "arclength": float(wp.arclength[i]), "reason": wp.reasons[i]}
            for i, w in enumerate(np.asarray(wp.waypoints))
        ],
        "refinement": None if ref is None else {
            "accepted": bool(ref.accepted),
            "reason": ref.reason,
            "solver_status": ref.solver_status,
            "iterations": int(ref.iterations),
            "objective_before": float(ref.objective_before),
            "objective_after": float(ref.objective_after),
            "length_before": float(ref.length_before),
            "length_after": float(ref.length_after),
            "seconds": float(ref.time),
            "rounds": int(ref.rounds),
            "certified": ref.certified,
        },
        "timings": dict(planned.timings),
    }


def plan_only(config: ExperimentConfig, out_dir: str | Path, *, figure: bool = True,
              progress: bool = False, on_stage: StageCallback | None = None,
              executor: Any = None) -> dict[str, Path]:
    """Plan the config's path without running it; write ``plan.json`` and ``plan.png``.

    ``executor`` computes the field's tiles (a Dask client; :func:`plan_config_path`).

    With ``path.kind: waypoints`` nothing is planned: each of the user's legs is certified as
    given (:func:`certify_user_waypoints`, no repair) and ``plan.json`` holds the legs'
    certificates; no figure is written.

    Raises
    ------
    ConfigError
        Any problem of :func:`prepare`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world = load_world(config)
    check_against_world(config, world)
    sensor = build_sensor(config)
    if config.path.kind == "waypoints":
        cp = certify_user_waypoints(config, world, sensor)
        xy = np.asarray(cp.waypoints)[:, :2]
        files = {"config": atomic_write_text(out / "config.resolved.yaml", config_to_yaml(config))}
        files["plan"] = out / "plan.json"
        write_json(files["plan"], {
            "kind": "waypoints", "n_waypoints": int(xy.shape[0]),
            "length": float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))),
            "waypoints": [{"index": i, "x": float(w[0]), "y": float(w[1])}
                          for i, w in enumerate(xy)],
            "certification": cp.to_dict()})
        return files
    cache: PathCache = {}
    _, info, planned = plan_config_path(config, world, sensor, cache=cache, progress=progress,
                                        on_stage=on_stage, executor=executor)
    files = {"config": atomic_write_text(out / "config.resolved.yaml", config_to_yaml(config))}
    files["plan"] = out / "plan.json"
    write_json(files["plan"], plan_record(planned, info))
    if figure:
        from .plotting import save_plan_figure

        field = cache[plan_key(config)]["field"]
        files["figure"] = save_plan_figure(out / "plan.png", world, field, planned,
                                           title=f"{config.name}: planned path")
    return files


def config_overrides(
    seed: int | None = None, legs: int | None = None, extra: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Top-level overrides for :func:`experiments.config.load_config`."""
    out: dict[str, Any] = dict(extra or {})
    if seed is not None:
        out["seed"] = seed
    if legs is not None:
        out["legs"] = legs
    return out
