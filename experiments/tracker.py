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

The tracker's parts live in their own modules: the localizers (:mod:`experiments.localizers`),
the safety monitor (:mod:`experiments.monitor`), the records of a run
(:mod:`experiments.records`) and the run's state with its per-leg checkpoints
(:mod:`experiments.checkpoint`). This module is the tracking loop.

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

import numpy as np

from planning.certify import LegCertificate
from setfusion._typing import FloatArray
from setfusion.errors import SetFusionError, ValidationError
from setfusion.sets import wrap_angle
from setfusion.validation import check_shape
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import MotionCommand

from .checkpoint import LegCheckpoint, RunState
from .localizers import Belief, Localizer
from .monitor import MotionAction, MotionCertificate, SafetyMonitor, command_toward
from .records import (
    HALT_REASON,
    CollisionRecord,
    MotionRecord,
    TrackerResult,
    TrackerStatus,
    WaypointRecord,
    motion_kinds,
)
from .robot import SimulatedRobot

__all__ = ["PathTracker", "collision_reason", "command_toward", "leg_order"]


def collision_reason(world: WorldMap, obstacle: int | None) -> str:
    """The reason a run stopped on a collision, saying what the robot's disk touched.

    Parameters
    ----------
    world : WorldMap
        The map the robot drove on.
    obstacle : int or None
        The simulator's contact (:attr:`experiments.robot.CollisionEvent.obstacle`): an index
        into ``world.obstacles``, ``-1`` for the boundary's edge, ``None`` when unknown.

    Returns
    -------
    str
        ``"the robot's disk touched obstacle 'NAME'"``, ``"the robot's disk left the
        workspace (it reached the boundary's edge)"`` (a wall or not, see
        ``world.boundary_visible``), or, when unknown, both possibilities.
    """
    if obstacle is None:
        return "the robot's disk touched an obstacle or left the workspace"
    if obstacle < 0:
        edge = "the boundary wall" if world.boundary_visible else "the edge of the workspace"
        return f"the robot's disk left the workspace (it reached {edge})"
    names = list(world.obstacle_names)
    name = names[obstacle] if obstacle < len(names) else str(obstacle)
    return f"the robot's disk touched obstacle '{name}'"


def leg_order(n_waypoints: int, leg: int) -> list[int]:
    """0-based waypoint indices visited on ``leg`` (1-based), start included.

    Odd legs go s → g (0, 1, ..., m−1), even legs g → s (m−1, ..., 0).
    """
    forward = list(range(n_waypoints))
    return forward if leg % 2 == 1 else forward[::-1]


