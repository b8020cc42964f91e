"""The beam-set estimator (setfusion.estimator.beams).

Oracles independent of the code under test: the pose composition ``X ⊕ u`` written out here,
poses on the corners and faces of the boxes and errors on the corners of the declared error
box (the extreme cases of the box lemma), a room rasterized here and scans cast here by exact
ray–wall intersection, with bounded errors and short readings placed by an adversary.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion.errors import ValidationError
from setfusion.estimator.beams import (
    BeamSetConfig,
    BeamSetEstimator,
    BeamStatus,
    merge_boxes,
    propagate_boxes,
)
from setfusion.fusion.qrelaxed import BeamBounds, BeamSet
from setfusion.world.distance import DistanceField
from setfusion.world.odometry import IncrementBounds, OdometryIncrement

RES = 2.0
W, H = 200.0, 120.0
# an L-shaped room with a pillar: no symmetry maps it onto itself
WALLS = [((0, 0), (W, 0)), ((W, 0), (W, 70)), ((W, 70), (120, 70)), ((120, 70), (120, H)),
         ((120, H), (0, H)), ((0, H), (0, 0)),
         ((40, 40), (55, 40)), ((55, 40), (55, 52)), ((55, 52), (40, 52)), ((40, 52), (40, 40))]
BEARINGS = np.radians(-90.0 + np.arange(0, 181, 2))
ODO = IncrementBounds(dx_noise=0.5, dx_scale=0.03, dy_noise=0.5, dy_scale=0.03,
                      dtheta_noise=math.radians(0.5), dtheta_scale=0.03,
                      dtheta_per_inch=math.radians(0.01))


def _free(x, y):
    inside = (x > 0) & (x < W) & (y > 0) & (y < H) & ~((x >= 120) & (y >= 70))
    return inside & ~((x >= 40) & (x <= 55) & (y >= 40) & (y <= 52))


def _field():
    ox, oy = -9.0, -7.0
    u = ox + np.arange(int((W + 18) / RES)) * RES
    v = oy + np.arange(int((H + 14) / RES)) * RES
    U, V = np.meshgrid(u, v)
    occ = np.zeros(U.shape, dtype=bool)
    for (x0, y0), (x1, y1) in WALLS:
        occ |= ((U <= max(x0, x1)) & (min(x0, x1) <= U + RES)
                & (V <= max(y0, y1)) & (min(y0, y1) <= V + RES))
    free = _free(U + RES / 2, V + RES / 2) & ~occ
    return DistanceField(occ, free, RES, (ox, oy), subdivision=2, seeds="cells")


FIELD = _field()


def cast_room(pose):
    """Exact first hit of each beam on the walls (o + r·d = p0 + t·(p1 − p0))."""
    out = np.full(BEARINGS.shape[0], math.inf)
    for k, b in enumerate(BEARINGS):
        a = pose[2] + b
        dx, dy = math.cos(a), math.sin(a)
        for (x0, y0), (x1, y1) in WALLS:
            ex, ey = x1 - x0, y1 - y0
            den = dx * ey - dy * ex
            if den == 0.0:
                continue
            qx, qy = x0 - pose[0], y0 - pose[1]
            r = (qx * ey - qy * ex) / den
            t = (qx * dy - qy * dx) / den
            if r > 0.0 and -1e-12 <= t <= 1.0 + 1e-12:
                out[k] = min(out[k], r)
    return out


E_R = 0.5  # declared range error (in)


def room_scan(pose, rng, n_short=0):
    """Ranges with errors at ±E_R (the adversary's extremes) and ``n_short`` short readings."""
    r = cast_room(pose) + rng.choice([-E_R, E_R], BEARINGS.shape[0])
    if n_short:
        k = rng.choice(BEARINGS.shape[0], n_short, replace=False)
        r[k] = rng.uniform(3.0, 0.5 * r[k])  # people in front of the walls
    return BeamSet.from_ranges(r, BEARINGS, min_range=0.0, max_range=1e4)


def _estimator(q_fraction=0.1, fit_fraction=None):
    """The estimator on the room; by default without the fit test (the q-relaxed set alone)."""
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)  # the walls lie in occupied cells
    return BeamSetEstimator(FIELD, bounds, ODO, BeamSetConfig(
        q_fraction=q_fraction, cell_xy=2.0, fit_fraction=fit_fraction))


