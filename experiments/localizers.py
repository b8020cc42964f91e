"""Localizer adapters: the C-estimator, dead reckoning, the EKF and MCL behind one interface.

A localizer holds no state of its own between calls: its :class:`Belief` is an immutable value
(the pose navigated from, the set, and the filter's own state), and

* ``initial(pose)`` gives the belief around a start configuration;
* ``predict(belief, motion)`` maintains it over one odometry motion: a
  :class:`~setfusion.world.odometry.MotionCommand` (the simulated robot's), or a general
  :class:`~setfusion.world.odometry.OdometryIncrement` (a logged robot's), whose declared
  bounds the localizer was built with (:class:`~setfusion.world.odometry.OdometryErrorBounds`
  or :class:`~setfusion.world.odometry.IncrementBounds`);
* ``correct(belief, scan)`` localizes from one scan and returns a :class:`Correction` (the new
  belief, the estimator's status, the constraints used and rejected, the wall time).

So the path tracker (:mod:`experiments.tracker`) and the replay of a logged run
(:mod:`experiments.replay`) use the same four adapters. :func:`make_localizer` builds the
config's localizer, or one of the baselines of :data:`BASELINES`, on a prepared setup
(:class:`LocalizerSetup`).

A localizer that can start from the whole free space, with no pose to start around, also has
``initial_global(prior)`` (:class:`GlobalLocalizer`, the prior a :class:`GlobalPrior`); the
replay's ``global`` mode uses it where a localizer has it, and reports the prior itself where
it has not.

Notes
-----
Paper, section 3: X̃^{t+Δt} = maintain(X̂ᵗ, command) and X̂ = C-estimator(X̃, scan); section 2
for the probabilistic approaches the baselines stand for.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from planning.certify import drive_bounds
from setfusion._typing import Pose
from setfusion.errors import ConfigError, SolverError
from setfusion.estimator.maintenance import maintain
from setfusion.estimator.state import Consensus
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world.odometry import (
    IncrementBounds,
    MotionCommand,
    OdometryErrorBounds,
    OdometryIncrement,
    odometer_pose,
)

if TYPE_CHECKING:
    from setfusion.estimator.cestimator import CEstimatorConfig
    from setfusion.world.laser import LaserSensor
    from setfusion.world.maps import WorldMap

    from .config import ExperimentConfig

Motion = MotionCommand | OdometryIncrement
"""One odometry motion: a turn-then-drive command or a robot-frame increment."""
MotionBounds = OdometryErrorBounds | IncrementBounds
"""The declared bounds of such motions."""

__all__ = [
    "BASELINES",
    "BeamSetLocalizer",
    "Belief",
    "Correction",
    "DeadReckoningLocalizer",
    "EkfTrackerLocalizer",
    "GlobalLocalizer",
    "GlobalPrior",
    "Localizer",
    "LocalizerSetup",
    "MclTrackerLocalizer",
    "Motion",
    "MotionBounds",
    "ParticleBelief",
    "SetMembershipLocalizer",
    "cestimator_config",
    "make_localizer",
    "maintenance_bounds",
]


@dataclass(frozen=True)
class Belief:
    """What the localizer believes at one instant.

    Attributes
    ----------
    pose : ndarray, shape (3,)
        The configuration the robot navigates from (X̂ or X̃, X̌, or the EKF mean).
    location : Ellipsoid or None
        The location set (the consensus' ellipse) or, for the EKF, its 3σ ellipse.
    orientation : AngleInterval or None
        The orientation set (for the EKF, the 3σ interval).
    state : object
        The localizer's own state (a ``Consensus``, an EKF state, ...).
    """

    pose: Pose
    location: Ellipsoid | None
    orientation: AngleInterval | None
    state: Any = None

    def contains(self, pose: Pose) -> bool | None:
        """Whether ``pose`` lies inside the set (location and orientation); ``None`` if no set."""
        if self.location is None or self.orientation is None:
            return None
        return bool(self.location.contains(pose[:2])) and bool(self.orientation.contains(pose[2]))


@dataclass(frozen=True)
class ParticleBelief(Belief):
    """A particle filter's belief: its set is the particle hull × the heading arc.

    ``location`` is the particles' 3σ ellipse (for plots); :meth:`contains` tests the hull.
    """

    def contains(self, pose: Any) -> bool | None:
        """Whether ``pose`` lies in the particle hull × heading arc."""
        return bool(self.state.contains(np.asarray(pose, dtype=float)))

    @property
    def set_area(self) -> float:
        """Area of the particle hull (in²)."""
        return self.state.hull_area()


@dataclass(frozen=True)
class Correction:
    """The outcome of one localization.

    Attributes
    ----------
    belief : Belief
        The belief after the correction.
    status : str
        Estimator status (e.g. ``"reduced"``, ``"unchanged"``, ``"rejected"``, ``"none"``).
    n_constraints : int
        Constraints used.
    n_rejected : int
        Constraints rejected as inconsistent.
    seconds : float
        Wall time of the correction.
    solver_fallback : bool
        A solver failed and a certified fallback gave the belief (closed form inside the
        estimator, or the maintained set X̃ kept unchanged).
    """

    belief: Belief
    status: str
    n_constraints: int = 0
    n_rejected: int = 0
    seconds: float = 0.0
    solver_fallback: bool = False


class Localizer(Protocol):
    """A localization strategy (pure: beliefs are immutable values)."""

    name: str

    def initial(self, pose: Pose) -> Belief:
        """The initial belief around the start configuration ``pose``."""
        ...

    def predict(self, belief: Belief, command: Motion) -> Belief:
        """Maintenance over one odometry motion."""
        ...

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """Localization from one scan."""
        ...


@dataclass(frozen=True)
class GlobalPrior:
    """What is known without a pose to start around: the robot is in the map's free space.

    Attributes
    ----------
    world : WorldMap
        The map (its free space, ``world.free_space``, holds the robot's position).
    location : Ellipsoid
        An ellipse containing the free space.
    orientation : AngleInterval
        The heading interval (the whole circle when the heading is unknown).
    """

    world: WorldMap
    location: Ellipsoid
    orientation: AngleInterval


class GlobalLocalizer(Localizer, Protocol):
    """A localizer that can also start from a :class:`GlobalPrior`."""

    def initial_global(self, prior: GlobalPrior) -> Belief:
        """The initial belief when only ``prior`` is known."""
        ...


def _consensus_belief(consensus: Consensus, pose: Pose | None = None) -> Belief:
    centre = consensus.pose if pose is None else pose
    return Belief(np.asarray(centre, dtype=float), consensus.location, consensus.orientation,
                  consensus)


def maintenance_bounds(command: Motion, bounds: MotionBounds) -> MotionBounds:
    """The bounds whose maintenance of ``command`` holds the robot's true motion.

    A turn-then-drive command's heading error may occur anywhere along the drive (the
    simulator's model, ``docs/certified_motion.md``, "Heading error anywhere along the
    drive"); the maintenance's lemma assumes it after the drive, so a drive is maintained with
    :func:`planning.certify.drive_bounds` (the turn's bound grown by the heading bound, the
    shortest length by the arc's chord). An increment of a logged robot keeps its bounds.
    """
    if isinstance(command, MotionCommand) and isinstance(bounds, OdometryErrorBounds):
        return drive_bounds(command, bounds)
    return bounds


@dataclass
class SetMembershipLocalizer:
    """The paper's C-estimator: consensus X̂ from each scan, maintained X̃ in between.

    Parameters
    ----------
    estimator : setfusion.estimator.cestimator.CEstimator
        The C-estimator (world, sensor, its config).
    bounds : OdometryErrorBounds or IncrementBounds
        Declared odometry bounds used by ``maintain``.
    position_radius, heading_halfwidth : float
        The initial consensus around the start.
    criterion : {"volume", "trace"}
        The maintenance's Minkowski-sum criterion.
    """

    estimator: Any
    bounds: MotionBounds
    position_radius: float = 1.0
    heading_halfwidth: float = 0.02
    criterion: Literal["volume", "trace"] = "volume"
    name: str = "c_estimator"

    def initial(self, pose: Pose) -> Belief:
        """The initial consensus (a disk and an interval around ``pose``)."""
        return _consensus_belief(
            Consensus.around(pose, self.position_radius, self.heading_halfwidth))

    def initial_global(self, prior: GlobalPrior) -> Belief:
        """The prior itself as the consensus: no global search (the set stays sound)."""
        return _consensus_belief(Consensus(prior.location, prior.orientation))

    def predict(self, belief: Belief, command: Motion) -> Belief:
        """X̃ = maintain(X̂, command), with bounds covering every heading history of a drive."""
        return _consensus_belief(
            maintain(belief.state, command, maintenance_bounds(command, self.bounds),
                     criterion=self.criterion))

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """X̂ = C-estimator(X̃, scan)."""
        t0 = time.perf_counter()
        try:
            result = self.estimator.estimate(belief.state, scan)
        except SolverError:
            # certified fallback: keep the maintained set X̃ (sound by maintenance) unchanged
            return Correction(belief=belief, status="solver_fallback",
                              seconds=time.perf_counter() - t0, solver_fallback=True)
        seconds = time.perf_counter() - t0
        status = getattr(result, "status", "")
        return Correction(
            belief=_consensus_belief(result.consensus),
            status=str(getattr(status, "value", status)),
            n_constraints=len(result.constraints),
            n_rejected=int(result.n_inconsistent),
            seconds=seconds,
            # the estimator's own record of a closed-form fallback
            solver_fallback=bool(getattr(result, "solver_fallback", None)),
        )


@dataclass
class BeamSetLocalizer:
    """The beam-set estimator (:mod:`setfusion.estimator.beams`) on an occupancy grid.

    Parameters
    ----------
    estimator : setfusion.estimator.beams.BeamSetEstimator
        The estimator (its field, declared bounds and settings).
    position_radius, heading_halfwidth : float
        The initial set around the start.
    """

    estimator: Any
    position_radius: float = 1.0
    heading_halfwidth: float = 0.02
    name: str = "beam_set"

    @staticmethod
    def _belief(state: Any) -> Belief:
        c = state.consensus
        return Belief(c.pose, c.location, c.orientation, state)

    def initial(self, pose: Pose) -> Belief:
        """A disk and an interval around ``pose``."""
        return self._belief(self.estimator.initial(pose, self.position_radius,
                                                   self.heading_halfwidth))

    def initial_global(self, prior: GlobalPrior) -> Belief:
        """The whole grid with unknown heading: a global search at the first scan."""
        return self._belief(self.estimator.initial_global())

    def predict(self, belief: Belief, command: Motion) -> Belief:
        """X̃ = maintain(X̂, u°) (cells moved by the box lemma in cell mode)."""
        if not isinstance(command, OdometryIncrement):
            raise ConfigError(f"{self.name}: expected odometry increments, found "
                              f"{type(command).__name__} (the beam set tracks logged runs)")
        return self._belief(self.estimator.predict(belief.state, command))

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """X̂ = the beam set of ``scan`` inside X̃ (X̃ kept when it is empty or fits badly)."""
        from setfusion.fusion.qrelaxed import BeamSet

        beams = BeamSet.from_ranges(scan.ranges, scan.angles, min_range=scan.min_range,
                                    max_range=scan.max_range, mount=scan.mount)
        up = self.estimator.correct(belief.state, beams)
        return Correction(belief=self._belief(up.state), status=up.status.value,
                          n_constraints=up.n_valid, seconds=up.seconds)


@dataclass
class DeadReckoningLocalizer:
    """Odometry alone: the robot navigates from its odometer reading X̌ and never corrects.

    The maintained consensus (a sound set that grows with every motion) is carried along for
    the records: it shows how large the uncertainty becomes without any sensing.

    Parameters
    ----------
    bounds : OdometryErrorBounds or IncrementBounds
        Declared odometry bounds (for the maintained set).
    position_radius, heading_halfwidth : float
        The initial set around the start.
    track_set : bool
        Maintain the set (default) or carry the pose only.
    """

    bounds: MotionBounds
    position_radius: float = 1.0
    heading_halfwidth: float = 0.02
    track_set: bool = True
    name: str = "dead_reckoning"

    def initial(self, pose: Pose) -> Belief:
        """X̌ = the start; the set is the initial consensus."""
        if not self.track_set:
            return Belief(np.asarray(pose, dtype=float), None, None, None)
        return _consensus_belief(
            Consensus.around(pose, self.position_radius, self.heading_halfwidth), pose)

    def predict(self, belief: Belief, command: Motion) -> Belief:
        """X̌ ← odometer_pose(X̌, command) (X̌ ⊕ u° for an increment); the set is maintained."""
        pose = np.asarray(odometer_pose(belief.pose, command) if isinstance(command, MotionCommand)
                          else command.apply(belief.pose), dtype=float)
        if belief.state is None:
            return Belief(pose, None, None, None)
        return _consensus_belief(
            maintain(belief.state, command, maintenance_bounds(command, self.bounds)), pose)

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """No correction."""
        return Correction(belief=belief, status="none")


@dataclass
class EkfTrackerLocalizer:
    """The EKF baseline (``setfusion.estimator.ekf.EkfLocalizer``) as a localizer.

    The belief's state is the pair (mean, covariance); its sets are the 3σ ellipse and
    interval (``EkfLocalizer.consensus(3)``), used to count how often the true pose is inside.

    Parameters
    ----------
    ekf : setfusion.estimator.ekf.EkfLocalizer
        The filter (its mean and covariance are overwritten from the belief before each
        step, so beliefs stay immutable values).
    position_sigma, heading_sigma : float
        Initial standard deviations (in, rad).
    sigma : float
        The σ multiple of the reported sets (3).
    """

    ekf: Any
    position_sigma: float = 1.0 / 3.0
    heading_sigma: float = 0.02 / 3.0
    sigma: float = 3.0
    name: str = "ekf"

    def _belief(self) -> Belief:
        c = self.ekf.consensus(self.sigma)
        state = (self.ekf.mean.copy(), self.ekf.covariance.copy())
        return Belief(self.ekf.mean.copy(), c.location, c.orientation, state)

    def _load(self, belief: Belief) -> None:
        mean, cov = belief.state
        self.ekf.mean = mean.copy()
        self.ekf.covariance = cov.copy()

    def initial(self, pose: Pose) -> Belief:
        """Mean at ``pose``, diagonal covariance from the initial standard deviations."""
        self.ekf.mean = np.asarray(pose, dtype=float).copy()
        self.ekf.covariance = np.diag(
            [self.position_sigma**2, self.position_sigma**2, self.heading_sigma**2])
        return self._belief()

    def predict(self, belief: Belief, command: Motion) -> Belief:
        """EKF time update with the odometry motion."""
        self._load(belief)
        self.ekf.predict(command)
        return self._belief()

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """EKF measurement update with the scan's lines."""
        self._load(belief)
        t0 = time.perf_counter()
        result = self.ekf.update(scan)
        seconds = time.perf_counter() - t0
        return Correction(belief=self._belief(),
                          status="updated" if result.used else "no constraints",
                          n_constraints=len(result.used), n_rejected=len(result.rejected),
                          seconds=seconds)


@dataclass
class MclTrackerLocalizer:
    """:class:`setfusion.estimator.mcl.MclLocalizer` as a localizer.

    Parameters
    ----------
    mcl : MclLocalizer
        The filter (its particles are loaded from the belief before each step).
    position_radius, heading_halfwidth : float
        The initial disk and interval (the C-estimator's initial set).
    """

    mcl: Any
    position_radius: float = 1.0
    heading_halfwidth: float = 0.02
    name: str = "mcl"

    def _belief(self) -> ParticleBelief:
        ps = self.mcl.particles
        return ParticleBelief(ps.mean, ps.ellipse(3.0), ps.heading_arc(), ps)

    def initial(self, pose: Pose) -> Belief:
        """Particles uniform in the initial disk × interval."""
        self.mcl.initialize(pose, self.position_radius, self.heading_halfwidth)
        return self._belief()

    def initial_global(self, prior: GlobalPrior) -> Belief:
        """Particles uniform over the free space × the whole circle (AMCL's global start).

        The filter's own map is ``prior.world`` (both are the setup's map).
        """
        self.mcl.initialize_global()
        return self._belief()

    def predict(self, belief: Belief, command: Motion) -> Belief:
        """Move the particles."""
        self.mcl.particles = belief.state
        self.mcl.predict(command)
        return self._belief()

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """Weight and resample."""
        self.mcl.particles = belief.state
        t0 = time.perf_counter()
        result = self.mcl.update(scan)
        return Correction(belief=self._belief(),
                          status="resampled" if result.resampled else "weighted",
                          seconds=time.perf_counter() - t0)


# ----------------------------------------------------------------------------- building
BASELINES: dict[str, str] = {
    "c_estimator": "workspace prior C, directed gate (shipped)",
    "c_estimator/plain": "no workspace prior, plain gate",
    "ekf/plain": "no workspace prior, plain gate (3σ set)",
    "ekf/prior": "workspace prior C (gate on 3σ ∩ C, mean projected into C), directed gate",
    "mcl": "workspace prior C (weight 0 outside), declared odometry bounds, floored box "
           "likelihood",
    "dead_reckoning": "odometry only; its set is the maintained odometric set",
}
"""The localizers of the baseline comparison, name → the prior knowledge it is given.

``c_estimator`` is the shipped C-estimator (workspace prior and directed gate);
``c_estimator/plain`` drops both (the gate the SUF prediction mirrors); ``ekf/plain`` is the
EKF searched by the plain gate on its 3σ set; ``ekf/prior`` gives it the C-estimator's prior
knowledge (3σ ellipse ∩ ``C`` in the gate, mean projected into ``C``, directed gate); ``mcl`` is
Monte Carlo localization (:mod:`setfusion.estimator.mcl`) with the workspace prior, the
declared odometry bounds and a floored bounded-box likelihood of the laser; ``dead_reckoning``
corrects nothing (its maintained odometric set is sound by construction)."""


def cestimator_config(config: ExperimentConfig, bounds: MotionBounds) -> CEstimatorConfig:
    """The ``CEstimatorConfig`` of the config's localization (the localizer's and the planner's)."""
    from setfusion.estimator.cestimator import CEstimatorConfig
    from setfusion.estimator.matching import MatchingConfig

    loc = config.localization
    return CEstimatorConfig(
        matching=MatchingConfig(rings=tuple(loc.rings), n_orientations=loc.n_orientations),
        method=loc.fusion,
        max_rejected=loc.q,
        odometry=bounds,
        trim_threshold=loc.gate.trim_threshold,
        max_trim_fraction=loc.gate.max_trim_fraction,
        max_unexplained=loc.gate.max_unexplained,
        directed_gate=loc.gate.directed,
        clip_to_workspace=loc.workspace_prior,
        robot_radius=config.robot.radius,  # one radius: the config's
        keep_prior=loc.keep_prior,
    )


class LocalizerSetup(Protocol):
    """What :func:`make_localizer` reads of a setup (:class:`experiments.runner.Setup` has it).

    Attributes
    ----------
    config : ExperimentConfig
        Its ``localization`` section and ``robot.radius``.
    world : WorldMap
        The map.
    sensor : LaserSensor
        The laser and its declared bounds.
    bounds : OdometryErrorBounds or IncrementBounds
        The declared odometry bounds.
    start_pose : ndarray, shape (3,)
        Where the EKF starts before its first ``initial``.
    """

    @property
    def config(self) -> ExperimentConfig: ...  # noqa: D102
    @property
    def world(self) -> WorldMap: ...  # noqa: D102
    @property
    def sensor(self) -> LaserSensor: ...  # noqa: D102
    @property
    def bounds(self) -> MotionBounds: ...  # noqa: D102
    @property
    def start_pose(self) -> Pose: ...  # noqa: D102


def make_localizer(setup: LocalizerSetup, name: str | None = None, seed: int = 0) -> Localizer:
    """A localizer on a prepared setup: the config's, or the baseline ``name``.

    Parameters
    ----------
    setup : LocalizerSetup
        The world, sensor, declared bounds, start pose and config (an
        :class:`experiments.runner.Setup`, or a replay's).
    name : str, optional
        A name of :data:`BASELINES` (its prior knowledge as stated there); ``None``: the
        config's ``localization.kind`` with the config's own settings.
    seed : int
        The particle filter's own seed.

    Raises
    ------
    ConfigError
        ``name`` is not a localizer.
    """
    loc = setup.config.localization
    r0, w0 = loc.initial.position_radius, loc.initial.heading_halfwidth
    label = loc.kind if name is None else name
    if label not in BASELINES and label not in ("ekf",):
        raise ConfigError(f"baseline: expected one of {', '.join(BASELINES)}, found {label!r}")
    kind, _, variant = label.partition("/")
    if kind == "dead_reckoning":
        return DeadReckoningLocalizer(setup.bounds, r0, w0)
    if kind == "mcl":
        from setfusion.estimator.mcl import MclConfig, MclLocalizer

        return MclTrackerLocalizer(
            MclLocalizer(setup.world, setup.sensor, setup.bounds,
                         MclConfig(seed=int(seed), robot_radius=setup.config.robot.radius)),
            r0, w0)
    if kind == "ekf":
        from setfusion.estimator.ekf import EkfConfig, EkfLocalizer
        from setfusion.estimator.matching import MatchingConfig

        prior = variant == "prior"
        ekf = EkfLocalizer(  # the initial disk / interval as 3σ sets of the Gaussian prior
            setup.world, setup.sensor, setup.bounds, setup.start_pose,
            np.diag([(r0 / 3.0) ** 2, (r0 / 3.0) ** 2, (w0 / 3.0) ** 2]),
            EkfConfig(matching=MatchingConfig(rings=tuple(loc.rings),
                                              n_orientations=loc.n_orientations),
                      workspace_prior=prior, directed_gate=prior,
                      robot_radius=setup.config.robot.radius))
        return EkfTrackerLocalizer(ekf, r0 / 3.0, w0 / 3.0, name=label)
    from setfusion.estimator.cestimator import CEstimator

    cfg = cestimator_config(setup.config, setup.bounds)
    if name is not None:  # a baseline: the prior knowledge its name states
        prior = variant != "plain"
        cfg = dataclasses.replace(cfg, clip_to_workspace=prior, directed_gate=prior)
    return SetMembershipLocalizer(CEstimator(setup.world, setup.sensor, cfg), setup.bounds,
                                  r0, w0, loc.maintenance, name=label)
