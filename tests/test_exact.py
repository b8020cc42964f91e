"""Exact 2-D fusion (minimum-area ellipse of ellipse ∩ strips) and the point-set MVEE."""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np
import pytest
from shapely.geometry import Polygon

from setfusion import Ellipsoid, FusionStatus, SolverError, Strip, parallel_cut
from setfusion.fusion import conic as conic_mod
from setfusion.fusion.closed_form import sequential_cuts
from setfusion.fusion.exact import (
    _critical_angles,
    _trig_coefficients,
    exact_fusion,
    half_planes,
    region_boundary,
    separation,
)
from setfusion.fusion.mvee import dual_volume_bound, khachiyan_mvee, mvee
from setfusion.fusion.reference import random_cases, reference_problems
from setfusion.fusion.sdp import normalize, sdp_fusion

# ------------------------------------------------------------------ independent polygon oracle


def _region_polygon(E: Ellipsoid, strips: tuple[Strip, ...], k: int, outer: bool) -> Polygon:
    """Shapely polygon of E ∩ strips from a k-gon inscribed in E (or circumscribed: outer)."""
    t = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    L = np.linalg.cholesky(E.shape)
    scale = 1.0 / math.cos(math.pi / k) if outer else 1.0  # the circumscribed k-gon
    pts = E.center + scale * (L @ np.stack([np.cos(t), np.sin(t)])).T
    poly = Polygon(pts)
    R = 10.0 * (np.abs(E.center).max() + math.sqrt(np.linalg.eigvalsh(E.shape).max()) + 1)
    for s in strips:
        a = s.normal / np.linalg.norm(s.normal)
        d = np.array([-a[1], a[0]])
        lo = max(s.lo / np.linalg.norm(s.normal), -R)
        hi = min(s.hi / np.linalg.norm(s.normal), R)
        box = Polygon([a * lo - d * R, a * hi - d * R, a * hi + d * R, a * lo + d * R])
        poly = poly.intersection(box)
    return poly


def test_exact_reference_values() -> None:
    for p in reference_problems():
        r = exact_fusion(p.ellipsoid, p.strips)
        assert r.status is p.expected_status, p.name
        if p.expected_area is not None:
            # reference areas are given to 8 significant digits
            assert r.volume == pytest.approx(p.expected_area, rel=2e-8), p.name
        if r.status is FusionStatus.REDUCED:
            cert = r.certificate
            assert cert is not None
            assert cert.max_violation <= 1e-7
            assert cert.volume_lower <= p.expected_area * (1 + 1e-8) <= cert.volume_upper * (
                1 + 2e-8)


def test_exact_equals_closed_form_for_one_strip() -> None:
    for case in random_cases(21, 12, [1]):
        pc = parallel_cut(case.ellipsoid, case.strips[0])
        r = exact_fusion(case.ellipsoid, case.strips)
        assert r.status is pc.status
        if pc.status is FusionStatus.REDUCED:
            assert r.volume == pytest.approx(pc.volume, rel=1e-6)
            assert r.certificate.volume_lower <= pc.volume * (1 + 1e-9)
            assert r.certificate.volume_upper >= pc.volume * (1 - 1e-9)


def test_exact_not_above_sdp_or_sequential() -> None:
    # exact ≤ SDP and exact ≤ sequential, up to its certificate (volume_lower ≤ optimum)
    for case in random_cases(22, 6, [2, 3, 4]):
        r = exact_fusion(case.ellipsoid, case.strips)
        assert r.status is FusionStatus.REDUCED
        cert = r.certificate
        assert cert.relative_gap <= 1e-6
        sd = sdp_fusion(case.ellipsoid, case.strips)
        seq = sequential_cuts(case.ellipsoid, case.strips)
        assert cert.volume_lower <= sd.volume * (1 + 1e-9), case.name
        assert cert.volume_lower <= seq.volume * (1 + 1e-9), case.name


def test_exact_bracketed_by_dense_polygons() -> None:
    # Oracle: MVEE of the inscribed (resp. circumscribed) 2000-gon of the ellipse clipped by
    # the strips with shapely. The inscribed polygon lies in the region, so its MVEE is ≤ the
    # optimum; the circumscribed one contains the region, so its MVEE is ≥ the optimum.
    for case in random_cases(23, 2, [2, 3]):
        r = exact_fusion(case.ellipsoid, case.strips)
        inner = _region_polygon(case.ellipsoid, case.strips, 2000, outer=False)
        outer = _region_polygon(case.ellipsoid, case.strips, 2000, outer=True)
        v_in = mvee(np.asarray(inner.exterior.coords)[:-1]).volume_lower  # ≤ MVEE(inner)
        v_out = mvee(np.asarray(outer.exterior.coords)[:-1]).ellipsoid.volume  # ≈ MVEE(outer)
        assert r.certificate.volume_upper >= v_in * (1 - 1e-9), case.name
        assert r.certificate.volume_lower <= v_out * (1 + 1e-7), case.name
        assert v_out / v_in - 1 < 1e-5  # the bracket is tight, so the checks above have teeth


