"""Outward rounding of the n-D closed form: the padding's size and its cost, in one run.

Run:  python benchmarks/bench_rounding_nd.py        (about 10-30 s)

On seeded random 3-D and 4-D cuts of the kinds the tests use (condition numbers 1..1e8, centres
1..1e6 smallest semi-axes out, strip widths 1e-6..1 of the ellipsoid's, random normals), prints
the distribution of ``NDCut.pad`` — the relative growth of the result's thinnest semi-axis by
the outward rounding — in total and for the derived bound alone (``pad_rtol = 0``, no
representability floor), and by strip width. Then the cost: the batched kernel and the single
``parallel_cut`` call, outward-rounded against the same double-double computation without the
derived padding (``outward=False``), measured in this run.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import numpy as np

from setfusion import Ellipsoid, Strip
from setfusion.fusion import parallel_cut
from setfusion.fusion.batch import STATUS_REDUCED, cut_nd_full
from setfusion.tolerances import CUT_TOL, SHAPE_PAD_RTOL

SEED = 11
ROWS = 4000


def cases(n: int, rows: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Random priors (ill-conditioned, offset) and strips (thin to wide), ``rows`` of them."""
    Q, _ = np.linalg.qr(rng.standard_normal((rows, n, n)))
    lam = 10.0 ** (-rng.uniform(0.0, 8.0, (rows, 1)) * rng.uniform(0.0, 1.0, (rows, n)))
    P = np.einsum("bij,bj,bkj->bik", Q, lam, Q)
    P = 0.5 * (P + np.swapaxes(P, 1, 2))
    d = rng.standard_normal((rows, n))
    off = np.sqrt(lam.min(axis=1)) * 10.0 ** rng.uniform(0.0, 6.0, rows)
    C = d / np.linalg.norm(d, axis=1)[:, None] * off[:, None]
    A = rng.standard_normal((rows, n))
    tau = np.sqrt(np.einsum("bi,bij,bj->b", A, P, A))
    ac = np.einsum("bi,bi->b", A, C)
    w = 10.0 ** rng.uniform(-6.0, 0.0, rows)
    m = rng.uniform(-1.0, 1.0, rows) * (1.0 - w)
    return C, P, A, ac + tau * (m - w), ac + tau * (m + w), w


def per_call(fn: Callable[[], object], repeats: int) -> float:
    """Median over 5 rounds of the mean seconds per call of ``fn``."""
    rounds = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        rounds.append((time.perf_counter() - t0) / repeats)
    return statistics.median(rounds)


def q(x: np.ndarray) -> str:
    """Median / 90 % / max of ``x``, formatted."""
    return "  ".join(f"{np.quantile(x, p):9.2e}" for p in (0.5, 0.9, 1.0))


def main() -> None:
    """Print the padding's size and cost."""
    rng = np.random.default_rng(SEED)
    print("padding: growth of the thinnest semi-axis (median / 90 % / max)")
    for n in (3, 4):
        C, P, A, L, H, w = cases(n, ROWS, rng)
        full = cut_nd_full(C, P, A, L, H, CUT_TOL, SHAPE_PAD_RTOL)
        bare = cut_nd_full(C, P, A, L, H, CUT_TOL, 0.0)  # derived bound only
        red = (full.status == STATUS_REDUCED) & (bare.status == STATUS_REDUCED)
        print(f"n = {n}: {int(red.sum())} reduced rows of {ROWS}")
        for lo_w, hi_w in ((1e-2, 1.0), (1e-4, 1e-2), (1e-6, 1e-4)):
            sel = red & (w >= lo_w) & (w < hi_w)
            print(f"  width [{lo_w:.0e}, {hi_w:.0e}): total {q(full.pad[sel])}   "
                  f"derived {q(bare.pad[sel])}")
    print("\ncost (same run)")
    C, P, A, L, H, _ = cases(3, ROWS, rng)
    t_full = per_call(lambda: cut_nd_full(C, P, A, L, H, CUT_TOL, SHAPE_PAD_RTOL), 3)
    t_bare = per_call(lambda: cut_nd_full(C, P, A, L, H, CUT_TOL, SHAPE_PAD_RTOL,
                                          outward=False), 3)
    print(f"  batch of {ROWS} (3-D): outward {t_full * 1e3:.1f} ms, without the derived pad "
          f"{t_bare * 1e3:.1f} ms, ratio {t_full / t_bare:.2f}")
    E = Ellipsoid(C[0], P[0])
    S = Strip(A[0], float(L[0]), float(H[0]))
    t_one = per_call(lambda: parallel_cut(E, S), 200)
    print(f"  single parallel_cut (3-D): {t_one * 1e6:.0f} us per call")
    assert math.isfinite(t_one)


if __name__ == "__main__":
    main()
