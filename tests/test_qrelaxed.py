"""The q-relaxed beam set and its paving (setfusion.fusion.qrelaxed).

Oracles, all independent of the code under test: rooms made of axis-aligned walls, rasterized
here (a cell is occupied when its closed square meets a wall), scans cast here by exact
ray–segment intersection, the map error measured by brute force over the seeds, the bound's
containment checked in exact rational arithmetic, the smallest arc and the components by brute
force, the prior ellipse by a bounded minimization.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from setfusion.errors import ShapeError, ValidationError
from setfusion.fusion.qrelaxed import (
    BeamBounds,
    BeamSet,
    BoxKind,
    PavingConfig,
    PavingStatus,
    bad_beam_bounds,
    cluster_boxes,
    global_box,
    paving_bound,
    q_from_fraction,
    qrelaxed_paving,
    search_box,
)
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world.distance import DistanceField

RES = 2.0  # inches per cell
W, H = 160.0, 100.0  # the rectangular room [0, W] x [0, H]
RECT = [((0, 0), (W, 0)), ((W, 0), (W, H)), ((W, H), (0, H)), ((0, H), (0, 0))]
# an L: the rectangle without its top-right corner [90, W] x [55, H]
ELL = [((0, 0), (W, 0)), ((W, 0), (W, 55)), ((W, 55), (90, 55)), ((90, 55), (90, H)),
       ((90, H), (0, H)), ((0, H), (0, 0))]
BEARINGS = np.radians(-90.0 + np.arange(180))
MOUNT = (4.0, -1.0, 0.05)


def _inside(walls, x, y):
    """Strictly inside the room (the rectangle, or the L)."""
    inside = (x > 0) & (x < W) & (y > 0) & (y < H)
    if walls is ELL:
        inside &= ~((x >= 90) & (y >= 55))
    return inside


def _grid(walls, *, subdivision=1, seeds="centres"):
    """Rasterize: occupied = cells whose closed square meets a wall; free = centres inside."""
    ox, oy = -11.0, -9.0  # not aligned with the walls
    nc, nr = int((W + 22) / RES), int((H + 20) / RES)
    u = ox + np.arange(nc) * RES  # lower-left corners
    v = oy + np.arange(nr) * RES
    U, V = np.meshgrid(u, v)  # row 0 lowest
    occ = np.zeros(U.shape, dtype=bool)
    for (x0, y0), (x1, y1) in walls:
        occ |= ((U <= max(x0, x1)) & (min(x0, x1) <= U + RES)
                & (V <= max(y0, y1)) & (min(y0, y1) <= V + RES))
    free = _inside(walls, U + RES / 2, V + RES / 2) & ~occ
    return DistanceField(occ, free, RES, (ox, oy), subdivision=subdivision, seeds=seeds)


def _seed_points(field):
    r, c = np.nonzero(field.occupied)
    s = field.subdivision if field.seeds == "cells" else 1
    k = (np.arange(s) + 0.5) / s if s > 1 else np.array([0.5])
    u = (c[:, None, None] + k[None, None, :] + 0 * k[None, :, None]).ravel() * RES
    v = (r[:, None, None] + k[None, :, None] + 0 * k[None, None, :]).ravel() * RES
    return np.stack([field.origin[0] + u, field.origin[1] + v], axis=1)


def _cast(walls, x, y, angles):
    """Exact first hit of rays from (x, y) on the walls: o + r·d = p0 + t·(p1 − p0)."""
    out = np.full(angles.shape[0], math.inf)
    for k, a in enumerate(angles):
        dx, dy = math.cos(a), math.sin(a)
        for (x0, y0), (x1, y1) in walls:
            ex, ey = x1 - x0, y1 - y0
            den = dx * ey - dy * ex
            if den == 0.0:
                continue
            qx, qy = x0 - x, y0 - y
            r = (qx * ey - qy * ex) / den
            t = (qx * dy - qy * dx) / den
            if r > 0.0 and -1e-12 <= t <= 1.0 + 1e-12:
                out[k] = min(out[k], r)
    return out


def _sensor(pose):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (pose[0] + c * MOUNT[0] - s * MOUNT[1], pose[1] + s * MOUNT[0] + c * MOUNT[1],
            pose[2] + MOUNT[2])


def _scan(walls, pose, bearings):
    sx, sy, st_ = _sensor(pose)
    return _cast(walls, sx, sy, st_ + bearings), (sx, sy, st_)


def _surface_error(field, sensor, ranges, bearings):
    """max over beams of the distance from the true surface point to the nearest seed."""
    sx, sy, st_ = sensor
    pts = np.stack([sx + ranges * np.cos(st_ + bearings), sy + ranges * np.sin(st_ + bearings)], 1)
    seeds = _seed_points(field)
    d = np.sqrt(((pts[:, None, :] - seeds[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    return float(d.max())


FIELDS: dict[tuple[str, int, str], DistanceField] = {}


def _field(room, subdivision=1, seeds="centres"):
    key = (room, subdivision, seeds)
    if key not in FIELDS:
        FIELDS[key] = _grid(RECT if room == "rect" else ELL, subdivision=subdivision, seeds=seeds)
    return FIELDS[key]


def _inside_form(E, p):
    """(p − c)ᵀP⁻¹(p − c) in exact rational arithmetic (2-D adjugate)."""
    c = [Fraction(float(v)) for v in E.center]
    P = [[Fraction(float(E.shape[i, j])) for j in range(2)] for i in range(2)]
    det = P[0][0] * P[1][1] - P[0][1] * P[1][0]
    d = [Fraction(float(p[0])) - c[0], Fraction(float(p[1])) - c[1]]
    return (P[1][1] * d[0] * d[0] - 2 * P[0][1] * d[0] * d[1] + P[0][0] * d[1] * d[1]) / det


def _assert_holds(result, pose):
    assert result.status is not PavingStatus.EMPTY
    assert result.contains(pose)
    bound = result.bound()
    assert _inside_form(bound.location, pose[:2]) <= 1
    assert bound.orientation.contains(pose[2], tol=0.0)


# ----------------------------------------------------------------------------- soundness
@st.composite
def _cases(draw):
    room = draw(st.sampled_from(["rect", "ell"]))
    walls = RECT if room == "rect" else ELL
    while True:
        x = draw(st.floats(15.0, W - 15.0))
        y = draw(st.floats(15.0, H - 15.0))
        if _inside(walls, np.array(x - 12), np.array(y - 12)) and _inside(
                walls, np.array(x + 12), np.array(y + 12)):
            break
    theta = draw(st.floats(-math.pi, math.pi))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    return room, np.array([x, y, theta]), rng


@settings(max_examples=25, deadline=None, derandomize=True)
@given(_cases(), st.sampled_from([(1, "centres"), (3, "cells")]),
       st.sampled_from(["all", "hull"]), st.integers(0, 12))
def test_the_true_pose_survives_extreme_errors_and_outliers(case, grid, refine, q):
    room, pose, rng = case
    field = _field(room, *grid)
    e_r, e_b = 1.5, math.radians(0.5)
    tilt = rng.choice([-1.0, 1.0], BEARINGS.shape[0])  # the bearing errors at their extremes
    true_bearings = BEARINGS + tilt * e_b  # the scan reports BEARINGS
    r_true, sensor = _scan(RECT if room == "rect" else ELL, pose, true_bearings)
    ranges = r_true + rng.choice([-1.0, 1.0], r_true.shape[0]) * e_r  # range errors at ±e_r
    eps = _surface_error(field, sensor, r_true, true_bearings)  # the tightest true map error
    people = rng.choice(BEARINGS.shape[0], q, replace=False)
    ranges[people] = rng.uniform(0.0, r_true[people])  # arbitrary short readings
    gone = rng.choice(BEARINGS.shape[0], 5, replace=False)
    ranges[gone] = math.inf  # no return
    beams = BeamSet.from_ranges(ranges, BEARINGS, min_range=0.0, max_range=1e4, mount=MOUNT)
    offset = rng.uniform(-7.0, 7.0, 3) * np.array([1.0, 1.0, math.radians(0.5)])
    prior = Ellipsoid.ball(pose[:2] + offset[:2], 15.0)
    box = search_box(prior, AngleInterval(pose[2] + offset[2], math.radians(6)))
    res = qrelaxed_paving(field, beams, BeamBounds(e_r, e_b, eps), q, box, prior=prior,
                          config=PavingConfig(min_xy=2.0, refine=refine))
    _assert_holds(res, pose)


def _counts(field, beams, bounds, poses):
    """#{valid i : D(eᵢ(X)) > δᵢ} at each pose, D by a k-d tree over the seeds (brute force)."""
    from scipy.spatial import cKDTree

    v = beams.vectors()
    delta = bounds.tolerances(beams.ranges[beams.valid])
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    ex = poses[:, :1] + c[:, None] * v[:, 0] - s[:, None] * v[:, 1]  # eᵢ(X) = t + R(θ)vᵢ
    ey = poses[:, 1:2] + s[:, None] * v[:, 0] + c[:, None] * v[:, 1]
    d, _ = cKDTree(_seed_points(field)).query(np.stack([ex.ravel(), ey.ravel()], axis=1))
    return (d.reshape(ex.shape) > delta).sum(axis=1)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(_cases(), st.sampled_from([(1, "centres"), (3, "cells")]),
       st.sampled_from(["all", "hull"]), st.lists(st.booleans(), min_size=3, max_size=3))
