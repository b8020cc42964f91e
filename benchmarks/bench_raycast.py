"""Ray-casting throughput on the paper map, side by side with ir-sim's 2-D lidar.

Run:  python benchmarks/bench_raycast.py            (about 20-40 s; needs `pip install ir-sim`
                                                    for the side-by-side, else it says so)

Same map (the six obstacles of setfusion/world/maps/paper.yaml, its 24 edges; the surface's
edge is not a wall in either), same 360 beams over 2π (ir-sim's angle list, 1° apart), the
same 60 in maximum range and the same random free poses. Measured in this run:

* ir-sim 2.12 ``Lidar2D.step`` (its whole sensor routine: broad phase with its STRtree,
  gathering edges, numpy kernel), one pose at a time;
* ir-sim's bare numpy kernel ``cast_ray_segments`` (every beam against every edge);
* a numba every-beam-against-every-edge kernel (the obvious compiled baseline);
* ours: ``LaserSensor.ideal_scan`` and ``cast_scan`` one pose at a time (the estimator's
  use), and ``cast_scan`` on a batch of poses (the planner's use), on 1 and on 2 threads.

Targets: >= 20 M rays/s on one core for full scans; >= 40x ir-sim's sensor routine.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import tempfile
import time

import numba
import numpy as np
from numba import njit

from setfusion.world import LaserSensor, cast_scan, clearance, load_paper_map

N_SINGLE = 2000  # poses for the one-scan-at-a-time loops (ours)
N_IRSIM = 400  # poses for ir-sim's routine (it is slow)
N_BATCH = 10_000  # poses of a batch
MAX_RANGE = 60.0
N_BEAMS = 360


def _free_poses(world, n, rng):
    out = np.empty((0, 2))
    while len(out) < n:
        p = rng.uniform([0, 0], [180, 120], (4 * n, 2))
        out = np.vstack([out, p[clearance(world, p) >= 9.0]])
    return np.c_[out[:n], rng.uniform(-math.pi, math.pi, n)]


def _best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


@njit(cache=True)
def _brute_force(p0, p1, ox, oy, angles, max_range, out):
    """Every beam against every edge (no culling), the O(K·B) baseline."""
    for i in range(angles.shape[0]):
        dx = math.cos(angles[i])
        dy = math.sin(angles[i])
        best = math.inf
        for k in range(p0.shape[0]):
            ex = p1[k, 0] - p0[k, 0]
            ey = p1[k, 1] - p0[k, 1]
            qx = p0[k, 0] - ox
            qy = p0[k, 1] - oy
            den = dx * ey - dy * ex
            if den == 0.0:
                continue
            r = (qx * ey - qy * ex) / den
            t = (qx * dy - qy * dx) / den
            if 0.0 <= t <= 1.0 and 0.0 < r <= max_range and r < best:
                best = r
        out[i] = best


def _irsim_env(world, angle_range):
    """An ir-sim world holding the paper map's obstacles and one robot with a 2-D lidar."""
    import irsim
    import yaml

    cfg = {
        "world": {"height": 120, "width": 180, "step_time": 0.1, "sample_time": 0.1,
                  "offset": [0, 0], "collision_mode": "unobstructed"},
        "robot": [{"kinematics": {"name": "omni"}, "shape": {"name": "circle", "radius": 9},
                   "state": [17, 23, 0],
                   "sensors": [{"type": "lidar2d", "range_min": 0, "range_max": MAX_RANGE,
                                "angle_range": angle_range, "number": N_BEAMS}]}],
        "obstacle": [{"shape": {"name": "polygon",
                                "vertices": np.asarray(p.exterior.coords)[:-1].tolist()},
                      "state": [0, 0, 0]} for p in world.obstacles],
    }
    path = os.path.join(tempfile.mkdtemp(), "paper_irsim.yaml")
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(cfg, f)
    env = irsim.make(path, display=False, log_level="ERROR")
    return env, env.robot.sensors[0]


