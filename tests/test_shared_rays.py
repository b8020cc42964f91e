"""Shared rays: poses at one position whose headings differ by beam steps cast the same rays.

The prediction casts and gates (pass 1) each shared ray once
(:meth:`setfusion.world.laser.LaserSensor.shared_rays`); the oracle is the same prediction of
each pose on its own (one row shares nothing), which ``test_prediction.py`` checks against
the C-estimator itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import setfusion.estimator.prediction as prediction
from setfusion.errors import ValidationError
from setfusion.estimator import PriorModel, predict_constraints, predict_uncertainty
from setfusion.world import LaserSensor, WorldMap, free_mask, load_paper_map
from setfusion.world.maps import random_map

EB = math.radians(0.25)


def _laser(fov_deg: float, n: int, **kw: object) -> LaserSensor:
    return LaserSensor(n_beams=n, fov=math.radians(fov_deg), max_range=90.0, range_error=0.5,
                       bearing_error=EB, **kw)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def paper() -> WorldMap:
    return load_paper_map()


def _cells(world: WorldMap, n: int, rng: np.random.Generator) -> np.ndarray:
    x0, y0, x1, y1 = world.boundary.bounds
    out: list[list[float]] = []
    while len(out) < n:
        xy = rng.uniform([x0, y0], [x1, y1], (8 * n, 2))
        out.extend(xy[free_mask(world, xy, 9.0)].tolist())
    return np.array(out[:n])


def _cell_poses(xy: np.ndarray, thetas: np.ndarray) -> np.ndarray:
    return np.column_stack([np.repeat(xy, thetas.shape[0], axis=0),
                            np.tile(thetas, xy.shape[0])])


# ----------------------------------------------------------------------------- the lattice
def test_lattice_of_the_layouts() -> None:
    part = _laser(270.0, 271)
    assert part.lattice_step == pytest.approx(math.radians(1.0), rel=1e-15)
    np.testing.assert_array_equal(part.lattice_angles(271), part.beam_angles)  # bit for bit
    ext = part.lattice_angles(300)
    np.testing.assert_allclose(np.diff(ext), part.lattice_step, rtol=1e-9)
    full = LaserSensor()  # the paper's full circle
    np.testing.assert_array_equal(full.lattice_angles(full.n_beams), full.beam_angles)
    explicit = LaserSensor.uniform(-1.0, 0.01, 50, max_range=80.0)
    assert explicit.lattice_step == pytest.approx(0.01, rel=1e-9)
    np.testing.assert_allclose(explicit.lattice_angles(50), explicit.beam_angles, atol=1e-12)
    irregular = LaserSensor(bearings=(0.0, 0.1, 0.25, 0.3), max_range=80.0)
    assert irregular.lattice_step is None
    with pytest.raises(ValidationError, match="lattice_step is None"):
        irregular.lattice_angles(4)
    with pytest.raises(ValidationError, match="n: expected at least n_beams = 271, found 10"):
        part.lattice_angles(10)
    assert LaserSensor(n_beams=1, fov=1.0).lattice_step is None


def test_each_pose_reads_its_own_world_rays_from_its_group() -> None:
    sensor = _laser(270.0, 271)
    delta = sensor.lattice_step
    rng = np.random.default_rng(3)
    xy = rng.uniform(0.0, 100.0, (5, 2))
    thetas = np.concatenate([np.arange(72) * math.radians(5.0),  # the grid's headings
                             [0.3, 0.3 + 17 * delta]])  # another phase class, two headings
    poses = _cell_poses(xy, thetas)
    share = sensor.shared_rays(poses)
    assert share is not None
    assert share.poses.shape[0] == 5 * 2  # one group per position and phase class
    # the group's lattice ray offset + i is the pose's own beam i, as a world direction
    world_dir = share.poses[:, 2:3] + sensor.lattice_angles(share.n)[None, :]
    (got,) = share.gather(world_dir)
    want = poses[:, 2:3] + sensor.beam_angles[None, :]
    np.testing.assert_allclose(np.angle(np.exp(1j * (got - want))), 0.0, atol=1e-12)
    np.testing.assert_array_equal(share.poses[share.group, :2], poses[:, :2])


def test_no_sharing_where_it_would_be_wrong_or_useless() -> None:
    thetas = np.arange(72) * math.radians(5.0)
    poses = _cell_poses(np.array([[10.0, 20.0]]), thetas)
    assert _laser(270.0, 271, mount=(5.0, 0.0, 0.0)).shared_rays(poses) is None  # off axis
    turned = _laser(270.0, 271, mount=(0.0, 0.0, 0.4))  # a turned laser on the axis shares
    assert turned.shared_rays(poses) is not None
    irregular = LaserSensor(bearings=(0.0, 0.1, 0.25, 0.3), max_range=80.0)
    assert irregular.shared_rays(poses) is None
    spread = np.column_stack([np.arange(72.0), np.zeros(72), thetas])  # 72 positions
    assert _laser(270.0, 271).shared_rays(spread) is None  # nothing shared
    turns = _cell_poses(np.array([[10.0, 20.0]]), np.arange(10) * 2.0 * math.pi)
    assert _laser(270.0, 271).shared_rays(turns) is None  # headings span ten turns


# ----------------------------------------------------------------------------- the prediction
@pytest.mark.parametrize("case", ["paper-270", "paper-180-turned", "random-270"])
def test_a_shared_batch_equals_each_pose_alone(paper: WorldMap, case: str) -> None:
    rng = np.random.default_rng(len(case))
    world = paper if case.startswith("paper") else random_map(rng, n_obstacles=6)
    sensor = _laser(180.0, 181, mount=(0.0, 0.0, 0.3)) if "180" in case \
        else _laser(270.0, 271)
    prior = PriorModel(4.0, math.radians(3.0))
    thetas = np.concatenate([np.arange(24) * math.radians(15.0),
                             rng.uniform(-math.pi, math.pi, 3)])
    poses = _cell_poses(_cells(world, 4, rng), thetas)
    poses = poses[rng.permutation(poses.shape[0])]  # any order
    assert sensor.shared_rays(poses) is not None  # the batch does share
    pc = predict_constraints(world, sensor, poses, prior=prior)
    pu = predict_uncertainty(world, sensor, poses, prior)
    n_fused = 0
    for i, X in enumerate(poses):  # oracle: the pose alone (one row, its own cast and gate)
        one_c = predict_constraints(world, sensor, X[None], prior=prior)
        one = predict_uncertainty(world, sensor, X[None], prior)
        np.testing.assert_array_equal(pc.code[i], one_c.code[0])
        np.testing.assert_array_equal(pc.n_points[i], one_c.n_points[0])
        np.testing.assert_allclose(pc.lo[i], one_c.lo[0], atol=1e-9, equal_nan=True)
        np.testing.assert_allclose(pc.hi[i], one_c.hi[0], atol=1e-9, equal_nan=True)
        assert pu.status[i] == one.status[0]
        assert pu.area[i] == pytest.approx(one.area[0], rel=1e-9)
        assert pu.theta_halfwidth[i] == pytest.approx(one.theta_halfwidth[0], abs=1e-12)
        assert pu.gate_reach[i] == pytest.approx(one.gate_reach[0], rel=1e-9)
        n_fused += int(one.n_constraints[0] > 0)
    assert n_fused >= poses.shape[0] // 2  # the comparison covers fused sets


def test_the_chunking_changes_nothing(paper: WorldMap, monkeypatch: pytest.MonkeyPatch) -> None:
    """A pose's group, offset and reference do not depend on the chunk: equal bit for bit."""
    sensor, prior = _laser(270.0, 271), PriorModel(4.0, math.radians(3.0))
    poses = _cell_poses(_cells(paper, 6, np.random.default_rng(5)),
                        np.arange(36) * math.radians(10.0))
    whole = predict_uncertainty(paper, sensor, poses, prior)
    monkeypatch.setattr(prediction, "_CHUNK", 50)  # chunks of one or two cells
    small = predict_uncertainty(paper, sensor, poses, prior)
    for name in ("area", "max_semi_axis", "theta_halfwidth", "n_constraints", "status",
                 "gate_reach"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(small, name))