def compose(pose, u):
    """X ⊕ u = (p + R(θ)u_xy, θ + u_θ)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * u[0] - s * u[1], pose[1] + s * u[0] + c * u[1],
                     pose[2] + u[2]])


def _in_box(box, pose):
    t = (pose[2] - box[4]) % (2 * math.pi)
    return box[0] <= pose[0] <= box[1] and box[2] <= pose[1] <= box[3] and t <= box[5] - box[4]


# ----------------------------------------------------------------------------- the box lemma
@settings(derandomize=True, max_examples=60, deadline=None)
@given(st.floats(-200, 200), st.floats(-200, 200), st.floats(-math.pi, math.pi),
       st.floats(0.0, 30.0), st.floats(0.0, 30.0), st.floats(0.0, 3.2),
       st.floats(-60, 60), st.floats(-20, 20), st.floats(-1.0, 1.0))
def test_moved_boxes_hold_every_corner_pose_under_every_extreme_error(
        x, y, th, hx, hy, ht, ux, uy, ut):
    box = np.array([[x - hx, x + hx, y - hy, y + hy, th - ht, th + ht]])
    inc = OdometryIncrement(ux, uy, ut)
    moved = propagate_boxes(box, inc, ODO)[0]
    bx, by, bt = ODO.limits(inc)
    thetas = np.linspace(th - ht, th + ht, 9)  # the arc's ends and points between
    for px, py, pt in itertools.product((x - hx, x, x + hx), (y - hy, y + hy), thetas):
        for ex, ey, et in itertools.product((-bx, bx), (-by, 0.0, by), (-bt, bt)):
            new = compose(np.array([px, py, pt]), (ux + ex, uy + ey, ut + et))
            assert _in_box(moved, new), (new, moved)


def test_the_box_lemma_is_tight_for_a_point_box():
    inc = OdometryIncrement(30.0, 0.0, 0.2)
    moved = propagate_boxes(np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]), inc, ODO)[0]
    bx, by, bt = ODO.limits(inc)
    # a point box moves by R(0)u exactly, widened by the error box and nothing else
    assert moved[1] - moved[0] == pytest.approx(2 * bx, rel=1e-9)
    assert moved[3] - moved[2] == pytest.approx(2 * by, rel=1e-9)
    assert moved[5] - moved[4] == pytest.approx(2 * bt, rel=1e-9)
    assert (moved[0] + moved[1]) / 2 == pytest.approx(30.0)


def test_merged_boxes_hold_every_box():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-100, 100, (700, 3))
    hi = lo + rng.uniform(0, 5, (700, 3))
    boxes = np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1], lo[:, 2] / 50, hi[:, 2] / 50], 1)
    merged = merge_boxes(boxes, 64)
    assert merged.shape == (64, 6)
    for b in boxes:
        assert any((m[0] <= b[0]) & (b[1] <= m[1]) & (m[2] <= b[2]) & (b[3] <= m[3])
                   & (m[4] <= b[4]) & (b[5] <= m[5]) for m in merged)
    assert merge_boxes(boxes[:10], 64) is not None and merge_boxes(boxes[:10], 64).shape[0] == 10


# ----------------------------------------------------------------------------- the estimator
POSES = [np.array([30.0, 20.0, 0.3]), np.array([150.0, 35.0, 2.0]),
         np.array([80.0, 95.0, -1.2]), np.array([20.0, 100.0, -0.4])]


@pytest.mark.parametrize("k", range(len(POSES)))
def test_one_scan_keeps_the_pose_under_extreme_errors_and_short_readings(k):
    pose = POSES[k]
    rng = np.random.default_rng(k)
    est = _estimator()
    beams = room_scan(pose, rng, n_short=8)  # q = 9 of 91 beams
    prior = est.initial(pose + np.array([6.0, -5.0, 0.04]), 20.0, 0.1)
    up = est.correct(prior, beams)
    assert up.status is BeamStatus.REDUCED
    assert up.q == 9
    assert up.state.consensus.contains(pose)
    # informative: well inside the 20 in prior
    assert up.state.consensus.max_semi_axis < 8.0
    assert up.state.consensus.orientation.halfwidth < 0.1


def test_tracking_along_a_path_keeps_the_pose_and_the_set_small():
    rng = np.random.default_rng(11)
    est = _estimator()
    path = [np.array([25.0 + 7.0 * i, 20.0 + 3.0 * i, 0.35 + 0.02 * i]) for i in range(12)]
    state = est.initial(path[0], 15.0, 0.1)
    for i, pose in enumerate(path):
        if i:
            c, s = math.cos(path[i - 1][2]), math.sin(path[i - 1][2])
            d = pose[:2] - path[i - 1][:2]
            true = (c * d[0] + s * d[1], -s * d[0] + c * d[1], pose[2] - path[i - 1][2])
            bx, by, bt = ODO.limits(OdometryIncrement(*true))
            # the reported increment errs by the extreme of the declared box
            inc = OdometryIncrement(true[0] - 0.99 * bx, true[1] + 0.99 * by,
                                    true[2] - 0.99 * bt)
            state = est.predict(state, inc)
            assert state.consensus.contains(pose)
        up = est.correct(state, room_scan(pose, rng, n_short=5))
        state = up.state
        assert up.status is BeamStatus.REDUCED
        assert state.consensus.contains(pose), i
        assert state.consensus.max_semi_axis < 8.0


def test_a_prior_that_misses_the_pose_is_reported_empty():
    pose = POSES[1]
    rng = np.random.default_rng(7)
    est = _estimator()
    wrong = est.initial(np.array([40.0, 90.0, -2.0]), 10.0, 0.1)  # far from the pose
    assert not wrong.consensus.contains(pose)
    up = est.correct(wrong, room_scan(pose, rng, n_short=4))
    assert up.status is BeamStatus.EMPTY
    assert up.state is wrong


def test_more_bad_beams_than_q_everywhere_is_reported_empty_and_keeps_the_prediction():
    est = _estimator(q_fraction=0.0)
    pose = POSES[0]
    r = cast_room(pose)
    r[::2] *= 0.5  # half the beams read half their range: nothing fits with q = 0
    beams = BeamSet.from_ranges(r, BEARINGS, min_range=0.0, max_range=1e4)
    prior = est.initial(pose, 10.0, 0.1)
    up = est.correct(prior, beams)
    assert up.status is BeamStatus.EMPTY
    assert up.state is prior


def _true_bad(beams, bounds, pose):
    """Bad beams at ``pose``: #{i : D(eᵢ(X)) > δᵢ}, D by brute force over the field's seeds."""
    from scipy.spatial import cKDTree

    occ = np.argwhere(FIELD.occupied)  # (row, col) of the occupied cells
    s = FIELD.subdivision
    h = FIELD.resolution / s
    sub = (np.arange(s) + 0.5) * h  # the s × s sub-cell centres of each cell
    ox, oy = FIELD.origin
    seeds = np.array([(ox + c * FIELD.resolution + a, oy + r * FIELD.resolution + b)
                      for r, c in occ for a in sub for b in sub])
    v = beams.vectors()
    c, sn = math.cos(pose[2]), math.sin(pose[2])
    e = np.stack([pose[0] + c * v[:, 0] - sn * v[:, 1], pose[1] + sn * v[:, 0] + c * v[:, 1]], 1)
    d, _ = cKDTree(seeds).query(e)
    return int((d > bounds.tolerances(beams.ranges[beams.valid])).sum())