def test_every_sampled_pose_of_the_set_is_in_the_paving(case, grid, refine, on_face):
    room, pose, rng = case
    walls = RECT if room == "rect" else ELL
    field = _field(room, *grid)
    r_true, sensor = _scan(walls, pose, BEARINGS[::2])
    e_r = 1.0
    ranges = r_true + e_r  # every reading e_r long: the endpoints beyond the walls
    eps = _surface_error(field, sensor, r_true, BEARINGS[::2])  # tight: the worst beam at δ
    ranges[rng.choice(r_true.shape[0], 4, replace=False)] = rng.uniform(2.0, 20.0, 4)
    beams = BeamSet(ranges, BEARINGS[::2], np.isfinite(ranges), MOUNT)
    bounds = BeamBounds(e_r, 0.0, eps)
    half = rng.uniform(0.5, 1.0, 3) * np.array([12.0, 12.0, 0.3])  # big heading widths too
    side = rng.choice([-1.0, 1.0], 3)
    shift = np.where(on_face, side, rng.uniform(-0.5, 0.5, 3))  # the pose on a face, or inside
    centre = pose + shift * half
    box = np.array([centre[0] - half[0], centre[0] + half[0], centre[1] - half[1],
                    centre[1] + half[1], centre[2] - half[2], centre[2] + half[2]])
    box[[0, 2, 4]] = np.minimum(box[[0, 2, 4]], pose)  # rounding: keep the pose in the box
    box[[1, 3, 5]] = np.maximum(box[[1, 3, 5]], pose)
    poses = np.concatenate([pose[None, :], centre + rng.uniform(-1, 1, (300, 3)) * half])
    counts = _counts(field, beams, bounds, poses)
    q = int(counts[0])  # the true pose is in S_q (the 4 short readings at most)
    assert q <= 4
    one = qrelaxed_paving(field, beams, bounds, q, box,
                          config=PavingConfig(max_evaluations=1, free_space=False))
    assert one.status is not PavingStatus.EMPTY  # the box holds poses of S_q
    res = qrelaxed_paving(field, beams, bounds, q, box,
                          config=PavingConfig(min_xy=1.0, free_space=False, refine=refine))
    members = poses[counts <= q]
    bound = res.bound()
    for p in members:
        assert res.contains(p, tol=0.0)
        assert _inside_form(bound.location, p[:2]) <= 1
        assert bound.orientation.contains(p[2], tol=0.0)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(_cases(), st.sampled_from([(1, "centres"), (3, "cells")]),
       st.sampled_from(["all", "hull"]), st.integers(0, 6))