def main() -> int:
    rng = np.random.default_rng(20240601)
    world = load_paper_map()
    seg = world.segments
    poses_single = _free_poses(world, N_SINGLE, rng)
    poses_batch = _free_poses(world, N_BATCH, rng)
    # ir-sim spreads `number` beams over [-range/2, range/2] inclusive: a range of 2π·359/360
    # gives 360 beams exactly 1° apart, the same set as a full-circle scan (offset ½°).
    angle_range = 2 * math.pi * (N_BEAMS - 1) / N_BEAMS
    beams = -angle_range / 2 + angle_range * np.arange(N_BEAMS) / (N_BEAMS - 1)
    sensor = LaserSensor(n_beams=N_BEAMS, max_range=MAX_RANGE)  # 1° apart, −π + i°

    print(f"map 'paper': {len(world.obstacles)} obstacles, {len(seg)} edges; {N_BEAMS} beams "
          f"over 2π; max range {MAX_RANGE:g} in; numba {numba.__version__}, "
          f"{numba.config.NUMBA_NUM_THREADS} threads available")

    # warm-up (compilation / cache load) outside the timings
    numba.set_num_threads(1)
    cast_scan(world, poses_batch[:10], beams, MAX_RANGE)
    sensor.ideal_scan(world, poses_single[0])
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    cast_scan(world, poses_batch[:10], beams, MAX_RANGE)
    out = np.empty(N_BEAMS)
    _brute_force(seg.p0, seg.p1, 0.0, 0.0, beams, MAX_RANGE, out)

    rows = []  # (label, threads, seconds per scan)

    # ---------------------------------------------------------------- ir-sim
    irsim_ok = True
    try:
        env, lidar = _irsim_env(world, angle_range)
        from irsim.lib.algorithm.ray_casting_2d import cast_ray_segments
    except Exception as exc:  # the benchmark still reports ours and the baselines
        irsim_ok = False
        print(f"ir-sim unavailable ({type(exc).__name__}: {exc}); only the numpy/numba "
              "baselines are measured")
    if irsim_ok:
        sub = poses_single[:N_IRSIM]
        # agreement: ir-sim (misses clipped to range_max, valid False) vs ours
        worst, mism = 0.0, 0
        for q in sub[:200]:
            lidar.step(q.reshape(3, 1))
            ours, _ = cast_scan(world, q, beams, MAX_RANGE)
            v = lidar.valid.copy()
            mism += int(np.count_nonzero(v != np.isfinite(ours)))
            if v.any():
                worst = max(worst, float(np.max(np.abs(lidar.range_data[v] - ours[v]))))
        print(f"agreement with ir-sim on 200 poses: max |Δrange| = {worst:.2e} in, "
              f"{mism} beams differ in validity (of {200 * N_BEAMS})")
        states = [q.reshape(3, 1).copy() for q in sub]

        def irsim_loop():
            for s in states:
                lidar.step(s)

        best, _ = _best(irsim_loop, 3)
        rows.append(("ir-sim 2.12 Lidar2D.step (sensor routine)", 1, best / N_IRSIM))
        starts, ends = seg.p0.copy(), seg.p1.copy()

        def irsim_kernel():
            for q in sub:
                d = np.column_stack([np.cos(q[2] + beams), np.sin(q[2] + beams)])
                cast_ray_segments(q[:2], d, starts, ends, MAX_RANGE)

        best, _ = _best(irsim_kernel, 3)
        rows.append(("ir-sim numpy kernel cast_ray_segments", 1, best / N_IRSIM))
        irsim_scan = rows[0][2]
    else:
        from_numpy = []

        def numpy_loop():
            for q in poses_single[:N_IRSIM]:
                a = q[2] + beams
                d = np.stack([np.cos(a), np.sin(a)], axis=1)
                e = seg.p1 - seg.p0
                qv = seg.p0 - q[:2]
                den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
                with np.errstate(all="ignore"):
                    r = (qv[None, :, 0] * e[None, :, 1] - qv[None, :, 1] * e[None, :, 0]) / den
                    t = (qv[None, :, 0] * d[:, None, 1] - qv[None, :, 1] * d[:, None, 0]) / den
                ok = (t >= 0) & (t <= 1) & (r > 0) & (r <= MAX_RANGE)
                from_numpy.append(np.where(ok, r, np.inf).min(axis=1))

        best, _ = _best(numpy_loop, 3)
        rows.append(("numpy every-beam-vs-every-edge", 1, best / N_IRSIM))
        irsim_scan = None

    # ---------------------------------------------------------------- baselines and ours
    numba.set_num_threads(1)

    def brute_loop():
        for q in poses_single:
            _brute_force(seg.p0, seg.p1, q[0], q[1], q[2] + beams, MAX_RANGE, out)

    best, _ = _best(brute_loop, 3)
    rows.append(("numba every-beam-vs-every-edge (1 scan/call)", 1, best / N_SINGLE))

    def api_loop():
        for q in poses_single:
            sensor.ideal_scan(world, q)

    def cast_loop():
        for q in poses_single:
            cast_scan(world, q, beams, MAX_RANGE)

    for threads in (1, 2):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        best, _ = _best(api_loop, 3)
        rows.append(("ours LaserSensor.ideal_scan (1 scan/call)", threads, best / N_SINGLE))
        best, _ = _best(cast_loop, 3)
        rows.append(("ours cast_scan (1 scan/call)", threads, best / N_SINGLE))
    batch_results = {}
    for threads in (1, 2):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        best, med = _best(lambda: cast_scan(world, poses_batch, beams, MAX_RANGE), 7)
        batch_results[threads] = (best, med)
        rows.append((f"ours cast_scan batch of {N_BATCH} poses", threads, best / N_BATCH))
        buf = (np.empty((N_BATCH, N_BEAMS)), np.empty((N_BATCH, N_BEAMS), dtype=np.int64))
        best, _ = _best(lambda b=buf: cast_scan(world, poses_batch, beams, MAX_RANGE, out=b), 7)
        rows.append((f"ours cast_scan batch of {N_BATCH}, reused out=", threads, best / N_BATCH))

    # ---------------------------------------------------------------- report
    print()
    print(f"{'method':52s} {'threads':>7s} {'µs/scan':>10s} {'M rays/s':>10s} {'vs ir-sim':>10s}")
    for label, threads, per_scan in rows:
        ratio = f"{irsim_scan / per_scan:9.1f}x" if irsim_scan else "       n/a"
        print(f"{label:52s} {threads:7d} {per_scan * 1e6:10.2f} "
              f"{N_BEAMS / per_scan / 1e6:10.2f} {ratio}")
    for threads, (best, med) in batch_results.items():
        print(f"batch {N_BATCH}x{N_BEAMS} on {threads} thread(s): best {best * 1e3:.1f} ms, "
              f"median {med * 1e3:.1f} ms ({N_BATCH * N_BEAMS / med / 1e6:.1f} M rays/s median)")
    one_core_batch = N_BATCH * N_BEAMS / batch_results[1][0] / 1e6  # fresh output arrays
    single_api = next(r for r in rows if r[0].startswith("ours LaserSensor") and r[1] == 1)[2]
    print()
    print(f"target >= 20 M rays/s on one core (batch of full scans): {one_core_batch:.1f} "
          f"-> {'met' if one_core_batch >= 20 else 'NOT met'}")
    print(f"target >= 20 M rays/s on one core (single full scans, public API): "
          f"{N_BEAMS / single_api / 1e6:.1f} -> "
          f"{'met' if N_BEAMS / single_api / 1e6 >= 20 else 'NOT met'}")
    if irsim_scan:
        print(f"target >= 40x ir-sim's sensor routine (single scans, public API): "
              f"{irsim_scan / single_api:.1f}x -> "
              f"{'met' if irsim_scan / single_api >= 40 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
