"""Experiment configuration: validated YAML (pydantic v2) for one run of the path tracker.

A config names the map, the robot, the laser sensor, the odometry (the *declared* error
bounds the estimator reads and the *true* error model the simulated robot obeys), the path
(the paper's shortest path a, the SUF path b, or explicit waypoints), the localization
(C-estimator, dead reckoning or the EKF baseline), the number of legs, the seed, the
estimation delay τ and the output options.

Every model forbids unknown keys and is frozen. Loading goes through :func:`load_config`,
which turns every problem (YAML syntax, unknown key, wrong type, missing map file, bad
value) into a single :class:`~setfusion.errors.ConfigError` whose message gives the key path,
e.g. ``odometry.true.distance_scale: extra inputs are not permitted``. Checks that need the
map (a waypoint inside an obstacle, an unknown named configuration) are done by
:func:`check_against_world` once the map is loaded.

Notes
-----
Paper: section 5 (the experimental set-up: a 180 × 120 in workspace, a Nomad-200 robot with
a laser range sensor, the four tests on paths a and b) and section 3 (waypoint navigation,
the estimation delay τ and the maintenance of the consensus between estimations).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from setfusion.errors import ConfigError
from setfusion.tolerances import DECLARED_BOUND_ATOL, DECLARED_BOUND_RTOL
from setfusion.world.odometry import ERROR_FIELDS

NonNegFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
PosFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]

SHIPPED_CONFIGS = ("default", "test1", "test2", "test3", "test4", "test5")
"""Names of the configs shipped as package data in ``experiments/configs``."""

PAPER_TESTS = ("test1", "test2", "test3", "test4")
"""The paper's four tests (section 5): path b/a × C-estimator/dead reckoning."""

_MAX_EXTENDS_DEPTH = 8
_SUBPATH = re.compile(r"^([A-Za-z_][\w.\[\]]*): ")


