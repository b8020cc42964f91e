"""Outward rounding of the n-D closed form: the padding's size and its cost, in one run.

Run:  python benchmarks/bench_rounding_nd.py        (about 30-60 s; the first run also compiles
the n-D kernel, about 10 s, before anything is timed)

On seeded random 3-D and 4-D cuts of the kinds the tests use (condition numbers 1..1e8, centres
1..1e6 smallest semi-axes out, strip widths 1e-6..1 of the ellipsoid's, random normals), prints
the distribution of ``NDCut.pad`` — the relative growth of the result's thinnest semi-axis by
the outward rounding — in total and for the derived bound alone (``pad_rtol = 0``, no
representability floor), and by strip width. Then the cost of the rounding, before and after in
the same run: the n-D kernel and the Deller form of revision ``b42cc32`` (before outward
rounding; frozen below) against the current public calls — single ``parallel_cut`` (n = 3, 4),
``parallel_cut_batch`` (3-D, 4,000 and 100,000 rows, both with the same validation of every
row), the batch kernels alone (4,000 rows) and single ``deller_update`` (3-D). Each pair is
timed in interleaved rounds; the best round of each is compared (medians alongside). Goal:
after ≤ 1.10 × before.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from setfusion import Ellipsoid, FusionResult, FusionStatus, Strip
from setfusion._numba import kernel_array
from setfusion.fusion import parallel_cut, parallel_cut_batch
from setfusion.fusion.batch import (
    STATUS_EMPTY,
    STATUS_REDUCED,
    STATUS_TANGENT,
    STATUS_UNCHANGED,
    all_active,
    check_priors_nd,
    check_strips,
    cut_nd,
    cut_nd_full,
)
from setfusion.fusion.deller import deller_update
from setfusion.sets import check_compatible
from setfusion.tolerances import CUT_TOL, PD_RTOL, SHAPE_PAD_RTOL, SYMMETRY_RTOL, THIN_STRIP_SWITCH
from setfusion.validation import check_positive

SEED = 11
ROWS = 4000
GOAL = 1.10  # after / before


# ------------------------------------------------------------------------------------------
# "Before": the n-D kernel and the Deller form of revision b42cc32 (before outward rounding),
# frozen here verbatim in their arithmetic (names prefixed ``before_``), so that the cost of
# the rounding is measured against them in the same run.
# ------------------------------------------------------------------------------------------
BEFORE = "b42cc32"


def before_cut_nd(centers: np.ndarray, shapes: np.ndarray, normals: np.ndarray,
                  lo: np.ndarray, hi: np.ndarray, cut_tol: float, thin_switch: float,
                  pad_rtol: float) -> tuple[np.ndarray, ...]:
    """``setfusion.fusion.batch.cut_nd`` of b42cc32 (numpy, no outward rounding), n ≥ 2."""
    B, n = centers.shape
    shapes = 0.5 * (shapes + np.swapaxes(shapes, 1, 2))
    Pa = np.einsum("bij,bj->bi", shapes, normals)
    tau = np.sqrt(np.einsum("bi,bi->b", normals, Pa))
    ac = np.einsum("bi,bi->b", normals, centers)
    al = (lo - ac) / tau
    ah = (hi - ac) / tau
    u = Pa / tau[:, None]
    status = np.full(B, STATUS_REDUCED, dtype=np.int8)
    empty = (al > 1.0 + cut_tol) | (ah < -1.0 - cut_tol)
    tan_hi = ~empty & (al >= 1.0 - cut_tol)
    tan_lo = ~empty & ~tan_hi & (ah <= -1.0 + cut_tol)
    status[empty] = STATUS_EMPTY
    status[tan_hi | tan_lo] = STATUS_TANGENT
    points = centers.copy()
    points[tan_hi] += u[tan_hi]
    points[tan_lo] -= u[tan_lo]
    alc = np.maximum(al, -1.0)
    ahc = np.minimum(ah, 1.0)
    out_c = centers.copy()
    out_p = shapes.copy()
    live = status == STATUS_REDUCED
    m = 0.5 * (alc + ahc)
    p = alc * ahc
    eta = 1.0 + n * p
    status[live & (eta <= 0.0)] = STATUS_UNCHANGED
    r = status == STATUS_REDUCED
    if not r.any():
        return status, out_c, out_p, points, al, ah
    m, p, eta = m[r], p[r], eta[r]
    w = 0.5 * (ahc[r] - alc[r])
    w2 = w * w
    h = 0.5 * (1.0 + p) + n * m * m
    hme = n * w2 - 0.5 * (1.0 - p)
    sd = np.sqrt(hme * hme + (n - 1) * eta * w2)
    hsd = h + sd
    sigma = eta / hsd
    neg = hme <= 0.0
    sdr = np.empty_like(sd)
    oms = np.empty_like(sd)
    sdr[neg] = sd[neg] - hme[neg]
    oms[neg] = (n - 1) * eta[neg] * w2[neg] / (sdr[neg] * hsd[neg])
    pos = ~neg
    sdr[pos] = (n - 1) * eta[pos] * w2[pos] / (sd[pos] + hme[pos])
    oms[pos] = (sd[pos] + hme[pos]) / hsd[pos]
    delta = 1.0 - sigma * m * m + sdr / (n - 1)
    ur, Pr, ar = u[r], shapes[r], normals[r]
    out_c[r] = centers[r] + (sigma * m)[:, None] * ur
    uu = ur[:, :, None] * ur[:, None, :]
    Pn = Pr - sigma[:, None, None] * uu
    thin = oms < thin_switch
    if thin.any():
        Pi = np.eye(n)[None] - ur[thin][:, :, None] * (ar[thin] / tau[r][thin][:, None])[:, None, :]
        Pn[thin] = Pi @ Pr[thin] @ np.swapaxes(Pi, 1, 2) + oms[thin][:, None, None] * uu[thin]
    Pn *= delta[:, None, None]
    Pn = 0.5 * (Pn + np.swapaxes(Pn, 1, 2))
    beta = pad_rtol * np.trace(Pn, axis1=1, axis2=2)
    Pn += beta[:, None, None] * np.eye(n)[None]
    out_p[r] = Pn
    return status, out_c, out_p, points, al, ah


_BY_CODE = (FusionStatus.REDUCED, FusionStatus.UNCHANGED, FusionStatus.TANGENT,
            FusionStatus.EMPTY)


def before_parallel_cut(ellipsoid: Ellipsoid, strip: Strip) -> FusionResult:
    """The n-D path of b42cc32's public ``parallel_cut`` (default tolerances)."""
    t0 = time.perf_counter()
    if ellipsoid.center.shape[0] != strip.normal.shape[0]:
        check_compatible(ellipsoid, strip)
    ct, ts, pr = (check_positive(CUT_TOL, "cut_tol", strict=False),
                  check_positive(THIN_STRIP_SWITCH, "thin_switch", strict=False),
                  check_positive(SHAPE_PAD_RTOL, "pad_rtol", strict=False))
    st, cs, ps, pts, al, ah = before_cut_nd(ellipsoid.center[None], ellipsoid.shape[None],
                                            strip.normal[None], np.array([strip.lo]),
                                            np.array([strip.hi]), ct, ts, pr)
    status = _BY_CODE[int(st[0])]
    E = None
    point = None
    message = ""
    if status is FusionStatus.REDUCED:
        E = Ellipsoid(cs[0], ps[0])
    elif status is FusionStatus.UNCHANGED:
        E = ellipsoid
        message = "strip does not reduce the minimum-volume ellipsoid"
    elif status is FusionStatus.TANGENT:
        point = pts[0]
        message = f"tangent at alpha = {'+1' if al[0] > 0 else '-1'}"
    else:
        message = f"strip misses the ellipsoid (alpha- = {al[0]:.6g}, alpha+ = {ah[0]:.6g})"
    return FusionResult(status=status, ellipsoid=E, method="closed_form",
                        solve_time=time.perf_counter() - t0, point=point,
                        constraint_status=(status,), message=message)


