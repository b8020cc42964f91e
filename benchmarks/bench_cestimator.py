"""Benchmark: one C-estimator cycle, the EKF update on the same data, prediction throughput.

Run: ``python benchmarks/bench_cestimator.py`` (about a minute).

* One estimation cycle on the paper map (360 beams, default N = 57 hypotheses, closed-form
  fusion), broken down into prediction (hypotheses cast and scored), assignment (the chosen
  hypothesis cast with every beam, and the gates), fitting (bounded lines) and fusion
  (consistency tests, orientation and location fusion). Target ≤ 2 ms per cycle; the paper's
  C implementation needed "a few tenths of a second" on a SUN-3/80 (section 5).
* The EKF update (same matching and lines, Gaussian update) on the same scans, timed right after
  the cycle on each scan (both best of 3), so that both see the same machine load.
* ``predict_uncertainty`` throughput (configurations/s) on a planner-like grid with 1 and 2
  numba threads (the SUF planner needs ~1.5 M configurations in ≤ 10 s on 2 cores), and, as a
  baseline measured in the same run, the same poses computed one (x, y, θ) at a time without
  the θ-invariant grouping.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
import shapely

from setfusion.estimator import (
    CEstimator,
    Consensus,
    EkfLocalizer,
    PriorModel,
    predict_uncertainty,
    predict_uncertainty_grid,
)
from setfusion.estimator.prediction import predict_constraints
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world import OdometryErrorBounds, free_mask, load_paper_map, paper_sensor


def _cases(world, sensor, n, rng):
    poly = world.areas["B"]
    out = []
    while len(out) < n:
        xy = rng.uniform([0, 40], [180, 120])
        if shapely.contains_xy(poly, xy[0], xy[1]) and free_mask(world, xy[None], 9.0)[0]:
            X = np.array([xy[0], xy[1], rng.uniform(-math.pi, math.pi)])
            E = Ellipsoid.from_axes([0, 0], rng.uniform(1.0, 4.0, 2), rng.uniform(0, math.pi))
            w = rng.uniform(0.01, 0.05)
            prior = Consensus(Ellipsoid(X[:2] - E.sample(rng, 1)[0], E.shape),
                              AngleInterval(X[2] + rng.uniform(-w, w), w))
            out.append((X, prior, sensor.measure(world, X, rng)))
    return out


def _ekf(world, sensor, prior):
    bounds = OdometryErrorBounds(distance_scale=0.02, distance_noise=0.2)
    P = np.diag([prior.max_semi_axis**2 / 9, prior.max_semi_axis**2 / 9,
                 prior.orientation.halfwidth**2 / 9])
    return EkfLocalizer(world, sensor, bounds, prior.pose, P)


def bench_cycle_vs_ekf(world, sensor, cases, repeats=3):
    """Cycle and EKF update timed back to back on each scan (best of ``repeats`` each).

    Interleaving puts both under the same machine load; the best of a few repeats removes the
    scheduler's spikes from a shared machine. Returns the medians (ms) of both.
    """
    est = CEstimator(world, sensor)
    for _, prior, scan in cases[:20]:  # warm-up (compilation, caches)
        est.estimate(prior, scan)
        _ekf(world, sensor, prior).update(scan)
    rows, ekf = [], []
    t0 = time.perf_counter()
    for _, prior, scan in cases:
        best = None
        for _ in range(repeats):
            t = est.estimate(prior, scan).timings
            if best is None or t.total < best.total:
                best = t
        rows.append((best.prediction, best.assignment, best.fitting, best.fusion, best.total))
        ekf.append(min(_ekf(world, sensor, prior).update(scan).timings["total"]
                       for _ in range(repeats)))
    wall = (time.perf_counter() - t0) / len(cases)
    a = 1e3 * np.array(rows)
    print(f"C-estimator cycle ({len(cases)} scans, 360 beams, N = "
          f"{est.config.matching.n_hypotheses}, closed form; best of {repeats} per scan), ms:")
    for name, col in zip(("prediction", "assignment", "fitting", "fusion", "total"), a.T,
                         strict=True):
        print(f"  {name:11s} mean {col.mean():6.3f}  median {np.median(col):6.3f}  "
              f"p95 {np.quantile(col, 0.95):6.3f}")
    print(f"  target <= 2 ms; paper: a few tenths of a s (wall per scan, both methods and "
          f"repeats: {1e3 * wall:.1f} ms)")
    e = 1e3 * np.array(ekf)
    print(f"EKF update (same scans, interleaved): median {np.median(e):.3f} ms, "
          f"mean {e.mean():.3f} ms")
    return float(np.median(a[:, 4])), float(np.median(e))


def bench_prediction(world, sensor):
    prior = PriorModel(3.0, 0.03)
    xs = np.linspace(2, 178, 120)
    ys = np.linspace(2, 118, 80)
    thetas = -math.pi + np.arange(36) * (2 * math.pi / 36)  # multiples of the 1° beam step
    n = xs.size * ys.size * thetas.size
    # compile every kernel on the timed path first: a small grid does not reach them all, and a
    # cold numba cache would otherwise put the compilation into the first timed figure
    predict_uncertainty_grid(world, sensor, xs, ys, thetas, prior)
    for nt in (1, 2):
        numba.set_num_threads(nt)
        t0 = time.perf_counter()
        predict_uncertainty_grid(world, sensor, xs, ys, thetas, prior)
        dt = time.perf_counter() - t0
        print(f"predict_uncertainty_grid, {nt} thread(s): {n} configurations in {dt:.2f} s = "
              f"{n / dt / 1e6:.2f} M configurations/s "
              f"(1.5 M would take {1.5e6 / (n / dt):.2f} s)")
    numba.set_num_threads(2)
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(2, 178, 20000), rng.uniform(2, 118, 20000),
                             rng.uniform(-math.pi, math.pi, 20000)])
    t0 = time.perf_counter()
    predict_uncertainty(world, sensor, poses, prior)
    dt_u = time.perf_counter() - t0
    print(f"predict_uncertainty, 20000 scattered poses (no sharing), 2 threads: "
          f"{20000 / dt_u:.0f} configurations/s")
    # baseline: the grid's poses one at a time (no grouping, no batching), on a subset
    sub = np.array([[x, y, t] for x in xs[::20] for y in ys[::20] for t in thetas[::6]])
    t0 = time.perf_counter()
    for q in sub:
        predict_constraints(world, sensor, q[None], prior=prior)  # per pose, no grouping
    dt_b = (time.perf_counter() - t0) / len(sub)
    t0 = time.perf_counter()
    predict_uncertainty(world, sensor, sub, prior)
    dt_g = (time.perf_counter() - t0) / len(sub)
    print(f"baseline one pose at a time: {1e6 * dt_b:.1f} µs/configuration; batched & grouped "
          f"on the same {len(sub)} poses: {1e6 * dt_g:.1f} µs/configuration "
          f"(x{dt_b / dt_g:.1f})")


def main() -> None:
    world, sensor = load_paper_map(), paper_sensor()
    rng = np.random.default_rng(0)
    cases = _cases(world, sensor, 400, rng)
    t_cycle, t_ekf = bench_cycle_vs_ekf(world, sensor, cases)
    print(f"C-estimator cycle / EKF update (medians, same scans, same run): "
          f"x{t_cycle / t_ekf:.2f}   (target <= 1.0)")
    bench_prediction(world, sensor)


if __name__ == "__main__":
    main()
