"""The exact arc-disk collision test of the simulator (``swept_arc_collision``).

Oracles: dense sampling of the true arc (its closed form, written here independently) with the
exact point clearance, and the geometry of a built case that the former chord approximation
(chords of sagitta up to 0.02 in) misses: a vertex 0.01 in inside the disk at the arc's bulge.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon, box

from experiments.robot import OdometryErrorModel, SimulatedRobot
from setfusion.world.collision import clearance, swept_arc_collision, swept_disk_collision
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import ERROR_FIELDS, MotionCommand, MotionErrors

RHO = 9.0
N_SAMPLES = 20001


def _arc(pose, kappa, sigma):
    """Centres along the arc at arc lengths ``sigma`` (the textbook circle, or the line)."""
    x, y, th = pose
    if kappa == 0.0:
        return np.stack([x + sigma * math.cos(th), y + sigma * math.sin(th)], axis=1)
    return np.stack([x + (np.sin(th + kappa * sigma) - math.sin(th)) / kappa,
                     y - (np.cos(th + kappa * sigma) - math.cos(th)) / kappa], axis=1)


@pytest.fixture(scope="module")
def world():
    return WorldMap(box(0, 0, 200, 120), [box(60, 40, 80, 70),
                                           Polygon([(120, 20), (150, 30), (135, 60)]),
                                           box(20, 90, 40, 100)])


def test_first_contact_matches_dense_sampling_to_1e_6(world) -> None:
    rng = np.random.default_rng(25)
    n_hit = n_free = 0
    for _ in range(200):
        pose = np.array([rng.uniform(15, 185), rng.uniform(15, 105), rng.uniform(-math.pi,
                                                                                 math.pi)])
        if clearance(world, pose[:2])[0] <= RHO:
            continue
        s = float(rng.uniform(-60, 150))
        kappa = float(rng.choice([0.0, rng.uniform(-0.05, 0.05), rng.uniform(-1e-4, 1e-4),
                                  1e-9]))
        hit = swept_arc_collision(world, pose, s, kappa, RHO)
        sigma = np.linspace(0.0, s, N_SAMPLES)
        gap = clearance(world, _arc(pose, kappa, sigma)) - RHO  # the disk's clearance
        if hit.collided:
            n_hit += 1
            assert abs(clearance(world, hit.point)[0] - RHO) <= 1e-6  # touching, exactly
            expected = _arc(pose, kappa, np.array([hit.fraction * s]))[0]
            assert np.hypot(*(hit.point - expected)) <= 1e-6  # on the arc, at that length
            before = sigma[np.abs(sigma) < hit.fraction * abs(s)]
            assert (clearance(world, _arc(pose, kappa, before)) - RHO > -1e-6).all()
            step = abs(s) / (N_SAMPLES - 1)
            assert (gap <= 0.0).any() or gap.min() <= step  # the samples see it too
        else:
            n_free += 1
            assert gap.min() > -1e-6  # no sample penetrates
    assert n_hit > 30 and n_free > 30


def _chord_test(world, pose, s, kappa, tol=0.02):
    """The former simulator check: chords of sagitta (s/n)²κ/8 ≤ ``tol``."""
    n = max(1, math.ceil(abs(s) * math.sqrt(abs(kappa) / (8.0 * tol))))
    pts = _arc(pose, kappa, np.linspace(0.0, s, n + 1))
    return any(swept_disk_collision(world, p, q, RHO).collided
               for p, q in zip(pts[:-1], pts[1:], strict=True))


def test_a_penetration_of_0_01_in_the_chords_miss_is_found() -> None:
    pose, s, kappa = np.array([20.0, 60.0, 0.0]), 100.0, 0.002  # bends left
    n = math.ceil(s * math.sqrt(kappa / (8.0 * 0.02)))  # 12 chords, sagitta 0.0174 in
    chord = s / n
    mid = 5.5 * chord  # the middle of the 6th chord: the arc's bulge over it
    c = _arc(pose, kappa, np.array([mid]))[0]
    th = kappa * mid
    out = np.array([math.sin(th), -math.cos(th)])  # right normal: away from the centre
    tip = c + (RHO - 0.01) * out  # 0.01 in inside the disk
    tri = Polygon([tip, tip + 5.0 * out + 3.0 * np.array([math.cos(th), math.sin(th)]),
                   tip + 5.0 * out - 3.0 * np.array([math.cos(th), math.sin(th)])])
    world = WorldMap(box(0, 0, 200, 120), [tri])
    sagitta = chord * chord * kappa / 8.0
    assert 0.01 < sagitta <= 0.02
    assert not _chord_test(world, pose, s, kappa)  # the approximation misses it
    hit = swept_arc_collision(world, pose, s, kappa, RHO)
    assert hit.collided and hit.obstacle == 0
    assert hit.fraction * s < mid  # it touches before the deepest point
    assert abs(clearance(world, hit.point)[0] - RHO) <= 1e-6
    # the simulator stops the robot there
    robot = SimulatedRobot(world, paper_sensor(), pose, OdometryErrorModel.zero())
    errors = MotionErrors(**{f: 0.0 for f in ERROR_FIELDS} | {"drift_per_inch": kappa})
    outcome = robot.execute(MotionCommand(0.0, s), errors)
    assert outcome.collided and outcome.collision.fraction == pytest.approx(hit.fraction)
    np.testing.assert_allclose(outcome.end[:2], hit.point, atol=1e-9)


def test_turn_of_a_sensing_command_drives_the_distance_noise_and_is_checked() -> None:
    """A distance-0 command with η_d < 0 drives backward: a wall behind the robot is hit."""
    world = WorldMap(box(0, 0, 100, 100), [box(10, 40, 20.95, 60)])
    pose = np.array([30.0, 50.0, 0.0])  # the wall's edge is 9.05 in behind the centre
    errors = MotionErrors(**{f: 0.0 for f in ERROR_FIELDS} | {"distance_noise": -0.1,
                                                              "drift_per_inch": 0.001})
    robot = SimulatedRobot(world, paper_sensor(), pose, OdometryErrorModel.zero())
    outcome = robot.execute(MotionCommand(0.0, 0.0), errors)
    assert outcome.collided and outcome.collision.fraction == pytest.approx(0.5, abs=1e-4)
    assert abs(clearance(world, outcome.end[:2])[0] - RHO) <= 1e-6


def test_a_start_inside_the_disk_radius_is_a_contact_at_zero(world) -> None:
    hit = swept_arc_collision(world, np.array([52.0, 55.0, 0.0]), 10.0, 0.01, RHO)
    assert hit.collided and hit.fraction == 0.0 and hit.obstacle == 0
