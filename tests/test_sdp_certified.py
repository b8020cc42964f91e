"""Certified statuses of the joint methods (SDP, exact) against a 60-digit oracle.

``EMPTY`` must be certain, a non-empty result must contain every true boundary point of the
region of the given doubles (vertices and arc points, ``tests/exact_region.py``), and the
solver's ``optimal_inaccurate`` is never taken on trust.
"""

from __future__ import annotations

import math
import os
from decimal import Decimal
from types import SimpleNamespace

import numpy as np
import pytest
from exact_region import ball_max_dist, max_form, region_boundary_points

from setfusion import Ellipsoid, FusionStatus, SolverError, Strip
from setfusion.fusion import conic as conic_mod
from setfusion.fusion.closed_form import sequential_cuts
from setfusion.fusion.conic import SolverStatus
from setfusion.fusion.exact import exact_fusion
from setfusion.fusion.rigorous import (
    exact_region,
    farkas_certifies_empty,
    s_procedure_certifies,
)
from setfusion.fusion.sdp import sdp_fusion

ORACLE_SLACK = Decimal("1e-25")  # the oracle's own accuracy (see tests/test_rigor.py)
N_CASES = int(os.environ.get("SETFUSION_CERT_CASES", "60"))


def _prior(rng: np.random.Generator, offset: float = 10.0) -> Ellipsoid:
    big = 10.0 ** rng.uniform(-1, 2)
    small = big / 10.0 ** rng.uniform(0, 2)
    t = rng.uniform(0, math.pi)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    P = R @ np.diag([big**2, small**2]) @ R.T
    return Ellipsoid(rng.uniform(-offset, offset, 2) * big, 0.5 * (P + P.T))


def _wedge(rng: np.random.Generator, E: Ellipsoid, r: float) -> list[Strip]:
    """Two half-planes whose wedge has its apex at ``c + r(b − c)`` (b on the boundary) and opens
    outwards along the normal at b: empty for r > 1, a tiny triangle for r < 1."""
    phi = rng.uniform(0, 2 * math.pi)
    L = np.linalg.cholesky(E.shape)
    b = E.center + L @ np.array([math.cos(phi), math.sin(phi)])
    q = E.center + r * (b - E.center)
    n = np.linalg.solve(E.shape, b - E.center)
    n /= np.linalg.norm(n)  # outward normal at b
    half = rng.uniform(0.2, 1.3)  # half-opening of the wedge (rad)
    out = []
    for sgn in (1.0, -1.0):
        ang = sgn * (math.pi / 2 - half)
        m = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]]) @ n
        out.append(Strip.half_space(-m, float(-m @ q)))  # mᵀ(x − q) ≥ 0
    return out


def _oracle_points(E: Ellipsoid, strips: list[Strip]) -> list:
    return region_boundary_points(E.center, E.shape, [(s.normal, s.lo, s.hi) for s in strips])


def _violates(res, pts: list) -> bool:  # noqa: ANN001 - a FusionResult
    if res.status is FusionStatus.EMPTY:
        return bool(pts)
    if not pts:
        return False
    if res.status is FusionStatus.TANGENT:
        return ball_max_dist(res.point, pts) / Decimal(res.radius) - 1 > ORACLE_SLACK
    return max_form(res.ellipsoid.center, res.ellipsoid.shape, pts) - 1 > ORACLE_SLACK


@pytest.mark.parametrize("method", ["sdp", "exact"])
def test_near_empty_wedges_are_empty_only_when_the_oracle_says_so(method: str) -> None:
    # apex at relative distance 1 ± 10^-k from the centre, k in [3, 15]: both sides of every
    # tolerance (EMPTY_RADIUS_TOL = 1e-9, CUT_TOL = 1e-12) and of float64 resolution
    rng = np.random.default_rng(20261216 + (method == "exact"))
    fuse = sdp_fusion if method == "sdp" else exact_fusion
    seen: dict[str, int] = {"empty": 0, "nonempty": 0, "points": 0, "solver_error": 0}
    bad = 0
    for _ in range(N_CASES):
        E = _prior(rng)
        r = 1.0 + rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-15, -3)
        strips = _wedge(rng, E, r)
        if rng.random() < 0.3:  # a third constraint through the region's neighbourhood
            a = rng.standard_normal(2)
            strips.append(Strip.half_space(a, float(a @ E.center) + 2.0 * math.sqrt(
                float(a @ E.shape @ a))))
        pts = _oracle_points(E, strips)
        try:
            res = fuse(E, strips)
        except SolverError:  # a fault: the estimator's fallback chain takes over (checked too)
            seen["solver_error"] += 1
            try:
                res = exact_fusion(E, strips)
            except SolverError:
                res = sequential_cuts(E, strips)
        bad += _violates(res, pts)
        seen["empty" if res.status is FusionStatus.EMPTY else "nonempty"] += 1
        seen["points"] += len(pts)
    print(f"{method}: {N_CASES} near-empty cases, {seen}, {bad} violations")
    assert bad == 0
    assert seen["empty"] >= N_CASES // 5 and seen["nonempty"] >= N_CASES // 5  # both sides
    assert seen["solver_error"] <= N_CASES // 5  # tiny regions (1e-8..1e-3 of the prior)


@pytest.mark.parametrize("method", ["sdp", "exact"])
def test_issue_example_is_tangent_and_holds_the_witness(method: str) -> None:
    E = Ellipsoid([0.0, 0.0], np.eye(2))
    strips = [Strip.half_space([0.0, -1.0], -(1.0 - 5e-13)),
              Strip.half_space([-1.0, 0.0], -5e-7)]
    res = (sdp_fusion if method == "sdp" else exact_fusion)(E, strips)
    assert res.status is FusionStatus.TANGENT
    pts = _oracle_points(E, strips)
    assert pts and not _violates(res, pts)
    assert float(np.linalg.norm(np.array([6e-7, 1.0 - 4e-13]) - res.point)) <= res.radius


