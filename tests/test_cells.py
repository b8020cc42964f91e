"""Cell sets (setfusion.estimator.cells) and the beam set's global start in cell mode.

Oracles independent of the code under test: cell indices computed in exact rational arithmetic
(``fractions.Fraction``) from the grid's definition, poses placed on the corners and faces of
the boxes (where a floor in floats would be off by one), the q-relaxed test of single poses
(:func:`setfusion.fusion.qrelaxed.bad_beam_bounds`, not the cell code), the minimum-area
ellipse of every corner of every live cell, and a room with scans cast by exact ray–wall
intersection with errors at the extremes of their bounds.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_beams import BEARINGS, E_R, FIELD, ODO, cast_room, compose, room_scan

from setfusion.errors import ValidationError
from setfusion.estimator.beams import BeamSetConfig, BeamSetEstimator, BeamState, BeamStatus
from setfusion.estimator.cells import CellGrid, CellSet, cut
from setfusion.fusion.qrelaxed import (
    BeamBounds,
    PavingConfig,
    bad_beam_bounds,
    paving_bound,
    qrelaxed_paving,
)
from setfusion.world.odometry import OdometryIncrement

GRID = CellGrid(x0=-7.3, y0=2.1, cell=2.5, nx=17, ny=11, nt=12)


def _exact_cell(grid: CellGrid, pose) -> tuple[set[int], set[int], set[int]]:
    """The indices of the cells whose closed boxes hold ``pose``, in exact arithmetic.

    The boxes are the floats the grid computes (``x0 + i·c``, ``−π + k·c_θ``), compared as
    rationals; the heading is taken modulo the float 2π used by the cells.
    """
    out = []
    for v, lo, side, n in ((pose[0], GRID.x0, GRID.cell, GRID.nx),
                           (pose[1], GRID.y0, GRID.cell, GRID.ny)):
        out.append({i for i in range(n)
                    if Fraction(lo + i * side) <= Fraction(v) <= Fraction(lo + (i + 1) * side)})
    ct = grid.cell_theta
    hits = set()
    for shift in (n * 2 * math.pi for n in range(-3, 4)):
        t = Fraction(pose[2]) + Fraction(shift)
        hits |= {k for k in range(grid.nt)
                 if Fraction(-math.pi + k * ct) <= t <= Fraction(-math.pi + (k + 1) * ct)}
    out.append(hits)
    return out[0], out[1], out[2]


def _box_poses(box):
    """The corners, face centres and centre of a box (the cover's extreme cases)."""
    xs = (box[0], 0.5 * (box[0] + box[1]), box[1])
    ys = (box[2], 0.5 * (box[2] + box[3]), box[3])
    ts = (box[4], 0.5 * (box[4] + box[5]), box[5])
    return [np.array(p) for p in itertools.product(xs, ys, ts)]


# ----------------------------------------------------------------------------- the grid
def test_neighbouring_cells_share_their_faces_bit_for_bit():
    flat = np.arange(GRID.nx * GRID.ny * GRID.nt)
    b = GRID.boxes(flat).reshape(GRID.nx, GRID.ny, GRID.nt, 6)
    assert np.array_equal(b[1:, :, :, 0], b[:-1, :, :, 1])  # x_lo of i+1 is x_hi of i
    assert np.array_equal(b[:, 1:, :, 2], b[:, :-1, :, 3])
    assert np.array_equal(b[:, :, 1:, 4], b[:, :, :-1, 5])
    assert b[0, 0, 0, 4] == -math.pi and b[0, 0, -1, 5] == pytest.approx(math.pi, abs=1e-15)
    assert np.array_equal(GRID.index_of(GRID.boxes(flat)), flat)  # each box names its cell


@settings(derandomize=True, max_examples=150, deadline=None)
@given(st.integers(-2, GRID.nx + 2), st.integers(-2, GRID.ny + 2), st.integers(-15, 30),
       st.integers(0, 4), st.integers(0, 4), st.integers(0, 14),
       st.sampled_from([0.0, 1e-13, -1e-13, 0.37]))
def test_the_cover_holds_every_pose_of_a_box_even_on_the_cells_faces(i, j, k, di, dj, dk,
                                                                    jitter):
    """Boxes whose faces lie on cell faces (or an ulp off): every corner and face pose of the
    box inside the grid lies in a marked cell (exact indices), and the cover marks no cell
    farther than η from the box."""
    c, ct = GRID.cell, GRID.cell_theta
    box = np.array([GRID.x0 + i * c + jitter, GRID.x0 + (i + di) * c,
                    GRID.y0 + j * c, GRID.y0 + (j + dj) * c - jitter,
                    -math.pi + k * ct, -math.pi + (k + dk) * ct + jitter])
    box = np.concatenate([np.sort(box[0:2]), np.sort(box[2:4]), np.sort(box[4:6])])
    out = np.zeros(GRID.shape, dtype=bool)
    GRID.cover(box[None], out)
    cells = CellSet(GRID, out)
    for p in _box_poses(box):
        ii, jj, kk = _exact_cell(GRID, p)
        if ii and jj:  # inside the grid's box
            assert any(out[a, b, t] for a in ii for b in jj for t in kk), p
            assert cells.contains(p)
    # tightness: a marked cell meets the box grown by a tiny margin
    for a, b, t in zip(*np.nonzero(out), strict=True):
        cb = GRID.boxes(np.array([np.ravel_multi_index((a, b, t), GRID.shape)]))[0]
        assert cb[0] <= box[1] + 1e-8 and cb[1] >= box[0] - 1e-8
        assert cb[2] <= box[3] + 1e-8 and cb[3] >= box[2] - 1e-8


def test_a_box_of_a_full_turn_marks_every_heading_and_parts_outside_the_grid_are_dropped():
    box = np.array([[GRID.x0 - 50.0, GRID.x0 + 0.1, GRID.y0 + 3.0, GRID.y0 + 3.0,
                     2.0, 2.0 + 2 * math.pi]])
    out = np.zeros(GRID.shape, dtype=bool)
    GRID.cover(box, out)
    assert out[0, 1, :].all() and out.sum() == GRID.nt  # one xy cell, every heading


def test_bad_grids_name_the_value():
    with pytest.raises(ValidationError, match="cell: expected"):
        CellGrid(0.0, 0.0, 0.0, 3, 3, 3)
    with pytest.raises(ValidationError, match="nt: expected an integer"):
        CellGrid(0.0, 0.0, 1.0, 3, 3, 0)
    with pytest.raises(ValidationError, match="use larger cells"):
        CellGrid(0.0, 0.0, 1.0, 1 << 12, 1 << 12, 1 << 5)
    with pytest.raises(ValidationError, match="box: expected finite"):
        CellGrid.over([0.0, -1.0, 0.0, 1.0], 1.0, 0.1)
    with pytest.raises(ValidationError, match="live: expected a bool array"):
        CellSet(GRID, np.zeros((2, 2, 2), dtype=bool))


# ----------------------------------------------------------------------------- the bound
def test_the_bound_is_the_minimum_area_ellipse_of_every_corner_of_every_live_cell():
    rng = np.random.default_rng(3)
    live = rng.random(GRID.shape) < 0.02
    live[:, :, 4:9] = False  # a gap of headings: the arc leaves it out
    cells = CellSet(GRID, live)
    bound = cells.bound()
    every = GRID.boxes(np.flatnonzero(live))
    oracle = paving_bound(every)  # the ellipse of all corners (not only each row's ends)
    assert np.allclose(bound.location.center, oracle.location.center, atol=1e-9)
    assert np.allclose(bound.location.shape, oracle.location.shape, rtol=1e-9, atol=1e-9)
    corners = np.concatenate([every[:, [0, 2]], every[:, [1, 2]], every[:, [0, 3]],
                              every[:, [1, 3]]])
    assert bound.location.contains(corners).all()
    for t in np.concatenate([every[:, 4], every[:, 5]]):
        assert bound.orientation.contains(float(t))
    gap = -math.pi + 6.5 * GRID.cell_theta  # a heading no live cell has
    assert not bound.orientation.contains(gap)


# ----------------------------------------------------------------------------- the cut
def _room_grid(cell=4.0, cell_theta_deg=6.0) -> CellGrid:
    x0, x1, y0, y1 = FIELD.extent()
    return CellGrid.over([x0, x1, y0, y1], cell, math.radians(cell_theta_deg))


def _test(beams, q):
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)

    def test(boxes, min_xy, min_theta):
        return qrelaxed_paving(FIELD, beams, bounds, q, boxes,
                               config=PavingConfig(min_xy=min_xy, min_theta=min_theta,
                                                   max_evaluations=boxes.shape[0]))
    return test


