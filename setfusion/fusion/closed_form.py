"""Closed-form minimum-volume ellipsoid of an ellipsoid ∩ strip (the parallel cut), one or many.

The exact minimum-volume ellipsoid containing ``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}`` in dimension
n ≥ 2 is the "parallel cut" of the ellipsoid method ([BGT81], [Tod82] in ``docs/theory.md``,
"References").
It is the paper's relation (6) with M = 1, solved by the Appendix, relations (8)-(12), once the
Appendix is corrected and clipped (see ``setfusion.fusion.deller`` for the paper's own form).

This module holds the public, validated entry points: :func:`parallel_cut` (one strip),
:func:`sequential_cuts` (several strips, one after the other, each re-clipped against the
current ellipsoid), and the batched :func:`parallel_cut_batch` / :func:`sequential_cuts_batch`
over many ellipsoids at once. All of them (and the Deller form) run one compiled state machine,
:func:`setfusion.fusion.batch.sequence_rows`, through :func:`cut_sequence` or :func:`_run_rows`,
so that they agree row by row.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._numba import kernel_array, run_chunks
from .._typing import ArrayLike, BoolArray, FloatArray
from ..errors import ShapeError, ValidationError
from ..sets import Ellipsoid, Strip, check_compatible
from ..tolerances import CUT_TOL, PD_RTOL, SHAPE_PAD_RTOL, SYMMETRY_RTOL
from ..validation import as_float_array, check_instance, check_positive
from . import batch as _k
from .batch import STATUS_EMPTY, STATUS_REDUCED, STATUS_TANGENT, STATUS_UNCHANGED
from .result import FusionResult, FusionStatus

__all__ = [
    "STATUS_EMPTY",
    "STATUS_REDUCED",
    "STATUS_TANGENT",
    "STATUS_UNCHANGED",
    "BatchCutResult",
    "cut_sequence",
    "cut_tols",
    "parallel_cut",
    "parallel_cut_batch",
    "sequential_cuts",
    "sequential_cuts_batch",
    "status_from_code",
]

_STATUS_BY_CODE: tuple[FusionStatus, ...] = (
    FusionStatus.REDUCED,
    FusionStatus.UNCHANGED,
    FusionStatus.TANGENT,
    FusionStatus.EMPTY,
)

# Below this many rows the batched functions run single-threaded (thread start-up would
# dominate); a performance heuristic, not a numerical parameter.
_PARALLEL_MIN_ROWS = 2048


def status_from_code(code: int) -> FusionStatus:
    """Map a batch status code (0 REDUCED, 1 UNCHANGED, 2 TANGENT, 3 EMPTY) to FusionStatus."""
    c = int(code)
    if not 0 <= c < len(_STATUS_BY_CODE):
        raise ValidationError(f"code: expected one of 0, 1, 2, 3, found {code!r}")
    return _STATUS_BY_CODE[c]


@dataclass(frozen=True, eq=False)
class BatchCutResult:
    """Result of a batched cut over B ellipsoids.

    Attributes
    ----------
    status : ndarray, shape (B,), int8
        Per row: :data:`STATUS_REDUCED` (0), :data:`STATUS_UNCHANGED` (1),
        :data:`STATUS_TANGENT` (2) or :data:`STATUS_EMPTY` (3).
    centers : ndarray, shape (B, n)
        Fused centres; for TANGENT and EMPTY rows the prior's (the status tells).
    shapes : ndarray, shape (B, n, n)
        Fused shape matrices (symmetric); for TANGENT and EMPTY rows the prior's.
    """

    status: np.ndarray
    centers: FloatArray
    shapes: FloatArray

    def __len__(self) -> int:
        return int(self.status.shape[0])

    def fusion_status(self, i: int) -> FusionStatus:
        """Return the :class:`FusionStatus` of row ``i``."""
        return status_from_code(int(self.status[i]))


def cut_tols(cut_tol: float, pad_rtol: float) -> _k.CutTols:
    """The validated tolerances of a cut (each finite and ``>= 0``), as the kernels' record."""
    return _k.CutTols(check_positive(cut_tol, "cut_tol", strict=False),
                      check_positive(pad_rtol, "pad_rtol", strict=False))


