"""Leg certificates: soundness against dense sampling of the start set and of the errors.

The oracle is independent of the certificate: positions along the true arc are integrated in
closed form here (not through ``apply_motion``'s sinc form, which is cross-checked at the arc's
end), and their clearance is the numba point clearance of ``setfusion.world.collision``
(distance to the map's edges), not shapely's polygon distance the certificate uses.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from planning.certify import (
    CertifyConfig,
    certify_leg,
    certify_motion,
    ellipse_polygon,
    swept_polygon,
)
from setfusion.errors import ValidationError
from setfusion.estimator.state import Consensus
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world.collision import clearance
from setfusion.world.maps import load_paper_map
from setfusion.world.odometry import (
    ERROR_FIELDS,
    MotionCommand,
    MotionErrors,
    OdometryErrorBounds,
    apply_motion,
)

RADIUS = 9.0
BOUNDS = OdometryErrorBounds(distance_scale=0.015, distance_noise=0.1, drift_per_inch=0.00015,
                             turn_scale=0.006, turn_noise=0.003, heading_noise=0.002)
WIDE = OdometryErrorBounds(distance_scale=0.05, distance_noise=0.5, drift_per_inch=0.003,
                           turn_scale=0.03, turn_noise=0.03, heading_noise=0.01)
WORLD = load_paper_map()


def _error_samples(bounds: OdometryErrorBounds, rng: np.random.Generator,
                   n_uniform: int) -> np.ndarray:
    """Every vertex of the error box, plus uniform draws inside it; shape (k, 6)."""
    b = np.array([getattr(bounds, f) for f in ERROR_FIELDS])
    verts = np.array(list(itertools.product((-1.0, 1.0), repeat=len(ERROR_FIELDS)))) * b
    inner = rng.uniform(-1.0, 1.0, (n_uniform, len(ERROR_FIELDS))) * b
    return np.vstack([verts, inner, np.zeros((1, len(ERROR_FIELDS)))])


def _start_samples(c: Consensus, rng: np.random.Generator, n: int) -> np.ndarray:
    """Poses: boundary and interior of ω × both ends and the inside of ε; shape (k, 3)."""
    pts = np.vstack([c.location.boundary_points(n), c.location.sample(rng, n // 2),
                     c.location.center[None, :]])
    th = np.array([c.orientation.lo, c.orientation.hi, c.orientation.center])
    return np.array([[p[0], p[1], t] for p in pts for t in th])


def _arc_positions(starts: np.ndarray, cmd: MotionCommand, errors: np.ndarray,
                   fractions: np.ndarray) -> np.ndarray:
    """Centres at arc length f·s for every start × error × fraction (closed-form integral)."""
    i = {f: k for k, f in enumerate(ERROR_FIELDS)}
    th1 = (starts[:, None, 2] + cmd.turn * (1.0 + errors[None, :, i["turn_scale"]])
           + errors[None, :, i["turn_noise"]])  # θ₁ = θ₀ + u(1+ε_u) + η_u
    s = cmd.distance * (1.0 + errors[:, i["distance_scale"]]) + errors[:, i["distance_noise"]]
    k = errors[:, i["drift_per_inch"]]
    sig = s[None, :, None] * fractions[None, None, :]  # σ = f·s
    th1 = th1[:, :, None]
    kk = np.broadcast_to(k[None, :, None], sig.shape)
    small = np.abs(kk * sig) < 1e-9
    kd = np.where(small, 1.0, kk)
    # ∫₀^σ (cos, sin)(θ₁ + κt) dt = ((sin(θ₁+κσ) − sin θ₁)/κ, (cos θ₁ − cos(θ₁+κσ))/κ)
    dx = np.where(small, sig * np.cos(th1 + 0.5 * kk * sig),
                  (np.sin(th1 + kk * sig) - np.sin(th1)) / kd)
    dy = np.where(small, sig * np.sin(th1 + 0.5 * kk * sig),
                  (np.cos(th1) - np.cos(th1 + kk * sig)) / kd)
    x = starts[:, None, None, 0] + dx
    y = starts[:, None, None, 1] + dy
    return np.stack([x, y], axis=-1).reshape(-1, 2)


def _random_start(rng: np.random.Generator, size: float) -> Consensus:
    while True:
        c = rng.uniform([10.0, 10.0], [170.0, 110.0])
        if clearance(WORLD, c)[0] >= RADIUS + 0.5:
            break
    E = Ellipsoid.from_axes(c, rng.uniform(0.05, size, 2), rng.uniform(0.0, math.pi))
    return Consensus(E, AngleInterval(rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.08)))


def _in_union(pieces, pts: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Whether each point lies in some convex piece (half-plane tests on its hull's edges)."""
    inside = np.zeros(pts.shape[0], dtype=bool)
    for ring in pieces:
        v = np.asarray(shapely.convex_hull(shapely.multipoints(ring)).exterior.coords)
        if shapely.Polygon(v).exterior.is_ccw is False:
            v = v[::-1]
        e = np.diff(v, axis=0)
        n = np.stack([e[:, 1], -e[:, 0]], axis=1)  # outward normals of a CCW ring
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        h = np.einsum("ij,ij->i", n, v[:-1])
        inside |= np.all(pts @ n.T <= h + tol, axis=1)
    return inside