def test_the_best_pose_has_at_most_the_fewest_bad_beams_reported(case, grid, refine, k):
    """The pose the paving reports as fitting best: its true count (brute force) is within."""
    room, pose, rng = case
    walls = RECT if room == "rect" else ELL
    field = _field(room, *grid)
    r_true, sensor = _scan(walls, pose, BEARINGS[::2])
    e_r = 1.0
    ranges = r_true + rng.choice([-1.0, 1.0], r_true.shape[0]) * e_r
    eps = _surface_error(field, sensor, r_true, BEARINGS[::2])
    if k:
        ranges[rng.choice(r_true.shape[0], k, replace=False)] = rng.uniform(2.0, 20.0, k)
    beams = BeamSet(ranges, BEARINGS[::2], np.isfinite(ranges), MOUNT)
    bounds = BeamBounds(e_r, 0.0, eps + 1.5)  # a margin: poses near the truth certify
    prior = Ellipsoid.ball(pose[:2] + rng.uniform(-5.0, 5.0, 2), 14.0)
    box = search_box(prior, AngleInterval(pose[2] + rng.uniform(-0.05, 0.05), 0.12))[0]
    q = k + 3
    res = qrelaxed_paving(field, beams, bounds, q, box, prior=prior,
                          config=PavingConfig(min_xy=2.0, refine=refine))
    truth = int(_counts(field, beams, bounds, pose[None, :])[0])
    assert truth <= k  # the short readings at most
    assert res.fewest_bad is not None and res.best_pose is not None
    best = res.best_pose
    assert int(_counts(field, beams, bounds, best[None, :])[0]) <= res.fewest_bad <= q
    assert box[0] <= best[0] <= box[1] and box[2] <= best[1] <= box[3]
    assert box[4] <= best[2] <= box[5]
    assert _inside_form(prior, best[:2]) <= 1  # in the prior
    assert res.contains(best, tol=0.0)  # in a kept box
    # a pose with that many bad beams exists: the paving at that q is not empty
    again = qrelaxed_paving(field, beams, bounds, res.fewest_bad, box, prior=prior,
                            config=PavingConfig(min_xy=2.0, refine=refine))
    assert again.status is not PavingStatus.EMPTY