def before_parallel_cut_batch(C: np.ndarray, P: np.ndarray, A: np.ndarray, L: np.ndarray,
                              H: np.ndarray) -> tuple[np.ndarray, ...]:
    """b42cc32's ``parallel_cut_batch`` for n ≥ 3: the same validation, then its kernel."""
    C, P, A, L, H = (kernel_array(x) for x in (C, P, A, L, H))
    B = C.shape[0]
    row, _ = check_priors_nd(C, P, SYMMETRY_RTOL, PD_RTOL)
    row2, _, _ = check_strips(A[:, None, :], L[:, None], H[:, None], all_active((B, 1)))
    assert row < 0 and row2 < 0
    return before_cut_nd(C, P, A, L, H, CUT_TOL, THIN_STRIP_SWITCH, SHAPE_PAD_RTOL)[:3]


def before_deller_update(ellipsoid: Ellipsoid, strip: Strip) -> FusionResult:
    """b42cc32's ``deller_update`` (clipped, default tolerances): numpy on one row."""
    t0 = time.perf_counter()
    check_compatible(ellipsoid, strip)
    n = ellipsoid.n
    c, P, a = ellipsoid.center, ellipsoid.shape, strip.normal
    cut_tol, pad_rtol = CUT_TOL, SHAPE_PAD_RTOL

    def done(status: FusionStatus, E: Ellipsoid | None, point: np.ndarray | None = None,
             message: str = "") -> FusionResult:
        return FusionResult(status=status, ellipsoid=E, method="deller",
                            solve_time=time.perf_counter() - t0, point=point,
                            constraint_status=(status,), message=message)

    tau = math.sqrt(float(a @ P @ a))
    ac = float(a @ c)
    alpha_lo, alpha_hi = (strip.lo - ac) / tau, (strip.hi - ac) / tau
    if alpha_lo > 1.0 + cut_tol or alpha_hi < -1.0 - cut_tol:
        return done(FusionStatus.EMPTY, None, message="strip misses the ellipsoid")
    if alpha_lo >= 1.0 - cut_tol:
        return done(FusionStatus.TANGENT, None, point=c + P @ a / tau)
    if alpha_hi <= -1.0 + cut_tol:
        return done(FusionStatus.TANGENT, None, point=c - P @ a / tau)
    lo, hi = max(strip.lo, ac - tau), min(strip.hi, ac + tau)  # _normalize, clip=True
    r = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    A = a / r
    b = (mid - ac) / r
    G = float(A @ P @ A)
    qa = (n - 1) * G * G  # _deller_alpha
    qb = (2 * n - 1 - G + b * b) * G
    qc = n * (1.0 - b * b) - G
    if qc >= 0.0:
        return done(FusionStatus.UNCHANGED, ellipsoid, message="no positive root of (10)")
    sq = math.sqrt(qb * qb - 4.0 * qa * qc)
    alpha = -2.0 * qc / (qb + sq) if qb >= 0.0 else (-qb + sq) / (2.0 * qa)
    PA = P @ A
    g = alpha / (1.0 + alpha * G)
    Bm = P - g * np.outer(PA, PA)
    x_hat = alpha * b * (Bm @ A)
    K = 1.0 + alpha - alpha * b * b / (1.0 + alpha * G)
    P_new = K * Bm
    P_new = 0.5 * (P_new + P_new.T)
    P_new = P_new + pad_rtol * float(np.trace(P_new)) * np.eye(n)
    return done(FusionStatus.REDUCED, Ellipsoid(c + x_hat, P_new))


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