@dataclass
class PathTracker:
    """Waypoint navigation back and forth along a path.

    Parameters
    ----------
    robot : SimulatedRobot
        The simulated robot, placed at the start configuration.
    localizer : Localizer
        C-estimator, dead reckoning, EKF or MCL (:mod:`experiments.localizers`).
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
    (bisection toward the waypoint), else halts safely. Sensing turns (the turns in place to
    ``sensing_headings``, at the start too) are certified in the same way from the set held
    on arrival: a turn in place may translate the robot by up to the declared distance noise
    η_d, and the certificate sweeps arc lengths in ``[−η_d, η_d]``; one that does not
    certify is not executed: the robot scans at its arrival heading and halts safely. Every
    executed motion is recorded (:class:`~experiments.records.MotionRecord`, in
    ``TrackerResult.motions``) with its certificate, ``None`` without a monitor.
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
    _state: RunState = field(init=False, repr=False)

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
        state = self._restore(resume) if resume else RunState([self.robot.pose.copy()])
        self._state = state
        leg, index = 1, 0
        try:
            if not resume:  # the start: localize there, facing its sensing heading
                start = self.localizer.initial(self.robot.pose.copy())
                faced, halted = self._face(start, 1, 0)
                if faced is None and not halted:  # the turn's translation hit something
                    self._collided(1, 0)
                else:
                    self._localize(1, 0, start if faced is None else faced)
                    if halted:
                        self._halt_turn(1, 0)
            first = legs + 1 if state.stopped else state.leg + 1  # a stopped run stays stopped
            for leg in range(first, legs + 1):
                for index in leg_order(self.waypoints.shape[0], leg)[1:]:
                    if not self._visit(leg, index):
                        break
                if self.on_leg is not None:
                    self.on_leg(leg, state.leg_records())
                checkpoint = state.end_leg(leg, self.robot.state(), time.perf_counter() - t0)
                if self.on_checkpoint is not None:
                    self.on_checkpoint(checkpoint)
                if state.stopped:
                    break
        except SetFusionError as exc:
            state.stop(TrackerStatus.FAILED, f"{type(exc).__name__}: {exc}", leg, index)
        return state.result(self.waypoints, legs, self.localizer.name, time.perf_counter() - t0)

    def _restore(self, resume: Sequence[LegCheckpoint]) -> RunState:
        """The run's state after the checkpoints, the robot as it was after the last one."""
        state = RunState.resumed(resume)
        self.robot.restore(resume[-1].robot)
        return state

    def _visit(self, leg: int, index: int) -> bool:
        """Drive to waypoint ``index`` of ``leg``, face, scan and localize; ``False``: stopped."""
        state = self._state
        assert state.predicted is not None and state.estimated is not None
        arrived, state.estimated, halted = self._goto(leg, index, state.predicted,
                                                      state.estimated)
        if halted:
            refused = [c for c in state.certificates if c.action is MotionAction.REFUSED]
            why = HALT_REASON if not refused else (
                f"{HALT_REASON}: the motion toward waypoint {refused[-1].waypoint} does not "
                f"certify with the set held (guaranteed clearance "
                f"{refused[-1].min_clearance:.2f} in)")
            state.stop(TrackerStatus.HALTED_SAFELY, why, leg, index)
            return False
        turn_halted = False
        if arrived is not None:
            faced, turn_halted = self._face(arrived, leg, index)
            arrived = arrived if turn_halted else faced
        if arrived is None:
            self._collided(leg, index)
            return False
        self._localize(leg, index, arrived)
        if turn_halted:  # scanned at the arrival heading; the sensing turn did not certify
            self._halt_turn(leg, index)
            return False
        if self.progress is not None:
            self.progress(leg, index + 1)
        return True

    # ------------------------------------------------------------------ one waypoint
    def _localize(self, leg: int, index: int, predicted: Belief) -> None:
        """Scan at the waypoint, correct, and record the visit (X̃ = ``predicted``, X̂)."""
        correction = self.localizer.correct(predicted, self.robot.scan())
        true_pose = self.robot.pose.copy()
        w = self.waypoints[index]
        dx, dy = float(true_pose[0] - w[0]), float(true_pose[1] - w[1])
        self._state.records.append(WaypointRecord(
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
        ))
        self._state.predicted, self._state.estimated = predicted, correction.belief

    def _collided(self, leg: int, index: int) -> None:
        """Stop the run on a collision on the way to (or at) waypoint ``index``."""
        pose = self.robot.pose.copy()
        event = self.robot.collision
        obstacle = None if event is None else int(event.obstacle)
        self._state.collision = CollisionRecord(leg, index + 1, pose[:2].copy(), pose, obstacle)
        self._state.stop(TrackerStatus.COLLIDED, collision_reason(self.robot.world, obstacle),
                         leg, index)

    def _halt_turn(self, leg: int, index: int) -> None:
        """Stop the run safely: the sensing turn at waypoint ``index`` did not certify."""
        refused = self._state.certificates[-1]
        self._state.stop(
            TrackerStatus.HALTED_SAFELY,
            f"{HALT_REASON}: the sensing turn at waypoint {index + 1} does not certify with "
            f"the set held (guaranteed clearance {refused.min_clearance:.2f} in)", leg, index)

    def _face(self, belief: Belief, leg: int, index: int) -> tuple[Belief | None, bool]:
        """Turn in place to the waypoint's sensing heading (if any), certified first.

        Returns
        -------
        tuple
            (the belief after the turn, or ``None`` if it collided or was refused; whether
            the monitor refused it). Without a sensing heading: ``(belief, False)``.

        Notes
        -----
        The turn is the command ``(θ* − θ̂, 0)``: the simulator executes a distance of
        ``η_d`` (``|η_d| ≤`` the declared distance noise), which the certificate sweeps.
        """
        if self.sensing_headings is None or math.isnan(self.sensing_headings[index]):
            return belief, False
        turn = float(wrap_angle(self.sensing_headings[index] - belief.pose[2]))  # θ* − θ̂
        command = MotionCommand(turn=turn, distance=0.0)
        done = self._command(belief, command, leg, index, MotionAction.SENSING_TURN)
        if not done:
            return None, done is None
        return self.localizer.predict(belief, command), False

    def _execute(self, command: MotionCommand, leg: int, index: int, action: MotionAction,
                 cert: MotionCertificate | None) -> bool:
        """Execute one command on the robot and record its motions; ``False`` if it collided."""
        for kind in motion_kinds(action, command.turn):
            self._state.motions.append(MotionRecord(kind, leg, index + 1, cert))
        outcome = self.robot.move(command)
        self._state.trajectory.append(outcome.end.copy())
        return not outcome.collided

    # ------------------------------------------------------------------ under the monitor
    def _certificate(self, belief: Belief, command: MotionCommand) -> LegCertificate | None:
        """The certificate of ``command`` from the set of ``belief`` (``None`` without one)."""
        if self.monitor is None:
            return None
        return self.monitor.certificate(self.robot.world, self.robot.radius, belief, command,
                                        self.localizer.name)

    def _certifies(self, belief: Belief, target: FloatArray) -> bool:
        assert self.monitor is not None
        return self.monitor.certifies(self.robot.world, self.robot.radius, belief, target,
                                      self.localizer.name)

    def _note(self, leg: int, index: int, action: MotionAction,
              cert: LegCertificate | None, executed: bool) -> MotionCertificate | None:
        if cert is None:
            return None
        note = MotionCertificate(leg, index + 1, action, bool(cert.certified),
                                 float(cert.min_clearance), executed)
        self._state.certificates.append(note)
        return note

    def _command(self, belief: Belief, command: MotionCommand, leg: int, index: int,
                 action: MotionAction) -> bool | None:
        """Certify and execute one command: ``True`` done, ``False`` collided, ``None`` refused."""
        cert = self._certificate(belief, command)
        if self.monitor is not None and self.monitor.blocks(cert):
            self._note(leg, index, MotionAction.REFUSED, cert, False)
            return None
        note = self._note(leg, index, action, cert, True)
        return self._execute(command, leg, index, action, note)

    def _drive(self, predicted: Belief, estimated: Belief, target: FloatArray, *,
               leg: int, index: int, action: MotionAction) -> tuple[Belief | None, bool]:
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
            done = self._command(predicted, first, leg, index, action)
            if not done:
                return None, done is None
            estimated = self.localizer.predict(estimated, first)  # X̃^{t+τ} = X̂ᵗ + ΔX̌
        command = command_toward(estimated.pose, target)
        done = self._command(estimated, command, leg, index, action)
        if not done:
            return None, done is None
        return self.localizer.predict(estimated, command), False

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
            while not self._certifies(estimated, target):
                for _ in range(mon.max_relocalize):
                    estimated = self.localizer.correct(estimated, self.robot.scan()).belief
                    predicted = estimated
                    if self._certifies(estimated, target):
                        action = MotionAction.AFTER_RELOCALIZATION
                        break
                else:
                    sub = None if hops >= mon.max_intermediate else mon.intermediate(
                        self.robot.world, self.robot.radius, estimated, target,
                        self.localizer.name)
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
