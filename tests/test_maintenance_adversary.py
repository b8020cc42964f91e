"""Maintenance against an adversary: errors at the corners of the declared bounds, in 50 digits.

Both motion vocabularies (turn-then-drive commands and general robot-frame increments) are
checked the same way: start poses on the boundary of the prior (exactly, in high precision),
at its centre and inside, headings at the ends of the prior arc and inside, errors at every
corner of the declared error box and at random inside it. Each end pose is computed with mpmath
(50 digits) from the motion model's definition (``setfusion.world.odometry``, module docstring),
independently of the toolkit's floats, and tested against the maintained set in 50 digits: the
quadratic form ``(x − c)ᵀP⁻¹(x − c) ≤ 1`` with no tolerance, and the heading's distance to the
arc's centre on the circle ``≤`` its half-width plus the toolkit's angular slack ``ANGLE_TOL``
(``Consensus.contains``): the arc's centre and half-width are float sums, whose rounding (a few
units of 2⁻⁵³ of the angles) that slack absorbs; an end heading at the exact corner of the
declared bounds lies on the arc's end to within that rounding.
"""

from __future__ import annotations

import itertools
import math

import mpmath
import numpy as np
import pytest

from setfusion.errors import ValidationError
from setfusion.estimator import Consensus, maintain
from setfusion.estimator.maintenance import increment_ellipse, increment_points
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.tolerances import ANGLE_TOL
from setfusion.world.odometry import (
    IncrementBounds,
    MotionCommand,
    OdometryErrorBounds,
    OdometryIncrement,
)

mp = mpmath.mp
mp.dps = 50
TWO_PI = 2 * mpmath.pi


def _prior(rng: np.random.Generator, w_max: float = 0.3) -> Consensus:
    E = Ellipsoid.from_axes(rng.uniform(-50, 50, 2), rng.uniform(0.0, 6.0, 2) + 1e-3,
                            rng.uniform(0, math.pi))
    return Consensus(E, AngleInterval(rng.uniform(-math.pi, math.pi), rng.uniform(0.0, w_max)))


def _starts(prior: Consensus, rng: np.random.Generator) -> list[tuple[mpmath.mpf, ...]]:
    """Start poses in 50 digits: on the ellipse's boundary (exactly), its centre, inside."""
    E, arc = prior.location, prior.orientation
    L = mpmath.cholesky(mpmath.matrix(E.shape.tolist()))  # P = LLᵀ maps the unit disk onto E
    c = [mpmath.mpf(float(v)) for v in E.center]
    th0, w = mpmath.mpf(arc.center), mpmath.mpf(arc.halfwidth)
    units = [(mpmath.cos(a), mpmath.sin(a)) for a in np.linspace(0, 2 * math.pi, 6,
                                                                 endpoint=False)]
    units += [(mpmath.mpf(0), mpmath.mpf(0))]
    r = math.sqrt(rng.uniform())  # one random interior point
    a = rng.uniform(0, 2 * math.pi)
    units.append((r * mpmath.cos(a), r * mpmath.sin(a)))
    headings = [th0 - w, th0 + w, th0 + w * mpmath.mpf(rng.uniform(-1, 1))]
    out = []
    for (u0, u1), th in itertools.product(units, headings):
        out.append((c[0] + L[0, 0] * u0 + L[0, 1] * u1, c[1] + L[1, 0] * u0 + L[1, 1] * u1, th))
    return out


def _inside(out: Consensus, pose: tuple[mpmath.mpf, ...]) -> bool:
    """Membership of a 50-digit pose in the maintained set (module docstring)."""
    E, arc = out.location, out.orientation
    Q = mpmath.matrix(E.shape.tolist()) ** -1
    v = mpmath.matrix([pose[0] - mpmath.mpf(float(E.center[0])),
                       pose[1] - mpmath.mpf(float(E.center[1]))])
    q = (v.T * Q * v)[0]
    d = pose[2] - mpmath.mpf(arc.center)
    d = d - TWO_PI * mpmath.floor((d + mpmath.pi) / TWO_PI)  # on the circle, in [−π, π)
    return bool(q <= 1) and bool(abs(d) <= mpmath.mpf(arc.halfwidth) + ANGLE_TOL)


