"""Benchmark of the closed-form fusion as the toolkit calls it: one ellipse, and batches.

Run: ``python benchmarks/bench_closed_form.py`` (about 20 s). Prints

* one ellipse cut by one strip (``parallel_cut``) and by three strips one after the other
  (``sequential_cuts``, what the C-estimator's location fusion calls once per cycle), µs per
  call including validation and the result objects;
* ``sequential_cuts_batch`` over 100k ellipses with 4 strips each (the SUF field's and the
  estimator's prediction path) and ``parallel_cut_batch`` over 100k ellipses, with 1 and 2 numba
  threads, in cuts per second.

Every figure is the best of several repeats (the machine may be shared); medians alongside.
"""

from __future__ import annotations

import statistics
import timeit
from collections.abc import Callable

import numba
import numpy as np

from setfusion import Ellipsoid, Strip
from setfusion.fusion.closed_form import (
    parallel_cut,
    parallel_cut_batch,
    sequential_cuts,
    sequential_cuts_batch,
)

B = 100_000
M = 4


def best_and_median(fn: Callable[[], object], number: int, repeat: int) -> tuple[float, float]:
    times = [t / number for t in timeit.repeat(fn, number=number, repeat=repeat)]
    return min(times), statistics.median(times)


def rows(rng: np.random.Generator, n: int, m: int) -> tuple[np.ndarray, ...]:
    """``n`` random 2-D priors with ``m`` strips each, at normalized offsets that mostly reduce."""
    Q = rng.standard_normal((n, 2, 2))
    P = Q @ np.swapaxes(Q, 1, 2) + 0.1 * np.eye(2)
    C = rng.uniform(-50, 50, (n, 2))
    A = rng.standard_normal((n, m, 2))
    tau = np.sqrt(np.einsum("bmi,bij,bmj->bm", A, P, A))
    ac = np.einsum("bmi,bi->bm", A, C)
    al = rng.uniform(-1.0, 0.6, (n, m))
    return C, P, A, ac + tau * al, ac + tau * (al + rng.uniform(0.3, 1.5, (n, m)))


def main() -> None:
    rng = np.random.default_rng(0)
    C, P, A, lo, hi = rows(rng, B, M)
    E = Ellipsoid(C[0], P[0])
    strips = [Strip(A[0, j], lo[0, j], hi[0, j]) for j in range(3)]
    sequential_cuts(E, strips)  # compiled (or loaded) before anything is timed
    parallel_cut_batch(C[:2], P[:2], A[:2, 0], lo[:2, 0], hi[:2, 0])
    sequential_cuts_batch(C[:2], P[:2], A[:2], lo[:2], hi[:2])
    print(f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads at most")
    print("one 2-D ellipse                            best      median")
    for name, fn in (("parallel_cut, 1 strip", lambda: parallel_cut(E, strips[0])),
                     ("sequential_cuts, 3 strips", lambda: sequential_cuts(E, strips))):
        best, med = best_and_median(fn, 2000, 7)
        print(f"  {name:<38s} {best * 1e6:6.1f} µs  {med * 1e6:6.1f} µs")
    print(f"batches of {B} 2-D ellipses                 best M cuts/s  median")
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(threads)
        for name, fn, cuts in (
                (f"sequential_cuts_batch ({M} strips)",
                 lambda: sequential_cuts_batch(C, P, A, lo, hi), B * M),
                ("parallel_cut_batch", lambda: parallel_cut_batch(C, P, A[:, 0], lo[:, 0],
                                                                  hi[:, 0]), B)):
            best, med = best_and_median(fn, 3, 5)
            print(f"  {name:<30s} {threads} thread(s) {cuts / best / 1e6:7.1f}   "
                  f"{cuts / med / 1e6:7.1f}")


if __name__ == "__main__":
    main()
