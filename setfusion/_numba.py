"""Point numba's kernel cache at the user's cache directory, before numba is imported.

``setfusion/__init__`` imports this module first. numba reads ``NUMBA_CACHE_DIR`` when it is
imported, so the variable is set here to the folder of this version of the kernels' source
(:func:`setfusion.caches.kernel_code_tag`) in :func:`setfusion.caches.numba_cache_dir` (the
user's ``$NUMBA_CACHE_DIR``, else beside the field cache); if numba was already imported by the
caller, its live configuration is updated as well (kernels are decorated, and their cache
located, only when the toolkit's modules are imported, which is after this).
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from .caches import NUMBA_ENV_VAR, kernel_code_tag, numba_cache_dir


def configure_numba_cache() -> str:
    """Set numba's cache directory to this code's folder in its root; return it.

    The root is :func:`~setfusion.caches.numba_cache_dir` (``$NUMBA_CACHE_DIR`` is honoured);
    the folder is :func:`~setfusion.caches.kernel_code_tag`, so a process and the children it
    starts (which inherit the variable) agree on it.
    """
    directory = str(numba_cache_dir() / kernel_code_tag())
    os.environ[NUMBA_ENV_VAR] = directory
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba imported before us: its config was read already
        config.CACHE_DIR = directory  # type: ignore[attr-defined]
    return directory


configure_numba_cache()


_POOL: tuple[int, ThreadPoolExecutor] | None = None  # (owner pid, pool): a fork makes its own
_POOL_LOCK = threading.Lock()


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _POOL_LOCK:
        if _POOL is None or _POOL[0] != os.getpid():
            import numba  # here, not at the top: numba must be imported after the cache is set

            _POOL = (os.getpid(), ThreadPoolExecutor(max_workers=numba.get_num_threads(),
                                                     thread_name_prefix="setfusion-kernel"))
        return _POOL[1]


def run_chunks(kernel: Callable[..., None], n: int, *args: object, parallel: bool) -> None:
    """``kernel(lo, hi, *args)`` over the rows ``[0, n)``: one call, or one chunk per thread.

    The kernels' parallel path. ``kernel`` is a ``nogil`` compiled function that handles rows
    ``lo ≤ i < hi`` independently (each writes only its own rows' outputs), so the result does
    not depend on the split. With ``parallel`` and more than one numba thread
    (``numba.get_num_threads()``) the rows are cut into that many equal chunks, run on Python
    threads (the calling thread takes the first); otherwise one call on the calling thread. This
    replaces ``parallel=True`` / ``prange`` kernels, whose parallel lowering is compiled
    separately from (and costs more than) the serial kernel, for the same speed.
    """
    import numba

    threads = min(numba.get_num_threads(), n) if parallel else 1
    if threads <= 1:
        if n > 0:
            kernel(0, n, *args)
        return
    cut = [n * i // threads for i in range(threads + 1)]  # equal chunks, as prange's schedule
    pool = _pool()
    futures = [pool.submit(kernel, cut[i], cut[i + 1], *args) for i in range(1, threads)]
    try:
        kernel(cut[0], cut[1], *args)
    finally:
        for f in futures:
            f.result()  # re-raises a chunk's error


def kernel_array(a: object, dtype: type = np.float64) -> np.ndarray:
    """``a`` as a C-contiguous, writeable array of ``dtype``, copied only when it is not one.

    numba compiles a kernel once per argument *type*, and a read-only array (a frozen set's
    centre, a ``broadcast_to`` view) is a type of its own: every kernel called from Python
    takes its arrays through this, so that each is compiled for one signature only.
    """
    arr: np.ndarray = np.ascontiguousarray(a, dtype=dtype)
    return arr if arr.flags.writeable else arr.copy()


# ----------------------------------------------------------------------------- small sorts
# Compiled helpers shared by the kernels, decorated only after the cache directory is set (the
# cache of a ``cache=True`` function is located when it is decorated). They replace numba's
# ``np.sort`` / ``np.argsort``, whose generic quicksort costs about as much compile time as all
# of a kernel's own code, and give the same results (see each helper).
from numba import njit  # noqa: E402 - after configure_numba_cache(), on purpose

_RUN = 16
"""Length of the runs :func:`argsort_stable` sorts by insertion before merging them."""


@njit(cache=True)
def nan_last_less(a: Any, b: Any) -> bool:  # numba scalars of any numeric type
    """``a < b`` in the order of ``np.sort``: NaN after every number (NaNs equal)."""
    return a < b or (b != b and a == a)


@njit(cache=True)
def argsort_stable(a: np.ndarray) -> np.ndarray:
    """Stable ascending argsort of a 1-D float array, NaN last (int64 indices).

    The order of ``np.argsort(a, kind="stable")``: equal keys keep their index order. Insertion
    sort of runs of ``_RUN`` keys, then a bottom-up merge (O(n log n), and O(n) on the nearly
    sorted keys the kernels pass: points in beam order along a line, perturbed beam angles).
    """
    n = a.shape[0]
    idx = np.empty(n, dtype=np.int64)
    for i in range(n):
        idx[i] = i
    for lo in range(0, n, _RUN):  # insertion sort of each run
        hi = min(lo + _RUN, n)
        for i in range(lo + 1, hi):
            v = idx[i]
            j = i
            while j > lo and nan_last_less(a[v], a[idx[j - 1]]):  # strict: stable
                idx[j] = idx[j - 1]
                j -= 1
            idx[j] = v
    if n <= _RUN:
        return idx
    buf = np.empty(n, dtype=np.int64)
    width = _RUN
    while width < n:  # merge neighbouring runs [lo, mid) and [mid, hi)
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i = lo
            j = mid
            for k in range(lo, hi):
                if i < mid and (j >= hi or not nan_last_less(a[idx[j]], a[idx[i]])):
                    buf[k] = idx[i]  # the left run wins ties: stable
                    i += 1
                else:
                    buf[k] = idx[j]
                    j += 1
        idx, buf = buf, idx
        width *= 2
    return idx


@njit(cache=True)
def order_statistic(a: np.ndarray, n: int, k: int) -> float:
    """``np.sort(a[:n])[k]`` (0 ≤ k < n) without sorting: the k-th smallest, NaN last.

    Keeps the ``k + 1`` smallest (or the ``n − k`` largest, whichever is fewer) in a small
    buffer: O(n·min(k + 1, n − k)), O(n) for the kernels' few robust points. The value is that
    of any correct sort (equal keys are interchangeable).
    """
    if k <= n - 1 - k:  # from the bottom: the k + 1 smallest, ascending
        m = k + 1
        buf = np.empty(m)
        for i in range(n):
            v = a[i]
            if i < m:
                j = i
            elif nan_last_less(v, buf[m - 1]):
                j = m - 1
            else:
                continue
            while j > 0 and nan_last_less(v, buf[j - 1]):
                buf[j] = buf[j - 1]
                j -= 1
            buf[j] = v
        return buf[m - 1]
    m = n - k  # from the top: the n − k largest, descending
    buf = np.empty(m)
    for i in range(n):
        v = a[i]
        if i < m:
            j = i
        elif nan_last_less(buf[m - 1], v):
            j = m - 1
        else:
            continue
        while j > 0 and nan_last_less(buf[j - 1], v):
            buf[j] = buf[j - 1]
            j -= 1
        buf[j] = v
    return buf[m - 1]


@njit(cache=True)
def search_left(a: np.ndarray, v: float) -> int:
    """``np.searchsorted(a, v)`` for a sorted finite ``a`` and finite ``v``: first i, a[i] ≥ v."""
    lo = 0
    hi = a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo
