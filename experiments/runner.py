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
import math
import sys
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from setfusion._typing import FloatArray, Pose
from setfusion.errors import ConfigError, SetFusionError
from setfusion.world.laser import LaserSensor, paper_sensor
from setfusion.world.maps import WorldMap, load_map, load_paper_map
from setfusion.world.odometry import OdometryErrorBounds

from .config import (
    ExperimentConfig,
    SensorConfig,
    check_against_world,
    config_to_yaml,
    shipped_map_names,
)
from .report import package_versions, write_json, write_run_outputs
from .robot import OdometryErrorModel, SimulatedRobot
from .tracker import (
    DeadReckoningLocalizer,
    EkfTrackerLocalizer,
    Localizer,
    PathTracker,
    SafetyMonitor,
    SetMembershipLocalizer,
    TrackerResult,
)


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
    """

    config: ExperimentConfig
    world: WorldMap
    sensor: LaserSensor
    bounds: OdometryErrorBounds
    errors: OdometryErrorModel
    waypoints: FloatArray
    start_pose: Pose
    path_info: dict[str, Any] = field(default_factory=dict)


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
        return load_map(config.map)
    except FileNotFoundError:
        raise ConfigError(f"{config.name}: map: map file not found: {config.map}") from None
    except SetFusionError as exc:
        raise ConfigError(f"{config.name}: map: {config.map}: {exc}") from None


def build_sensor(config: ExperimentConfig) -> LaserSensor:
    """``paper_sensor()`` with the config's overrides."""
    import dataclasses

    try:
        return dataclasses.replace(paper_sensor(), **config.sensor.overrides())
    except SetFusionError as exc:
        raise ConfigError(f"{config.name}: sensor: {exc}") from None


def declared_bounds(config: ExperimentConfig) -> OdometryErrorBounds:
    """The declared odometry bounds of the config."""
    return OdometryErrorBounds(**config.odometry.declared.model_dump())


def _planner_config(config: ExperimentConfig, bounds: OdometryErrorBounds) -> Any:
    from planning.suf import GridSpec, PlannerConfig

    p = config.path.planner
    kwargs: dict[str, Any] = {
        "grid": GridSpec(dx=p.resolution_xy, dy=p.resolution_xy,
                         dtheta_deg=p.resolution_theta_deg),
        "refine": p.refine,
        "robot_radius": config.robot.radius,
        "odometry": bounds,
    }
    if p.weight is not None:
        kwargs["lam_suf"] = p.weight
    if p.path_margin is not None:
        kwargs["path_margin"] = p.path_margin
    return PlannerConfig(**kwargs)


def plan_key(config: ExperimentConfig) -> str:
    """What the planned paths depend on (map, sensor, robot, declared bounds, planner)."""
    parts = {
        "map": config.map,
        "sensor": config.sensor.model_dump(),
        "radius": config.robot.radius,
        "declared": config.odometry.declared.model_dump(),
        "planner": config.path.planner.model_dump(),
        "start": config.path.start,
        "goal": config.path.goal,
    }
    return repr(sorted(parts.items()))


def plan_paths(
    config: ExperimentConfig, world: WorldMap, sensor: LaserSensor, *, progress: bool = False
) -> dict[str, Any]:
    """Plan the paper's two paths with ``planning.plan_paper_paths``.

    Returns
    -------
    dict
        ``{"shortest": (waypoints (m,2), info), "suf": (waypoints, info)}``.
    """
    from planning.suf import plan_paper_paths

    bounds = declared_bounds(config)
    t0 = time.perf_counter()
    paths = plan_paper_paths(
        world,
        sensor,
        config=_planner_config(config, bounds),
        start=config.path.start,
        goal=config.path.goal,
        use_cache=config.path.planner.cache,
        progress=progress,
    )
    seconds = time.perf_counter() - t0
    out = {}
    for kind in ("shortest", "suf"):
        planned = getattr(paths, kind)
        wp = np.asarray(planned.waypoints.waypoints, dtype=float)[:, :2].copy()
        info = {
            "kind": kind,
            "n_waypoints": int(wp.shape[0]),
            "length": float(planned.length),
            "lambda": float(planned.lam),
            "areas_visited": list(paths.areas_visited.get(kind, ())),
            "reasons": list(planned.waypoints.reasons),
            "planner_seconds": seconds,
        }
        out[kind] = (wp, info)
    return out


PathCache = dict[str, dict[str, Any]]
"""Planned paths keyed by :func:`plan_key` (pass one to :func:`prepare` to plan only once)."""