@pytest.mark.parametrize("grid", [(1, "centres"), (3, "cells")])
def test_bad_beam_bounds_are_at_least_the_true_counts(grid):
    """Against the brute-force count at poses near the truth and far from it."""
    rng = np.random.default_rng(41)
    field = _field("ell", *grid)
    pose = np.array([45.0, 40.0, 0.4])
    r_true, sensor = _scan(ELL, pose, BEARINGS)
    ranges = r_true + rng.choice([-1.0, 1.0], r_true.shape[0])
    ranges[rng.choice(r_true.shape[0], 9, replace=False)] = rng.uniform(2.0, 20.0, 9)
    beams = BeamSet(ranges, BEARINGS, np.isfinite(ranges), MOUNT)
    # a margin above the looseness of the lattice (1.41 in for 2 in cells, centres)
    bounds = BeamBounds(1.0, 0.0, _surface_error(field, sensor, r_true, BEARINGS) + 2.0)
    poses = np.concatenate([pose[None, :], pose + rng.uniform(-1, 1, (400, 3))
                            * np.array([20.0, 20.0, 0.3])])
    got = bad_beam_bounds(field, beams, bounds, poses)
    exact = _counts(field, beams, bounds, poses)
    assert got.dtype == np.int64 and got.shape == (401,)
    assert np.all(got >= exact)  # an upper bound, everywhere
    assert got[0] == exact[0] == 9  # at the truth: the short readings, no more
    # elsewhere loose only by the beams near their bound (the lattice's looseness)
    assert np.median(got - exact) <= 0.05 * beams.n_valid
    assert bad_beam_bounds(field, beams, bounds, np.zeros((0, 3))).shape == (0,)
    with pytest.raises(ShapeError, match="poses"):
        bad_beam_bounds(field, beams, bounds, np.zeros((2, 2)))


def test_a_pose_on_the_prior_ellipse_is_kept():
    field = _field("rect")
    pose = np.array([70.0, 45.0, 1.0])
    r_true, _ = _scan(RECT, pose, BEARINGS)
    beams = BeamSet(r_true, BEARINGS, np.isfinite(r_true), MOUNT)
    P = np.array([[40.0, -15.0], [-15.0, 12.0]])
    u = np.linalg.cholesky(P) @ np.array([0.6, -0.8]) * (1 - 1e-13)  # from c to the boundary
    prior = Ellipsoid(pose[:2] - u, P)
    form = _inside_form(prior, pose[:2])
    assert 1 - 1e-11 <= form <= 1  # the pose is on the boundary (and inside, exactly)
    box = search_box(prior, AngleInterval(pose[2], 0.05))
    res = qrelaxed_paving(field, beams, BeamBounds(1.0, 0.0, field.seed_gap), 180, box,
                          prior=prior, config=PavingConfig(min_xy=0.25))
    assert res.contains(pose, tol=0.0)
    a = np.linspace(0.0, 2 * math.pi, 500, endpoint=False)  # the whole boundary, just inside
    rim = prior.center + (1 - 1e-9) * np.stack([np.cos(a), np.sin(a)], 1) @ np.linalg.cholesky(
        P).T
    for p in rim:
        assert res.contains([p[0], p[1], pose[2]], tol=0.0)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(_cases())
def test_a_pose_exactly_on_the_consistency_boundary_is_kept(case):
    room, pose, rng = case
    field = _field(room)
    r_true, sensor = _scan(RECT if room == "rect" else ELL, pose, BEARINGS)
    eps = _surface_error(field, sensor, r_true, BEARINGS)  # = max D(eᵢ(X*)): one beam at δᵢ
    beams = BeamSet(r_true, BEARINGS, np.isfinite(r_true), MOUNT)
    box = np.array([pose[0] - 4.3, pose[0] + 3.1, pose[1] - 2.2, pose[1] + 5.0, pose[2] - 0.03,
                    pose[2] + 0.02])
    res = qrelaxed_paving(field, beams, BeamBounds(0.0, 0.0, eps), 0, box,
                          config=PavingConfig(min_xy=0.5, free_space=bool(rng.integers(2))))
    _assert_holds(res, pose)