def _empty_message(alpha_lo: float, alpha_hi: float) -> str:
    return f"strip misses the ellipsoid (alpha- = {alpha_lo:.6g}, alpha+ = {alpha_hi:.6g})"


def _run_rows(C: FloatArray, P: FloatArray, A: FloatArray, L: FloatArray, H: FloatArray,
              active: np.ndarray, tols: _k.CutTols, nd: _k.NDRule | None,
              parallel: bool) -> _k.SequenceOut:
    """:func:`setfusion.fusion.batch.sequence_rows` of every row (``A`` of shape (B, M, n))."""
    B, M, n = A.shape
    out = _k.new_sequence(B, M, n)
    run_chunks(_k.sequence_rows, B, C, P, A, L, H, active, tols, nd, out,
               parallel=parallel and B >= _PARALLEL_MIN_ROWS)
    return out


# ------------------------------------------------------------------------ one ellipsoid
def cut_sequence(
    ellipsoid: Ellipsoid,
    strips: Sequence[Strip],
    method: str,
    tols: _k.CutTols,
    *,
    rule: int = _k.OMEGA_MIN_VOLUME,
    clip: bool = True,
) -> FusionResult:
    """Cut ``ellipsoid`` by validated ``strips`` one after the other (the shared state machine).

    Parameters
    ----------
    ellipsoid, strips : Ellipsoid, sequence of Strip
        Validated prior and strips of the same dimension.
    method : str
        The result's ``method``.
    tols : CutTols
        Validated tolerances.
    rule, clip
        The S-procedure weight of each cut (:data:`~setfusion.fusion.batch.OMEGA_MIN_VOLUME`,
        or :data:`~setfusion.fusion.batch.OMEGA_DELLER` for the Deller form) and whether the
        strips are clipped (only the Deller form may not).

    Returns
    -------
    FusionResult
        ``constraint_status[i]`` is what strip ``i`` did to the set current at its turn; the
        status the worst of them (REDUCED if any strip reduced and none did worse); TANGENT
        with ``point`` and a ``radius`` whose ball holds the intersection; EMPTY only when
        certain. ``rounding_pad`` is reported by the n-D kernel (n ≠ 2, or the Deller form).

    Notes
    -----
    :func:`setfusion.fusion.batch.sequence_rows` on one row: 2-D minimum-volume cuts run
    :func:`~setfusion.fusion.batch.cut2`, everything else :func:`~setfusion.fusion.batch.cut_nd`
    (``docs/rounding.md``). The result contains the exact intersection of the given doubles.
    """
    t0 = time.perf_counter()
    n, M = ellipsoid.n, len(strips)
    nd = None if n == 2 and rule == _k.OMEGA_MIN_VOLUME else _k.NDRule(rule, clip, True)
    bounds = np.array([[s.lo for s in strips], [s.hi for s in strips]]).reshape(2, 1, M)
    out = _run_rows(np.array(ellipsoid.center).reshape(1, n),
                    np.array(ellipsoid.shape).reshape(1, n, n),
                    np.array([s.normal for s in strips]).reshape(1, M, n), bounds[0], bounds[1],
                    np.ones((1, M), np.bool_), tols, nd, parallel=False)
    codes = out.strip_status[0].tolist()
    state = int(out.status[0])
    statuses = tuple(_STATUS_BY_CODE[k] for k in codes)
    E: Ellipsoid | None = None
    point = radius = pad = None
    if state == STATUS_REDUCED:
        c, P = out.centers[0], out.shapes[0]
        if n == 2:  # P = LLᵀ, as LAPACK's dpotrf forms it (positive definite: the kernel's)
            l00 = math.sqrt(P[0, 0])
            l10 = P[0, 1] / l00
            L = np.array(((l00, 0.0), (l10, math.sqrt(P[1, 1] - l10 * l10))))
        else:
            L = np.linalg.cholesky(P)
        for arr in (c, P, L):
            arr.setflags(write=False)
        E = Ellipsoid.from_trusted(c, P, L)
        pad = None if nd is None else float(out.pad[0])
        message = f"{codes.count(STATUS_REDUCED)} of {M} strips reduced the set"
    elif state == STATUS_UNCHANGED:
        E = ellipsoid
        message = "no strip reduces the minimum-volume ellipsoid"
    elif state == STATUS_TANGENT:
        point, radius = out.points[0], float(out.radius[0])
        message = f"strip {codes.index(STATUS_TANGENT)} leaves a single (tangent) point"
    else:
        k = codes.index(STATUS_EMPTY)
        if STATUS_TANGENT in codes[:k]:
            message = f"strip {k} excludes the region left by strip {codes.index(STATUS_TANGENT)}"
        else:
            message = f"strip {k} makes the set empty: " + _empty_message(*out.alpha[0].tolist())
    return FusionResult(_STATUS_BY_CODE[state], E, method, time.perf_counter() - t0,
                        point=point, constraint_status=statuses, message=message,
                        radius=radius, rounding_pad=pad)


