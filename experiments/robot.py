"""The simulated robot: a Nomad-200 disk with imperfect odometry and a laser range sensor.

The robot keeps its *true* configuration X and its *odometer reading* X̌ (what the wheel
encoders integrate, errors all zero). A :class:`~setfusion.world.odometry.MotionCommand`
(turn in place, then drive straight) is executed with one realization of the true odometry
errors: a systematic part (wheel-scale, heading-drift and turn-scale biases) plus bounded
uniform noise, drawn from a seeded generator. The heading error may occur anywhere along the
drive (:mod:`setfusion.world.odometry`): each drive draws a heading history, the error the
robot carries from the start of the drive and the fraction of the drive at which it switches
to its final value. Every drive is checked against the map with the swept disk of the robot;
the robot stops at the first contact and the collision is recorded.

Notes
-----
Paper: section 5 (a Nomad-200, synchro drive, a laser range sensor as the only localization
device) and section 3 (the odometer reading X̌ used between estimations).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from setfusion._typing import FloatArray, Pose
from setfusion.errors import SetFusionError, ValidationError
from setfusion.sets import wrap_angle
from setfusion.tolerances import DECLARED_BOUND_ATOL, DECLARED_BOUND_RTOL
from setfusion.validation import check_finite_scalar, check_positive, check_shape
from setfusion.world.collision import clearance, swept_arc_collision
from setfusion.world.laser import LaserSensor, Scan
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import (
    ERROR_FIELDS,
    HeadingHistory,
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    apply_motion,
    drive_arcs,
    motion_path,
    odometer_pose,
)

from .config import TrueErrorModel, error_values


class SimulationError(SetFusionError, RuntimeError):
    """The simulation was asked for something it cannot do (e.g. to move a collided robot)."""


@dataclass(frozen=True)
class OdometryErrorModel:
    """The true odometry errors: systematic biases plus bounded uniform noise.

    Attributes
    ----------
    bias : ndarray, shape (6,)
        Systematic part of each error, in the order of :data:`ERROR_FIELDS`.
    noise : ndarray, shape (6,)
        Half-widths b ≥ 0 of the uniform noise U(−b, b) of each error.
    slope_scale : float
        c: distance-scale gain of a drive straight downhill (floor slope).
    slope_veer : float
        k: veer rate (rad/in) toward downhill of a drive across the slope.
    slope_direction : float
        φ: the downhill world direction (rad).
    mode : {"random", "adversarial", "adversarial_declared"}
        How the noise is chosen at each motion: drawn uniformly, or by
        :func:`adversarial_errors`: the worst vertex of the model's error box (``adversarial``)
        or of the full declared box ``±declared`` (``adversarial_declared``).
    declared : ndarray, shape (6,), optional
        The declared bounds, in the order of :data:`ERROR_FIELDS` (``adversarial_declared``).

    Notes
    -----
    One draw per motion: eᵢ = biasᵢ + uᵢ, uᵢ ~ U(−noiseᵢ, noiseᵢ), plus, for a drive heading ψ
    (after the turn), ε_d += c·cos(ψ − φ) and κ += k·sin(φ − ψ). With a second generator
    (:meth:`draw`'s ``drive_rng``), the heading history of the drive: the error ``v`` from its
    start and the switch to the final ``heading_noise`` at a fraction ``f`` of it, ``v`` from the
    same box as the heading error, ``f ~ U(0, 1)``. The worst case
    |biasᵢ| + noiseᵢ (+ |c| for the distance scale, + |k| for the drift) is what must stay
    within the declared bound for the C-estimator's guarantee (:meth:`worst_case`,
    :meth:`within`).
    """

    bias: FloatArray
    noise: FloatArray
    slope_scale: float = 0.0
    slope_veer: float = 0.0
    slope_direction: float = 0.0
    mode: str = "random"
    declared: FloatArray | None = None

    def __post_init__(self) -> None:
        b = check_shape(self.bias, (len(ERROR_FIELDS),), "bias").copy()
        n = check_shape(self.noise, (len(ERROR_FIELDS),), "noise").copy()
        if (n < 0).any():
            raise ValidationError(f"noise: expected half-widths >= 0, found {n.tolist()}")
        b.setflags(write=False)
        n.setflags(write=False)
        object.__setattr__(self, "bias", b)
        object.__setattr__(self, "noise", n)
        for name in ("slope_scale", "slope_veer", "slope_direction"):
            object.__setattr__(self, name, check_finite_scalar(getattr(self, name), name))
        if self.mode not in ADVERSARY_MODES + ("random",):
            raise ValidationError(
                "mode: expected 'random', 'adversarial' or 'adversarial_declared', found "
                f"{self.mode!r}")
        if self.declared is not None:
            d = check_shape(self.declared, (len(ERROR_FIELDS),), "declared").copy()
            if (d < 0).any():
                raise ValidationError(f"declared: expected bounds >= 0, found {d.tolist()}")
            d.setflags(write=False)
            object.__setattr__(self, "declared", d)
        elif self.mode == "adversarial_declared":
            raise ValidationError("declared: expected the declared bounds for mode "
                                  "'adversarial_declared', found none")

    @classmethod
    def zero(cls) -> OdometryErrorModel:
        """Return perfect odometry."""
        return cls(np.zeros(len(ERROR_FIELDS)), np.zeros(len(ERROR_FIELDS)))

    @classmethod
    def from_config(cls, model: TrueErrorModel,
                    declared: OdometryErrorBounds | None = None) -> OdometryErrorModel:
        """Build from the config's ``odometry.true`` section (and its declared bounds)."""
        bias = error_values(model.systematic)  # in the order of ERROR_FIELDS
        noise = error_values(model.random)
        box = None if declared is None else np.array([getattr(declared, f)
                                                      for f in ERROR_FIELDS], dtype=float)
        return cls(
            np.asarray(bias, dtype=float),
            np.asarray(noise, dtype=float),
            model.systematic.slope_scale,
            model.systematic.slope_veer,
            model.systematic.slope_direction,
            model.mode,
            box if model.mode == "adversarial_declared" else None,
        )

    def worst_case(self) -> FloatArray:
        """Return ``|bias| + noise`` per error field, slope terms included.

        In mode ``adversarial_declared``: the declared box, which the adversary reaches.
        """
        if self.mode == "adversarial_declared" and self.declared is not None:
            return self.declared.copy()
        w = np.abs(self.bias) + self.noise
        w[ERROR_FIELDS.index("distance_scale")] += abs(self.slope_scale)
        w[ERROR_FIELDS.index("drift_per_inch")] += abs(self.slope_veer)
        return w

    def within(self, bounds: OdometryErrorBounds) -> bool:
        """Whether every possible draw lies within the declared ``bounds``."""
        declared = np.array([getattr(bounds, f) for f in ERROR_FIELDS], dtype=float)
        worst = self.worst_case()  # ≤ declared, with the configs' round-off slack
        return bool(np.all(worst <= declared * (1.0 + DECLARED_BOUND_RTOL) + DECLARED_BOUND_ATOL))

    def systematic_at(self, heading: float) -> FloatArray:
        """The systematic part of each error for a drive heading along ``heading`` (6,)."""
        return self._add_slope(self.bias.copy(), heading)

    def _add_slope(self, e: FloatArray, heading: float) -> FloatArray:
        """Add the floor slope's terms to the errors ``e`` (in place) and return them."""
        # floor slope: ε_d += c·cos(ψ − φ), κ += k·sin(φ − ψ)
        e[ERROR_FIELDS.index("distance_scale")] += self.slope_scale * math.cos(
            heading - self.slope_direction
        )
        e[ERROR_FIELDS.index("drift_per_inch")] += self.slope_veer * math.sin(
            self.slope_direction - heading
        )
        return e

    def draw(self, rng: np.random.Generator, heading: float = 0.0,
             drive_rng: np.random.Generator | None = None) -> MotionErrors:
        """Draw one realization of the errors of a motion whose drive heads along ``heading``.

        With ``drive_rng``, also the heading history of the drive (class Notes), from that
        generator (two draws, so the errors of ``rng`` are those of a draw without it);
        without it, no heading error until the drive ends.
        """
        u = rng.uniform(-1.0, 1.0, size=len(ERROR_FIELDS))
        e = self.bias + self.noise * u  # eᵢ = biasᵢ + U(−bᵢ, bᵢ)
        values: dict[str, Any] = {f: float(v) for f, v in zip(ERROR_FIELDS,
                                                              self._add_slope(e, heading),
                                                              strict=True)}
        if drive_rng is None:
            return MotionErrors(**values)
        v, f = drive_rng.uniform(-1.0, 1.0), drive_rng.uniform(0.0, 1.0)
        i = ERROR_FIELDS.index("heading_noise")
        early = float(self.bias[i] + self.noise[i] * v)  # η = v from the start of the drive
        return MotionErrors(**values, drive_heading=((0.0, early), (float(f),
                                                                   values["heading_noise"])))

    def heading_box(self, heading: float) -> tuple[float, float]:
        """The interval of the heading error (at every instant of a drive), as :meth:`draw`'s."""
        i = ERROR_FIELDS.index("heading_noise")
        if self.mode == "adversarial_declared" and self.declared is not None:
            return -float(self.declared[i]), float(self.declared[i])
        c = float(self.systematic_at(heading)[i])
        return c - float(self.noise[i]), c + float(self.noise[i])


