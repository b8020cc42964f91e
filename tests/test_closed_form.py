"""Closed-form parallel cut, sequential cuts and their batches, against independent oracles.

Oracles: published reference values ([Tod82], docs/theory.md "References"), the classic
deep-cut formula, the support function (emptiness), samples of the true intersection
(soundness), a brute-force search over the S-procedure family (minimality), a 60-digit
``decimal`` evaluation (thin-strip accuracy) and ``parallel_cut`` itself for the batches.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
import scipy.optimize
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from setfusion import Ellipsoid, Interval, ShapeError, Strip, ValidationError
from setfusion.fusion import batch as kernels
from setfusion.fusion.closed_form import (
    STATUS_EMPTY,
    STATUS_REDUCED,
    STATUS_TANGENT,
    STATUS_UNCHANGED,
    parallel_cut,
    parallel_cut_batch,
    sequential_cuts,
    sequential_cuts_batch,
    status_from_code,
)
from setfusion.fusion.result import FusionStatus
from setfusion.tolerances import CUT_TOL, SHAPE_PAD_RTOL
from setfusion.validation import check_spd

R, U, T, X = FusionStatus.REDUCED, FusionStatus.UNCHANGED, FusionStatus.TANGENT, FusionStatus.EMPTY


# --------------------------------------------------------------------------------- helpers
def random_spd(rng: np.random.Generator, n: int, cond: float = 30.0) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.exp(rng.uniform(0.0, math.log(cond), n)) * rng.uniform(0.2, 5.0)
    return Q @ np.diag(lam) @ Q.T


def random_ellipsoid(rng: np.random.Generator, n: int, cond: float = 30.0) -> Ellipsoid:
    return Ellipsoid(rng.uniform(-3.0, 3.0, n), random_spd(rng, n, cond))


def strip_at(E: Ellipsoid, a: np.ndarray, alpha_lo: float, alpha_hi: float) -> Strip:
    """The strip whose edges are at normalized offsets α∓ (units of E's half-width along a)."""
    tau = E.halfwidth(a)
    ac = float(a @ E.center)
    return Strip(a, ac + tau * alpha_lo, ac + tau * alpha_hi)


def intersection_points(rng: np.random.Generator, E: Ellipsoid, strips: list[Strip],
                        m: int = 3000) -> np.ndarray:
    """Points of E ∩ strips: interior and boundary samples of E that satisfy every strip, plus
    points moved onto each strip edge that are still in E (the region's flat faces)."""
    pts = [E.sample(rng, m), E.sample(rng, m // 2, boundary=True)]
    for S in strips:
        base = E.sample(rng, m // 2)
        for edge in (S.lo, S.hi):
            if math.isfinite(edge):
                moved = base + np.outer(edge - base @ S.normal, S.normal) / (S.normal @ S.normal)
                pts.append(moved[E.contains(moved, tol=0.0)])
    P = np.vstack(pts)
    keep = np.ones(len(P), dtype=bool)
    for S in strips:
        keep &= S.contains(P, tol=0.0)
    return P[keep]


def family_volume(E: Ellipsoid, a: np.ndarray, lo: float, hi: float,
                  lam: np.ndarray) -> np.ndarray:
    """Volumes of the S-procedure members {(x−c)ᵀP⁻¹(x−c) − 1 + λ(aᵀx−lo')(aᵀx−hi')/τ² ≤ 0}.

    ``lo', hi'`` is the strip clipped to E; ``lam`` (G,) values of λ ≥ 0. Every member contains
    E ∩ strip (both quadratics are ≤ 0 there) and is an ellipsoid (its Hessian is ≻ 0).
    """
    n = E.n
    lam = np.atleast_1d(np.asarray(lam, dtype=float))
    tau = E.halfwidth(a)
    ac = float(a @ E.center)
    l_, u_ = max(lo - ac, -tau), min(hi - ac, tau)  # clipped, in y = x − c coordinates
    k = lam / (tau * tau)
    F = E.information[None] + k[:, None, None] * np.outer(a, a)[None]  # quadratic part
    g = -(k * 0.5 * (l_ + u_))[:, None] * a[None]  # linear part (q = yᵀFy + 2gᵀy + h)
    h = -1.0 + k * l_ * u_
    r = np.einsum("gi,gi->g", g, np.linalg.solve(F, g[:, :, None])[:, :, 0]) - h
    unit = math.pi ** (n / 2) / math.gamma(n / 2 + 1)
    return unit * r ** (n / 2) / np.sqrt(np.linalg.det(F))  # q = (y − y₀)ᵀF(y − y₀) − r


def family_minimum(E: Ellipsoid, a: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """(minimum over a λ grid, refined minimum) of :func:`family_volume`."""
    grid = np.concatenate([[0.0], np.logspace(-6, 6, 1201)])
    vals = family_volume(E, a, lo, hi, grid)
    k = int(np.argmin(vals))
    v_grid = float(vals[k])
    if k == 0:
        lo_t, hi_t = -30.0, math.log(grid[1])
    else:
        lo_t = math.log(grid[max(k - 1, 1)])
        hi_t = math.log(grid[min(k + 1, len(grid) - 1)])
    res = scipy.optimize.minimize_scalar(
        lambda t: float(family_volume(E, a, lo, hi, np.array([math.exp(t)]))[0]),
        bounds=(lo_t, hi_t), method="bounded", options={"xatol": 1e-12})
    return v_grid, min(v_grid, float(res.fun))


def decimal_cut(c: np.ndarray, P: np.ndarray, a: np.ndarray, lo: float, hi: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """The parallel cut (plain formulas) in 60-digit decimal arithmetic (no padding)."""
    n = len(c)
    with localcontext() as ctx:
        ctx.prec = 60
        D = Decimal
        cD = [D(float(x)) for x in c]
        PD = [[D(float(P[i, j])) for j in range(n)] for i in range(n)]
        aD = [D(float(x)) for x in a]
        Pa = [sum(PD[i][j] * aD[j] for j in range(n)) for i in range(n)]
        tau = sum(aD[i] * Pa[i] for i in range(n)).sqrt()
        ac = sum(aD[i] * cD[i] for i in range(n))
        al = max((D(lo) - ac) / tau, D(-1))
        ah = min((D(hi) - ac) / tau, D(1))
        u = [x / tau for x in Pa]
        m = (al + ah) / 2
        p = al * ah
        eta = 1 + n * p
        h = (1 + p) / 2 + n * m * m
        sd = (h * h - (n + 1) * eta * m * m).sqrt()
        sigma = eta / (h + sd)
        delta = 1 - sigma * m * m + (sd - h + eta) / (n - 1)
        cn = [cD[i] + sigma * m * u[i] for i in range(n)]
        Pn = [[delta * (PD[i][j] - sigma * u[i] * u[j]) for j in range(n)] for i in range(n)]
    return np.array([float(x) for x in cn]), np.array([[float(x) for x in row] for row in Pn])


def center_pad_bound(c: np.ndarray, P_prior: np.ndarray, P: np.ndarray) -> float:
    """Relative size of the 2-D kernel's centre padding, ``2·√2·9u(‖c⁺‖ + ‖u‖)/thinnest axis``.

    The stored centre is off by at most ``u‖c⁺‖ + 8u|σm|‖u‖`` (docs/rounding.md), so the shape
    is scaled by ``(1 + s)²`` with ``s`` that over a lower bound of the thinnest semi-axis (at
    worst ``1/√2`` of it, when the padding ``β`` sets it); ``‖u‖ ≤ √λ_max(P)``.
    """
    thin = math.sqrt(float(np.linalg.eigvalsh(P)[0]))
    fat = math.sqrt(float(np.linalg.eigvalsh(P_prior)[-1]))
    return 26.0 * 2.0**-53 * (float(np.linalg.norm(c)) + fat) / thin


def rel(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.linalg.norm(A - B) / max(np.linalg.norm(B), 1e-300))


# ------------------------------------------------------------------------ reference values
def test_unit_disk_cut_at_quarter_reference_area() -> None:
    # ([Tod82]; docs/theory.md, "Reference problems with known answers"):
    # unit disk ∩ {y ≤ 0.25} → minimum area 0.93169499·π
    r = parallel_cut(Ellipsoid.ball([0.0, 0.0], 1.0), Strip.half_space([0.0, 1.0], 0.25))
    assert r.status is R and r.method == "closed_form"
    assert r.volume / math.pi == pytest.approx(0.93169499, abs=5e-9)
    assert r.volume < math.pi  # NOT the disk itself (one toolbox's test expects that: wrong)
    np.testing.assert_allclose(r.require_ellipsoid().center, [0.0, -1.0 / 6.0], atol=1e-12)


def test_symmetric_strip_half_width_half_ratio() -> None:
    # symmetric strip of normalized half-width w: area ratio 2w√(1 − w²) in 2-D
    E = Ellipsoid.from_axes([1.0, 2.0], [3.0, 1.0], angle=0.4)
    a = np.array([0.3, -1.1])
    r = parallel_cut(E, strip_at(E, a, -0.5, 0.5))
    assert r.volume / E.area == pytest.approx(0.8660254, abs=5e-8)
    for w in (0.1, 0.3, 0.6, 0.7):
        r = parallel_cut(E, strip_at(E, a, -w, w))
        assert r.volume / E.area == pytest.approx(2 * w * math.sqrt(1 - w * w), rel=1e-10)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_no_reduction_past_one_over_sqrt_n(n: int) -> None:
    rng = np.random.default_rng(n)
    E = random_ellipsoid(rng, n)
    a = rng.standard_normal(n)
    w0 = 1.0 / math.sqrt(n)
    wide = parallel_cut(E, strip_at(E, a, -w0 * (1 + 1e-9), w0 * (1 + 1e-9)))
    assert wide.status is U and wide.ellipsoid is E
    narrow = parallel_cut(E, strip_at(E, a, -w0 * 0.999, w0 * 0.999))
    assert narrow.status is R and narrow.volume < E.volume
    # symmetric strip formulas: σ = (1 − n w²)/(1 − w²), δ = n(1 − w²)/(n − 1)
    w = 0.3
    r = parallel_cut(E, strip_at(E, a, -w, w), pad_rtol=0.0)
    sigma, delta = (1 - n * w * w) / (1 - w * w), n * (1 - w * w) / (n - 1)
    u = E.shape @ a / E.halfwidth(a)
    P_expected = delta * (E.shape - sigma * np.outer(u, u))
    assert rel(r.require_ellipsoid().shape, P_expected) < 1e-12
    np.testing.assert_allclose(r.require_ellipsoid().center, E.center, atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_half_space_matches_deep_cut_formula(n: int) -> None:
    rng = np.random.default_rng(20 + n)
    for _ in range(10):
        E = random_ellipsoid(rng, n)
        a = rng.standard_normal(n)
        depth = rng.uniform(-1.0 / n + 1e-3, 0.999)  # α = (aᵀc − hi)/τ
        tau = E.halfwidth(a)
        r = parallel_cut(E, Strip.half_space(a, float(a @ E.center) - depth * tau), pad_rtol=0.0)
        u = E.shape @ a / tau
        c_dc = E.center - (1 + n * depth) / (n + 1) * u
        P_dc = n * n * (1 - depth**2) / (n * n - 1) * (
            E.shape - 2 * (1 + n * depth) / ((n + 1) * (1 + depth)) * np.outer(u, u))
        assert r.status is R
        np.testing.assert_allclose(r.require_ellipsoid().center, c_dc, rtol=1e-10, atol=1e-10)
        assert rel(r.require_ellipsoid().shape, P_dc) < 1e-10
    # a one-sided cut shallower than 1/n does not reduce
    E = random_ellipsoid(rng, n)
    a = rng.standard_normal(n)
    shallow = Strip.half_space(a, float(a @ E.center) + (1.0 / n + 1e-6) * E.halfwidth(a))
    assert parallel_cut(E, shallow).status is U


def test_one_dimensional_is_interval_intersection() -> None:
    E = Ellipsoid([1.0], [[4.0]])  # [−1, 3]
    for a, lo, hi in [(2.0, -1.0, 2.0), (-1.0, -2.5, 0.5), (0.5, -10.0, 10.0), (1.0, 2.9, 7.0)]:
        r = parallel_cut(E, Strip([a], lo, hi))
        x_lo, x_hi = sorted((lo / a, hi / a))
        expected = Interval(-1.0, 3.0).intersect(Interval(x_lo, x_hi))
        assert expected is not None
        if expected == Interval(-1.0, 3.0):
            assert r.status is U
        else:
            F = r.require_ellipsoid()
            assert F.center[0] == pytest.approx(expected.center, abs=1e-12)
            assert math.sqrt(F.shape[0, 0]) == pytest.approx(expected.halfwidth, rel=1e-12)
    assert parallel_cut(E, Strip([1.0], 3.5, 4.0)).status is X


# ------------------------------------------------------------------ soundness and statuses
@settings(derandomize=True, deadline=None, max_examples=80)
@given(
    n=st.integers(2, 5),
    seed=st.integers(0, 2**32 - 1),
    alpha_lo=st.floats(-1.6, 1.3),
    width=st.floats(1e-3, 3.0),
    kind=st.sampled_from(["strip", "upper", "lower"]),
)
def test_soundness_and_status(n: int, seed: int, alpha_lo: float, width: float, kind: str) -> None:
    rng = np.random.default_rng(seed)
    E = random_ellipsoid(rng, n)
    a = rng.standard_normal(n) * rng.uniform(0.1, 10.0)
    tau, ac = E.halfwidth(a), float(a @ E.center)
    lo, hi = ac + tau * alpha_lo, ac + tau * (alpha_lo + width)
    if kind == "upper":
        lo = -math.inf
    elif kind == "lower":
        hi = math.inf
    S = Strip(a, lo, hi)
    r = parallel_cut(E, S)
    assert r.constraint_status == (r.status,)
    # emptiness decided independently by the support function in ±a
    s_max, s_min = E.support(a), -E.support(-a)
    margin = 1e-9 * (s_max - s_min)
    if lo > s_max + margin or hi < s_min - margin:
        assert r.status is X and r.ellipsoid is None
        return
    if lo < s_max - margin and hi > s_min + margin:
        assert r.status in (R, U)
    if lo <= s_min and hi >= s_max:  # the strip contains the ellipsoid
        assert r.status is U and r.ellipsoid is E
    if r.status is T:
        assert r.point is not None and E.quad_form(r.point) == pytest.approx(1.0, abs=1e-9)
        return
    pts = intersection_points(rng, E, [S])
    F = r.require_ellipsoid()
    assert F.contains(pts).all()
    assert F.volume <= E.volume * (1 + 1e-12)
    if r.status is R:
        assert F.volume < E.volume


def test_tangent_point_and_just_inside() -> None:
    rng = np.random.default_rng(5)
    E = random_ellipsoid(rng, 3)
    a = rng.standard_normal(3)
    top = E.support(a)
    r = parallel_cut(E, Strip(a, top, top + 1.0))
    assert r.status is T and r.ellipsoid is None and r.volume == 0.0
    assert r.point is not None
    assert E.quad_form(r.point) == pytest.approx(1.0, abs=1e-12)
    assert float(a @ r.point) == pytest.approx(top, rel=1e-12)
    r2 = parallel_cut(E, Strip(a, top - 1e-6 * E.halfwidth(a), top + 1.0))
    assert r2.status is R
    assert r2.require_ellipsoid().contains(r.point)
    r3 = parallel_cut(E, Strip(a, top + 1e-3, top + 1.0))
    assert r3.status is X and "misses" in r3.message
    # 2-D compiled path, both sides
    E2 = Ellipsoid.ball([1.0, 1.0], 2.0)
    r4 = parallel_cut(E2, Strip([0.0, 1.0], -5.0, -1.0))
    assert r4.status is T and r4.point is not None
    np.testing.assert_allclose(r4.point, [1.0, -1.0], atol=1e-12)
    assert parallel_cut(E2, Strip([0.0, 1.0], -5.0, -1.0 - 1e-9)).status is X


# ------------------------------------------------------------------------------ minimality
@settings(derandomize=True, deadline=None, max_examples=30)
@given(
    n=st.integers(2, 4),
    seed=st.integers(0, 2**32 - 1),
    alpha_lo=st.floats(-1.5, 0.9),
    width=st.floats(0.05, 2.5),
)
def test_minimal_over_s_procedure_family(n: int, seed: int, alpha_lo: float, width: float) -> None:
    alpha_hi = min(alpha_lo + width, 1.5)
    assume(alpha_hi > -0.95)  # keep a region with interior (tangent/empty are tested elsewhere)
    rng = np.random.default_rng(seed)
    E = random_ellipsoid(rng, n, cond=10.0)
    a = rng.standard_normal(n)
    S = strip_at(E, a, alpha_lo, alpha_hi)
    r = parallel_cut(E, S, pad_rtol=0.0)  # the exact closed form, without the padding
    v_grid, v_ref = family_minimum(E, a, S.lo, S.hi)
    v = r.volume
    assert v is not None
    assert v <= v_grid * (1 + 1e-9)  # no member of the family on the grid is smaller
    assert v >= v_ref * (1 - 1e-9)  # and it is the family's minimum (refined search)
    # the padded default differs by at most the documented first-order padding cost
    padded = parallel_cut(E, S).require_ellipsoid()
    Pp = padded.shape
    pad_cost = 0.5 * SHAPE_PAD_RTOL * np.trace(Pp) * np.trace(np.linalg.inv(Pp))
    assert v <= padded.volume <= v * (1 + 2 * pad_cost + 1e-12)


# ----------------------------------------------------------------------------- thin strips
@pytest.mark.parametrize("n", [2, 3])
def test_very_thin_strip_width_1e8(n: int) -> None:
    rng = np.random.default_rng(40 + n)
    for _ in range(5):
        E = random_ellipsoid(rng, n)
        a = rng.standard_normal(n)
        off = rng.uniform(-0.9, 0.9)
        S = strip_at(E, a, off, off + 2e-8)  # width 1e-8 of the ellipsoid's width along a
        r = parallel_cut(E, S)
        assert r.status is R
        F = r.require_ellipsoid()
        assert np.isfinite(F.shape).all() and np.isfinite(F.center).all()
        check_spd(F.shape, "fused shape")  # symmetric positive definite per the toolkit's rule
        Ellipsoid(F.center, F.shape)  # and a valid ellipsoid when rebuilt
        # points of the intersection: prior samples moved along a into the strip
        base = E.sample(rng, 4000)
        target = rng.uniform(S.lo, S.hi, len(base))
        moved = base + np.outer(target - base @ a, a) / (a @ a)
        pts = moved[E.contains(moved, tol=0.0) & S.contains(moved, tol=0.0)]
        assert len(pts) > 100
        assert F.contains(pts).all()
        # the result stays thin (up to the padding) and centred in the strip
        assert F.halfwidth(a) <= 1e-5 * E.halfwidth(a)
        assert abs(float(a @ F.center) - 0.5 * (S.lo + S.hi)) <= 1e-3 * (S.hi - S.lo)


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("width", [1e-2, 1e-4, 1e-6])
def test_thin_strip_accuracy_against_60_digit_arithmetic(n: int, width: float) -> None:
    # the plain information form δ·(P⁻¹ + σ/(1−σ)·aaᵀ/τ²)⁻¹ had ‖ΔP‖/‖P‖ ≈ 2e-4 at width 1e-6
    rng = np.random.default_rng(int(1e6 * width) + n)
    for _ in range(5):
        E = random_ellipsoid(rng, n)
        a = rng.standard_normal(n)
        off = rng.uniform(-0.9, 0.9 - width)
        S = strip_at(E, a, off, off + width)
        r = parallel_cut(E, S)
        c_ref, P_ref = decimal_cut(E.center, E.shape, a, S.lo, S.hi)
        F = r.require_ellipsoid()
        center_pad = center_pad_bound(c_ref, E.shape, P_ref)  # both kernels pad the centre
        assert rel(F.shape, P_ref) < 1e-12 + center_pad
        assert np.linalg.norm(F.center - c_ref) < 1e-12 * max(1.0, np.linalg.norm(c_ref))


# ---------------------------------------------------------------------------------- batches
def batch_cases(rng: np.random.Generator, B: int, n: int) -> tuple[list[Ellipsoid], list[Strip]]:
    """Random rows of every kind: reduced, unchanged, empty, tangent, thin, half-spaces."""
    Es, Ss = [], []
    kinds = ["normal", "unchanged", "empty", "tangent", "thin", "upper", "lower", "shallow"]
    for i in range(B):
        E = random_ellipsoid(rng, n)
        a = rng.standard_normal(n)
        tau, ac = E.halfwidth(a), float(a @ E.center)
        kind = kinds[i % len(kinds)]
        if kind == "normal":
            al = rng.uniform(-1.4, 0.9)
            S = Strip(a, ac + tau * al, ac + tau * (al + rng.uniform(0.05, 1.5)))
        elif kind == "unchanged":
            S = Strip(a, ac - tau * rng.uniform(1.0, 2.0), ac + tau * rng.uniform(1.0, 2.0))
        elif kind == "empty":
            S = Strip(a, ac + tau * rng.uniform(1.01, 2.0), ac + tau * 3.0)
        elif kind == "tangent":
            S = Strip(a, -math.inf, -E.support(-a)) if rng.random() < 0.5 else \
                Strip(a, E.support(a), E.support(a) + 1.0)
        elif kind == "thin":
            al = rng.uniform(-0.9, 0.9)
            S = Strip(a, ac + tau * al, ac + tau * (al + 10.0 ** rng.uniform(-9, -3)))
        elif kind == "upper":
            S = Strip.half_space(a, ac + tau * rng.uniform(-0.99, 0.6))
        elif kind == "lower":
            S = Strip(a, ac + tau * rng.uniform(-0.6, 0.99), math.inf)
        else:  # one-sided but shallow: unchanged
            S = Strip.half_space(a, ac + tau * rng.uniform(1.0 / n + 1e-3, 0.99))
        Es.append(E)
        Ss.append(S)
    return Es, Ss


def stack(Es: list[Ellipsoid], Ss: list[Strip]) -> tuple[np.ndarray, ...]:
    return (np.array([E.center for E in Es]), np.array([E.shape for E in Es]),
            np.array([S.normal for S in Ss]), np.array([S.lo for S in Ss]),
            np.array([S.hi for S in Ss]))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_parallel_cut_batch_agrees_row_by_row(n: int) -> None:
    rng = np.random.default_rng(60 + n)
    Es, Ss = batch_cases(rng, 240, n)
    res = parallel_cut_batch(*stack(Es, Ss))
    assert res.status.dtype == np.int8 and len(res) == 240
    seen = set()
    for i, (E, S) in enumerate(zip(Es, Ss, strict=True)):
        r = parallel_cut(E, S)
        assert res.fusion_status(i) is r.status
        seen.add(r.status)
        if r.status is R:
            F = r.require_ellipsoid()
            assert rel(res.centers[i], F.center) < 1e-12 or \
                np.linalg.norm(res.centers[i] - F.center) < 1e-12
            assert rel(res.shapes[i], F.shape) < 1e-12
        else:  # the prior's centre and shape
            np.testing.assert_array_equal(res.centers[i], E.center)
            np.testing.assert_allclose(res.shapes[i], E.shape, rtol=0, atol=0)
    assert seen == {R, U, T, X}
    counts = np.bincount(res.status, minlength=4)
    assert counts.sum() == 240 and counts[STATUS_EMPTY] >= 30 and counts[STATUS_TANGENT] >= 30


def test_single_2d_cut_equals_the_kernel_record_field_by_field() -> None:
    # parallel_cut (through the sequential state machine) against the 2-D kernel called on the
    # sets' floats read afresh: every field of its named record
    rng = np.random.default_rng(71)
    Es, Ss = batch_cases(rng, 160, 2)
    # tiny magnitudes (the kernel's rescaled path): τ = 2e-150, α∓ = ±0.5 (reduced)
    Es.append(Ellipsoid([1e-151, 0.0], [[4e-300, 0.0], [0.0, 1e-300]]))
    Ss.append(Strip([1.0, 0.0], 1e-151 - 1e-150, 1e-151 + 1e-150))
    seen = set()
    for E, S in zip(Es, Ss, strict=True):
        c, P, a = E.center, E.shape, S.normal
        ref = kernels.cut2(kernels.Ellipse2(c[0], c[1], P[0, 0], P[0, 1], P[1, 1]),
                           kernels.Strip2(a[0], a[1], S.lo, S.hi),
                           kernels.CutTols(CUT_TOL, SHAPE_PAD_RTOL))
        r = parallel_cut(E, S)
        seen.add(r.status)
        assert r.status is status_from_code(ref.status)
        assert r.method == "closed_form" and r.solve_time > 0.0 and r.certificate is None
        assert r.constraint_status == (r.status,) and r.rounding_pad is None
        if r.status is R:
            F = r.require_ellipsoid()
            e = ref.ellipse
            np.testing.assert_array_equal(F.center, [e.c0, e.c1])
            np.testing.assert_array_equal(F.shape, [[e.p00, e.p01], [e.p01, e.p11]])
            np.testing.assert_allclose(F.cholesky() @ F.cholesky().T, F.shape, rtol=1e-14)
            assert not any(arr.flags.writeable for arr in (F.center, F.shape, F.cholesky()))
            assert r.point is None and r.radius is None
            # the cut of the result, once as it is, once from a rebuilt copy
            again = parallel_cut(F, S)
            rebuilt = parallel_cut(Ellipsoid.from_factor(F.center, F.shape, F.cholesky()), S)
            assert again.status is rebuilt.status
            if again.status is R:
                G, H = again.require_ellipsoid(), rebuilt.require_ellipsoid()
                np.testing.assert_array_equal(G.shape, H.shape)
                np.testing.assert_array_equal(G.center, H.center)
        elif r.status is U:
            assert r.ellipsoid is E and r.point is None
            assert ref.ellipse == kernels.Ellipse2(c[0], c[1], P[0, 0], P[0, 1], P[1, 1])
        elif r.status is T:
            assert r.ellipsoid is None and r.radius == ref.radius > 0.0
            np.testing.assert_array_equal(r.point, [ref.t0, ref.t1])
            assert r.message == "strip 0 leaves a single (tangent) point"
        else:
            assert r.ellipsoid is None and r.point is None and r.radius is None
            assert f"{ref.alpha_lo:.6g}" in r.message and f"{ref.alpha_hi:.6g}" in r.message
    assert seen == {R, U, T, X}


def test_2d_kernel_matches_nd_kernel() -> None:
    # two separately written implementations of the same update: the compiled 2-D kernel and
    # the n-D kernel (a separate compiled loop, double-double) run on the same 2-D rows
    rng = np.random.default_rng(61)
    Es, Ss = batch_cases(rng, 800, 2)
    C, P, A, L, H = stack(Es, Ss)
    res = parallel_cut_batch(C, P, A, L, H)
    B = len(Es)
    out = kernels.new_sequence(B, 1, 2)
    kernels.sequence_rows(0, B, C, P, A.reshape(B, 1, 2), L.reshape(B, 1), H.reshape(B, 1),
                          np.ones((B, 1), np.bool_), kernels.CutTols(CUT_TOL, SHAPE_PAD_RTOL),
                          kernels.NDRule(kernels.OMEGA_MIN_VOLUME, True, False), out)
    st, cs, ps = out.status, out.centers, out.shapes
    np.testing.assert_array_equal(res.status, st)
    red = st == STATUS_REDUCED
    assert red.sum() > 300
    for i in np.flatnonzero(red):
        # the 2-D kernel also pads by its centre's rounding (the n-D one does not)
        assert rel(res.shapes[i], ps[i]) < 1e-12 + center_pad_bound(cs[i], P[i], ps[i])
        assert np.linalg.norm(res.centers[i] - cs[i]) <= 1e-12 * max(1.0, np.linalg.norm(cs[i]))


def test_batch_parallel_kernel_equals_serial() -> None:
    rng = np.random.default_rng(77)
    Es, Ss = batch_cases(rng, 4096 + 77, 2)  # a last, partial block of the kernel
    args = stack(Es, Ss)
    a = parallel_cut_batch(*args, parallel=True)
    b = parallel_cut_batch(*args, parallel=False)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.centers, b.centers)
    np.testing.assert_array_equal(a.shapes, b.shapes)


def test_batch_rows_equal_single_calls_bit_for_bit_with_rescaled_rows_and_threads() -> None:
    # rows of extreme magnitude (redone through the rescaling path after the vectorized loop)
    # scattered through a threaded batch: every row equals parallel_cut bit for bit
    rng = np.random.default_rng(78)
    Es, Ss = batch_cases(rng, 3000, 2)
    scaled = rng.choice(3000, 40, replace=False)
    for i in scaled:
        k = 2.0 ** int(rng.choice([-500, -450, 450, 500]))  # P·k², c·k, bounds·k: same geometry
        E, S = Es[i], Ss[i]
        Es[i] = Ellipsoid(E.center * k, E.shape * k * k)
        Ss[i] = Strip(S.normal, S.lo * k, S.hi * k)
    res = parallel_cut_batch(*stack(Es, Ss), parallel=True)
    assert np.sum(res.status[scaled] == STATUS_REDUCED) >= 10  # the rescaled path is exercised
    for i, (E, S) in enumerate(zip(Es, Ss, strict=True)):
        r = parallel_cut(E, S)
        assert res.fusion_status(i) is r.status, i
        if r.status is R:
            F = r.require_ellipsoid()
            np.testing.assert_array_equal(res.centers[i], F.center)
            np.testing.assert_array_equal(res.shapes[i], F.shape)


def test_batch_validation_names_a_bad_row_past_the_first_thread_chunk() -> None:
    rng = np.random.default_rng(79)
    C, P, A, L, H = stack(*batch_cases(rng, 5000, 2))
    P[4321] = np.array([[1.0, 2.0], [2.0, 1.0]])  # indefinite, in the second thread's rows
    with pytest.raises(ValidationError, match=r"shapes\[4321\]: expected a positive-definite"):
        parallel_cut_batch(C, P, A, L, H, parallel=True)
    P[4321] = np.eye(2)
    L[2999], H[2999] = 1.0, 1.0
    with pytest.raises(ValidationError, match=r"lo\[2999\], hi\[2999\]: expected lo < hi"):
        parallel_cut_batch(C, P, A, L, H, parallel=True)


@pytest.mark.parametrize("scale", [1e-200, 1e-3, 1.0, 1e150])
def test_batch_positive_definiteness_rule_is_the_eigenvalue_ratio(scale: float) -> None:
    # the batches' validation against the rule it stands for, λ_min > PD_RTOL·λ_max, on
    # matrices built from their eigenvalues (ratios a factor 4 either side of the tolerance,
    # and indefinite or negative ones), at any magnitude
    from setfusion.tolerances import PD_RTOL

    rng = np.random.default_rng(80)
    for q in (PD_RTOL / 4, PD_RTOL * 4, 1e-3, 0.5, 1.0, 0.0, -1e-3, -0.5, -1.0, -4.0):
        for _ in range(10):
            t = rng.uniform(0.0, math.pi)
            R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
            M = scale * (R @ np.diag([1.0, q]) @ R.T)
            M = 0.5 * (M + M.T)
            args = (np.zeros((1, 2)), M[None], np.ones((1, 2)), [-1.0], [1.0])
            if q > PD_RTOL:
                assert len(parallel_cut_batch(*args)) == 1, (q, scale)
            else:
                with pytest.raises(ValidationError, match=r"shapes\[0\]: expected a positive"):
                    parallel_cut_batch(*args)


def test_status_codes() -> None:
    assert [status_from_code(k) for k in (STATUS_REDUCED, STATUS_UNCHANGED, STATUS_TANGENT,
                                          STATUS_EMPTY)] == [R, U, T, X]
    with pytest.raises(ValidationError, match="code: expected one of 0, 1, 2, 3, found 7"):
        status_from_code(7)


def test_batch_validation_messages() -> None:
    rng = np.random.default_rng(1)
    Es, Ss = batch_cases(rng, 8, 2)
    C, P, A, L, H = stack(Es, Ss)
    bad = P.copy()
    bad[3, 0, 1] += 0.5
    with pytest.raises(ValidationError, match=r"shapes\[3\]: expected a symmetric matrix"):
        parallel_cut_batch(C, bad, A, L, H)
    bad = P.copy()
    bad[5] = [[1.0, 2.0], [2.0, 1.0]]
    with pytest.raises(ValidationError, match=r"shapes\[5\]: expected a positive-definite"):
        parallel_cut_batch(C, bad, A, L, H)
    bad = P.copy()
    bad[2, 1, 1] = math.nan
    with pytest.raises(ValidationError, match=r"shapes\[2\]: expected finite values"):
        parallel_cut_batch(C, bad, A, L, H)
    badc = C.copy()
    badc[4, 0] = math.inf
    with pytest.raises(ValidationError, match=r"centers\[4\]: expected finite values"):
        parallel_cut_batch(badc, P, A, L, H)
    bada = A.copy()
    bada[6] = 0.0
    with pytest.raises(ValidationError, match=r"normals\[6\]: expected a nonzero vector"):
        parallel_cut_batch(C, P, bada, L, H)
    badl = L.copy()
    badl[1] = H[1]
    with pytest.raises(ValidationError, match=r"lo\[1\], hi\[1\]: expected lo < hi"):
        parallel_cut_batch(C, P, A, badl, H)
    badl[1] = math.nan
    with pytest.raises(ValidationError, match=r"lo\[1\]: expected a number < \+inf \(not NaN\)"):
        parallel_cut_batch(C, P, A, badl, H)
    with pytest.raises(ShapeError, match=r"shapes: expected shape \(8, 2, 2\), found \(8, 3, 3\)"):
        parallel_cut_batch(C, np.zeros((8, 3, 3)), A, L, H)
    with pytest.raises(ShapeError, match=r"lo: expected shape \(8\), found \(7,\)"):
        parallel_cut_batch(C, P, A, L[:7], H)
    with pytest.raises(ValidationError, match=r"cut_tol: expected a number >= 0, found -1.0"):
        parallel_cut_batch(C, P, A, L, H, cut_tol=-1.0)
    with pytest.raises(ValidationError, match=r"pad_rtol: expected a finite number, found nan"):
        parallel_cut(Es[0], Ss[0], pad_rtol=math.nan)
    empty = parallel_cut_batch(C[:0], P[:0], A[:0], L[:0], H[:0])
    assert len(empty) == 0 and empty.centers.shape == (0, 2)
    # many rows: the kernel counts bad rows in its gather pass, then the locating pass names one
    Cb, Pb, Ab, Lb, Hb = (np.repeat(x, 500, axis=0) for x in (C, P, A, L, H))
    Pb[2500, 0, 0] = -1.0
    with pytest.raises(ValidationError, match=r"shapes\[2500\]: expected a positive-definite"):
        parallel_cut_batch(Cb, Pb, Ab, Lb, Hb)
    Pb[2500, 0, 0] = P[5, 0, 0]
    Hb[3999] = -math.inf
    with pytest.raises(ValidationError, match=r"hi\[3999\]: expected a number > -inf"):
        parallel_cut_batch(Cb, Pb, Ab, Lb, Hb)
    Hb[3999] = H[7]
    assert len(parallel_cut_batch(Cb, Pb, Ab, Lb, Hb)) == 4000
    # n-D validation path
    E3, S3 = batch_cases(rng, 4, 3)
    C3, P3, A3, L3, H3 = stack(E3, S3)
    P3[2] = -P3[2]
    with pytest.raises(ValidationError, match=r"shapes\[2\]: expected a positive-definite"):
        parallel_cut_batch(C3, P3, A3, L3, H3)


# --------------------------------------------------------------------------- several strips
@settings(derandomize=True, deadline=None, max_examples=40)
@given(n=st.integers(2, 3), seed=st.integers(0, 2**32 - 1), m=st.integers(1, 4))
def test_sequential_soundness(n: int, seed: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    E = random_ellipsoid(rng, n)
    strips = []
    for _ in range(m):
        a = rng.standard_normal(n)
        al = rng.uniform(-1.3, 0.8)
        strips.append(strip_at(E, a, al, al + rng.uniform(0.1, 1.5)))
    r = sequential_cuts(E, strips)
    assert r.method == "sequential" and len(r.constraint_status) == m
    pts = intersection_points(rng, E, strips)
    if len(pts):
        assert r.status in (R, U)  # never EMPTY (nor a point) when the region has interior
        assert r.require_ellipsoid().contains(pts).all()
    if r.status is X:
        k = r.constraint_status.index(X)
        assert f"strip {k}" in r.message
        assert all(s is X for s in r.constraint_status[k:])
    # the same ellipsoid as applying parallel_cut strip after strip
    cur: Ellipsoid | None = E
    for S in strips:
        if cur is None:
            break
        step = parallel_cut(cur, S)
        cur = step.ellipsoid
    if r.status in (R, U) and cur is not None:
        F = r.require_ellipsoid()
        assert rel(F.shape, cur.shape) < 1e-12


def test_sequential_empty_and_tangent_reporting() -> None:
    E = Ellipsoid.ball([0.0, 0.0], 1.0)
    s0 = Strip([1.0, 0.0], -0.2, 0.2)
    s1 = Strip([0.0, 1.0], -0.3, 0.3)
    s2 = Strip([1.0, 0.0], 0.5, 0.9)  # inside the prior but disjoint from s0
    r = sequential_cuts(E, [s0, s1, s2, s1])
    assert r.status is X and r.ellipsoid is None
    assert r.constraint_status == (R, R, X, X)
    assert "strip 2" in r.message
    # tangent, then a strip that contains the point, then one that excludes it
    t = Strip([0.0, 1.0], 1.0, 2.0)
    keep = Strip([1.0, 0.0], -0.5, 0.5)
    drop = Strip([1.0, 1.0], 1.5, 2.0)
    r = sequential_cuts(E, [Strip([1.0, 0.0], -2.0, 2.0), t, keep])
    assert r.status is T and r.constraint_status == (U, T, U)
    assert r.point is not None
    np.testing.assert_allclose(r.point, [0.0, 1.0], atol=1e-12)
    r = sequential_cuts(E, [t, keep, drop])
    assert r.status is X and r.constraint_status == (T, U, X)
    assert "strip 2" in r.message and "strip 0" in r.message
    r = sequential_cuts(E, [])
    assert r.status is U and r.ellipsoid is E and r.constraint_status == ()
    # the same in 3-D (numpy path)
    E3 = Ellipsoid.ball([0.0, 0.0, 0.0], 1.0)
    top = Strip([0.0, 0.0, 1.0], 1.0, 2.0)
    r = sequential_cuts(E3, [top, Strip([1.0, 0.0, 0.0], -0.1, 0.1)])
    assert r.status is T and r.constraint_status == (T, U) and r.point is not None
    np.testing.assert_allclose(r.point, [0.0, 0.0, 1.0], atol=1e-12)
    r = sequential_cuts(E3, [top, Strip([1.0, 0.0, 0.0], 0.1, 0.2)])
    assert r.status is X and r.constraint_status == (T, X)
    with pytest.raises(ShapeError, match=r"strips\[1\]: expected dimension 2, found 3"):
        sequential_cuts(E, [s0, Strip([1.0, 0.0, 0.0], 0.0, 1.0)])
    with pytest.raises(ValidationError, match=r"strips\[0\]: expected a Strip"):
        sequential_cuts(E, [E])  # type: ignore[list-item]


def test_sequential_cuts_batch_agrees_row_by_row() -> None:
    rng = np.random.default_rng(99)
    B, M = 300, 4
    C = np.empty((B, 2))
    P = np.empty((B, 2, 2))
    A = np.full((B, M, 2), math.nan)
    L = np.full((B, M), math.nan)
    H = np.full((B, M), math.nan)
    act = rng.random((B, M)) < 0.75
    expected = []
    for i in range(B):
        E = random_ellipsoid(rng, 2)
        C[i], P[i] = E.center, E.shape
        strips = []
        for j in range(M):
            if not act[i, j]:
                continue
            Es, Ss = batch_cases(rng, 1 + (i + j) % 8, 2)
            S0 = Ss[-1]
            # re-express the generated strip relative to this prior (same normalized offsets)
            a = S0.normal
            tauE, acE = Es[-1].halfwidth(a), float(a @ Es[-1].center)
            tau, ac = E.halfwidth(a), float(a @ E.center)
            lo = ac + tau * (S0.lo - acE) / tauE if math.isfinite(S0.lo) else -math.inf
            hi = ac + tau * (S0.hi - acE) / tauE if math.isfinite(S0.hi) else math.inf
            if not lo < hi:
                act[i, j] = False
                continue
            S = Strip(a, lo, hi)
            A[i, j], L[i, j], H[i, j] = a, lo, hi
            strips.append(S)
        expected.append((E, sequential_cuts(E, strips)))
    res = sequential_cuts_batch(C, P, A, L, H, act)
    seen = set()
    for i, (E, r) in enumerate(expected):
        assert res.fusion_status(i) is r.status
        seen.add(r.status)
        if r.status in (R, U):
            F = r.require_ellipsoid()
            assert np.linalg.norm(res.centers[i] - F.center) <= 1e-12 * max(
                1.0, np.linalg.norm(F.center))
            assert rel(res.shapes[i], F.shape) < 1e-12
        else:
            np.testing.assert_array_equal(res.centers[i], E.center)
    assert {R, X} <= seen
    par = sequential_cuts_batch(np.repeat(C, 10, 0), np.repeat(P, 10, 0), np.repeat(A, 10, 0),
                                np.repeat(L, 10, 0), np.repeat(H, 10, 0), np.repeat(act, 10, 0))
    np.testing.assert_array_equal(par.status, np.repeat(res.status, 10))
    np.testing.assert_array_equal(par.shapes, np.repeat(res.shapes, 10, 0))


def test_sequential_batch_validation() -> None:
    C = np.zeros((2, 2))
    P = np.tile(np.eye(2), (2, 1, 1))
    A = np.array([[[1.0, 0.0], [math.nan, 0.0]], [[0.0, 1.0], [1.0, 1.0]]])
    L = np.array([[-0.5, math.nan], [-0.5, 0.3]])
    H = np.array([[0.5, math.nan], [0.5, 0.2]])
    act = np.array([[True, False], [True, True]])
    with pytest.raises(ValidationError, match=r"lo\[1, 1\], hi\[1, 1\]: expected lo < hi"):
        sequential_cuts_batch(C, P, A, L, H, act)
    act[1, 1] = False
    res = sequential_cuts_batch(C, P, A, L, H, act)  # inactive NaN entries are never read
    assert res.status.tolist() == [STATUS_REDUCED, STATUS_REDUCED]
    act[0, 1] = True
    with pytest.raises(ValidationError, match=r"normals\[0, 1\]: expected finite values"):
        sequential_cuts_batch(C, P, A, L, H, act)
    with pytest.raises(ShapeError, match=r"active: expected shape \(2, 2\), found \(2,\)"):
        sequential_cuts_batch(C, P, A, L, H, np.array([True, False]))
    with pytest.raises(ValidationError, match=r"active: expected a boolean array"):
        sequential_cuts_batch(C, P, A, L, H, np.ones((2, 2)))
    with pytest.raises(ShapeError, match=r"centers: expected shape \(\?, 2\), found \(2, 3\)"):
        sequential_cuts_batch(np.zeros((2, 3)), P, A, L, H)


@pytest.mark.parametrize("n_e", [1, 2, 3])
@pytest.mark.parametrize("n_s", [1, 2, 3])
def test_parallel_cut_checks_the_dimensions_and_the_types(n_e: int, n_s: int) -> None:
    E = Ellipsoid(np.zeros(n_e), np.eye(n_e))
    S = Strip(np.eye(n_s)[0], -0.5, 0.5)
    if n_e == n_s:
        assert parallel_cut(E, S).status is R
    else:
        with pytest.raises(ShapeError, match=f"strip: expected dimension {n_e}, found {n_s}"):
            parallel_cut(E, S)
    # a strip whose coefficients have the length of a 2-D ellipsoid's (n + 2 = 5 when n = 3)
    # in the ellipsoid's place, and the two swapped: named type errors, never a result
    with pytest.raises(ValidationError, match="ellipsoid: expected Ellipsoid, found Strip"):
        parallel_cut(Strip(np.eye(n_s + 1)[0], -0.5, 0.5), S)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="ellipsoid: expected Ellipsoid, found Strip"):
        parallel_cut(S, E)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="strip: expected Strip, found Ellipsoid"):
        parallel_cut(E, E)  # type: ignore[arg-type]
