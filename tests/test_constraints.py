"""Constraints from lines as the estimator builds them: signs against the map, emptiness."""

from __future__ import annotations

import math

import numpy as np

from setfusion.estimator import CEstimator, Consensus
from setfusion.estimator.constraints import strip_misses
from setfusion.sets import Ellipsoid, Strip
from setfusion.world import WorldMap, free_mask
from setfusion.world.laser import LaserSensor

ROOM = {
    "name": "room",
    "boundary": {"rectangle": [0, 0, 100, 80]},
    "boundary_visible": True,
    "obstacles": [{"name": "tri", "polygon": [[40, 30], [65, 35], [48, 52]]}],
}


def test_estimator_constraints_of_exact_lines_match_the_map() -> None:
    # noise-free scans through the estimator: each constraint's line is (αₘ − θ, rₘ − n(αₘ)ᵀt),
    # γ (relation (3)) holds θ, the strip (relation (2)) holds t with the MAP's normal
    world = WorldMap.from_dict(ROOM)
    sensor = LaserSensor(n_beams=720, max_range=200.0, range_error=0.5,
                         bearing_error=math.radians(0.25))
    est = CEstimator(world, sensor)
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
        res = est.estimate(Consensus.around(pose, 2.0, 0.05), scan)
        assert res.status.fused, res.message
        for c in res.constraints:
            m = c.segment
            a, r = float(seg.normal_angle[m]), float(seg.distance[m])
            p_true = r - math.cos(a) * t[0] - math.sin(a) * t[1]
            assert abs(math.remainder(c.line.phi - (a - pose[2]), 2 * math.pi)) <= 1e-9
            assert abs(c.line.p - p_true) <= 1e-9 and c.line.p < 0  # the robot faces the line
            assert c.line.p_lo <= p_true <= c.line.p_hi  # the bound over Φ′ holds p*
            assert c.strip.contains(t) and c.strip.lo == r - c.line.p_hi
            np.testing.assert_allclose(c.strip.normal, seg.normal[m], atol=1e-15)  # the MAP's
            assert c.orientation.contains(pose[2])
            # Φ′ is Φ narrowed by the fused orientation: αₘ − Φ′ lies inside γ
            for phi in (c.line.phi_lo, c.line.phi_hi):
                assert c.orientation.contains(a - phi, tol=1e-12)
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
