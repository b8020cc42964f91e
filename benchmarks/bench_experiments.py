"""Wall time of the experiments: `python -m experiments paper` from a cold start, and a sweep.

Usage::

    python benchmarks/bench_experiments.py [--seeds 50] [--legs 8] [--workers 2]

1. ``python -m experiments paper`` in a fresh subprocess (interpreter start, imports, numba
   cache loads, planning both paths, the four tests, reports and figures), target ≤ 60 s. Run
   twice: with an empty planner field cache (``SETFUSION_CACHE`` pointed at a new directory:
   the field is computed) and with the cache filled.
2. A sweep of ``--seeds`` seeds of the four tests on a ``LocalCluster`` of ``--workers``
   worker processes, against the same runs done serially in one process (the baseline measured
   in the same run), and the ratio.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def paper_cold(out: Path, cache_dir: Path, legs: int) -> float:
    env = {**os.environ, "SETFUSION_CACHE": str(cache_dir), "MPLBACKEND": "Agg"}
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "experiments", "paper", "--out", str(out), "--legs", str(legs),
         "--no-progress"],
        check=True, env=env, capture_output=True, text=True,
    )
    return time.perf_counter() - t0


def sweep_times(seeds: int, legs: int, workers: int) -> tuple[float, float, int]:
    from experiments.config import PAPER_TESTS, load_config
    from experiments.runner import prepare
    from experiments.sweep import run_seed, run_sweep

    configs = [load_config(t, {"legs": legs}) for t in PAPER_TESTS]
    cache: dict = {}
    setups = [prepare(c, path_cache=cache) for c in configs]
    t0 = time.perf_counter()
    for s in setups:
        for seed in range(seeds):
            run_seed(s, seed)
    serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    digests, _ = run_sweep(configs, list(range(seeds)), n_workers=workers, processes=True,
                           path_cache=cache)
    parallel = time.perf_counter() - t0
    return serial, parallel, len(digests)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--legs", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmpd = Path(tmp)
        cold = paper_cold(tmpd / "p1", tmpd / "cache", args.legs)
        warm = paper_cold(tmpd / "p2", tmpd / "cache", args.legs)
    print(f"python -m experiments paper --legs {args.legs}: {cold:.1f} s with an empty field "
          f"cache, {warm:.1f} s with the field cached (target <= 60 s: "
          f"{'met' if cold <= 60 else 'missed'})")
    serial, parallel, n = sweep_times(args.seeds, args.legs, args.workers)
    print(f"sweep of {n} runs ({args.seeds} seeds x 4 tests, {args.legs} legs): "
          f"{parallel:.1f} s on a LocalCluster of {args.workers} workers vs {serial:.1f} s "
          f"serially in one process (ratio {serial / parallel:.2f}x)")


if __name__ == "__main__":
    main()