def test_global_search_keeps_the_true_pose_among_several_places():
    field = _field("rect", 3, "cells")
    pose = np.array([52.0, 33.0, 0.4])
    rng = np.random.default_rng(5)
    r_true, _ = _scan(RECT, pose, BEARINGS)
    ranges = r_true + rng.uniform(-0.5, 0.5, r_true.shape[0])
    people = rng.choice(180, 6, replace=False)
    ranges[people] = rng.uniform(5.0, 30.0, 6)
    beams = BeamSet.from_ranges(ranges, BEARINGS, min_range=0.0, max_range=1e4, mount=MOUNT)
    bounds = BeamBounds(0.5, 0.0, field.seed_gap)
    res = qrelaxed_paving(field, beams, bounds, 6, global_box(field),
                          config=PavingConfig(min_xy=2.0, min_theta=math.radians(1.0)))
    assert res.status is PavingStatus.REDUCED
    _assert_holds(res, pose)
    clusters = res.clusters()
    # the room's half-turn about its centre maps the robot (sensor and all) to this pose
    mirror = np.array([W - pose[0], H - pose[1], pose[2] + math.pi])
    assert len(clusters) >= 2
    holding = [k for k, c in enumerate(clusters) if _box_holds(c.boxes, pose)]
    mirrored = [k for k, c in enumerate(clusters) if _box_holds(c.boxes, mirror)]
    assert len(holding) == 1 and len(mirrored) == 1 and holding != mirrored
    for k in (holding[0], mirrored[0]):
        b = clusters[k].bound()
        assert float(np.sqrt(np.linalg.eigvalsh(b.location.shape)).max()) <= 6.0
        assert b.orientation.halfwidth <= math.radians(5.0)


def _box_holds(boxes, pose):
    t = pose[2] + 2 * math.pi * np.ceil((boxes[:, 4] - pose[2]) / (2 * math.pi))
    return bool(np.any((boxes[:, 0] <= pose[0]) & (pose[0] <= boxes[:, 1]) & (boxes[:, 2]
                       <= pose[1]) & (pose[1] <= boxes[:, 3]) & (t <= boxes[:, 5])))


def test_more_outliers_than_q_give_a_well_formed_result():
    field = _field("rect")
    pose = np.array([70.0, 40.0, 0.2])
    r_true, _ = _scan(RECT, pose, BEARINGS)
    ranges = r_true.copy()
    ranges[::3] = 3.0  # 60 people, q = 2
    beams = BeamSet.from_ranges(ranges, BEARINGS, min_range=0.0, max_range=1e4, mount=MOUNT)
    box = search_box(Ellipsoid.ball(pose[:2], 10.0), AngleInterval(pose[2], 0.05))
    res = qrelaxed_paving(field, beams, BeamBounds(0.5, 0.0, field.seed_gap), 2, box)
    assert isinstance(res.status, PavingStatus)
    assert (res.status is PavingStatus.EMPTY) == (res.kept == 0)
    assert res.boxes.shape == (res.kept, 6) and res.kinds.shape == (res.kept,)
    assert res.q == 2 and res.n_valid == 180 and res.seconds > 0.0
    assert res.discarded <= res.evaluations
    if res.status is PavingStatus.EMPTY:
        assert res.bound() is None and not res.contains(pose) and res.clusters() == []


# ------------------------------------------------------------------------- informativeness
def test_exact_data_with_q_zero_give_a_small_set():
    field = _field("rect", 3, "cells")
    pose = np.array([40.0, 50.0, 0.1])  # facing the far wall: three walls in view
    r_true, _ = _scan(RECT, pose, BEARINGS)
    beams = BeamSet(r_true, BEARINGS, np.isfinite(r_true), MOUNT)
    prior = Ellipsoid.ball(pose[:2] + 3.0, 20.0)
    box = search_box(prior, AngleInterval(pose[2] - 0.02, math.radians(5)))
    for refine in ("all", "hull"):
        res = qrelaxed_paving(field, beams, BeamBounds(0.25, 0.0, field.seed_gap), 0, box,
                              prior=prior, config=PavingConfig(min_xy=0.5, refine=refine))
        _assert_holds(res, pose)
        b = res.bound()
        assert float(np.sqrt(np.linalg.eigvalsh(b.location.shape)).max()) <= 4.0
        assert b.orientation.halfwidth <= math.radians(2.0)