def parallel_cut(
    ellipsoid: Ellipsoid,
    strip: Strip,
    *,
    cut_tol: float = CUT_TOL,
    pad_rtol: float = SHAPE_PAD_RTOL,
) -> FusionResult:
    """Minimum-volume ellipsoid containing ``ellipsoid ∩ strip`` (closed form, exact).

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior set ``E(c, P)``, dimension n ≥ 1.
    strip : Strip
        Constraint ``{lo ≤ aᵀx ≤ hi}`` of the same dimension.
    cut_tol : float
        Slack on the normalized offsets, see :data:`~setfusion.tolerances.CUT_TOL`.
    pad_rtol : float
        Padding of the fused shape, see :data:`~setfusion.tolerances.SHAPE_PAD_RTOL`.

    Returns
    -------
    FusionResult
        ``REDUCED`` with the new ellipsoid, ``UNCHANGED`` with the prior, ``TANGENT`` with the
        single common point (and a ball around it that holds the intersection), or ``EMPTY``.

    Raises
    ------
    ValidationError
        ``ellipsoid`` is not an :class:`Ellipsoid` or ``strip`` not a :class:`Strip`, or a
        tolerance is negative or not finite.
    ShapeError
        The two differ in dimension.

    Notes
    -----
    With τ = √(aᵀPa), u = Pa/τ, α∓ = (lo|hi − aᵀc)/τ clipped to [−1, 1]:
    m = (α₋+α₊)/2, p = α₋α₊, η = 1 + n·p (η ≤ 0: unchanged),
    h = (1+p)/2 + n·m², √D = √(h² − (n+1)·η·m²), σ = η/(h+√D),
    δ = 1 − σ·m² + (√D − h + η)/(n − 1), c⁺ = c + σ·m·u, P⁺ = δ·(P − σ·u·uᵀ),
    then rounded outward: ``P⁺`` padded by a derived bound on its rounding error plus
    ``SHAPE_PAD_RTOL·tr(P⁺)·I``, and scaled for the centre's rounding, so that the result
    contains the exact intersection of the given doubles (``docs/rounding.md``, "The 2-D
    parallel cut" and "The n-D parallel cut"; n-D results report ``rounding_pad``).
    This equals the paper's Appendix (8)-(12) with the corrected K and with clipping
    (section 4.2, relation (6) with M = 1). For n = 1 the result is the interval intersection.
    """
    check_instance(ellipsoid, Ellipsoid, "ellipsoid", article=False)
    check_instance(strip, Strip, "strip", article=False)
    check_compatible(ellipsoid, strip)
    return cut_sequence(ellipsoid, [strip], "closed_form", cut_tols(cut_tol, pad_rtol))


