"""Ray casting against an independent oracle (shapely) and its symmetries."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from setfusion.errors import ShapeError, ValidationError
from setfusion.world import WorldMap, cast_rays, cast_scan, load_paper_map
from setfusion.world.maps import random_map

TOL = 1e-9


def _free_points(world: WorldMap, rng: np.random.Generator, n: int) -> np.ndarray:
    x0, y0, x1, y1 = world.boundary.bounds
    out = []
    while len(out) < n:
        p = rng.uniform([x0, y0], [x1, y1])
        if world.free_space.contains(Point(*p)):
            out.append(p)
    return np.array(out)


def _oracle(world: WorldMap, origin, angles, max_range) -> np.ndarray:
    """shapely: each beam's LineString intersected with the visible boundaries; nearest point."""
    rings = [p.exterior for p in world.obstacles]
    if world.boundary_visible:
        rings.append(world.boundary.exterior)
    walls = shapely.union_all(rings)
    out = np.full(len(angles), np.inf)
    for i, a in enumerate(angles):
        end = origin + max_range * np.array([math.cos(a), math.sin(a)])
        hit = LineString([origin, end]).intersection(walls)
        if not hit.is_empty:
            pts = shapely.get_coordinates(hit)
            out[i] = np.min(np.hypot(pts[:, 0] - origin[0], pts[:, 1] - origin[1]))
    return out


def _assert_matches(ranges, ref) -> None:
    fin = np.isfinite(ref)
    np.testing.assert_array_equal(np.isfinite(ranges), fin)
    np.testing.assert_allclose(ranges[fin], ref[fin], rtol=0, atol=TOL)


def _assert_point_on_segment(world, origin, angles, ranges, segment) -> None:
    seg = world.segments
    for i in np.flatnonzero(np.isfinite(ranges)):
        p = origin + ranges[i] * np.array([math.cos(angles[i]), math.sin(angles[i])])
        k = segment[i]
        d = LineString([seg.p0[k], seg.p1[k]]).distance(Point(*p))
        assert d < TOL, (i, k, d)


@settings(max_examples=12, derandomize=True, deadline=None)
@given(seed=st.integers(0, 10_000), visible=st.booleans())
def test_cast_scan_matches_shapely_on_random_maps(seed: int, visible: bool) -> None:
    rng = np.random.default_rng(seed)
    w = random_map(rng, n_obstacles=6, boundary_visible=visible)
    beta = -math.pi + 2 * math.pi * np.arange(90) / 90
    poses = np.c_[_free_points(w, rng, 3), rng.uniform(-math.pi, math.pi, 3)]
    max_range = float(rng.uniform(20, 150))
    ranges, segment = cast_scan(w, poses, beta, max_range)
    for p in range(3):
        ang = poses[p, 2] + beta
        _assert_matches(ranges[p], _oracle(w, poses[p, :2], ang, max_range))
        _assert_point_on_segment(w, poses[p, :2], ang, ranges[p], segment[p])
        assert (segment[p][~np.isfinite(ranges[p])] == -1).all()