def test_a_cut_keeps_every_cell_holding_a_pose_that_fits_and_blocks_only_drop_cells():
    """Oracle: single poses on a lattice around the pose (across several cells' faces) that
    have at most q bad beams by the point test; each lies in a kept cell. The block pre-test
    keeps a subset of the cells the cell-by-cell test keeps."""
    grid = _room_grid()
    rng = np.random.default_rng(11)
    pose = np.array([70.0, 25.0, 0.4])
    beams = room_scan(pose, rng, n_short=4)
    q = 9
    full = CellSet.full(grid)
    by_blocks = cut(full, _test(beams, q))
    by_cells = cut(full, _test(beams, q), block=1)
    assert by_blocks.cells.count > 0
    assert not (by_blocks.cells.live & ~by_cells.cells.live).any()
    assert by_blocks.evaluations < by_cells.evaluations
    assert by_blocks.cells.contains(pose)
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)
    d = np.arange(-3.0, 3.01, 0.5)  # around the pose, across several cells' faces
    dt = np.radians(np.arange(-4.0, 4.01, 0.5))
    lattice = np.array([pose + np.array([a, b, t]) for a in d for b in d for t in dt])
    bad = bad_beam_bounds(FIELD, beams, bounds, lattice)
    fits = lattice[bad <= q]
    assert fits.shape[0] > 0
    for p in fits:
        assert by_blocks.cells.contains(p), p


