"""Orientation fusion on the circle (relation (7)) and AngleInterval.intersect, by brute force;
the C-estimator's report of its own orientation fusion against a 50-digit oracle."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion import AngleInterval, Ellipsoid, ValidationError
from setfusion.estimator import CEstimator, Consensus
from setfusion.fusion.orientation import fuse_orientation
from setfusion.fusion.result import FusionStatus
from setfusion.tolerances import ANGLE_TOL
from setfusion.world import free_mask, load_paper_map, paper_sensor

R, U, T, X = FusionStatus.REDUCED, FusionStatus.UNCHANGED, FusionStatus.TANGENT, FusionStatus.EMPTY

GRID = np.linspace(-math.pi, math.pi, 40_001)  # spacing 1.6e-4 rad


def on_arc(theta: np.ndarray, center: float, halfwidth: float, slack: float = 0.0) -> np.ndarray:
    """Independent membership: the angle of e^{i(θ − c)} (atan2, not modular arithmetic)."""
    return np.abs(np.angle(np.exp(1j * (theta - center)))) <= halfwidth + slack


def circ_dist(a: float, b: float) -> float:
    return abs(float(np.angle(np.exp(1j * (a - b)))))


@settings(derandomize=True, deadline=None, max_examples=120)
@given(c1=st.floats(-10, 10), w1=st.floats(0, 3.3), c2=st.floats(-10, 10), w2=st.floats(0, 3.3))
def test_intersect_against_dense_circle(c1: float, w1: float, c2: float, w2: float) -> None:
    a, b = AngleInterval(c1, w1), AngleInterval(c2, w2)
    r = a.intersect(b)
    both = on_arc(GRID, c1, min(w1, math.pi)) & on_arc(GRID, c2, min(w2, math.pi))
    w1c, w2c = min(w1, math.pi), min(w2, math.pi)
    if w1c + w2c < math.pi:  # at most one piece: exact emptiness and tightness
        empty = circ_dist(c1, c2) > w1c + w2c + 1e-12
        assert (r is None) == empty
    if r is None:
        assert not both.any()
        return
    inside = on_arc(GRID, r.center, r.halfwidth, 1e-9)
    assert inside[both].all()  # sound: contains the true intersection
    assert on_arc(GRID, c1, w1c, 1e-9)[inside].all()  # inside the first arc
    if w1c + w2c < math.pi:
        assert on_arc(GRID, c2, w2c, 1e-9)[inside].all()  # tight: the intersection itself
    assert -math.pi <= r.center < math.pi


def test_intersect_wrap_around_cases() -> None:
    # arcs straddling ±π
    a = AngleInterval(math.pi - 0.05, 0.1)  # [π − 0.15, π + 0.05]
    b = AngleInterval(-math.pi + 0.02, 0.05)  # [−π − 0.03, −π + 0.07]
    r = a.intersect(b)
    assert r is not None
    # intersection on the circle: [π − 0.03, π + 0.05] i.e. centre π + 0.01, half-width 0.04
    assert circ_dist(r.center, math.pi + 0.01) < 1e-12
    assert r.halfwidth == pytest.approx(0.04, abs=1e-12)
    assert b.intersect(a) is not None
    assert circ_dist(b.intersect(a).center, r.center) < 1e-12  # type: ignore[union-attr]
    # touching at ±π: a single angle
    t = AngleInterval(math.pi - 0.1, 0.1).intersect(AngleInterval(-math.pi + 0.1, 0.1))
    assert t is not None and t.halfwidth == pytest.approx(0.0, abs=1e-12)
    assert circ_dist(t.center, math.pi) < 1e-12
    assert AngleInterval(3.0, 0.1).intersect(AngleInterval(-3.0, 0.1)) is None
    # full circle is neutral
    full = AngleInterval(0.0, math.pi)
    assert full.intersect(a) == a and a.intersect(full) == a


def test_relation_7_without_wrap() -> None:
    prior = AngleInterval(0.3, 0.2)  # [0.1, 0.5]
    g = AngleInterval(0.45, 0.1)  # [0.35, 0.55]
    res = fuse_orientation(prior, [g])
    # ε̂ = [max(θᵢ − σθᵢ, θ̃ − σθ̃), min(θᵢ + σθᵢ, θ̃ + σθ̃)] = [0.35, 0.5]
    assert res.status is R and res.constraint_status == (R,) and res.rejected == ()
    assert res.interval.lo == pytest.approx(0.35) and res.interval.hi == pytest.approx(0.5)
    assert res.theta == pytest.approx(0.425)


def test_inconsistent_constraints_are_rejected_and_others_fused() -> None:
    prior = AngleInterval(math.pi - 0.1, 0.3)  # straddles ±π: [π − 0.4, π + 0.2]
    cs = [AngleInterval(-math.pi + 0.1, 0.2),  # [π + 0.1 − 0.2, π + 0.1 + 0.2] (wrapped): fuse
          AngleInterval(0.0, 0.5),  # far away: reject
          AngleInterval(math.pi, 0.05),  # [π − 0.05, π + 0.05]: fuse
          AngleInterval(-math.pi + 0.5, 0.1)]  # [π + 0.4, π + 0.6] vs current: reject
    res = fuse_orientation(prior, cs)
    assert res.status is R
    assert res.rejected == (1, 3)
    assert res.constraint_status == (R, X, R, X)
    assert "rejected constraints [1, 3]" in res.message
    # brute force over the circle: intersection of the prior and the accepted constraints
    keep = on_arc(GRID, prior.center, prior.halfwidth)
    for k in (0, 2):
        keep &= on_arc(GRID, cs[k].center, cs[k].halfwidth)
    inside = on_arc(GRID, res.interval.center, res.interval.halfwidth, 1e-9)
    assert inside[keep].all()
    assert keep[on_arc(GRID, res.interval.center, res.interval.halfwidth, -1e-4)].all()
    assert circ_dist(res.theta, math.pi) < 1e-12 and res.interval.halfwidth == pytest.approx(0.05)


def test_every_constraint_inconsistent_keeps_the_prior() -> None:
    prior = AngleInterval(1.0, 0.1)
    res = fuse_orientation(prior, [AngleInterval(-1.0, 0.2), AngleInterval(2.0, 0.3)])
    assert res.status is X and res.is_empty
    assert res.interval == prior and res.rejected == (0, 1)
    assert res.constraint_status == (X, X)


def test_unchanged_tangent_and_errors() -> None:
    prior = AngleInterval(-3.0, 0.2)
    res = fuse_orientation(prior, [AngleInterval(3.0, 0.6), AngleInterval(0.0, math.pi)])
    assert res.status is U and res.interval == prior and res.constraint_status == (U, U)
    assert fuse_orientation(prior, []).status is U
    touch = fuse_orientation(AngleInterval(0.0, 0.1), [AngleInterval(0.2, 0.1)])
    assert touch.status is T and touch.interval.halfwidth == pytest.approx(0.0, abs=1e-12)
    assert touch.constraint_status == (T,)
    assert touch.theta == pytest.approx(0.1, abs=1e-12)
    with pytest.raises(ValidationError, match=r"constraints\[1\]: expected an AngleInterval"):
        fuse_orientation(prior, [prior, (0.0, 0.1)])  # type: ignore[list-item]
    with pytest.raises(ValidationError, match=r"prior: expected an AngleInterval"):
        fuse_orientation((0.0, 1.0), [])  # type: ignore[arg-type]


@settings(derandomize=True, deadline=None, max_examples=60)
@given(
    prior=st.tuples(st.floats(-4, 4), st.floats(0.01, 1.5)),
    cons=st.lists(st.tuples(st.floats(-4, 4), st.floats(0.0, 1.0)), max_size=5),
)
def test_fusion_is_sound_and_rejections_are_inconsistent(
    prior: tuple[float, float], cons: list[tuple[float, float]]
) -> None:
    p = AngleInterval(*prior)
    cs = [AngleInterval(c, w) for c, w in cons]
    res = fuse_orientation(p, cs)
    assert len(res.constraint_status) == len(cs)
    accepted = [i for i in range(len(cs)) if i not in res.rejected]
    keep = on_arc(GRID, p.center, p.halfwidth)
    for i in accepted:
        keep &= on_arc(GRID, cs[i].center, cs[i].halfwidth)
    inside = on_arc(GRID, res.interval.center, res.interval.halfwidth, 1e-9)
    assert inside[keep].all()  # contains the intersection of the prior and accepted ones
    assert on_arc(GRID, p.center, p.halfwidth, 1e-9)[inside].all()  # within the prior
    for i in res.rejected:  # a rejected constraint misses the fused interval
        assert circ_dist(cs[i].center, res.interval.center) > (
            cs[i].halfwidth + res.interval.halfwidth - 1e-9)
    if cs and len(res.rejected) == len(cs):
        assert res.status is X and res.interval == p


def _sequential_by_hand(prior: AngleInterval, arcs: list[AngleInterval]
                        ) -> tuple[list[FusionStatus], mpmath.mpf, mpmath.mpf]:
    """Relation (7) in 50 digits on the real line: each γ on the branch nearest the arc."""
    lo = hi = None
    if not prior.is_full:
        c, w = mpmath.mpf(prior.center), mpmath.mpf(prior.halfwidth)
        lo, hi = c - w, c + w
    statuses = []
    for g in arcs:
        gc, gh = mpmath.mpf(g.center), mpmath.mpf(g.halfwidth)
        if lo is None:  # the whole circle: the first γ itself
            lo, hi = gc - gh, gc + gh
            statuses.append(T if gh <= ANGLE_TOL else R)
            continue
        gc += 2 * mpmath.pi * mpmath.nint((0.5 * (lo + hi) - gc) / (2 * mpmath.pi))
        new_lo, new_hi = max(lo, gc - gh), min(hi, gc + gh)
        assert new_lo <= new_hi + ANGLE_TOL  # the estimator fuses consistent constraints only
        new_hi = max(new_lo, new_hi)
        before, after = (hi - lo) / 2, (new_hi - new_lo) / 2
        statuses.append(U if after >= before - ANGLE_TOL else T if after <= ANGLE_TOL else R)
        lo, hi = new_lo, new_hi
    return statuses, lo, hi


def test_estimator_reports_the_orientation_fusion_that_gave_its_arc() -> None:
    # through the C-estimator: orientation_fusion is the fusion of the prior arc with the
    # constraints' intervals (in their order) whose interval is the consensus's arc
    mpmath.mp.dps = 50
    world, sensor = load_paper_map(), paper_sensor()
    est = CEstimator(world, sensor)
    rng = np.random.default_rng(5)
    poly = world.areas["B"]
    seen: dict[FusionStatus, int] = {}
    n_fused = 0
    while n_fused < 40:
        xy = rng.uniform(poly.bounds[:2], poly.bounds[2:])
        if not (shapely.contains_xy(poly, *xy) and free_mask(world, xy[None], 9.0)[0]):
            continue
        X = np.array([*xy, rng.uniform(-math.pi, math.pi)])
        w = math.pi if n_fused % 5 == 0 else rng.uniform(0.002, 0.08)
        prior = Consensus(Ellipsoid.ball(xy + rng.uniform(-1, 1, 2), 3.0),
                          AngleInterval(X[2] + 0.9 * rng.uniform(-w, w), w))
        res = est.estimate(prior, sensor.measure(world, X, rng))
        of = res.orientation_fusion
        if not res.status.fused:
            assert of is None
            continue
        n_fused += 1
        assert of is not None and of.interval == res.consensus.orientation
        statuses, lo, hi = _sequential_by_hand(prior.orientation,
                                               [c.orientation for c in res.constraints])
        assert list(of.constraint_status) == statuses and of.rejected == ()
        assert circ_dist(of.theta, float((lo + hi) / 2)) <= 1e-12
        assert abs(of.interval.halfwidth - float((hi - lo) / 2)) <= 1e-12
        assert of.status is (R if R in statuses or T in statuses else U)
        assert of.interval.contains(X[2])
        for st_ in statuses:
            seen[st_] = seen.get(st_, 0) + 1
    assert seen.get(R, 0) >= 20 and seen.get(U, 0) >= 20  # both kinds of step are checked
