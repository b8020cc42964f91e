"""The SUF field at building scale: time and peak memory on the paper map, depot and a warehouse.

Usage::

    python benchmarks/bench_field_scale.py [--maps paper,depot,warehouse] [--fraction F]
                                           [--dask] [--dask-region X0,X1,Y0,Y1]
                                           [--workers 2] [--depot PATH]

Every field is computed with ``use_cache=False`` in a fresh child process (its peak resident
memory is ``resource.getrusage``'s ``ru_maxrss`` there), with README's own-lab laser (270°,
271 beams, 200 in range, ±0.5 in, ±0.25°), the default prior, a 9 in robot and a
4 in × 4 in × 5° grid:

* ``paper``: the paper's 180 × 120 in map (24 segments);
* ``depot``: the ROS map of the ``depot`` package (604 × 307 cells at 5 cm, 1,950 segments),
  path ``--depot`` (default ``/work/shared/real/rosmaps/depot/depot.yaml``);
* ``depot-lines``: the same map imported with ``map_options`` ``min_obstacle_area: 4`` and
  ``line_tolerance_cells: 1`` (the line map: collinear wall pieces merged);
* ``warehouse``: depot's occupancy image tiled 2 (columns) × 4 (rows), 60 × 61 m, with a
  2 m doorway through every wall between two copies (:func:`warehouse_map`); ``--fraction F``
  computes the field over the lower ``F`` of its height only (a proportional fraction, for a
  shorter run).

Targets: depot ≤ 3 min and ≤ 2 GiB; the warehouse ≤ 10 min on 2 cores and
≤ 2 GiB; time per free configuration within 1.5× across the three maps. A child also reports
its CPU seconds: the machine may be shared, and CPU time is less sensitive to that than wall
time.

``--local``: every map's field on the cluster that ``plan --scheduler local`` starts
(:func:`experiments.sweep.local_cluster`: 2 single-threaded worker processes), warmed first on a
coarse grid; the in-process run is the default.

``--dask``: the same tiles (``--dask-region``, by default a 384 × 384 in region of depot: 63
tiles, a fifth of depot's) on the cluster of ``plan --scheduler local``
(:func:`experiments.sweep.local_cluster`) with 1 and with ``--workers`` single-threaded worker
processes, measured in the same run; target: 2 workers ≥ 1.7× one. The region of the earlier
measurements, 192 × 192 in (16 tiles), is ``--dask-region 300,492,150,342``: there the
cluster's fixed costs (its scheduler runs on the same 2 cores) weigh more.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

DEPOT = "/work/shared/real/rosmaps/depot/depot.yaml"
ROOT = str(Path(__file__).resolve().parent.parent)  # this checkout's packages, in every child
GRID = (4.0, 4.0, 5.0)
DASK_REGION = (300.0, 684.0, 100.0, 484.0)


def own_lab_sensor() -> Any:
    """README's "Your own lab" laser: 270°, 271 beams, 200 in, ±0.5 in, ±0.25°."""
    from setfusion.world.laser import LaserSensor

    return LaserSensor(n_beams=271, fov=math.radians(270.0), max_range=200.0, range_error=0.5,
                       bearing_error=math.radians(0.25))


def warehouse_map(depot_yaml: str, directory: Path, columns: int = 2, rows: int = 4) -> Any:
    """Depot's occupancy grid tiled ``columns × rows`` with doorways: a ROS map in ``directory``.

    The copies are separated by their own outer walls; a 40-cell (2 m) doorway is opened at
    the middle of every wall between two neighbouring copies, so the free space is one region
    (checked: its area is the copies' free area within 1 %).
    """
    from PIL import Image

    from setfusion.world.rosmap import load_ros_map, read_occupancy

    grid = read_occupancy(depot_yaml)
    free = np.asarray(grid.free, dtype=bool)  # (h, w), row 0 at the top
    h, w = free.shape
    big = np.tile(free, (rows, columns))
    half_door, depth = 20, 12
    for r in range(rows):  # vertical walls between columns c and c + 1
        mid = r * h + h // 2
        for c in range(1, columns):
            big[mid - half_door:mid + half_door, c * w - depth:c * w + depth] = True
    for c in range(columns):  # horizontal walls between rows r and r + 1
        mid = c * w + w // 2
        for r in range(1, rows):
            big[r * h - depth:r * h + depth, mid - half_door:mid + half_door] = True
    directory.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.where(big, 254, 0).astype(np.uint8)).save(directory / "warehouse.pgm")
    (directory / "warehouse.yaml").write_text(
        f"image: warehouse.pgm\nresolution: {grid.resolution}\norigin: [0.0, 0.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\nmode: trinary\n")
    world = load_ros_map(directory / "warehouse.yaml")
    one = load_ros_map(depot_yaml)
    ratio = world.free_space.area / (rows * columns * one.free_space.area)
    if not 0.99 < ratio < 1.02:
        raise RuntimeError(f"warehouse: the free space is {ratio:.3f} of the copies' (a copy is "
                           "not connected through its doorways)")
    return world