def _check_sound(cert, starts, errors, cmd, fractions):
    pts = _arc_positions(starts, cmd, errors, fractions)
    sampled = clearance(WORLD, pts) - RADIUS
    # every sampled centre lies in the union of the sub-step polygons ...
    assert bool(np.all(_in_union(cert.pieces, pts)))
    # ... and no sampled robot disk comes closer than the certificate says
    assert float(sampled.min()) >= cert.min_clearance - 1e-9
    return float(sampled.min())


def _history_positions(starts: np.ndarray, cmd: MotionCommand, errors: np.ndarray,
                       history: tuple, fractions: np.ndarray) -> np.ndarray:
    """Centres at f·s under a heading history η (piecewise constant), for every start × error.

    Each piece ``[σ_a, σ_b]`` of constant ``η = v`` integrates ``u(θ₁ + v + κτ)`` by its
    antiderivative ``((sin(θ₁+v+κσ_b) − sin(θ₁+v+κσ_a))/κ, (cos(θ₁+v+κσ_a) − cos(…σ_b))/κ)``.
    """
    i = {f: k for k, f in enumerate(ERROR_FIELDS)}
    th1 = (starts[:, None, 2] + cmd.turn * (1.0 + errors[None, :, i["turn_scale"]])
           + errors[None, :, i["turn_noise"]])[:, :, None]
    s = (cmd.distance * (1.0 + errors[:, i["distance_scale"]])
         + errors[:, i["distance_noise"]])[None, :, None]
    kk = errors[None, :, i["drift_per_inch"], None]
    marks = ([(0.0, 0.0)] if not history or history[0][0] > 0 else []) + list(history)
    ends = [f for f, _ in marks[1:]] + [1.0]
    x = np.broadcast_to(starts[:, None, None, 0], th1.shape[:2] + (len(fractions),)).copy()
    y = np.broadcast_to(starts[:, None, None, 1], x.shape).copy()
    for (fa, v), fb in zip(marks, ends, strict=True):
        lo = np.minimum(fa, fractions)[None, None, :] * s  # σ_a, cut at the fraction
        hi = np.minimum(fb, fractions)[None, None, :] * s  # σ_b
        a, b = th1 + v + kk * lo, th1 + v + kk * hi
        small = np.abs(kk * (hi - lo)) < 1e-9
        kd = np.where(small, 1.0, kk)
        mid = 0.5 * (a + b)
        x += np.where(small, (hi - lo) * np.cos(mid), (np.sin(b) - np.sin(a)) / kd)
        y += np.where(small, (hi - lo) * np.sin(mid), (np.cos(a) - np.cos(b)) / kd)
    return np.stack([x, y], axis=-1).reshape(-1, 2)