@settings(max_examples=8, derandomize=True, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_cast_rays_two_sided_arbitrary_angles_match_shapely(seed: int) -> None:
    rng = np.random.default_rng(seed)
    w = random_map(rng, n_obstacles=5, boundary_visible=True)
    seg = w.segments
    # Random segment orientation (two-sided casting must not care) and random, unsorted angles.
    flip = rng.random(len(seg)) < 0.5
    p0 = np.where(flip[:, None], seg.p1, seg.p0)
    p1 = np.where(flip[:, None], seg.p0, seg.p1)
    origins = _free_points(w, rng, 2)
    angles = rng.uniform(-4 * math.pi, 4 * math.pi, (2, 70))
    ranges, segment = cast_rays(p0, p1, origins, angles, 200.0)
    for p in range(2):
        _assert_matches(ranges[p], _oracle(w, origins[p], angles[p], 200.0))
        _assert_point_on_segment(w, origins[p], angles[p], ranges[p], segment[p])


def test_partial_field_of_view_and_general_path_agree_with_uniform_path() -> None:
    rng = np.random.default_rng(3)
    w = random_map(rng, n_obstacles=6)
    poses = np.c_[_free_points(w, rng, 20), rng.uniform(-math.pi, math.pi, 20)]
    for beta in (np.linspace(-1.2, 1.2, 41), -math.pi + 2 * math.pi * np.arange(360) / 360):
        r_fast, s_fast = cast_scan(w, poses, beta, 80.0)
        # A tiny jitter (1e-13 rad, well inside the 1e-9 tolerance) forces the sort-based path.
        jitter = np.zeros_like(beta)
        jitter[1] = 1e-13 if len(beta) > 2 else 0.0
        r_gen, _ = cast_scan(w, poses, beta + jitter, 80.0)
        _assert_matches(r_gen, r_fast)
        ang = poses[0, 2] + beta
        _assert_matches(r_fast[0], _oracle(w, poses[0, :2], ang, 80.0))


def test_rotating_the_pose_by_whole_beam_steps_rotates_the_scan() -> None:
    w = load_paper_map()
    rng = np.random.default_rng(7)
    beta = -math.pi + 2 * math.pi * np.arange(360) / 360
    step = 2 * math.pi / 360
    pts = _free_points(w, rng, 15)
    for p in pts:
        theta = rng.uniform(-math.pi, math.pi)
        base, seg_base = cast_scan(w, np.r_[p, theta], beta, 60.0)
        for k in (1, 7, 90, 359):
            rot, seg_rot = cast_scan(w, np.r_[p, theta + k * step], beta, 60.0)
            # beam i of the rotated pose points where beam i + k of the base pose points
            expect = np.roll(base, -k)
            _assert_matches(rot, expect)
            same = np.isfinite(rot)
            agree = seg_rot[same] == np.roll(seg_base, -k)[same]
            assert agree.mean() > 0.99  # only shared-vertex beams may name the other edge


def test_beams_leaving_an_open_map_have_no_return() -> None:
    w = load_paper_map()  # boundary_visible: false
    # Near the left edge of the surface, facing out: the beams toward −x leave the map.
    beta = np.linspace(-0.3, 0.3, 31)
    r, s = cast_scan(w, np.array([1.0, 23.0, math.pi]), beta, 1e6)
    assert np.isinf(r).all() and (s == -1).all()
    # Facing +x the same beams hit the upper or the bottom bar only if aimed at them.
    r2, _ = cast_scan(w, np.array([1.0, 23.0, 0.0]), beta, 1e6)
    assert np.isfinite(r2).any()


def test_closed_room_returns_every_beam_with_known_ranges() -> None:
    room = WorldMap(Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)]), boundary_visible=True)
    beta = np.array([0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi, -math.pi / 6])
    r, s = cast_scan(room, np.zeros(3), beta, math.inf)
    expect = [1.0, math.sqrt(2), 1.0, math.sqrt(2), 1.0, 1.0 / math.cos(math.pi / 6)]
    np.testing.assert_allclose(r, expect, atol=1e-12)
    assert (room.segments.owner[s] == -1).all()
    # max_range cuts: beams longer than 1.2 have no return.
    r2, s2 = cast_scan(room, np.zeros(3), beta, 1.2)
    np.testing.assert_array_equal(np.isfinite(r2), np.array(expect) <= 1.2)
    assert (s2[np.isinf(r2)] == -1).all()


def test_single_pose_serial_and_batched_parallel_kernels_agree() -> None:
    w = load_paper_map()
    rng = np.random.default_rng(11)
    poses = np.c_[_free_points(w, rng, 40), rng.uniform(-math.pi, math.pi, 40)]
    beta = -math.pi + 2 * math.pi * np.arange(360) / 360
    rb, sb = cast_scan(w, poses, beta, 60.0)
    for p in range(0, 40, 7):
        r1, s1 = cast_scan(w, poses[p], beta, 60.0)
        np.testing.assert_array_equal(r1, rb[p])
        np.testing.assert_array_equal(s1, sb[p])