@dataclass(frozen=True)
class CollisionEvent:
    """A contact between the robot disk and an obstacle (or the boundary).

    Attributes
    ----------
    position : ndarray, shape (2,)
        Centre of the robot at the first contact.
    obstacle : int
        Index of the obstacle touched (``-1`` for the boundary).
    fraction : float
        Fraction of the drive's arc completed at contact, in [0, 1].
    """

    position: FloatArray
    obstacle: int
    fraction: float


@dataclass(frozen=True)
class MotionOutcome:
    """What happened when one command was executed.

    Attributes
    ----------
    command : MotionCommand
        The command.
    errors : MotionErrors
        The realized true errors.
    start, end : ndarray, shape (3,)
        True configuration before and after (at the contact if it collided).
    odometer : ndarray, shape (3,)
        The odometer reading X̌ after the motion.
    collision : CollisionEvent or None
        The first contact, if any.
    """

    command: MotionCommand
    errors: MotionErrors
    start: Pose
    end: Pose
    odometer: Pose
    collision: CollisionEvent | None = None

    @property
    def collided(self) -> bool:
        """Whether the robot hit something."""
        return self.collision is not None


ADVERSARY_MODES: tuple[str, ...] = ("adversarial", "adversarial_declared")
"""The modes in which :func:`adversarial_errors` chooses each motion's errors."""