def _corners(bounds: tuple[mpmath.mpf, ...], rng: np.random.Generator, n_random: int = 4):
    """Signed errors: every corner of the box ``±bounds``, a point on each face, random inside."""
    yield from (tuple(s * b for s, b in zip(signs, bounds, strict=True))
                for signs in itertools.product((-1, 1), repeat=len(bounds)))
    for i in range(len(bounds)):  # on face i: component i at ±bᵢ, the others inside
        f = [b * mpmath.mpf(rng.uniform(-1, 1)) for b in bounds]
        f[i] = bounds[i] * int(rng.choice([-1, 1]))
        yield tuple(f)
    for _ in range(n_random):
        yield tuple(b * mpmath.mpf(rng.uniform(-1, 1)) for b in bounds)


# ----------------------------------------------------------------------------- increments
def _increment_limits(u: OdometryIncrement, b: IncrementBounds) -> tuple[mpmath.mpf, ...]:
    """The declared bounds of the module docstring of ``setfusion.world.odometry``, exactly."""
    d = mpmath.sqrt(mpmath.mpf(u.dx) ** 2 + mpmath.mpf(u.dy) ** 2)
    return (b.dx_noise + b.dx_scale * d, b.dy_noise + b.dy_scale * d,
            b.dtheta_noise + b.dtheta_scale * abs(mpmath.mpf(u.dtheta)) + b.dtheta_per_inch * d)


def _increment_end(start, u: OdometryIncrement, e) -> tuple[mpmath.mpf, ...]:
    """``start ⊕ (u° + e)`` in 50 digits."""
    x, y, th = start
    dx, dy, dth = u.dx + e[0], u.dy + e[1], u.dtheta + e[2]
    c, s = mpmath.cos(th), mpmath.sin(th)
    return (x + c * dx - s * dy, y + s * dx + c * dy, th + dth)


def _random_increment(rng: np.random.Generator) -> OdometryIncrement:
    kind = rng.integers(4)  # forward, backward, sideways, turn in place
    d = rng.uniform(0, 40)
    if kind == 0:
        return OdometryIncrement(d, rng.uniform(-2, 2), rng.uniform(-0.5, 0.5))
    if kind == 1:
        return OdometryIncrement(-d, rng.uniform(-2, 2), rng.uniform(-0.5, 0.5))
    if kind == 2:
        return OdometryIncrement(rng.uniform(-2, 2), rng.choice([-1, 1]) * d,
                                 rng.uniform(-0.5, 0.5))
    return OdometryIncrement(0.0, 0.0, rng.uniform(-3, 3))


def _random_increment_bounds(rng: np.random.Generator) -> IncrementBounds:
    return IncrementBounds(*(float(rng.choice([0.0, rng.uniform(0, v)]))
                             for v in (1.0, 0.1, 1.0, 0.1, 0.05, 0.1, 0.01)))


def test_increment_maintenance_contains_every_adversarial_end_pose() -> None:
    rng = np.random.default_rng(23)
    n = 0
    for _ in range(24):
        prior, u, b = _prior(rng), _random_increment(rng), _random_increment_bounds(rng)
        out = maintain(prior, u, b)
        lim = _increment_limits(u, b)
        for start in _starts(prior, rng):
            for e in _corners(lim, rng):
                assert _inside(out, _increment_end(start, u, e)), (prior, u, b, start, e)
                n += 1
    assert n == 24 * 24 * (8 + 3 + 4)


def test_increment_maintenance_wide_and_unknown_headings() -> None:
    # the disk candidate (w ≥ π/4), the disk alone (w ≥ π/2) and an unknown heading (w = π)
    rng = np.random.default_rng(5)
    b = IncrementBounds(dx_noise=0.4, dx_scale=0.05, dy_noise=0.3, dy_scale=0.05,
                        dtheta_noise=0.02, dtheta_scale=0.05, dtheta_per_inch=0.002)
    for w in (0.25 * math.pi, 0.4 * math.pi, 0.5 * math.pi, math.pi):
        prior = Consensus(Ellipsoid.from_axes([3.0, -4.0], [2.0, 0.5], 0.3),
                          AngleInterval(1.0, w))
        for u in (OdometryIncrement(20.0, -5.0, 0.3), OdometryIncrement(-8.0, 3.0, -1.0)):
            out = maintain(prior, u, b)
            for start in _starts(prior, rng):
                for e in _corners(_increment_limits(u, b), rng, n_random=1):
                    assert _inside(out, _increment_end(start, u, e))


