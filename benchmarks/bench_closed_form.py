"""Benchmark of the closed-form parallel cut: single calls and batches, against plain numpy.

Run: ``python benchmarks/bench_closed_form.py`` (about 30-60 s). Prints

* single 2-D call: the public validated ``parallel_cut`` (builds a FusionResult and an
  Ellipsoid), the raw compiled kernel on scalars, and a plain-numpy single-call baseline;
* batched 2-D updates per second over 100k ellipses: the raw numba kernel (its validation of
  the rows switched off) and the public ``parallel_cut_batch`` (which validates every row,
  inside the kernel's pass) with 1 and 2 numba threads, and a plain-numpy vectorized baseline;
  ``sequential_cuts_batch`` with 4 strips per row;
* the ratios. Targets: single call ≤ 4 µs, batched ≥ 25 M updates/s on one core;
* the cost of outward rounding: the 2-D kernel of revision ``--before`` (default ``b42cc32``,
  before outward rounding; loaded from git into a temporary module) against the current one,
  single call and batch, in the same run (goal ≤ 10 % slower);
* the distance to the memory-bandwidth limit: the public ``parallel_cut_batch`` on one thread
  against a plain ``numpy`` copy of its input and output bytes (target ≤ 2×), for the 100k
  rows (13 MB: on a machine with a large L3 cache, e.g. 32 MB, this copy runs at cache speed)
  and for 2M rows (258 MB, from main memory); and the public single ``parallel_cut`` against
  the plain-numpy single call (target ≥ 5×).

Every figure is the best of several repeats (the machine may be shared); medians are printed
alongside. The two target ratios (single call, bandwidth distance) time their two sides in
alternation and also print the median of the per-round ratios: this machine's speed can change
by 2x between one second and the next, and a ratio of bests taken seconds apart can land in
different states.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import statistics
import subprocess
import tempfile
import time
import timeit
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numba
import numpy as np
from cut_rows import cut_rows
from numba import njit
from plain_cut2 import plain_rows

from setfusion import Ellipsoid, Strip
from setfusion._numba import run_chunks
from setfusion.fusion import batch as kernels
from setfusion.fusion.closed_form import parallel_cut, parallel_cut_batch, sequential_cuts_batch
from setfusion.tolerances import CUT_TOL, SHAPE_PAD_RTOL, THIN_STRIP_SWITCH

B = 100_000
BIG = 2_000_000  # rows of the main-memory case of the bandwidth distance
NO_CHECK = -1.0  # sym_rtol < 0: the raw kernel without its validation of the rows
REPO = Path(__file__).resolve().parents[1]


def kernels_at(rev: str) -> ModuleType:
    """The ``setfusion.fusion.batch`` module as of git revision ``rev`` (a temporary copy)."""
    text = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:setfusion/fusion/batch.py"],
                          check=True, capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "batch_before.py"
    path.write_text(text.replace("cache=True", "cache=False"))
    spec = importlib.util.spec_from_file_location("setfusion.fusion.batch_before", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def best_and_median(fn: Callable[[], object], number: int, repeat: int) -> tuple[float, float]:
    times = [t / number for t in timeit.repeat(fn, number=number, repeat=repeat)]
    return min(times), statistics.median(times)


@njit(error_model="numpy")
def cut2_old_layout(c0, c1, p00, p01, p11, a0, a1, lo, hi,  # noqa: ANN001, ANN201
                    cut_tol, thin_switch, pad_rtol):  # noqa: ANN001, ARG001
    """Today's ``cut2`` behind the interface of the before revision's: 12 floats in, 11 out.

    The single kernel now takes one argument fewer and returns two values fewer; the rounding's
    cost is measured through the same interface on both sides.
    """
    r = kernels.cut2(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, pad_rtol)
    return r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], 0.0, 0.0


def paired(num: Callable[[], object], n_num: int, den: Callable[[], object], n_den: int,
           rounds: int) -> tuple[tuple[float, float], tuple[float, float], float]:
    """Time ``num`` and ``den`` in alternation; their (best, median) times and the median ratio.

    Each round times ``n_num`` calls of ``num`` and then ``n_den`` calls of ``den`` (the order
    swapped every other round), so both see the same state of a shared machine, whose speed
    here can change by 2x from one second to the next; the median of the per-round ratios
    ``num/den`` is the robust same-run figure, the ratio of the bests the optimistic one.
    """
    t_num: list[float] = []
    t_den: list[float] = []
    for r in range(rounds):
        pair = [(num, n_num, t_num), (den, n_den, t_den)]
        for fn, number, out in (pair if r % 2 == 0 else pair[::-1]):
            out.append(timeit.timeit(fn, number=number) / number)
    ratio = statistics.median([a / b for a, b in zip(t_num, t_den, strict=True)])
    return ((min(t_num), statistics.median(t_num)), (min(t_den), statistics.median(t_den)),
            ratio)


def numpy_single(c: np.ndarray, P: np.ndarray, a: np.ndarray, lo: float, hi: float
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """Plain numpy single call (the formulas of docs/theory.md, no validation, no set objects)."""
    n = c.shape[0]
    Pa = P @ a
    tau = math.sqrt(float(a @ Pa))
    ac = float(a @ c)
    al, ah = (lo - ac) / tau, (hi - ac) / tau
    if al > 1 or ah < -1:
        return None
    al, ah = max(al, -1.0), min(ah, 1.0)
    u = Pa / tau
    m, p = 0.5 * (al + ah), al * ah
    eta = 1 + n * p
    if eta <= 0:
        return c, P
    h = 0.5 * (1 + p) + n * m * m
    sd = math.sqrt(max(h * h - (n + 1) * eta * m * m, 0.0))
    sigma = eta / (h + sd)
    delta = 1 - sigma * m * m + (sd - h + eta) / (n - 1)
    return c + sigma * m * u, delta * (P - sigma * np.outer(u, u))


def numpy_batch(C: np.ndarray, P: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plain numpy vectorized 2-D parallel cut over B rows (docs/theory.md formulas, masks)."""
    n = 2
    Pa = np.einsum("bij,bj->bi", P, A)
    tau = np.sqrt(np.einsum("bi,bi->b", A, Pa))
    ac = np.einsum("bi,bi->b", A, C)
    al = (lo - ac) / tau
    ah = (hi - ac) / tau
    status = np.zeros(B, dtype=np.int8)
    status[(al > 1) | (ah < -1)] = 3
    al = np.clip(al, -1.0, 1.0)
    ah = np.clip(ah, -1.0, 1.0)
    u = Pa / tau[:, None]
    m, p = 0.5 * (al + ah), al * ah
    eta = 1 + n * p
    status[(status == 0) & (eta <= 0)] = 1
    h = 0.5 * (1 + p) + n * m * m
    sd = np.sqrt(np.maximum(h * h - (n + 1) * eta * m * m, 0.0))
    sigma = np.where(status == 0, eta / (h + sd), 0.0)
    delta = np.where(status == 0, 1 - sigma * m * m + (sd - h + eta) / (n - 1), 1.0)
    Cn = C + (sigma * m)[:, None] * u
    Pn = delta[:, None, None] * (P - sigma[:, None, None] * u[:, :, None] * u[:, None, :])
    return status, Cn, Pn


