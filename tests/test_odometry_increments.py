"""General robot-frame odometry increments: pose algebra, declared bounds, synthetic odometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion.errors import ValidationError
from setfusion.sets import wrap_angle
from setfusion.world import (
    IncrementBounds,
    MotionCommand,
    OdometryIncrement,
    compose_pose,
    odometer_pose,
    relative_pose,
    synthetic_odometry,
)

BOUNDS = IncrementBounds(dx_noise=0.5, dx_scale=0.03, dy_noise=0.3, dy_scale=0.02,
                         dtheta_noise=math.radians(0.5), dtheta_scale=0.02,
                         dtheta_per_inch=math.radians(0.05))
coord = st.floats(-500, 500)
angle = st.floats(-3.14, 3.14)


def _as_complex(pose):
    """A pose as the rigid map z ↦ e^{iθ} z + t (an independent oracle for ⊕)."""
    return complex(pose[0], pose[1]), complex(math.cos(pose[2]), math.sin(pose[2]))


@settings(max_examples=40, derandomize=True, deadline=None)
@given(x=coord, y=coord, th=angle, dx=coord, dy=coord, dth=angle)
def test_compose_is_the_rigid_motion_and_relative_inverts_it(x, y, th, dx, dy, dth) -> None:
    p, u = np.array([x, y, th]), np.array([dx, dy, dth])
    q = compose_pose(p, u)
    t, r = _as_complex(p)
    expect = t + r * complex(dx, dy)  # the robot-frame offset rotated by θ, then translated
    assert abs(complex(q[0], q[1]) - expect) <= 1e-9
    assert abs(float(wrap_angle(q[2] - th - dth))) <= 1e-12
    back = relative_pose(p, q)
    np.testing.assert_allclose(back[:2], u[:2], atol=1e-9)
    assert abs(float(wrap_angle(back[2] - dth))) <= 1e-12
    inc = OdometryIncrement.between(p, q)
    np.testing.assert_allclose(inc.apply(p)[:2], q[:2], atol=1e-9)


def test_compose_broadcasts_over_poses() -> None:
    rng = np.random.default_rng(4)
    p = rng.uniform(-10, 10, (6, 3))
    u = rng.uniform(-2, 2, (6, 3))
    rows = np.array([compose_pose(p[i], u[i]) for i in range(6)])
    np.testing.assert_allclose(compose_pose(p, u), rows, atol=0)
    np.testing.assert_allclose(relative_pose(p, compose_pose(p, u))[:, :2], u[:, :2], atol=1e-12)


@settings(max_examples=30, derandomize=True, deadline=None)
@given(x=coord, y=coord, th=angle, turn=st.floats(-3.0, 3.0), dist=st.floats(0.0, 80.0))
def test_a_turn_then_drive_command_is_one_increment(x, y, th, turn, dist) -> None:
    q = np.array([x, y, th])
    cmd = MotionCommand(turn, dist)
    via_increment = cmd.increment().apply(q)
    direct = odometer_pose(q, cmd)  # the motion model's own (zero-error) arc
    np.testing.assert_allclose(via_increment[:2], direct[:2], atol=1e-9)
    assert abs(float(wrap_angle(via_increment[2] - direct[2]))) <= 1e-12


def test_backward_and_sideways_motions_are_single_increments() -> None:
    start = np.array([10.0, 5.0, math.pi / 2])  # facing +y
    back = OdometryIncrement.between(start, [10.0, 2.0, math.pi / 2])
    assert back.dx == pytest.approx(-3.0) and back.dy == pytest.approx(0.0, abs=1e-12)
    side = OdometryIncrement.between(start, [6.0, 5.0, math.pi / 2])  # 4 in to the robot's left
    assert side.dx == pytest.approx(0.0, abs=1e-12) and side.dy == pytest.approx(4.0)
    assert side.distance == pytest.approx(4.0)


def test_limits_follow_the_declared_formula() -> None:
    u = OdometryIncrement(30.0, -40.0, -0.5)  # d = 50
    bx, by, bt = BOUNDS.limits(u)
    assert bx == pytest.approx(0.5 + 0.03 * 50)
    assert by == pytest.approx(0.3 + 0.02 * 50)
    assert bt == pytest.approx(math.radians(0.5) + 0.02 * 0.5 + math.radians(0.05) * 50)
    assert BOUNDS.contain(u, OdometryIncrement(30.0 + 0.99 * bx, -40.0 - 0.99 * by,
                                                  -0.5 + 0.99 * bt))
    assert not BOUNDS.contain(u, OdometryIncrement(30.0 + 1.01 * bx, -40.0, -0.5))
    assert not BOUNDS.contain(u, OdometryIncrement(30.0, -40.0, -0.5 - 1.01 * bt))


def _reference_path(n: int, seed: int) -> np.ndarray:
    """A wandering path with forward, backward and sideways steps (inches, radians)."""
    rng = np.random.default_rng(seed)
    p = [np.array([0.0, 0.0, 0.3])]
    for _ in range(n - 1):
        step = rng.uniform([-10.0, -6.0, -0.6], [30.0, 6.0, 0.6])
        p.append(compose_pose(p[-1], step))
    return np.array(p)


def test_synthetic_odometry_is_seeded_and_stays_inside_the_bounds() -> None:
    ref = _reference_path(300, 1)
    odo = synthetic_odometry(ref, BOUNDS, seed=7)
    np.testing.assert_array_equal(odo, synthetic_odometry(ref, BOUNDS, seed=7))
    assert not np.array_equal(odo, synthetic_odometry(ref, BOUNDS, seed=8))
    np.testing.assert_array_equal(odo[0], ref[0])
    reported = relative_pose(odo[:-1], odo[1:])
    true = relative_pose(ref[:-1], ref[1:])
    fractions = []
    for r, t in zip(reported, true, strict=True):
        rep = OdometryIncrement(*r)
        b = np.array(BOUNDS.limits(rep))
        e = np.array([t[0] - r[0], t[1] - r[1], float(wrap_angle(t[2] - r[2]))])
        assert np.all(np.abs(e) <= b * (1 + 1e-9) + 1e-9)
        fractions.append(e / b)
    f = np.abs(np.array(fractions))
    assert np.all(f.max(axis=0) > 0.95)  # the errors fill the box, on every axis
    assert np.all(np.median(f, axis=0) > 0.3)
    # the odometry drifts from the reference: the errors accumulate
    assert np.hypot(*(odo[-1, :2] - ref[-1, :2])) > 10.0


def test_zero_bounds_give_the_reference_motion() -> None:
    ref = _reference_path(50, 2)
    odo = synthetic_odometry(ref, IncrementBounds(), seed=0)
    np.testing.assert_allclose(odo[:, :2], ref[:, :2], atol=1e-9)
    np.testing.assert_allclose(wrap_angle(odo[:, 2] - ref[:, 2]), 0.0, atol=1e-12)
    assert synthetic_odometry(ref[:1], BOUNDS, seed=0).shape == (1, 3)


@pytest.mark.parametrize(
    ("call", "expected"),
    [
        (lambda: IncrementBounds(dx_noise=-1.0), "dx_noise: expected a number >= 0"),
        (lambda: IncrementBounds(dtheta_per_inch=math.nan),
         "dtheta_per_inch: expected a finite number"),
        (lambda: OdometryIncrement(1.0, math.inf, 0.0), "dy: expected a finite number"),
        (lambda: OdometryIncrement.between([0.0, 0.0], [1.0, 1.0, 0.0]),
         r"start: expected shape \(3,\)"),
        (lambda: synthetic_odometry(np.zeros((3, 2)), BOUNDS, seed=0),
         r"reference: expected shape \(n, 3\)"),
        (lambda: synthetic_odometry(np.zeros((3, 3)), {"dx_noise": 1.0}, seed=0),
         "bounds: expected IncrementBounds"),
    ],
)
def test_bad_input(call, expected) -> None:
    with pytest.raises(ValidationError, match=expected):
        call()