class _Model(BaseModel):
    """Base of every config model: unknown keys are errors, instances are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


# ----------------------------------------------------------------------------- robot, sensor
class RobotConfig(_Model):
    """The robot: a Nomad-200, a disk that turns in place (synchro drive).

    Attributes
    ----------
    model : str
        Only ``"nomad-200"`` (section 5).
    radius : float
        Disk radius in inches (the Nomad-200 is about 18 in across: 9 in).
    """

    model: Literal["nomad-200"] = "nomad-200"
    radius: PosFloat = 9.0


class SensorConfig(_Model):
    """Laser range sensor parameters; an omitted field keeps ``paper_sensor()``'s value.

    Attributes
    ----------
    n_beams, fov, max_range, range_error, bearing_error, range_bias, bearing_bias
        The fields of :class:`setfusion.world.laser.LaserSensor` (inches, radians). Bounds are
        half-widths of the uniform random error; biases are systematic and count inside the
        declared bound (see ``LaserSensor.range_bound``).
    """

    n_beams: Annotated[int, Field(gt=0)] | None = None
    fov: PosFloat | None = None
    max_range: PosFloat | None = None
    range_error: NonNegFloat | None = None
    bearing_error: NonNegFloat | None = None
    range_bias: FiniteFloat | None = None
    bearing_bias: FiniteFloat | None = None

    def overrides(self) -> dict[str, Any]:
        """The fields given explicitly (not ``None``)."""
        return {k: v for k, v in self.model_dump().items() if v is not None}


# ----------------------------------------------------------------------------- odometry
_SYSTEMATIC_FIELDS = ("distance_scale", "drift_per_inch", "turn_scale")


class DeclaredBounds(_Model):
    """The declared odometry error bounds (what the estimator's maintenance assumes).

    Attributes
    ----------
    distance_scale : float
        Bound on the relative distance error |δs/s|.
    distance_noise : float
        Bound on the additive distance error (in).
    drift_per_inch : float
        Bound on the heading drift rate while driving (rad/in).
    turn_scale : float
        Bound on the relative turn error.
    turn_noise : float
        Bound on the additive turn error (rad).
    heading_noise : float
        Bound on the additive heading error after a drive (rad).

    Notes
    -----
    The fields of :class:`setfusion.world.odometry.OdometryErrorBounds`.
    """

    distance_scale: NonNegFloat = 0.03
    distance_noise: NonNegFloat = 0.25
    drift_per_inch: NonNegFloat = 1.0e-3
    turn_scale: NonNegFloat = 0.02
    turn_noise: NonNegFloat = 0.01
    heading_noise: NonNegFloat = 0.005


class SystematicErrors(_Model):
    """The systematic (constant, signed) part of the true odometry errors.

    Attributes
    ----------
    distance_scale : float
        Wheel-scale bias: every drive of length d covers d(1 + distance_scale).
    drift_per_inch : float
        Heading drift bias while driving (rad/in, signed: positive turns left).
    turn_scale : float
        Turn-scale bias: every turn φ is executed as φ(1 + turn_scale).
    slope_scale : float
        A floor that slopes down toward the world direction φ (``slope_direction``): a
        drive heading ψ covers ``d(1 + slope_scale·cos(ψ − φ))`` (farther downhill, shorter
        uphill). Unlike a constant wheel-scale bias, this does not cancel when the robot
        drives back and forth.
    slope_veer : float
        ... and veers toward the downhill side at ``slope_veer·sin(φ − ψ)`` rad/in (≥ 0 turns
        toward φ), so back-and-forth drives across the slope are pushed the same way.
    slope_direction : float
        φ, the downhill world direction (rad).

    Notes
    -----
    For a drive heading ψ the systematic parts are
    ``ε_d = distance_scale + slope_scale·cos(ψ − φ)`` and
    ``κ = drift_per_inch + slope_veer·sin(φ − ψ)``; the worst cases
    ``|distance_scale| + |slope_scale| + random`` and ``|drift_per_inch| + |slope_veer| +
    random`` must stay within the declared ``distance_scale`` and ``drift_per_inch`` bounds.
    """

    distance_scale: FiniteFloat = 0.0
    drift_per_inch: FiniteFloat = 0.0
    turn_scale: FiniteFloat = 0.0
    slope_scale: FiniteFloat = 0.0
    slope_veer: FiniteFloat = 0.0
    slope_direction: FiniteFloat = 0.0


class RandomErrors(_Model):
    """Half-widths of the uniform random part of the true odometry errors (one draw per motion).

    Attributes
    ----------
    distance_scale, distance_noise, drift_per_inch, turn_scale, turn_noise, heading_noise
        Each error of a motion is its systematic part plus a draw of U(−b, b) with b the
        field's value (same meaning and units as :class:`DeclaredBounds`).
    """

    distance_scale: NonNegFloat = 0.0
    distance_noise: NonNegFloat = 0.0
    drift_per_inch: NonNegFloat = 0.0
    turn_scale: NonNegFloat = 0.0
    turn_noise: NonNegFloat = 0.0
    heading_noise: NonNegFloat = 0.0


class TrueErrorModel(_Model):
    """The odometry errors the simulated robot actually suffers.

    Attributes
    ----------
    systematic : SystematicErrors
        Constant biases (wheel scale, heading drift, turn scale).
    random : RandomErrors
        Bounds of the uniform noise added to each motion.
    exceed_declared : bool
        Allow ``|systematic| + random`` to exceed the declared bounds (robustness tests:
        the C-estimator's containment guarantee then no longer holds). Off by default, so a
        config whose true errors break the declared bounds is refused.
    mode : {"random", "adversarial"}
        ``random``: the noise is drawn uniformly; ``adversarial``: at each motion the vertex
        of the error box (systematic part ± random half-widths) that brings the robot closest
        to an obstacle at the end of the motion (``experiments.robot.adversarial_errors``).
    """

    systematic: SystematicErrors = SystematicErrors()
    random: RandomErrors = RandomErrors()
    exceed_declared: bool = False
    mode: Literal["random", "adversarial"] = "random"

    def worst_case(self, name: str) -> float:
        """``|systematic| + random`` of one error field."""
        sys_part = abs(getattr(self.systematic, name)) if name in _SYSTEMATIC_FIELDS else 0.0
        if name == "distance_scale":
            sys_part += abs(self.systematic.slope_scale)
        if name == "drift_per_inch":
            sys_part += abs(self.systematic.slope_veer)
        return sys_part + getattr(self.random, name)


class OdometryConfig(_Model):
    """Declared bounds and true error model of the odometry.

    Notes
    -----
    Unless ``true.exceed_declared``, each true error must satisfy
    ``|systematic| + random ≤ declared`` (the bound the estimator's maintenance relies on).
    """

    declared: DeclaredBounds = DeclaredBounds()
    true: TrueErrorModel = TrueErrorModel()

    @model_validator(mode="after")
    def _true_within_declared(self) -> OdometryConfig:
        if self.true.exceed_declared:
            return self
        for name in ERROR_FIELDS:
            worst = self.true.worst_case(name)
            bound = getattr(self.declared, name)
            # |systematic| + random ≤ declared, with a relative slack for decimal round-off
            if worst > bound * (1.0 + DECLARED_BOUND_RTOL) + DECLARED_BOUND_ATOL:
                raise ValueError(
                    f"true.{name}: expected |systematic| + random <= declared.{name} = {bound:g}, "
                    f"found {worst:g} (set true.exceed_declared: true for a robustness test)"
                )
        return self


# ----------------------------------------------------------------------------- path
class PlannerConfig(_Model):
    """Parameters passed to the planner (``planning.plan_paper_paths``).

    Attributes
    ----------
    resolution_xy : float
        Grid step in x and y (in).
    resolution_theta_deg : float
        Grid step in θ (degrees).
    weight : float, optional
        λ of the SUF objective, length + λ ∫ field ds (``kind: suf``); default the planner's.
    path_margin : float, optional
        Clearance (in) beyond the robot radius kept by the planned path; default the
        planner's.
    refine : bool
        Run the CasADi refinement of the graph path.
    cache : bool
        Cache the field on disk.
    """

    resolution_xy: PosFloat = 4.0
    resolution_theta_deg: PosFloat = 15.0
    weight: NonNegFloat | None = None
    path_margin: NonNegFloat | None = None
    refine: bool = True
    cache: bool = True


class PathConfig(_Model):
    """The C-path to follow.

    Attributes
    ----------
    kind : {"shortest", "suf", "waypoints"}
        ``shortest``: the plain shortest path (the paper's path a); ``suf``: the SUF planner's
        minimum-uncertainty path (path b); ``waypoints``: the explicit list below.
    start, goal : str
        Named configurations of the map (the paper's s and g).
    waypoints : list of (x, y), optional
        Required when ``kind == "waypoints"`` (at least two), forbidden otherwise; inches.
    planner : PlannerConfig
        Planner parameters for ``shortest`` and ``suf``.
    """

    kind: Literal["shortest", "suf", "waypoints"] = "suf"
    start: str = "s"
    goal: str = "g"
    waypoints: list[tuple[FiniteFloat, FiniteFloat]] | None = None
    planner: PlannerConfig = PlannerConfig()

    @model_validator(mode="after")
    def _waypoints_match_kind(self) -> PathConfig:
        if self.kind == "waypoints":
            if self.waypoints is None or len(self.waypoints) < 2:
                found = "none" if self.waypoints is None else f"{len(self.waypoints)}"
                raise ValueError(
                    f"waypoints: expected at least 2 waypoints for kind 'waypoints', found {found}"
                )
        elif self.waypoints is not None:
            raise ValueError(
                f"waypoints: expected no explicit waypoints for kind {self.kind!r} "
                f"(use kind: waypoints), found {len(self.waypoints)}"
            )
        return self


# ----------------------------------------------------------------------------- localization
class InitialConfig(_Model):
    """The initial consensus: a disk and an angle interval around the start configuration.

    Attributes
    ----------
    position_radius : float
        Radius (in) of the initial location set.
    heading_halfwidth : float
        Half-width (rad) of the initial orientation interval.
    """

    position_radius: PosFloat = 1.0
    heading_halfwidth: PosFloat = 0.02


class LocalizationConfig(_Model):
    """How the robot localizes at each waypoint.

    Attributes
    ----------
    kind : {"c_estimator", "dead_reckoning", "ekf"}
        The paper's C-estimator, odometry alone, or the EKF baseline.
    fusion : {"closed_form", "sdp", "exact"}
        Location fusion method of the C-estimator (``setfusion.fusion.api.fuse``).
    rings : list of int
        Hypotheses on each ring of the pattern spread over the uncertainty set, inner to
        outer (the outer ring on the set's boundary).
    n_orientations : int
        Headings per hypothesis position. N = (1 + Σ rings) · n_orientations (section 4.1,
        step 1: "N is the resolution of this discretization"; default 57).
    q : int, optional
        Inconsistent constraints tolerated (q-relaxed intersection); ``None``: any number
        is dropped.
    maintenance : {"volume", "trace"}
        Criterion of the outer ellipse of the Minkowski sum in the maintenance of the
        consensus (``setfusion.estimator.maintenance.maintain``): minimum volume, or
        minimum trace (which keeps a long thin set from growing along its long axis).
    initial : InitialConfig
        The initial consensus around the start.
    """

    kind: Literal["c_estimator", "dead_reckoning", "ekf"] = "c_estimator"
    fusion: Literal["closed_form", "sdp", "exact"] = "closed_form"
    rings: list[Annotated[int, Field(gt=0)]] = [6, 12]
    n_orientations: Annotated[int, Field(gt=0)] = 3
    q: Annotated[int, Field(ge=0)] | None = None
    maintenance: Literal["volume", "trace"] = "volume"
    initial: InitialConfig = InitialConfig()

    @property
    def n_hypotheses(self) -> int:
        """N = (1 + Σ rings) · n_orientations."""
        return (1 + sum(self.rings)) * self.n_orientations


class DelayConfig(_Model):
    """The estimation delay τ (section 3): how far the robot moves while an estimate is computed.

    Attributes
    ----------
    distance : float
        τ as a distance (in) driven toward the next waypoint before the estimate is ready.
    fraction : float
        τ as a fraction of the segment to the next waypoint (in [0, 1)).

    Notes
    -----
    At most one of the two may be nonzero. With τ = 0 the robot waits at the waypoint.
    """

    distance: NonNegFloat = 0.0
    fraction: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0

    @model_validator(mode="after")
    def _one_kind(self) -> DelayConfig:
        if self.distance > 0.0 and self.fraction > 0.0:
            raise ValueError(
                "expected at most one of distance and fraction to be nonzero, found "
                f"distance={self.distance:g}, fraction={self.fraction:g}"
            )
        return self

    def distance_on(self, segment_length: float) -> float:
        """τ in inches on a segment of the given length (never more than the segment)."""
        tau = self.distance if self.distance > 0.0 else self.fraction * segment_length
        return min(tau, segment_length)


class MonitorConfig(_Model):
    """The tracker's safety monitor (``experiments.tracker.SafetyMonitor``).

    Attributes
    ----------
    enabled : bool
        Certify every motion with the set the localizer holds and never command one that does
        not certify (localize again, insert an intermediate waypoint, or halt safely). Off: the
        paper's tracker; the certificates are still recorded when the localizer holds a set.
    max_relocalize : int
        Extra localizations at one place before inserting an intermediate waypoint.
    max_intermediate : int
        Intermediate waypoints inserted on the way to one waypoint before halting.
    min_leg : float
        Shortest intermediate motion tried (in).
    step : float
        Arc length (in) of one sub-step of a leg certificate (``planning.certify``).
    """

    enabled: bool = False
    max_relocalize: Annotated[int, Field(ge=0)] = 2
    max_intermediate: Annotated[int, Field(ge=0)] = 8
    min_leg: PosFloat = 2.0
    step: PosFloat = 6.0


class OutputConfig(_Model):
    """What a run writes besides ``run.json`` and ``summary.json``.

    Attributes
    ----------
    table : bool
        The Table-1-style drift table (Markdown and CSV).
    figures : bool
        The figures (paths and sets, drift per leg, x/y components).
    figure_format : {"png", "svg", "pdf"}
        File format of the figures.
    """

    table: bool = True
    figures: bool = True
    figure_format: Literal["png", "svg", "pdf"] = "png"


class ExperimentConfig(_Model):
    """One experiment: everything a run of the path tracker needs.

    Attributes
    ----------
    name : str
        Label of the run (used in reports).
    description : str
        Free text.
    paper_test : int, optional
        The paper's test (1-4) whose Table 1 numbers are shown beside this run's.
    map : str
        A shipped map name (``"paper"``) or a path to a map YAML file.
    robot, sensor, odometry, path, localization, delay, monitor, output
        See the respective models.
    legs : int
        Traversals of the path (leg 1 s → g, leg 2 g → s, ...).
    seed : int
        Seed of every random draw of the run.
    """

    name: str = "experiment"
    description: str = ""
    paper_test: Annotated[int, Field(ge=1, le=4)] | None = None
    map: str = "paper"
    robot: RobotConfig = RobotConfig()
    sensor: SensorConfig = SensorConfig()
    odometry: OdometryConfig = OdometryConfig()
    path: PathConfig = PathConfig()
    localization: LocalizationConfig = LocalizationConfig()
    legs: Annotated[int, Field(gt=0)] = 8
    seed: Annotated[int, Field(ge=0)] = 0
    delay: DelayConfig = DelayConfig()
    monitor: MonitorConfig = MonitorConfig()
    output: OutputConfig = OutputConfig()

    def with_updates(self, **updates: Any) -> ExperimentConfig:
        """A validated copy with top-level fields replaced (e.g. ``seed=3, legs=30``)."""
        data = self.model_dump(mode="python")
        data.update(updates)
        return _validate(data, source=self.name)


# ----------------------------------------------------------------------------- loading
def _format_validation_error(exc: pydantic.ValidationError, source: str) -> str:
    """One line per pydantic error, ``key.path[0].sub: message``, joined by '; '."""
    parts = []
    for err in exc.errors(include_url=False):
        loc = ""
        for item in err["loc"]:
            loc += f"[{item}]" if isinstance(item, int) else (f".{item}" if loc else str(item))
        msg = str(err["msg"])
        msg = msg.removeprefix("Value error, ")
        sub = _SUBPATH.match(msg) if err["type"] == "value_error" else None
        if sub is not None:  # a model validator names the offending sub-key: join it to the path
            loc = f"{loc}.{sub.group(1)}" if loc else sub.group(1)
            msg = msg[sub.end() :]
        msg = msg[0].lower() + msg[1:] if msg else msg
        if err["type"] not in ("missing", "extra_forbidden", "value_error") and "input" in err:
            msg += f" (found {err['input']!r})"
        parts.append(f"{loc}: {msg}" if loc else msg)
    return f"{source}: " + "; ".join(parts)


def _validate(data: Any, source: str) -> ExperimentConfig:
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{source}: expected a mapping at the top level, found {type(data).__name__}"
        )
    try:
        return ExperimentConfig.model_validate(dict(data))
    except pydantic.ValidationError as exc:
        raise ConfigError(_format_validation_error(exc, source)) from None


def shipped_config_path(name: str) -> Path:
    """The file of a shipped config (``"test1"``, ..., ``"default"``), via importlib.resources."""
    ref = resources.files("experiments") / "configs" / f"{name}.yaml"
    return Path(str(ref))


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"config file {path}: cannot be read ({exc.strerror})") from None
    try:
        return _string_keys(yaml.safe_load(text))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}:{where}: invalid YAML ({problem})") from None


def _string_keys(value: Any) -> Any:
    """Turn YAML 1.1 boolean keys back into text (``true:`` parses as ``True``).

    The config's ``odometry.true`` section is spelled ``true:`` in YAML, which
    ``yaml.safe_load`` reads as the boolean key ``True``; keys are names, so they are restored.
    """
    if isinstance(value, Mapping):
        return {
            (str(k).lower() if isinstance(k, bool) else k): _string_keys(v)
            for k, v in value.items()
        }
    if isinstance(value, list):
        return [_string_keys(v) for v in value]
    return value


def _deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _resolve_source(source: str | Path) -> Path:
    text = str(source)
    if isinstance(source, str) and text in SHIPPED_CONFIGS:
        return shipped_config_path(text)
    return Path(text).expanduser().resolve()


def _load_raw(path: Path, depth: int = 0) -> dict[str, Any]:
    """Read a config file, applying ``extends`` (a shipped name or a path relative to it)."""
    data = _read_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{path}: expected a mapping at the top level, found {type(data).__name__}"
        )
    data = dict(data)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if depth >= _MAX_EXTENDS_DEPTH:
        raise ConfigError(f"{path}: extends: chain deeper than {_MAX_EXTENDS_DEPTH} (a cycle?)")
    if not isinstance(parent, str):
        raise ConfigError(f"{path}: extends: expected a config name or path, found {parent!r}")
    parent_path = (
        shipped_config_path(parent)
        if parent in SHIPPED_CONFIGS
        else (path.parent / parent).resolve()
    )
    if not parent_path.is_file():
        raise ConfigError(f"{path}: extends: config file not found: {parent_path}")
    return _deep_merge(_load_raw(parent_path, depth + 1), data)


def _resolve_map(data: dict[str, Any], base_dir: Path | None, source: str) -> dict[str, Any]:
    """Turn a map path into an absolute one and check that the file exists."""
    name = data.get("map", "paper")
    if not isinstance(name, str):
        raise ConfigError(f"{source}: map: expected a map name or a file path, found {name!r}")
    if name in shipped_map_names():
        return data
    path = Path(name).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    path = path.resolve()
    if not path.is_file():
        raise ConfigError(f"{source}: map: map file not found: {path}")
    return {**data, "map": str(path)}


def shipped_map_names() -> tuple[str, ...]:
    """Names of the maps shipped with ``setfusion.world`` (``maps/*.yaml``)."""
    try:
        folder = resources.files("setfusion.world") / "maps"
        names = sorted(
            p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml")
        )
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):
        names = []
    return tuple(names) if names else ("paper",)


def load_config(
    source: str | Path | Mapping[str, Any],
    overrides: Mapping[str, Any] | None = None,
) -> ExperimentConfig:
    """Load and validate an experiment config.

    Parameters
    ----------
    source : str, Path or mapping
        A shipped config name (``"test1"`` ... ``"test4"``, ``"default"``), a path to a YAML
        file, or an already-parsed mapping. A file may start from another with
        ``extends: NAME_OR_PATH`` (deep merge; a relative path is relative to the file).
    overrides : mapping, optional
        Deep-merged over the file's content before validation (e.g. ``{"seed": 3}``).

    Returns
    -------
    ExperimentConfig
        The validated config; a map path is made absolute.

    Raises
    ------
    ConfigError
        Unreadable file, invalid YAML, unknown key, wrong type or value (the message gives
        the key path), or a map file that does not exist.
    """
    if isinstance(source, Mapping):
        label = "config"
        data = _string_keys(dict(source))
        base_dir: Path | None = None
    else:
        path = _resolve_source(source)
        label = str(source) if str(source) in SHIPPED_CONFIGS else str(path)
        data = _load_raw(path)
        base_dir = path.parent
    if overrides:
        data = _deep_merge(data, overrides)
    data = _resolve_map(data, base_dir, label)
    return _validate(data, label)


def check_against_world(config: ExperimentConfig, world: Any) -> None:
    """Checks that need the map: named start/goal exist, explicit waypoints are collision-free.

    Parameters
    ----------
    config : ExperimentConfig
        A validated config.
    world : setfusion.world.maps.WorldMap
        Its loaded map.

    Raises
    ------
    ConfigError
        ``path.start``/``path.goal`` not a configuration of the map, or
        ``path.waypoints[i]`` inside an obstacle (or outside the boundary) for the robot disk.
    """
    from setfusion.world.collision import in_collision

    names = sorted(world.configurations)
    for key in ("start", "goal"):
        value = getattr(config.path, key)
        if config.path.kind != "waypoints" and value not in world.configurations:
            raise ConfigError(
                f"{config.name}: path.{key}: expected a named configuration of map "
                f"{world.name!r} (one of {names}), found {value!r}"
            )
    if config.path.waypoints is None:
        return
    for i, (x, y) in enumerate(config.path.waypoints):
        if in_collision(world, (x, y), config.robot.radius):
            raise ConfigError(
                f"{config.name}: path.waypoints[{i}]: waypoint ({x:g}, {y:g}) is inside an "
                f"obstacle or outside the boundary of map {world.name!r} for a robot of radius "
                f"{config.robot.radius:g} in"
            )


def config_to_yaml(config: ExperimentConfig) -> str:
    """The config as YAML text (deterministic key order, as declared)."""
    data = config.model_dump(mode="json")
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)