@pytest.mark.parametrize("method", ["sdp", "exact"])
def test_joint_results_contain_the_true_region_with_a_small_pad(method: str) -> None:
    # ill-conditioned (axis ratio up to 100), offset (centre up to 1e5 thin axes) priors
    rng = np.random.default_rng(7)
    fuse = sdp_fusion if method == "sdp" else exact_fusion
    growth = []
    for _ in range(10):
        E = _prior(rng, offset=1e3)
        strips = []
        for _k in range(int(rng.integers(2, 4))):
            a = rng.standard_normal(2) * 10.0 ** rng.uniform(-2, 2)
            tau = math.sqrt(float(a @ E.shape @ a))
            ac = float(a @ E.center)
            lo, hi = np.sort(rng.uniform(-0.9, 0.9, 2))
            strips.append(Strip(a, ac + tau * lo, ac + tau * max(hi, lo + 0.05)))
        res = fuse(E, strips)
        pts = _oracle_points(E, strips)
        assert not _violates(res, pts)
        if res.status is FusionStatus.REDUCED:
            growth.append(float(max_form(res.ellipsoid.center, res.ellipsoid.shape, pts)))
            if method == "sdp":
                assert res.certificate.max_violation < 1e-6  # the certified inflation δ
    assert len(growth) >= 6 and max(growth) <= 1
    if method == "exact":  # the true optimum touches the region: the padding stays small
        assert min(growth) > 1 - 1e-6


def test_exact_checks_have_teeth() -> None:
    # a shrunk optimum (one strip: the S-procedure is exact, so the optimum touches the
    # region) violates by the oracle and is never certified, whatever the multipliers
    E = Ellipsoid([1.0, 2.0], np.array([[4.0, 1.0], [1.0, 2.0]]))
    s = Strip([1.0, -1.0], -2.0, 0.5)
    res = sdp_fusion(E, s)
    region = exact_region(E, [s])
    shrunk = (1.0 - 1e-7) * res.ellipsoid.shape
    assert max_form(res.ellipsoid.center, shrunk, _oracle_points(E, [s])) > 1
    for t0 in (0.0, 0.1, 0.5, 1.0, 2.0):
        for t1 in (0.0, 0.01, 0.1, 1.0, 10.0):
            assert not s_procedure_certifies(region, res.ellipsoid.center, shrunk, t0, [t1])
    # Farkas: a strip beyond the prior by 1e-15 relative is certified, one inside is not
    gap = math.sqrt(float(s.normal @ E.shape @ s.normal))
    ac = float(s.normal @ E.center)
    far = Strip.half_space(-s.normal, -(ac + gap * (1 + 1e-14)))  # aᵀx ≥ max + ε
    near = Strip.half_space(-s.normal, -(ac + gap * (1 - 1e-14)))
    assert farkas_certifies_empty(exact_region(E, [far]), [1.0, 0.0])
    assert not farkas_certifies_empty(exact_region(E, [near]), [1.0, 0.0])
    assert _oracle_points(E, [near]) and not _oracle_points(E, [far])


def _inject_almost_solved(monkeypatch: pytest.MonkeyPatch, shrink: float) -> None:
    """Clarabel reports ``AlmostSolved``; with ``shrink > 1`` its point is also corrupted."""
    real = conic_mod._clarabel_solve

    def almost(P, q, A, b, cones, settings):  # noqa: ANN001, ANN202 - fault injection
        sol = real(P, q, A, b, cones, settings)
        return SimpleNamespace(status="AlmostSolved", x=np.asarray(sol.x) * shrink, z=sol.z,
                               iterations=sol.iterations)

    monkeypatch.setattr(conic_mod, "_clarabel_solve", almost)


def test_optimal_inaccurate_is_accepted_only_after_the_exact_check(
        monkeypatch: pytest.MonkeyPatch) -> None:
    E = Ellipsoid([0.5, -1.0], np.diag([3.0, 1.0]))
    strips = [Strip([1.0, 0.3], -0.5, 1.0), Strip([-0.2, 1.0], -1.5, 0.2)]
    pts = _oracle_points(E, strips)
    _inject_almost_solved(monkeypatch, 1.0)  # the real point, flagged inaccurate
    res = sdp_fusion(E, strips)
    assert res.status is FusionStatus.REDUCED
    assert res.certificate.solver_status is SolverStatus.OPTIMAL_INACCURATE
    assert "optimal_inaccurate" in res.message and not _violates(res, pts)
    _inject_almost_solved(monkeypatch, 1.3)  # X too large by 30 %: the ellipse is too small
    with pytest.raises(SolverError, match="could not be certified") as info:
        sdp_fusion(E, strips)
    assert info.value.status == "optimal_inaccurate"


def test_solver_status_is_a_string_enum() -> None:
    import json

    assert SolverStatus.from_name("AlmostSolved") is SolverStatus.OPTIMAL_INACCURATE
    assert SolverStatus.from_name("MaxIterations") == "max_iterations"
    assert SolverStatus.from_name("optimal") is SolverStatus.OPTIMAL
    assert SolverStatus.from_name("SomethingNew") is SolverStatus.UNSOLVED
    assert json.dumps({"s": SolverStatus.OPTIMAL}) == '{"s": "optimal"}'
    assert f"{SolverStatus.NUMERICAL_ERROR}" == "numerical_error"