def sequential_cuts(
    ellipsoid: Ellipsoid,
    strips: Sequence[Strip],
    *,
    cut_tol: float = CUT_TOL,
    pad_rtol: float = SHAPE_PAD_RTOL,
) -> FusionResult:
    """Parallel cuts applied strip after strip, each re-clipped against the current ellipsoid.

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior set, dimension n ≥ 1.
    strips : sequence of Strip
        Constraints, applied in order.
    cut_tol, pad_rtol : float
        As in :func:`parallel_cut`.

    Returns
    -------
    FusionResult
        Method ``"sequential"``. ``constraint_status[i]`` is what strip ``i`` did to the set
        current at its turn: REDUCED / UNCHANGED / TANGENT / EMPTY. Once a strip empties the
        set, every later strip is EMPTY too (the current set is empty). When a strip leaves a
        single tangent point, every later strip is checked against a ball around that point
        that holds the region (UNCHANGED unless it certainly misses the ball, then EMPTY); the
        result is then TANGENT with the point, or EMPTY. ``message`` names the strip (0-based)
        that emptied the set or left the point.

    Raises
    ------
    ValidationError
        An element of ``strips`` is not a :class:`Strip`, or a tolerance is bad.
    ShapeError
        A strip's dimension differs from the ellipsoid's.

    Notes
    -----
    Each step is :func:`parallel_cut` (section 4.2, relation (6) with M = 1, the Appendix
    corrected), so the result contains ``E ∩ strips`` but depends on the order and is in
    general larger than the joint minimum-volume ellipsoid (``docs/theory.md``).
    Sequential cuts can miss an emptiness that no single strip shows against the current
    ellipsoid; an EMPTY status, however, always means the intersection is empty.
    """
    check_instance(ellipsoid, Ellipsoid, "ellipsoid", article=False)
    strips = tuple(strips)
    for i, s in enumerate(strips):
        check_instance(s, Strip, f"strips[{i}]")
        check_compatible(ellipsoid, s, f"strips[{i}]")
    tols = cut_tols(cut_tol, pad_rtol)
    if not strips:
        return FusionResult(FusionStatus.UNCHANGED, ellipsoid, "sequential",
                            message="no strip reduces the minimum-volume ellipsoid")
    return cut_sequence(ellipsoid, strips, "sequential", tols)


# ----------------------------------------------------------------------------------- batches
def _batch_array(value: ArrayLike, shape: tuple[int | None, ...], name: str) -> FloatArray:
    arr = as_float_array(value, name)
    ok = arr.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, arr.shape,
                                                                            strict=False))
    if not ok:
        expected = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"{name}: expected shape {expected}, found {arr.shape}")
    return kernel_array(arr)  # C-contiguous and writeable: one compiled signature per kernel