ADVERSARY_SAMPLES = 8
"""Points along a motion's arc (its end included) where the adversary measures clearance."""

ADVERSARY_SWITCHES: tuple[float, ...] = (0.25, 0.5, 0.75)
"""Fractions of a drive at which the adversary's heading histories may switch."""


def adversary_histories(final: float, box: tuple[float, float]) -> tuple[HeadingHistory, ...]:
    """The heading histories the adversary tries for a final heading error ``final``.

    Parameters
    ----------
    final : float
        The heading error after the drive (an end of ``box``).
    box : (float, float)
        The interval of the heading error at every instant.

    Returns
    -------
    tuple of histories
        :attr:`~setfusion.world.odometry.MotionErrors.drive_heading` values: ``final`` from
        the start (the heading error before the drive); the other end of ``box`` switching to
        ``final`` at each of :data:`ADVERSARY_SWITCHES`; and, when the box holds 0, no error
        until the drive ends (the former model) and 0 switching to ``final`` there. Every value
        lies in ``box``; duplicates are dropped.

    Notes
    -----
    Bang-bang histories (the box's ends) reach the extremes of the swept set
    (``docs/certified_motion.md``, "Heading error anywhere along the drive"); the former
    model's history is kept so that the adversary is never weaker than before.
    """
    other = box[0] if final == box[1] else box[1]
    out: list[HeadingHistory] = [((0.0, final),)]
    out += [((0.0, other), (f, final)) for f in ADVERSARY_SWITCHES]
    if box[0] <= 0.0 <= box[1]:
        out += [()] + [((0.0, 0.0), (f, final)) for f in ADVERSARY_SWITCHES]
    return tuple(dict.fromkeys(out))