@pytest.mark.parametrize("k", [2, 7])
def test_a_scan_that_fits_no_pose_well_is_not_fused(k):
    """7 bad beams of 91: within q = 9, beyond m = 4 (fit_fraction 0.05): not fused."""
    pose = POSES[0]
    rng = np.random.default_rng(20 + k)
    beams = room_scan(pose, rng, n_short=k)
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)
    assert _true_bad(beams, bounds, pose) == k  # every short reading ends in the free space
    prior = _estimator().initial(pose + np.array([4.0, -3.0, 0.03]), 15.0, 0.1)
    loose = _estimator().correct(prior, beams)  # no fit test: the q-relaxed set
    assert loose.status is BeamStatus.REDUCED and loose.state.consensus.contains(pose)
    up = _estimator(fit_fraction=0.05).correct(prior, beams)
    assert up.q == 9
    if k > 4:
        assert up.status is BeamStatus.UNRELIABLE and up.state is prior
    else:
        assert up.status is BeamStatus.REDUCED
        assert up.state.consensus.location.shape.tolist() == \
            loose.state.consensus.location.shape.tolist()  # the same set as without the test


def test_no_valid_beam_leaves_the_set_unchanged():
    est = _estimator()
    prior = est.initial(POSES[0], 10.0, 0.1)
    beams = BeamSet.from_ranges(np.full(BEARINGS.shape[0], 1e5), BEARINGS, min_range=0.0,
                                max_range=1e4)
    up = est.correct(prior, beams)
    assert up.status is BeamStatus.UNCHANGED and up.state is prior


