"""Collisions of a disk: clearance, free masks and swept disks, against shapely's distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from setfusion.errors import ValidationError
from setfusion.world import (
    clearance,
    free_mask,
    in_collision,
    load_paper_map,
    swept_disk_collision,
    swept_free_mask,
)
from setfusion.world.maps import random_map

MARGIN = 1e-6  # samples this close to a tangency are not decisive for either method


def _shapely_clearance(world, p) -> float:
    pt = Point(*p)
    if not world.boundary.contains(pt) or world.obstacle_union.intersects(pt):
        return 0.0
    return min(world.obstacle_union.distance(pt), world.boundary.exterior.distance(pt))


def _shapely_motion_distance(world, a, b) -> float:
    """Min clearance along a → b by shapely: distance of the segment to obstacles and edge."""
    line = LineString([a, b]) if np.any(a != b) else Point(*a)
    if not world.boundary.covers(line) or world.obstacle_union.intersects(line):
        return 0.0
    return min(world.obstacle_union.distance(line), world.boundary.exterior.distance(line))


def test_clearance_matches_shapely_on_random_points() -> None:
    for seed in range(3):
        rng = np.random.default_rng(seed)
        w = random_map(rng, n_obstacles=6)
        pts = rng.uniform([-10, -10], [110, 90], (300, 2))
        ref = np.array([_shapely_clearance(w, p) for p in pts])
        np.testing.assert_allclose(clearance(w, pts), ref, atol=1e-9)
        assert (ref == 0).sum() > 10  # the sample covers obstacles and the outside too
        r = 4.0
        decisive = np.abs(ref - r) > MARGIN
        np.testing.assert_array_equal(free_mask(w, pts, r)[decisive], (ref >= r)[decisive])
        for p, c in zip(pts[:20], ref[:20], strict=True):
            assert in_collision(w, p, r) == (c < r)


def test_swept_disk_collision_matches_shapely_distance_test() -> None:
    rng = np.random.default_rng(5)
    w = random_map(rng, n_obstacles=6)
    n_hit = n_free = 0
    starts, ends = [], []
    for _ in range(300):
        a = rng.uniform([0, 0], [100, 80])
        b = a + rng.normal(0, 25, 2)
        radius = float(rng.uniform(0.5, 6.0))
        dist = _shapely_motion_distance(w, a, b)
        if abs(dist - radius) < MARGIN:
            continue
        res = swept_disk_collision(w, a, b, radius)
        assert res.collided == (dist < radius), (a, b, radius, dist)
        if res.collided:
            n_hit += 1
            t = res.fraction
            np.testing.assert_allclose(res.point, a + t * (b - a), atol=1e-12)
            if t > 0:
                # contact: clearance of the centre at t equals the radius ...
                assert _shapely_clearance(w, res.point) == pytest.approx(radius, abs=1e-9)
                # ... at the reported contact point, which lies on an obstacle or the edge
                assert np.hypot(*(res.contact - res.point)) == pytest.approx(radius, abs=1e-9)
                walls = w.obstacle_union.boundary.union(w.boundary.exterior)
                assert walls.distance(Point(*res.contact)) < 1e-9
                # ... the motion up to t is free, and a bit further it is not
                before = a + max(t - 1e-7, 0.0) * (b - a)
                assert _shapely_motion_distance(w, a, before) >= radius - 1e-9
                if t + 1e-6 <= 1.0:
                    after = a + (t + 1e-6) * (b - a)
                    assert _shapely_motion_distance(w, a, after) < radius
            else:
                assert _shapely_clearance(w, a) <= radius + 1e-12
        else:
            n_free += 1
            assert res.fraction == 1.0
            np.testing.assert_array_equal(res.point, b)
            assert res.min_clearance == pytest.approx(
                min(w.obstacle_union.distance(LineString([a, b])),
                    w.boundary.exterior.distance(LineString([a, b]))), abs=1e-9)
        starts.append(a)
        ends.append(b)
    assert n_hit > 50 and n_free > 50
    # the batched mask agrees with the single queries at one radius
    mask_r = 2.5
    s, g = np.array(starts), np.array(ends)
    single = np.array([not swept_disk_collision(w, s[i], g[i], mask_r).collided
                       for i in range(len(s))])
    np.testing.assert_array_equal(swept_free_mask(w, s, g, mask_r), single)


def test_leaving_the_boundary_is_a_collision_even_when_invisible() -> None:
    w = load_paper_map()  # boundary_visible: false
    s = w.configurations["s"][:2]
    res = swept_disk_collision(w, s, s - np.array([30.0, 0.0]), 9.0)
    assert res.collided and res.obstacle == -1
    # contact when the disk's edge reaches x = 0: centre at x = 9
    np.testing.assert_allclose(res.point, [9.0, s[1]], atol=1e-9)
    np.testing.assert_allclose(res.contact, [0.0, s[1]], atol=1e-9)
    assert res.fraction == pytest.approx((17.0 - 9.0) / 30.0, abs=1e-9)


def test_start_inside_an_obstacle_collides_at_once() -> None:
    w = load_paper_map()
    res = swept_disk_collision(w, [90.0, 3.0], [90.0, 20.0], 1.0)
    assert res.collided and res.fraction == 0.0
    assert w.obstacle_names[res.obstacle] == "bottom_bar"
    np.testing.assert_array_equal(clearance(w, [[90.0, 3.0], [-5.0, 3.0]]), [0.0, 0.0])


def test_zero_length_motion_is_a_disk_test() -> None:
    w = load_paper_map()
    p = np.array([90.0, 23.0])  # clearance 13 in the corridor (bars at y = 10 and y = 36)
    assert not swept_disk_collision(w, p, p, 12.9).collided
    assert swept_disk_collision(w, p, p, 13.1).collided
    assert clearance(w, p)[0] == pytest.approx(13.0)


def test_bad_input() -> None:
    w = load_paper_map()
    with pytest.raises(ValidationError, match="radius: expected a number >= 0, found -1"):
        swept_disk_collision(w, [10, 10], [20, 20], -1.0)
    with pytest.raises(ValidationError, match="start: expected finite values"):
        swept_disk_collision(w, [math.nan, 10], [20, 20], 1.0)
    with pytest.raises(ValidationError, match="radius: expected a number >= 0"):
        free_mask(w, [[10, 10]], -2.0)
    with pytest.raises(ValidationError, match="points: expected finite values"):
        clearance(w, [[10, math.inf]])
    with pytest.raises(ValidationError, match="ends: expected shape"):
        swept_free_mask(w, np.zeros((3, 2)), np.zeros((2, 2)), 1.0)
