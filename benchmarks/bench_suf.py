"""Benchmark of the SUF planner on the paper's map.

Run: ``python benchmarks/bench_suf.py``. Prints

* the time to compute the field at 1 in × 1 in × 5° (≈ 1.5 M configurations; target ≤ 10 s on
  this 2-core machine) and at two coarser resolutions, with numba on 1 and on all threads;
* the baseline measured in the same run: the prediction called on configurations that share
  nothing (random headings, so no two have the same beam phase and every one is cast and
  fused on its own), extrapolated to the full grid, and the ratio to the field's time;
* the planning time of both paper paths (graph construction, search, refinement, waypoints).
"""

from __future__ import annotations

import math
import os
import tempfile
import time

import numba
import numpy as np

from planning.cache import FieldCache
from planning.field import GridSpec, compute_suf_field, default_prior
from planning.suf import PlannerConfig, plan_paper_paths
from setfusion.estimator.prediction import predict_uncertainty
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import load_paper_map


def main() -> None:
    world, sensor = load_paper_map(), paper_sensor()
    n_threads = numba.get_num_threads()
    print(f"machine: {os.cpu_count()} cores, numba threads {n_threads}")
    cache = FieldCache(tempfile.mkdtemp(prefix="bench-suf-"))
    # warm-up (numba compilation is cached on disk, but the first call still loads it)
    compute_suf_field(world, sensor, GridSpec(6, 6, 45), cache=cache, use_cache=False,
                      progress=False)

    grids = [GridSpec(4, 4, 20), GridSpec(2, 2, 10), GridSpec(1, 1, 5)]
    full_time = math.nan
    full_free = 0
    print("\nfield computation (use_cache=False), best of 3:")
    head = f"{n_threads} threads"
    print(f"{'grid':>20} {'configs':>10} {'free':>10} {'1 thread':>10} {head:>11}")
    for g in grids:
        row = []
        for threads in (1, n_threads):
            numba.set_num_threads(threads)
            best = math.inf
            for _ in range(3):
                t0 = time.perf_counter()
                f = compute_suf_field(world, sensor, g, cache=cache, use_cache=False,
                                      progress=False)
                best = min(best, time.perf_counter() - t0)
            row.append(best)
        numba.set_num_threads(n_threads)
        n_free = int(f.free.sum()) * f.thetas.shape[0]
        label = f"{g.dx:g}x{g.dy:g}x{g.dtheta_deg:g}°"
        print(f"{label:>20} {f.n_configurations:>10} {n_free:>10} {row[0]:>9.3f}s {row[1]:>10.3f}s")
        if g.dx == 1.0:
            full_time, full_free = row[1], n_free

    # baseline: configurations that share nothing (every one cast and fused alone)
    rng = np.random.default_rng(0)
    f = compute_suf_field(world, sensor, GridSpec(1, 1, 5), cache=cache, progress=False)
    fi, fj = np.nonzero(f.free)
    pick = rng.choice(fi.shape[0], 20000)
    poses = np.column_stack([f.xs[fi[pick]], f.ys[fj[pick]], rng.uniform(0, 2 * math.pi, 20000)])
    t0 = time.perf_counter()
    predict_uncertainty(world, sensor, poses, default_prior())
    per = (time.perf_counter() - t0) / poses.shape[0]
    base = per * full_free
    print(f"\nbaseline (no sharing between headings): {per * 1e6:.1f} µs/config -> "
          f"{base:.1f} s for the {full_free} free configurations at 1x1x5°")
    print(f"field at 1x1x5°: {full_time:.3f} s (target <= 10 s): {base / full_time:.0f}x faster "
          f"than the baseline")
    t0 = time.perf_counter()
    f = compute_suf_field(world, sensor, GridSpec(1, 1, 5), cache=cache, progress=False)
    print(f"cached load at 1x1x5°: {time.perf_counter() - t0:.3f} s (from_cache={f.from_cache})")

    # planning both paths on the full-resolution field (field from the cache)
    t0 = time.perf_counter()
    pp = plan_paper_paths(world, sensor, config=PlannerConfig(), cache=cache)
    total = time.perf_counter() - t0
    print(f"\nplanning both paper paths at 1x1x5° (field cached): {total:.2f} s")
    print(f"  graph: {pp.graph.n_nodes} nodes, {pp.graph.edge_u.size} edges "
          f"({pp.graph.n_exact_checks} exact swept-disk checks), {pp.timings['graph']:.2f} s")
    for name, p in (("a (shortest)", pp.shortest), ("b (SUF)", pp.suf)):
        t = p.timings
        r = p.refinement
        print(f"  path {name}: λ={p.lam:g}, length {p.length:.1f} in, ∫f {p.field_integral:.0f} "
              f"in², {p.waypoints.n} waypoints; search {t['search']:.3f} s, refine "
              f"{t['refine']:.2f} s ({r.solver_status}, accepted={r.accepted}), waypoints "
              f"{t['waypoints']:.3f} s")
    print(f"  areas visited: {dict(pp.areas_visited)}")


if __name__ == "__main__":
    main()