def _validate_rows(centers: FloatArray, shapes: FloatArray, normals: FloatArray,
                   lo: FloatArray, hi: FloatArray, active: np.ndarray,
                   single_strip: bool) -> None:
    """Validate every prior and active strip; raise naming the first bad row.

    ``normals`` (B, M, n), ``lo``/``hi``/``active`` (B, M); inactive strips are not looked at.
    A prior must be finite, symmetric within ``SYMMETRY_RTOL`` relative to ``max(1, max|P|)``
    and have ``λ_min > PD_RTOL·λ_max`` (the rules of :func:`setfusion.validation.check_spd`,
    judged on each matrix divided by a power of two near its largest entry, so that priors of
    any magnitude are judged alike); a strip follows the rules of :class:`setfusion.sets.Strip`.
    """
    with np.errstate(invalid="ignore"):
        fin_c: BoolArray = np.asarray(np.isfinite(centers).all(axis=1))
        fin_p: BoolArray = np.asarray(np.isfinite(shapes).all(axis=(1, 2)))
        big = np.where(fin_p, np.abs(shapes).max(axis=(1, 2), initial=0.0), 1.0)
        asym: BoolArray = np.abs(shapes - np.swapaxes(shapes, 1, 2)).max(
            axis=(1, 2), initial=0.0) > SYMMETRY_RTOL * np.maximum(1.0, big)
        unit = np.ldexp(np.where(fin_p[:, None, None], shapes, 1.0),
                        -np.frexp(np.where(big > 0.0, big, 1.0))[1][:, None, None])
        eig = np.linalg.eigvalsh(0.5 * (unit + np.swapaxes(unit, 1, 2)))  # max entry in [½, 1)
        not_pd = (eig[:, 0] <= PD_RTOL * np.maximum(eig[:, -1], 0.0)) | (eig[:, -1] <= 0.0)
        bad_prior = np.flatnonzero(~fin_c | ~fin_p | asym | not_pd)
        ok = (lo < hi) & (np.isfinite(lo) | np.isfinite(hi))
        nonzero = np.zeros_like(ok)
        for k in range(normals.shape[2]):  # component by component: fast for a small n
            ok &= np.isfinite(normals[:, :, k])
            nonzero |= normals[:, :, k] != 0.0
        bad_strip = np.flatnonzero(active & ~(ok & nonzero))
    M = normals.shape[1]
    if bad_prior.size and (not bad_strip.size or bad_prior[0] <= bad_strip[0] // M):
        i = int(bad_prior[0])  # the first rule it breaks, in this order
        if not fin_c[i] or not fin_p[i]:
            name, arr = ("centers", centers) if not fin_c[i] else ("shapes", shapes)
            raise ValidationError(f"{name}[{i}]: expected finite values, found {arr[i].tolist()}")
        if asym[i]:
            raise ValidationError(f"shapes[{i}]: expected a symmetric matrix (relative asymmetry "
                                  f"<= {SYMMETRY_RTOL:g}), found {shapes[i].tolist()}")
        raise ValidationError(
            f"shapes[{i}]: expected a positive-definite matrix (eigenvalue ratio > "
            f"{PD_RTOL:g}), found eigenvalues "
            f"{np.array2string(np.linalg.eigvalsh(0.5 * (shapes[i] + shapes[i].T)), precision=4)}")
    if not bad_strip.size:
        return
    i, j = divmod(int(bad_strip[0]), M)
    idx = f"[{i}]" if single_strip else f"[{i}, {j}]"
    a, lo_i, hi_i = normals[i, j], float(lo[i, j]), float(hi[i, j])
    if not np.isfinite(a).all():  # the first rule it breaks, in this order
        raise ValidationError(f"normals{idx}: expected finite values, found {a.tolist()}")
    if not a.any():
        raise ValidationError(f"normals{idx}: expected a nonzero vector, found {a.tolist()}")
    if math.isnan(lo_i) or lo_i == math.inf:
        raise ValidationError(f"lo{idx}: expected a number < +inf (not NaN), found {lo_i}")
    if math.isnan(hi_i) or hi_i == -math.inf:
        raise ValidationError(f"hi{idx}: expected a number > -inf (not NaN), found {hi_i}")
    if math.isinf(lo_i) and math.isinf(hi_i):
        raise ValidationError(f"lo{idx}, hi{idx}: expected at least one finite bound, found "
                              f"lo={lo_i}, hi={hi_i}")
    raise ValidationError(f"lo{idx}, hi{idx}: expected lo < hi (a strip of positive width), "
                          f"found lo={lo_i}, hi={hi_i}")


def _frozen_result(out: _k.SequenceOut) -> BatchCutResult:
    for arr in (out.status, out.centers, out.shapes):
        arr.setflags(write=False)
    return BatchCutResult(status=out.status, centers=out.centers, shapes=out.shapes)


def parallel_cut_batch(
    centers: ArrayLike,
    shapes: ArrayLike,
    normals: ArrayLike,
    lo: ArrayLike,
    hi: ArrayLike,
    *,
    cut_tol: float = CUT_TOL,
    pad_rtol: float = SHAPE_PAD_RTOL,
    parallel: bool = True,
) -> BatchCutResult:
    """:func:`parallel_cut` of B ellipsoids, each with its own strip, in one call.

    Parameters
    ----------
    centers : array_like, shape (B, n)
        Prior centres.
    shapes : array_like, shape (B, n, n)
        Prior shape matrices (symmetric positive definite).
    normals : array_like, shape (B, n)
        Strip normals (nonzero).
    lo, hi : array_like, shape (B,)
        Strip bounds, ``lo < hi``; ``±inf`` for half-spaces.
    cut_tol, pad_rtol : float
        As in :func:`parallel_cut`.
    parallel : bool
        Use numba threads (B ≥ 2048); the thread count is numba's
        (``numba.set_num_threads``).

    Returns
    -------
    BatchCutResult
        Status codes, centres and shapes (read-only); row ``i`` equals ``parallel_cut`` of
        row ``i``.

    Raises
    ------
    ShapeError
        Arrays of inconsistent shapes.
    ValidationError
        A non-finite, non-symmetric or non-positive-definite prior, a zero or non-finite
        normal, or bad bounds; the message names the array and the row.

    Notes
    -----
    Section 4.2, relation (6) with M = 1 (the Appendix corrected and clipped): the kernel of
    :func:`sequential_cuts_batch` with one strip per row.
    """
    C = _batch_array(centers, (None, None), "centers")
    B, n = C.shape
    if n == 0:
        raise ShapeError("centers: expected shape (B, n) with n >= 1, found (B, 0)")
    P = _batch_array(shapes, (B, n, n), "shapes")
    A = _batch_array(normals, (B, n), "normals").reshape(B, 1, n)
    L = _batch_array(lo, (B,), "lo").reshape(B, 1)
    H = _batch_array(hi, (B,), "hi").reshape(B, 1)
    tols = cut_tols(cut_tol, pad_rtol)
    act = np.ones((B, 1), np.bool_)
    _validate_rows(C, P, A, L, H, act, single_strip=True)
    nd = None if n == 2 else _k.NDRule(_k.OMEGA_MIN_VOLUME, True, False)
    return _frozen_result(_run_rows(C, P, A, L, H, act, tols, nd, parallel))


def sequential_cuts_batch(
    centers: ArrayLike,
    shapes: ArrayLike,
    normals: ArrayLike,
    lo: ArrayLike,
    hi: ArrayLike,
    active: ArrayLike | None = None,
    *,
    cut_tol: float = CUT_TOL,
    pad_rtol: float = SHAPE_PAD_RTOL,
    parallel: bool = True,
) -> BatchCutResult:
    """:func:`sequential_cuts` of B planar ellipsoids, each with up to M strips, in one call.

    Parameters
    ----------
    centers : array_like, shape (B, 2)
        Prior centres.
    shapes : array_like, shape (B, 2, 2)
        Prior shape matrices.
    normals : array_like, shape (B, M, 2)
        Strip normals.
    lo, hi : array_like, shape (B, M)
        Strip bounds.
    active : array_like of bool, shape (B, M), optional
        Which strips each row applies (in order of ``j``); default all. Inactive entries are
        neither validated nor read (they may hold NaN).
    cut_tol, pad_rtol : float
        As in :func:`parallel_cut`.
    parallel : bool
        Use numba threads (B ≥ 2048).

    Returns
    -------
    BatchCutResult
        Per row the worst outcome: EMPTY if a strip emptied it (or excluded the tangent point),
        else TANGENT if a strip left a single point, else REDUCED if any strip reduced it,
        else UNCHANGED. EMPTY and TANGENT rows carry the prior's centre and shape.

    Raises
    ------
    ShapeError, ValidationError
        As :func:`parallel_cut_batch`; strip errors name ``normals[i, j]`` etc.

    Notes
    -----
    Row ``i`` equals ``sequential_cuts`` of its active strips (section 4.2;
    ``docs/theory.md``). Used by the SUF planner and the estimator's prediction path.
    """
    C = _batch_array(centers, (None, 2), "centers")
    B = C.shape[0]
    A = _batch_array(normals, (B, None, 2), "normals")
    M = A.shape[1]
    P = _batch_array(shapes, (B, 2, 2), "shapes")
    L = _batch_array(lo, (B, M), "lo")
    H = _batch_array(hi, (B, M), "hi")
    if active is None:
        act = np.ones((B, M), np.bool_)
    else:
        act_in = np.asarray(active)
        if act_in.shape != (B, M):
            raise ShapeError(f"active: expected shape ({B}, {M}), found {act_in.shape}")
        if act_in.dtype != np.bool_:
            raise ValidationError(f"active: expected a boolean array, found dtype {act_in.dtype}")
        act = kernel_array(act_in, np.bool_)
    tols = cut_tols(cut_tol, pad_rtol)
    _validate_rows(C, P, A, L, H, act, single_strip=False)
    return _frozen_result(_run_rows(C, P, A, L, H, act, tols, None, parallel))
