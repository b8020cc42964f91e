"""Exact 2-D fusion (certified minimum-area ellipse): milliseconds per solve and iterations.

Run:  python benchmarks/bench_exact.py      (about 5-15 s)

For M = 1..4 strips on seeded random cases (``setfusion.fusion.reference.random_cases``),
measured in this run: wall time per ``exact_fusion`` call (median and max), the cutting-plane
iterations (log-det point-set MVEE solves) and final point counts, the certificate's relative
gap, and beside it the compiled SDP and the closed form on the same cases.
"""

from __future__ import annotations

import statistics
import time

from setfusion.fusion.api import fuse
from setfusion.fusion.exact import exact_fusion
from setfusion.fusion.reference import random_cases

SEED = 7
N_CASES = 25


def main() -> None:
    print(f"exact fusion (2-D), {N_CASES} seeded cases per M (seed {SEED})")
    print(f"{'M':>2} {'median ms':>10} {'max ms':>8} {'iter mean':>10} {'iter max':>9} "
          f"{'points':>7} {'max gap':>9} {'sdp ms':>7} {'closed µs':>10} {'exact/sdp':>10}")
    for M in (1, 2, 3, 4):
        cases = random_cases(SEED, N_CASES, [M])
        for c in cases[:2]:  # warm-up: compile the MVEE / SDP problems (not timed)
            exact_fusion(c.ellipsoid, c.strips)
            fuse(c.ellipsoid, c.strips, method="sdp")
        times, iters, npts, gaps, t_sdp, t_cf = [], [], [], [], [], []
        for c in cases:
            t0 = time.perf_counter()
            r = exact_fusion(c.ellipsoid, c.strips)
            times.append(time.perf_counter() - t0)
            if r.certificate is not None:
                iters.append(r.certificate.iterations)
                npts.append(r.certificate.n_points)
                gaps.append(r.certificate.relative_gap)
            t0 = time.perf_counter()
            fuse(c.ellipsoid, c.strips, method="sdp")
            t_sdp.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            for _ in range(100):
                fuse(c.ellipsoid, c.strips, method="closed_form")
            t_cf.append((time.perf_counter() - t0) / 100)
        med = statistics.median(times)
        print(f"{M:>2} {med * 1e3:>10.2f} {max(times) * 1e3:>8.2f} "
              f"{statistics.fmean(iters):>10.2f} {max(iters):>9d} "
              f"{statistics.median(npts):>7.0f} {max(gaps):>9.1e} "
              f"{statistics.median(t_sdp) * 1e3:>7.2f} {statistics.median(t_cf) * 1e6:>10.1f} "
              f"{med / statistics.median(t_sdp):>10.1f}")


if __name__ == "__main__":
    main()
