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
