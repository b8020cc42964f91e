"""Sweeps: aggregates against independent computations, a tiny Dask LocalCluster sweep."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from experiments.config import load_config
from experiments.runner import prepare
from experiments.sweep import RunDigest, aggregate, drift_slope, run_seed, run_sweep

AREA_B = [[30.0, 62.0], [60.0, 72.0], [92.0, 72.0], [124.0, 72.0], [150.0, 62.0]]


def _digest(name, seed, legs_drift, collided=False, dx=1.0, dy=1.0, inside=3, with_set=4):
    return RunDigest(name, seed, "collided" if collided else "completed", collided,
                     len(legs_drift) if collided else None,
                     len(legs_drift) - (1 if collided else 0), max(legs_drift),
                     list(legs_drift), dx, dy, inside, with_set, 0.0)


def test_drift_slope_matches_polyfit():
    rng = np.random.default_rng(1)
    for n in range(2, 12):
        v = rng.normal(size=n)
        assert drift_slope(v) == pytest.approx(np.polyfit(np.arange(1, n + 1), v, 1)[0])
    assert math.isnan(drift_slope([3.0]))


def test_aggregate_counts_and_ratios():
    digests = [
        _digest("a", 0, [1, 2, 3], collided=True, dx=3.0, dy=1.0),
        _digest("a", 1, [1, 1, 1, 1], dx=1.0, dy=1.0, inside=4, with_set=4),
        _digest("a", 2, [2, 4], collided=True, dx=2.0, dy=2.0),
        _digest("b", 0, [5, 5], inside=0, with_set=0),
    ]
    agg = aggregate(digests)
    a, b = agg["a"], agg["b"]
    assert a.n_runs == 3 and a.fraction_collided == pytest.approx(2 / 3)
    assert a.legs_completed == {1: 1, 2: 1, 4: 1}
    assert a.collision_leg == {2: 1, 3: 1} and a.mean_collision_leg == pytest.approx(2.5)
    assert a.xy_ratio == pytest.approx((3 + 1 + 2) / (1 + 1 + 2))
    assert a.containment == pytest.approx((3 + 4 + 3) / 12)
    slopes = [np.polyfit(np.arange(1, len(d.leg_max_drift) + 1), d.leg_max_drift, 1)[0]
              for d in digests[:3]]
    assert a.drift_slope_median == pytest.approx(np.median(slopes))
    assert a.max_drift == 4
    # pooled slope over the legs every run reached (2): mean per leg (4/3, 7/3)
    assert a.pooled_drift_slope == pytest.approx(1.0)
    assert a.mean_leg_max_drift == pytest.approx([4 / 3, 7 / 3, 2, 1])
    assert b.containment is None and b.fraction_collided == 0.0


def test_tiny_sweep_on_a_local_cluster_matches_serial_runs():
    cfg_c = load_config("test1", {"name": "area-b-c", "legs": 2,
                                  "path": {"kind": "waypoints", "waypoints": AREA_B}})
    cfg_d = load_config("test2", {"name": "area-b-dr", "legs": 2,
                                  "path": {"kind": "waypoints", "waypoints": AREA_B}})
    seeds = [0, 1, 2]
    done = []
    digests, aggs = run_sweep([cfg_c, cfg_d], seeds, n_workers=2, processes=False,
                              progress=lambda k, n: done.append((k, n)))
    assert [(d.name, d.seed) for d in digests] == [(c, s) for c in ("area-b-c", "area-b-dr")
                                                  for s in seeds]
    assert done[-1] == (6, 6)
    # oracle: the same runs, serially, in this process
    serial = [run_seed(prepare(c), s) for c in (cfg_c, cfg_d) for s in seeds]

    def untimed(ds):
        return [replace(d, estimate_seconds=0.0) for d in ds]

    assert untimed(digests) == untimed(serial)
    assert aggs == aggregate(serial)
    assert aggs["area-b-c"].containment == 1.0
    assert aggs["area-b-dr"].n_runs == 3


_CLUSTER_SCRIPT = """
import json, os, sys

import numba  # imported by the main module, as `python -m experiments` does

from distributed import Client

from experiments.sweep import WORKER_ENVIRONMENT, local_cluster


def worker():
    import os

    import numba

    try:  # the environment the process started with (glibc reads it then), on Linux
        with open("/proc/self/environ", "rb") as f:
            start = dict(e.split(b"=", 1) for e in f.read().split(b"\\0") if b"=" in e)
        mmap = start.get(b"MALLOC_MMAP_THRESHOLD_", b"").decode() or None
    except OSError:
        mmap = os.environ.get("MALLOC_MMAP_THRESHOLD_")
    return numba.get_num_threads(), mmap


if __name__ == "__main__":
    keys = (*WORKER_ENVIRONMENT, "MALLOC_TRIM_THRESHOLD_", "PYTHONHASHSEED")
    before = {k: os.environ.get(k) for k in keys}
    with local_cluster(2, processes=True) as cluster, Client(cluster) as client:
        after = {k: os.environ.get(k) for k in keys}
        print(json.dumps({"workers": sorted(client.run(worker).values()),
                          "restored": after == before}))
"""


def test_local_cluster_workers_start_with_one_thread_and_the_mmap_threshold(tmp_path):
    """Set before the spawn, with numba imported by the main module (``python -m experiments``).

    Dask's ``env`` argument comes too late there: the spawn imports the parent's main module,
    and its numba reads the thread count before ``env`` is applied (one per core: 2 threads per
    worker on a 2-core machine, measured).
    """
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from experiments.sweep import MMAP_THRESHOLD_BYTES

    root = Path(__file__).resolve().parent.parent
    script = tmp_path / "cluster.py"
    script.write_text(_CLUSTER_SCRIPT, encoding="utf-8")
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_NUM_THREADS", "MALLOC_MMAP_THRESHOLD_")}  # (a value set is kept)
    env["PYTHONPATH"] = os.pathsep.join([str(root), *filter(None, [env.get("PYTHONPATH")])])
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["workers"] == [[1, str(MMAP_THRESHOLD_BYTES)]] * 2
    assert got["restored"]  # the spawn environment (ours and Dask's) was not left behind
