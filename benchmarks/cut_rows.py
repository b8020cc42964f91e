"""The seeded 2-D rows the closed-form benchmarks cut (numpy only: an older revision can use it)."""

from __future__ import annotations

import numpy as np


def cut_rows(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """``(C, P, A, lo, hi)``: ``n`` random 2-D priors and strips, most of them reducing.

    Shapes ``QQᵀ + 0.1·I``, centres in ``[−50, 50]²``, normal normals; the strip's normalized
    offsets ``α₋ ∈ [−1.2, 0.8]`` and widths ``[0.1, 1.2]`` (a few rows miss: EMPTY).
    """
    Q = rng.standard_normal((n, 2, 2))
    P = Q @ np.swapaxes(Q, 1, 2) + 0.1 * np.eye(2)
    C = rng.uniform(-50, 50, (n, 2))
    A = rng.standard_normal((n, 2))
    tau = np.sqrt(np.einsum("bi,bij,bj->b", A, P, A))
    ac = np.einsum("bi,bi->b", A, C)
    al = rng.uniform(-1.2, 0.8, n)
    lo = ac + tau * al
    hi = ac + tau * (al + rng.uniform(0.1, 1.2, n))
    return C, P, A, lo, hi