def _histories(h: float, rng: np.random.Generator, n_random: int) -> list[tuple]:
    """The extreme histories (before, after, switching ±h) and random piecewise-constant ones."""
    out: list[tuple] = [(), ((0.0, h),), ((0.0, -h),)]
    out += [((0.0, a * h), (f, -a * h)) for a in (1.0, -1.0) for f in (0.25, 0.5, 0.75)]
    out += [((0.0, h), (1 / 3, -h), (2 / 3, h)), ((0.0, -h), (1 / 3, h), (2 / 3, -h))]
    for _ in range(n_random):
        fr = np.sort(rng.uniform(0.0, 1.0, rng.integers(1, 5)))
        out.append(tuple((float(f), float(rng.uniform(-h, h))) for f in fr))
    return out


def _check_sound_histories(cert, starts, errors, cmd, fractions, histories):
    """Every history's sampled centres in ∪ K_k, no sampled disk closer than the certificate."""
    worst = math.inf
    for hist in histories:
        pts = _history_positions(starts, cmd, errors, hist, fractions)
        assert bool(np.all(_in_union(cert.pieces, pts))), hist
        sampled = float((clearance(WORLD, pts) - RADIUS).min())
        assert sampled >= cert.min_clearance - 1e-9, hist
        worst = min(worst, sampled)
    return worst


def test_history_oracle_matches_motion_path() -> None:
    """The test's antiderivative integration agrees with the toolkit's sinc chords."""
    from setfusion.world.odometry import motion_path

    rng = np.random.default_rng(2)
    cmd = MotionCommand(0.4, 50.0)
    errs = _error_samples(WIDE, rng, 4)
    start = np.array([[50.0, 60.0, 0.3]])
    t = np.linspace(0.0, 1.0, 9)
    for hist in _histories(WIDE.heading_noise, rng, 4):
        pts = _history_positions(start, cmd, errs, hist, t).reshape(len(errs), len(t), 2)
        for k, e in enumerate(errs):
            ref = motion_path(start[0], cmd, MotionErrors(*e, drive_heading=hist), t)
            np.testing.assert_allclose(pts[k], ref, atol=1e-9)


def test_heading_before_the_drive_breaks_the_former_certificate_not_this_one() -> None:
    """The issue's near-tangent leg: certified under the former model, touching if η comes first.

    Under the former model (heading error only after the drive) the positions do not depend on
    ``heading_noise``, so its certificate is the one with ``heading_noise = 0``. At the offset
    where that one crosses 0 the former model's extreme path is free, the heading error applied
    before the drive (``η ≡ −ē``, toward the bar) makes the disk overlap the bar, and the
    certificate of the new model refuses the leg, by a margin the extreme path attains.
    """
    former = dataclasses.replace(BOUNDS, heading_noise=0.0)
    x0, length, r, w = 40.0, 70.0, 0.3, 0.005

    def cert_at(y: float, bounds: OdometryErrorBounds):
        c = Consensus(Ellipsoid.ball([x0, y], r), AngleInterval(0.0, w))
        return c, certify_leg(WORLD, c, np.array([x0 + length, y]), bounds, RADIUS)

    lo, hi = 10.0 + RADIUS, 23.0  # the bottom bar's top edge is y = 10
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if cert_at(mid, former)[1].certified else (mid, hi)
    c, old = cert_at(hi, former)
    _, new = cert_at(hi, BOUNDS)
    assert old.certified and old.min_clearance < 1e-6
    # the extreme start and errors toward the bar: the ball's lowest point, heading −w, s₊
    start = np.array([[x0, hi - r, -w]])
    e = np.array([[BOUNDS.distance_scale, BOUNDS.distance_noise, -BOUNDS.drift_per_inch, 0.0,
                   -BOUNDS.turn_noise, -BOUNDS.heading_noise]])
    t = np.linspace(0.0, 1.0, 401)

    def sampled(hist: tuple) -> float:
        return float((clearance(WORLD, _history_positions(start, old.command, e, hist, t))
                      - RADIUS).min())

    after, before = sampled(()), sampled(((0.0, -BOUNDS.heading_noise),))
    assert 0.0 <= after < 1e-4  # the former model's extreme: free, and its bound is tight
    assert before < -0.1  # η before the drive: the disk overlaps the bar by > 0.1 in
    assert not new.certified
    assert new.min_clearance <= before <= new.min_clearance + 1e-4  # sound and tight