def load(name: str, depot: str, tmp: Path) -> Any:
    from setfusion.world.maps import load_paper_map
    from setfusion.world.rosmap import load_ros_map

    if name == "paper":
        return load_paper_map()
    if name == "depot":
        return load_ros_map(depot)
    if name == "depot-lines":  # the own-lab import with the line map (map_options)
        from setfusion.world.loader import MapOptions, load_map

        return load_map(depot, MapOptions(min_obstacle_area=4.0, line_tolerance=1.0))
    return warehouse_map(depot, tmp)


def child(name: str, depot: str, fraction: float, region: str | None, scheduler: str | None
          ) -> None:
    """Compute one field here and print one JSON line (wall, CPU, peak RSS, sizes)."""
    import resource

    from planning.field import GridSpec, compute_suf_field

    with tempfile.TemporaryDirectory() as tmp:
        world = load(name, depot, Path(tmp))
    sensor = own_lab_sensor()
    x0, y0, x1, y1 = world.boundary.bounds
    bounds = (x0, x1, y0, y0 + fraction * (y1 - y0))
    if region:
        bounds = tuple(float(v) for v in region.split(","))
    grid = GridSpec(*GRID, bounds=bounds)
    # warm-up: load the compiled kernels (a tiny field, not timed)
    compute_suf_field(world, sensor, GridSpec(48.0, 48.0, 90.0, bounds=bounds), use_cache=False,
                      progress=False, robot_radius=9.0)
    client = None
    if scheduler:
        from distributed import Client

        client = Client(scheduler)
    t0, c0 = time.perf_counter(), time.process_time()
    f = compute_suf_field(world, sensor, grid, use_cache=False, progress=False,
                          robot_radius=9.0, executor=client)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if client is not None:
        client.close()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux
    # the baseline, in the same run: the prediction with the whole map (no tiles, no cull) on a
    # sample of the free configurations, extrapolated to all of them
    from planning.field import default_prior
    from setfusion.estimator.prediction import predict_uncertainty

    rng = np.random.default_rng(0)
    fi, fj = np.nonzero(f.free)
    pick = rng.choice(fi.shape[0], min(400, fi.shape[0]), replace=False)
    nt = f.thetas.shape[0]
    sample = np.column_stack([np.repeat(f.xs[fi[pick]], nt), np.repeat(f.ys[fj[pick]], nt),
                              np.tile(f.thetas, pick.shape[0])])
    t1 = time.perf_counter()
    for a in range(0, sample.shape[0], 32 * nt):  # whole cells, a bounded batch
        predict_uncertainty(world, sensor, sample[a:a + 32 * nt], default_prior())
    whole = (time.perf_counter() - t1) / sample.shape[0]
    print(json.dumps({"map": name, "wall": wall, "cpu": cpu, "peak": peak,
                      "configs": f.n_configurations,
                      "free": int(f.free.sum()) * f.thetas.shape[0],
                      "segments": len(world.segments), "tiles": f.tiles.count,
                      "tile_segments_mean": f.tiles.mean_segments,
                      "tile_segments_max": f.tiles.max_segments,
                      "untiled_per_config": whole,
                      "fingerprint": float(np.nansum(f.values))}))