def test_bad_settings_name_the_setting():
    with pytest.raises(ValidationError, match="q_fraction"):
        BeamSetConfig(q_fraction=1.0)
    with pytest.raises(ValidationError, match="max_evaluations"):
        BeamSetConfig(max_evaluations=0)
    with pytest.raises(ValidationError, match="min_xy"):
        BeamSetConfig(min_xy=-1.0)
    with pytest.raises(ValidationError, match=r"fit_fraction: expected None or a number in "
                                              r"\[0, 1\), found -0.1"):
        BeamSetConfig(fit_fraction=-0.1)


def test_a_box_whose_heading_grows_past_the_circle_becomes_the_circle():
    wide = np.array([[0.0, 1.0, 0.0, 1.0, 0.3 - 3.1, 0.3 + 3.1]])  # ±3.1 rad, then + b_θ
    inc = OdometryIncrement(10.0, 0.0, 0.0)
    big = IncrementBounds(dtheta_noise=0.2)
    moved = propagate_boxes(wide, inc, big)
    width = moved[0, 5] - moved[0, 4]
    assert width <= 2 * math.pi and width == pytest.approx(2 * math.pi)
    # every heading is held, and the bound of the boxes accepts them (widths ≤ 2π)
    for th in np.linspace(-math.pi, math.pi, 13):
        assert _in_box(moved[0], np.array([moved[0, 0], moved[0, 2], th]))
    merged = merge_boxes(np.concatenate([moved, moved + np.array([5, 5, 5, 5, 0.7, 0.7])]), 1)
    assert merged[0, 5] - merged[0, 4] <= 2 * math.pi
    est = _estimator()
    state = est.predict(est.initial_global(), inc)
    assert state.cells is not None
    assert state.cells.live.any(axis=(0, 1)).all()  # every heading cell is still live


def _corridor_field(width: float = 30.0, length: float = 400.0) -> DistanceField:
    """Two parallel walls y = 0 and y = width, |x| ≤ length/2, rasterized here."""
    ox, oy = -length / 2 - 6.0, -6.0
    u = ox + np.arange(int((length + 12) / RES)) * RES
    v = oy + np.arange(int((width + 12) / RES)) * RES
    U, V = np.meshgrid(u, v)
    occ = ((V <= 0.0) & (V + RES >= 0.0)) | ((V <= width) & (V + RES >= width))
    free = (V + RES / 2 > 0.0) & (V + RES / 2 < width) & ~occ
    return DistanceField(occ, free, RES, (ox, oy), subdivision=2, seeds="cells")


def test_a_scan_across_a_corridor_does_not_lengthen_the_set_along_it():
    # beams reach the two side walls only (max range 60 in): the scan fixes y and the heading,
    # not x. The paving's bound of the prior's disk cut across the corridor is ~√2 longer
    # along it than the disk; the set after the scan keeps the disk's extent (the pencil of
    # the bound and X̃), and holds the pose.
    field = _corridor_field()
    bounds = BeamBounds(E_R, 0.0, field.seed_gap)
    est = BeamSetEstimator(field, bounds, ODO, BeamSetConfig(q_fraction=0.0))
    pose = np.array([0.0, 15.0, 0.05])
    a = pose[2] + BEARINGS
    with np.errstate(divide="ignore"):
        r = np.where(np.sin(a) > 0, (30.0 - 15.0) / np.sin(a), 15.0 / -np.sin(a))
    r = np.where(np.isfinite(r) & (r > 0), r, np.inf) + E_R * np.where(BEARINGS > 0, 1.0, -1.0)
    beams = BeamSet.from_ranges(r, BEARINGS, min_range=0.0, max_range=60.0)
    state = est.initial(pose, 20.0, math.radians(3.0))
    up = est.correct(state, beams)
    assert up.status is BeamStatus.REDUCED
    c = up.state.consensus
    assert c.contains(pose)
    assert c.max_semi_axis <= 1.1 * 20.0  # the smaller-area choice kept ~√2·20 = 28 in
    assert c.location.area < state.consensus.location.area  # and the scan still reduced it