def test_parallel_flag_forces_kernel_with_identical_results() -> None:
    """parallel=False (serial kernel), True (parallel kernel) and None (automatic) agree exactly,
    for uniform beams (cast_scan's fast path) and general angles (cast_rays)."""
    w = load_paper_map()
    rng = np.random.default_rng(23)
    poses = np.c_[_free_points(w, rng, 30), rng.uniform(-math.pi, math.pi, 30)]
    beta = -math.pi + 2 * math.pi * np.arange(360) / 360
    scans = {flag: cast_scan(w, poses, beta, 60.0, parallel=flag) for flag in (None, False, True)}
    angles = poses[:, 2:3] + np.sort(rng.uniform(-math.pi, math.pi, (1, 50)), axis=1)
    seg = w.segments
    rays = {flag: cast_rays(seg.p0, seg.p1, poses[:, :2], angles, 60.0, parallel=flag)
            for flag in (None, False, True)}
    for res in (scans, rays):
        for flag in (False, True):
            np.testing.assert_array_equal(res[flag][0], res[None][0])
            np.testing.assert_array_equal(res[flag][1], res[None][1])
    assert np.isfinite(scans[None][0]).mean() > 0.2  # the scans do hit the map (41 % here)
    with pytest.raises(ValidationError, match="parallel: expected True, False or None"):
        cast_scan(w, poses, beta, 60.0, parallel="yes")  # type: ignore[arg-type]


def test_preallocated_outputs_are_filled_in_place() -> None:
    w = load_paper_map()
    rng = np.random.default_rng(4)
    poses = np.c_[_free_points(w, rng, 9), rng.uniform(-math.pi, math.pi, 9)]
    beta = -math.pi + 2 * math.pi * np.arange(360) / 360
    ref_r, ref_s = cast_scan(w, poses, beta, 60.0)
    buf = (np.full((9, 360), -5.0), np.full((9, 360), 99, dtype=np.int64))
    got = cast_scan(w, poses, beta, 60.0, out=buf)
    assert got[0] is buf[0] and got[1] is buf[1]
    np.testing.assert_array_equal(buf[0], ref_r)
    np.testing.assert_array_equal(buf[1], ref_s)
    with pytest.raises(ValidationError, match=r"out\[1\]: expected a writeable C-contiguous int64"):
        cast_scan(w, poses, beta, 60.0, out=(buf[0], np.zeros((9, 360))))


def test_bad_input_names_the_argument() -> None:
    w = load_paper_map()
    beta = np.zeros(3)
    with pytest.raises(ValidationError, match="max_range: expected a number > 0"):
        cast_scan(w, np.array([50.0, 23.0, 0.0]), beta, -1.0)
    with pytest.raises(ValidationError, match="max_range: expected a number > 0"):
        cast_scan(w, np.array([50.0, 23.0, 0.0]), beta, math.nan)
    with pytest.raises(ValidationError, match="poses: expected finite values"):
        cast_scan(w, np.array([50.0, math.nan, 0.0]), beta, 10.0)
    with pytest.raises(ShapeError, match=r"poses: expected shape \(3,\) or \(P, 3\)"):
        cast_scan(w, np.zeros((2, 2)), beta, 10.0)
    with pytest.raises(ShapeError, match="beam_angles"):
        cast_scan(w, np.zeros(3), np.zeros(0), 10.0)
    with pytest.raises(ShapeError, match="angles: expected shape"):
        cast_rays(np.zeros((1, 2)), np.ones((1, 2)), np.zeros((2, 2)), np.zeros((3, 4)), 1.0)
    with pytest.raises(ValidationError, match="origins: expected finite values"):
        cast_rays(np.zeros((1, 2)), np.ones((1, 2)), [[math.nan, 0.0]], np.zeros((1, 4)), 1.0)
    with pytest.raises(ValidationError, match="positive length"):
        cast_rays(np.zeros((1, 2)), np.zeros((1, 2)), np.ones((1, 2)), np.zeros((1, 4)), 1.0)
