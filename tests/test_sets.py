"""Set types: ellipsoids, strips, intervals and angle intervals, against independent oracles."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely.geometry
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion import AngleInterval, Ellipsoid, Interval, ShapeError, Strip, wrap_angle


def random_spd(rng: np.random.Generator, n: int, cond: float = 30.0) -> np.ndarray:
    """A random SPD matrix with eigenvalues log-uniform in [1, cond] times a random scale."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.exp(rng.uniform(0.0, math.log(cond), n)) * rng.uniform(0.2, 5.0)
    return Q @ np.diag(lam) @ Q.T


def random_ellipsoid(rng: np.random.Generator, n: int) -> Ellipsoid:
    return Ellipsoid(rng.uniform(-3.0, 3.0, n), random_spd(rng, n))


# ------------------------------------------------------------------------------- ellipsoid
@settings(derandomize=True, deadline=None, max_examples=25)
@given(n=st.integers(1, 5), seed=st.integers(0, 2**32 - 1))
def test_contains_matches_eigen_formula(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    E = random_ellipsoid(rng, n)
    # independent formula: x ∈ E  <=>  ‖Λ^{-1/2} Vᵀ (x − c)‖ ≤ 1 with P = V Λ Vᵀ
    lam, V = np.linalg.eigh(E.shape)
    X = E.center + rng.uniform(-2.0, 2.0, (500, n)) * np.sqrt(lam.max())
    r2 = np.sum(((X - E.center) @ V) ** 2 / lam, axis=1)
    q = E.quad_form(X)
    np.testing.assert_allclose(q, r2, rtol=1e-10)
    clear = np.abs(r2 - 1.0) > 1e-6
    assert np.array_equal(E.contains(X)[clear], (r2 <= 1.0)[clear])
    assert E.contains(E.center) is True
    assert isinstance(E.quad_form(X[0]), float)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_volume_is_unit_ball_volume_times_sqrt_det(n: int) -> None:
    rng = np.random.default_rng(10 + n)
    E = random_ellipsoid(rng, n)
    unit = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0, 4: math.pi**2 / 2.0,
            5: 8.0 * math.pi**2 / 15.0}[n]
    assert E.volume == pytest.approx(unit * math.sqrt(np.linalg.det(E.shape)), rel=1e-12)


def test_area_matches_dense_polygon() -> None:
    E = Ellipsoid.from_axes([1.0, -2.0], [3.0, 0.5], angle=0.7)
    poly = shapely.geometry.Polygon(E.boundary_points(4096))
    # an inscribed 4096-gon misses a relative (2π/N)²/6 ≈ 4e-7 of the area
    assert poly.area == pytest.approx(E.area, rel=1e-6)
    assert poly.area < E.area
    assert E.area == pytest.approx(math.pi * 3.0 * 0.5, rel=1e-12)
    with pytest.raises(ShapeError, match="area: expected a 2-D ellipsoid, found dimension 3"):
        _ = Ellipsoid.ball([0.0, 0.0, 0.0], 1.0).area


@settings(derandomize=True, deadline=None, max_examples=20)
@given(seed=st.integers(0, 2**32 - 1))
def test_support_function_is_max_over_boundary(seed: int) -> None:
    rng = np.random.default_rng(seed)
    E = random_ellipsoid(rng, 2)
    B = E.boundary_points(20000)
    D = rng.standard_normal((30, 2))
    h = E.support(D)
    brute = (D @ B.T).max(axis=1)
    scale = np.linalg.norm(D, axis=1) * np.sqrt(np.linalg.eigvalsh(E.shape).max())
    assert np.all(brute <= h + 1e-12 * scale)
    assert np.all(brute >= h - 1e-6 * scale)  # grid of 20000 boundary points
    assert E.halfwidth(D[0]) == pytest.approx(E.support(D[0]) - D[0] @ E.center, rel=1e-12)


@pytest.mark.parametrize("n", [3, 4])
def test_support_function_nd_against_samples_and_maximizer(n: int) -> None:
    rng = np.random.default_rng(n)
    E = random_ellipsoid(rng, n)
    d = rng.standard_normal(n)
    X = E.sample(rng, 20000, boundary=True)
    assert (X @ d).max() <= E.support(d) + 1e-12
    x_star = E.center + E.shape @ d / math.sqrt(d @ E.shape @ d)  # maximizer of dᵀx on E
    assert E.quad_form(x_star) == pytest.approx(1.0, abs=1e-12)
    assert d @ x_star == pytest.approx(E.support(d), rel=1e-12)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_boundary_and_interior_samples(n: int) -> None:
    rng = np.random.default_rng(100 + n)
    E = random_ellipsoid(rng, n)
    Xb = E.sample(rng, 2000, boundary=True)
    np.testing.assert_allclose(E.quad_form(Xb), 1.0, atol=1e-12)
    X = E.sample(rng, 20000)
    assert E.contains(X).all()
    # uniformity: a fraction 0.5ⁿ of uniform samples lies in the half-size ellipsoid
    frac = float(np.mean(E.quad_form(X) <= 0.25))
    p = 0.5**n
    assert abs(frac - p) <= 5.0 * math.sqrt(p * (1 - p) / X.shape[0])
    if n == 2:
        np.testing.assert_allclose(E.quad_form(E.boundary_points(64)), 1.0, atol=1e-12)