def test_hull_refinement_gives_the_bound_of_full_refinement():
    field = _field("ell")
    pose = np.array([45.0, 40.0, -0.6])
    rng = np.random.default_rng(2)
    r_true, _ = _scan(ELL, pose, BEARINGS)
    ranges = r_true + rng.uniform(-1.0, 1.0, 180)
    ranges[rng.choice(180, 10, replace=False)] = 12.0
    beams = BeamSet(ranges, BEARINGS, np.isfinite(ranges), MOUNT)
    prior = Ellipsoid.ball(pose[:2], 15.0)
    box = search_box(prior, AngleInterval(pose[2], math.radians(4)))
    out = {}
    for refine in ("all", "hull"):
        out[refine] = qrelaxed_paving(field, beams, BeamBounds(3.0, 0.0, field.seed_gap), 36,
                                      box, prior=prior, config=PavingConfig(refine=refine))
    full, hull = out["all"], out["hull"]
    assert (hull.kinds == BoxKind.INTERIOR).any() and hull.evaluations < full.evaluations
    bf, bh = full.bound(), hull.bound()
    np.testing.assert_allclose(bh.location.center, bf.location.center, atol=1e-3)
    np.testing.assert_allclose(bh.location.shape, bf.location.shape, rtol=1e-3, atol=1e-3)
    assert bh.orientation.center == pytest.approx(bf.orientation.center, abs=1e-12)
    assert bh.orientation.halfwidth == pytest.approx(bf.orientation.halfwidth, abs=1e-12)


# ----------------------------------------------------------------------------- priors, budget
def test_the_budget_keeps_the_true_pose():
    field = _field("rect")
    pose = np.array([100.0, 60.0, 2.5])
    r_true, _ = _scan(RECT, pose, BEARINGS)
    beams = BeamSet(r_true + 0.9, BEARINGS, np.isfinite(r_true), MOUNT)
    box = search_box(Ellipsoid.ball(pose[:2] - 4.0, 18.0), AngleInterval(pose[2], 0.1))
    for budget in (1, 7, 60, 400):
        res = qrelaxed_paving(field, beams, BeamBounds(1.0, 0.0, field.seed_gap), 3, box,
                              config=PavingConfig(max_evaluations=budget))
        assert res.status is PavingStatus.BUDGET_EXHAUSTED
        assert res.evaluations == budget and (res.kinds == BoxKind.UNRESOLVED).any()
        _assert_holds(res, pose)


def test_boxes_outside_the_prior_ellipse_or_the_free_space_are_discarded():
    field = _field("rect")
    pose = np.array([30.0, 30.0, 0.0])
    r_true, _ = _scan(RECT, pose, BEARINGS)
    beams = BeamSet(r_true, BEARINGS, np.isfinite(r_true), MOUNT)
    bounds = BeamBounds(1.0, 0.0, field.seed_gap)
    prior = Ellipsoid(pose[:2] + [2.0, -1.0], [[60.0, 25.0], [25.0, 20.0]])  # a tilted ellipse
    res = qrelaxed_paving(field, beams, bounds, 180, search_box(prior, AngleInterval(0.0, 0.1)),
                          prior=prior, config=PavingConfig(min_xy=1.5))
    A = prior.information
    for b in res.boxes:  # every kept box meets the ellipse: min of the form over it <= 1
        f = minimize(lambda p: (p - prior.center) @ A @ (p - prior.center), x0=[
            0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])], bounds=[(b[0], b[1]), (b[2], b[3])])
        assert f.fun <= 1.0 + 1e-6
    outside = np.array([-10.0, -5.0, -8.0, -4.0, -0.1, 0.1])  # beyond the walls, on the grid
    assert qrelaxed_paving(field, beams, bounds, 180, outside).status is PavingStatus.EMPTY
    kept = qrelaxed_paving(field, beams, bounds, 180, outside,
                           config=PavingConfig(free_space=False))
    assert kept.status is PavingStatus.REDUCED  # q = all beams: only the prior can discard


