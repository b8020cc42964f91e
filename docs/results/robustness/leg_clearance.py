"""Straight-leg clearance of test 1's planned waypoints at laser range errors 0.5, 1 and 1.5 in.

Run from a checkout: ``python docs/results/robustness/leg_clearance.py OUT.json``. It plans test
1 (``configs/test1.yaml``) with ``sensor.range_error`` set to each value and prints, per value,
the number of waypoints and the smallest distance from a straight leg between consecutive
waypoints to an obstacle or the boundary, minus the robot's radius, next to ``path_margin``.
``leg_clearance.json`` holds its output for the commit before the margin fix (995cc27) and for
the current code; ``docs/robustness.md`` reads it.
"""

import json
import sys

import numpy as np
from shapely.geometry import LineString
from shapely.ops import unary_union

from experiments.config import load_config
from experiments.runner import prepare

out = {}
for err in (0.5, 1.0, 1.5):
    cfg = load_config("test1", {"sensor": {"range_error": err}})
    setup = prepare(cfg)
    world = setup.world
    obstacles = unary_union(list(world.obstacles))
    wp = np.asarray(setup.waypoints)
    clearance = min(
        min(obstacles.distance(leg), world.boundary.exterior.distance(leg))
        for leg in (LineString([a[:2], b[:2]]) for a, b in zip(wp[:-1], wp[1:], strict=True))
    )
    out[str(err)] = {"n_waypoints": len(wp),
                     "min_leg_clearance_minus_radius": round(clearance - cfg.robot.radius, 4),
                     "path_margin": cfg.path.planner.path_margin}
    print(err, out[str(err)], flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
