"""Benchmark of leg certificates against planning the path, measured in the same run.

Run: ``python benchmarks/bench_certify.py``. Prints

* the planning time of both paper paths with the field cached (the experiments' grid, 4 in ×
  4 in × 15°; the baseline: graph search and waypoints, no refinement, no certification);
* the time to certify one leg (µs, median over every leg of both paths, from a 1 in disk and a
  0.02 rad interval around each waypoint, the tracker's initial set) with the default sweep
  step and with a fine one;
* the ratio: certifying every leg of a path against planning it.
"""

from __future__ import annotations

import statistics
import tempfile
import time

import numpy as np

from planning.cache import FieldCache
from planning.certify import CertifyConfig, certify_leg
from planning.suf import GridSpec, PlannerConfig, default_odometry_bounds, plan_paper_paths
from setfusion.estimator.state import Consensus
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import load_paper_map


def main() -> None:
    world, sensor = load_paper_map(), paper_sensor()
    cache = FieldCache(tempfile.mkdtemp(prefix="bench-certify-"))
    cfg = PlannerConfig(grid=GridSpec(dx=4.0, dy=4.0, dtheta_deg=15.0), refine=False)  # configs'
    plan_paper_paths(world, sensor, config=cfg, cache=cache)  # fills the cache
    t0 = time.perf_counter()
    paths = plan_paper_paths(world, sensor, config=cfg, cache=cache)
    t_plan = time.perf_counter() - t0
    print(f"plan both paper paths, field cached (no refinement): {t_plan * 1e3:.1f} ms")
    bounds = default_odometry_bounds()
    radius = world.robot_radius if world.robot_radius is not None else 9.0
    legs = []
    for planned in (paths.shortest, paths.suf):
        wp = planned.waypoints.waypoints
        legs += [(wp[i], wp[i + 1, :2]) for i in range(wp.shape[0] - 1)]
    for label, cc in (("default step 6 in", CertifyConfig()),
                      ("fine step 1 in", CertifyConfig(step=1.0))):
        times = []
        certified = 0
        for _ in range(5):
            for pose, target in legs:
                c = Consensus.around(np.asarray(pose, dtype=float), 1.0, 0.02)
                t = time.perf_counter()
                cert = certify_leg(world, c, target, bounds, radius, config=cc)
                times.append(time.perf_counter() - t)
                certified += cert.certified
        med = statistics.median(times)
        total = med * len(legs)
        print(f"certify one leg ({label}): median {med * 1e6:.0f} µs over {len(times)} "
              f"({certified // 5}/{len(legs)} legs certified); every leg of both paths "
              f"{total * 1e3:.1f} ms = {total / t_plan:.3f} × planning them")


if __name__ == "__main__":
    main()
