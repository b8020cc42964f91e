"""Wall time of the experiments: `python -m experiments paper` from a cold start, and a sweep.

Usage::

    python benchmarks/bench_experiments.py [--seeds 50] [--legs 8] [--workers 2] [--no-sweep]
                                           [--keep DIR]

1. ``python -m experiments paper`` in a fresh subprocess (interpreter start, imports, numba
   kernels, planning both paths, the four tests, reports and figures), three times:
   *cold* (empty ``NUMBA_CACHE_DIR`` and ``SETFUSION_CACHE``: every kernel is compiled and the
   field computed), *kernels cold* (a new ``NUMBA_CACHE_DIR``, the field cached: the compile
   cost alone) and *warm* (both caches filled). Target: cold ≤ 2 × warm (and ≤ 60 s). The
   three runs' last output line (the claim count) is printed, so a faster run that changed
   the results shows; ``--keep DIR`` keeps their outputs and caches in ``DIR``.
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


def paper_run(out: Path, cache_dir: Path, numba_dir: Path, legs: int) -> tuple[float, str]:
    env = {**os.environ, "SETFUSION_CACHE": str(cache_dir), "NUMBA_CACHE_DIR": str(numba_dir),
           "MPLBACKEND": "Agg"}
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "experiments", "paper", "--out", str(out), "--legs", str(legs),
         "--no-progress"],
        check=True, env=env, capture_output=True, text=True,
    )
    lines = done.stdout.strip().splitlines()
    return time.perf_counter() - t0, (lines[-1].replace(str(out), "OUT") if lines else "")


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
    parser.add_argument("--no-sweep", action="store_true", help="only the paper command")
    parser.add_argument("--keep", type=Path, default=None,
                        help="keep the runs' outputs and caches in this (new) directory")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmpd = Path(tmp) if args.keep is None else args.keep
        tmpd.mkdir(parents=True, exist_ok=args.keep is None)
        cache, numba = tmpd / "cache", tmpd / "numba"
        cold, said1 = paper_run(tmpd / "p1", cache, numba, args.legs)  # both caches empty
        kernels, said2 = paper_run(tmpd / "p2", cache, tmpd / "numba2", args.legs)  # field cached
        warm, said3 = paper_run(tmpd / "p3", cache, numba, args.legs)  # both caches filled
    for name, said in (("cold", said1), ("kernels cold", said2), ("warm", said3)):
        print(f"{name}: {said}")
    ratio = cold / warm
    print(f"python -m experiments paper --legs {args.legs}: cold {cold:.1f} s (empty numba and "
          f"field caches), kernels cold {kernels:.1f} s (field cached: compile cost "
          f"{kernels - warm:.1f} s), warm {warm:.1f} s; cold/warm {ratio:.2f}x "
          f"(target <= 2x: {'met' if ratio <= 2.0 else 'missed'}; "
          f"cold <= 60 s: {'met' if cold <= 60 else 'missed'})")
    if args.no_sweep:
        return
    serial, parallel, n = sweep_times(args.seeds, args.legs, args.workers)
    print(f"sweep of {n} runs ({args.seeds} seeds x 4 tests, {args.legs} legs): "
          f"{parallel:.1f} s on a LocalCluster of {args.workers} workers vs {serial:.1f} s "
          f"serially in one process (ratio {serial / parallel:.2f}x)")


if __name__ == "__main__":
    main()
