"""Outward rounding of the n-D closed form: the size of the padding.

Run:  python benchmarks/bench_rounding_nd.py        (a few seconds, plus about 10 s to compile
the n-D kernel on a first run)

On seeded random 3-D and 4-D cuts of the kinds the tests use (condition numbers 1..1e8, centres
1..1e6 smallest semi-axes out, strip widths 1e-6..1 of the ellipsoid's, random normals), prints
the distribution of the kernel's ``pad`` (``FusionResult.rounding_pad``) — the relative growth
of the result's thinnest semi-axis by the outward rounding — in total and for the derived bound
alone (``pad_rtol = 0``, no representability floor), by strip width (the table of
``docs/rounding.md``, "Size of the n-D padding").
"""

from __future__ import annotations

import numpy as np

from setfusion.fusion import batch as kernels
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


def cut(C: np.ndarray, P: np.ndarray, A: np.ndarray, L: np.ndarray, H: np.ndarray,
        pad_rtol: float) -> kernels.SequenceOut:
    """One n-D cut per row, with the padding's size reported."""
    B, n = C.shape
    out = kernels.new_sequence(B, 1, n)
    kernels.sequence_rows(0, B, C, P, A.reshape(B, 1, n), L.reshape(B, 1), H.reshape(B, 1),
                          np.ones((B, 1), np.bool_), kernels.CutTols(CUT_TOL, pad_rtol),
                          kernels.NDRule(kernels.OMEGA_MIN_VOLUME, True, True), out)
    return out


def q(x: np.ndarray) -> str:
    """Median / 90 % / max of ``x``, formatted."""
    return "  ".join(f"{np.quantile(x, p):9.2e}" for p in (0.5, 0.9, 1.0))


def main() -> None:
    """Print the padding's size."""
    rng = np.random.default_rng(SEED)
    print("padding: growth of the thinnest semi-axis (median / 90 % / max)")
    for n in (3, 4):
        C, P, A, L, H, w = cases(n, ROWS, rng)
        full = cut(C, P, A, L, H, SHAPE_PAD_RTOL)
        bare = cut(C, P, A, L, H, 0.0)  # derived bound only
        red = (full.status == kernels.STATUS_REDUCED) & (bare.status == kernels.STATUS_REDUCED)
        print(f"n = {n}: {int(red.sum())} reduced rows of {ROWS}")
        for lo_w, hi_w in ((1e-2, 1.0), (1e-4, 1e-2), (1e-6, 1e-4)):
            sel = red & (w >= lo_w) & (w < hi_w)
            print(f"  width [{lo_w:.0e}, {hi_w:.0e}): total {q(full.pad[sel])}   "
                  f"derived {q(bare.pad[sel])}")


if __name__ == "__main__":
    main()