def test_affine_map_images() -> None:
    rng = np.random.default_rng(7)
    E = random_ellipsoid(rng, 3)
    A = rng.standard_normal((3, 3))
    b = rng.standard_normal(3)
    F = E.affine_map(A, b)
    X = E.sample(rng, 5000)
    assert F.contains(X @ A.T + b).all()
    Xb = E.sample(rng, 500, boundary=True)  # boundary maps to boundary (A invertible)
    np.testing.assert_allclose(F.quad_form(Xb @ A.T + b), 1.0, atol=1e-9)
    # projection by a full-row-rank 2x3 map: h_{AE+b}(d) = h_E(Aᵀd) + dᵀb
    M = rng.standard_normal((2, 3))
    G = E.affine_map(M, b[:2])
    D = rng.standard_normal((20, 2))
    np.testing.assert_allclose(G.support(D), E.support(D @ M) + D @ b[:2], rtol=1e-12)
    assert G.contains(X @ M.T + b[:2]).all()


def test_translate_scaled_semi_axes_from_axes() -> None:
    E = Ellipsoid.from_axes([0.0, 0.0], [2.0, 0.5], angle=math.pi / 6)
    ax, V = E.semi_axes()
    np.testing.assert_allclose(ax, [0.5, 2.0], rtol=1e-12)
    np.testing.assert_allclose(abs(V[:, 1] @ [math.cos(math.pi / 6), math.sin(math.pi / 6)]), 1.0)
    T = E.translate([1.0, 2.0])
    assert T.contains([1.0 + 1.99 * math.cos(math.pi / 6), 2.0 + 1.99 * math.sin(math.pi / 6)])
    S = E.scaled(3.0)
    assert S.area == pytest.approx(9.0 * E.area, rel=1e-12)
    np.testing.assert_allclose(E.information @ E.shape, np.eye(2), atol=1e-12)
    assert E.volume == pytest.approx(math.pi * float(np.prod(ax)), rel=1e-12)


# ----------------------------------------------------------------------------------- strip
def test_strip_membership_width_and_forms() -> None:
    S = Strip([3.0, 4.0], -5.0, 10.0)
    assert S.width == pytest.approx(3.0)
    X = np.array([[0.0, 0.0], [0.0, 2.5], [0.0, 2.6], [-1.0, -0.5], [-1.0, -0.6]])
    assert S.contains(X).tolist() == [True, True, False, True, False]
    N = S.normalized()
    assert np.linalg.norm(N.normal) == pytest.approx(1.0)
    rng = np.random.default_rng(3)
    Y = rng.uniform(-5, 5, (1000, 2))
    assert np.array_equal(S.contains(Y, tol=0.0), N.contains(Y, tol=0.0))
    P = Strip.from_paper([1.0, 2.0], 3.0)  # |Aᵀx − b| ≤ 1
    assert (P.lo, P.hi) == (2.0, 4.0)
    H = Strip.half_space([0.0, 1.0], 0.25)
    assert H.is_half_space and H.width == math.inf
    assert H.contains([100.0, -1e9]) and not H.contains([0.0, 0.3])
    C = Strip.centered([1.0, 0.0], 2.0, 0.5)
    assert (C.lo, C.hi) == (1.5, 2.5)
    assert S.values([1.0, 1.0]) == pytest.approx(7.0)


# ------------------------------------------------------------------------- interval types
def test_interval_intersection_and_membership() -> None:
    a, b = Interval(0.0, 2.0), Interval(1.5, 3.0)
    assert a.intersect(b) == Interval(1.5, 2.0)
    assert a.intersect(Interval(2.5, 3.0)) is None
    assert Interval.centered(1.0, 0.5) == Interval(0.5, 1.5)
    assert a.center == 1.0 and a.halfwidth == 1.0 and a.width == 2.0
    assert a.contains(np.array([-0.1, 0.0, 2.0, 2.1])).tolist() == [False, True, True, False]


def test_angle_interval_wraps_and_contains_on_circle() -> None:
    g = AngleInterval(3.0 * math.pi - 0.05, 0.1)  # centre stored wrapped
    assert -math.pi <= g.center < math.pi
    assert g.center == pytest.approx(math.pi - 0.05)
    assert g.contains([math.pi, -math.pi + 0.04, 7 * math.pi - 0.1]).tolist() == [True, True, True]
    assert not g.contains(-math.pi + 0.06)
    full = AngleInterval(0.0, 10.0)
    assert full.is_full and full.halfwidth == math.pi and full.contains(2.0)
    f = AngleInterval.from_bounds(3.0, 3.5)
    assert f.halfwidth == pytest.approx(0.25) and f.contains(3.4) and not f.contains(2.9)
    assert float(wrap_angle(math.pi)) == pytest.approx(-math.pi)
    assert g.width == pytest.approx(0.2)