def test_a_global_start_converges_in_the_room_and_holds_the_pose_at_every_step():
    """From every cell of the room, along a path with scans at the declared bounds, short
    readings and odometry errors at the corners of the declared box: the cells hold the pose
    at every step, and the set becomes a consensus (converged) that holds it."""
    rng = np.random.default_rng(5)
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)
    est = BeamSetEstimator(FIELD, bounds, ODO, BeamSetConfig(
        q_fraction=0.1, cell_xy=2.0, cell_theta=math.radians(2.0), fit_fraction=None,
        converged_semi_axis=12.0))
    state = est.initial_global()
    assert state.cells is not None and state.cells.count == int(np.prod(state.cells.grid.shape))
    pose = np.array([20.0, 20.0, 0.0])
    steps = [np.array([10.0, 0.0, 0.02])] * 8 + [np.array([6.0, 0.0, 0.3])] * 4
    converged_at = None
    for n, u in enumerate(steps):
        up = est.correct(state, room_scan(pose, rng, n_short=3))
        state = up.state
        assert up.status is BeamStatus.REDUCED
        assert state.consensus.contains(pose)
        if state.cells is not None:
            assert state.cells.contains(pose)
        elif converged_at is None:
            converged_at = n
        lim = ODO.limits(OdometryIncrement(*u))
        err = np.array(lim) * rng.choice([-1.0, 1.0], 3)  # a corner of the error box
        state = est.predict(state, OdometryIncrement(*u))
        pose = compose(pose, u + err)
        assert state.consensus.contains(pose)
        if state.cells is not None:
            assert state.cells.contains(pose)
    assert converged_at is not None and converged_at <= 8
    assert state.cells is None and state.consensus.max_semi_axis <= 12.0 + 8.0


def test_moved_cells_hold_the_corners_of_each_cell_moved_by_every_extreme_error():
    grid = _room_grid(cell=5.0, cell_theta_deg=10.0)
    live = np.zeros(grid.shape, dtype=bool)
    live[10, 5, 3] = live[11, 5, 35] = live[4, 9, 0] = True
    cells = CellSet(grid, live)
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)
    est = BeamSetEstimator(FIELD, bounds, ODO, BeamSetConfig(
        cell_xy=5.0, cell_theta=math.radians(10.0), converged_semi_axis=0.1))
    u = OdometryIncrement(12.0, -3.0, 0.4)
    moved = est.predict(BeamState(cells.bound(), cells), u)
    assert moved.cells is not None
    lim = ODO.limits(u)
    for box in grid.boxes(np.flatnonzero(live)):
        for p in _box_poses(box):
            for e in itertools.product(*[(-v, v) for v in lim]):
                q = compose(p, np.array([u.dx, u.dy, u.dtheta]) + np.array(e))
                assert moved.cells.contains(q), (p, e)


