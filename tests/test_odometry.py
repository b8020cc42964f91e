"""The odometry motion model: exact arcs, zero-error identity, bounds that hold and are tight."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from odometry_oracle import displacement_bounds

from setfusion.errors import ValidationError
from setfusion.sets import wrap_angle
from setfusion.world import (
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    apply_motion,
    odometer_pose,
    sample_errors,
    within_bounds,
)

BOUNDS = OdometryErrorBounds(
    distance_scale=0.03,
    distance_noise=0.2,
    drift_per_inch=math.radians(0.1),
    turn_scale=0.02,
    turn_noise=math.radians(0.5),
    heading_noise=math.radians(0.3),
)
FIELDS = ("distance_scale", "distance_noise", "drift_per_inch", "turn_scale", "turn_noise",
          "heading_noise")


def _euler(pose, command, errors, n=20000):
    """Midpoint integration of x' = cos θ, y' = sin θ, θ' = κ over the arc length s."""
    x, y, th = pose
    th = th + command.turn * (1 + errors.turn_scale) + errors.turn_noise
    s = command.distance * (1 + errors.distance_scale) + errors.distance_noise
    h = s / n
    for _ in range(n):
        mid = th + 0.5 * h * errors.drift_per_inch
        x += h * math.cos(mid)
        y += h * math.sin(mid)
        th += h * errors.drift_per_inch
    return np.array([x, y, th + errors.heading_noise])


@settings(max_examples=25, derandomize=True, deadline=None)
@given(
    x=st.floats(-100, 100), y=st.floats(-100, 100), th=st.floats(-3.1, 3.1),
    turn=st.floats(-3.0, 3.0), dist=st.floats(0.0, 80.0),
)
def test_zero_errors_give_the_commanded_motion(x, y, th, turn, dist) -> None:
    q = np.array([x, y, th])
    cmd = MotionCommand(turn, dist)
    out = apply_motion(q, cmd, MotionErrors.zero())
    heading = th + turn
    expect = [x + dist * math.cos(heading), y + dist * math.sin(heading)]
    np.testing.assert_allclose(out[:2], expect, atol=1e-9)
    assert abs(float(wrap_angle(out[2] - heading))) < 1e-12
    np.testing.assert_array_equal(odometer_pose(q, cmd), out)


def test_arc_matches_fine_euler_integration() -> None:
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = rng.uniform([-50, -50, -3], [50, 50, 3])
        cmd = MotionCommand(float(rng.uniform(-2, 2)), float(rng.uniform(5, 60)))
        err = MotionErrors(0.05, 0.3, float(rng.uniform(-0.02, 0.02)), 0.01, 0.01, -0.004)
        exact = apply_motion(q, cmd, err)
        num = _euler(q, cmd, err)
        np.testing.assert_allclose(exact[:2], num[:2], atol=1e-6)
        assert abs(float(wrap_angle(exact[2] - num[2]))) < 1e-9


def _outcome(q, cmd, err):
    out = apply_motion(q, cmd, err)
    d = out[:2] - q[:2]
    rho = math.hypot(*d)
    psi = math.atan2(d[1], d[0]) - q[2]
    dth = out[2] - q[2]
    return rho, psi, dth


def _in_unwrapped(interval, angle, tol=1e-12):
    """Is the angle (mod 2π) in the real-line interval?"""
    k = round((interval.center - angle) / (2 * math.pi))
    a = angle + 2 * math.pi * k
    return interval.lo - tol <= a <= interval.hi + tol


def test_true_displacement_stays_within_the_analytic_bounds() -> None:
    rng = np.random.default_rng(123)
    q = np.array([10.0, -4.0, 0.7])
    for cmd in (MotionCommand(0.0, 40.0), MotionCommand(1.3, 25.0), MotionCommand(-2.9, 70.0),
                MotionCommand(0.4, 3.0)):
        b = displacement_bounds(cmd, BOUNDS)
        for _ in range(400):
            err = sample_errors(BOUNDS, rng)
            assert within_bounds(err, BOUNDS)
            rho, psi, dth = _outcome(q, cmd, err)
            assert b.distance.lo - 1e-12 <= rho <= b.distance.hi + 1e-12
            assert _in_unwrapped(b.heading, dth)
            assert b.chord_angle is not None and _in_unwrapped(b.chord_angle, psi)
            s = cmd.distance * (1 + err.distance_scale) + err.distance_noise
            assert b.path_length.contains(s)