@pytest.mark.parametrize("bounds", [BOUNDS, WIDE], ids=["paper", "wide"])
def test_certificate_holds_sampled_heading_histories(bounds: OdometryErrorBounds) -> None:
    """Random legs × piecewise-constant histories with switches: all inside the certificate."""
    rng = np.random.default_rng(17)
    fractions = np.linspace(0.0, 1.0, 9)
    n_cert = 0
    for _ in range(12):
        c = _random_start(rng, 3.0)
        target = c.location.center + rng.uniform(-60, 60, 2)
        cert = certify_leg(WORLD, c, target, bounds, RADIUS)
        _check_sound_histories(cert, _start_samples(c, rng, 6), _error_samples(bounds, rng, 2),
                               cert.command, fractions, _histories(bounds.heading_noise, rng, 3))
        n_cert += cert.certified
    assert 1 <= n_cert <= 11  # both outcomes are exercised


def test_certificate_is_sound_and_tight_on_extreme_histories_near_a_wall() -> None:
    """Boundary points: extreme starts, error vertices and bang-bang histories along a wall.

    The bar is below the leg, so the extreme toward it is a vertex of everything; the least
    sampled clearance over the extreme histories comes within a few hundredths of an inch of
    the certificate under bounds 20× the paper's (the bound is attained on the boundary up to
    the polygons' loss, not only respected).
    """
    rng = np.random.default_rng(23)
    h = WIDE.heading_noise
    gaps = []
    for _ in range(4):
        x0, length = rng.uniform(30.0, 50.0), rng.uniform(30.0, 70.0)
        y, r, w = rng.uniform(21.0, 23.0), rng.uniform(0.1, 1.0), rng.uniform(0.0, 0.01)
        c = Consensus(Ellipsoid.ball([x0, y], r), AngleInterval(0.0, w))
        cert = certify_leg(WORLD, c, np.array([x0 + length, y]), WIDE, RADIUS,
                           config=CertifyConfig(step=3.0))
        starts = np.vstack([_start_samples(c, rng, 4), [[x0, y - r, -w]]])
        worst = _check_sound_histories(
            cert, starts, _error_samples(WIDE, rng, 0), cert.command, np.linspace(0, 1, 21),
            _histories(h, rng, 0))
        gaps.append(worst - cert.min_clearance)
    assert min(gaps) >= -1e-9 and max(gaps) < 0.03


def test_arc_oracle_matches_apply_motion_at_the_end() -> None:
    rng = np.random.default_rng(1)
    cmd = MotionCommand(0.7, 40.0)
    errs = _error_samples(WIDE, rng, 10)
    start = np.array([[50.0, 60.0, 0.3]])
    ends = _arc_positions(start, cmd, errs, np.array([1.0]))
    ref = np.array([apply_motion(start[0], cmd, MotionErrors(*e))[:2] for e in errs])
    np.testing.assert_allclose(ends, ref, atol=1e-9)


