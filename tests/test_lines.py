"""Bounded lines: the point bound, the (φ, p) guarantee, the TLS estimate and its covariance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion.errors import ShapeError, ValidationError
from setfusion.estimator.lines import (
    LineBoundConfig,
    LineStatus,
    fit_line,
    line_covariance,
    point_error_bound,
)

ER, EB = 0.5, math.radians(0.5)


def _line_scan(rng, phi, p, s0, length, n, er=ER, eb=EB, mode="uniform"):
    """Points of the line {n(φ)ᵀq = p}, seen by beams with bounded errors (robot frame).

    The true point lies at along-line coordinate s; the beam that hit it was cast along its
    true bearing b* and is reported at b* − e_β with range r* + e_r.
    """
    nv = np.array([math.cos(phi), math.sin(phi)])
    tv = np.array([-nv[1], nv[0]])
    s = np.sort(rng.uniform(s0, s0 + length, n))
    pts = p * nv + s[:, None] * tv
    r_true = np.hypot(pts[:, 0], pts[:, 1])
    b_true = np.arctan2(pts[:, 1], pts[:, 0])
    if mode == "uniform":
        e_r = rng.uniform(-er, er, n)
        e_b = rng.uniform(-eb, eb, n)
    else:  # worst cases: errors at the bounds, plus a few inside
        e_r = er * rng.choice([-1.0, 1.0, 0.3], n)
        e_b = eb * rng.choice([-1.0, 1.0, -0.5], n)
    return r_true + e_r, b_true - e_b


def test_point_bound_is_the_worst_displacement() -> None:
    # oracle: the largest distance between reported and true point over a dense grid of errors
    rng = np.random.default_rng(0)
    for _ in range(20):
        rho = rng.uniform(1.0, 80.0)
        er, eb = rng.uniform(0.0, 1.0), rng.uniform(0.0, 0.05)
        d = float(point_error_bound(rho, er, eb))
        worst = 0.0
        for e_r in np.linspace(-er, er, 21):
            r_true = max(rho - e_r, 0.0)
            b = np.linspace(-eb, eb, 201)
            q_true = r_true * np.stack([np.cos(b), np.sin(b)], 1)
            worst = max(worst, float(np.max(np.hypot(q_true[:, 0] - rho, q_true[:, 1]))))
        assert worst <= d + 1e-12
        assert worst >= d - 1e-3 * max(d, 1e-9)  # attained at the corners of the error box


@pytest.mark.parametrize("mode", ["uniform", "worst"])
def test_guarantee_true_line_always_in_box(mode: str) -> None:
    rng = np.random.default_rng(1 if mode == "uniform" else 2)
    n_ok = 0
    for _ in range(2500):
        phi = rng.uniform(-math.pi, math.pi)
        p = -rng.uniform(10.0, 150.0)
        rho, beta = _line_scan(rng, phi, p, rng.uniform(-100, 100), rng.uniform(5, 60),
                               int(rng.integers(6, 60)), mode=mode)
        f = fit_line(rho, beta, ER, EB)
        if f.ok:
            n_ok += 1
            assert f.contains(phi, p), (f, phi, p)
    assert n_ok > 2000


def test_tls_estimate_in_box_and_equal_to_svd_fit() -> None:
    rng = np.random.default_rng(3)
    for _ in range(500):
        phi = rng.uniform(-math.pi, math.pi)
        p = -rng.uniform(10.0, 100.0)
        rho, beta = _line_scan(rng, phi, p, rng.uniform(-60, 60), rng.uniform(10, 50),
                               int(rng.integers(8, 50)))
        f = fit_line(rho, beta, ER, EB)
        assert f.ok
        assert f.contains(f.phi, f.p)
        # independent oracle: weighted TLS by SVD (weights 1/dᵢ²)
        q = np.stack([rho * np.cos(beta), rho * np.sin(beta)], 1)
        w = 1.0 / point_error_bound(rho, ER, EB) ** 2
        qbar = (w[:, None] * q).sum(0) / w.sum()
        _, _, vt = np.linalg.svd(np.sqrt(w)[:, None] * (q - qbar))
        nvec = vt[-1]
        if nvec @ qbar > 0:
            nvec = -nvec
        assert math.remainder(f.phi - math.atan2(nvec[1], nvec[0]), 2 * math.pi) == (
            pytest.approx(0.0, abs=1e-9))
        assert f.p == pytest.approx(float(nvec @ qbar), abs=1e-9)


def test_sign_convention_normal_points_to_the_sensor() -> None:
    # a wall y = 10 seen from the origin: normal (0, -1) towards the sensor, p = -10
    x = np.linspace(-20.0, 20.0, 30)
    rho = np.hypot(x, 10.0)
    beta = np.arctan2(10.0, x)
    f = fit_line(rho, beta, ER, EB)
    assert f.ok
    assert math.remainder(f.phi + math.pi / 2, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert f.p == pytest.approx(-10.0, abs=1e-12)
    assert f.phi_lo <= f.phi <= f.phi_hi and f.p_lo <= f.p <= f.p_hi


def test_phi_limit_narrows_the_distance_bound_soundly() -> None:
    rng = np.random.default_rng(4)
    for _ in range(300):
        phi = rng.uniform(-math.pi, math.pi)
        p = -rng.uniform(10.0, 60.0)
        rho, beta = _line_scan(rng, phi, p, rng.uniform(20, 60), rng.uniform(8, 20),
                               int(rng.integers(8, 25)))
        f = fit_line(rho, beta, ER, EB)
        if not f.ok:
            continue
        lim = (phi - 0.01, phi + 0.01)  # other sound knowledge of φ (contains the truth)
        g = fit_line(rho, beta, ER, EB, phi_limit=(lim[0] + 2 * math.pi, lim[1] + 2 * math.pi))
        assert g.ok and g.contains(phi, p)
        assert g.p_hi - g.p_lo <= f.p_hi - f.p_lo + 1e-12
        assert g.phi_hi - g.phi_lo <= 0.02 + 1e-12


def test_robust_bound_survives_one_outlier() -> None:
    # one point pushed 3·d off the line: the robust bound (t = 1) still holds every time
    rng = np.random.default_rng(5)
    cfg = LineBoundConfig(robust_points=1)
    for _ in range(400):
        phi = rng.uniform(-math.pi, math.pi)
        p = -rng.uniform(10.0, 60.0)
        rho, beta = _line_scan(rng, phi, p, rng.uniform(-40, 40), rng.uniform(15, 40), 24)
        i = int(rng.integers(0, 24))
        d_i = float(point_error_bound(rho[i], ER, EB))
        q = rho[i] * np.array([math.cos(beta[i]), math.sin(beta[i])])
        q += rng.choice([-3.0, 3.0]) * d_i * np.array([math.cos(phi), math.sin(phi)])
        rho[i], beta[i] = math.hypot(*q), math.atan2(q[1], q[0])
        f = fit_line(rho, beta, ER, EB, config=cfg)
        if f.ok:
            assert f.contains(phi, p)


def test_statuses_and_validation() -> None:
    cfg = LineBoundConfig(min_points=6)
    x = np.linspace(-20, 20, 5)
    assert fit_line(np.hypot(x, 10), np.arctan2(10, x), ER, EB, config=cfg).status is (
        LineStatus.TOO_FEW)
    # points too close together to bound the orientation
    x = np.linspace(-0.2, 0.2, 10)
    assert fit_line(np.hypot(x, 30), np.arctan2(30, x), ER, EB).status is LineStatus.TOO_SHORT
    # two walls at a right angle: not one line within the bounds
    pts = np.concatenate([np.stack([np.linspace(-30, 0, 15), np.full(15, 20.0)], 1),
                          np.stack([np.full(15, 0.0), np.linspace(21, 50, 15)], 1)])
    f = fit_line(np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 1], pts[:, 0]), ER, EB,
                 config=LineBoundConfig(robust_points=0))
    assert f.status is LineStatus.INCONSISTENT
    with pytest.raises(ShapeError, match="bearings"):
        fit_line(np.ones(8), np.ones(7), ER, EB)
    with pytest.raises(ValidationError, match="ranges"):
        fit_line(-np.ones(8), np.ones(8), ER, EB)
    with pytest.raises(ValidationError, match="range_bound"):
        fit_line(np.ones(8), np.ones(8), -1.0, EB)
    with pytest.raises(ValidationError, match="max_pair_sine"):
        LineBoundConfig(max_pair_sine=0.9)
    with pytest.raises(ValidationError, match="robust_points"):
        LineBoundConfig(min_points=3, robust_points=3)


def test_line_covariance_matches_monte_carlo() -> None:
    # first-order covariance vs the sample covariance of TLS fits under Gaussian errors
    rng = np.random.default_rng(6)
    x = np.linspace(-25, 15, 40)
    r0, b0 = np.hypot(x, 30.0), np.arctan2(30.0, x)
    sr, sb = 0.3, 0.004
    phi0, p0, cov = line_covariance(r0, b0, sr**2, sb**2)
    samples = []
    for _ in range(3000):
        phi, p, _ = line_covariance(r0 + rng.normal(0, sr, 40), b0 + rng.normal(0, sb, 40),
                                    sr**2, sb**2)
        samples.append([math.remainder(phi - phi0, 2 * math.pi), p - p0])
    emp = np.cov(np.array(samples).T)
    np.testing.assert_allclose(np.sqrt(np.diag(emp)), np.sqrt(np.diag(cov)), rtol=0.08)
    corr_e = emp[0, 1] / math.sqrt(emp[0, 0] * emp[1, 1])
    corr_m = cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1])
    assert corr_e == pytest.approx(corr_m, abs=0.06)


@settings(derandomize=True, deadline=None, max_examples=60)
@given(phi=st.floats(-math.pi, math.pi), dist=st.floats(12.0, 80.0),
       s0=st.floats(-60.0, 40.0), length=st.floats(10.0, 40.0), seed=st.integers(0, 2**31))
def test_property_truth_in_box(phi: float, dist: float, s0: float, length: float,
                               seed: int) -> None:
    rng = np.random.default_rng(seed)
    rho, beta = _line_scan(rng, phi, -dist, s0, length, 20, mode="worst")
    f = fit_line(rho, beta, ER, EB)
    if f.ok:
        assert f.contains(phi, -dist)
