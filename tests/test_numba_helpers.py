"""The kernels' shared numba helpers: the small sorts against numpy's (ties, NaN, every rank),
and the chunked parallel runner (every row once, any thread count, errors re-raised)."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

from setfusion._numba import argsort_stable, order_statistic, run_chunks, search_left

# few distinct values, so that ties are frequent; NaN and signed zeros included
_keys = st.lists(st.sampled_from([-2.5, -1.0, -0.0, 0.0, 0.5, 1.0, 3.0, np.inf, -np.inf,
                                  np.nan]), min_size=0, max_size=80)


@given(_keys)
def test_argsort_stable_is_numpys_stable_argsort_on_ties_and_nan(keys: list[float]) -> None:
    a = np.array(keys, dtype=np.float64)
    assert np.array_equal(argsort_stable(a), np.argsort(a, kind="stable"))


def test_argsort_stable_long_runs_and_reversed_input() -> None:
    rng = np.random.default_rng(7)
    for n in (0, 1, 15, 16, 17, 31, 32, 33, 100, 257, 1000):
        for a in (rng.normal(size=n), -np.arange(n, dtype=np.float64),
                  np.round(rng.normal(size=n), 1), np.roll(np.arange(n, dtype=np.float64), n // 3)):
            assert np.array_equal(argsort_stable(a), np.argsort(a, kind="stable")), n


@given(_keys.filter(len), st.data())
def test_order_statistic_is_the_sorted_element(keys: list[float], data: st.DataObject) -> None:
    a = np.array(keys, dtype=np.float64)
    ref = np.sort(a)
    for k in range(a.shape[0]):
        got = order_statistic(a, a.shape[0], k)
        assert (np.isnan(got) and np.isnan(ref[k])) or got == ref[k], (k, got, ref[k])
    n = data.draw(st.integers(1, a.shape[0]))  # a prefix only: a[:n]
    k = data.draw(st.integers(0, n - 1))
    got = order_statistic(a, n, k)
    want = np.sort(a[:n])[k]
    assert (np.isnan(got) and np.isnan(want)) or got == want


@given(st.lists(st.floats(-10, 10), max_size=40), st.floats(-11, 11))
def test_search_left_is_searchsorted(keys: list[float], v: float) -> None:
    a = np.sort(np.array(keys, dtype=np.float64))
    assert search_left(a, v) == np.searchsorted(a, v)
    for x in a:  # on the keys themselves: the first of equal keys
        assert search_left(a, x) == np.searchsorted(a, x)


@njit(nogil=True)
def _count_rows(i0: int, i1: int, x: np.ndarray, out: np.ndarray) -> None:
    for i in range(i0, i1):
        if x[i] < 0.0:
            raise ValueError("negative row")
        out[i] += x[i]  # += : a row run twice would show


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 100])
def test_run_chunks_runs_every_row_exactly_once(threads: int, n: int) -> None:
    x = np.arange(1.0, n + 1.0)
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        for parallel in (False, True):
            out = np.zeros(n)
            run_chunks(_count_rows, n, x, out, parallel=parallel)
            assert np.array_equal(out, x)
    finally:
        numba.set_num_threads(before)


def test_run_chunks_reraises_a_chunks_error() -> None:
    x = np.ones(10)
    x[-1] = -1.0  # in the last chunk, run on a pool thread when there are threads
    with pytest.raises(ValueError, match="negative row"):
        run_chunks(_count_rows, 10, x, np.zeros(10), parallel=True)
    with pytest.raises(ValueError, match="negative row"):
        run_chunks(_count_rows, 10, x, np.zeros(10), parallel=False)


# ------------------------------------------------------------------ interleaved pipeline
def _chain_loop(x: np.ndarray, out: np.ndarray) -> None:  # a latency-bound loop body
    for i in range(x.shape[0]):
        v = x[i]
        r = np.sqrt(abs(v) + 1.0)
        r = (r + 2.0) / (r + 0.5)
        q = np.sqrt(r * v * v + 3.0) / (r + 1.0)
        q = np.sqrt(q * q + r) / (q + 2.0)
        out[i] = np.sqrt(q + abs(v)) / (q * r + 1.0)


def _sqrt_count(fn: object) -> int:
    asm = next(iter(fn.inspect_asm().values()))  # type: ignore[attr-defined]
    code = [line for line in asm.splitlines() if not line.lstrip().startswith(("#", "."))]
    return sum("sqrt" in line for line in code)


def test_interleaved_pipeline_same_bits_more_interleaving_and_the_option_reset(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import llvmlite.binding as llvm
    from numba.core.typed_passes import NativeLowering

    from setfusion._numba import INTERLEAVE_LLVM_MAJORS, interleaved_pipeline

    pipeline = interleaved_pipeline()
    assert interleaved_pipeline() is pipeline  # one class, built once
    x = np.random.default_rng(23).normal(scale=1e3, size=1001)
    x[::97] = np.nan
    x[5], x[6], x[7] = np.inf, -np.inf, -0.0
    before = njit(error_model="numpy")(_chain_loop)  # numba's own pipeline, compiled first
    inter = njit(error_model="numpy", pipeline_class=pipeline)(_chain_loop)
    after = njit(error_model="numpy")(_chain_loop)  # compiled once the option is reset
    outs = [np.empty_like(x) for _ in range(3)]
    for fn, out in zip((before, inter, after), outs, strict=True):
        fn(x, out)
    for out in outs[1:]:  # the same operations per element: bit for bit the same
        assert np.array_equal(out.view(np.uint64), outs[0].view(np.uint64))
    n_before, n_inter, n_after = (_sqrt_count(f) for f in (before, inter, after))
    if llvm.llvm_version_info[0] in INTERLEAVE_LLVM_MAJORS:
        assert n_inter > n_before  # vector iterations interleaved: more square roots in flight
    else:  # the documented fallback: compiled as any other function
        assert n_inter == n_before
    assert n_after == n_before  # the LLVM option did not outlive the interleaved compile

    # a lowering that fails: the error reaches the caller and the option is reset all the same
    def failing(self: object, state: object) -> bool:
        raise RuntimeError("lowering failed on purpose")

    monkeypatch.setattr(NativeLowering, "run_pass", failing)
    with pytest.raises(Exception, match="lowering failed on purpose"):
        njit(error_model="numpy", pipeline_class=pipeline)(_chain_loop)(x, outs[1])
    monkeypatch.undo()
    again = njit(error_model="numpy")(_chain_loop)
    again(x, outs[2])
    assert _sqrt_count(again) == n_before
