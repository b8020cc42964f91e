"""Outward rounding and certified statuses of the closed-form fusion, checked in 50 digits.

Every result must contain the exact intersection of the given double inputs: the oracle
(``tests/exact_region.py``) puts points on the TRUE region's vertices and arcs in 50-digit
decimal arithmetic and evaluates the result's quadratic form there exactly. Cases are
adversarial: condition numbers up to 1e8, centres offset up to 1e6 smallest semi-axes, strips
down to 1e-6 of the ellipse's width, half-spaces, near-tangent cuts. No tolerance is granted
(``q ≤ 1`` exactly). ``SETFUSION_RIGOR_CASES`` (default 150 per method) sets the number of cases;
the 200k-case run is ``SETFUSION_RIGOR_CASES=50000 pytest tests/test_rigor.py`` (4 methods).
"""

from __future__ import annotations

import math
import os
from decimal import Decimal

import numpy as np
import pytest
from exact_region import ball_max_dist, max_form, region_boundary_points

from setfusion import Ellipsoid, FusionStatus, Strip
from setfusion.errors import ValidationError
from setfusion.fusion import (
    STATUS_EMPTY,
    STATUS_TANGENT,
    fuse,
    parallel_cut,
    parallel_cut_batch,
    sequential_cuts,
    sequential_cuts_batch,
)

ORACLE_SLACK = 1e-25
"""The oracle's own accuracy: 60 digits lose at most ~cond·offset² ≈ 1e20 of them on a point of
the prior's boundary, so a true boundary point can show q = 1 + 1e-40; 1e-25 is nine orders
below the smallest padding the kernels add (≈ u = 1.1e-16), so it hides no missing pad."""

N_CASES = int(os.environ.get("SETFUSION_RIGOR_CASES", "150"))


