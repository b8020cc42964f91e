"""Minkowski-sum outer bounds: soundness, minimality over the family, the 2-D cubic."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion import Ellipsoid, ShapeError, ValidationError
from setfusion.fusion.minkowski import (
    minkowski_parameter,
    minkowski_sum,
    minkowski_sum_many,
    minkowski_weights,
)


def random_ellipsoid(rng: np.random.Generator, n: int, cond: float = 50.0) -> Ellipsoid:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.exp(rng.uniform(0.0, math.log(cond), n)) * rng.uniform(0.1, 10.0)
    return Ellipsoid(rng.uniform(-3.0, 3.0, n), Q @ np.diag(lam) @ Q.T)


def family_volume(E1: Ellipsoid, E2: Ellipsoid, p: np.ndarray) -> np.ndarray:
    """Volume of E(c₁ + c₂, (1 + 1/p)Q₁ + (1 + p)Q₂) for each p (brute force)."""
    Q = (1 + 1 / p)[:, None, None] * E1.shape[None] + (1 + p)[:, None, None] * E2.shape[None]
    n = E1.n
    return math.pi ** (n / 2) / math.gamma(n / 2 + 1) * np.sqrt(np.linalg.det(Q))


def contains_sum(F: Ellipsoid, Es: list[Ellipsoid], rng: np.random.Generator) -> bool:
    """F ⊇ E₁ ⊕ … ⊕ E_K, checked through support functions in many directions (exact criterion:
    h_F(d) ≥ Σ h_Eᵢ(d) for all d) and on sampled sums of boundary points."""
    n = F.n
    D = rng.standard_normal((3000, n))
    ok_support = bool(np.all(F.support(D) >= sum(E.support(D) for E in Es) - 1e-9 * (
        1 + np.abs(F.support(D)))))
    sums = sum(E.sample(rng, 4000, boundary=True) for E in Es)
    return ok_support and bool(F.contains(sums).all())


@settings(derandomize=True, deadline=None, max_examples=40)
@given(n=st.integers(1, 5), seed=st.integers(0, 2**32 - 1))
def test_both_criteria_contain_the_sum(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    E1, E2 = random_ellipsoid(rng, n), random_ellipsoid(rng, n)
    Fv = minkowski_sum(E1, E2, criterion="volume")
    Ft = minkowski_sum(E1, E2, criterion="trace")
    np.testing.assert_allclose(Fv.center, E1.center + E2.center)
    assert contains_sum(Fv, [E1, E2], rng)
    assert contains_sum(Ft, [E1, E2], rng)
    # minimum volume ≤ minimum trace in volume, and the reverse in trace
    assert Fv.volume <= Ft.volume * (1 + 1e-12)
    assert np.trace(Ft.shape) <= np.trace(Fv.shape) * (1 + 1e-12)


@settings(derandomize=True, deadline=None, max_examples=30)
@given(n=st.integers(2, 5), seed=st.integers(0, 2**32 - 1))
def test_volume_and_trace_minimal_over_a_p_grid(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    E1, E2 = random_ellipsoid(rng, n), random_ellipsoid(rng, n)
    grid = np.logspace(-4, 4, 4001)
    v_grid = family_volume(E1, E2, grid)
    v = minkowski_sum(E1, E2, criterion="volume").volume
    assert v <= v_grid.min() * (1 + 1e-12)
    k = int(np.argmin(v_grid))
    assert v >= v_grid[k] * (1 - 1e-4)  # the grid is fine enough to get within 1e-4
    p = minkowski_parameter(E1, E2, "volume")
    assert grid[max(k - 1, 0)] <= p <= grid[min(k + 1, len(grid) - 1)]
    t_grid = np.trace(E1.shape) * (1 + 1 / grid) + np.trace(E2.shape) * (1 + grid)
    t = np.trace(minkowski_sum(E1, E2, criterion="trace").shape)
    assert t <= t_grid.min() * (1 + 1e-12)


def test_two_dimensional_cubic_and_n_dimensional_equation() -> None:
    # docs/theory.md, "Minkowski sums": in 2-D the min-volume p is the positive root of
    # 2p³ + s·p² − s·p − 2d = 0
    rng = np.random.default_rng(4)
    for _ in range(30):
        E1, E2 = random_ellipsoid(rng, 2), random_ellipsoid(rng, 2)
        M = np.linalg.solve(E2.shape, E1.shape)  # Q₂⁻¹Q₁
        s, d = np.trace(M), np.linalg.det(E1.shape) / np.linalg.det(E2.shape)
        roots = np.roots([2.0, s, -s, -2.0 * d])
        positive = [r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0]
        assert len(positive) == 1
        assert minkowski_parameter(E1, E2) == pytest.approx(positive[0], rel=1e-10)
    for n in (3, 4, 5):
        E1, E2 = random_ellipsoid(rng, n), random_ellipsoid(rng, n)
        lam = np.linalg.eigvals(np.linalg.solve(E2.shape, E1.shape)).real
        p = minkowski_parameter(E1, E2)
        assert np.sum(1 / (p + lam)) == pytest.approx(n / (p * (p + 1)), rel=1e-10)
    # equal shapes up to scale: p = √λ exactly
    E = random_ellipsoid(rng, 3)
    assert minkowski_parameter(E, E.scaled(2.0)) == pytest.approx(0.5, rel=1e-14)
    assert minkowski_parameter(E, E.scaled(2.0), "trace") == pytest.approx(0.5, rel=1e-14)


def test_min_trace_can_be_much_larger_in_area() -> None:
    # docs/theory.md, "Minkowski sums": min-trace up to ~17 % larger in area than min-volume
    # on random 2-D cases
    rng = np.random.default_rng(8)
    ratios = []
    for _ in range(300):
        E1, E2 = random_ellipsoid(rng, 2), random_ellipsoid(rng, 2)
        ratios.append(minkowski_sum(E1, E2, criterion="trace").area
                      / minkowski_sum(E1, E2).area)
    assert min(ratios) >= 1 - 1e-12
    assert max(ratios) > 1.05


def test_many_summands() -> None:
    rng = np.random.default_rng(9)
    for n in (2, 3):
        Es = [random_ellipsoid(rng, n) for _ in range(4)]
        Fv = minkowski_sum_many(Es, "volume")
        Ft = minkowski_sum_many(Es, "trace")
        assert contains_sum(Fv, Es, rng) and contains_sum(Ft, Es, rng)
        np.testing.assert_allclose(Fv.center, np.sum([E.center for E in Es], axis=0))
        assert Fv.volume <= Ft.volume * (1 + 1e-12)
        # no member Σ Qᵢ/βᵢ of the family (random β on the simplex) has a smaller volume
        shapes = [E.shape for E in Es]
        betas = rng.dirichlet(np.ones(4), 3000)
        Q = np.einsum("kb,bij->kij", 1 / betas, np.array(shapes))
        assert np.linalg.slogdet(Fv.shape)[1] <= np.linalg.slogdet(Q)[1].min() + 1e-12
        # nor does folding the sum pairwise with minimum-volume steps
        fold = Es[0]
        for E in Es[1:]:
            fold = minkowski_sum(fold, E)
        assert Fv.volume <= fold.volume * (1 + 1e-12)
        # the minimum-trace weights are the closed form βᵢ ∝ √tr Qᵢ, equal to pairwise folding
        fold_t = Es[0]
        for E in Es[1:]:
            fold_t = minkowski_sum(fold_t, E, criterion="trace")
        np.testing.assert_allclose(Ft.shape, fold_t.shape, rtol=1e-12)
    # K = 2 is minkowski_sum; the fixed point agrees with the root
    E1, E2 = random_ellipsoid(rng, 3), random_ellipsoid(rng, 3)
    np.testing.assert_allclose(minkowski_sum_many([E1, E2]).shape, minkowski_sum(E1, E2).shape)
    b = minkowski_weights([E1.shape, E2.shape], "volume")
    assert b[0] / b[1] == pytest.approx(minkowski_parameter(E1, E2), rel=1e-9)
    assert minkowski_sum_many([E1]) is E1


def test_errors() -> None:
    E = Ellipsoid.ball([0.0, 0.0], 1.0)
    with pytest.raises(ValidationError,
                       match=r"criterion: expected 'volume' or 'trace', found 'x'"):
        minkowski_sum(E, E, criterion="x")  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"second: expected dimension 2, found 3"):
        minkowski_sum(E, Ellipsoid.ball([0.0, 0.0, 0.0], 1.0))
    with pytest.raises(ValidationError, match=r"ellipsoids: expected at least one"):
        minkowski_sum_many([])
    with pytest.raises(ValidationError, match=r"ellipsoids\[1\]: expected an Ellipsoid"):
        minkowski_sum_many([E, "E"])  # type: ignore[list-item]
    with pytest.raises(ValidationError, match=r"first: expected an Ellipsoid"):
        minkowski_parameter(np.eye(2), E)  # type: ignore[arg-type]
