"""Outward rounding of the n-D closed form and the Deller form, checked in 60-digit arithmetic.

Every REDUCED result must contain the exact intersection of the given doubles: the oracle
(``tests/exact_region_nd.py``) puts points on the TRUE region's boundary (the prior's surface
between the strip's planes and the rims where they meet) in 60-digit decimal arithmetic and
evaluates the result's quadratic form there exactly; a TANGENT result's ball must hold every
point, an EMPTY result must leave none. Cases are adversarial (Hypothesis, shrinkable): 3-D and
4-D, condition numbers up to 1e8, centres offset up to 1e6 smallest semi-axes, normals along
the longest or the thinnest axis or at random with magnitudes 1e-3..1e3, strips down to 1e-6 of
the ellipsoid's width, half-spaces and near-tangent caps. ``SETFUSION_RIGOR_ND_CASES`` sets the
number of examples per test (default 60).
"""

from __future__ import annotations

import math
import os
from decimal import Decimal

import numpy as np
import pytest
from exact_region_nd import boundary_points, in_strip, max_dist, max_form
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion import Ellipsoid, FusionStatus, Strip
from setfusion.fusion import fuse, parallel_cut, parallel_cut_batch, sequential_cuts
from setfusion.fusion.batch import STATUS_EMPTY, STATUS_REDUCED, STATUS_TANGENT
from setfusion.fusion.deller import deller_update
from setfusion.tolerances import SHAPE_PAD_RTOL

ORACLE_SLACK = Decimal("1e-25")
"""The oracle's own accuracy (60 digits, shapes of condition ≲ 1e20 lose ≲ 20 of them); nine
orders below the smallest padding the kernel adds (≈ u = 1.1e-16), so it hides no missing pad."""

N_CASES = int(os.environ.get("SETFUSION_RIGOR_ND_CASES", "60"))

TALLY: dict[str, list[int]] = {}
SEEN: dict[str, set[FusionStatus]] = {}


def _tally(name: str, points: int, status: FusionStatus) -> None:
    t = TALLY.setdefault(name, [0, 0])
    t[0] += 1
    t[1] += points
    SEEN.setdefault(name, set()).add(status)


@st.composite
def hostile(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, int]:
    """A prior and a strip: ill-conditioned, offset, thin, half-space or near-tangent."""
    n = draw(st.sampled_from([3, 4]))
    seed = draw(st.integers(0, 2**16))
    log_cond = draw(st.floats(0.0, 8.0))  # condition number up to 1e8
    log_big = draw(st.floats(-3.0, 3.0))
    log_off = draw(st.floats(0.0, 6.0))  # |c| / smallest semi-axis up to 1e6
    along = draw(st.sampled_from(["random", "long", "thin"]))
    log_a = draw(st.floats(-3.0, 3.0))
    kind = draw(st.sampled_from(["thin", "general", "half", "tangent", "miss"]))
    log_w = draw(st.floats(-6.0, -1.0))
    mid = draw(st.floats(-0.95, 0.95))
    log_depth = draw(st.floats(-14.0, -9.0))
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    ex = np.concatenate([[0.0, -log_cond], -log_cond * rng.uniform(0.0, 1.0, n - 2)])
    lam = 10.0 ** (2.0 * log_big + ex)  # eigenvalues: condition exactly 10^log_cond
    P = Q @ np.diag(lam) @ Q.T
    P = 0.5 * (P + P.T)
    d = rng.standard_normal(n)
    c = math.sqrt(float(lam.min())) * 10.0**log_off * d / np.linalg.norm(d)
    if along == "random":
        a = rng.standard_normal(n)
    else:
        a = Q[:, 0] if along == "long" else Q[:, 1]  # the longest / the thinnest axis
        a = a + 1e-3 * rng.standard_normal(n)
    a = a / np.linalg.norm(a) * 10.0**log_a
    tau = math.sqrt(float(a @ P @ a))
    ac = float(a @ c)
    if kind == "thin":
        w = 10.0**log_w
        m = max(-1.0 + w, min(1.0 - w, mid))
        return c, P, a, ac + tau * (m - w), ac + tau * (m + w), seed
    if kind == "general":
        lo_n = mid - 0.3
        return c, P, a, ac + tau * lo_n, ac + tau * (lo_n + 0.6 + 10.0**log_w), seed
    if kind == "half":
        return c, P, a, -math.inf, ac + tau * mid, seed
    if kind == "miss":  # just past the prior's edge: EMPTY when certain, else TANGENT
        return c, P, a, ac + tau * (1.0 + 10.0 ** (log_depth + 3.0)), math.inf, seed
    return c, P, a, ac + tau * (1.0 - 10.0**log_depth), math.inf, seed