def prepare(
    config: ExperimentConfig,
    *,
    path_cache: PathCache | None = None,
    waypoints: FloatArray | None = None,
    progress: bool = False,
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
    progress : bool
        Progress bar while the planner computes its field.

    Raises
    ------
    ConfigError
        Missing map, bad sensor values, unknown start/goal, a waypoint in collision.
    """
    world = load_world(config)
    check_against_world(config, world)
    sensor = build_sensor(config)
    bounds = declared_bounds(config)
    errors = OdometryErrorModel.from_config(config.odometry.true)
    info: dict[str, Any] = {"kind": config.path.kind}
    if waypoints is not None:
        wp = np.asarray(waypoints, dtype=float)
        info["n_waypoints"] = int(wp.shape[0])
    elif config.path.kind == "waypoints":
        wp = np.asarray(config.path.waypoints, dtype=float)
        info["n_waypoints"] = int(wp.shape[0])
    else:
        key = plan_key(config)
        cache = path_cache if path_cache is not None else {}
        if key not in cache:
            cache[key] = plan_paths(config, world, sensor, progress=progress)
        wp, info = cache[key][config.path.kind]
        wp = wp.copy()
        info = dict(info)
    if config.path.kind == "waypoints" or waypoints is not None:
        heading = math.atan2(wp[1, 1] - wp[0, 1], wp[1, 0] - wp[0, 0])
        start_pose = np.array([wp[0, 0], wp[0, 1], heading])
        if config.path.kind != "waypoints" and config.path.start in world.configurations:
            start_pose = np.asarray(world.configurations[config.path.start], dtype=float).copy()
    else:
        start_pose = np.asarray(world.configurations[config.path.start], dtype=float).copy()
    resolved = config.model_copy(
        update={
            "sensor": SensorConfig(
                n_beams=sensor.n_beams,
                fov=sensor.fov,
                max_range=sensor.max_range,
                range_error=sensor.range_error,
                bearing_error=sensor.bearing_error,
                range_bias=sensor.range_bias,
                bearing_bias=sensor.bearing_bias,
            )
        }
    )
    return Setup(resolved, world, sensor, bounds, errors, wp, start_pose, info)


def make_localizer(setup: Setup) -> Localizer:
    """The config's localizer on the setup's world and sensor."""
    loc = setup.config.localization
    r0, w0 = loc.initial.position_radius, loc.initial.heading_halfwidth
    if loc.kind == "dead_reckoning":
        return DeadReckoningLocalizer(setup.bounds, r0, w0)
    from setfusion.estimator.matching import MatchingConfig

    matching = MatchingConfig(rings=tuple(loc.rings), n_orientations=loc.n_orientations)
    if loc.kind == "ekf":
        from setfusion.estimator.ekf import EkfConfig, EkfLocalizer

        # the initial disk / interval as 3σ sets of the EKF's Gaussian prior
        ekf = EkfLocalizer(
            setup.world,
            setup.sensor,
            setup.bounds,
            setup.start_pose,
            np.diag([(r0 / 3.0) ** 2, (r0 / 3.0) ** 2, (w0 / 3.0) ** 2]),
            EkfConfig(matching=matching),
        )
        return EkfTrackerLocalizer(ekf, r0 / 3.0, w0 / 3.0)
    from setfusion.estimator.cestimator import CEstimator, CEstimatorConfig

    est = CEstimator(
        setup.world,
        setup.sensor,
        CEstimatorConfig(
            matching=matching, method=loc.fusion, max_rejected=loc.q, odometry=setup.bounds
        ),
    )
    return SetMembershipLocalizer(est, setup.bounds, r0, w0, loc.maintenance)


def simulate(
    setup: Setup,
    *,
    seed: int | None = None,
    legs: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> TrackerResult:
    """One seeded run of the tracker on ``setup`` (seed and legs default to the config's)."""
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
    tracker = PathTracker(robot, make_localizer(setup), setup.waypoints, delay, progress,
                          make_monitor(setup))
    return tracker.run(cfg.legs if legs is None else legs)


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


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | Path,
    *,
    path_cache: PathCache | None = None,
    setup: Setup | None = None,
    progress: Callable[[int, int], None] | None = None,
    figures: bool | None = None,
    argv: list[str] | None = None,
) -> RunOutcome:
    """Run one experiment and write its outputs in ``out_dir``.

    Writes ``config.resolved.yaml``, ``run.json`` (always), and for a run that reached the
    tracker ``summary.json``, ``timings.json``, ``table.md``, ``table.csv`` and the figures.

    Raises
    ------
    ConfigError
        A config problem found while preparing (``run.json`` is written first).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    started = _now()
    t0 = time.perf_counter()
    run: dict[str, Any] = {
        "name": config.name,
        "seed": config.seed,
        "paper_test": config.paper_test,
        "command": argv if argv is not None else list(sys.argv),
        "start_time": started,
        "versions": package_versions(),
    }
    result: TrackerResult | None = None
    stage = "prepare"
    try:
        if setup is None:
            setup = prepare(config, path_cache=path_cache)
        files["config"] = out / "config.resolved.yaml"
        files["config"].write_text(config_to_yaml(setup.config), encoding="utf-8")
        stage = "track"
        result = simulate(setup, progress=progress)
        stage = "report"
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
                    out, setup.world, result, title=config.name, fmt=config.output.figure_format
                )
            )
        run.update(
            status=result.status,
            reason=result.reason,
            where=result.where,
            legs_completed=result.legs_completed,
            path=setup.path_info,
        )
    except Exception as exc:
        run.update(
            status="failed",
            reason=f"{type(exc).__name__}: {exc}",
            where={"stage": stage, "code": _where_from_traceback(exc)},
        )
        if setup is not None:
            run["path"] = setup.path_info
        run.update(end_time=_now(), wall_seconds=time.perf_counter() - t0)
        files["run"] = out / "run.json"
        write_json(files["run"], run)
        raise
    run.update(end_time=_now(), wall_seconds=time.perf_counter() - t0)
    files["run"] = out / "run.json"
    write_json(files["run"], run)
    return RunOutcome(run["status"], out, result, setup, files)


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
