"""The paper's Appendix (Fogel–Huang / Deller) form, corrected and clipped; and its misprint."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
from deller_misprint import deller_alpha, deller_misprinted, normalize_strip
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from setfusion import Ellipsoid, ShapeError, Strip, ValidationError
from setfusion.fusion.closed_form import parallel_cut
from setfusion.fusion.deller import deller_update
from setfusion.fusion.result import FusionStatus

R, U, T, X = FusionStatus.REDUCED, FusionStatus.UNCHANGED, FusionStatus.TANGENT, FusionStatus.EMPTY


def random_ellipsoid(rng: np.random.Generator, n: int, cond: float = 30.0) -> Ellipsoid:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.exp(rng.uniform(0.0, math.log(cond), n)) * rng.uniform(0.2, 5.0)
    return Ellipsoid(rng.uniform(-3.0, 3.0, n), Q @ np.diag(lam) @ Q.T)


def strip_at(E: Ellipsoid, a: np.ndarray, alpha_lo: float, alpha_hi: float) -> Strip:
    tau, ac = E.halfwidth(a), float(a @ E.center)
    return Strip(a, ac + tau * alpha_lo, ac + tau * alpha_hi)


def rel(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.linalg.norm(A - B) / max(np.linalg.norm(B), 1e-300))


def unclipped_family_min(E: Ellipsoid, S: Strip) -> float:
    """Minimum volume of {(x−c)ᵀP⁻¹(x−c) + λ(aᵀx−lo)(aᵀx−hi)/τ² ≤ 1}, λ ≥ 0, strip NOT clipped.

    A brute-force 1-D search (log grid, then bounded Brent): an oracle independent of the
    Deller algebra.
    """
    n = E.n
    a = S.normal
    tau, ac = E.halfwidth(a), float(a @ E.center)
    l_, u_ = S.lo - ac, S.hi - ac

    def vol(lam: np.ndarray) -> np.ndarray:
        k = lam / (tau * tau)
        F = E.information[None] + k[:, None, None] * np.outer(a, a)[None]
        g = -(k * 0.5 * (l_ + u_))[:, None] * a[None]
        h = -1.0 + k * l_ * u_
        r = np.einsum("gi,gi->g", g, np.linalg.solve(F, g[:, :, None])[:, :, 0]) - h
        unit = math.pi ** (n / 2) / math.gamma(n / 2 + 1)
        return unit * r ** (n / 2) / np.sqrt(np.linalg.det(F))

    grid = np.concatenate([[0.0], np.logspace(-6, 6, 1201)])
    vals = vol(grid)
    k = int(np.argmin(vals))
    if k == 0:
        return float(vals[0])
    lo_t, hi_t = math.log(grid[max(k - 1, 1)]), math.log(grid[min(k + 1, len(grid) - 1)])
    res = scipy.optimize.minimize_scalar(lambda t: float(vol(np.array([math.exp(t)]))[0]),
                                         bounds=(lo_t, hi_t), method="bounded",
                                         options={"xatol": 1e-12})
    return min(float(vals[k]), float(res.fun))


@settings(derandomize=True, deadline=None, max_examples=80)
@given(
    n=st.integers(2, 5),
    seed=st.integers(0, 2**32 - 1),
    alpha_lo=st.floats(-1.6, 1.3),
    width=st.floats(1e-2, 3.0),
    half=st.booleans(),
)
def test_agrees_with_parallel_cut(n: int, seed: int, alpha_lo: float, width: float,
                                  half: bool) -> None:
    rng = np.random.default_rng(seed)
    E = random_ellipsoid(rng, n)
    a = rng.standard_normal(n)
    S = strip_at(E, a, alpha_lo, alpha_lo + width)
    if half:
        S = Strip.half_space(a, S.hi)
    d = deller_update(E, S)
    c = parallel_cut(E, S)
    assert d.method == "deller"
    assert d.status is c.status
    if d.status is R:
        Fd, Fc = d.require_ellipsoid(), c.require_ellipsoid()
        # the 2-D closed form is also padded by its centre's rounding, 2·9u(‖c⁺‖ + ‖u‖)/thinnest
        # semi-axis (docs/rounding.md); the Deller form is not
        thin = math.sqrt(float(np.linalg.eigvalsh(Fd.shape)[0]))
        fat = math.sqrt(float(np.linalg.eigvalsh(E.shape)[-1]))
        pad = 18.0 * 2.0**-53 * (float(np.linalg.norm(Fd.center)) + fat) / thin if n == 2 else 0.0
        assert rel(Fd.shape, Fc.shape) < 1e-10 + pad
        assert np.linalg.norm(Fd.center - Fc.center) <= 1e-10 * max(1.0, np.linalg.norm(Fc.center))
    elif d.status is U:
        assert d.ellipsoid is E
    elif d.status is T:
        assert d.point is not None and c.point is not None
        np.testing.assert_allclose(d.point, c.point, atol=1e-12)


def test_paper_relation_10_is_the_two_dimensional_quadratic() -> None:
    # for n = 2 the n-D quadratic is exactly the printed (10): G²α² + (3 + b² − G)Gα + 2(1 − b²) − G
    rng = np.random.default_rng(2)
    for _ in range(50):
        G = float(10 ** rng.uniform(-1, 2))
        b = float(rng.uniform(-1.0, 1.0)) * (1 + math.sqrt(G))
        roots = np.roots([G * G, (3 + b * b - G) * G, 2 * (1 - b * b) - G])
        positive = [float(r.real) for r in roots if abs(r.imag) < 1e-12 and r.real > 0]
        alpha = deller_alpha(G, b, 2)
        if positive:
            assert alpha == pytest.approx(max(positive), rel=1e-10)
        else:
            assert alpha == 0.0
    # no positive root exactly when n(1 − b²) ≥ G (no reduction)
    assert deller_alpha(1.5, 0.2, 2) == 0.0  # 2(1 − 0.04) = 1.92 ≥ 1.5
    assert deller_alpha(2.5, 0.2, 2) > 0.0


def test_clip_false_gives_the_larger_unclipped_ellipse() -> None:
    rng = np.random.default_rng(11)
    raw_statuses = []
    for n in (2, 3):
        for _ in range(8):
            E = random_ellipsoid(rng, n, cond=10.0)
            a = rng.standard_normal(n)
            lo_edge = rng.uniform(-2.0, -1.05)  # misses the ellipsoid
            hi_edge = rng.uniform(-0.6, 0.3)  # a one-sided cut deeper than 1/n: reduces
            S = strip_at(E, a, lo_edge, hi_edge)
            clipped = deller_update(E, S)
            raw = deller_update(E, S, clip=False)
            assert clipped.status is R
            raw_statuses.append(raw.status)
            v_raw = raw.require_ellipsoid().volume  # the prior itself when UNCHANGED
            v_clip = clipped.volume
            assert v_clip is not None
            # the un-clipped answer is the minimum of the un-clipped family (brute force)
            assert v_raw == pytest.approx(unclipped_family_min(E, S), rel=1e-8)
            assert v_raw > v_clip * (1 + 1e-6)
            # and it is still a valid outer bound
            pts = E.sample(rng, 4000)
            pts = pts[S.contains(pts, tol=0.0)]
            assert raw.require_ellipsoid().contains(pts).all()
    # most un-clipped cuts still reduce (less than the clipped ones); some do not reduce at all
    assert raw_statuses.count(R) >= 8
    # both edges inside the ellipsoid: clipping changes nothing
    E = random_ellipsoid(rng, 2)
    a = rng.standard_normal(2)
    S = strip_at(E, a, -0.4, 0.3)
    assert rel(deller_update(E, S, clip=False).require_ellipsoid().shape,
               deller_update(E, S).require_ellipsoid().shape) < 1e-12


def test_printed_K_does_not_contain_the_intersection() -> None:
    # the Appendix's K as printed (fraction bar over its first term only) gives an ellipse that
    # misses part of the true intersection; the corrected K contains all of it
    rng = np.random.default_rng(3)
    E = Ellipsoid.from_axes([1.0, -1.0], [2.0, 1.0], angle=0.3)
    for a, (al, ah) in [([0.0, 1.0], (-0.2, 0.6)), ([1.0, 0.5], (-0.9, 0.1)),
                        ([0.3, -1.0], (0.1, 0.8))]:
        S = strip_at(E, np.array(a), al, ah)
        c_bad, P_bad = deller_misprinted(E, S)
        bad = Ellipsoid(c_bad, P_bad)
        good = deller_update(E, S).require_ellipsoid()
        pts = np.vstack([E.sample(rng, 20000), E.sample(rng, 4000, boundary=True)])
        pts = pts[S.contains(pts, tol=0.0)]
        assert good.contains(pts).all()
        outside = ~bad.contains(pts)
        assert outside.sum() > 0.01 * len(pts)
        assert bad.area < good.area
        # same centre: the misprint is in K only
        np.testing.assert_allclose(c_bad, good.center, atol=1e-12)
    # with zero innovation (strip centred on the prior) x̂ = 0 and the misprint is harmless
    S = strip_at(E, np.array([0.0, 1.0]), -0.3, 0.3)
    c_bad, P_bad = deller_misprinted(E, S)
    assert rel(P_bad, deller_update(E, S, pad_rtol=0.0).require_ellipsoid().shape) < 1e-12


@settings(derandomize=True, deadline=None, max_examples=40)
@given(n=st.integers(2, 4), seed=st.integers(0, 2**32 - 1), alpha_lo=st.floats(-1.0, 1.0),
       width=st.floats(0.01, 2.0))
def test_unchanged_exactly_when_no_positive_root(n: int, seed: int, alpha_lo: float,
                                                 width: float) -> None:
    alpha_hi = min(alpha_lo + width, 1.0)
    assume(alpha_hi - alpha_lo > 1e-3 and alpha_lo < 0.99 and alpha_hi > -0.99)
    rng = np.random.default_rng(seed)
    E = random_ellipsoid(rng, n)
    a = rng.standard_normal(n)
    S = strip_at(E, a, alpha_lo, alpha_hi)
    _, b, G = normalize_strip(E, S, True)
    # independent statement of the rule: in normalized units G = 1/w², b = m/w, so
    # n(1 − b²) ≥ G  <=>  1 + n·α₋α₊ ≤ 0 (the closed form's η ≤ 0)
    eta = 1 + n * alpha_lo * alpha_hi
    assume(abs(eta) > 1e-9)
    status = deller_update(E, S).status
    assert (status is U) == (eta < 0)
    assert (n * (1 - b * b) >= G) == (eta < 0)


def test_empty_tangent_and_errors() -> None:
    E = Ellipsoid.ball([0.0, 0.0], 1.0)
    r = deller_update(E, Strip([0.0, 1.0], 1.2, 2.0))
    assert r.status is X and "misses" in r.message
    r = deller_update(E, Strip([0.0, 1.0], 1.0, 2.0))
    assert r.status is T and r.point is not None
    np.testing.assert_allclose(r.point, [0.0, 1.0], atol=1e-12)
    with pytest.raises(ValidationError, match=r"strip: expected a finite strip with clip=False"):
        deller_update(E, Strip.half_space([0.0, 1.0], 0.2), clip=False)
    with pytest.raises(ShapeError, match=r"ellipsoid: expected dimension >= 2"):
        deller_update(Ellipsoid([0.0], [[1.0]]), Strip([1.0], 0.0, 0.5))
    with pytest.raises(ShapeError, match=r"strip: expected dimension 2, found 3"):
        deller_update(E, Strip([1.0, 0.0, 0.0], 0.0, 0.5))