def test_cell_settings_name_the_setting():
    with pytest.raises(ValidationError, match="cell_xy"):
        BeamSetConfig(cell_xy=0.0)
    with pytest.raises(ValidationError, match="cell_theta"):
        BeamSetConfig(cell_theta=-1.0)
    with pytest.raises(ValidationError, match="relocalize_semi_axis"):
        BeamSetConfig(relocalize_semi_axis=0.0)


def test_the_room_scan_oracle_is_exact():
    """The cast used above hits the walls at the distance the geometry gives."""
    r = cast_room(np.array([30.0, 46.0, 0.0]))
    k = int(np.argmin(np.abs(BEARINGS)))  # straight ahead: the pillar's face at x = 40
    assert r[k] == pytest.approx(10.0, abs=1e-12)


def test_a_wide_consensus_is_searched_as_cells_and_comes_back_small():
    """Relocalization (step 6): a consensus wider than ``relocalize_semi_axis`` is searched as
    the cells of its box within its ellipse. The pose stays inside at every step, including
    on the cells' faces of the first cut, and the set converges to a small consensus again;
    with ``relocalize_semi_axis=None`` the same scans are paved as a consensus."""
    rng = np.random.default_rng(8)
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)
    cfg = dict(q_fraction=0.1, cell_xy=2.0, cell_theta=math.radians(2.0), fit_fraction=None,
               converged_semi_axis=12.0, relocalize_semi_axis=30.0)
    est = BeamSetEstimator(FIELD, bounds, ODO, BeamSetConfig(**cfg))
    pose = np.array([20.0, 20.0, 0.0])
    wide = est.initial(pose + np.array([15.0, -10.0, 0.0]), 40.0, math.radians(20.0))
    assert wide.consensus.contains(pose) and wide.consensus.max_semi_axis > 30.0
    up = est.correct(wide, room_scan(pose, rng, n_short=3))
    assert up.status is BeamStatus.REDUCED
    assert up.state.consensus.contains(pose)
    assert up.state.cells is None or up.state.cells.contains(pose)
    assert up.state.consensus.max_semi_axis < wide.consensus.max_semi_axis
    state, back = up.state, None
    for n in range(8):
        u = np.array([10.0, 0.0, 0.02])
        state = est.predict(state, OdometryIncrement(*u))
        pose = compose(pose, u)
        up = est.correct(state, room_scan(pose, rng, n_short=3))
        state = up.state
        assert state.consensus.contains(pose)
        if state.cells is not None:
            assert state.cells.contains(pose)
        elif back is None:
            back = n
    assert back is not None and state.cells is None
    plain = BeamSetEstimator(FIELD, bounds, ODO, BeamSetConfig(
        **{**cfg, "relocalize_semi_axis": None}))
    up = plain.correct(wide, room_scan(np.array([20.0, 20.0, 0.0]), rng, n_short=3))
    assert up.state.cells is None and up.state.consensus.contains(np.array([20.0, 20.0, 0.0]))


def test_cells_moved_off_the_grid_restart_a_global_search():
    """A cut set pushed wholly off the grid (the conditions failed) becomes every cell, not an
    error: the set stays a set that the next scans can cut."""
    bounds = BeamBounds(E_R, 0.0, FIELD.seed_gap)
    est = BeamSetEstimator(FIELD, bounds, ODO, BeamSetConfig(cell_xy=5.0,
                                                             cell_theta=math.radians(10.0)))
    grid = est.global_grid()
    live = np.zeros(grid.shape, dtype=bool)
    live[-1, 3, 0] = True  # the last column, heading ≈ −π: backing up moves it along +x
    cells = CellSet(grid, live)
    moved = est.predict(BeamState(cells.bound(), cells), OdometryIncrement(-60.0, 0.0, 0.0))
    assert moved.cells is not None and moved.cells.count == int(np.prod(grid.shape))
    assert moved.consensus.orientation.is_full