def hostile_prior(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Ill-conditioned (axis ratio up to 1e4) and offset (up to 1e6 thin axes) prior."""
    big = 10.0 ** rng.uniform(-3, 3)
    small = big / 10.0 ** rng.uniform(0, 4)
    t = rng.uniform(0, math.pi)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    P = R @ np.diag([big**2, small**2]) @ R.T
    P = 0.5 * (P + P.T)
    d = rng.standard_normal(2)
    c = small * 10.0 ** rng.uniform(0, 6) * d / np.linalg.norm(d)
    return c, P


def hostile_strip(rng: np.random.Generator, c: np.ndarray, P: np.ndarray
                  ) -> tuple[np.ndarray, float, float]:
    """A strip through the prior: thin, wide, half-space, or near-tangent (normalized units)."""
    a = rng.standard_normal(2) * 10.0 ** rng.uniform(-3, 3)
    tau = math.sqrt(float(a @ P @ a))
    ac = float(a @ c)
    kind = rng.integers(4)
    if kind == 0:  # thin strip
        w = 10.0 ** rng.uniform(-6, -1)
        mid = rng.uniform(-1 + w, 1 - w)
        return a, ac + tau * (mid - w), ac + tau * (mid + w)
    if kind == 1:  # general strip
        lo_n, hi_n = np.sort(rng.uniform(-1.3, 1.3, 2))
        return a, ac + tau * lo_n, ac + tau * max(hi_n, lo_n + 1e-3)
    if kind == 2:  # half-space
        return a, -math.inf, ac + tau * rng.uniform(-1.0, 1.0)
    depth = 10.0 ** rng.uniform(-14, -9)  # near-tangent cap, either side of CUT_TOL
    return a, ac + tau * (1.0 - depth), math.inf


def check_result(status: FusionStatus, center: np.ndarray | None, shape: np.ndarray | None,
                 point: np.ndarray | None, radius: float | None, pts: list) -> tuple[int, int]:
    """Return (violations, points checked) of one result against the true region's points."""
    if status is FusionStatus.EMPTY:
        return (1 if pts else 0), max(len(pts), 1)
    if not pts:
        return 0, 0
    if status is FusionStatus.TANGENT:
        assert point is not None and radius is not None
        return int(ball_max_dist(point, pts) / Decimal(radius) - 1 > ORACLE_SLACK), len(pts)
    assert center is not None and shape is not None
    return int(max_form(center, shape, pts) - 1 > ORACLE_SLACK), len(pts)


def _report(name: str, cases: int, points: int, bad: int) -> None:
    print(f"{name}: {cases} cases, {points} boundary points, {bad} violations")


def test_parallel_cut_contains_true_region() -> None:
    rng = np.random.default_rng(11)
    bad = n_pts = 0
    statuses = set()
    for _ in range(N_CASES):
        c, P = hostile_prior(rng)
        a, lo, hi = hostile_strip(rng, c, P)
        E = Ellipsoid(c, P)
        r = parallel_cut(E, Strip(a, lo, hi))
        statuses.add(r.status)
        pts = region_boundary_points(E.center, E.shape, [(a, lo, hi)])
        F = r.ellipsoid
        b, k = check_result(r.status, None if F is None else F.center,
                            None if F is None else F.shape, r.point, r.radius, pts)
        bad += b
        n_pts += k
    _report("parallel_cut", N_CASES, n_pts, bad)
    assert bad == 0
    assert {FusionStatus.REDUCED, FusionStatus.TANGENT} <= statuses  # the adversary reached both


def test_parallel_cut_batch_contains_true_region() -> None:
    rng = np.random.default_rng(12)
    rows = [hostile_prior(rng) for _ in range(N_CASES)]
    C = np.array([r[0] for r in rows])
    P = np.array([r[1] for r in rows])
    S = [hostile_strip(rng, C[i], P[i]) for i in range(N_CASES)]
    A = np.array([s[0] for s in S])
    res = parallel_cut_batch(C, P, A, np.array([s[1] for s in S]), np.array([s[2] for s in S]))
    bad = n_pts = 0
    for i in range(N_CASES):
        pts = region_boundary_points(C[i], P[i], [S[i]])
        code = int(res.status[i])
        if code == STATUS_EMPTY:
            bad += bool(pts)
            continue
        if code == STATUS_TANGENT:  # the batch keeps no radius: the prior holds it
            b, k = check_result(FusionStatus.REDUCED, C[i], P[i], None, None, pts)
        else:
            b, k = check_result(FusionStatus.REDUCED, res.centers[i], res.shapes[i], None,
                                None, pts)
        bad += b
        n_pts += k
    _report("parallel_cut_batch", N_CASES, n_pts, bad)
    assert bad == 0


@pytest.mark.parametrize("batched", [False, True])
def test_sequential_cuts_contain_true_region(batched: bool) -> None:
    rng = np.random.default_rng(13 + batched)
    M = 3
    cases = []
    for _ in range(N_CASES):
        c, P = hostile_prior(rng)
        cases.append((c, P, [hostile_strip(rng, c, P) for _ in range(M)]))
    if batched:
        res = sequential_cuts_batch(
            np.array([k[0] for k in cases]), np.array([k[1] for k in cases]),
            np.array([[s[0] for s in k[2]] for k in cases]),
            np.array([[s[1] for s in k[2]] for k in cases]),
            np.array([[s[2] for s in k[2]] for k in cases]))
    bad = n_pts = 0
    for i, (c, P, strips) in enumerate(cases):
        pts = region_boundary_points(c, P, strips)
        if batched:
            code = int(res.status[i])
            if code == STATUS_EMPTY:
                b, k = (1 if pts else 0), 1
            else:
                b, k = check_result(FusionStatus.REDUCED, res.centers[i], res.shapes[i], None,
                                    None, pts)
        else:
            E = Ellipsoid(c, P)
            r = sequential_cuts(E, [Strip(*s) for s in strips])
            F = r.ellipsoid
            b, k = check_result(r.status, None if F is None else F.center,
                                None if F is None else F.shape, r.point, r.radius, pts)
        bad += b
        n_pts += k
    _report(f"sequential_cuts{'_batch' if batched else ''}", N_CASES, n_pts, bad)
    assert bad == 0


# ----------------------------------------------------------------- the named hostile cases
@pytest.mark.parametrize("method", ["closed_form", "sequential", "sdp", "exact"])
def test_near_tangent_region_is_not_empty(method: str) -> None:
    # unit disk ∩ {y ≥ 1 − 5e-13} ∩ {x ≥ 5e-7} holds (6e-7, 1 − 4e-13)
    E = Ellipsoid([0.0, 0.0], np.eye(2))
    strips = [Strip.half_space([0.0, -1.0], -(1.0 - 5e-13)), Strip.half_space([-1.0, 0.0], -5e-7)]
    x = np.array([6e-7, 1.0 - 4e-13])
    assert all(float(s.normal @ x) <= s.hi for s in strips) and float(x @ x) <= 1.0
    r = fuse(E, strips, method=method)
    assert r.status is FusionStatus.TANGENT
    assert r.point is not None and r.radius is not None
    assert float(np.linalg.norm(x - r.point)) <= r.radius
    assert r.radius < 2e-6  # a tiny ball, not the prior


def test_certainly_empty_strip_is_empty() -> None:
    E = Ellipsoid([0.0, 0.0], np.eye(2))
    r = parallel_cut(E, Strip.half_space([0.0, -1.0], -(1.0 + 1e-9)))
    assert r.status is FusionStatus.EMPTY


@pytest.mark.parametrize("scale", [1e300, 1e-300, 1e150, 1e-150])
def test_extreme_prior_magnitudes(scale: float) -> None:
    E = Ellipsoid([0.0, 0.0], scale * np.eye(2))
    s = math.sqrt(scale)
    r = parallel_cut(E, Strip([1.0, 0.0], -0.5 * s, 0.5 * s))  # |x| ≤ half the radius
    F = r.require_ellipsoid()
    assert r.status is FusionStatus.REDUCED
    assert np.isfinite(F.shape).all() and np.isfinite(F.center).all()
    G = Ellipsoid(F.center, F.shape)  # passes the toolkit's own check
    corner = np.array([0.5 * s, math.sqrt(0.75) * s])  # a vertex of the true region
    assert G.quad_form(corner) <= 1.0
    # a strip that contains the whole prior leaves it unchanged
    r2 = parallel_cut(E, Strip([1.0, 0.0], -2.0 * s, 2.0 * s))
    assert r2.status is FusionStatus.UNCHANGED


@pytest.mark.parametrize("normal", [[1e200, 1e200], [1e-300, 0.0], [3e-320, 1e-310]])
def test_extreme_normal_magnitudes(normal: list[float]) -> None:
    E = Ellipsoid([0.0, 0.0], np.eye(2))
    a = np.array(normal)
    scale = float(np.max(np.abs(a)))
    S = Strip(a, -0.5 * scale, 0.5 * scale)
    r = parallel_cut(E, S)
    F = r.require_ellipsoid()
    assert r.status is FusionStatus.REDUCED and np.isfinite(F.shape).all()
    res = parallel_cut_batch(E.center[None], E.shape[None], a[None], np.array([S.lo]),
                             np.array([S.hi]))
    assert int(res.status[0]) == 0 and np.isfinite(res.shapes).all()
    assert S.width > 0.0 and np.isfinite(S.width)


@pytest.mark.parametrize("offset", [0.0, 3e200, -3e150])
@pytest.mark.parametrize("scale", [4e300, 1e-300])
@pytest.mark.parametrize("norm", [1e-100, 1.0, 1e100])
def test_rescaled_cut_never_returns_an_invalid_ellipsoid(offset: float, scale: float,
                                                         norm: float) -> None:
    # the rescaled path scales its result back by powers of two; where that overflows (a centre
    # far outside the set: the centre's rounding pad dwarfs the set) or leaves the normal range,
    # the prior is returned (UNCHANGED), never an infinite or degenerate shape
    E = Ellipsoid([0.0, offset], np.diag([scale, 0.25 * scale]))
    s = math.sqrt(scale)
    S = Strip([norm, 0.0], -0.5 * s * norm, 0.5 * s * norm)  # |x| ≤ half the x semi-axis
    _check_rescaled(E, S, s, offset)


def test_rescaled_cut_that_overflows_returns_the_prior() -> None:
    # centre 3e200 out, semi-axes 2e150 and 1e150, a normal of 1e-200: reduced in the scaled
    # coordinates, but scaled back the padded shape overflows
    E = Ellipsoid([0.0, -3e200], [[4e300, 0.0], [0.0, 1e300]])
    S = Strip([1e-200, 0.0], -1e-50, 1e-50)
    assert parallel_cut(E, S).status is FusionStatus.UNCHANGED
    _check_rescaled(E, S, 2e150, -3e200)


def _check_rescaled(E: Ellipsoid, S: Strip, s: float, offset: float) -> None:
    for r in (parallel_cut(E, S),):
        res = parallel_cut_batch(E.center[None], E.shape[None], S.normal[None],
                                 np.array([S.lo]), np.array([S.hi]))
        assert res.fusion_status(0) is r.status
        if r.status is FusionStatus.REDUCED:
            F = r.require_ellipsoid()
            G = Ellipsoid(F.center, F.shape)  # finite, symmetric, positive definite
            assert G.quad_form(np.array([0.5 * s, offset + math.sqrt(0.75) * 0.5 * s])) <= 1.0
            np.testing.assert_array_equal(res.shapes[0], F.shape)
        else:
            assert r.status is FusionStatus.UNCHANGED and r.ellipsoid is E
            np.testing.assert_array_equal(res.shapes[0], E.shape)


def test_batch_mixed_magnitudes_equal_single_calls_bit_for_bit() -> None:
    # the batch kernel computes ordinary rows vectorized and redoes the rows that need
    # rescaling one by one; both must give exactly what the single call gives, in any order
    rng = np.random.default_rng(21)
    rows = []
    n_extreme = 0
    for k in range(700):  # more than one block of the batch kernel
        c, P = hostile_prior(rng)
        a, lo, hi = hostile_strip(rng, c, P)
        if k % 5 == 2:  # an extreme prior (P·s², c·s, bounds·s): needs rescaling
            s = 10.0 ** float(rng.choice([-100.0, -70.0, 70.0, 100.0]))  # P·1e±140..200
            c, P, lo, hi = c * s, P * (s * s), lo * s, hi * s
            n_extreme += 1
        elif k % 5 == 4:  # an extreme normal (a·s, bounds·s)
            s = 10.0 ** float(rng.choice([-200.0, 200.0]))
            a, lo, hi = a * s, lo * s, hi * s
            n_extreme += 1
        rows.append((c, P, a, lo, hi))
    C, P, A = (np.array([r[i] for r in rows]) for i in range(3))
    L, H = (np.array([r[i] for r in rows]) for i in (3, 4))
    res = parallel_cut_batch(C, P, A, L, H)
    seen = set()
    for i, (c, Pi, a, lo, hi) in enumerate(rows):
        r = parallel_cut(Ellipsoid(c, Pi), Strip(a, lo, hi))
        assert res.fusion_status(i) is r.status
        seen.add(r.status)
        if r.status is FusionStatus.REDUCED:
            F = r.require_ellipsoid()
            np.testing.assert_array_equal(res.centers[i], F.center)
            np.testing.assert_array_equal(res.shapes[i], F.shape)
    assert {FusionStatus.REDUCED, FusionStatus.TANGENT} <= seen
    assert n_extreme == 280


def test_complex_and_non_numeric_input_refused() -> None:
    with pytest.raises(ValidationError, match=r"center: expected a real numeric array"):
        Ellipsoid(np.array([1.0 + 2j, 0.0]), np.eye(2))
    with pytest.raises(ValidationError, match=r"normal: expected a real numeric array"):
        Strip(np.array([1.0, 1j]), -1.0, 1.0)
    with pytest.raises(ValidationError, match=r"shape: expected a real numeric array"):
        Ellipsoid([0.0, 0.0], [["a", "b"], ["c", "d"]])
    with pytest.raises(ValidationError, match=r"lo: expected a real number"):
        Strip([1.0, 0.0], 1j, 2.0)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"centers: expected a real numeric array"):
        parallel_cut_batch(np.zeros((1, 2), dtype=complex), np.eye(2)[None], np.ones((1, 2)),
                           np.zeros(1), np.ones(1))
    with pytest.raises(ValidationError, match=r"center: expected a real numeric array"):
        Ellipsoid(np.array([True, False]), np.eye(2))