# ----------------------------------------------------------------------------- the bound
def test_the_box_bound_of_the_lemma():
    rng = np.random.default_rng(9)
    for _ in range(200):
        c = rng.uniform(-50, 50, 3)
        h = rng.uniform(0, 10, 3) * np.array([1, 1, 0.3])
        v = rng.uniform(-300, 300, 2)
        rbox = math.hypot(h[0], h[1]) + 2 * math.sin(h[2] / 2) * math.hypot(*v)
        X = c + rng.uniform(-1, 1, (50, 3)) * h
        X[:8] = c + np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]) * h

        def e(x, v=v):
            return x[:2] + np.array([[math.cos(x[2]), -math.sin(x[2])],
                                     [math.sin(x[2]), math.cos(x[2])]]) @ v

        assert max(np.linalg.norm(e(x) - e(c)) for x in X) <= rbox * (1 + 1e-12) + 1e-12


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(0, 2**31), st.integers(1, 40))
def test_the_ellipse_holds_every_corner_and_the_arc_every_heading(seed, k):
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-20, 20, (k, 3)) * np.array([1.0, 1.0, 0.2])
    lo[:, 2] += rng.choice([0.0, math.pi - 0.1, 7.0])  # near ±π and far lifts too
    wid = rng.uniform(0.1, 3.0, (k, 3)) * np.array([1.0, 1.0, 0.05])
    boxes = np.stack([lo[:, 0], lo[:, 0] + wid[:, 0], lo[:, 1], lo[:, 1] + wid[:, 1], lo[:, 2],
                      lo[:, 2] + wid[:, 2]], axis=1)
    b = paving_bound(boxes)
    for x in (0, 1):
        for y in (2, 3):
            for p in boxes[:, [x, y]]:
                assert _inside_form(b.location, p) <= 1
    for t in np.concatenate([boxes[:, 4], boxes[:, 5], (boxes[:, 4] + boxes[:, 5]) / 2]):
        assert b.orientation.contains(t, tol=0.0)
    # smallest: brute force over the intervals' starts
    a = np.mod(boxes[:, 4], 2 * math.pi)
    w = boxes[:, 5] - boxes[:, 4]
    best = min(float(np.max(np.mod(a - s, 2 * math.pi) + w)) for s in a)
    assert b.orientation.width == pytest.approx(min(best, 2 * math.pi), abs=1e-9)


def test_clusters_match_a_brute_force_union_find():
    rng = np.random.default_rng(4)
    centres = rng.uniform(0, 60, (120, 3)) * np.array([1, 1, 0.1]) + [0, 0, 2.9]
    half = rng.uniform(0.2, 2.0, (120, 3)) * np.array([1, 1, 0.05])
    boxes = np.stack([centres[:, 0] - half[:, 0], centres[:, 0] + half[:, 0],
                      centres[:, 1] - half[:, 1], centres[:, 1] + half[:, 1],
                      centres[:, 2] - half[:, 2], centres[:, 2] + half[:, 2]], axis=1)
    gx, gt = 1.0, 0.02
    parent = list(range(120))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(120):
        for j in range(i + 1, 120):
            d = abs((centres[j, 2] - centres[i, 2] + math.pi) % (2 * math.pi) - math.pi)
            if (abs(centres[i, 0] - centres[j, 0]) <= half[i, 0] + half[j, 0] + gx
                    and abs(centres[i, 1] - centres[j, 1]) <= half[i, 1] + half[j, 1] + gx
                    and d <= half[i, 2] + half[j, 2] + gt):
                parent[root(i)] = root(j)
    truth = sorted(sorted(k for k in range(120) if root(k) == r) for r in {root(k)
                                                                           for k in range(120)})
    got = sorted(sorted(c.indices.tolist()) for c in cluster_boxes(boxes, gap_xy=gx,
                                                                   gap_theta=gt))
    assert got == truth and len(truth) > 3
    sizes = [len(c.indices) for c in cluster_boxes(boxes, gap_xy=gx, gap_theta=gt)]
    assert sizes == sorted(sizes, reverse=True)
    wrap = np.array([[0, 1, 0, 1, math.pi - 0.01, math.pi], [0, 1, 0, 1, -math.pi - 1e-3, -3.1]])
    assert len(cluster_boxes(wrap, gap_xy=0.0, gap_theta=0.0)) == 1  # they meet across ±π
    wrap[1, 4:] += 0.01
    assert len(cluster_boxes(wrap, gap_xy=0.0, gap_theta=0.0)) == 2
    assert cluster_boxes(np.empty((0, 6))) == []


# ----------------------------------------------------------------------------- inputs
def test_q_from_a_fraction_is_the_floor():
    assert q_from_fraction(0.2, 180) == 36
    assert q_from_fraction(0.2, 179) == 35
    assert q_from_fraction(0.0, 10) == 0 and q_from_fraction(1.0, 7) == 7
    with pytest.raises(ValidationError, match="fraction: expected a number in"):
        q_from_fraction(1.5, 10)
    with pytest.raises(ValidationError, match="n_valid: expected an integer"):
        q_from_fraction(0.1, -1)


def test_the_validity_mask_from_the_sensor_limits():
    b = BeamSet.from_ranges([1.0, math.nan, math.inf, 0.05, 80.0, 79.9], np.zeros(6),
                            min_range=0.1, max_range=80.0)
    assert b.valid.tolist() == [True, False, False, False, False, True] and b.n_valid == 2
    assert b.vectors().shape == (2, 2)


