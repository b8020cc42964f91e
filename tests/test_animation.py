"""The run animation: one frame per waypoint visit, a last one at a collision."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from experiments.animation import (
    GIF_MAX_FRAMES,
    LEGEND_INCHES,
    MAP_INCHES,
    animate_run,
    frame_plan,
    frame_trajectory_ends,
    gif_figsize,
)
from experiments.config import load_config
from experiments.localizers import Belief
from experiments.records import TrackerResult, WaypointRecord
from experiments.runner import prepare, simulate
from setfusion import Ellipsoid
from setfusion.world.maps import load_paper_map

AREA_B = [[30.0, 62.0], [60.0, 72.0], [92.0, 72.0], [124.0, 72.0], [150.0, 62.0]]


def test_animation_of_a_collided_run(tmp_path):
    cfg = load_config("test1", {
        "path": {"kind": "waypoints", "waypoints": AREA_B}, "legs": 6, "seed": 3,
        "output": {"figures": False}, "localization": {"kind": "dead_reckoning"},
        "odometry": {"true": {"systematic": {"drift_per_inch": 0.004},
                              "exceed_declared": True}},
    })
    setup = prepare(cfg)
    result = simulate(setup)
    assert result.collided
    ends = frame_trajectory_ends(result)
    assert len(ends) == len(result.records) + 1
    for k, r in zip(ends, result.records, strict=False):
        np.testing.assert_array_equal(result.trajectory[k], r.true_pose)
    assert ends == sorted(ends) and ends[-1] == result.trajectory.shape[0] - 1
    gif = animate_run(tmp_path / "run.gif", setup.world, result, cfg.robot.radius, dpi=50)
    with Image.open(gif) as im:
        assert im.n_frames == len(ends)
        frames = []
        for k in (im.n_frames - 2, im.n_frames - 1):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=int))

    def pure_red(f):  # the collision disk's edge ("red"), not the trajectory's tab:red
        return int(((f[..., 0] > 240) & (f[..., 1] < 60) & (f[..., 2] < 60)).sum())

    assert pure_red(frames[0]) == 0 and pure_red(frames[1]) > 20


def _long_run(n: int) -> TrackerResult:
    """A completed one-leg run of ``n`` waypoints across the paper map (no simulation)."""
    wp = np.stack([np.linspace(20.0, 160.0, n), np.full(n, 60.0)], axis=1)
    recs = []
    for i in range(n):
        pose = np.array([*wp[i], 0.0])
        b = Belief(pose.copy(), Ellipsoid.ball(wp[i], 1.5), None, None)
        recs.append(WaypointRecord(1, i + 1, wp[i].copy(), pose, 0.0, 0.0, 0.0, b, b,
                                   True, True, "ok", 3, 0, 0.0))
    traj = np.array([r.true_pose for r in recs])
    return TrackerResult("completed", "", {}, wp, 1, 1, tuple(recs), None, traj, "c_estimator")


def test_frame_plan_samples_the_whole_run_evenly():
    assert frame_plan(5, 10) == [0, 1, 2, 3, 4]
    plan = frame_plan(1000)
    assert len(plan) == GIF_MAX_FRAMES and plan[0] == 0 and plan[-1] == 999
    steps = np.diff(plan)
    assert steps.min() >= 4 and steps.max() <= 6  # evenly spaced, not the first 200


def test_gif_of_a_long_run_spans_its_first_and_last_visit(tmp_path):
    # the sampled GIF's last frame is the full GIF's last frame (the run's end), not the
    # frame of the max_frames-th visit; and the GIF is sized to the map's aspect ratio
    world = load_paper_map()
    result = _long_run(14)
    sampled = animate_run(tmp_path / "s.gif", world, result, 9.0, max_frames=4, dpi=20)
    full = animate_run(tmp_path / "f.gif", world, result, 9.0, max_frames=100, dpi=20)

    def frame(path, k):
        with Image.open(path) as im:
            n = im.n_frames
            im.seek(n - 1 if k < 0 else k)
            return n, np.asarray(im.convert("RGB"), dtype=int), im.size

    n_s, last_s, size = frame(sampled, -1)
    n_f, last_f, _ = frame(full, -1)
    _, first_f, _ = frame(full, 0)
    _, first_s, _ = frame(sampled, 0)
    assert (n_s, n_f) == (4, 14)
    np.testing.assert_array_equal(last_s, last_f)
    np.testing.assert_array_equal(first_s, first_f)
    _, fourth_f, _ = frame(full, 3)
    assert np.abs(last_s - fourth_f).sum() > 0  # not the truncated run's last frame
    x0, y0, x1, y1 = world.boundary.bounds
    pad = 0.05 * max(x1 - x0, y1 - y0)  # the GIF's view: the map and a margin
    fw, fh = gif_figsize((x0 - pad, y0 - pad, x1 + pad, y1 + pad))
    assert size == pytest.approx((fw * 20, fh * 20), abs=2)


def test_gif_size_follows_the_maps_aspect_ratio():
    wide = gif_figsize((0.0, 0.0, 1200.0, 300.0))
    tall = gif_figsize((0.0, 0.0, 300.0, 1200.0))
    assert wide[0] - LEGEND_INCHES - 1.0 == pytest.approx(MAP_INCHES)
    assert (wide[1] - 1.0) == pytest.approx(MAP_INCHES / 4)
    assert tall[1] - 1.0 == pytest.approx(MAP_INCHES)
    assert tall[0] - LEGEND_INCHES - 1.0 == pytest.approx(MAP_INCHES / 4)


def test_a_safe_halt_ends_the_gif_with_the_robot_where_it_stopped(tmp_path):
    result = _long_run(3)
    traj = np.vstack([result.trajectory, [[100.0, 60.0, 0.0]]])
    halted = TrackerResult("halted_safely", "no certified motion", {"leg": 2, "waypoint": 2},
                           result.waypoints, 2, 1, result.records, None, traj, "c_estimator")
    ends = frame_trajectory_ends(halted)
    assert ends == [0, 1, 2, 3]
    gif = animate_run(tmp_path / "h.gif", load_paper_map(), halted, 9.0, dpi=30)
    with Image.open(gif) as im:
        assert im.n_frames == 4
        im.seek(3)
        f = np.asarray(im.convert("RGB"), dtype=int)
    orange = (f[..., 0] > 230) & (abs(f[..., 1] - 140) < 30) & (f[..., 2] < 40)
    assert int(orange.sum()) > 10  # the halted disk's darkorange edge


def test_the_notebook_player_holds_the_sampled_frames_and_closes_its_figure():
    import base64
    import io
    import re

    import matplotlib.pyplot as plt

    from experiments.animation import run_animation_html

    world = load_paper_map()
    before = plt.get_fignums()
    html = run_animation_html(world, _long_run(14), 9.0, max_frames=5, dpi=20)
    assert plt.get_fignums() == before
    frames = re.findall(r'frames\[(\d+)\] = "data:image/png;base64,([^"]+)"', html)
    assert [int(k) for k, _ in frames] == list(range(5))
    with Image.open(io.BytesIO(base64.b64decode(frames[-1][1]))) as im:
        size = im.size
    x0, y0, x1, y1 = world.boundary.bounds
    pad = 0.05 * max(x1 - x0, y1 - y0)
    fw, fh = gif_figsize((x0 - pad, y0 - pad, x1 + pad, y1 + pad))
    assert size == pytest.approx((fw * 20, fh * 20), abs=2)  # sized to the map
    assert len(re.findall(r'frames\[\d+\]', run_animation_html(world, _long_run(3), 9.0,
                                                                dpi=20))) == 3