def test_exact_contains_sampled_region() -> None:
    rng = np.random.default_rng(9)
    for case in random_cases(24, 3, [2, 4]):
        r = exact_fusion(case.ellipsoid, case.strips)
        X = case.ellipsoid.sample(rng, 4000)
        keep = np.ones(len(X), bool)
        for s in case.strips:
            keep &= s.contains(X, tol=0.0)
        assert np.all(r.ellipsoid.quad_form(X[keep]) <= 1.0 + 1e-12)


def test_region_boundary_area_matches_shapely() -> None:
    for case in random_cases(25, 4, [1, 3]):
        norm = normalize(case.ellipsoid, case.strips)
        lo, hi = norm.clipped()
        N, beta = half_planes(norm.normals, lo, hi)
        bnd = region_boundary(N, beta)
        assert bnd.kind == "region"
        P = case.ellipsoid.center + bnd.polygon(20000) @ norm.chol.T  # x = c + Lz
        x, y = P[:, 0], P[:, 1]
        area = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))
        ref = _region_polygon(case.ellipsoid, case.strips, 20000, outer=False).area
        assert area == pytest.approx(ref, rel=1e-6)


def test_region_boundary_pieces_of_simple_regions() -> None:
    e1, e2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    # square [−0.5, 0.5]² inside the unit disk: 4 segments, no arcs, 4 vertices
    N, b = half_planes(np.array([e1, e2]), np.array([-0.5, -0.5]), np.array([0.5, 0.5]))
    bnd = region_boundary(N, b)
    assert bnd.arcs.shape[0] == 0 and bnd.segments.shape[0] == 4
    assert np.allclose(np.sort(np.abs(bnd.vertices), axis=0), 0.5)
    # half-plane y ≤ 0.25: one chord and one arc
    N, b = half_planes(np.array([e2]), np.array([-1.0]), np.array([0.25]))
    bnd = region_boundary(N, b)
    assert bnd.arcs.shape[0] == 1 and bnd.segments.shape[0] == 1
    a0, a1 = bnd.arcs[0]
    assert a1 - a0 == pytest.approx(2 * math.pi - 2 * math.acos(0.25))
    # two strips that miss each other inside the disk
    N, b = half_planes(np.array([e1, e1]), np.array([0.5, -0.9]), np.array([0.9, -0.5]))
    assert region_boundary(N, b).kind == "empty"


def test_separation_is_exact_against_dense_sampling() -> None:
    rng = np.random.default_rng(4)
    for _ in range(10):
        U = rng.standard_normal((3, 2))
        U /= np.linalg.norm(U, axis=1, keepdims=True)
        lo = rng.uniform(-1.0, -0.1, 3)
        hi = rng.uniform(0.1, 1.0, 3)
        bnd = region_boundary(*half_planes(U, lo, hi))
        A = rng.standard_normal((2, 2))
        shape = A @ A.T + 0.1 * np.eye(2)
        c = rng.uniform(-0.3, 0.3, 2)
        fmax, _, _ = separation(bnd, c, shape)
        Q = np.linalg.inv(shape)
        dense = [bnd.vertices]
        for a0, a1 in bnd.arcs:
            phi = np.linspace(a0, a1, 200001)
            dense.append(np.column_stack([np.cos(phi), np.sin(phi)]))
        D = np.concatenate(dense) - c
        f_dense = float(np.max(np.einsum("ij,jk,ik->i", D, Q, D)))
        assert fmax >= f_dense - 1e-12
        assert fmax <= f_dense + 1e-6 * abs(f_dense)