def test_bounds_are_attained_by_extreme_errors() -> None:
    """Each interval end is reached by a vertex of the error box (the bounds are tight)."""
    q = np.zeros(3)
    cmd = MotionCommand(0.8, 50.0)
    b = displacement_bounds(cmd, BOUNDS)
    rhos, dths, psis = [], [], []
    for signs in itertools.product((-1.0, 0.0, 1.0), repeat=6):
        err = MotionErrors(**{f: s * getattr(BOUNDS, f) for f, s in zip(FIELDS, signs,
                                                                          strict=True)})
        rho, psi, dth = _outcome(q, cmd, err)
        rhos.append(rho)
        psis.append(psi)
        dths.append(dth)
    assert max(rhos) == pytest.approx(b.distance.hi, abs=1e-9)
    assert min(rhos) == pytest.approx(b.distance.lo, abs=1e-9)
    assert max(dths) == pytest.approx(b.heading.hi, abs=1e-9)
    assert min(dths) == pytest.approx(b.heading.lo, abs=1e-9)
    # the chord direction bound: reached when the arc length is longest
    assert max(psis) == pytest.approx(b.chord_angle.hi, abs=1e-9)
    assert min(psis) == pytest.approx(b.chord_angle.lo, abs=1e-9)


def test_short_moves_leave_the_direction_free() -> None:
    b = displacement_bounds(MotionCommand(0.0, 0.1), BOUNDS)  # 0.1·0.97 − 0.2 < 0
    assert b.chord_angle is None and b.distance.lo == 0.0


def test_zero_bounds_collapse_the_intervals() -> None:
    b = displacement_bounds(MotionCommand(0.5, 12.0), OdometryErrorBounds.zero())
    assert b.distance.lo == b.distance.hi == 12.0
    assert b.heading.lo == b.heading.hi == 0.5


def test_within_bounds_and_sample_errors() -> None:
    assert within_bounds(MotionErrors.zero(), OdometryErrorBounds.zero())
    assert not within_bounds(MotionErrors(distance_scale=0.031), BOUNDS)
    assert not within_bounds(MotionErrors(heading_noise=-0.01), BOUNDS)
    rng = np.random.default_rng(0)
    draws = [sample_errors(BOUNDS, rng) for _ in range(300)]
    for f in FIELDS:
        v = np.array([getattr(d, f) for d in draws])
        assert np.all(np.abs(v) <= getattr(BOUNDS, f))
        assert v.max() > 0.9 * getattr(BOUNDS, f)  # the draws fill the box


def test_toward_points_the_command_at_the_target() -> None:
    q = np.array([1.0, 2.0, 3.0])
    cmd = MotionCommand.toward(q, [4.0, 6.0])
    assert cmd.distance == pytest.approx(5.0)
    np.testing.assert_allclose(odometer_pose(q, cmd)[:2], [4.0, 6.0], atol=1e-12)


@pytest.mark.parametrize(
    ("call", "expected"),
    [
        (lambda: MotionCommand(0.0, -1.0), "distance: expected a number >= 0"),
        (lambda: MotionCommand(math.nan, 1.0), "turn: expected a finite number"),
        (lambda: OdometryErrorBounds(drift_per_inch=-0.1),
         "drift_per_inch: expected a number >= 0"),
        (lambda: OdometryErrorBounds(distance_noise=math.inf),
         "distance_noise: expected a finite number"),
        (lambda: MotionErrors(turn_noise=math.nan), "turn_noise: expected a finite number"),
        (lambda: apply_motion([0.0, math.nan, 0.0], MotionCommand(0, 1), MotionErrors()),
         "pose: expected finite values"),
        (lambda: apply_motion([0.0, 0.0, 0.0], (0, 1), MotionErrors()),
         "command: expected a MotionCommand"),
        (lambda: displacement_bounds(MotionCommand(0, 1), MotionErrors()),
         "bounds: expected OdometryErrorBounds"),
    ],
)
def test_bad_input(call, expected) -> None:
    with pytest.raises(ValidationError, match=expected):
        call()


