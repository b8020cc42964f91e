"""S-procedure SDP fusion: compiled problem reused vs rebuilt every call, beside the closed form.

Run:  python benchmarks/bench_sdp.py        (about 10-20 s)

For M = 1 and M = 3 strips (2-D, seeded random cases from ``setfusion.fusion.reference``),
each measured in this run, one call at a time, the whole ``sdp_fusion`` call (screening,
clipping, the preconditioning cut, the solve, the exact containment check), then the cost of
that check (the same calls with it replaced by acceptance):

* ``compiled``: the cvxpy problem built and canonicalized once per (n, M), each call evaluates
  the parameter → conic-data map and calls Clarabel directly (the default);
* ``cvxpy``: the same parametrized problem re-solved through ``cvxpy.Problem.solve``;
* ``rebuild``: a new cvxpy problem with constant data built and solved every call (naive).

and the closed-form ``parallel_cut`` (M = 1) / ``sequential_cuts`` (M = 3) single call.
Target: compiled ≥ 10× faster than rebuild. Reference on this machine (an earlier run):
rebuild ≈ 18 ms, compiled ≈ 2.1 ms per one-strip solve.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

from setfusion.fusion.closed_form import parallel_cut, sequential_cuts
from setfusion.fusion.reference import ReferenceProblem, random_cases
from setfusion.fusion.sdp import sdp_fusion

SEED = 2024
N_CASES = 20


def per_call(fn: Callable[[], object], repeats: int) -> float:
    """Median over 5 rounds of the mean seconds per call of ``fn``."""
    rounds = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        rounds.append((time.perf_counter() - t0) / repeats)
    return statistics.median(rounds)


def run(cases: tuple[ReferenceProblem, ...], backend: str) -> None:
    """One ``sdp_fusion`` call per case."""
    for c in cases:
        sdp_fusion(c.ellipsoid, c.strips, backend=backend)


def closed(cases: tuple[ReferenceProblem, ...]) -> None:
    """The closed form on every case: ``parallel_cut`` (M = 1) or ``sequential_cuts``."""
    for c in cases:
        if len(c.strips) == 1:
            parallel_cut(c.ellipsoid, c.strips[0])
        else:
            sequential_cuts(c.ellipsoid, c.strips)


def main() -> None:
    print(f"SDP fusion (2-D), {N_CASES} seeded cases per M (seed {SEED}); times per call")
    print(f"{'M':>2} {'closed form':>12} {'compiled':>10} {'cvxpy':>10} {'rebuild':>10} "
          f"{'rebuild/compiled':>17} {'compiled/closed':>16}")
    for M in (1, 3):
        cases = random_cases(SEED, N_CASES, [M], halfspace_probability=0.0)
        for c in cases:  # compile once (not timed), and check the backends agree
            vols = [sdp_fusion(c.ellipsoid, c.strips, backend=b).volume
                    for b in ("compiled", "cvxpy", "rebuild")]
            assert max(vols) / min(vols) - 1 < 1e-6, vols

        t_cf = per_call(lambda cs=cases: closed(cs), 200) / N_CASES
        t_comp = per_call(lambda cs=cases: run(cs, "compiled"), 10) / N_CASES
        t_cvx = per_call(lambda cs=cases: run(cs, "cvxpy"), 4) / N_CASES
        t_reb = per_call(lambda cs=cases: run(cs, "rebuild"), 1) / N_CASES
        print(f"{M:>2} {t_cf * 1e6:>9.1f} µs {t_comp * 1e3:>7.3f} ms {t_cvx * 1e3:>7.3f} ms "
              f"{t_reb * 1e3:>7.3f} ms {t_reb / t_comp:>16.1f}x {t_comp / t_cf:>15.0f}x")
    print("target: rebuild/compiled >= 10x")
    certification_cost()


def certification_cost() -> None:
    """The compiled call with the exact containment check, against the same call without it.

    The baseline replaces the exact S-procedure check by accepting the first inflation (what
    the solver-trusting code did); the ratio is the price of the certificate.
    """
    from setfusion.fusion import sdp as sdp_mod

    print("certified SDP: exact containment check (setfusion.fusion.rigorous) vs none")
    print(f"{'M':>2} {'checked':>10} {'unchecked':>10} {'ratio':>7}")
    real = sdp_mod.s_procedure_certifies
    for M in (1, 3):
        cases = random_cases(SEED, N_CASES, [M], halfspace_probability=0.0)
        run(cases, "compiled")  # warm
        t_chk = per_call(lambda cs=cases: run(cs, "compiled"), 10) / N_CASES
        sdp_mod.s_procedure_certifies = lambda *a, **k: True  # type: ignore[assignment]
        try:
            t_raw = per_call(lambda cs=cases: run(cs, "compiled"), 10) / N_CASES
        finally:
            sdp_mod.s_procedure_certifies = real
        print(f"{M:>2} {t_chk * 1e3:>7.3f} ms {t_raw * 1e3:>7.3f} ms {t_chk / t_raw:>6.2f}x")


if __name__ == "__main__":
    main()
