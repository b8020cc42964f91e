"""S-procedure SDP fusion (relation (6)): exactness for one strip, soundness, status policy."""

from __future__ import annotations

import math
from types import SimpleNamespace

import cvxpy as cp
import numpy as np
import pytest

from setfusion import Ellipsoid, FusionStatus, SolverError, Strip, parallel_cut
from setfusion.fusion import conic as conic_mod
from setfusion.fusion.reference import random_cases, reference_problems
from setfusion.fusion.sdp import (
    chebyshev_radius,
    compiled_sdp,
    lmi_violation_bound,
    normalize,
    sdp_fusion,
    sdp_quadratic_data,
)


def _random_prior(rng: np.random.Generator, n: int) -> Ellipsoid:
    A = rng.standard_normal((n, n))
    return Ellipsoid(rng.uniform(-5, 5, n), A @ A.T + 0.3 * np.eye(n))


def _random_cutting_strip(rng: np.random.Generator, E: Ellipsoid) -> Strip:
    """A strip with normalized edges drawn so that it cuts E (some edges outside: clipping)."""
    a = rng.standard_normal(E.n)
    tau = math.sqrt(float(a @ E.shape @ a))
    ac = float(a @ E.center)
    lo = rng.uniform(-1.3, 0.6)
    hi = rng.uniform(max(lo, -0.9) + 0.1, 1.4)
    if rng.random() < 0.25:
        return Strip.half_space(a, ac + tau * hi)
    return Strip(a, ac + tau * lo, ac + tau * hi)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_sdp_equals_closed_form_for_one_strip(n: int) -> None:
    # Independent oracle: the closed-form parallel cut ([Tod82]) is the exact minimum-volume
    # ellipsoid for one strip, and the S-procedure is exact for M = 1 (docs/theory.md,
    # "The S-procedure SDP").
    rng = np.random.default_rng(100 + n)
    checked = 0
    for _ in range(8):
        E = _random_prior(rng, n)
        s = _random_cutting_strip(rng, E)
        pc = parallel_cut(E, s)
        sd = sdp_fusion(E, s)
        assert sd.status is pc.status
        if pc.status is FusionStatus.REDUCED:
            assert sd.volume == pytest.approx(pc.volume, rel=1e-6)
            assert np.allclose(sd.ellipsoid.center, pc.ellipsoid.center, atol=1e-5 * math.sqrt(
                float(np.max(np.linalg.eigvalsh(E.shape)))))
            # certificate: bracket = [closed form, sdp] for one strip
            cert = sd.certificate
            assert cert is not None and cert.solver_status in ("optimal", "optimal_inaccurate")
            assert cert.volume_lower <= cert.volume_upper
            assert cert.volume_lower == pytest.approx(pc.volume, rel=1e-6)
            checked += 1
    assert checked >= 4


def test_sdp_backends_agree() -> None:
    # the compiled direct-Clarabel path, cvxpy's own re-solve and a fresh problem: same data
    for case in random_cases(7, 3, [2, 3]):
        vols = [sdp_fusion(case.ellipsoid, case.strips, backend=b).volume
                for b in ("compiled", "cvxpy", "rebuild")]
        assert vols[1] == pytest.approx(vols[0], rel=1e-7)
        assert vols[2] == pytest.approx(vols[0], rel=1e-7)


def test_compiled_problem_is_cached_and_dpp() -> None:
    a = compiled_sdp(2, 3)
    assert compiled_sdp(2, 3) is a
    assert a._problem.is_dcp(dpp=True)
    assert compiled_sdp(2, 2) is not a


def test_sdp_reference_values() -> None:
    for p in reference_problems():
        r = sdp_fusion(p.ellipsoid, p.strips)
        assert r.status is p.expected_status, p.name
        if p.expected_area is not None and p.n_strips == 1:
            # exact for one strip (reference values are given to 8 digits)
            assert r.volume == pytest.approx(p.expected_area, rel=1e-7), p.name
        if p.expected_area is not None:
            assert r.volume >= p.expected_area * (1 - 1e-7), p.name  # never below the optimum


def test_sdp_contains_sampled_region_points() -> None:
    rng = np.random.default_rng(3)
    for case in random_cases(11, 4, [2, 3, 4]):
        r = sdp_fusion(case.ellipsoid, case.strips)
        X = case.ellipsoid.sample(rng, 3000)
        inside = np.ones(len(X), bool)
        for s in case.strips:
            inside &= s.contains(X, tol=0.0)
        assert inside.sum() > 0
        assert np.all(r.ellipsoid.quad_form(X[inside]) <= 1.0 + 1e-9), case.name