# Heading error anywhere along the drive (setfusion.world.odometry, module docstring)

def _history_quadrature(pose, command, errors, t, n=20000):
    """p(t·s) by midpoint quadrature of u(θ₁ + κτ + η(τ)), η read from the history directly."""
    th1 = pose[2] + command.turn * (1.0 + errors.turn_scale) + errors.turn_noise
    s = command.distance * (1.0 + errors.distance_scale) + errors.distance_noise
    tau = (np.arange(n) + 0.5) / n * t * s
    eta = np.zeros(n)
    for f, v in errors.drive_heading:  # from f·s on, η = v
        eta[tau >= f * s] = v
    th = th1 + errors.drift_per_inch * tau + eta
    step = t * s / n
    return np.array([pose[0] + step * np.cos(th).sum(), pose[1] + step * np.sin(th).sum()])


def test_heading_history_before_the_drive_is_a_larger_turn_error() -> None:
    """η ≡ v from the start: the path of the same errors with turn_noise + v (exact)."""
    from setfusion.world.odometry import motion_path

    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 1.0, 11)
    for _ in range(20):
        e = sample_errors(BOUNDS, rng)
        v = float(rng.uniform(-1, 1)) * BOUNDS.heading_noise
        cmd = MotionCommand(float(rng.uniform(-2, 2)), float(rng.uniform(0, 80)))
        pose = rng.uniform(-50, 50, 3)
        early = MotionErrors(**{f: getattr(e, f) for f in FIELDS}, drive_heading=((0.0, v),))
        turned = MotionErrors(**{f: getattr(e, f) for f in FIELDS} | {
            "turn_noise": e.turn_noise + v})
        np.testing.assert_allclose(motion_path(pose, cmd, early, t),
                                   motion_path(pose, cmd, turned, t), atol=1e-10)
        # the heading after the drive is still θ₁ + κs + η_θ: the history does not change it
        assert apply_motion(pose, cmd, early)[2] == apply_motion(pose, cmd, e)[2]


def test_switching_histories_match_quadrature_and_chain_their_arcs() -> None:
    from setfusion.world.odometry import drive_arcs, motion_path

    rng = np.random.default_rng(5)
    h = BOUNDS.heading_noise
    for k in range(12):
        e = sample_errors(BOUNDS, rng)
        fr = np.sort(rng.uniform(0, 1, k % 4))
        hist = tuple((float(f), float(rng.choice([-h, h]))) for f in fr)
        err = MotionErrors(**{f: getattr(e, f) for f in FIELDS}, drive_heading=hist)
        cmd = MotionCommand(float(rng.uniform(-1, 1)), float(rng.uniform(10, 80)))
        pose = rng.uniform(-50, 50, 3)
        for t in (0.3, 0.77, 1.0):
            ref = _history_quadrature(pose, cmd, err, t)
            np.testing.assert_allclose(motion_path(pose, cmd, err, [t])[0], ref, atol=1e-5)
        # the arcs chain: each starts where motion_path is at its start fraction
        arcs = drive_arcs(pose, cmd, err)
        assert arcs[0][2] == 0.0 and arcs[-1][3] == 1.0
        for start, _, fa, _ in arcs:
            np.testing.assert_allclose(start[:2], motion_path(pose, cmd, err, [fa])[0],
                                       atol=1e-12)
        np.testing.assert_allclose(motion_path(pose, cmd, err, [1.0])[0],
                                   apply_motion(pose, cmd, err)[:2], atol=0)


def test_heading_history_is_bounded_and_validated() -> None:
    h = BOUNDS.heading_noise
    assert within_bounds(MotionErrors(heading_noise=h, drive_heading=((0.0, -h), (0.5, h))),
                         BOUNDS)
    assert not within_bounds(MotionErrors(drive_heading=((0.2, 1.01 * h),)), BOUNDS)
    for bad in (((0.5, 0.0), (0.5, 0.0)), ((0.7, 0.0), (0.2, 0.0)), ((1.5, 0.0),),
                ((0.1, math.nan),)):
        with pytest.raises(ValidationError, match="drive_heading"):
            MotionErrors(drive_heading=bad)