def paired(before: Callable[[], object], after: Callable[[], object], number: int,
           rounds: int = 7) -> tuple[float, float, float, float]:
    """Seconds per call ``(best before, best after, median before, median after)``.

    The two are timed in alternating rounds of ``number`` calls (a shared machine's load hits
    both alike).
    """
    tb: list[float] = []
    ta: list[float] = []
    for _ in range(rounds):
        for fn, out in ((before, tb), (after, ta)):
            t0 = time.perf_counter()
            for _ in range(number):
                fn()
            out.append((time.perf_counter() - t0) / number)
    return min(tb), min(ta), statistics.median(tb), statistics.median(ta)


def each(fn: Callable[[Ellipsoid, Strip], object], pairs: list[tuple[Ellipsoid, Strip]]
         ) -> None:
    """``fn(E, S)`` for every pair."""
    for E, S in pairs:
        fn(E, S)


def report(name: str, unit: str, t: tuple[float, float, float, float], calls: int = 1) -> float:
    """Print one before/after line (per one of ``calls`` calls); return the best rounds' ratio."""
    scale = {"us": 1e6, "ms": 1e3}[unit] / calls
    ratio = t[1] / t[0]
    verdict = "met" if ratio <= GOAL else "NOT met"
    print(f"  {name:<34} before {t[0] * scale:8.1f} {unit}  after {t[1] * scale:8.1f} {unit}  "
          f"ratio {ratio:5.2f} (medians {t[2] * scale:.1f} / {t[3] * scale:.1f})  "
          f"goal <= {GOAL:.2f}: {verdict}")
    return ratio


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
    cost(rng)


