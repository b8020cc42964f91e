"""The safety monitor: every motion certified with the set held before it is commanded.

:class:`SafetyMonitor` holds the settings and the decisions; the path tracker
(:class:`experiments.tracker.PathTracker`) asks it before each command:

* :meth:`SafetyMonitor.certificate` — the leg certificate of a command from the set of a
  belief (:func:`planning.certify.certify_motion`);
* :meth:`SafetyMonitor.blocks` — whether that certificate forbids the motion;
* :meth:`SafetyMonitor.intermediate` — the farthest point toward the waypoint, by bisection,
  whose motion certifies.

What the tracker does with a refusal (localize again, then move to an intermediate waypoint,
then halt safely) is its :meth:`~experiments.tracker.PathTracker._goto`; every motion it
considered is recorded as a :class:`MotionCertificate`. A sensing turn (the turn in place at a
waypoint to its sensing heading, a command of distance 0) is certified like any other motion:
the simulator may translate the robot on it by up to the declared distance noise, and
:func:`~planning.certify.certify_motion` sweeps that arc (lengths in ``[−η_d, η_d]``).

Notes
-----
The guarantee (``docs/certified_motion.md``): with the odometry errors inside the declared
bounds and the localizer's set containing the true configuration, an executed motion never
brings the robot's disk into an obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from planning.certify import CertifyConfig, LegCertificate, certify_motion
from setfusion._typing import FloatArray, Pose
from setfusion.errors import SetFusionError, ValidationError
from setfusion.estimator.state import Consensus
from setfusion.sets import wrap_angle
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import MotionCommand, OdometryErrorBounds

from .localizers import Belief

__all__ = ["MonitorError", "MotionAction", "MotionCertificate", "SafetyMonitor",
           "command_toward"]


class MotionAction(StrEnum):
    """Why a motion was certified (the safety monitor's decision before moving)."""

    LEG = "leg"
    """The motion toward the path's next waypoint."""
    AFTER_RELOCALIZATION = "after_relocalization"
    """The motion toward the next waypoint, certified after localizing again."""
    INTERMEDIATE = "intermediate"
    """A motion to an inserted intermediate waypoint on the way to the next one."""
    SENSING_TURN = "sensing_turn"
    """A turn in place at a waypoint to its sensing heading (a command of distance 0)."""
    REFUSED = "refused"
    """No motion certified: the robot halted (the motion was not executed)."""


class MonitorError(SetFusionError, ValueError):
    """The safety monitor cannot work with this localizer (it holds no guaranteed set)."""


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

    def certificate(self, world: WorldMap, radius: float, belief: Belief,
                    command: MotionCommand, localizer: str = "") -> LegCertificate | None:
        """The certificate of ``command`` from the set of ``belief`` (a disk of ``radius``).

        ``None`` when the belief holds no guaranteed set and the monitor only records.

        Raises
        ------
        MonitorError
            An enabled monitor and a belief without a guaranteed set (``localizer`` named).
        """
        if not isinstance(belief.state, Consensus):
            if self.enabled:
                raise MonitorError(
                    f"monitor: expected a localizer holding a guaranteed set (a Consensus), "
                    f"found {localizer!r} holding {type(belief.state).__name__}")
            return None
        return certify_motion(world, belief.state, command, self.bounds, radius,
                              config=self.certify)

    def blocks(self, cert: LegCertificate | None) -> bool:
        """Whether the monitor forbids the motion of ``cert``."""
        return self.enabled and cert is not None and not cert.certified

    def certifies(self, world: WorldMap, radius: float, belief: Belief,
                  target: FloatArray, localizer: str = "") -> bool:
        """Whether the motion from ``belief`` straight to ``target`` certifies."""
        cert = self.certificate(world, radius, belief, command_toward(belief.pose, target),
                                localizer)
        return cert is not None and cert.certified

    def intermediate(self, world: WorldMap, radius: float, belief: Belief,
                     target: FloatArray, localizer: str = "") -> FloatArray | None:
        """The farthest point ``x̂ + f (w − x̂)``, f = 1/2, 1/4, …, whose motion certifies.

        ``None`` when none does before the motion gets shorter than ``min_leg``.
        """
        start = belief.pose[:2]
        length = float(np.hypot(*(target - start)))
        f = 0.5
        while f * length >= self.min_leg:
            sub = start + f * (target - start)  # x̂ + f (w − x̂)
            if self.certifies(world, radius, belief, sub, localizer):
                return sub
            f *= 0.5
        return None
