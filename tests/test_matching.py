"""Matching: hypotheses over the consensus, the robust score, the mapping 𝓕 and the sound gate."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from setfusion.errors import ValidationError
from setfusion.estimator import Consensus, MatchingConfig, PointCode
from setfusion.estimator.lines import point_error_bound
from setfusion.estimator.matching import (
    _reachable,
    gate_points,
    hypothesis_poses,
    match_scan,
    score_predictions,
)
from setfusion.estimator.records import segment_table
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world import WorldMap, cast_scan
from setfusion.world.laser import LaserSensor

ROOM = {
    "name": "room",
    "boundary": {"rectangle": [0, 0, 100, 80]},
    "boundary_visible": True,
    "obstacles": [{"name": "box", "rectangle": [40, 30, 60, 45]}],
}


@pytest.fixture(scope="module")
def room() -> WorldMap:
    return WorldMap.from_dict(ROOM)


def _consensus(rng: np.random.Generator, center: np.ndarray) -> Consensus:
    E = Ellipsoid.from_axes(center[:2], rng.uniform(0.5, 5.0, 2), rng.uniform(0, math.pi))
    return Consensus(E, AngleInterval(float(center[2]), rng.uniform(0.0, 0.1)))


def test_hypotheses_cover_the_consensus_boundary_and_centre() -> None:
    rng = np.random.default_rng(0)
    cfg = MatchingConfig(rings=(6, 12), n_orientations=3)
    for _ in range(20):
        c = _consensus(rng, np.array([10.0, -5.0, 2.0]))
        H = hypothesis_poses(c, cfg)
        assert H.shape == (cfg.n_hypotheses, 3) == (57, 3)
        assert c.contains(H).all()
        np.testing.assert_allclose(H[0], c.pose)  # the consensus configuration comes first
        q = c.location.quad_form(H[:, :2])
        assert np.sum(np.isclose(q, 1.0)) == 12 * 3  # the outer ring is on the boundary
        assert np.isclose(np.abs(H[:, 2] - c.orientation.center),
                          c.orientation.halfwidth).sum() == 2 * 19  # both arc ends used


def test_score_is_the_documented_robust_distance() -> None:
    rng = np.random.default_rng(1)
    pred = rng.uniform(1, 50, (7, 40))
    meas = rng.uniform(1, 50, 40)
    pred[rng.random(pred.shape) < 0.2] = np.inf
    meas[rng.random(40) < 0.2] = np.inf
    clip = 5.0
    got = score_predictions(pred, meas, clip)
    for j in range(7):  # plain-loop oracle
        terms = []
        for a, b in zip(pred[j], meas, strict=True):
            if np.isfinite(a) and np.isfinite(b):
                terms.append(min(abs(a - b), clip))
            elif np.isfinite(a) or np.isfinite(b):
                terms.append(clip)
        assert got[j] == pytest.approx(np.mean(terms))
    with pytest.raises(ValidationError, match="predicted, measured"):
        score_predictions(pred, meas[:-1], clip)


def test_best_hypothesis_is_the_one_whose_prediction_is_the_scan(room: WorldMap) -> None:
    # a fake predictor: hypothesis j* "predicts" exactly the measured scan
    rng = np.random.default_rng(2)
    beams = LaserSensor(n_beams=72).beam_angles
    cons = Consensus(Ellipsoid.ball([20.0, 20.0], 3.0), AngleInterval(0.3, 0.05))
    cfg = MatchingConfig()
    measured = rng.uniform(5, 40, beams.shape[0])
    j_star = 17

    def fake(poses: np.ndarray, idx: np.ndarray | slice) -> tuple[np.ndarray, np.ndarray]:
        r = np.tile(measured[idx] + 3.0, (poses.shape[0], 1))
        if poses.shape[0] > 1:
            r[j_star] = measured[idx]
        return r, np.zeros(r.shape, dtype=np.int64)

    m = match_scan(cons, measured, beams, fake, segment_table(room),
                   point_error_bound(measured, 0.5, 0.005), cfg)
    assert m.best == j_star
    assert m.scores[j_star] == 0.0
    assert m.matched and m.timings[0] >= 0.0


def test_reachability_exact_for_disks_and_sound_for_ellipses() -> None:
    rng = np.random.default_rng(3)
    for _ in range(1500):
        a, b = rng.uniform(-10, 10, 2), rng.uniform(-10, 10, 2)
        W = rng.uniform(-10, 10, 2)
        r = rng.uniform(0, 2)
        # disk: exactly "distance from W to the segment ≤ R + r" (shapely oracle)
        R = rng.uniform(0.1, 5)
        dist = shapely.LineString([a, b]).distance(shapely.Point(W))
        got = _reachable(W[0], W[1], r, 1 / R**2, 0.0, 1 / R**2, a[0], a[1], b[0], b[1])
        if abs(dist - (R + r)) > 1e-9:
            assert got == (dist <= R + r)
        # ellipse: if a sampled point of E(W, P) ⊕ B(r) is within reach, the test says so
        E = Ellipsoid.from_axes(W, rng.uniform(0.1, 5, 2), rng.uniform(0, math.pi))
        Q = E.information
        got = _reachable(W[0], W[1], r, Q[0, 0], Q[0, 1], Q[1, 1], a[0], a[1], b[0], b[1])
        pts = E.sample(rng, 200, boundary=True)
        seg = shapely.LineString([a, b])
        near = float(shapely.distance(seg, shapely.points(pts)).min()) <= r
        inside = shapely.Polygon(E.boundary_points(64)).intersects(seg)
        if near or inside:
            assert got


def test_gate_flags_corners_outliers_and_unexplained(room: WorldMap) -> None:
    cons = Consensus(Ellipsoid.ball([20.0, 20.0], 2.0), AngleInterval(0.0, 0.02))
    # a point on the box's left face far from corners, one near its corner, one in free space
    targets = np.array([[40.0, 37.5], [40.0, 30.6], [30.0, 30.0]])
    v = targets - cons.location.center
    ranges = np.hypot(v[:, 0], v[:, 1])
    bearings = np.arctan2(v[:, 1], v[:, 0])
    _, hit = cast_scan(room, np.array([20.0, 20.0, 0.0]), bearings, 200.0)
    assigned = hit.copy()
    codes, gates = gate_points(cons, ranges, bearings, assigned, segment_table(room),
                               point_error_bound(ranges, 0.5, 0.005))
    assert codes[0] == PointCode.ACCEPTED
    assert codes[1] == PointCode.AMBIGUOUS
    assert codes[2] == PointCode.UNEXPLAINED
    assert (gates > 2.0).all()


def test_a_beam_without_return_has_no_gate_even_with_a_known_heading(room: WorldMap) -> None:
    """A zero-width arc (chord 0) and an infinite range: the gate is inf, not 0·inf = NaN."""
    cons = Consensus(Ellipsoid.ball([20.0, 20.0], 2.0), AngleInterval(0.0, 0.0))
    ranges = np.array([5.0, np.inf])
    bearings = np.array([0.0, 1.0])
    codes, gates = gate_points(cons, ranges, bearings, np.array([-1, -1]), segment_table(room),
                               point_error_bound(ranges, 0.5, 0.005))
    assert codes[1] == PointCode.NO_RETURN
    assert gates[1] == np.inf and math.isfinite(gates[0]) and gates[0] >= 2.0


def test_config_validation() -> None:
    with pytest.raises(ValidationError, match="rings"):
        MatchingConfig(rings=(0,))
    with pytest.raises(ValidationError, match="n_orientations"):
        MatchingConfig(n_orientations=0)
    with pytest.raises(ValidationError, match="score_clip"):
        MatchingConfig(score_clip=-1.0)
