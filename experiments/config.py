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

import difflib
import math
import re
import typing
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, Field, StrictBool, field_validator, model_validator

from setfusion.errors import ConfigError
from setfusion.tolerances import DECLARED_BOUND_ATOL, DECLARED_BOUND_RTOL
from setfusion.world.odometry import ERROR_FIELDS, IncrementBounds, OdometryErrorBounds
from setfusion.world.rosmap import INCHES_PER_METRE
from setfusion.yamlio import load_yaml

# strict: a bool or a string is not a number (``legs: true`` is refused, not taken as 1)
NonNegFloat = Annotated[float, Field(strict=True, ge=0.0, allow_inf_nan=False)]
PosFloat = Annotated[float, Field(strict=True, gt=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
WaypointEntry = Annotated[tuple[FiniteFloat, ...], Field(min_length=2, max_length=3)]
"""A waypoint of ``path.waypoints``: ``[x, y]`` or ``[x, y, heading_deg]``."""
PosInt = Annotated[int, Field(strict=True, gt=0)]
NonNegInt = Annotated[int, Field(strict=True, ge=0)]

MAX_BEAMS: int = 100_000
"""Most laser beams per scan a config may ask for (resource bound)."""

MAX_LEGS: int = 100_000
"""Most legs a run may ask for (resource bound)."""

MAX_HYPOTHESES: int = 100_000
"""Most C-estimator hypotheses, (1 + Σ rings) · n_orientations (resource bound)."""

MAX_GRID_CELLS: int = 50_000_000
"""Most cells (x · y · θ) of the planner's field grid on the config's map (resource bound)."""

SHIPPED_CONFIGS = ("default", "paper_base", "test1", "test2", "test3", "test4", "test5",
                   "certified_doors", "certified_pillars", "replay_default")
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
    n_beams, max_range, range_error, bearing_error, range_bias, bearing_bias
        The fields of :class:`setfusion.world.laser.LaserSensor` (inches, radians). Bounds are
        half-widths of the uniform random error; biases are systematic and count inside the
        declared bound (see ``LaserSensor.range_bound``).
    fov_deg : float
        Field of view in degrees, in (0, 360] (e.g. 180 or 270 for a partial laser; 360 a full
        circle). Give this or ``fov``, not both.
    fov : float
        The same in radians, in (0, 2π].

    Notes
    -----
    With a field of view under 360° the field depends on the heading: the planned path's
    robot turns in place at each waypoint to the heading that minimizes the field there before
    it scans (``planning.graph.sensing_headings``); with ``path.kind: waypoints`` to the
    waypoint's own heading, else to the one of least predicted uncertainty there
    (:class:`PathConfig`).
    """

    n_beams: Annotated[int, Field(strict=True, gt=0, le=MAX_BEAMS)] | None = None
    fov_deg: Annotated[float, Field(strict=True, gt=0.0, le=360.0)] | None = None
    fov: Annotated[float, Field(strict=True, gt=0.0, le=2.0 * math.pi)] | None = None
    max_range: PosFloat | None = None
    range_error: NonNegFloat | None = None
    bearing_error: NonNegFloat | None = None
    range_bias: FiniteFloat | None = None
    bearing_bias: FiniteFloat | None = None

    @model_validator(mode="after")
    def _one_fov(self) -> SensorConfig:
        if self.fov is not None and self.fov_deg is not None:
            raise ValueError(
                f"fov_deg: expected one of fov_deg (degrees) and fov (radians), found both "
                f"(fov_deg={self.fov_deg:g}, fov={self.fov:g}); remove one"
            )
        return self

    def overrides(self) -> dict[str, Any]:
        """The ``LaserSensor`` fields given explicitly (``fov_deg`` as ``fov`` in radians)."""
        out = {k: v for k, v in self.model_dump().items() if v is not None}
        if "fov_deg" in out:
            out["fov"] = math.radians(out.pop("fov_deg"))  # degrees → radians
        return out


# ----------------------------------------------------------------------------- odometry
# The odometry sections below are static pydantic models (so that mypy and editors see their
# fields) whose error fields are those of the one schema, setfusion.world.odometry.ERROR_FIELDS:
# tests/test_odometry_schema.py checks names, order, defaults and bounds against it, and every
# consumer reads a section through error_values / DeclaredBounds.to_bounds, which iterate
# ERROR_FIELDS (so a field added to the schema and not here fails that test, not a run).
_SYSTEMATIC_FIELDS = tuple(f for f in ERROR_FIELDS
                           if f in ("distance_scale", "drift_per_inch", "turn_scale"))
"""The errors with a systematic (constant, signed) part, in schema order; the additive errors
(``*_noise``) are random only."""


def error_values(section: BaseModel) -> tuple[float, ...]:
    """The values of an odometry section in the order of ``ERROR_FIELDS``.

    Parameters
    ----------
    section : DeclaredBounds, SystematicErrors or RandomErrors
        A config section. :class:`SystematicErrors` has no additive (``*_noise``) errors,
        which read as 0.

    Returns
    -------
    tuple of float
        One value per field of :data:`setfusion.world.odometry.ERROR_FIELDS`.
    """
    if isinstance(section, SystematicErrors):
        return tuple(float(getattr(section, f)) if f in _SYSTEMATIC_FIELDS else 0.0
                     for f in ERROR_FIELDS)
    return tuple(float(getattr(section, f)) for f in ERROR_FIELDS)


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
        Bound on the heading error during a drive (rad): at every instant of the drive, and so
        after it (``docs/certified_motion.md``, "Heading error anywhere along the drive").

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

    def to_bounds(self) -> OdometryErrorBounds:
        """The :class:`~setfusion.world.odometry.OdometryErrorBounds` of these values."""
        return OdometryErrorBounds(**dict(zip(ERROR_FIELDS, error_values(self), strict=True)))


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
    mode : {"random", "adversarial", "adversarial_declared"}
        ``random``: the noise is drawn uniformly; ``adversarial``: at each motion the vertex
        of the error box (systematic part ± random half-widths) that brings the robot closest
        to an obstacle anywhere along the motion (``experiments.robot.adversarial_errors``);
        ``adversarial_declared``: the same over the full declared box (``±odometry.declared``:
        every error at its declared bound, the worst the guarantees allow).
    """

    systematic: SystematicErrors = SystematicErrors()
    random: RandomErrors = RandomErrors()
    exceed_declared: StrictBool = False
    mode: Literal["random", "adversarial", "adversarial_declared"] = "random"

    def worst_case(self, name: str) -> float:
        """``|systematic| + random`` of one error field."""
        k = ERROR_FIELDS.index(name)
        sys_part = abs(error_values(self.systematic)[k])
        if name == "distance_scale":
            sys_part += abs(self.systematic.slope_scale)
        if name == "drift_per_inch":
            sys_part += abs(self.systematic.slope_veer)
        return sys_part + getattr(self.random, name)


class OdometryConfig(_Model):
    """Declared bounds and true error model of the odometry.

    Attributes
    ----------
    declared : DeclaredBounds
        The error bounds the estimator's maintenance assumes.
    true : TrueErrorModel
        The errors the simulated robot actually suffers.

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
class FieldSettings(_Model):
    """The SUF field: its prior and its scalar measure.

    Attributes
    ----------
    prior_radius : float
        R₀ (in): radius of the disk of the field's nominal prior (default 3 in, the planner's
        ``DEFAULT_PRIOR_RADIUS``; of the size the estimator holds after a fix).
    prior_arc_deg : float
        Half-width (degrees) of the prior's heading arc (default 1°).
    measure : {"max_semi_axis", "area", "equivalent_radius"}
        The scalar of the predicted set (default its largest semi-axis, in).
    theta_weight : float
        w_θ ≥ 0: the field is ``measure + w_θ · σθ`` (default 0).
    """

    prior_radius: PosFloat = 3.0
    prior_arc_deg: Annotated[float, Field(strict=True, gt=0.0, lt=180.0)] = 1.0
    measure: Literal["max_semi_axis", "area", "equivalent_radius"] = "max_semi_axis"
    theta_weight: NonNegFloat = 0.0


class WaypointSettings(_Model):
    """The waypoint rule (section 3): where the robot stops to localize.

    Attributes
    ----------
    window : float
        Arc length (in) after the first position where Δε > W in which the position of lowest
        W is chosen (default 6 in).
    criterion : {"min_semi_axis", "max_semi_axis"}
        Which size of the predicted location set is W (default the smallest semi-axis).
    sample_step : float
        Arc-length spacing (in) of the candidate positions (default 1 in).
    """

    window: NonNegFloat = 6.0
    criterion: Literal["min_semi_axis", "max_semi_axis"] = "min_semi_axis"
    sample_step: PosFloat = 1.0


class RefineSettings(_Model):
    """The CasADi/IPOPT refinement of the graph path.

    Attributes
    ----------
    max_iter : int
        IPOPT iterations (default 500).
    tol, acceptable_tol : float
        IPOPT tolerances (defaults 1e-7, 1e-5).
    max_retries : int
        Re-solves with the trust radius halved when a refined path collides (default 3).
    max_segment_factor : float
        Longest refined segment as a multiple of the starting one (two grid steps; ≥ 1,
        default 1.5).
    clearance_samples : int
        Interior points per segment at which the field is sampled for ∫ f ds (default 3; the
        clearance itself is constrained exactly, ``planning.refine``).
    trust_radius : float or None
        Half-width (in) of the box each vertex may move in (default ``None``: the smaller of two
        grid steps and half the robot's radius plus margin; ``planning.refine``).
    max_rounds : int
        Solves, each from the previous one's path (default 1).
    max_cpu_time : float
        IPOPT's CPU-time limit per solve, in seconds (default 10).
    """

    max_iter: Annotated[int, Field(strict=True, gt=0, le=100_000)] = 500
    tol: PosFloat = 1e-7
    acceptable_tol: PosFloat = 1e-5
    max_retries: Annotated[int, Field(strict=True, ge=0, le=100)] = 3
    max_segment_factor: Annotated[float, Field(strict=True, ge=1.0, allow_inf_nan=False)] = 1.5
    clearance_samples: Annotated[int, Field(strict=True, gt=0, le=100)] = 3
    trust_radius: PosFloat | None = None
    max_rounds: Annotated[int, Field(strict=True, gt=0, le=100)] = 1
    max_cpu_time: Annotated[float, Field(strict=True, gt=0.0, le=3600.0,
                                         allow_inf_nan=False)] = 10.0


class PlannerSettings(_Model):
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
    connectivity : {8, 16}
        Grid neighbourhood of the graph search (16: king + knight moves; default 16).
    field : FieldSettings
        Prior and measure of the SUF field.
    waypoints : WaypointSettings
        The waypoint rule.
    refinement : RefineSettings
        The refinement's solver settings.
    certified : bool
        Certified planner (``planning.certified``): every leg certified under the predicted
        sets, waypoints inserted or moved until it is; its certificates in ``path``.
    """

    resolution_xy: PosFloat = 4.0
    resolution_theta_deg: PosFloat = 15.0
    weight: NonNegFloat | None = None
    path_margin: NonNegFloat | None = None
    refine: StrictBool = True
    cache: StrictBool = True
    connectivity: Literal[8, 16] = 16
    field: FieldSettings = FieldSettings()
    waypoints: WaypointSettings = WaypointSettings()
    refinement: RefineSettings = RefineSettings()
    certified: StrictBool = False

    def planning_overrides(self) -> dict[str, Any]:
        """Keyword arguments of ``planning.suf.PlannerConfig`` for the nested settings."""
        from planning.refine import RefineConfig
        from planning.suf import FieldMeasure
        from planning.waypoints import WaypointConfig
        from setfusion.estimator.prediction import PriorModel

        f, w = self.field, self.waypoints
        return {
            "connectivity": self.connectivity,
            "prior": PriorModel(location_radius=f.prior_radius,
                                theta_halfwidth=math.radians(f.prior_arc_deg)),
            "measure": FieldMeasure(base=f.measure, theta_weight=f.theta_weight),
            "waypoints": WaypointConfig(sample_step=w.sample_step, window=w.window,
                                        uncertainty=w.criterion),
            "refine_config": RefineConfig(**self.refinement.model_dump()),
        }

    @field_validator("resolution_theta_deg")
    @classmethod
    def _divides_360(cls, value: float) -> float:
        n = round(360.0 / value)
        # n · dθ = 360 (the θ grid closes on itself)
        if n < 1 or abs(n * value - 360.0) > 1e-9:
            raise ValueError(f"expected a step in degrees that divides 360, found {value:g}")
        return value


class PathConfig(_Model):
    """The C-path to follow.

    Attributes
    ----------
    kind : {"shortest", "suf", "waypoints"}
        ``shortest``: the plain shortest path (the paper's path a); ``suf``: the SUF planner's
        minimum-uncertainty path (path b); ``waypoints``: the explicit list below.
    start, goal : str or (x, y, heading_deg)
        A named configuration of the map (the paper's s and g) or a pose: inches and the
        heading in degrees.
    waypoints : list of (x, y) or (x, y, heading_deg), optional
        Required when ``kind == "waypoints"`` (at least two), forbidden otherwise; inches. A
        third number is the sensing heading (degrees) the robot turns to at that waypoint
        before it scans. Without it, a laser under 360 degrees senses at the heading of least
        predicted uncertainty there (the field's own prediction, minimised over the planner's
        heading grid, path.planner.resolution_theta_deg); a full-circle laser senses at its
        arrival heading.
    planner : PlannerSettings
        Planner parameters for ``shortest`` and ``suf``.
    """

    kind: Literal["shortest", "suf", "waypoints"] = "suf"
    start: str | tuple[FiniteFloat, FiniteFloat, FiniteFloat] = "s"
    goal: str | tuple[FiniteFloat, FiniteFloat, FiniteFloat] = "g"
    waypoints: list[WaypointEntry] | None = None
    planner: PlannerSettings = PlannerSettings()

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


class GateSettings(_Model):
    """The C-estimator's gate: which scan points may constrain the set.

    Attributes
    ----------
    directed : bool
        Match a beam only to a segment whose front face it can see (default on).
    trim_threshold : float
        A point whose TLS residual exceeds this many of its bounds dᵢ is trimmed from its
        line, repeatedly (default 1.5).
    max_trim_fraction : float
        Largest fraction of a line's points that may be trimmed; a line needing more is
        rejected as inconsistent (default 0.25).
    max_unexplained : float or None
        If more than this fraction of the returns fit no map segment for any pose of X̃, the
        scan is inconsistent and nothing is fused (default 0.3; ``null``: no such test).
    """

    directed: StrictBool = True
    trim_threshold: PosFloat = 1.5
    max_trim_fraction: Annotated[float, Field(strict=True, ge=0.0, le=1.0)] = 0.25
    max_unexplained: Annotated[float, Field(strict=True, ge=0.0, le=1.0)] | None = 0.3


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
    gate : GateSettings
        The matching gate and the trimming of inconsistent constraints.
    workspace_prior : bool
        Intersect the consensus with the workspace's slabs (bounds directions the scan does
        not observe; default on).
    maintenance : {"volume", "trace"}
        Criterion of the outer ellipse of the Minkowski sum in the maintenance of the
        consensus (``setfusion.estimator.maintenance.maintain``): minimum volume, or
        minimum trace (which keeps a long thin set from growing along its long axis).
    initial : InitialConfig
        The initial consensus around the start.
    keep_prior : bool
        The set held after a scan is the least-trace ellipse holding the fused set ∩ the set
        held before it (both hold the pose; ``setfusion.fusion.pencil``): a fused set that is
        longer than the prior along a strip keeps the prior's extent there. Off: the paper's
        fused set (``docs/theory.md``, "Keeping the prior").
    """

    kind: Literal["c_estimator", "dead_reckoning", "ekf"] = "c_estimator"
    fusion: Literal["closed_form", "sdp", "exact"] = "closed_form"
    rings: list[PosInt] = [6, 12]
    n_orientations: PosInt = 3
    q: NonNegInt | None = None
    maintenance: Literal["volume", "trace"] = "volume"
    gate: GateSettings = GateSettings()
    workspace_prior: StrictBool = True
    initial: InitialConfig = InitialConfig()
    keep_prior: StrictBool = False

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
    fraction: Annotated[float, Field(strict=True, ge=0.0, lt=1.0)] = 0.0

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
    """The tracker's safety monitor (``experiments.monitor.SafetyMonitor``).

    Attributes
    ----------
    enabled : bool
        Certify every motion with the set the localizer holds and never command one that does
        not certify (localize again, insert an intermediate waypoint, or halt safely). Off: the
        paper's tracker; the certificates are still recorded when the localizer holds a set.
        On needs a localizer holding a guaranteed set (``localization.kind`` ``c_estimator`` or
        ``dead_reckoning``): with the EKF the config is refused.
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

    table: StrictBool = True
    figures: StrictBool = True
    figure_format: Literal["png", "svg", "pdf"] = "png"


# ----------------------------------------------------------------------------- replay
class ReplaySensorBounds(_Model):
    """The laser's declared error bounds for a replayed log (from its specification).

    Attributes
    ----------
    range_error_m : float
        Bound on the range error of one reading (metres): the sensor's systematic plus its
        statistical error. The map's own error (:class:`ReplayMapSettings`) is added to it.
    bearing_error_deg : float
        Bound on the bearing error of one beam (degrees, < 180): where in the beam's spot the
        return may come from.
    max_range_m : float, optional
        The laser's maximum range (metres), used only when the log declares none (a reading at
        or above it is no return; the estimators predict up to it).
    """

    range_error_m: NonNegFloat = 0.06
    bearing_error_deg: Annotated[float, Field(strict=True, ge=0.0, lt=180.0)] = 0.43
    max_range_m: PosFloat | None = None


class ReplayMapSettings(_Model):
    """How a ROS map is read for a replay: the line map (:mod:`setfusion.world.linemap`).

    The map error added to the laser's range bound is the line map's *computed* ε
    (:attr:`setfusion.world.linemap.LineMap.error`), not a setting.

    Attributes
    ----------
    tolerance_cells : float, optional
        Douglas–Peucker tolerance of the line map, in cells, in
        ``[0, setfusion.world.linemap.MAX_TOLERANCE_CELLS]``. ``None`` (the default): derived
        from the laser's bound, ``1 + range_error_m / resolution`` (the spread of a straight
        wall's free-region boundary in a map built from the laser's hits: one cell of
        quantization plus the range error).
    min_hole_area_m2 : float
        Holes of the free region (obstacles) with a smaller area (m²) are dropped as clutter;
        their walls are not within ε of the map, and beams that hit them read short.
    """

    tolerance_cells: Annotated[float, Field(strict=True, ge=0.0, le=50.0,
                                            allow_inf_nan=False)] | None = None
    min_hole_area_m2: NonNegFloat = 0.1

    def tolerance_for(self, resolution_m: float, range_error_m: float) -> float:
        """The tolerance in cells for a map of ``resolution_m`` (the setting, or derived)."""
        if self.tolerance_cells is not None:
            return self.tolerance_cells
        return min(1.0 + range_error_m / resolution_m, 50.0)  # 1 cell + ε_ρ in cells


class ReplayBeamSettings(_Model):
    """The beam-set estimator of a replay on a ROS map (:mod:`setfusion.estimator.beams`).

    Its beam bound is ``δᵢ = e_r + 2 sin(e_β/2)(rᵢ + e_r) + ε_map`` with ``e_r`` and ``e_β`` of
    :class:`ReplaySensorBounds` and ``ε_map`` = the field's seed gap (the raster) +
    :attr:`map_error_m` (``docs/real_data.md``, "The beam set").

    Attributes
    ----------
    q_fraction : float
        Bad beams tolerated per scan, a fraction of its valid beams (``[0, 0.5]``).
    map_error_m : float
        The map's registration error beyond its raster (metres): where a wall's occupied
        cells may lie off the wall. For a map built from a log, the mapping scans' own range
        error plus the error of the poses they were placed with.
    subdivision : int
        Lattice of the distance field: ``s × s`` seeds per cell (1 to 5).
    fit_fraction : float or None
        A scan is fused only when some pose of the prediction fits it with at most this
        fraction of its valid beams bad (``[0, 0.5]``; at ``q_fraction`` or above, or ``null``:
        every scan that fits within ``q``):
        :attr:`setfusion.estimator.beams.BeamSetConfig.fit_fraction`.
    cell_m, cell_deg : float
        The cells of a global start and of a relocalization (metres, degrees):
        :attr:`setfusion.estimator.beams.BeamSetConfig.cell_xy`, ``cell_theta``.
    relocalize_semi_axis_m : float or None
        A consensus wider than this (metres) is searched as cells (``null``: never):
        :attr:`setfusion.estimator.beams.BeamSetConfig.relocalize_semi_axis`.
    """

    q_fraction: Annotated[float, Field(strict=True, ge=0.0, le=0.5, allow_inf_nan=False)] = 0.10
    map_error_m: NonNegFloat = 0.05
    subdivision: Annotated[int, Field(strict=True, ge=1, le=5)] = 3
    fit_fraction: Annotated[float, Field(strict=True, ge=0.0, le=0.5,
                                         allow_inf_nan=False)] | None = 0.05
    cell_m: Annotated[float, Field(strict=True, ge=0.01, le=10.0,
                                   allow_inf_nan=False)] = 0.1016
    cell_deg: Annotated[float, Field(strict=True, ge=0.1, le=90.0, allow_inf_nan=False)] = 2.0
    relocalize_semi_axis_m: PosFloat | None = 1.2192


class ReplayOdometryBounds(_Model):
    """Declared bounds of a robot-frame odometry increment (:class:`IncrementBounds`).

    For a reported increment of translation length d (metres) and turn dθ°:
    ``|e_x| ≤ dx_noise_m + dx_scale·d``, ``|e_y| ≤ dy_noise_m + dy_scale·d`` and
    ``|e_θ| ≤ dtheta_noise_deg + dtheta_scale·|dθ°| + dtheta_per_m_deg·d`` (degrees).

    Attributes
    ----------
    dx_noise_m, dx_scale : float
        Forward error: additive (m) and per metre driven.
    dy_noise_m, dy_scale : float
        Sideways error: additive (m) and per metre driven.
    dtheta_noise_deg, dtheta_scale, dtheta_per_m_deg : float
        Heading error: additive (deg), per degree turned, and per metre driven (deg/m).
    """

    dx_noise_m: NonNegFloat = 0.02
    dx_scale: NonNegFloat = 0.05
    dy_noise_m: NonNegFloat = 0.02
    dy_scale: NonNegFloat = 0.05
    dtheta_noise_deg: NonNegFloat = 1.0
    dtheta_scale: NonNegFloat = 0.05
    dtheta_per_m_deg: NonNegFloat = 2.0

    def to_bounds(self) -> IncrementBounds:
        """The :class:`~setfusion.world.odometry.IncrementBounds` in inches and radians."""
        k = INCHES_PER_METRE
        return IncrementBounds(
            dx_noise=self.dx_noise_m * k, dx_scale=self.dx_scale,
            dy_noise=self.dy_noise_m * k, dy_scale=self.dy_scale,
            dtheta_noise=math.radians(self.dtheta_noise_deg), dtheta_scale=self.dtheta_scale,
            dtheta_per_inch=math.radians(self.dtheta_per_m_deg) / k)  # (deg/m) → (rad/in)


class ReplayPrior(_Model):
    """The prior of the ``single`` and ``track`` replays, around a reference pose.

    Attributes
    ----------
    radius : float
        Radius of the prior disk (inches).
    heading_halfwidth_deg : float
        Half-width of the prior heading interval (degrees, < 180).
    """

    radius: PosFloat = 20.0
    heading_halfwidth_deg: Annotated[float, Field(strict=True, gt=0.0, lt=180.0)] = 5.0


class ReplayGlobalSettings(_Model):
    """The ``global`` replay: restarts from the whole free space.

    Attributes
    ----------
    starts : int
        Starts spread evenly along the replayed scans (at most one per scan).
    window : int
        Scans after a start within which it must reach an informative set to count as
        converged.
    """

    starts: Annotated[int, Field(strict=True, ge=1, le=100_000)] = 10
    window: Annotated[int, Field(strict=True, ge=1, le=100_000)] = 20


class ReplayConfig(_Model):
    """Replaying a real log (``python -m experiments replay``): bounds, prior, map import.

    The estimators' own settings are the config's ``localization`` section (rings, gate,
    fusion, q, maintenance) and ``robot.radius`` (the workspace prior), as for a run;
    ``localization.kind`` and ``localization.initial`` are not read by a replay (the
    C-estimator always runs, from :attr:`prior`).

    Attributes
    ----------
    sensor : ReplaySensorBounds
        The laser's declared bounds.
    map : ReplayMapSettings
        The map's import and its declared error.
    odometry : ReplayOdometryBounds
        The declared bounds of an odometry increment (what synthetic odometry obeys).
    prior : ReplayPrior
        The prior around a reference pose (``single``, and ``track`` at its first scan).
    global_mode : ReplayGlobalSettings
        The starts of the ``global`` replay.
    beams : ReplayBeamSettings
        The beam-set estimator (run on a ROS map).
    """

    sensor: ReplaySensorBounds = ReplaySensorBounds()
    map: ReplayMapSettings = ReplayMapSettings()
    odometry: ReplayOdometryBounds = ReplayOdometryBounds()
    prior: ReplayPrior = ReplayPrior()
    global_mode: ReplayGlobalSettings = ReplayGlobalSettings()
    beams: ReplayBeamSettings = ReplayBeamSettings()


class MapOptionsConfig(_Model):
    """How a ROS map file becomes the world model (:class:`setfusion.world.loader.MapOptions`).

    A polygon map is read as drawn: these options change only a ROS ``map_server`` map. The
    defaults suit a SLAM map: single-cell speckle dropped, the walls merged into a line map.

    Attributes
    ----------
    min_obstacle_area : float
        Speckle filter (in²): obstacles of a smaller area are dropped, and become free space
        for the laser, the estimator and the collision model alike. Default 4 in², about one
        5 cm cell: a SLAM map's isolated occupied cells.
    simplify : float
        The ring import's Douglas–Peucker tolerance, in cells (``[0, 1]``).
    line_tolerance_cells : float, optional
        The line map (:mod:`setfusion.world.linemap`): collinear wall pieces merged at this
        Douglas–Peucker tolerance (cells, ``[0, 50]``); fewer, longer walls for the field and
        the estimator. Default 1 cell: with the ring import the C-estimator's sets grew so that
        every own-lab run on tb3 halted, with the line map all completed
        (``docs/certified_motion.md``, "Building-scale ROS maps"). ``None``: the ring import.
    free_point : [x, y], optional
        Region selection: keep the free region holding this point (inches, map frame);
        default the largest one.
    """

    min_obstacle_area: NonNegFloat = 4.0
    simplify: Annotated[float, Field(strict=True, ge=0.0, le=1.0, allow_inf_nan=False)] = 0.5
    line_tolerance_cells: Annotated[float, Field(strict=True, ge=0.0, le=50.0,
                                                 allow_inf_nan=False)] | None = 1.0
    free_point: tuple[FiniteFloat, FiniteFloat] | None = None

    def to_options(self) -> Any:
        """The loader's :class:`~setfusion.world.loader.MapOptions`."""
        from setfusion.world.loader import MapOptions

        fp = None if self.free_point is None else (self.free_point[0], self.free_point[1])
        return MapOptions(min_obstacle_area=self.min_obstacle_area, simplify=self.simplify,
                          line_tolerance=self.line_tolerance_cells, free_point=fp)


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
    map_options : MapOptionsConfig
        How a ROS map file is imported (speckle filter, simplification, line map, region).
    robot, sensor, odometry, path, localization, delay, monitor, output
        See the respective models.
    replay : ReplayConfig
        Replaying a real log (only ``python -m experiments replay`` reads it).
    legs : int
        Traversals of the path (leg 1 s → g, leg 2 g → s, ...).
    seed : int
        Seed of every random draw of the run.
    """

    name: str = "experiment"
    description: str = ""
    paper_test: Annotated[int, Field(strict=True, ge=1, le=4)] | None = None
    map: str = "paper"
    map_options: MapOptionsConfig = MapOptionsConfig()
    robot: RobotConfig = RobotConfig()
    sensor: SensorConfig = SensorConfig()
    odometry: OdometryConfig = OdometryConfig()
    path: PathConfig = PathConfig()
    localization: LocalizationConfig = LocalizationConfig()
    legs: Annotated[int, Field(strict=True, gt=0, le=MAX_LEGS)] = 8
    seed: NonNegInt = 0
    delay: DelayConfig = DelayConfig()
    monitor: MonitorConfig = MonitorConfig()
    output: OutputConfig = OutputConfig()
    replay: ReplayConfig = ReplayConfig()

    @model_validator(mode="after")
    def _monitor_needs_a_set(self) -> ExperimentConfig:
        # the monitor certifies a motion with the localizer's guaranteed set; the EKF holds a
        # Gaussian, which certifies nothing: refused here, not at the first motion of the run
        if self.monitor.enabled and self.localization.kind == "ekf":
            raise ValueError(
                "monitor.enabled: expected a localizer that holds a guaranteed set when the "
                "monitor is on (localization.kind c_estimator or dead_reckoning), found "
                "localization.kind 'ekf'; switch the monitor off or change the localizer")
        return self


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
        if err["type"] == "extra_forbidden" and err["loc"]:
            msg += did_you_mean(str(err["loc"][-1]), allowed_keys(err["loc"][:-1]))
        parts.append(f"{loc}: {msg}" if loc else msg)
    return f"{source}: " + "; ".join(parts)


def did_you_mean(word: str, choices: typing.Iterable[str]) -> str:
    """The suffix ``"; did you mean 'x'?"`` naming the choice closest to ``word``, or ``""``.

    Parameters
    ----------
    word : str
        What the user wrote (a key, a config name).
    choices : iterable of str
        What is allowed there.

    Returns
    -------
    str
        Empty when no choice is close (:func:`difflib.get_close_matches`); the choices
        equally close (``test9``: ``test1`` ... ``test5``) are all named, in order.
    """
    options = list(dict.fromkeys(choices))
    close = difflib.get_close_matches(word, options, n=len(options) or 1)
    if not close:
        return ""

    def score(c: str) -> float:
        return difflib.SequenceMatcher(None, word, c).ratio()

    best = [c for c in options if c in close and score(c) == score(close[0])]
    named = [repr(c) for c in best]
    text = named[0] if len(named) == 1 else ", ".join(named[:-1]) + " or " + named[-1]
    return f"; did you mean {text}?"


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The config model an annotation holds (itself, or inside ``Optional``/``list``/...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        model = _model_in(arg)
        if model is not None:
            return model
    return None


def allowed_keys(loc: typing.Sequence[Any]) -> tuple[str, ...]:
    """The keys a config allows at the key path ``loc`` (pydantic's ``loc``, list indices too).

    Parameters
    ----------
    loc : sequence of str or int
        The path of the section, e.g. ``("odometry", "true")``; ``()`` is the top level.

    Returns
    -------
    tuple of str
        The section's field names (``extends`` too at the top level); empty when the path
        does not lead to a section.
    """
    model: type[BaseModel] | None = ExperimentConfig
    for item in loc:
        if isinstance(item, int):
            continue
        field = model.model_fields.get(str(item)) if model is not None else None
        model = _model_in(field.annotation) if field is not None else None
        if model is None:
            return ()
    assert model is not None
    keys = tuple(model.model_fields)
    return (*keys, "extends") if model is ExperimentConfig else keys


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


def _not_found(name: str, path: Path) -> str:
    """``NAME: config file not found: PATH; expected ...`` with the shipped names, the closest."""
    stem = Path(name).name.removesuffix(".yaml").removesuffix(".yml")
    return (f"{name}: config file not found: {path}; expected a YAML path or a shipped config "
            f"name ({', '.join(sorted(SHIPPED_CONFIGS))})" + did_you_mean(stem, SHIPPED_CONFIGS))


def _read_yaml(path: Path, name: str | None = None) -> Any:
    """The parsed file; ``name`` is the config as the user wrote it (for messages)."""
    if not path.exists():
        raise ConfigError(_not_found(str(path) if name is None else name, path))
    data = _string_keys(load_yaml(path))
    if data is None:  # an empty file, only comments, or ``null``
        blank = not path.read_text(encoding="utf-8", errors="replace").strip()
        raise ConfigError(f"{path}: expected a mapping of config keys, found an empty file"
                          + ("" if blank else " (only comments or null)"))
    return data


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


_FOV_KEYS = ("fov", "fov_deg")


def _merge_config(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """Deep merge of configs, a field of view replacing the base's in either unit.

    ``fov_deg`` over an inherited ``fov`` (or the reverse) is the child's choice, not "both".
    """
    sensor = over.get("sensor")
    base_sensor = base.get("sensor")
    if (isinstance(sensor, Mapping) and isinstance(base_sensor, Mapping)
            and any(k in sensor for k in _FOV_KEYS)):
        base = {**base, "sensor": {k: v for k, v in base_sensor.items() if k not in _FOV_KEYS}}
    return _deep_merge(base, over)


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


def _load_raw(path: Path, depth: int = 0, name: str | None = None) -> dict[str, Any]:
    """Read a config file, applying ``extends`` (a shipped name or a path relative to it).

    ``name`` is the file as the user wrote it (a message's first word when it is missing).
    """
    data = _read_yaml(path, name)
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{path}: expected a mapping at the top level, found {type(data).__name__}"
        )
    data = dict(data)
    # a relative map path is relative to the file that wrote it (not to a child config)
    map_name = data.get("map")
    if isinstance(map_name, str) and map_name not in shipped_map_names():
        map_path = Path(map_name).expanduser()
        if not map_path.is_absolute():
            data["map"] = str((path.parent / map_path).resolve())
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
        raise ConfigError(f"{path}: extends: " + _not_found(parent, parent_path))
    return _merge_config(_load_raw(parent_path, depth + 1), data)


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
        data = _load_raw(path, name=str(source))
        base_dir = path.parent
    if overrides:
        data = _merge_config(data, overrides)
    data = _resolve_map(data, base_dir, label)
    return _validate(data, label)


def pose_of(config: ExperimentConfig, key: str, world: Any) -> Any:
    """The pose ``(x, y, θ)`` (inches, radians) of ``path.start`` or ``path.goal``.

    Parameters
    ----------
    config : ExperimentConfig
        A validated config.
    key : {"start", "goal"}
        Which end.
    world : setfusion.world.maps.WorldMap
        Its map (for a named configuration).

    Returns
    -------
    ndarray, shape (3,)
        A named configuration of the map, or the config's ``[x, y, heading_deg]`` with the
        heading converted to radians.
    """
    import math

    import numpy as np

    value = getattr(config.path, key)
    if isinstance(value, str):
        return np.asarray(world.configurations[value], dtype=float).copy()
    x, y, heading_deg = value
    return np.array([x, y, math.radians(heading_deg)])


def check_against_world(config: ExperimentConfig, world: Any) -> None:
    """Checks that need the map: radius, start/goal, waypoints, grid size, hypotheses.

    Parameters
    ----------
    config : ExperimentConfig
        A validated config.
    world : setfusion.world.maps.WorldMap
        Its loaded map.

    Raises
    ------
    ConfigError
        ``robot.radius`` too large for the map or different from the map's
        ``robot_radius``; ``path.start``/``path.goal`` not a configuration of the map or
        inside an obstacle; ``path.waypoints[i]`` inside an obstacle (or outside the
        boundary) for the robot disk; a planner grid of more than :data:`MAX_GRID_CELLS`
        cells; more than :data:`MAX_HYPOTHESES` C-estimator hypotheses.
    """
    from setfusion.world.collision import in_collision

    radius = config.robot.radius
    x0, y0, x1, y1 = world.boundary.bounds
    fits = 0.5 * min(x1 - x0, y1 - y0)
    if radius >= fits:
        raise ConfigError(
            f"{config.name}: robot.radius: expected a radius that fits in map {world.name!r} "
            f"(less than {fits:g} in, half the boundary's smaller side), found {radius:g}"
        )
    if world.robot_radius is not None and abs(world.robot_radius - radius) > 1e-9 * radius:
        raise ConfigError(
            f"{config.name}: robot.radius: expected the radius of map {world.name!r} "
            f"(robot_radius: {world.robot_radius:g}, for which its configurations are checked), "
            f"found {radius:g}; set robot.radius to {world.robot_radius:g} or change the map"
        )
    n_hyp = config.localization.n_hypotheses
    if n_hyp > MAX_HYPOTHESES:
        raise ConfigError(
            f"{config.name}: localization.rings: expected (1 + sum(rings)) * n_orientations "
            f"<= {MAX_HYPOTHESES} hypotheses, found {n_hyp}"
        )
    p = config.path.planner
    if config.path.kind != "waypoints":
        cells = (
            math.ceil((x1 - x0) / p.resolution_xy)
            * math.ceil((y1 - y0) / p.resolution_xy)
            * round(360.0 / p.resolution_theta_deg)
        )
        if cells > MAX_GRID_CELLS:
            raise ConfigError(
                f"{config.name}: path.planner.resolution_xy: expected a field grid of at most "
                f"{MAX_GRID_CELLS} cells on map {world.name!r}, found {cells} (x * y * theta "
                f"at {p.resolution_xy:g} in and {p.resolution_theta_deg:g} deg)"
            )
    names = sorted(world.configurations)
    for key in ("start", "goal"):
        value = getattr(config.path, key)
        if isinstance(value, str):
            if config.path.kind != "waypoints" and value not in world.configurations:
                raise ConfigError(
                    f"{config.name}: path.{key}: expected a named configuration of map "
                    f"{world.name!r} (one of {names}) or [x, y, heading_deg], found {value!r}"
                )
        elif in_collision(world, value[:2], radius):
            raise ConfigError(
                f"{config.name}: path.{key}: pose ({value[0]:g}, {value[1]:g}) is inside an "
                f"obstacle or outside the boundary of map {world.name!r} for a robot of radius "
                f"{radius:g} in"
            )
    if config.path.waypoints is None:
        return
    for i, (x, y, *_) in enumerate(config.path.waypoints):
        if in_collision(world, (x, y), radius):
            raise ConfigError(
                f"{config.name}: path.waypoints[{i}]: waypoint ({x:g}, {y:g}) is inside an "
                f"obstacle or outside the boundary of map {world.name!r} for a robot of radius "
                f"{radius:g} in"
            )


def raw_config(source: str | Path) -> dict[str, Any]:
    """The merged mapping of a config file (``extends`` applied), before validation.

    Parameters
    ----------
    source : str or Path
        A shipped config name or a path.

    Returns
    -------
    dict
        The data :func:`load_config` validates (a relative map path made absolute).
    """
    return _load_raw(_resolve_source(source))


def _attribute_docs(doc: str) -> dict[str, str]:
    """The ``Attributes`` section of a numpydoc docstring: field name -> description."""
    out: dict[str, str] = {}
    lines = doc.splitlines()
    try:
        start = next(i for i, ln in enumerate(lines) if ln.strip() == "Attributes")
    except StopIteration:
        return out
    names: list[str] = []
    text: list[str] = []

    def flush() -> None:
        for n in names:
            out[n] = " ".join(text).strip()

    for ln in lines[start + 2:]:
        if not ln.strip():
            continue
        if ln.strip() in ("Notes", "Raises", "Examples", "See Also") or set(ln.strip()) == {"-"}:
            break
        indent = len(ln) - len(ln.lstrip())
        if indent <= 4:  # "name : type" or "a, b, c" (the class body is indented by 4)
            flush()
            head = ln.strip().split(" : ")[0]
            names = [n.strip() for n in head.split(",") if n.strip()]
            text = []
        else:
            text.append(ln.strip())
    flush()
    return out


def config_schema() -> dict[str, Any]:
    """The JSON schema of :class:`ExperimentConfig`, every field with its description.

    Descriptions come from the models' numpydoc ``Attributes`` sections (one source of truth
    for the documentation and the schema). ``extends`` (a config name or a path) is added at
    the top level.

    Returns
    -------
    dict
        A JSON schema (draft 2020-12).
    """
    models: dict[str, type[BaseModel]] = {}

    def collect(model: type[BaseModel]) -> None:
        models[model.__name__] = model
        for f in model.model_fields.values():
            for arg in _walk_types(f.annotation):
                if isinstance(arg, type) and issubclass(arg, BaseModel):
                    collect(arg)

    collect(ExperimentConfig)
    schema = ExperimentConfig.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    for name, model in models.items():
        node = schema if model is ExperimentConfig else schema.get("$defs", {}).get(name)
        if node is None:
            continue
        docs = _attribute_docs(model.__doc__ or "")
        if model.__doc__:
            node["description"] = model.__doc__.strip().splitlines()[0]
        for key, prop in node.get("properties", {}).items():
            if key in docs:
                prop["description"] = docs[key]
    schema["properties"]["extends"] = {
        "type": "string",
        "description": "A shipped config name or a path (relative to this file) to start from; "
                       "this file's keys are deep-merged over it.",
    }
    return schema


def _walk_types(annotation: Any) -> list[Any]:
    from typing import get_args

    out = [annotation]
    for arg in get_args(annotation):
        out.extend(_walk_types(arg))
    return out


def config_to_yaml(config: ExperimentConfig) -> str:
    """The config as YAML text (deterministic key order, as declared)."""
    data = config.model_dump(mode="json")
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)