@pytest.mark.parametrize("bounds", [BOUNDS, WIDE], ids=["paper", "wide"])
def test_certificate_is_sound_over_random_legs(bounds: OdometryErrorBounds) -> None:
    """60 legs × 39 starts × 73 errors × 7 fractions: ≈ 10⁶ sampled robot disks."""
    rng = np.random.default_rng(7)
    fractions = np.linspace(0.0, 1.0, 7)
    n_cert = 0
    for _ in range(60):
        c = _random_start(rng, 3.0)
        target = c.location.center + rng.uniform(-60, 60, 2)
        cert = certify_leg(WORLD, c, target, bounds, RADIUS)
        starts = _start_samples(c, rng, 8)
        errors = _error_samples(bounds, rng, 8)
        _check_sound(cert, starts, errors, cert.command, fractions)
        n_cert += cert.certified
    assert 5 <= n_cert <= 55  # both outcomes are exercised


def test_certificate_is_sound_and_tight_on_near_tangent_legs() -> None:
    """Legs along a wall at the lateral offset where the certificate crosses 0."""
    rng = np.random.default_rng(3)
    fractions = np.linspace(0.0, 1.0, 21)
    gaps = []
    # the corridor between the bottom bar (top edge y = 10) and the middle bar (y = 36)
    for _ in range(16):
        x0 = rng.uniform(30.0, 60.0)
        length = rng.uniform(20.0, 70.0)
        r = rng.uniform(0.1, 1.0)
        th = AngleInterval(0.0, rng.uniform(0.0, 0.02))

        def cert_at(y: float, x0: float = x0, length: float = length, r: float = r,
                    th: AngleInterval = th):
            c = Consensus(Ellipsoid.ball([x0, y], r), th)
            return c, certify_leg(WORLD, c, np.array([x0 + length, y]), BOUNDS, RADIUS)

        lo, hi = 10.0 + RADIUS, 23.0  # cert < 0 at lo, > 0 at the corridor's centre
        for _ in range(18):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if cert_at(mid)[1].certified else (mid, hi)
        c, cert = cert_at(hi)
        assert cert.certified and cert.min_clearance < 0.01
        sampled = _check_sound(cert, _start_samples(c, rng, 24), _error_samples(BOUNDS, rng, 4),
                               cert.command, fractions)
        assert sampled >= 0.0  # a certified leg: no sampled disk touches the bar
        gaps.append(sampled - cert.min_clearance)
    # not vacuous: the worst sampled disk comes within a fraction of an inch of the bound
    assert max(gaps) < 0.5


def test_uncertified_leg_through_an_obstacle() -> None:
    c = Consensus.around([20.0, 23.0, math.pi / 2], 0.5, 0.01)
    cert = certify_leg(WORLD, c, np.array([20.0, 80.0]), BOUNDS, RADIUS)  # left of the bars
    cert2 = certify_leg(WORLD, Consensus.around([60.0, 23.0, 0.0], 0.5, 0.01),
                        np.array([60.0, 80.0]), BOUNDS, RADIUS)  # through the middle bar
    assert cert.certified
    assert swept_polygon(cert).covers(shapely.Point(20.0, 80.0))  # the commanded end is swept
    assert not cert2.certified and cert2.min_clearance == pytest.approx(-RADIUS, abs=1e-6)


def test_start_set_size_matters() -> None:
    """The same leg certifies from a small set and not from a large one."""
    target = np.array([100.0, 23.0])
    small = certify_leg(WORLD, Consensus.around([40.0, 23.0, 0.0], 0.5, 0.005), target,
                        BOUNDS, RADIUS)
    large = certify_leg(WORLD, Consensus.around([40.0, 23.0, 0.0], 4.5, 0.005), target,
                        BOUNDS, RADIUS)
    assert small.certified and not large.certified
    assert small.min_clearance > large.min_clearance + 3.9


