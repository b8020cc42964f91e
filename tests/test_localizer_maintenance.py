"""The localizers maintain their sets under the simulator's model: heading error in a drive.

Oracle: the simulator's own truth, :func:`setfusion.world.odometry.apply_motion`, under error
realizations at every corner of the declared error box and with the heading histories that the
adversary uses (the error before the drive, after it, and switching at a quarter, half and three
quarters of it), from start poses at the prior's centre, on its boundary and at the ends of its
heading arc. The maintenance with the declared bounds alone (the model of an error after the
drive) is shown to miss some of these poses, so the check can fail.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from experiments.localizers import Belief, SetMembershipLocalizer, maintenance_bounds
from setfusion.estimator import Consensus, maintain
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world.odometry import (
    ERROR_FIELDS,
    IncrementBounds,
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    OdometryIncrement,
    apply_motion,
)

# the paper config's order of magnitude, and ten times it (a hostile robot)
BOUNDS = [OdometryErrorBounds(distance_scale=0.01, distance_noise=0.1, drift_per_inch=0.0005,
                              turn_scale=0.01, turn_noise=0.005, heading_noise=0.003),
          OdometryErrorBounds(distance_scale=0.05, distance_noise=0.5, drift_per_inch=0.002,
                              turn_scale=0.05, turn_noise=0.02, heading_noise=0.03)]
COMMANDS = [MotionCommand(0.0, 48.0), MotionCommand(0.6, 30.0), MotionCommand(-1.2, 70.0)]
PRIOR = Consensus(Ellipsoid(np.array([50.0, 40.0]), np.array([[4.0, 1.0], [1.0, 2.0]])),
                  AngleInterval(0.3, 0.02))


def _starts() -> list[np.ndarray]:
    c = PRIOR.location.center
    boundary = PRIOR.location.boundary_points(8)
    th = [PRIOR.orientation.center + k * PRIOR.orientation.halfwidth for k in (-1, 0, 1)]
    return [np.array([p[0], p[1], t]) for p in [c, *boundary] for t in th]


def _histories(e: float) -> list[tuple[tuple[float, float], ...]]:
    out: list[tuple[tuple[float, float], ...]] = [()]
    for v in (-e, e):
        out.append(((0.0, v),))  # the whole drive at v: the error before the drive
        out += [((0.0, -v), (f, v)) for f in (0.25, 0.5, 0.75)]  # switching midway
    return out


def _end_poses(command: MotionCommand, bounds: OdometryErrorBounds) -> list[np.ndarray]:
    ends = []
    d, t = command.distance, abs(command.turn)
    for start in _starts():
        for signs in itertools.product((-1.0, 1.0), repeat=3):
            # the corners of the box: distance, drift and turn errors at their extremes
            errors: dict[str, float] = {}
            errors["distance_noise"] = signs[0] * (bounds.distance_noise
                                                   + bounds.distance_scale * d)
            errors["drift_per_inch"] = signs[1] * bounds.drift_per_inch
            errors["turn_noise"] = signs[2] * (bounds.turn_noise + bounds.turn_scale * t)
            assert set(errors) <= set(ERROR_FIELDS)
            for history in _histories(bounds.heading_noise):
                e = MotionErrors(**errors, drive_heading=history)
                ends.append(apply_motion(start, command, e))
    return ends


@pytest.mark.parametrize(("b", "c"), list(itertools.product(range(len(BOUNDS)),
                                                            range(len(COMMANDS)))))
def test_the_maintained_set_holds_every_heading_history(b: int, c: int) -> None:
    bounds, command = BOUNDS[b], COMMANDS[c]
    loc = SetMembershipLocalizer(estimator=None, bounds=bounds)
    belief = Belief(PRIOR.pose, PRIOR.location, PRIOR.orientation, PRIOR)
    new = loc.predict(belief, command).state
    ends = _end_poses(command, bounds)
    assert all(bool(new.contains(p)) for p in ends)


def test_the_declared_bounds_alone_miss_a_heading_error_before_the_drive() -> None:
    bounds, command = BOUNDS[1], COMMANDS[2]
    old = maintain(PRIOR, command, bounds)
    missed = [p for p in _end_poses(command, bounds) if not bool(old.contains(p))]
    assert missed, "the old model should not cover the error before the drive"
    assert maintenance_bounds(command, bounds) != bounds


def test_a_logged_increment_keeps_its_bounds() -> None:
    inc_bounds = IncrementBounds(dx_noise=1.0)
    assert maintenance_bounds(OdometryIncrement(10.0, 0.0, 0.1), inc_bounds) is inc_bounds
    grown = maintenance_bounds(COMMANDS[0], BOUNDS[0])
    assert grown.turn_noise == pytest.approx(BOUNDS[0].turn_noise + BOUNDS[0].heading_noise)