def adversarial_errors(model: OdometryErrorModel, world: WorldMap, pose: Pose,
                       command: MotionCommand) -> MotionErrors:
    """The error realization, among the vertices of the error box, that harms the robot most.

    Parameters
    ----------
    model : OdometryErrorModel
        The true error model. Mode ``adversarial``: the box is its systematic part at the
        drive's heading ± its random half-widths (every vertex is a draw the model can make,
        so within the declared bounds whenever the model is). Mode ``adversarial_declared``:
        the full declared box ``±declared`` (every vertex at the declared bounds).
    world : WorldMap
        The map.
    pose : ndarray, shape (3,)
        The true configuration before the motion.
    command : MotionCommand
        The command about to be executed.

    Returns
    -------
    MotionErrors
        The vertex, with one of its heading histories (:func:`adversary_histories`: before,
        after, or switching during the drive), whose path has the least clearance (nearest
        obstacle or boundary edge) at any of :data:`ADVERSARY_SAMPLES` points along the whole
        path, its end included; among equal clearances, the one farthest from the odometer's
        end (most drift).

    Notes
    -----
    An adversary that knows the map and the true pose but respects the declared bounds: the
    guarantee of ``docs/certified_motion.md`` must hold against it, not only on average.
    """
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=len(ERROR_FIELDS))))
    if model.mode == "adversarial_declared" and model.declared is not None:
        boxes = corners * model.declared[None, :]  # ±declared
    else:
        centre = model.systematic_at(float(pose[2] + command.turn))
        boxes = centre[None, :] + corners * model.noise[None, :]  # systematic ± random
    fractions = np.linspace(0.0, 1.0, ADVERSARY_SAMPLES + 1)[1:]  # t ∈ (0, 1], the end last
    box = model.heading_box(float(pose[2] + command.turn))
    i = ERROR_FIELDS.index("heading_noise")
    candidates = [MotionErrors(**_values(row), drive_heading=h)
                  for row in boxes for h in adversary_histories(float(row[i]), box)]
    paths = [motion_path(pose, command, e, fractions) for e in candidates]
    ends = np.array([p[-1] for p in paths])
    believed = odometer_pose(pose, command)[:2]
    drift = np.hypot(*(ends - believed[None, :]).T)
    clear = clearance(world, np.concatenate(paths)).reshape(len(candidates), -1).min(axis=1)
    best = int(np.lexsort((-drift, clear))[0])  # least clearance on the path, then most drift
    return candidates[best]


def _values(row: FloatArray) -> dict[str, Any]:
    """The errors of a row in the order of :data:`ERROR_FIELDS`, by name."""
    return {f: float(v) for f, v in zip(ERROR_FIELDS, row, strict=True)}


ROBOT_STATE_KEYS: tuple[str, ...] = ("pose", "odometer", "collision", "motion_rng",
                                     "sensor_rng", "drive_rng")
"""The keys of :meth:`SimulatedRobot.state`."""


