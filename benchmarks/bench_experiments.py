"""Wall time of the experiments: `python -m experiments paper` from a cold start, and a sweep.

Usage::

    python benchmarks/bench_experiments.py [--seeds 50] [--legs 8] [--workers 2]

1. ``python -m experiments paper`` in a fresh subprocess (interpreter start, imports, numba
   kernels, planning both paths, the four tests, reports and figures), three times:
   *cold* (empty ``NUMBA_CACHE_DIR`` and ``SETFUSION_CACHE``: every kernel is compiled and the
   field computed), *kernels cold* (a new ``NUMBA_CACHE_DIR``, the field cached: the compile
   cost alone) and *warm* (both caches filled). Target: cold ≤ 2 × warm (and ≤ 60 s).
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


def paper_run(out: Path, cache_dir: Path, numba_dir: Path, legs: int) -> float:
    env = {**os.environ, "SETFUSION_CACHE": str(cache_dir), "NUMBA_CACHE_DIR": str(numba_dir),
           "MPLBACKEND": "Agg"}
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
        cache, numba = tmpd / "cache", tmpd / "numba"
        cold = paper_run(tmpd / "p1", cache, numba, args.legs)  # both caches empty
        kernels = paper_run(tmpd / "p2", cache, tmpd / "numba2", args.legs)  # field cached
        warm = paper_run(tmpd / "p3", cache, numba, args.legs)  # both caches filled
    ratio = cold / warm
    print(f"python -m experiments paper --legs {args.legs}: cold {cold:.1f} s (empty numba and "
          f"field caches), kernels cold {kernels:.1f} s (field cached: compile cost "
          f"{kernels - warm:.1f} s), warm {warm:.1f} s; cold/warm {ratio:.2f}x "
          f"(target <= 2x: {'met' if ratio <= 2.0 else 'missed'}; "
          f"cold <= 60 s: {'met' if cold <= 60 else 'missed'})")
    serial, parallel, n = sweep_times(args.seeds, args.legs, args.workers)
    print(f"sweep of {n} runs ({args.seeds} seeds x 4 tests, {args.legs} legs): "
          f"{parallel:.1f} s on a LocalCluster of {args.workers} workers vs {serial:.1f} s "
          f"serially in one process (ratio {serial / parallel:.2f}x)")


if __name__ == "__main__":
    main()