def violations(name: str, status: FusionStatus, center: np.ndarray | None,
               shape: np.ndarray | None, point: np.ndarray | None, radius: float | None,
               pts: list) -> int:
    """1 if the result misses a true boundary point (or claims EMPTY wrongly), else 0."""
    _tally(name, len(pts), status)
    if status is FusionStatus.EMPTY:
        return int(bool(pts))
    if not pts:
        return 0
    if status is FusionStatus.TANGENT:
        assert point is not None and radius is not None
        return int(max_dist(point, pts) > Decimal(radius) * (1 + ORACLE_SLACK))
    assert center is not None and shape is not None
    return int(max_form(center, shape, pts) - 1 > ORACLE_SLACK)


def _check_fusion(name: str, r, case: tuple) -> None:  # noqa: ANN001
    c, P, a, lo, hi, seed = case
    pts = boundary_points(c, P, a, lo, hi, np.random.default_rng(seed + 1))
    F = r.ellipsoid
    assert violations(name, r.status, None if F is None else F.center,
                      None if F is None else F.shape, r.point, r.radius, pts) == 0
    if r.status is FusionStatus.REDUCED:
        assert F is not None and r.rounding_pad is not None and r.rounding_pad >= 0.0
        Ellipsoid(F.center, F.shape)  # passes the toolkit's own check when rebuilt


@settings(max_examples=N_CASES)
@given(case=hostile())
def test_parallel_cut_nd_contains_true_region(case: tuple) -> None:
    c, P, a, lo, hi, _ = case
    _check_fusion("parallel_cut", parallel_cut(Ellipsoid(c, P), Strip(a, lo, hi)), case)


@settings(max_examples=N_CASES)
@given(case=hostile())
def test_deller_contains_true_region(case: tuple) -> None:
    c, P, a, lo, hi, _ = case
    _check_fusion("deller", deller_update(Ellipsoid(c, P), Strip(a, lo, hi)), case)


