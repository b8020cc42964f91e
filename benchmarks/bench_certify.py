"""Benchmark of leg certificates against planning the path, measured in the same run.

Run: ``python benchmarks/bench_certify.py``. Prints

* the planning time of both paper paths with the field cached (the experiments' grid, 4 in ×
  4 in × 15°; the baseline: graph search and waypoints, no refinement, no certification);
* the time to certify one leg (µs, median over every leg of both paths, from a 1 in disk and a
  0.02 rad interval around each waypoint, the tracker's initial set) with the default sweep
  step and with a fine one;
* the ratio: certifying every leg of a path against planning it;
* the planning time of a certified paper path (path b, field cached: the SUF plan, the predicted
  sets at its waypoints, every leg certified and repaired by
  :func:`planning.certified.plan_certified`)
  against the uncertified plan of the same path in the same run.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from typing import Any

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
    bench_certified_planning(world, sensor, cfg, cache)


def bench_certified_planning(world: Any, sensor: Any, cfg: PlannerConfig,
                             cache: FieldCache) -> None:
    """Certified path b against the uncertified one, field and graph cached."""
    from planning.certified import CertifiedPlannerConfig, plan_certified, predicted_sets
    from planning.graph import WorldCollisionChecker, build_grid_graph
    from planning.suf import compute_suf_field, plan_path

    radius = world.robot_radius if world.robot_radius is not None else 9.0
    checker = WorldCollisionChecker(world, radius)
    pc = WorldCollisionChecker(world, radius + cfg.path_margin)
    suf = compute_suf_field(world, sensor, cfg.grid, cfg.prior, robot_radius=radius,
                            measure=cfg.measure, cache=cache, checker=checker)
    graph = build_grid_graph(suf.xs, suf.ys, pc, connectivity=cfg.connectivity,
                             free=suf.free & (suf.clearance >= pc.radius),
                             clearance=suf.clearance)
    s, g = world.configuration("s"), world.configuration("g")
    bounds = default_odometry_bounds()
    pred = predicted_sets(world, sensor)
    ccfg = CertifiedPlannerConfig(initial_radius=1.0, initial_halfwidth=0.02)
    plan_certified(world, suf, graph, s, g, checker, pred, bounds, lam=cfg.lam_suf,
                   config=cfg, plan_checker=pc, certified=ccfg)  # warm-up (numba)
    t0 = time.perf_counter()
    plan_path(suf, graph, s, g, checker, lam=cfg.lam_suf, config=cfg, plan_checker=pc)
    t_plain = time.perf_counter() - t0
    t0 = time.perf_counter()
    cp, _ = plan_certified(world, suf, graph, s, g, checker, pred, bounds, lam=cfg.lam_suf,
                           config=cfg, plan_checker=pc, certified=ccfg)
    t_cert = time.perf_counter() - t0
    print(f"path b uncertified: {t_plain * 1e3:.1f} ms; certified ({len(cp.certificates)} legs, "
          f"certified={cp.certified}, {cp.repairs} repairs): {t_cert * 1e3:.1f} ms = "
          f"{t_cert / t_plain:.2f} × uncertified")


if __name__ == "__main__":
    main()
