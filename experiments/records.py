"""What a tracking run records: its visits, its collision, its outcome.

* :class:`WaypointRecord` — one visit of a waypoint (true pose, drift, the beliefs before and
  after the scan, the estimator's status);
<<<<<<< HEAD
* :class:`CollisionRecord` — where the robot's disk touched an obstacle or left the workspace;
=======
* :class:`CollisionRecord` — where the robot hit an obstacle;
* :class:`MotionRecord` — one executed motion (a turn, a drive or a sensing turn) and its
  certificate;
>>>>>>> motion25
* :class:`TrackerResult` — the whole run: status, records, motion certificates, trajectory.

Notes
-----
Paper, section 5 and Table 1: "the measured drifts separating the actual robot configuration
to the waypoint".
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from setfusion._typing import FloatArray, Pose

from .localizers import Belief
from .monitor import MotionAction, MotionCertificate

__all__ = ["HALT_REASON", "CollisionRecord", "MotionKind", "MotionRecord", "TrackerResult",
           "TrackerStatus", "WaypointRecord"]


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


HALT_REASON = "halted safely: uncertainty too large to proceed"
"""The reason of a run the safety monitor stopped (a distinct, reported outcome)."""


class MotionKind(StrEnum):
    """What one executed motion of the robot was."""

    TURN = "turn"
    """The turn in place that starts a drive command (toward a waypoint)."""
    DRIVE = "drive"
    """The straight drive of a command (an arc under the heading drift)."""
    SENSING_TURN = "sensing_turn"
    """A turn in place at a waypoint to its sensing heading (a command of distance 0)."""


@dataclass(frozen=True)
class MotionRecord:
    """One motion the robot executed, with the certificate that covered it.

    Attributes
    ----------
    kind : MotionKind
        A drive command is recorded as a ``turn`` (when its turn is not zero) then a
        ``drive``; a sensing turn as one ``sensing_turn``.
    leg, waypoint : int
        Leg (1-based) and the waypoint (1-based) the robot was heading for (for a sensing
        turn, the waypoint it turns at).
    certificate : MotionCertificate or None
        The certificate of the command the motion belongs to; ``None`` without a monitor (or
        with a recording monitor and a localizer that holds no guaranteed set).

    Notes
    -----
    A turn and the drive that follows it are one command and share one certificate
    (:func:`planning.certify.certify_motion`): its swept set covers every arc length in
    ``[min(0, s₋), max(0, s₊)]``, so the positions during the turn (arc length 0) too.
    """

    kind: MotionKind
    leg: int
    waypoint: int
    certificate: MotionCertificate | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready data (``summary.json``'s ``motions[]``)."""
        c = self.certificate
        return {"kind": self.kind.value, "leg": self.leg, "waypoint": self.waypoint,
                "certificate": None if c is None else {
                    "certified": bool(c.certified), "min_clearance": float(c.min_clearance)}}


def motion_kinds(action: MotionAction, turn: float) -> tuple[MotionKind, ...]:
    """The motions a command executed for ``action`` makes (its turn angle ``turn``)."""
    if action is MotionAction.SENSING_TURN:
        return (MotionKind.SENSING_TURN,)
    return (MotionKind.TURN, MotionKind.DRIVE) if turn != 0.0 else (MotionKind.DRIVE,)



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
    """Where the robot's disk touched an obstacle or left the workspace.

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
    obstacle : int or None
        Index of the obstacle the disk touched (into the map's obstacles), ``-1`` when it
        reached the boundary's edge (left the workspace), ``None`` when not recorded.
    """

    leg: int
    waypoint: int
    position: FloatArray
    true_pose: Pose
    obstacle: int | None = None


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
        Every motion's certificate, in order (empty without a
        :class:`~experiments.monitor.SafetyMonitor`).
    motions : tuple of MotionRecord
        Every motion the robot executed, in order, with its certificate (``None`` without a
        monitor).
    """

    status: TrackerStatus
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
    motions: tuple[MotionRecord, ...] = ()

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
