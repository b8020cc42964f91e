"""Constraints from lines: sign conventions against the map's outward normals, and emptiness."""

from __future__ import annotations

import math

import numpy as np
import pytest

from setfusion.estimator.constraints import (
    orientation_from_line,
    strip_from_line,
    strip_misses,
)
from setfusion.estimator.lines import fit_line
from setfusion.sets import Ellipsoid, Strip
from setfusion.world import WorldMap, free_mask
from setfusion.world.laser import LaserSensor

ROOM = {
    "name": "room",
    "boundary": {"rectangle": [0, 0, 100, 80]},
    "boundary_visible": True,
    "obstacles": [{"name": "tri", "polygon": [[40, 30], [65, 35], [48, 52]]}],
}


def test_exact_line_of_each_visible_segment_matches_the_map() -> None:
    # noise-free scans: the TLS line of the points of segment m is (αₘ − θ, rₘ − n(αₘ)ᵀt)
    world = WorldMap.from_dict(ROOM)
    sensor = LaserSensor(n_beams=720, max_range=200.0, range_error=0.5,
                         bearing_error=math.radians(0.25))
    seg = world.segments
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(30):
        while True:
            t = rng.uniform([5, 5], [95, 75])
            if free_mask(world, t[None], 3.0)[0]:
                break
        pose = np.array([t[0], t[1], rng.uniform(-math.pi, math.pi)])
        scan = sensor.ideal_scan(world, pose)
        for m in np.unique(scan.true_segment[scan.valid]):
            idx = np.flatnonzero(scan.valid & (scan.true_segment == m))
            if idx.size < 10:
                continue
            f = fit_line(scan.ranges[idx], scan.angles[idx], sensor.range_bound,
                         sensor.bearing_bound)
            assert f.ok
            a, r = float(seg.normal_angle[m]), float(seg.distance[m])
            assert math.remainder(f.phi - (a - pose[2]), 2 * math.pi) == pytest.approx(0, abs=1e-9)
            assert f.p == pytest.approx(r - math.cos(a) * t[0] - math.sin(a) * t[1], abs=1e-9)
            assert f.p < 0  # the robot is on the outward side
            strip = strip_from_line(a, r, f.p_lo, f.p_hi)
            assert strip.contains(t)
            np.testing.assert_allclose(strip.normal, seg.normal[m])  # the MAP's normal
            assert orientation_from_line(a, f.phi_lo, f.phi_hi).contains(pose[2])
            checked += 1
    assert checked > 60


def test_strip_misses_agrees_with_boundary_sampling() -> None:
    rng = np.random.default_rng(1)
    for _ in range(2000):
        E = Ellipsoid.from_axes(rng.uniform(-5, 5, 2), rng.uniform(0.2, 4, 2),
                                rng.uniform(0, math.pi))
        a = rng.normal(size=2)
        lo = rng.uniform(-15, 15)
        s = Strip(a, lo, lo + rng.uniform(0.01, 5))
        v = E.boundary_points(720) @ a  # support of aᵀx over E: [min v, max v]
        gap = max(s.lo - v.max(), v.min() - s.hi)
        if abs(gap) > 1e-3 * np.linalg.norm(a):
            assert strip_misses(E, s) == (gap > 0)