@dataclass
class SimulatedRobot:
    """A Nomad-200 in a simulated world (true pose, odometer, collisions, laser scans).

    Parameters
    ----------
    world : setfusion.world.maps.WorldMap
        The map.
    sensor : setfusion.world.laser.LaserSensor
        The laser range sensor.
    pose : array_like, shape (3,)
        Initial true configuration (x, y, θ); the odometer starts there too.
    errors : OdometryErrorModel
        The true odometry error model.
    radius : float
        Disk radius (in), 9 in for the Nomad-200.
    seed : int
        Seed of the robot's generators (motion errors, sensor noise and the drives' heading
        histories are drawn from three independent streams spawned from it, so enabling scans
        never changes the motion noise, and the motion errors are those of a robot without
        heading histories).

    Notes
    -----
    Synchro drive: the disk turns in place, so a turn sweeps no new area and only the drive
    is checked for collision (a turn of a command of distance 0 still drives the distance
    noise η_d). The drive is a chain of arcs (constant heading drift rate, one arc per piece of
    its heading history, :func:`setfusion.world.odometry.drive_arcs`); each is checked exactly
    (:func:`setfusion.world.collision.swept_arc_collision`: the first arc length at which the
    disk's distance to an edge reaches its radius, in closed form).
    """

    world: WorldMap
    sensor: LaserSensor
    pose: Pose
    errors: OdometryErrorModel = field(default_factory=OdometryErrorModel.zero)
    radius: float = 9.0
    seed: int = 0
    odometer: Pose = field(init=False)
    collision: CollisionEvent | None = field(init=False, default=None)
    _motion_rng: np.random.Generator = field(init=False, repr=False)
    _sensor_rng: np.random.Generator = field(init=False, repr=False)
    _drive_rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.pose = check_shape(self.pose, (3,), "pose").copy()
        self.radius = check_positive(self.radius, "radius")
        self.odometer = self.pose.copy()
        # spawn(3)'s first two children are spawn(2)'s: the motion and sensor streams are kept
        motion_ss, sensor_ss, drive_ss = np.random.SeedSequence(int(self.seed)).spawn(3)
        self._motion_rng = np.random.default_rng(motion_ss)
        self._sensor_rng = np.random.default_rng(sensor_ss)
        self._drive_rng = np.random.default_rng(drive_ss)

    def state(self) -> dict[str, Any]:
        """Everything that changes as the robot moves, as JSON-ready data (exact floats).

        Returns
        -------
        dict
            ``pose`` and ``odometer`` (lists of 3 floats), ``collision`` (``None`` or its
            position, obstacle and fraction) and the states of the motion, sensor and drive
            (heading history) random streams (``numpy.random.BitGenerator.state``, plain dicts
            of ints and strings).
            :meth:`restore` on a robot built with the same world, sensor, errors and radius
            continues exactly as this one would.
        """
        c = self.collision
        return {
            "pose": [float(v) for v in self.pose],
            "odometer": [float(v) for v in self.odometer],
            "collision": None if c is None else {
                "position": [float(v) for v in c.position], "obstacle": int(c.obstacle),
                "fraction": float(c.fraction)},
            "motion_rng": self._motion_rng.bit_generator.state,
            "sensor_rng": self._sensor_rng.bit_generator.state,
            "drive_rng": self._drive_rng.bit_generator.state,
        }

    def restore(self, state: Mapping[str, Any]) -> None:
        """Put the robot back in a :meth:`state` (a resumed run).

        Raises
        ------
        ValidationError
            A missing key, a pose of the wrong shape, or a random stream of another kind than
            this robot's (the message names the key).
        """
        missing = [k for k in ROBOT_STATE_KEYS if k not in state]
        if missing:
            raise ValidationError(f"robot state: expected keys {list(ROBOT_STATE_KEYS)}, "
                                  f"missing {missing}")
        pose = check_shape(state["pose"], (3,), "robot state: pose").copy()
        odometer = check_shape(state["odometer"], (3,), "robot state: odometer").copy()
        for key, rng in (("motion_rng", self._motion_rng), ("sensor_rng", self._sensor_rng),
                         ("drive_rng", self._drive_rng)):
            kind = rng.bit_generator.state["bit_generator"]
            found = state[key].get("bit_generator") if isinstance(state[key], Mapping) else None
            if found != kind:
                raise ValidationError(f"robot state: {key}: expected a {kind} state, found "
                                      f"{found!r}")
            try:
                rng.bit_generator.state = dict(state[key])
            except (TypeError, ValueError, KeyError) as exc:
                raise ValidationError(f"robot state: {key}: {exc}") from None
        c = state["collision"]
        self.collision = None if c is None else CollisionEvent(
            check_shape(c["position"], (2,), "robot state: collision.position").copy(),
            int(c["obstacle"]), float(c["fraction"]))
        self.pose, self.odometer = pose, odometer

    @property
    def stopped(self) -> bool:
        """Whether the robot has collided (it then refuses to move)."""
        return self.collision is not None

    def move(self, command: MotionCommand) -> MotionOutcome:
        """Execute ``command`` with a fresh draw of the true errors.

        Returns
        -------
        MotionOutcome
            The realized errors, the true end pose, the odometer reading and the collision
            (the robot stops at the first contact and :attr:`stopped` becomes true).
        """
        if self.stopped:
            raise SimulationError(
                f"move: expected a robot that has not collided, found one stopped by a "
                f"collision at {np.round(self.pose, 6).tolist()}"
            )
        heading = float(self.pose[2] + command.turn)  # world direction of the drive
        # drawn in both modes: same streams
        errors = self.errors.draw(self._motion_rng, heading, self._drive_rng)
        if self.errors.mode in ADVERSARY_MODES:
            errors = adversarial_errors(self.errors, self.world, self.pose, command)
        return self.execute(command, errors)

    def execute(self, command: MotionCommand, errors: MotionErrors) -> MotionOutcome:
        """Execute ``command`` with the given error realization (see :meth:`move`)."""
        start = self.pose.copy()
        end = np.asarray(apply_motion(start, command, errors), dtype=float)
        kappa = errors.drift_per_inch  # the arcs' curvature (heading drift rate)
        collision = None
        final = end
        for arc, length, fa, fb in drive_arcs(start, command, errors):  # in order: first hit
            if length == 0.0 and fa > 0.0:  # a switch at the end: no arc (its start was checked)
                continue
            hit = swept_arc_collision(self.world, arc, length, kappa, self.radius)
            if hit.collided:
                f = float(hit.fraction)
                position = np.asarray(hit.point, dtype=float)
                heading = float(arc[2]) + kappa * f * length  # θ₁ + v + κσ at the contact
                collision = CollisionEvent(position, int(hit.obstacle), fa + f * (fb - fa))
                final = np.array([position[0], position[1], float(wrap_angle(heading))])
                break
        driven = command.distance if collision is None else command.distance * collision.fraction
        self.odometer = np.asarray(
            odometer_pose(self.odometer, MotionCommand(turn=command.turn, distance=driven)),
            dtype=float,
        )
        self.pose = final
        self.collision = collision
        return MotionOutcome(command, errors, start, final.copy(), self.odometer.copy(), collision)

    def scan(self) -> Scan:
        """A laser scan from the true configuration (bounded noise from the sensor stream)."""
        return self.sensor.measure(self.world, self.pose, self._sensor_rng)
