"""The path tracker: waypoint navigation with localization at every waypoint (section 3).

The robot moves along straight lines between the waypoints of a C-path. At each waypoint
the localizer updates the belief on the configuration (the C-estimator's consensus X̂; the
odometer's integrated pose X̌ for dead reckoning; the EKF's mean for the baseline); the robot
then turns toward the next waypoint as seen from its *estimated* configuration and drives
the estimated distance. Between two estimations the consensus is maintained with the
odometry (X̃). The path is followed back and forth (leg 1 s → g, leg 2 g → s, ...) for the
configured number of legs or until the robot collides.

With an estimation delay τ > 0 the estimate computed from the scan taken at the waypoint
becomes available only after the robot has driven τ toward the next waypoint (on the
command computed from X̃); it is then maintained over that motion,
X̃^{t+τ} = X̂^t + ΔX̌^{t,t+τ}, and the rest of the segment is re-planned from it.

Notes
-----
Paper: section 3 (waypoint navigation, the notation X, X̂, X̃, X̌ and the delay τ, Figure 1)
and section 5 (the back-and-forth tests and the drift, "the measured drifts separating the
actual robot configuration to the waypoint", Table 1).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal, Protocol

import numpy as np

from planning.certify import CertifyConfig, LegCertificate, certify_motion
from setfusion._typing import FloatArray, Pose
from setfusion.errors import SetFusionError, SolverError, ValidationError
from setfusion.sets import AngleInterval, Ellipsoid, wrap_angle
from setfusion.validation import check_shape
from setfusion.world.odometry import MotionCommand, OdometryErrorBounds, odometer_pose

from .robot import SimulatedRobot


class TrackerStatus(StrEnum):
    """How a run of the tracker ended."""

    COMPLETED = "completed"
    """Every leg finished."""
    COLLIDED = "collided"
    """The robot hit an obstacle or left the navigable surface."""
    FAILED = "failed"
    """A toolkit error stopped the run."""
    HALTED_SAFELY = "halted_safely"
    """The safety monitor stopped the robot: no motion toward the next waypoint certified."""


Status = TrackerStatus

HALT_REASON = "halted safely: uncertainty too large to proceed"
"""The reason of a run the safety monitor stopped (a distinct, reported outcome)."""


class MotionAction(StrEnum):
    """Why a motion was certified (the safety monitor's decision before moving)."""

    LEG = "leg"
    """The motion toward the path's next waypoint."""
    AFTER_RELOCALIZATION = "after_relocalization"
    """The motion toward the next waypoint, certified after localizing again."""
    INTERMEDIATE = "intermediate"
    """A motion to an inserted intermediate waypoint on the way to the next one."""
    REFUSED = "refused"
    """No motion certified: the robot halted (the motion was not executed)."""


class MonitorError(SetFusionError, ValueError):
    """The safety monitor cannot work with this localizer (it holds no guaranteed set)."""


@dataclass(frozen=True)
class SafetyMonitor:
    """Certify every motion with the set the tracker holds before commanding it.

    Parameters
    ----------
    bounds : OdometryErrorBounds
        The declared odometry bounds (those of the localizer's maintenance).
    enabled : bool
        Act on a failed certificate (localize again, insert an intermediate waypoint, halt);
        ``False`` only records the certificates (the paper's uncertified tracker).
    max_relocalize : int
        Extra localizations at the same place before inserting an intermediate waypoint.
    max_intermediate : int
        Intermediate waypoints inserted on the way to one waypoint before halting.
    min_leg : float
        Shortest intermediate motion tried (in); bisection of the straight line toward the
        waypoint stops below it.
    certify : CertifyConfig
        Resolution of the certificates.

    Notes
    -----
    The guarantee (``docs/certified_motion.md``): with the odometry errors inside ``bounds``
    and the localizer's set containing the true configuration, an executed motion never
    brings the robot's disk into an obstacle (:func:`planning.certify.certify_motion`).
    """

    bounds: OdometryErrorBounds
    enabled: bool = True
    max_relocalize: int = 2
    max_intermediate: int = 8
    min_leg: float = 2.0
    certify: CertifyConfig = field(default_factory=CertifyConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.bounds, OdometryErrorBounds):
            raise ValidationError(
                f"bounds: expected OdometryErrorBounds, found {type(self.bounds).__name__}")
        for name in ("max_relocalize", "max_intermediate"):
            v = getattr(self, name)
            if int(v) != v or v < 0:
                raise ValidationError(f"{name}: expected an integer >= 0, found {v!r}")
        if not (self.min_leg > 0.0 and math.isfinite(self.min_leg)):
            raise ValidationError(f"min_leg: expected a number > 0, found {self.min_leg!r}")


@dataclass(frozen=True)
class MotionCertificate:
    """The certificate of one motion the tracker considered.

    Attributes
    ----------
    leg, waypoint : int
        Leg (1-based) and the waypoint (1-based) the robot was heading for.
    action : MotionAction
        What the motion was (or ``REFUSED``: the robot halted instead).
    certified : bool
        The leg certificate's verdict.
    min_clearance : float
        Its guaranteed clearance (in).
    executed : bool
        Whether the motion was commanded.
    """

    leg: int
    waypoint: int
    action: MotionAction
    certified: bool
    min_clearance: float
    executed: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready data."""
        return {"waypoint": self.waypoint, "action": self.action.value,
                "certified": self.certified, "min_clearance": self.min_clearance,
                "executed": self.executed}


# ----------------------------------------------------------------------------- localizers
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
class Correction:
    """The outcome of one localization at a waypoint.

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
    """A localization strategy for the tracker (pure: beliefs are immutable values)."""

    name: str

    def initial(self, pose: Pose) -> Belief:
        """The initial belief around the start configuration ``pose``."""
        ...

    def predict(self, belief: Belief, command: MotionCommand) -> Belief:
        """Maintenance over one executed command (odometry)."""
        ...

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """Localization from one scan."""
        ...


# ----------------------------------------------------------------------------- records
@dataclass(frozen=True)
class WaypointRecord:
    """One visit of a waypoint (the robot arrived near it, before it localizes).

    Attributes
    ----------
    leg : int
        Leg number (1-based; odd legs s → g, even legs g → s).
    waypoint : int
        Waypoint number along the path (1-based, s is 1).
    target : ndarray, shape (2,)
        The waypoint's position.
    true_pose : ndarray, shape (3,)
        The actual configuration X on arrival.
    drift : float
        ‖X_xy − waypoint‖ (in): Table 1's drift.
    drift_x, drift_y : float
        Its signed components X_x − w_x and X_y − w_y.
    predicted : Belief
        The maintained belief X̃ on arrival (before the scan).
    estimated : Belief
        The belief after localization (X̂; equal to ``predicted`` for dead reckoning).
    inside_predicted, inside_estimated : bool or None
        Whether X lies in the maintained / estimated set (``None`` when there is no set).
    estimation_status : str
        The localizer's status for this waypoint.
    n_constraints, n_rejected : int
        Constraints used and rejected by the estimator.
    estimate_seconds : float
        Wall time of the correction (kept out of deterministic outputs).
    solver_fallback : bool
        The correction fell back to a certified method after a solver failure.
    """

    leg: int
    waypoint: int
    target: FloatArray
    true_pose: Pose
    drift: float
    drift_x: float
    drift_y: float
    predicted: Belief
    estimated: Belief
    inside_predicted: bool | None
    inside_estimated: bool | None
    estimation_status: str
    n_constraints: int
    n_rejected: int
    estimate_seconds: float
    solver_fallback: bool = False


@dataclass(frozen=True)
class CollisionRecord:
    """Where the robot hit an obstacle.

    Attributes
    ----------
    leg : int
        The leg during which it collided.
    waypoint : int
        The waypoint it was heading for.
    position : ndarray, shape (2,)
        Robot centre at the first contact.
    true_pose : ndarray, shape (3,)
        Configuration at contact.
    """

    leg: int
    waypoint: int
    position: FloatArray
    true_pose: Pose


@dataclass(frozen=True)
class TrackerResult:
    """The outcome of tracking a path back and forth.

    Attributes
    ----------
    status : TrackerStatus
        ``completed``: every leg finished; ``collided``: the robot hit something;
        ``failed``: an error stopped the run; ``halted_safely``: the safety monitor stopped
        the robot because no motion certified (see ``reason`` and ``where``).
    reason : str
        Why the run stopped early (empty when completed).
    where : dict
        ``{"leg": ..., "waypoint": ...}`` of the stop (empty when completed).
    waypoints : ndarray, shape (m, 2)
        The path's waypoints.
    legs : int
        Legs requested.
    legs_completed : int
        Legs finished.
    records : tuple of WaypointRecord
        Every visited waypoint, in order.
    collision : CollisionRecord or None
        The collision, if any.
    trajectory : ndarray, shape (T, 3)
        True configurations after every motion (for plots).
    localizer : str
        The localizer's name.
    seconds : float
        Wall time of the whole run.
    certificates : tuple of MotionCertificate
        Every motion's certificate, in order (empty without a :class:`SafetyMonitor`).
    """

    status: Status
    reason: str
    where: dict[str, int]
    waypoints: FloatArray
    legs: int
    legs_completed: int
    records: tuple[WaypointRecord, ...]
    collision: CollisionRecord | None
    trajectory: FloatArray
    localizer: str
    seconds: float = 0.0
    certificates: tuple[MotionCertificate, ...] = ()

    @property
    def collided(self) -> bool:
        """Whether the robot collided."""
        return self.collision is not None

    @property
    def halted_safely(self) -> bool:
        """Whether the safety monitor stopped the robot before an uncertified motion."""
        return self.status is TrackerStatus.HALTED_SAFELY

    def leg_certificate(self, leg: int) -> dict[str, Any] | None:
        """The certificate of one leg: all its executed motions certified, the least clearance.

        ``None`` when the run carried no monitor or the leg was not started.
        """
        motions = [c for c in self.certificates if c.leg == leg]
        if not motions:
            return None
        done = [c for c in motions if c.executed]
        return {
            "certified": bool(done) and all(c.certified for c in done),
            "min_clearance": min((c.min_clearance for c in done), default=float("nan")),
            "motions": [c.to_dict() for c in motions],
        }

    @property
    def max_drift(self) -> float:
        """Largest drift over all visited waypoints (in)."""
        return max((r.drift for r in self.records), default=0.0)

    def drifts(self) -> FloatArray:
        """Drift of every record, in visiting order."""
        return np.array([r.drift for r in self.records])

    @property
    def solver_fallbacks(self) -> int:
        """Waypoints whose correction fell back to a certified method after a solver failure."""
        return sum(r.solver_fallback for r in self.records)

    def containment(self) -> tuple[int, int]:
        """``(inside, total)`` over records that have an estimated set."""
        flags = [r.inside_estimated for r in self.records if r.inside_estimated is not None]
        return int(sum(flags)), len(flags)


@dataclass(frozen=True)
class LegCheckpoint:
    """The state of a tracking run at the end of one leg: everything needed to continue it.

    A run restored from its checkpoints (:meth:`PathTracker.run` with ``resume``) continues
    exactly as the uninterrupted run would have: the same robot (true pose, odometer, the
    states of its two random streams), the same beliefs, and the records, certificates and
    trajectory of the legs already done.

    Attributes
    ----------
    leg : int
        The leg just finished (1-based).
    legs_completed : int
        Legs finished without a stop (``leg``, or ``leg − 1`` when this leg ended the run).
    status, reason : str
        The run's status after this leg (``completed`` while it goes on) and why it stopped.
    where : dict
        ``{"leg", "waypoint"}`` of a stop (empty while the run goes on).
    collision : CollisionRecord or None
        The collision that ended the run on this leg, if any.
    records : tuple of WaypointRecord
        This leg's visits (the first leg's also holds the start's).
    certificates : tuple of MotionCertificate
        This leg's motion certificates.
    trajectory : ndarray, shape (T, 3)
        True configurations after this leg's motions (the first leg's starts at the start).
    predicted, estimated : Belief
        The maintained belief X̃ and the estimate X̂ the next leg starts from.
    robot : dict
        :meth:`SimulatedRobot.state` after the leg.
    seconds : float
        Tracker wall time up to the end of this leg (over every process that ran it).
    """

    leg: int
    legs_completed: int
    status: str
    reason: str
    where: dict[str, int]
    collision: CollisionRecord | None
    records: tuple[WaypointRecord, ...]
    certificates: tuple[MotionCertificate, ...]
    trajectory: FloatArray
    predicted: Belief
    estimated: Belief
    robot: dict[str, Any]
    seconds: float

    @property
    def stopped(self) -> bool:
        """Whether the run ended on this leg (a collision or a safe halt)."""
        return self.status != TrackerStatus.COMPLETED.value


def leg_order(n_waypoints: int, leg: int) -> list[int]:
    """0-based waypoint indices visited on ``leg`` (1-based), start included.

    Odd legs go s → g (0, 1, ..., m−1), even legs g → s (m−1, ..., 0).
    """
    forward = list(range(n_waypoints))
    return forward if leg % 2 == 1 else forward[::-1]


def command_toward(estimate: Pose, target: FloatArray) -> MotionCommand:
    """The command that reaches ``target`` from ``estimate``: turn toward it, drive the distance.

    Notes
    -----
    Section 3's waypoint navigation: φ = wrap(atan2(Δy, Δx) − θ̂), d = ‖Δ‖, Δ = w − x̂.
    """
    delta = np.asarray(target, dtype=float) - estimate[:2]  # Δ = w − x̂
    distance = float(math.hypot(delta[0], delta[1]))  # d = ‖Δ‖
    if distance == 0.0:
        return MotionCommand(turn=0.0, distance=0.0)
    turn = float(wrap_angle(math.atan2(delta[1], delta[0]) - estimate[2]))  # φ = atan2 − θ̂
    return MotionCommand(turn=turn, distance=distance)


@dataclass
class PathTracker:
    """Waypoint navigation back and forth along a path.

    Parameters
    ----------
    robot : SimulatedRobot
        The simulated robot, placed at the start configuration.
    localizer : Localizer
        C-estimator, dead reckoning or EKF (:class:`SetMembershipLocalizer`,
        :class:`DeadReckoningLocalizer`, :class:`EkfTrackerLocalizer`).
    waypoints : array_like, shape (m, 2)
        The path's waypoints, s first, g last (m ≥ 2).
    delay : callable, optional
        ``delay(segment_length) -> τ`` in inches (the estimation delay); ``None`` for τ = 0.
    progress : callable, optional
        Called with ``(leg, waypoint)`` after every waypoint (progress bars).
    on_leg : callable, optional
        Called with ``(leg, records)`` after every finished leg with the records of that leg
        (the first call also carries the start's record): incremental outputs.
    sensing_headings : array_like, shape (m,), optional
        A heading per waypoint (rad): on arrival the robot turns in place to it (commanded from
        its estimate) before it scans — the planner's rule for a partial field-of-view laser
        (:func:`planning.graph.sensing_headings`). ``None`` (or NaN at a waypoint): it scans
        at its arrival heading.
    monitor : SafetyMonitor, optional
        Certify every motion with the set the localizer holds (and, when enabled, never
        command one that does not certify).
    on_checkpoint : callable, optional
        Called with a :class:`LegCheckpoint` after every finished leg (after ``on_leg``): the
        state a killed run is resumed from.

    Notes
    -----
    Paper, section 3 (Figure 1): the consensus X̂ is computed at the waypoint, maintained by
    odometry into X̃ while the robot moves, and corrected again at the next waypoint. The
    safety monitor is ``docs/certified_motion.md``'s: before each motion the set held is
    swept along it (:func:`planning.certify.certify_motion`); if it does not certify, the
    robot localizes again, else moves to an intermediate waypoint whose motion certifies
    (bisection toward the waypoint), else halts safely.
    """

    robot: SimulatedRobot
    localizer: Localizer
    waypoints: FloatArray
    delay: Callable[[float], float] | None = None
    progress: Callable[[int, int], None] | None = None
    on_leg: Callable[[int, list[WaypointRecord]], None] | None = None
    sensing_headings: FloatArray | None = None
    monitor: SafetyMonitor | None = None
    on_checkpoint: Callable[[LegCheckpoint], None] | None = None
    _trajectory: list[FloatArray] = field(init=False, default_factory=list)
    _certs: list[MotionCertificate] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        self.waypoints = check_shape(self.waypoints, (None, 2), "waypoints")
        if self.waypoints.shape[0] < 2:
            raise ValidationError(
                f"waypoints: expected at least 2 waypoints (rows of x, y), found "
                f"{self.waypoints.shape[0]}"
            )
        if self.sensing_headings is not None:
            raw = np.asarray(self.sensing_headings)
            gaps = np.isnan(raw) if raw.dtype.kind == "f" else np.zeros(raw.shape, dtype=bool)
            heads = check_shape(np.where(gaps, 0.0, raw), (self.waypoints.shape[0],),
                                "sensing_headings")  # NaN allowed: no turn at that waypoint
            self.sensing_headings = np.where(gaps, np.nan, heads)

    # ------------------------------------------------------------------ one waypoint
    def _localize(self, leg: int, index: int, predicted: Belief) -> tuple[WaypointRecord, Belief]:
        """Scan at the waypoint, correct, and record the visit."""
        correction = self.localizer.correct(predicted, self.robot.scan())
        true_pose = self.robot.pose.copy()
        w = self.waypoints[index]
        dx, dy = float(true_pose[0] - w[0]), float(true_pose[1] - w[1])
        record = WaypointRecord(
            leg=leg,
            waypoint=index + 1,
            target=w.copy(),
            true_pose=true_pose,
            drift=float(math.hypot(dx, dy)),  # ‖X_xy − w‖
            drift_x=dx,
            drift_y=dy,
            predicted=predicted,
            estimated=correction.belief,
            inside_predicted=predicted.contains(true_pose),
            inside_estimated=correction.belief.contains(true_pose),
            estimation_status=correction.status,
            n_constraints=correction.n_constraints,
            n_rejected=correction.n_rejected,
            estimate_seconds=correction.seconds,
            solver_fallback=correction.solver_fallback,
        )
        return record, correction.belief

    def _certificate(self, belief: Belief, command: MotionCommand) -> LegCertificate | None:
        """The certificate of ``command`` from the set of ``belief`` (``None`` without one)."""
        if self.monitor is None:
            return None
        from setfusion.estimator.state import Consensus

        if not isinstance(belief.state, Consensus):
            if self.monitor.enabled:
                raise MonitorError(
                    f"monitor: expected a localizer holding a guaranteed set (a Consensus), "
                    f"found {self.localizer.name!r} holding {type(belief.state).__name__}")
            return None
        return certify_motion(self.robot.world, belief.state, command, self.monitor.bounds,
                              self.robot.radius, config=self.monitor.certify)

    def _note(self, leg: int, index: int, action: MotionAction,
              cert: LegCertificate | None, executed: bool) -> None:
        if cert is not None:
            self._certs.append(MotionCertificate(leg, index + 1, action, bool(cert.certified),
                                                 float(cert.min_clearance), executed))

    def _blocked(self, cert: LegCertificate | None) -> bool:
        """Whether the monitor forbids the motion of ``cert``."""
        return (self.monitor is not None and self.monitor.enabled and cert is not None
                and not cert.certified)

    def _drive(self, predicted: Belief, estimated: Belief, target: FloatArray, *,
               leg: int = 0, index: int = 0,
               action: MotionAction = MotionAction.LEG) -> tuple[Belief | None, bool]:
        """Drive to ``target``; returns (the maintained belief on arrival or ``None``, halted).

        With τ = 0 the robot heads for the target from X̂ᵗ. With τ > 0 it first drives τ on
        the command computed from X̃ᵗ (the estimate is not ready), then continues from
        X̃^{t+τ} = X̂ᵗ + ΔX̌^{t,t+τ} (section 3). With a safety monitor each of these commands
        is certified first with the set held when it is issued; an uncertified one is not
        executed and the drive reports ``halted``.
        """
        tau = 0.0
        if self.delay is not None:
            tau = self.delay(command_toward(predicted.pose, target).distance)
        if tau > 0.0:
            first = MotionCommand(turn=command_toward(predicted.pose, target).turn, distance=tau)
            cert = self._certificate(predicted, first)
            if self._blocked(cert):
                self._note(leg, index, MotionAction.REFUSED, cert, False)
                return None, True
            self._note(leg, index, action, cert, True)
            if not self._execute(first):
                return None, False
            estimated = self.localizer.predict(estimated, first)  # X̃^{t+τ} = X̂ᵗ + ΔX̌
        command = command_toward(estimated.pose, target)
        cert = self._certificate(estimated, command)
        if self._blocked(cert):
            self._note(leg, index, MotionAction.REFUSED, cert, False)
            return None, True
        self._note(leg, index, action, cert, True)
        if not self._execute(command):
            return None, False
        return self.localizer.predict(estimated, command), False

    def _certified_now(self, belief: Belief, target: FloatArray) -> bool:
        cert = self._certificate(belief, command_toward(belief.pose, target))
        return cert is not None and cert.certified

    def _intermediate(self, belief: Belief, target: FloatArray) -> FloatArray | None:
        """The farthest point ``x̂ + f (w − x̂)``, f = 1/2, 1/4, …, whose motion certifies."""
        assert self.monitor is not None
        start = belief.pose[:2]
        length = float(np.hypot(*(target - start)))
        f = 0.5
        while f * length >= self.monitor.min_leg:
            sub = start + f * (target - start)
            if self._certified_now(belief, sub):
                return sub
            f *= 0.5
        return None

    def _goto(self, leg: int, index: int, predicted: Belief,
              estimated: Belief) -> tuple[Belief | None, Belief, bool]:
        """Reach waypoint ``index`` under the monitor: (arrived belief or None, estimate, halted).

        If the motion toward the waypoint does not certify from the set held, the robot
        localizes again (up to ``max_relocalize`` times), then moves to an intermediate
        waypoint that certifies and localizes there (up to ``max_intermediate`` times); when
        neither certifies it halts safely, without moving.
        """
        target = self.waypoints[index]
        mon = self.monitor
        action = MotionAction.LEG
        if mon is not None and mon.enabled and self.delay is None:
            hops = 0
            while not self._certified_now(estimated, target):
                for _ in range(mon.max_relocalize):
                    estimated = self.localizer.correct(estimated, self.robot.scan()).belief
                    predicted = estimated
                    if self._certified_now(estimated, target):
                        action = MotionAction.AFTER_RELOCALIZATION
                        break
                else:
                    sub = self._intermediate(estimated, target) if hops < mon.max_intermediate \
                        else None
                    if sub is None:
                        cert = self._certificate(estimated, command_toward(estimated.pose, target))
                        self._note(leg, index, MotionAction.REFUSED, cert, False)
                        return None, estimated, True
                    hops += 1
                    arrived, halted = self._drive(estimated, estimated, sub, leg=leg,
                                                  index=index, action=MotionAction.INTERMEDIATE)
                    if arrived is None:
                        return None, estimated, halted
                    estimated = self.localizer.correct(arrived, self.robot.scan()).belief
                    predicted = estimated
                    continue
                break
        arrived, halted = self._drive(predicted, estimated, target, leg=leg, index=index,
                                      action=action)
        return arrived, estimated, halted

    def _face(self, belief: Belief, index: int) -> Belief | None:
        """Turn in place to the waypoint's sensing heading (if any); ``None`` on collision."""
        if self.sensing_headings is None or math.isnan(self.sensing_headings[index]):
            return belief
        turn = float(wrap_angle(self.sensing_headings[index] - belief.pose[2]))  # θ* − θ̂
        command = MotionCommand(turn=turn, distance=0.0)
        if not self._execute(command):
            return None
        return self.localizer.predict(belief, command)

    def _execute(self, command: MotionCommand) -> bool:
        """Execute one command on the robot; ``False`` if it collided."""
        outcome = self.robot.move(command)
        self._trajectory.append(outcome.end.copy())
        return not outcome.collided

    # ------------------------------------------------------------------ the run
    def run(self, legs: int, resume: Sequence[LegCheckpoint] = ()) -> TrackerResult:
        """Follow the path back and forth for ``legs`` legs (or until a collision or a halt).

        Parameters
        ----------
        legs : int
            Legs to follow.
        resume : sequence of LegCheckpoint
            The checkpoints of legs 1..k of an earlier run of the same setup and seed: the
            robot and the beliefs are restored from the last one and the run continues with
            leg k + 1; legs 1..k are not run again (their records, certificates and trajectory
            are the checkpoints'). A run that stopped on leg k is returned as it stopped.

        Returns
        -------
        TrackerResult
            Status, per-waypoint records and the collision, if any. Toolkit errors
            (:class:`~setfusion.errors.SetFusionError`) raised by the localizer end the run
            with status ``failed``, the reason and where.
        """
        t0 = time.perf_counter()
        m = self.waypoints.shape[0]
        records: list[WaypointRecord] = []
        self._trajectory = [self.robot.pose.copy()]
        self._certs = []
        status: Status = TrackerStatus.COMPLETED
        reason = ""
        where: dict[str, int] = {}
        collision: CollisionRecord | None = None
        legs_completed = 0
        leg, index = 1, 0
        done = 0  # legs restored from checkpoints
        elapsed = 0.0  # their tracker wall time
        if resume:
            for n, cp in enumerate(resume, start=1):
                if cp.leg != n:
                    raise ValidationError(
                        f"resume: expected the checkpoints of legs 1, 2, ... in order, found "
                        f"leg {cp.leg} at position {n}")
            last = resume[-1]
            records = [r for cp in resume for r in cp.records]
            self._trajectory = [p.copy() for cp in resume for p in cp.trajectory]
            self._certs = [c for cp in resume for c in cp.certificates]
            self.robot.restore(last.robot)
            predicted, estimated = last.predicted, last.estimated
            status, reason, where = TrackerStatus(last.status), last.reason, dict(last.where)
            collision, legs_completed = last.collision, last.legs_completed
            done, elapsed = last.leg, last.seconds
        # records, trajectory and certificates of the legs before this one (the first leg's
        # trajectory starts with the start pose)
        reported = len(records)
        marks = (len(self._trajectory) if resume else 0, len(self._certs))
        try:
            if not resume:
                predicted = self.localizer.initial(self.robot.pose.copy())
                faced = self._face(predicted, 0)  # a disk turning in place cannot collide
                predicted = predicted if faced is None else faced
                record, estimated = self._localize(1, 0, predicted)
                records.append(record)
            first = done + 1 if status is TrackerStatus.COMPLETED else legs + 1
            for leg in range(first, legs + 1):
                for index in leg_order(m, leg)[1:]:
                    arrived, estimated, halted = self._goto(leg, index, predicted, estimated)
                    if halted:
                        status, reason = TrackerStatus.HALTED_SAFELY, HALT_REASON
                        where = {"leg": leg, "waypoint": index + 1}
                        break
                    if arrived is not None:
                        arrived = self._face(arrived, index)
                    if arrived is None:
                        pose = self.robot.pose.copy()
                        collision = CollisionRecord(leg, index + 1, pose[:2].copy(), pose)
                        status, reason = TrackerStatus.COLLIDED, "the robot hit an obstacle"
                        where = {"leg": leg, "waypoint": index + 1}
                        break
                    predicted = arrived
                    record, estimated = self._localize(leg, index, predicted)
                    records.append(record)
                    if self.progress is not None:
                        self.progress(leg, index + 1)
                stopped = collision is not None or status is TrackerStatus.HALTED_SAFELY
                if not stopped:
                    legs_completed = leg
                if self.on_leg is not None:
                    self.on_leg(leg, records[reported:])
                if self.on_checkpoint is not None:
                    self.on_checkpoint(LegCheckpoint(
                        leg=leg, legs_completed=legs_completed, status=status.value,
                        reason=reason, where=dict(where), collision=collision,
                        records=tuple(records[reported:]),
                        certificates=tuple(self._certs[marks[1]:]),
                        trajectory=np.array(self._trajectory[marks[0]:]).reshape(-1, 3),
                        predicted=predicted, estimated=estimated, robot=self.robot.state(),
                        seconds=elapsed + time.perf_counter() - t0))
                reported, marks = len(records), (len(self._trajectory), len(self._certs))
                if stopped:
                    break
        except SetFusionError as exc:
            status = TrackerStatus.FAILED
            reason = f"{type(exc).__name__}: {exc}"
            where = {"leg": leg, "waypoint": index + 1}
        return TrackerResult(
            status=status,
            reason=reason,
            where=where,
            waypoints=self.waypoints.copy(),
            legs=legs,
            legs_completed=legs_completed,
            records=tuple(records),
            collision=collision,
            trajectory=np.array(self._trajectory),
            localizer=self.localizer.name,
            seconds=elapsed + time.perf_counter() - t0,
            certificates=tuple(self._certs),
        )


# ----------------------------------------------------------------------------- localizers
def _consensus_belief(consensus: Any, pose: Pose | None = None) -> Belief:
    centre = consensus.pose if pose is None else pose
    return Belief(
        pose=np.asarray(centre, dtype=float),
        location=consensus.location,
        orientation=consensus.orientation,
        state=consensus,
    )


def initial_consensus(pose: Pose, position_radius: float, heading_halfwidth: float) -> Any:
    """The initial consensus: a disk of ``position_radius`` and an interval around ``pose``."""
    from setfusion.estimator.state import Consensus

    return Consensus.around(pose, position_radius, heading_halfwidth)


@dataclass
class SetMembershipLocalizer:
    """The paper's C-estimator: consensus X̂ from each scan, maintained X̃ in between.

    Parameters
    ----------
    estimator : setfusion.estimator.cestimator.CEstimator
        The C-estimator (world, sensor, its config).
    bounds : OdometryErrorBounds
        Declared odometry bounds used by ``maintain``.
    position_radius, heading_halfwidth : float
        The initial consensus around the start.

    Notes
    -----
    Paper, section 3: X̃^{t+Δt} = maintain(X̂ᵗ, command) and X̂ = C-estimator(X̃, scan).
    """

    estimator: Any
    bounds: OdometryErrorBounds
    position_radius: float = 1.0
    heading_halfwidth: float = 0.02
    criterion: Literal["volume", "trace"] = "volume"
    name: str = "c_estimator"

    def initial(self, pose: Pose) -> Belief:
        """The initial consensus (a disk and an interval around ``pose``)."""
        return _consensus_belief(
            initial_consensus(pose, self.position_radius, self.heading_halfwidth)
        )

    def predict(self, belief: Belief, command: MotionCommand) -> Belief:
        """X̃ = maintain(X̂, command)."""
        from setfusion.estimator.maintenance import maintain

        return _consensus_belief(
            maintain(belief.state, command, self.bounds, criterion=self.criterion)
        )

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
        # the estimator's own record of a closed-form fallback (read here and nowhere else)
        fallback = bool(getattr(result, "solver_fallback", None))
        return Correction(
            belief=_consensus_belief(result.consensus),
            status=_status_text(result),
            n_constraints=len(result.constraints),
            n_rejected=int(result.n_inconsistent),
            seconds=seconds,
            solver_fallback=fallback,
        )


def _status_text(result: Any) -> str:
    status = getattr(result, "status", "")
    return str(getattr(status, "value", status))


@dataclass
class DeadReckoningLocalizer:
    """Odometry alone: the robot navigates from its odometer reading X̌ and never corrects.

    The maintained consensus (a sound set that grows with every motion) is carried along for
    the records: it shows how large the uncertainty becomes without any sensing.

    Parameters
    ----------
    bounds : OdometryErrorBounds
        Declared odometry bounds (for the maintained set).
    position_radius, heading_halfwidth : float
        The initial set around the start.
    track_set : bool
        Maintain the set (default) or carry the pose only.
    """

    bounds: OdometryErrorBounds
    position_radius: float = 1.0
    heading_halfwidth: float = 0.02
    track_set: bool = True
    name: str = "dead_reckoning"

    def initial(self, pose: Pose) -> Belief:
        """X̌ = the start; the set is the initial consensus."""
        if not self.track_set:
            return Belief(np.asarray(pose, dtype=float), None, None, None)
        return _consensus_belief(
            initial_consensus(pose, self.position_radius, self.heading_halfwidth), pose
        )

    def predict(self, belief: Belief, command: MotionCommand) -> Belief:
        """X̌ ← odometer_pose(X̌, command); the set is maintained alongside."""
        pose = np.asarray(odometer_pose(belief.pose, command), dtype=float)
        if belief.state is None:
            return Belief(pose, None, None, None)
        from setfusion.estimator.maintenance import maintain

        return _consensus_belief(maintain(belief.state, command, self.bounds), pose)

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """No correction."""
        return Correction(belief=belief, status="none")


@dataclass
class EkfTrackerLocalizer:
    """The EKF baseline (``setfusion.estimator.ekf.EkfLocalizer``) as a tracker localizer.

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
            [self.position_sigma**2, self.position_sigma**2, self.heading_sigma**2]
        )
        return self._belief()

    def predict(self, belief: Belief, command: MotionCommand) -> Belief:
        """EKF time update with the odometry command."""
        self._load(belief)
        self.ekf.predict(command)
        return self._belief()

    def correct(self, belief: Belief, scan: Any) -> Correction:
        """EKF measurement update with the scan's lines."""
        self._load(belief)
        t0 = time.perf_counter()
        result = self.ekf.update(scan)
        seconds = time.perf_counter() - t0
        return Correction(
            belief=self._belief(),
            status="updated" if result.used else "no constraints",
            n_constraints=len(result.used),
            n_rejected=len(result.rejected),
            seconds=seconds,
        )