def test_end_set_holds_every_heading_history() -> None:
    """The set on arrival holds the end poses of the extreme and of random histories."""
    rng = np.random.default_rng(11)
    for bounds in (BOUNDS, WIDE):
        c = Consensus.around([40.0, 23.0, 0.0], 0.5, 0.005)
        cert = certify_leg(WORLD, c, np.array([100.0, 23.0]), bounds, RADIUS, end_set=True)
        assert cert.end is not None
        starts = _start_samples(c, rng, 8)
        errors = _error_samples(bounds, rng, 4)
        for hist in _histories(bounds.heading_noise, rng, 6):
            pts = _history_positions(starts, cert.command, errors, hist, np.array([1.0]))
            assert bool(np.all(cert.end.location.contains(pts, tol=1e-9)))
            # the end heading θ₃ = θ₁ + κs + η_θ, η_θ = ± heading_noise at the vertices
            i = {f: k for k, f in enumerate(ERROR_FIELDS)}
            s = (cert.command.distance * (1 + errors[:, i["distance_scale"]])
                 + errors[:, i["distance_noise"]])
            th = (starts[:, None, 2] + cert.command.turn * (1 + errors[None, :, i["turn_scale"]])
                  + errors[None, :, i["turn_noise"]] + errors[None, :, i["drift_per_inch"]] * s
                  + errors[None, :, i["heading_noise"]])
            assert bool(np.all(np.abs(th - cert.end.orientation.center)
                               <= cert.end.orientation.halfwidth + 1e-12))
    assert certify_leg(WORLD, c, np.array([100.0, 23.0]), BOUNDS, RADIUS).end is None


def test_ellipse_polygon_contains_the_ellipse() -> None:
    E = Ellipsoid.from_axes([3.0, -2.0], [5.0, 0.3], 0.4)
    poly = shapely.Polygon(ellipse_polygon(E, 8))
    pts = shapely.points(E.boundary_points(2000))
    assert bool(np.all(shapely.distance(poly, pts) <= 1e-12))
    assert float(poly.area) < 1.1 * E.area  # and is close to it


@settings(max_examples=40)
@given(turn=st.floats(-math.pi, math.pi), distance=st.floats(0.0, 50.0),
       ax=st.floats(0.05, 4.0), ay=st.floats(0.05, 4.0), w=st.floats(0.0, 0.3),
       x=st.floats(20.0, 160.0), y=st.floats(15.0, 30.0))
def test_certificate_is_sound_property(turn, distance, ax, ay, w, x, y) -> None:
    c = Consensus(Ellipsoid.from_axes([x, y], [ax, ay], 0.3), AngleInterval(0.2, w))
    cert = certify_motion(WORLD, c, MotionCommand(turn, distance), WIDE, RADIUS,
                          config=CertifyConfig(step=3.0))
    rng = np.random.default_rng(0)
    _check_sound(cert, _start_samples(c, rng, 8), _error_samples(WIDE, rng, 4), cert.command,
                 np.linspace(0.0, 1.0, 9))


def test_bad_input_names_the_argument() -> None:
    c = Consensus.around([40.0, 23.0, 0.0], 0.5, 0.005)
    with pytest.raises(ValidationError, match="start"):
        certify_leg(WORLD, "x", np.array([1.0, 2.0]), BOUNDS, RADIUS)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="radius"):
        certify_leg(WORLD, c, np.array([1.0, 2.0]), BOUNDS, -1.0)
    with pytest.raises(ValidationError, match="target"):
        certify_leg(WORLD, c, np.array([1.0, np.nan]), BOUNDS, RADIUS)
    with pytest.raises(ValidationError, match="step"):
        CertifyConfig(step=0.0)
    with pytest.raises(ValidationError, match="polygon_sides"):
        CertifyConfig(polygon_sides=3)


def test_plot_leg_certificate_draws_the_swept_set_and_the_clearance() -> None:
    import matplotlib.pyplot as plt

    from planning.plotting import plot_leg_certificate

    c = Consensus(Ellipsoid.from_axes([30.0, 24.0], [3.0, 0.8], 0.0), AngleInterval(0.0, 0.015))
    cert = certify_leg(WORLD, c, np.array([95.0, 24.0]), BOUNDS, RADIUS)
    ax = plot_leg_certificate(WORLD, cert)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "swept set of centres" in labels and "swept set ⊕ robot disk" in labels
    assert f"{cert.min_clearance:.2f}" in ax.get_title()
    plt.close(ax.figure)
