"""The 2-D batch loop of ``batch2_rows`` with the *unrounded* parallel cut: a benchmark baseline.

Used by ``bench_closed_form.py`` to show the intrinsic cost of the outward rounding: the same
vectorized loop over the same flattened rows, with the textbook arithmetic (plain products, no
double-double, no error bounds, no centre padding; only the ``pad_rtol·tr·I`` floor) in place of
``setfusion.fusion.batch._cut2_core``. Not sound (that is the point of the comparison); never
used by the toolkit. No validation, no rescaled rows (the benchmark's rows need none).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from setfusion._numba import interleaved_pipeline


@njit(inline="always", error_model="numpy")
def _plain_core(c0, c1, p00, p01, p11, a0, a1, lo, hi, cut_tol, pad_rtol):  # noqa: ANN001, ANN202
    pa0 = p00 * a0 + p01 * a1  # Pa
    pa1 = p01 * a0 + p11 * a1
    itau = 1.0 / math.sqrt(a0 * pa0 + a1 * pa1)  # 1/τ
    s = a0 * c0 + a1 * c1  # aᵀc
    al = -math.inf if lo == -math.inf else (lo - s) * itau  # α₋
    ah = math.inf if hi == math.inf else (hi - s) * itau  # α₊
    empty = (al > 1.0) | (ah < -1.0)
    tangent = (al >= 1.0 - cut_tol) | (ah <= -1.0 + cut_tol)
    u0 = pa0 * itau  # u = Pa/τ
    u1 = pa1 * itau
    alc = max(al, -1.0)
    ahc = min(ah, 1.0)
    m = 0.5 * (alc + ahc)
    p = alc * ahc
    eta = 1.0 + 2.0 * p
    w2 = (0.5 * (ahc - alc)) ** 2
    h = 0.5 * (1.0 + p) + 2.0 * m * m
    hme = 2.0 * w2 - 0.5 * (1.0 - p)
    sd = math.sqrt(hme * hme + eta * w2)
    hsd = h + sd
    neg = hme <= 0.0
    num = eta * w2 if neg else sd + hme
    den = (sd - hme) * hsd if neg else hsd
    oms = num / den  # 1 − σ
    ioms = den / num
    sig = 1.0 - oms
    k = oms * (0.25 * ((1.0 - ahc) + (1.0 - alc)) * ((1.0 + alc) + (1.0 + ahc))) \
        + oms * oms * m * m + sig * w2
    x0 = c0 + sig * m * u0
    x1 = c1 + sig * m * u1
    g = k * ioms * ((p00 * p11 - p01 * p01) * itau * itau)
    q00 = g * a1 * a1 + k * u0 * u0
    q01 = -g * a0 * a1 + k * u0 * u1
    q11 = g * a0 * a0 + k * u1 * u1
    beta = pad_rtol * (q00 + q11)
    q00 += beta
    q11 += beta
    fine = (oms > 0.0) & (q00 * q11 - q01 * q01 > 0.0) & (q11 < math.inf)
    status = 0 if fine else 1
    status = 1 if eta <= 0.0 else status
    status = 2 if tangent else status
    status = 3 if empty else status
    return status, x0, x1, q00, q01, q11


@njit(error_model="numpy", pipeline_class=interleaved_pipeline())  # compiled as batch2_rows
def plain_rows(i0, i1, cf, sf, nf, lo, hi, cut_tol, pad_rtol, status, ocf, opf):  # noqa: ANN001, ANN201
    """Rows ``i0 ≤ i < i1`` as ``batch2_rows`` lays them out, with the unrounded cut.

    The loads and stores repeat ``batch2_rows``'s on purpose (``duplicates`` pairs them): the
    baseline must be the same loop with only the arithmetic swapped, and a kernel passed in as a
    function argument would not be inlined and vectorized the same way.
    """
    one = np.uint64(1)
    two = np.uint64(2)
    three = np.uint64(3)
    four = np.uint64(4)
    for k in range(np.uint64(i0), np.uint64(i1)):
        i = np.uint64(k)
        c0 = cf[two * i]
        c1 = cf[two * i + one]
        p00 = sf[four * i]
        p01 = 0.5 * (sf[four * i + one] + sf[four * i + two])
        p11 = sf[four * i + three]
        r = _plain_core(c0, c1, p00, p01, p11, nf[two * i], nf[two * i + one], lo[i], hi[i],
                        cut_tol, pad_rtol)
        red = r[0] == 0
        status[i] = r[0]
        q01 = r[4] if red else p01
        ocf[two * i] = r[1] if red else c0
        ocf[two * i + one] = r[2] if red else c1
        opf[four * i] = r[3] if red else p00
        opf[four * i + one] = q01
        opf[four * i + two] = q01
        opf[four * i + three] = r[5] if red else p11