def cost(rng: np.random.Generator) -> None:
    """Before (b42cc32) against after (the public calls), in the same run."""
    print(f"\ncost of the outward rounding: {BEFORE} (before) against now (after), same run")
    ratios: list[float] = []
    for n in (3, 4):
        C, P, A, L, H, _ = cases(n, 64, rng)
        red = np.flatnonzero(cut_nd_full(C, P, A, L, H, CUT_TOL, SHAPE_PAD_RTOL).status
                             == STATUS_REDUCED)[:16]
        pairs = [(Ellipsoid(C[i], P[i]), Strip(A[i], float(L[i]), float(H[i]))) for i in red]
        parallel_cut(*pairs[0])  # compiled (or loaded) before timing
        ratios.append(report(f"single parallel_cut ({n}-D)", "us", paired(
            partial(each, before_parallel_cut, pairs), partial(each, parallel_cut, pairs), 20),
            len(pairs)))
        if n == 3:
            ratios.append(report("single deller_update (3-D)", "us", paired(
                partial(each, before_deller_update, pairs), partial(each, deller_update, pairs),
                20), len(pairs)))
    for rows, number in ((ROWS, 5), (100_000, 1)):
        C, P, A, L, H, _ = cases(3, rows, rng)
        ratios.append(report(f"parallel_cut_batch ({rows} rows, 3-D)", "ms", paired(
            partial(before_parallel_cut_batch, C, P, A, L, H),
            partial(parallel_cut_batch, C, P, A, L, H), number, rounds=5)))
        if rows == ROWS:  # the kernels alone, without the validation both batches run
            tols = (CUT_TOL, THIN_STRIP_SWITCH, SHAPE_PAD_RTOL)
            ratios.append(report(f"n-D kernel alone ({rows} rows, 3-D)", "ms", paired(
                partial(before_cut_nd, C, P, A, L, H, *tols),
                partial(cut_nd, C, P, A, L, H, *tols), number, rounds=5)))
    print("  (single calls: the mean over 16 REDUCED cuts; batches: per call)")
    print(f"  worst ratio {max(ratios):.2f}; goal <= {GOAL:.2f}: "
          f"{'met' if max(ratios) <= GOAL else 'NOT met'}")
    assert all(math.isfinite(r) for r in ratios)


if __name__ == "__main__":
    main()
