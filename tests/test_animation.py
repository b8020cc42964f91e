"""The run animation: one frame per waypoint visit, a last one at a collision."""

from __future__ import annotations

import numpy as np
from PIL import Image

from experiments.animation import animate_run, frame_trajectory_ends
from experiments.config import load_config
from experiments.runner import prepare, simulate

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