def test_critical_angles_are_stationary() -> None:
    rng = np.random.default_rng(8)
    for _ in range(20):
        A = rng.standard_normal((2, 2))
        Q = A @ A.T + 0.05 * np.eye(2)
        a, b, c, d, _e = _trig_coefficients(rng.standard_normal(2), Q)
        phi = _critical_angles(a, b, c, d)
        polished = phi[phi.size // 2:]
        d1 = (-2 * a * np.sin(2 * polished) + 2 * b * np.cos(2 * polished)
              - c * np.sin(polished) + d * np.cos(polished))
        # every true critical point is found: compare with a sign-change scan of f′
        grid = np.linspace(-np.pi, np.pi, 100001)
        g = (-2 * a * np.sin(2 * grid) + 2 * b * np.cos(2 * grid)
             - c * np.sin(grid) + d * np.cos(grid))
        roots = grid[:-1][np.sign(g[:-1]) != np.sign(g[1:])]
        for r in roots:
            dist = np.abs(np.angle(np.exp(1j * (polished - r))))
            assert dist.min() < 1e-4
        scale = abs(a) + abs(b) + abs(c) + abs(d)
        on_circle = np.abs(d1) <= 1e-9 * scale
        assert on_circle.sum() >= len(roots)


def test_exact_statuses_and_validation() -> None:
    D = Ellipsoid([0.0, 0.0], np.eye(2))
    assert exact_fusion(D, []).status is FusionStatus.UNCHANGED
    assert exact_fusion(D, [Strip([1.0, 0.0], -3.0, 3.0)]).ellipsoid is D
    assert exact_fusion(D, [Strip([1.0, 0.0], 1.5, 2.0)]).status is FusionStatus.EMPTY
    t = exact_fusion(D, [Strip([1.0, 0.0], 1.0, math.inf)])
    assert t.status is FusionStatus.TANGENT and np.allclose(t.point, [1.0, 0.0])
    with pytest.raises(ValueError, match="ellipsoid"):
        exact_fusion(Ellipsoid(np.zeros(3), np.eye(3)), [Strip([1.0, 0, 0], -0.5, 0.5)])
    with pytest.raises(ValueError, match="tol"):
        exact_fusion(D, [Strip([1.0, 0.0], -0.5, 0.5)], tol=0.0)


def test_exact_zero_area_region_returns_a_sound_bound() -> None:
    D = Ellipsoid([0.0, 0.0], np.eye(2))
    ss = [Strip([1.0, 0.0], 0.0, math.inf), Strip([1.0, 0.0], -math.inf, 0.0)]  # the chord x = 0
    r = exact_fusion(D, ss)
    assert r.status is FusionStatus.REDUCED and "empty interior" in r.message
    seg = np.column_stack([np.zeros(101), np.linspace(-1.0, 1.0, 101)])
    assert np.all(r.ellipsoid.contains(seg))


def test_exact_mvee_solver_failure_is_solver_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*args: object, **kwargs: object) -> None:
        raise cp.error.SolverError("simulated failure")

    monkeypatch.setattr(conic_mod, "_clarabel_solve", boom)
    with pytest.raises(SolverError) as info:
        exact_fusion(Ellipsoid([0.0, 0.0], np.eye(2)), [Strip([0.0, 1.0], -0.3, 0.3)])
    assert isinstance(info.value.__cause__, cp.error.SolverError)


# ----------------------------------------------------------------------------------- MVEE
def test_mvee_logdet_and_khachiyan_agree() -> None:
    rng = np.random.default_rng(1)
    for K, n in [(6, 2), (40, 2), (25, 3)]:
        P = rng.standard_normal((K, n)) @ rng.standard_normal((n, n)) + 2.0
        a = mvee(P)
        b = khachiyan_mvee(P)
        assert a.ellipsoid.volume == pytest.approx(b.ellipsoid.volume, rel=1e-6)
        assert np.all(b.ellipsoid.quad_form(P) <= 1 + 1e-9)  # khachiyan's result contains all
        assert np.all(a.ellipsoid.quad_form(P) <= 1 + 1e-7)  # logdet: to solver tolerance
        for r in (a, b):
            assert r.volume_lower <= min(a.ellipsoid.volume, b.ellipsoid.volume) * (1 + 1e-9)
            assert r.volume_lower >= r.ellipsoid.volume * (1 - 1e-6)


def test_mvee_of_square_is_circumscribed_circle() -> None:
    sq = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    for r in (mvee(sq), khachiyan_mvee(sq)):
        assert r.ellipsoid.volume == pytest.approx(2 * math.pi, rel=1e-7)  # radius √2


def test_dual_bound_is_weak_duality() -> None:
    rng = np.random.default_rng(2)
    P = rng.standard_normal((30, 2))
    opt = khachiyan_mvee(P, tol=1e-11).ellipsoid.volume
    for _ in range(50):
        u = rng.random(30) ** 3
        assert dual_volume_bound(P, u) <= opt * (1 + 1e-9)


def test_mvee_direct_duals_match_cvxpy_duals() -> None:
    # the dual read-out of the compiled path (row offsets in Clarabel's z) against cvxpy's own
    # constraint.dual_value on the same (padded, whitened) problem
    rng = np.random.default_rng(6)
    P = rng.standard_normal((8, 2))
    r = mvee(P)
    mu = P.mean(axis=0)
    W = np.linalg.cholesky(np.cov((P - mu).T, bias=True))
    Pw = np.linalg.solve(W, (P - mu).T)
    A = cp.Variable((2, 2), PSD=True)
    b = cp.Variable(2)
    soc = cp.SOC(np.ones(8), A @ Pw + cp.reshape(b, (2, 1), order="F"), axis=0)
    cp.Problem(cp.Maximize(cp.log_det(A)), [soc]).solve(solver=cp.CLARABEL)
    lam = np.asarray(soc.dual_value[0]).ravel()
    assert np.allclose(r.weights, lam / lam.sum(), atol=1e-5)