def test_lmi_violation_bound_dominates_sampled_violation() -> None:
    # Shrink the SDP solution X by a known factor: the bound from the LMI residual must be at
    # least the violation actually found on points sampled in the region.
    rng = np.random.default_rng(5)
    case = random_cases(2, 1, [3])[0]
    norm = normalize(case.ellipsoid, case.strips)
    idx = list(range(norm.m))
    ref = parallel_cut(case.ellipsoid, case.strips[0]).ellipsoid
    quad, Lr, cr = sdp_quadratic_data(norm, idx, ref)
    X, bt, t, _status = compiled_sdp(2, norm.m).solve_quadratic(quad)
    pts = case.ellipsoid.sample(rng, 20000)
    keep = np.ones(len(pts), bool)
    for s in case.strips:
        keep &= s.contains(pts, tol=0.0)
    W = np.linalg.solve(Lr, (pts[keep] - cr).T).T  # region points in w coordinates
    for shrink in (1.0, 1.01, 1.1):
        Xs = shrink * X
        bts = shrink * bt  # same centre −X⁻¹b̃
        c = -np.linalg.solve(Xs, bts)
        actual = float(np.max(np.einsum("ij,jk,ik->i", W - c, Xs, W - c))) - 1.0
        bound = lmi_violation_bound(Xs, bts, t, quad, 1.0)
        assert bound >= actual - 1e-9
        if shrink > 1.0:
            assert bound > 0.0


def test_chebyshev_radius_known_values() -> None:
    U = np.array([[1.0, 0.0]])
    r, z, _ = chebyshev_radius(U, np.array([-0.5]), np.array([0.5]))
    assert r == pytest.approx(0.5, abs=1e-7)
    r, z, _ = chebyshev_radius(U, np.array([0.6]), np.array([0.9]))
    assert r == pytest.approx(0.15, abs=1e-7)  # limited by the strip: centre (0.75, 0)
    assert z[0] == pytest.approx(0.75, abs=1e-6)
    U2 = np.array([[1.0, 0.0], [1.0, 0.0]])
    r, _, _ = chebyshev_radius(U2, np.array([0.5, -0.9]), np.array([0.9, -0.5]))
    assert r == pytest.approx(-0.5, abs=1e-7)  # disjoint by 1.0: radius −0.5


def test_sdp_joint_empty_and_half_spaces() -> None:
    E = Ellipsoid([1.0, -2.0], np.diag([4.0, 1.0]))
    far = [Strip([1.0, 0.0], 2.0, 2.9), Strip([1.0, 0.0], -0.9, 0.0)]
    r = sdp_fusion(E, far)
    assert r.status is FusionStatus.EMPTY and r.ellipsoid is None
    assert r.constraint_status == (FusionStatus.REDUCED, FusionStatus.REDUCED)
    hs = [Strip.half_space([1.0, 0.0], 1.5), Strip.half_space([0.0, -1.0], 2.2)]
    r = sdp_fusion(E, hs)
    assert r.status is FusionStatus.REDUCED
    assert r.volume < E.volume


def _boom(*args: object, **kwargs: object) -> None:
    raise cp.error.SolverError("simulated solver failure")


def test_solver_exception_is_reraised_as_solver_error(monkeypatch: pytest.MonkeyPatch) -> None:
    E = Ellipsoid([0.0, 0.0], np.eye(2))
    s = Strip([0.0, 1.0], -0.2, 0.4)
    monkeypatch.setattr(conic_mod, "_clarabel_solve", _boom)
    with pytest.raises(SolverError) as info:
        sdp_fusion(E, s)
    assert isinstance(info.value.__cause__, cp.error.SolverError)
    assert info.value.status == "solver_error"


def test_cvxpy_backend_exception_is_reraised(monkeypatch: pytest.MonkeyPatch) -> None:
    E = Ellipsoid([0.0, 0.0], np.eye(2))
    s = Strip([0.0, 1.0], -0.2, 0.4)
    monkeypatch.setattr(cp.Problem, "solve", _boom)
    with pytest.raises(SolverError) as info:
        sdp_fusion(E, s, backend="rebuild")
    assert isinstance(info.value.__cause__, cp.error.SolverError)


def test_non_optimal_status_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    real = conic_mod._clarabel_solve

    def capped(*args: object, **kwargs: object) -> SimpleNamespace:
        sol = real(*args, **kwargs)
        return SimpleNamespace(status="MaxIterations", x=sol.x, z=sol.z,
                               iterations=sol.iterations)

    E = Ellipsoid([0.0, 0.0], np.eye(2))
    s = Strip([0.0, 1.0], -0.2, 0.4)
    monkeypatch.setattr(conic_mod, "_clarabel_solve", capped)
    with pytest.raises(SolverError, match="max_iterations") as info:
        sdp_fusion(E, s)
    assert info.value.status == "max_iterations"


def test_bad_backend_names_argument() -> None:
    with pytest.raises(ValueError, match="backend"):
        sdp_fusion(Ellipsoid([0.0, 0.0], np.eye(2)), Strip([1.0, 0.0], -0.5, 0.5),
                   backend="fast")