def _env(extra: dict[str, str] | None = None) -> dict[str, str]:
    path = os.pathsep.join(p for p in (ROOT, os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, **(extra or {})}


def run_child(args: list[str]) -> dict[str, Any]:
    out = subprocess.run([sys.executable, __file__, "--child", *args], capture_output=True,
                         text=True, env=_env())
    if out.returncode != 0:
        raise RuntimeError(f"child {args} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def dask_ratio(depot: str, workers: int, bounds: tuple[float, ...] = DASK_REGION) -> None:
    sys.path.insert(0, ROOT)  # the scheduler, in this process, unpickles the tiles' tasks
    from experiments.sweep import local_cluster

    os.environ.update(_env())  # the workers (spawned from here) import this checkout's packages
    region = ",".join(str(v) for v in bounds)
    rows = {}
    for n in (1, workers):
        with local_cluster(n, processes=True) as cluster:  # the cluster of plan --scheduler local
            run_child(["depot", depot, "1.0", region, cluster.scheduler_address])  # warm
            rows[n] = run_child(["depot", depot, "1.0", region, cluster.scheduler_address])
    one, many = rows[1], rows[workers]
    print(f"\nDask, depot region {bounds} at 4x4x5 ({one['free']} free configurations, "
          f"{one['tiles']} tiles): 1 worker {one['wall']:.1f} s, {workers} workers "
          f"{many['wall']:.1f} s: {one['wall'] / many['wall']:.2f}x (target >= 1.7x); same "
          f"field: {one['fingerprint'] == many['fingerprint']}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--maps", default="paper,depot,warehouse")
    p.add_argument("--fraction", type=float, default=1.0,
                   help="warehouse: compute the lower FRACTION of its height only")
    p.add_argument("--dask", action="store_true")
    p.add_argument("--dask-region", default=",".join(str(v) for v in DASK_REGION),
                   help="x0,x1,y0,y1 (in) of the depot region the --dask ratio is measured on")
    p.add_argument("--local", action="store_true",
                   help="each field on plan --scheduler local's cluster (2 worker processes)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--depot", default=DEPOT)
    p.add_argument("--child", nargs=5, metavar=("MAP", "DEPOT", "FRACTION", "REGION", "SCHED"),
                   help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.child:
        name, depot, frac, region, sched = a.child
        child(name, depot, float(frac), None if region == "-" else region,
              None if sched == "-" else sched)
        return
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f}")
    print(f"{'map':>10} {'segments':>9} {'tiles':>6} {'seg/tile':>9} {'configs':>10} "
          f"{'free':>10} {'wall':>8} {'cpu':>8} {'peak':>9} {'us/free':>8}")
    per_free = {}
    cluster = None
    if a.local:
        sys.path.insert(0, ROOT)
        from experiments.sweep import local_cluster

        cluster = local_cluster(a.workers, True)
    sched = "-" if cluster is None else cluster.scheduler_address
    for name in a.maps.split(","):
        frac = a.fraction if name == "warehouse" else 1.0
        r = run_child([name, a.depot, str(frac), "-", sched])
        per_free[name] = r["wall"] / r["free"]
        label = name if frac == 1.0 else f"{name}*{frac:g}"
        print(f"{label:>10} {r['segments']:>9} {r['tiles']:>6} "
              f"{r['tile_segments_mean']:>9.1f} {r['configs']:>10} {r['free']:>10} "
              f"{r['wall']:>7.1f}s {r['cpu']:>7.1f}s {r['peak'] / 2**30:>7.2f}GiB "
              f"{per_free[name] * 1e6:>8.1f}")
        base = r["untiled_per_config"] * r["free"]
        print(f"{'':>10} untiled baseline (whole map, same run): "
              f"{r['untiled_per_config'] * 1e6:.0f} us/config -> {base:.0f} s; the tiles are "
              f"{base / r['wall']:.1f}x faster")
    if cluster is not None:
        cluster.close()
        print(f"(fields on a LocalCluster of {a.workers} single-threaded worker processes; CPU "
              "is this process's, not the workers')")
    if len(per_free) > 1:
        spread = max(per_free.values()) / min(per_free.values())
        print(f"time per free configuration: largest / smallest = {spread:.2f} (target <= 1.5)")
    if a.dask:
        bounds = tuple(float(v) for v in a.dask_region.split(","))
        if len(bounds) != 4:
            p.error(f"--dask-region: expected x0,x1,y0,y1, found {a.dask_region!r}")
        dask_ratio(a.depot, a.workers, bounds)


if __name__ == "__main__":
    main()