@settings(max_examples=max(N_CASES // 3, 10))
@given(case=hostile())
def test_deller_unclipped_contains_true_region(case: tuple) -> None:
    c, P, a, lo, hi, _ = case
    if math.isinf(lo) or math.isinf(hi):  # clip=False needs a finite strip
        span = 1.5 * abs(hi if math.isinf(lo) else lo) + 1.0
        lo, hi = (hi - span, hi) if math.isinf(lo) else (lo, lo + span)
    case = (c, P, a, lo, hi, case[5])
    _check_fusion("deller_unclipped",
                  deller_update(Ellipsoid(c, P), Strip(a, lo, hi), clip=False), case)


@settings(max_examples=max(N_CASES // 3, 10))
@given(cases=st.lists(hostile(), min_size=4, max_size=4))
def test_parallel_cut_batch_nd_contains_true_region(cases: list) -> None:
    n = cases[0][0].shape[0]
    cases = [k for k in cases if k[0].shape[0] == n]
    C, P, A = (np.array([k[i] for k in cases]) for i in range(3))
    L, H = (np.array([k[i] for k in cases]) for i in (3, 4))
    res = parallel_cut_batch(C, P, A, L, H)
    for i, k in enumerate(cases):
        pts = boundary_points(k[0], k[1], k[2], k[3], k[4], np.random.default_rng(k[5] + 1))
        code = int(res.status[i])
        if code == STATUS_EMPTY:
            assert violations("parallel_cut_batch", FusionStatus.EMPTY, None, None, None, None,
                              pts) == 0
            continue
        # TANGENT rows keep the prior, which holds the region
        assert violations("parallel_cut_batch", FusionStatus.REDUCED, res.centers[i],
                          res.shapes[i], None, None, pts) == 0
        assert code != STATUS_TANGENT or np.array_equal(res.shapes[i], 0.5 * (P[i] + P[i].T))


@settings(max_examples=max(N_CASES // 3, 10))
@given(case=hostile(), second=hostile())
def test_sequential_nd_contains_true_boundary_points(case: tuple, second: tuple) -> None:
    # two strips: the points of each strip's true boundary that the other strip keeps lie on
    # the true boundary of E ∩ S₁ ∩ S₂
    c, P, a, lo, hi, seed = case
    n = c.shape[0]
    a2 = second[2][:n] if second[2].shape[0] >= n else np.resize(second[2], n)
    tau, ac = math.sqrt(float(a2 @ P @ a2)), float(a2 @ c)
    lo2, hi2 = ac - 0.5 * tau, ac + 0.7 * tau
    E = Ellipsoid(c, P)
    r = sequential_cuts(E, [Strip(a, lo, hi), Strip(a2, lo2, hi2)])
    rng = np.random.default_rng(seed + 2)
    pts = [x for x in boundary_points(c, P, a, lo, hi, rng) if in_strip(x, a2, lo2, hi2)]
    pts += [x for x in boundary_points(c, P, a2, lo2, hi2, rng) if in_strip(x, a, lo, hi)]
    F = r.ellipsoid
    assert violations("sequential", r.status, None if F is None else F.center,
                      None if F is None else F.shape, r.point, r.radius, pts) == 0


def test_statuses_were_exercised_and_report() -> None:
    # runs after the property tests (file order): every outcome was reached, and the tally
    # says how many cases and true boundary points were checked
    for name, (cases, points) in sorted(TALLY.items()):
        print(f"{name}: {cases} cases, {points} boundary points, 0 violations")
    if "parallel_cut" in TALLY:
        assert TALLY["parallel_cut"][0] >= N_CASES // 2
        assert {FusionStatus.REDUCED, FusionStatus.TANGENT, FusionStatus.EMPTY} <= \
            SEEN["parallel_cut"] | SEEN["deller"]


# ---------------------------------------------------------------- the padding is necessary
def _floor_only_cut(c: np.ndarray, P: np.ndarray, a: np.ndarray, lo: float, hi: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The parallel cut by its plain formulas in float64, padded only by the SHAPE_PAD_RTOL floor
    (the kernel's padding before outward rounding): the check below must catch it."""
    n = len(c)
    tau = math.sqrt(float(a @ P @ a))
    u = P @ a / tau
    al, ah = max((lo - a @ c) / tau, -1.0), min((hi - a @ c) / tau, 1.0)
    m, p = 0.5 * (al + ah), al * ah
    eta, h = 1.0 + n * p, 0.5 * (1.0 + p) + n * m * m
    sd = math.sqrt(h * h - (n + 1) * eta * m * m)
    sig = eta / (h + sd)
    delta = 1.0 - sig * m * m + (sd - h + eta) / (n - 1)
    Q = delta * (P - sig * np.outer(u, u))
    return c + sig * m * u, Q + SHAPE_PAD_RTOL * np.trace(Q) * np.eye(n)


def test_floor_only_padding_misses_true_points() -> None:
    # the cut padded only by the SHAPE_PAD_RTOL floor misses true boundary points of a cut whose
    # centre is offset 1e6 semi-axes (its rounding, u·|c|, is 1e-10 of an axis, above the
    # floor's 1e-13·κ); the kernel's derived padding holds them. The check can fail.
    rng = np.random.default_rng(5)
    missed = 0
    for _ in range(12):
        n = int(rng.integers(3, 5))
        Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        P = Q @ np.diag(1e-4 * rng.uniform(1.0, 4.0, n)) @ Q.T
        P = 0.5 * (P + P.T)
        d = rng.standard_normal(n)
        c = 1e4 * d / np.linalg.norm(d)  # |c| = 1e6 semi-axes
        a = rng.standard_normal(n)
        tau, ac = math.sqrt(float(a @ P @ a)), float(a @ c)
        lo, hi = ac + tau * rng.uniform(0.0, 0.3), ac + tau * rng.uniform(0.5, 0.8)
        bare = _floor_only_cut(c, P, a, lo, hi)
        full = parallel_cut(Ellipsoid(c, P), Strip(a, lo, hi))
        F = full.require_ellipsoid()
        pts = boundary_points(c, P, a, lo, hi, rng, n_dirs=12)
        missed += int(max_form(bare[0], bare[1], pts) - 1 > ORACLE_SLACK)
        assert max_form(F.center, F.shape, pts) - 1 <= ORACLE_SLACK
        assert full.rounding_pad is not None and 0.0 < full.rounding_pad < 1e-8  # ≈ u·|c|/axis
    assert missed >= 3


# --------------------------------------------------------------------- extreme magnitudes
@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("scale", [1e300, 1e-300, 1e150, 1e-150])
def test_extreme_prior_magnitudes_nd(n: int, scale: float) -> None:
    E = Ellipsoid(np.zeros(n), scale * np.eye(n))
    s = math.sqrt(scale)
    a = np.zeros(n)
    a[0] = 1.0
    for fuse_fn in (parallel_cut, deller_update):
        r = fuse_fn(E, Strip(a, -0.3 * s, 0.3 * s))  # |x₀| ≤ 0.3 of the radius: reduces
        assert r.status is FusionStatus.REDUCED
        F = r.require_ellipsoid()
        assert np.isfinite(F.shape).all() and np.isfinite(F.center).all()
        G = Ellipsoid(F.center, F.shape)  # passes the toolkit's own check
        corner = np.zeros(n)
        corner[0], corner[1] = 0.3 * s, math.sqrt(0.91) * s  # on the true region's rim
        assert G.quad_form(corner) <= 1.0
        assert fuse_fn(E, Strip(a, -2.0 * s, 2.0 * s)).status is FusionStatus.UNCHANGED
    res = parallel_cut_batch(E.center[None], E.shape[None], a[None], np.array([-0.3 * s]),
                             np.array([0.3 * s]))
    assert int(res.status[0]) == STATUS_REDUCED and np.isfinite(res.shapes).all()


@pytest.mark.parametrize("normal", [[1e200, 1e200, 1e200], [1e-300, 0.0, 0.0],
                                    [3e-320, 1e-310, 0.0], [1e300, -1e300, 1e-300]])
def test_extreme_normal_magnitudes_nd(normal: list[float]) -> None:
    E = Ellipsoid(np.zeros(3), np.diag([1.0, 2.0, 3.0]))
    a = np.array(normal)
    scale = float(np.max(np.abs(a)))
    S = Strip(a, -0.5 * scale, 0.5 * scale)
    for r in (parallel_cut(E, S), deller_update(E, S), fuse(E, [S], method="sequential")):
        assert r.status is FusionStatus.REDUCED
        F = r.require_ellipsoid()
        assert np.isfinite(F.shape).all() and np.isfinite(F.center).all()
        Ellipsoid(F.center, F.shape)


def test_centre_beyond_float_resolution_is_sound() -> None:
    # centres 1e150 and 1e250 semi-axes out: float64 cannot place a fused centre within the
    # axes; the result is the prior (beyond 2⁵⁰⁰ after rescaling) or an ellipsoid padded by the
    # centre's rounding, never NaN, and it holds the true region's points
    for off, axis in ((1e200, 1e-50), (1e140, 1e-10), (1e3, 1e-13)):
        c = np.full(3, off)
        E = Ellipsoid(c, axis**2 * np.eye(3))
        r = parallel_cut(E, Strip([1.0, 0.0, 0.0], off, 2.0 * off))  # x₀ ≥ c₀: a half cut
        assert r.status in (FusionStatus.UNCHANGED, FusionStatus.REDUCED)
        F = r.require_ellipsoid()
        assert np.isfinite(F.shape).all() and np.isfinite(F.center).all()
        Ellipsoid(F.center, F.shape)
        pts = boundary_points(c, E.shape, np.array([1.0, 0.0, 0.0]), off, 2.0 * off,
                              np.random.default_rng(1), prec=400)  # |c|/axis up to 1e250
        assert max_form(F.center, F.shape, pts, prec=400) - 1 <= ORACLE_SLACK


def test_near_tangent_nd_is_a_ball_not_empty() -> None:
    # the unit ball cut 4e-13 below its top: the region is a tiny cap, never EMPTY
    E = Ellipsoid(np.zeros(3), np.eye(3))
    strips = [Strip.half_space([0.0, 0.0, -1.0], -(1.0 - 5e-13)),
              Strip.half_space([-1.0, 0.0, 0.0], -5e-7)]
    x = np.array([6e-7, 0.0, 1.0 - 4e-13])  # in all three sets
    assert all(float(s.normal @ x) <= s.hi for s in strips) and float(x @ x) <= 1.0
    for method in ("closed_form", "sequential", "deller"):
        r = fuse(E, strips, method=method)
        assert r.status is FusionStatus.TANGENT, method
        assert r.point is not None and r.radius is not None
        assert float(np.linalg.norm(x - r.point)) <= r.radius
        assert r.radius < 2e-6


# ------------------------------------------- the other outer bounds: Minkowski sums, MVEE
def _random_ellipsoid(rng: np.random.Generator, n: int, log_cond: float, off: float
                      ) -> Ellipsoid:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = 10.0 ** (-log_cond * rng.uniform(0.0, 1.0, n))
    lam[0] = 1.0
    d = rng.standard_normal(n)
    return Ellipsoid(off * math.sqrt(float(lam.min())) * d / np.linalg.norm(d),
                     0.5 * (Q @ np.diag(lam) @ Q.T + (Q @ np.diag(lam) @ Q.T).T))


@pytest.mark.parametrize("n", [2, 3])
def test_minkowski_sums_contain_the_true_sum(n: int) -> None:
    # points on the TRUE boundary of E₁ ⊕ E₂ (⊕ E₃), summed support points in 60+ digits, must
    # lie in the stored bound; centres up to 1e6 thinnest semi-axes out, conditions up to 1e6
    from exact_region_nd import minkowski_boundary_points

    from setfusion.fusion.minkowski import minkowski_sum, minkowski_sum_many

    rng = np.random.default_rng(40 + n)
    checked = 0
    for k in range(16):
        Es = [_random_ellipsoid(rng, n, rng.uniform(0, 6), 10.0 ** rng.uniform(0, 6))
              for _ in range(2 + k % 2)]
        for crit in ("volume", "trace"):
            F = minkowski_sum(Es[0], Es[1], criterion=crit) if len(Es) == 2 else \
                minkowski_sum_many(Es, crit)
            pts = minkowski_boundary_points([(E.center, E.shape) for E in Es], rng, prec=90)
            assert max_form(F.center, F.shape, pts, prec=90) - 1 <= ORACLE_SLACK
            checked += len(pts)
    assert checked == 16 * 2 * 24  # every case was checked


def test_khachiyan_mvee_holds_every_point_exactly() -> None:
    # the enclosing ellipsoid of a point cloud (offset, elongated) holds every given point for
    # the stored doubles, evaluated exactly (60+ digits)
    from setfusion.fusion.mvee import khachiyan_mvee

    rng = np.random.default_rng(9)
    for k in range(12):
        n = 2 + k % 2
        pts = rng.standard_normal((8 + k, n)) * 10.0 ** rng.uniform(-3, 1, n) + \
            10.0 ** rng.uniform(0, 5) * rng.standard_normal(n)
        E = khachiyan_mvee(pts, tol=1e-3).ellipsoid
        dec = [[Decimal(float(v)) for v in p] for p in pts]
        assert max_form(E.center, E.shape, dec, prec=90) - 1 <= ORACLE_SLACK