def test_increment_points_are_the_rotated_box_without_heading_uncertainty() -> None:
    # w = 0: the hull of the vertices is the box of errors rotated by θ̂ (no sweep)
    u = OdometryIncrement(10.0, -3.0, 0.4)
    b = IncrementBounds(dx_noise=1.0, dy_noise=0.5, dtheta_noise=0.01)
    heading, pts = increment_points(AngleInterval(0.7, 0.0), u, b)
    c, s = math.cos(0.7), math.sin(0.7)
    local = pts @ np.array([[c, -s], [s, c]])  # R(θ̂)ᵀ: back to the robot frame
    np.testing.assert_allclose(local.min(axis=0), [9.0, -3.5], atol=1e-12)
    np.testing.assert_allclose(local.max(axis=0), [11.0, -2.5], atol=1e-12)
    assert heading.center == pytest.approx(1.1) and heading.halfwidth == pytest.approx(0.01)
    # the ellipse contains the box and is near the minimum (π/2 of a rectangle's area)
    _, E = increment_ellipse(AngleInterval(0.7, 0.0), u, b)
    assert E.contains(pts, tol=0.0).all()
    assert E.area <= 1.01 * 0.5 * math.pi * 2.0 * 1.0


def test_a_command_under_increment_bounds_is_its_increment() -> None:
    prior = Consensus(Ellipsoid.ball([0.0, 0.0], 1.0), AngleInterval(0.2, 0.05))
    b = IncrementBounds(dx_noise=0.5, dy_noise=0.5, dtheta_noise=0.01)
    cmd = MotionCommand(0.6, 25.0)
    a, c = maintain(prior, cmd, b), maintain(prior, cmd.increment(), b)
    np.testing.assert_array_equal(a.location.shape, c.location.shape)
    np.testing.assert_array_equal(a.location.center, c.location.center)
    assert a.orientation == c.orientation


def test_mismatched_motion_and_bounds_are_refused() -> None:
    prior = Consensus(Ellipsoid.ball([0.0, 0.0], 1.0), AngleInterval(0.0, 0.01))
    with pytest.raises(ValidationError, match="command: expected a MotionCommand"):
        maintain(prior, OdometryIncrement(1.0, 0.0, 0.0), OdometryErrorBounds())
    with pytest.raises(ValidationError, match="bounds: expected"):
        maintain(prior, MotionCommand(0.0, 1.0), "bounds")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="command: expected an OdometryIncrement"):
        maintain(prior, (1.0, 0.0, 0.0), IncrementBounds())  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- commands
def _command_end(start, cmd: MotionCommand, e) -> tuple[mpmath.mpf, ...]:
    """The turn-then-arc model of ``setfusion.world.odometry`` in 50 digits.

    ``e = (ε_d, η_d, κ, ε_φ, η_φ, η_θ)``.
    """
    x, y, th = start
    eps_d, eta_d, kappa, eps_phi, eta_phi, eta_th = e
    th1 = th + cmd.turn * (1 + eps_phi) + eta_phi  # θ₁ = θ₀ + φ(1 + ε_φ) + η_φ
    s = cmd.distance * (1 + eps_d) + eta_d  # s = d(1 + ε_d) + η_d
    half = kappa * s / 2
    chord = s * (mpmath.sin(half) / half if half != 0 else 1)  # s·sinc(κs/2)
    return (x + chord * mpmath.cos(th1 + half), y + chord * mpmath.sin(th1 + half),
            th1 + kappa * s + eta_th)  # θ₃ = θ₁ + κs + η_θ


def test_command_maintenance_contains_every_adversarial_end_pose() -> None:
    rng = np.random.default_rng(24)
    fields = ("distance_scale", "distance_noise", "drift_per_inch", "turn_scale", "turn_noise",
              "heading_noise")
    n = 0
    for _ in range(10):
        prior = _prior(rng)
        b = OdometryErrorBounds(*(float(rng.choice([0.0, rng.uniform(0, v)]))
                                  for v in (0.1, 1.0, 0.01, 0.1, 0.05, 0.05)))
        cmd = MotionCommand(rng.uniform(-3, 3), float(rng.choice([0.0, rng.uniform(0, 2),
                                                                  rng.uniform(0, 80)])))
        out = maintain(prior, cmd, b)
        lim = tuple(mpmath.mpf(getattr(b, f)) for f in fields)
        for start in _starts(prior, rng)[::2]:
            for e in _corners(lim, rng, n_random=2):
                assert _inside(out, _command_end(start, cmd, e)), (prior, cmd, b, start, e)
                n += 1
    assert n == 10 * 12 * (64 + 6 + 2)
