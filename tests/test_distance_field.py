"""The distance field of an occupancy grid and its sound bounds (setfusion.world.distance).

Oracle: brute force over the seed points, computed here from the grid convention (row 0 lowest,
cell (r, c) centred at o + R(yaw)((c + ½)res, (r + ½)res)), independently of the EDT.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from setfusion.errors import ShapeError, ValidationError
from setfusion.world.distance import FIELD_SLACK_RTOL, MAX_LATTICE_POINTS, DistanceField
from setfusion.world.rosmap import INCHES_PER_METRE, OccupancyGrid, read_occupancy


def _seeds(mask, res, origin, yaw, s, seeds):
    """Map-frame seed points of the True cells (brute-force oracle)."""
    r, c = np.nonzero(mask)
    if seeds == "centres":
        u, v = (c + 0.5) * res, (r + 0.5) * res
    else:
        k = (np.arange(s) + 0.5) / s  # sub-cell centres, in cells
        u = ((c[:, None, None] + k[None, None, :]) * res + 0 * k[None, :, None]).ravel()
        v = ((r[:, None, None] + k[None, :, None]) * res + 0 * k[None, None, :]).ravel()
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.stack([origin[0] + cy * u - sy * v, origin[1] + sy * u + cy * v], axis=1)


def _brute(points, seeds):
    if seeds.shape[0] == 0:
        return np.full(points.shape[0], math.inf)
    d = points[:, None, :] - seeds[None, :, :]
    return np.sqrt((d * d).sum(axis=2)).min(axis=1)


@st.composite
def _grids(draw):
    h = draw(st.integers(1, 9))
    w = draw(st.integers(1, 9))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    cells = rng.random((h, w))
    occ = cells < draw(st.floats(0.0, 0.5))
    free = ~occ & (rng.random((h, w)) < 0.7)
    res = draw(st.sampled_from([0.5, 1.0, 1.9685, 3.0]))
    origin = (draw(st.floats(-50, 50)), draw(st.floats(-50, 50)))
    yaw = draw(st.sampled_from([0.0, 0.3, -1.2, math.pi / 2]))
    seeds = draw(st.sampled_from(["centres", "cells"]))
    s = draw(st.sampled_from([1, 3] if seeds == "centres" else [1, 2, 3]))
    return occ, free, res, origin, yaw, seeds, s, rng


@settings(max_examples=60, deadline=None, derandomize=True)
@given(_grids())
def test_bounds_hold_at_any_point_on_and_off_the_grid(g):
    occ, free, res, origin, yaw, seeds, s, rng = g
    f = DistanceField(occ, free, res, origin, yaw=yaw, subdivision=s, seeds=seeds)
    x0, x1, y0, y1 = f.extent()
    pad = 3.0 * res
    pts = np.stack([rng.uniform(x0 - pad, x1 + pad, 200), rng.uniform(y0 - pad, y1 + pad, 200)],
                   axis=1)
    pts = np.concatenate([pts, _seeds(occ, res, origin, yaw, s, seeds)[:20]])  # on seeds too
    for mask, bounds in ((occ, f.occupied_bounds), (free, f.free_bounds)):
        truth = _brute(pts, _seeds(mask, res, origin, yaw, s, seeds))
        lo, hi = bounds(pts)
        assert np.all(lo <= truth) and np.all(truth <= hi)
        if np.isfinite(truth).all():  # inside the grid the bounds are within h/√2 either side
            u = pts - np.array(origin)
            gu = math.cos(yaw) * u[:, 0] + math.sin(yaw) * u[:, 1]
            gv = -math.sin(yaw) * u[:, 0] + math.cos(yaw) * u[:, 1]
            inside = (gu >= 0) & (gu <= occ.shape[1] * res) & (gv >= 0) & (gv <= occ.shape[0] * res)
            slack = 2 * FIELD_SLACK_RTOL * (np.abs(pts).sum(axis=1) + f.table.scale)
            gap = 2 * (res / s) / math.sqrt(2.0) + slack
            assert np.all((hi - np.maximum(lo, 0.0))[inside] <= gap[inside] + 1e-12)
        else:
            assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))


@settings(max_examples=30, deadline=None, derandomize=True)
@given(_grids())
def test_tabulated_values_are_the_exact_distances_at_the_lattice(g):
    occ, free, res, origin, yaw, seeds, s, _ = g
    f = DistanceField(occ, free, res, origin, yaw=yaw, subdivision=s, seeds=seeds)
    h, w = f.table.to_occupied.shape
    assert (h, w) == (occ.shape[0] * s, occ.shape[1] * s)
    lattice = np.ones((h, w), dtype=bool)
    pts = _seeds(lattice, res / s, origin, yaw, 1, "centres")  # the lattice points, row-major
    truth = _brute(pts, _seeds(occ, res, origin, yaw, s, seeds)).reshape(h, w)
    if np.isfinite(truth).all():
        np.testing.assert_allclose(f.table.to_occupied, truth, rtol=1e-12, atol=1e-12)
    else:
        assert np.isinf(f.table.to_occupied).all()


def test_seed_gap_and_extent():
    occ = np.zeros((4, 6), dtype=bool)
    occ[0, 0] = True
    f = DistanceField(occ, ~occ, 2.0, (10.0, -5.0))
    assert f.seed_gap == pytest.approx(2.0 / math.sqrt(2.0))
    g = DistanceField(occ, ~occ, 2.0, (10.0, -5.0), subdivision=4, seeds="cells")
    assert g.seed_gap == pytest.approx(0.5 / math.sqrt(2.0))
    x0, x1, y0, y1 = f.extent()
    assert x0 <= 10.0 and x1 >= 22.0 and y0 <= -5.0 and y1 >= 3.0
    assert x1 - x0 == pytest.approx(12.0) and y1 - y0 == pytest.approx(8.0)
    lo, hi = f.occupied_bounds([[11.0, -4.0]])  # the occupied centre itself
    assert lo[0] == 0.0 and hi[0] <= 1e-9
    assert "4 x 6 cells" in repr(f)


def test_empty_masks_give_infinite_distances():
    f = DistanceField(np.zeros((3, 3), dtype=bool), np.zeros((3, 3), dtype=bool), 1.0, (0, 0))
    lo, hi = f.occupied_bounds([[1.0, 1.0], [100.0, -3.0]])
    assert np.isinf(lo).all() and np.isinf(hi).all()
    lo, hi = f.free_bounds([[1.0, 1.0]])
    assert np.isinf(lo).all()


def test_from_a_ros_map_file_flips_rows_and_converts_to_inches(tmp_path):
    from PIL import Image

    img = np.full((5, 8), 254, dtype=np.uint8)  # free
    img[0, 7] = 0  # occupied: image row 0 is the TOP row, so this is the top-right cell
    img[4, 0] = 205  # unknown: bottom-left
    Image.fromarray(img).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [1.0, -2.0, 0.0]\n",
                                     encoding="utf-8")
    grid = read_occupancy(tmp_path / "m.yaml")
    f = DistanceField.from_occupancy_grid(grid, subdivision=3, seeds="cells")
    res = 0.05 * INCHES_PER_METRE
    assert f.resolution == pytest.approx(res)
    assert f.origin == pytest.approx((1.0 * INCHES_PER_METRE, -2.0 * INCHES_PER_METRE))
    # not known free = occupied: the top-right and the (unknown) bottom-left cells
    assert f.occupied[4, 7] and f.occupied[0, 0] and f.occupied.sum() == 2
    assert f.free.sum() == 38 and not f.free[4, 7]
    top_right = (f.origin[0] + 7.5 * res, f.origin[1] + 4.5 * res)
    lo, _ = f.occupied_bounds([top_right])
    assert lo[0] == 0.0
    lo, hi = f.free_bounds([top_right])  # the nearest free seed: 2/3 of a cell to the left
    assert lo[0] == pytest.approx(2 * res / 3, rel=1e-9) and hi[0] == pytest.approx(2 * res / 3)
    with pytest.raises(ValidationError, match="grid: expected an OccupancyGrid"):
        DistanceField.from_occupancy_grid("m.yaml")  # type: ignore[arg-type]
    rot = OccupancyGrid(np.ones((2, 2), dtype=bool), 0.1, (0.0, 0.0, 0.5))
    assert DistanceField.from_occupancy_grid(rot).yaw == 0.5


def test_bad_inputs_name_the_argument():
    occ = np.zeros((3, 4), dtype=bool)
    with pytest.raises(ValidationError, match="occupied: expected a boolean array"):
        DistanceField(occ.astype(int), occ, 1.0, (0, 0))
    with pytest.raises(ShapeError, match="free: expected the shape of occupied"):
        DistanceField(occ, np.zeros((4, 3), dtype=bool), 1.0, (0, 0))
    with pytest.raises(ShapeError, match="occupied: expected shape"):
        DistanceField(np.zeros(3, dtype=bool), np.zeros(3, dtype=bool), 1.0, (0, 0))
    both = occ.copy()
    both[1, 1] = True
    with pytest.raises(ValidationError, match="both occupied and free, found 1"):
        DistanceField(both, both, 1.0, (0, 0))
    with pytest.raises(ValidationError, match="resolution: expected a number > 0"):
        DistanceField(occ, occ, 0.0, (0, 0))
    with pytest.raises(ShapeError, match="origin"):
        DistanceField(occ, occ, 1.0, (0, 0, 0))
    with pytest.raises(ValidationError, match="yaw"):
        DistanceField(occ, occ, 1.0, (0, 0), yaw=math.nan)
    with pytest.raises(ValidationError, match="subdivision: expected an odd integer"):
        DistanceField(occ, occ, 1.0, (0, 0), subdivision=2)
    with pytest.raises(ValidationError, match="subdivision: expected an integer >= 1"):
        DistanceField(occ, occ, 1.0, (0, 0), subdivision=0, seeds="cells")
    with pytest.raises(ValidationError, match="seeds: expected 'centres' or 'cells'"):
        DistanceField(occ, occ, 1.0, (0, 0), seeds="corners")
    with pytest.raises(ValidationError, match=f"at most {MAX_LATTICE_POINTS} lattice points"):
        DistanceField(occ, occ, 1.0, (0, 0), subdivision=2001, seeds="cells")
    f = DistanceField(occ, occ, 1.0, (0, 0))
    with pytest.raises(ShapeError, match="points: expected shape"):
        f.occupied_bounds([1.0, 2.0])
    with pytest.raises(ValidationError, match="points: expected finite values"):
        f.free_bounds([[math.inf, 0.0]])