def bandwidth_distance(C: np.ndarray, P: np.ndarray, A: np.ndarray, lo: np.ndarray,
                       hi: np.ndarray, where: str) -> None:
    """Print the public batch's time on one thread against a numpy copy of its bytes.

    Three pairs, each timed in alternation (:func:`paired`):

    * the public call as usually made (it allocates its outputs) against ``np.copyto`` into
      buffers that exist already (the strict pair: only one side pays for new memory);
    * the public call into existing buffers (``out=``) against the same ``np.copyto`` (like
      for like: neither allocates);
    * the public call as usually made against ``.copy()`` of the bytes (like for like: both
      allocate, and write into new pages).
    """
    n = C.shape[0]
    src = [C, P, A, lo, hi]
    n_in = sum(x.nbytes for x in src)
    n_out = C.nbytes + P.nbytes + n  # centres, shapes and int8 status
    buf_in = np.empty(n_in, dtype=np.uint8)
    buf_out = np.empty(n_out, dtype=np.uint8)
    flat_in = np.concatenate([x.view(np.uint8).ravel() for x in src])
    flat_out = np.zeros(n_out, dtype=np.uint8)
    out = (np.empty(n, np.int8), np.empty_like(C), np.empty_like(P))

    def copy_into() -> None:
        np.copyto(buf_in, flat_in)  # read the input bytes once and write them
        np.copyto(buf_out, flat_out)  # and write the output bytes once

    def copy_new() -> None:
        flat_in.copy()  # the same bytes, into new memory
        flat_out.copy()

    reps = max(1, 1_000_000 // n)
    print(f"  {n} rows ({(n_in + n_out) / 1e6:.0f} MB in+out, {where}):")
    pairs = (("public (allocates) / copy into buffers", lambda: parallel_cut_batch(C, P, A, lo, hi),
              copy_into),
             ("public out=buffers / copy into buffers",
              lambda: parallel_cut_batch(C, P, A, lo, hi, out=out), copy_into),
             ("public (allocates) / copy into new memory",
              lambda: parallel_cut_batch(C, P, A, lo, hi), copy_new))
    for name, pub_fn, cp_fn in pairs:
        pub, cp_t, ratio = paired(pub_fn, reps, cp_fn, 2 * reps, 11)
        print(f"    {name:<42s} public {pub[0] * 1e3:6.2f} ms (median {pub[1] * 1e3:6.2f}), "
              f"copy {cp_t[0] * 1e3:6.2f} ms (median {cp_t[1] * 1e3:6.2f}): ratio of the bests "
              f"{pub[0] / cp_t[0]:.2f}x, median paired ratio {ratio:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="b42cc32",
                    help="git revision whose 2-D kernel is the 'before' of outward rounding")
    args = ap.parse_args()
    t_start = time.perf_counter()
    before = kernels_at(args.before)
    rng = np.random.default_rng(0)
    C, P, A, lo, hi = cut_rows(rng, B)  # ------------------------- data (100k 2-D rows)

    # ------------------------------------------------------------------------- warm-up
    E = Ellipsoid(C[0], P[0])
    S = Strip(A[0], lo[0], hi[0])
    parallel_cut(E, S)
    parallel_cut_batch(C[:10], P[:10], A[:10], lo[:10], hi[:10])
    parallel_cut_batch(C, P, A, lo, hi)
    status = np.empty(B, dtype=np.int8)
    out_c = np.empty((B, 2))
    out_p = np.empty((B, 2, 2))
    raw_tols = kernels.BatchTols(CUT_TOL, SHAPE_PAD_RTOL, NO_CHECK, 0.0)
    flat = (C.reshape(-1), P.reshape(-1), A.reshape(-1), lo, hi, raw_tols, status,
            out_c.reshape(-1), out_p.reshape(-1))
    run_chunks(kernels.batch2_rows, B, *flat, parallel=True)
    print(f"numba {numba.__version__}, threading layer {numba.threading_layer()}, "
          f"max threads {numba.config.NUMBA_NUM_THREADS}")
    print(f"status mix over {B} rows: {np.bincount(status, minlength=4).tolist()} "
          "(reduced, unchanged, tangent, empty)\n")

    # ------------------------------------------------------------------------ single call
    c0, c1 = E.center.tolist()
    (p00, p01), (_, p11) = E.shape.tolist()
    a0, a1 = S.normal.tolist()
    npy, pub, single_ratio = paired(
        lambda: numpy_single(E.center, E.shape, S.normal, S.lo, S.hi), 4000,
        lambda: parallel_cut(E, S), 20000, 15)
    raw = best_and_median(lambda: kernels.cut2(c0, c1, p00, p01, p11, a0, a1, S.lo, S.hi,
                                               CUT_TOL, SHAPE_PAD_RTOL), 20000, 7)
    print("single 2-D call                       best        median")
    print(f"  public parallel_cut (validated)  {pub[0] * 1e6:7.3f} µs  {pub[1] * 1e6:7.3f} µs"
          "   target <= 4 µs")
    print(f"  raw compiled kernel (cut2)       {raw[0] * 1e6:7.3f} µs  {raw[1] * 1e6:7.3f} µs")
    print(f"  plain numpy single call          {npy[0] * 1e6:7.3f} µs  {npy[1] * 1e6:7.3f} µs")
    print(f"  ratio numpy / public = {npy[0] / pub[0]:.2f}x (bests; median paired ratio "
          f"{single_ratio:.2f}x), numpy / raw = {npy[0] / raw[0]:.1f}x\n")

    # ---------------------------------------------------------------------------- batches
    def run_kernel(parallel: bool) -> None:  # the raw kernel, without its row validation
        run_chunks(kernels.batch2_rows, B, *flat, parallel=parallel)

    rows = []
    numba.set_num_threads(1)
    rows.append(("raw kernel, serial, 1 thread", best_and_median(lambda: run_kernel(False), 5, 7)))
    rows.append(("raw kernel, chunked, 1 thread", best_and_median(lambda: run_kernel(True), 5, 7)))
    rows.append(("public parallel_cut_batch, 1 thread",
                 best_and_median(lambda: parallel_cut_batch(C, P, A, lo, hi), 5, 7)))
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    rows.append((f"raw kernel, chunked, {numba.get_num_threads()} threads",
                 best_and_median(lambda: run_kernel(True), 5, 7)))
    rows.append((f"public parallel_cut_batch, {numba.get_num_threads()} threads",
                 best_and_median(lambda: parallel_cut_batch(C, P, A, lo, hi), 5, 7)))
    base = best_and_median(lambda: numpy_batch(C, P, A, lo, hi), 3, 5)
    rows.append(("plain numpy vectorized", base))
    print(f"batched 2-D parallel cut over {B} ellipses     best M/s  median M/s   ns/update")
    for name, (best, med) in rows:
        print(f"  {name:<40s} {B / best / 1e6:8.1f}  {B / med / 1e6:9.1f}   {best / B * 1e9:8.1f}")
    one = rows[2][1][0]
    print(f"  target >= 25 M/s on one core (raw serial {B / rows[0][1][0] / 1e6:.1f} M/s, "
          f"public {B / one / 1e6:.1f} M/s)")
    print(f"  ratio public 1-thread vs numpy = {base[0] / one:.1f}x; "
          f"2 threads vs 1 (public) = {one / rows[4][1][0]:.2f}x; public / raw kernel "
          f"(1 thread: wrapper and validation) = {one / rows[0][1][0]:.2f}x\n")

    # ------------------------------------------------- cost of outward rounding (same run)
    numba.set_num_threads(1)
    before.batch2_serial(C, P, A, lo, hi, CUT_TOL, THIN_STRIP_SWITCH, SHAPE_PAD_RTOL,
                         status, out_c, out_p)
    before.cut2(c0, c1, p00, p01, p11, a0, a1, S.lo, S.hi, CUT_TOL, THIN_STRIP_SWITCH,
                SHAPE_PAD_RTOL)
    old_b = best_and_median(lambda: before.batch2_serial(
        C, P, A, lo, hi, CUT_TOL, THIN_STRIP_SWITCH, SHAPE_PAD_RTOL, status, out_c, out_p), 5, 9)
    new_b = best_and_median(lambda: run_kernel(False), 5, 9)
    old_s = best_and_median(lambda: before.cut2(c0, c1, p00, p01, p11, a0, a1, S.lo, S.hi,
                                                CUT_TOL, THIN_STRIP_SWITCH, SHAPE_PAD_RTOL),
                            20000, 9)
    cut2_old_layout(c0, c1, p00, p01, p11, a0, a1, S.lo, S.hi, CUT_TOL, THIN_STRIP_SWITCH,
                    SHAPE_PAD_RTOL)
    new_s = best_and_median(lambda: cut2_old_layout(c0, c1, p00, p01, p11, a0, a1, S.lo, S.hi,
                                                    CUT_TOL, THIN_STRIP_SWITCH, SHAPE_PAD_RTOL),
                            20000, 9)
    print(f"cost of outward rounding (kernel of {args.before} vs now, 1 thread)   best      median")
    print(f"  batch, before   {B / old_b[0] / 1e6:8.1f} M/s  {B / old_b[1] / 1e6:8.1f} M/s")
    print(f"  batch, after    {B / new_b[0] / 1e6:8.1f} M/s  {B / new_b[1] / 1e6:8.1f} M/s   "
          f"slower by {100 * (new_b[0] / old_b[0] - 1):+.1f} % (goal <= +10 %; 'after' is also "
          "compiled interleaved, so the rounding alone is the plain_cut2 line below)")
    print(f"  single, before  {old_s[0] * 1e9:8.1f} ns    {old_s[1] * 1e9:8.1f} ns")
    print(f"  single, after   {new_s[0] * 1e9:8.1f} ns    {new_s[1] * 1e9:8.1f} ns     "
          f"slower by {100 * (new_s[0] / old_s[0] - 1):+.1f} % (goal <= +10 %; the public calls: "
          "bench_public_before_after.py)")
    print(f"  public single parallel_cut now: {pub[0] * 1e6:.3f} µs "
          "(its Python part is unchanged by the rounding)")
    # the same loop with the unrounded arithmetic: what the rounding itself costs
    plain = (flat[0], flat[1], flat[2], lo, hi, CUT_TOL, SHAPE_PAD_RTOL, status, flat[7],
             flat[8])
    plain_rows(0, B, *plain)
    pl_b = best_and_median(lambda: plain_rows(0, B, *plain), 5, 9)
    new_b = best_and_median(lambda: run_kernel(False), 5, 9)
    print(f"  batch, same vectorized loop unrounded {B / pl_b[0] / 1e6:6.1f} M/s, rounded "
          f"{B / new_b[0] / 1e6:6.1f} M/s: the rounding itself costs "
          f"{100 * (new_b[0] / pl_b[0] - 1):+.0f} % (benchmarks/plain_cut2.py)\n")

    # --------------------------------------------- distance to the memory-bandwidth limit
    print("memory-bandwidth distance, 1 thread (public parallel_cut_batch / numpy copy of its "
          "input and output bytes; target <= 2x)")
    bandwidth_distance(C, P, A, lo, hi, "in the L3 cache here")
    k = BIG // B  # the same rows, repeated: a working set far beyond any L3 cache
    bandwidth_distance(np.tile(C, (k, 1)), np.tile(P, (k, 1, 1)), np.tile(A, (k, 1)),
                       np.tile(lo, k), np.tile(hi, k), "from main memory")
    print(f"  public single parallel_cut vs plain numpy single call: {npy[0] / pub[0]:.2f}x "
          f"faster (bests; median paired ratio {single_ratio:.2f}x; target >= 5x)\n")

    # sequential cuts, 4 strips per row
    M = 4
    An = rng.standard_normal((B, M, 2))
    tau4 = np.sqrt(np.einsum("bmi,bij,bmj->bm", An, P, An))
    ac4 = np.einsum("bmi,bi->bm", An, C)
    al4 = rng.uniform(-1.0, 0.6, (B, M))
    lo4 = ac4 + tau4 * al4
    hi4 = ac4 + tau4 * (al4 + rng.uniform(0.3, 1.5, (B, M)))
    act = rng.random((B, M)) < 0.8
    sequential_cuts_batch(C, P, An, lo4, hi4, act)
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(threads)
        best, med = best_and_median(lambda: sequential_cuts_batch(C, P, An, lo4, hi4, act), 3, 5)
        n_cuts = int(act.sum())
        print(f"sequential_cuts_batch, {M} strips/row (~{n_cuts} cuts), {threads} thread(s): "
              f"{best * 1e3:.2f} ms, {n_cuts / best / 1e6:.1f} M cuts/s")
    print(f"\ntotal benchmark time {time.perf_counter() - t_start:.1f} s")


if __name__ == "__main__":
    main()
