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
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from setfusion._typing import FloatArray, Pose
from setfusion.errors import SetFusionError, SolverError, ValidationError
from setfusion.sets import AngleInterval, Ellipsoid, wrap_angle
from setfusion.validation import check_shape
from setfusion.world.odometry import MotionCommand, OdometryErrorBounds, odometer_pose

from .robot import SimulatedRobot

Status = Literal["completed", "collided", "failed"]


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
    status : {"completed", "collided", "failed"}
        ``completed``: every leg finished; ``collided``: the robot hit something;
        ``failed``: an error stopped the run (see ``reason`` and ``where``).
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

    @property
    def collided(self) -> bool:
        """Whether the robot collided."""
        return self.collision is not None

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
        (:func:`planning.graph.sensing_headings`). ``None``: it scans at its arrival heading.

    Notes
    -----
    Paper, section 3 (Figure 1): the consensus X̂ is computed at the waypoint, maintained by
    odometry into X̃ while the robot moves, and corrected again at the next waypoint.
    """

    robot: SimulatedRobot
    localizer: Localizer
    waypoints: FloatArray
    delay: Callable[[float], float] | None = None
    progress: Callable[[int, int], None] | None = None
    on_leg: Callable[[int, list[WaypointRecord]], None] | None = None
    sensing_headings: FloatArray | None = None
    _trajectory: list[FloatArray] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        self.waypoints = check_shape(self.waypoints, (None, 2), "waypoints")
        if self.waypoints.shape[0] < 2:
            raise ValidationError(
                f"waypoints: expected at least 2 waypoints (rows of x, y), found "
                f"{self.waypoints.shape[0]}"
            )
        if self.sensing_headings is not None:
            self.sensing_headings = check_shape(
                self.sensing_headings, (self.waypoints.shape[0],), "sensing_headings")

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

    def _drive(self, predicted: Belief, estimated: Belief, target: FloatArray) -> Belief | None:
        """Drive to ``target``; returns the maintained belief on arrival, ``None`` on collision.

        With τ = 0 the robot heads for the target from X̂ᵗ. With τ > 0 it first drives τ on
        the command computed from X̃ᵗ (the estimate is not ready), then continues from
        X̃^{t+τ} = X̂ᵗ + ΔX̌^{t,t+τ} (section 3).
        """
        tau = 0.0
        if self.delay is not None:
            tau = self.delay(command_toward(predicted.pose, target).distance)
        if tau > 0.0:
            first = MotionCommand(turn=command_toward(predicted.pose, target).turn, distance=tau)
            if not self._execute(first):
                return None
            estimated = self.localizer.predict(estimated, first)  # X̃^{t+τ} = X̂ᵗ + ΔX̌
        command = command_toward(estimated.pose, target)
        if not self._execute(command):
            return None
        return self.localizer.predict(estimated, command)

    def _face(self, belief: Belief, index: int) -> Belief | None:
        """Turn in place to the waypoint's sensing heading (if any); ``None`` on collision."""
        if self.sensing_headings is None:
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
    def run(self, legs: int) -> TrackerResult:
        """Follow the path back and forth for ``legs`` legs (or until a collision).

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
        status: Status = "completed"
        reason = ""
        where: dict[str, int] = {}
        collision: CollisionRecord | None = None
        legs_completed = 0
        leg, index = 1, 0
        reported = 0  # records already passed to on_leg
        try:
            predicted = self.localizer.initial(self.robot.pose.copy())
            faced = self._face(predicted, 0)  # a disk turning in place cannot collide
            predicted = predicted if faced is None else faced
            record, estimated = self._localize(1, 0, predicted)
            records.append(record)
            for leg in range(1, legs + 1):
                for index in leg_order(m, leg)[1:]:
                    arrived = self._drive(predicted, estimated, self.waypoints[index])
                    if arrived is not None:
                        arrived = self._face(arrived, index)
                    if arrived is None:
                        pose = self.robot.pose.copy()
                        collision = CollisionRecord(leg, index + 1, pose[:2].copy(), pose)
                        status, reason = "collided", "the robot hit an obstacle"
                        where = {"leg": leg, "waypoint": index + 1}
                        break
                    predicted = arrived
                    record, estimated = self._localize(leg, index, predicted)
                    records.append(record)
                    if self.progress is not None:
                        self.progress(leg, index + 1)
                if self.on_leg is not None:
                    self.on_leg(leg, records[reported:])
                    reported = len(records)
                if collision is not None:
                    break
                legs_completed = leg
        except SetFusionError as exc:
            status = "failed"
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
            seconds=time.perf_counter() - t0,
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