def test_bad_inputs_name_the_argument():
    field = _field("rect")
    ok = BeamSet(np.ones(3), np.zeros(3), np.ones(3, dtype=bool))
    bounds = BeamBounds(1.0, 0.0, 1.0)
    box = np.array([0, 1, 0, 1, 0, 1.0])
    with pytest.raises(ShapeError, match="bearings: expected shape"):
        BeamSet(np.ones(3), np.zeros(4), np.ones(3, dtype=bool))
    with pytest.raises(ValidationError, match="valid: expected a boolean array"):
        BeamSet(np.ones(3), np.zeros(3), np.ones(3))
    with pytest.raises(ShapeError, match="valid: expected shape"):
        BeamSet(np.ones(3), np.zeros(3), np.ones(2, dtype=bool))
    with pytest.raises(ValidationError, match="ranges: expected a finite range >= 0"):
        BeamSet(np.array([1.0, math.nan, 2.0]), np.zeros(3), np.ones(3, dtype=bool))
    with pytest.raises(ValidationError, match="bearings: expected finite"):
        BeamSet(np.ones(2), np.array([0.0, math.nan]), np.ones(2, dtype=bool))
    with pytest.raises(ShapeError, match="mount"):
        BeamSet(np.ones(2), np.zeros(2), np.ones(2, dtype=bool), (0.0, 0.0))
    with pytest.raises(ValidationError, match="max_range: expected a number > min_range"):
        BeamSet.from_ranges(np.ones(2), np.zeros(2), min_range=5.0, max_range=4.0)
    for args, name in (((-1.0, 0.0, 1.0), "range_error"), ((1.0, -0.1, 1.0), "bearing_error"),
                       ((1.0, 4.0, 1.0), "bearing_error"), ((1.0, 0.0, -2.0), "map_error")):
        with pytest.raises(ValidationError, match=name):
            BeamBounds(*args)
    with pytest.raises(ValidationError, match=r"q: expected an integer in \[0, n_valid = 3\]"):
        qrelaxed_paving(field, ok, bounds, 4, box)
    for q in (-1, 1.0, True):
        with pytest.raises(ValidationError, match="q: expected an integer"):
            qrelaxed_paving(field, ok, bounds, q, box)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="boxes: expected shape"):
        qrelaxed_paving(field, ok, bounds, 0, np.zeros((2, 5)))
    with pytest.raises(ValidationError, match="boxes: expected lo <= hi"):
        qrelaxed_paving(field, ok, bounds, 0, [0, 1, 2, 1, 0, 1])
    with pytest.raises(ValidationError, match="boxes: expected a heading width <= 2.pi"):
        qrelaxed_paving(field, ok, bounds, 0, [0, 1, 0, 1, -4, 4])
    with pytest.raises(ValidationError, match="boxes: expected finite"):
        qrelaxed_paving(field, ok, bounds, 0, [0, 1, 0, math.inf, 0, 1])
    with pytest.raises(ValidationError, match="distance_field: expected DistanceField"):
        qrelaxed_paving("map", ok, bounds, 0, box)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="bounds: expected BeamBounds"):
        qrelaxed_paving(field, ok, (1.0, 0.0, 1.0), 0, box)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="prior: expected a 2-D ellipse"):
        qrelaxed_paving(field, ok, bounds, 0, box, prior=Ellipsoid.ball([0, 0, 0], 1.0))
    for kw, name in (({"min_xy": 0.0}, "min_xy"), ({"min_theta": -1.0}, "min_theta"),
                     ({"max_evaluations": 0}, "max_evaluations"),
                     ({"theta_scale": math.nan}, "theta_scale"), ({"refine": "some"}, "refine")):
        with pytest.raises(ValidationError, match=name):
            PavingConfig(**kw)
    with pytest.raises(ValidationError, match="gap_xy"):
        cluster_boxes(box[None, :], gap_xy=-1.0)
    with pytest.raises(ValidationError, match="tol"):
        qrelaxed_paving(field, ok, bounds, 3, box).contains([0.5, 0.5, 0.5], tol=-1.0)


def test_contains_takes_the_heading_modulo_two_pi():
    field = _field("rect")
    beams = BeamSet(np.ones(1), np.zeros(1), np.zeros(1, dtype=bool))  # no valid beam
    res = qrelaxed_paving(field, beams, BeamBounds(0, 0, 0), 0, [10, 12, 10, 12, 3.0, 3.5],
                          config=PavingConfig(free_space=False))
    assert res.status is PavingStatus.REDUCED and res.kinds.tolist() == [BoxKind.INNER]
    assert res.contains([11, 11, 3.2]) and res.contains([11, 11, 3.2 - 2 * math.pi])
    assert res.contains([11, 11, 3.2 + 4 * math.pi]) and not res.contains([11, 11, 2.9])
    assert not res.contains([13, 11, 3.2])
