"""Closed-form minimum-volume ellipsoid of an ellipsoid ∩ strip (the parallel cut), one or many.

The exact minimum-volume ellipsoid containing ``E(c, P) ∩ {lo ≤ aᵀx ≤ hi}`` in dimension
n ≥ 2 is the "parallel cut" of the ellipsoid method ([BGT81], [Tod82] in ``docs/theory.md``,
"References").
It is the paper's relation (6) with M = 1, solved by the Appendix, relations (8)-(12), once the
Appendix is corrected and clipped (see ``setfusion.fusion.deller`` for the paper's own form).

This module holds the public, validated entry points: :func:`parallel_cut` (one strip),
:func:`sequential_cuts` (several strips, one after the other, each re-clipped against the
current ellipsoid), and the batched :func:`parallel_cut_batch` / :func:`sequential_cuts_batch`
over many ellipsoids at once. The arithmetic lives in :mod:`setfusion.fusion.batch` (a compiled
2-D kernel and a compiled n-D one), shared by all four so that they agree row by row.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from .._numba import kernel_array, run_chunks
from .._typing import ArrayLike, FloatArray
from ..errors import ShapeError, ValidationError
from ..sets import Ellipsoid, Strip, check_compatible
from ..tolerances import CUT_TOL, PD_RTOL, SHAPE_PAD_RTOL, SYMMETRY_RTOL, THIN_STRIP_SWITCH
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

# The default tolerances of a single 2-D cut, as the kernel's last two arguments, and the
# constructors of its REDUCED result, bound once (a single cut's hot path).
_DEFAULT_TOLS = (CUT_TOL, SHAPE_PAD_RTOL)
_planar_ellipsoid = Ellipsoid.from_trusted_planar
_REDUCED = FusionStatus.REDUCED
_ONE_REDUCED = (FusionStatus.REDUCED,)  # the constraint_status of a one-strip REDUCED result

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

    def ellipsoid(self, i: int) -> Ellipsoid | None:
        """Row ``i`` as an :class:`Ellipsoid` (``None`` for TANGENT and EMPTY rows)."""
        if int(self.status[i]) >= STATUS_TANGENT:
            return None
        return Ellipsoid(self.centers[i], self.shapes[i])

    def counts(self) -> dict[FusionStatus, int]:
        """How many rows have each status."""
        bins = np.bincount(self.status.astype(np.int64), minlength=len(_STATUS_BY_CODE))
        return {s: int(bins[k]) for k, s in enumerate(_STATUS_BY_CODE)}


# --------------------------------------------------------------------------------- helpers
def _frozen_result(status: np.ndarray, centers: FloatArray, shapes: FloatArray) -> BatchCutResult:
    for arr in (status, centers, shapes):
        arr.setflags(write=False)
    return BatchCutResult(status=status, centers=centers, shapes=shapes)


def _float_tols(cut_tol: float, thin_switch: float, pad_rtol: float) -> tuple[float, float, float]:
    return (check_positive(cut_tol, "cut_tol", strict=False),
            check_positive(thin_switch, "thin_switch", strict=False),
            check_positive(pad_rtol, "pad_rtol", strict=False))


def _empty_message(alpha_lo: float, alpha_hi: float) -> str:
    return f"strip misses the ellipsoid (alpha- = {alpha_lo:.6g}, alpha+ = {alpha_hi:.6g})"


# ------------------------------------------------------------------------------- one strip
def parallel_cut(
    ellipsoid: Ellipsoid,
    strip: Strip,
    *,
    cut_tol: float = CUT_TOL,
    thin_switch: float = THIN_STRIP_SWITCH,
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
    thin_switch : float
        Use the thin-strip (rank-split) arrangement of ``P⁺`` when ``1 − σ`` is below it,
        see :data:`~setfusion.tolerances.THIN_STRIP_SWITCH` and :mod:`setfusion.fusion.batch`.
    pad_rtol : float
        Padding of the fused shape, see :data:`~setfusion.tolerances.SHAPE_PAD_RTOL`.

    Returns
    -------
    FusionResult
        ``REDUCED`` with the new ellipsoid, ``UNCHANGED`` with the prior, ``TANGENT`` with the
        single common point, or ``EMPTY``.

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
    The 2-D case runs a compiled scalar kernel (:func:`setfusion.fusion.batch.cut2`, the
    same code as :func:`parallel_cut_batch`); other dimensions use the compiled n-D kernel.
    """
    t0 = perf_counter()
    if type(ellipsoid) is not Ellipsoid or type(strip) is not Strip:  # a subclass, or neither
        check_instance(ellipsoid, Ellipsoid, "ellipsoid", article=False)
        check_instance(strip, Strip, "strip", article=False)
    sc = strip.coefficients  # (a₁, …, aₙ, lo, hi): n + 2 floats, read once per strip
    if len(sc) == 4:  # a 2-D strip
        ec = ellipsoid.coefficients  # (c₁, …, cₙ, upper P): n + n(n+1)/2 floats, 5 iff n = 2
        if len(ec) != 5:
            check_compatible(ellipsoid, strip)  # raises: the dimensions differ
        tols = _DEFAULT_TOLS
        if cut_tol is not CUT_TOL or thin_switch is not THIN_STRIP_SWITCH or \
                pad_rtol is not SHAPE_PAD_RTOL:  # validate only what the caller overrides
            ct, _, pr = _float_tols(cut_tol, thin_switch, pad_rtol)  # thin_switch: unused in 2-D
            tols = (ct, pr)
        # the inputs are validated set objects: their floats (c, P upper; a, lo, hi) and the
        # tolerances go straight into one compiled call
        code, x0, x1, q00, q01, q11, f0, f1, f2 = _k.cut2_direct(*(ec + sc + tols))  # one tuple
        if code == STATUS_REDUCED:  # (f0, f1, f2) the Cholesky factor of the shape
            # trusted: the kernel's shape is symmetric positive definite by construction (the
            # exact P⁺ is, and its padding exceeds the rounding error; the eigenvalue ratio is
            # >= ~SHAPE_PAD_RTOL/2 > PD_RTOL), the factor its Cholesky factor, so re-running
            # check_spd (an eigen-decomposition) would only cost time
            return FusionResult(_REDUCED, _planar_ellipsoid(x0, x1, q00, q01, q11, f0, f1, f2),
                                "closed_form", perf_counter() - t0, None, None, _ONE_REDUCED)
        # otherwise (f1, f2) = (alpha_lo, alpha_hi)
        if code == STATUS_UNCHANGED:
            return FusionResult(status=FusionStatus.UNCHANGED, ellipsoid=ellipsoid,
                                method="closed_form", solve_time=perf_counter() - t0,
                                constraint_status=(FusionStatus.UNCHANGED,),
                                message="strip does not reduce the minimum-volume ellipsoid")
        if code == STATUS_TANGENT:  # (x0, x1) the point, f0 the radius of a ball around it
            return FusionResult(status=FusionStatus.TANGENT, ellipsoid=None,
                                method="closed_form", solve_time=perf_counter() - t0,
                                point=np.array((x0, x1)),
                                constraint_status=(FusionStatus.TANGENT,),
                                message=f"tangent at alpha = {'+1' if f1 > 0 else '-1'}",
                                radius=f0)
        return FusionResult(status=FusionStatus.EMPTY, ellipsoid=None, method="closed_form",
                            solve_time=perf_counter() - t0,
                            constraint_status=(FusionStatus.EMPTY,),
                            message=_empty_message(f1, f2))
    if len(ellipsoid.center) != len(strip.normal):
        check_compatible(ellipsoid, strip)  # raises: the dimensions differ
    ct, _, pr = _float_tols(cut_tol, thin_switch, pad_rtol)
    return single_cut_nd(ellipsoid, strip, "closed_form", ct, pr, t0=t0)


def single_cut_nd(
    ellipsoid: Ellipsoid,
    strip: Strip,
    method: str,
    cut_tol: float,
    pad_rtol: float,
    *,
    clip: bool = True,
    rule: int = _k.OMEGA_MIN_VOLUME,
    t0: float | None = None,
) -> FusionResult:
    """One outward-rounded cut by the n-D kernel (:func:`setfusion.fusion.batch.cut_nd_full`).

    Parameters
    ----------
    ellipsoid, strip : Ellipsoid, Strip
        Validated prior and strip of the same dimension.
    method : str
        The result's ``method``.
    cut_tol, pad_rtol : float
        Validated tolerances (see :func:`parallel_cut`).
    clip, rule
        As in :func:`~setfusion.fusion.batch.cut_nd_full` (the Deller form passes
        :data:`~setfusion.fusion.batch.OMEGA_DELLER`).
    t0 : float, optional
        Start time of the caller (``time.perf_counter()``).

    Returns
    -------
    FusionResult
        REDUCED (with ``rounding_pad``), UNCHANGED (the prior), TANGENT (``point`` and a
        ``radius`` whose ball contains the intersection) or EMPTY (certain).

    Notes
    -----
    ``docs/rounding.md``, "The n-D parallel cut": the result contains the exact intersection
    of the given doubles.
    """
    start = time.perf_counter() if t0 is None else t0
    r = _k.cut_nd_full(ellipsoid.center[None], ellipsoid.shape[None], strip.normal[None],
                       np.array([strip.lo]), np.array([strip.hi]), cut_tol, pad_rtol,
                       clip=clip, rule=rule)
    status = _STATUS_BY_CODE[int(r.status[0])]
    al, ah = float(r.alpha_lo[0]), float(r.alpha_hi[0])
    E: Ellipsoid | None = None
    point = None
    radius = None
    pad = None
    message = ""
    if status is FusionStatus.REDUCED:
        E = Ellipsoid(r.centers[0], r.shapes[0])
        pad = float(r.pad[0])
    elif status is FusionStatus.UNCHANGED:
        E = ellipsoid
        message = "strip does not reduce the minimum-volume ellipsoid"
    elif status is FusionStatus.TANGENT:
        point = r.points[0].copy()
        radius = float(r.radius[0])
        message = f"tangent at alpha = {'+1' if al > 0 else '-1'}"
    else:
        message = _empty_message(al, ah)
    return FusionResult(status=status, ellipsoid=E, method=method,
                        solve_time=time.perf_counter() - start, point=point,
                        constraint_status=(status,), message=message, radius=radius,
                        rounding_pad=pad)


# --------------------------------------------------------------------------- several strips
def sequential_cuts(
    ellipsoid: Ellipsoid,
    strips: Sequence[Strip],
    *,
    cut_tol: float = CUT_TOL,
    thin_switch: float = THIN_STRIP_SWITCH,
    pad_rtol: float = SHAPE_PAD_RTOL,
) -> FusionResult:
    """Parallel cuts applied strip after strip, each re-clipped against the current ellipsoid.

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior set, dimension n ≥ 1.
    strips : sequence of Strip
        Constraints, applied in order.
    cut_tol, thin_switch, pad_rtol : float
        As in :func:`parallel_cut`.

    Returns
    -------
    FusionResult
        Method ``"sequential"``. ``constraint_status[i]`` is what strip ``i`` did to the set
        current at its turn: REDUCED / UNCHANGED / TANGENT / EMPTY. Once a strip empties the
        set, every later strip is EMPTY too (the current set is empty). When a strip leaves a
        single tangent point, every later strip is checked against that point (UNCHANGED if
        it contains it, within ``cut_tol`` in units of the last ellipsoid's half-width along
        its normal, else EMPTY); the result is then TANGENT with the point, or EMPTY.
        ``message`` names the strip (0-based) that emptied the set or left the point.

    Notes
    -----
    Each step is :func:`parallel_cut` (section 4.2, relation (6) with M = 1, the Appendix
    corrected), so the result contains ``E ∩ strips`` but depends on the order and is in
    general larger than the joint minimum-volume ellipsoid (``docs/theory.md``).
    Sequential cuts can miss an emptiness that no single strip shows against the current
    ellipsoid; an EMPTY status, however, always means the intersection is empty.
    """
    t0 = time.perf_counter()
    strips = tuple(strips)
    n = ellipsoid.n
    for i, s in enumerate(strips):
        if not isinstance(s, Strip):
            raise ValidationError(f"strips[{i}]: expected a Strip, found {type(s).__name__}")
        check_compatible(ellipsoid, s, f"strips[{i}]")
    ct, _, pr = _float_tols(cut_tol, thin_switch, pad_rtol)  # thin_switch: validated, unused
    statuses: list[FusionStatus] = []
    state = STATUS_UNCHANGED  # worst outcome so far
    message = ""
    point: FloatArray | None = None
    tangent_strip = -1
    radius = 0.0
    c = ellipsoid.center.copy()
    P = ellipsoid.shape.copy()
    chol2: tuple[float, float, float] | None = None
    n_reduced = 0
    pad_nd = 0.0  # n-D: the largest rounding pad of a step
    for i, s in enumerate(strips):
        if state == STATUS_EMPTY:
            statuses.append(FusionStatus.EMPTY)
            continue
        if state == STATUS_TANGENT and point is not None:
            if n == 2:
                misses = _k.tangent_ball_misses(float(point[0]), float(point[1]), radius,
                                                float(s.normal[0]), float(s.normal[1]),
                                                s.lo, s.hi)
            else:  # the ball (point, radius) holds the region: empty only if certain
                misses = _k.tangent_ball_misses_nd(point, radius, s.normal, s.lo, s.hi)
            if misses:
                statuses.append(FusionStatus.EMPTY)
                state = STATUS_EMPTY
                message = f"strip {i} excludes the region left by strip {tangent_strip}"
            else:
                statuses.append(FusionStatus.UNCHANGED)
            continue
        if n == 2:
            r = _k.cut2(float(c[0]), float(c[1]), float(P[0, 0]), float(P[0, 1]),
                        float(P[1, 1]), float(s.normal[0]), float(s.normal[1]), s.lo, s.hi,
                        ct, pr)
            code, al, ah = r[0], r[7], r[8]  # (alpha_lo, alpha_hi) unless REDUCED
            if code == STATUS_REDUCED:
                c = np.array((r[1], r[2]))
                P = np.array(((r[3], r[4]), (r[4], r[5])))
                chol2 = (r[6], r[7], r[8])
            elif code == STATUS_TANGENT:
                point = np.array((r[1], r[2]))
                radius = float(r[6])
        else:
            rn = _k.cut_nd_full(c[None], P[None], s.normal[None], np.array([s.lo]),
                                np.array([s.hi]), ct, pr)
            code, al, ah = int(rn.status[0]), float(rn.alpha_lo[0]), float(rn.alpha_hi[0])
            if code == STATUS_REDUCED:
                c, P = rn.centers[0], rn.shapes[0]
                pad_nd = max(pad_nd, float(rn.pad[0]))
            elif code == STATUS_TANGENT:
                point = rn.points[0]
                radius = float(rn.radius[0])
        statuses.append(_STATUS_BY_CODE[code])
        if code == STATUS_REDUCED:
            n_reduced += 1
            state = STATUS_REDUCED
        elif code == STATUS_TANGENT:
            state = STATUS_TANGENT
            tangent_strip = i
            message = f"strip {i} leaves a single (tangent) point"
        elif code == STATUS_EMPTY:
            state = STATUS_EMPTY
            message = f"strip {i} makes the set empty: {_empty_message(al, ah)}"
    E: Ellipsoid | None = None
    if state == STATUS_REDUCED:
        message = f"{n_reduced} of {len(strips)} strips reduced the set"
        if n == 2 and chol2 is not None:
            E = Ellipsoid.from_trusted_planar(float(c[0]), float(c[1]), float(P[0, 0]),
                                              float(P[0, 1]), float(P[1, 1]), *chol2)
        else:
            E = Ellipsoid(c, P)
    elif state == STATUS_UNCHANGED:
        E = ellipsoid
        message = "no strip reduces the minimum-volume ellipsoid"
    status = _STATUS_BY_CODE[state]
    return FusionResult(
        status=status,
        ellipsoid=E,
        method="sequential",
        solve_time=time.perf_counter() - t0,
        point=point if status is FusionStatus.TANGENT else None,
        constraint_status=tuple(statuses),
        message=message,
        radius=radius if status is FusionStatus.TANGENT else None,
        rounding_pad=pad_nd if status is FusionStatus.REDUCED and n != 2 else None,
    )


# ----------------------------------------------------------------------------------- batches
def _batch_array(value: ArrayLike, shape: tuple[int | None, ...], name: str) -> FloatArray:
    arr = as_float_array(value, name)
    ok = arr.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, arr.shape,
                                                                            strict=False))
    if not ok:
        expected = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"{name}: expected shape {expected}, found {arr.shape}")
    return kernel_array(arr)  # C-contiguous and writeable: one compiled signature per kernel


def _out_arrays(out: object, B: int, n: int, inputs: tuple[np.ndarray, ...]
                ) -> tuple[np.ndarray, FloatArray, FloatArray]:
    """Check the ``out`` argument of a batched cut; return its three arrays."""
    if not isinstance(out, tuple | list) or len(out) != 3:
        raise ValidationError("out: expected a tuple (status, centers, shapes), found "
                              f"{type(out).__name__}"
                              + (f" of length {len(out)}" if isinstance(out, tuple | list) else ""))
    specs = (("out[0] (status)", np.int8, (B,)), ("out[1] (centers)", np.float64, (B, n)),
             ("out[2] (shapes)", np.float64, (B, n, n)))
    for arr, (name, dtype, shape) in zip(out, specs, strict=True):
        if not isinstance(arr, np.ndarray):
            raise ValidationError(f"{name}: expected a numpy array, found {type(arr).__name__}")
        if arr.dtype != dtype:
            raise ValidationError(f"{name}: expected dtype {np.dtype(dtype)}, found {arr.dtype}")
        if arr.shape != shape:
            raise ShapeError(f"{name}: expected shape {shape}, found {arr.shape}")
        if not (arr.flags.c_contiguous and arr.flags.writeable):
            raise ValidationError(f"{name}: expected a C-contiguous writeable array, found "
                                  f"c_contiguous={arr.flags.c_contiguous}, "
                                  f"writeable={arr.flags.writeable}")
    for k, arr in enumerate(out):
        for j in range(k):
            if np.may_share_memory(arr, out[j]):
                raise ValidationError(f"{specs[k][0]}: expected memory of its own, found it "
                                      f"shared with {specs[j][0]}")
        for name, x in zip(("centers", "shapes", "normals", "lo", "hi"), inputs, strict=True):
            if np.may_share_memory(arr, x):  # the rows are read again to name a bad one
                raise ValidationError(f"{specs[k][0]}: expected memory apart from the inputs, "
                                      f"found it shared with {name}")
    return out[0], out[1], out[2]


def _raise_prior_error(row: int, code: int, centers: FloatArray, shapes: FloatArray) -> None:
    if code == _k.CODE_NONFINITE:
        raise ValidationError(
            f"centers[{row}]: expected finite values, found {centers[row].tolist()}")
    if code == _k.CODE_NONFINITE_SHAPE:
        raise ValidationError(
            f"shapes[{row}]: expected finite values, found {shapes[row].tolist()}")
    if code == _k.CODE_ASYMMETRIC:
        raise ValidationError(
            f"shapes[{row}]: expected a symmetric matrix (relative asymmetry <= "
            f"{SYMMETRY_RTOL:g}), found {shapes[row].tolist()}")
    eig = np.linalg.eigvalsh(0.5 * (shapes[row] + shapes[row].T))
    raise ValidationError(
        f"shapes[{row}]: expected a positive-definite matrix (eigenvalue ratio > {PD_RTOL:g}), "
        f"found eigenvalues {np.array2string(eig, precision=4)}")


def _raise_strip_error(idx: str, code: int, normal: FloatArray, lo: float, hi: float) -> None:
    if code == _k.CODE_NONFINITE:
        raise ValidationError(f"normals{idx}: expected finite values, found {normal.tolist()}")
    if code == _k.CODE_ZERO_NORMAL:
        raise ValidationError(f"normals{idx}: expected a nonzero vector, found {normal.tolist()}")
    if code == _k.CODE_LO_NAN_OR_PINF:
        raise ValidationError(f"lo{idx}: expected a number < +inf (not NaN), found {lo}")
    if code == _k.CODE_HI_NAN_OR_MINF:
        raise ValidationError(f"hi{idx}: expected a number > -inf (not NaN), found {hi}")
    if code == _k.CODE_BOTH_INF:
        raise ValidationError(
            f"lo{idx}, hi{idx}: expected at least one finite bound, found lo={lo}, hi={hi}")
    raise ValidationError(
        f"lo{idx}, hi{idx}: expected lo < hi (a strip of positive width), found lo={lo}, hi={hi}")


def _validate_rows(centers: FloatArray, shapes: FloatArray, normals: FloatArray,
                   lo: FloatArray, hi: FloatArray, active: np.ndarray, parallel: bool,
                   single_strip: bool) -> None:
    """Validate every prior and active strip; raise naming the first bad row.

    ``normals`` (B, M, n), ``lo``/``hi``/``active`` (B, M). In 2-D a flagging pass runs first
    (on numba's threads when ``parallel`` and there are many rows), and the serial locating
    pass only when a row is flagged.
    """
    B, n = centers.shape
    if n == 2:
        bad = np.zeros(B, dtype=np.bool_)
        run_chunks(_k.flag_invalid_rows2, B, centers, shapes, normals, lo, hi, active,
                   SYMMETRY_RTOL, PD_RTOL, bad, parallel=parallel and B >= _PARALLEL_MIN_ROWS)
        if not bad.any():
            return
    if n == 2:
        row, code = _k.check_priors2(centers, shapes, SYMMETRY_RTOL, PD_RTOL)
    else:
        row, code = _k.check_priors_nd(centers, shapes, SYMMETRY_RTOL, PD_RTOL)
    if row >= 0:
        _raise_prior_error(int(row), int(code), centers, shapes)
    row, col, code = _k.check_strips(normals, lo, hi, active)
    if row >= 0:
        idx = f"[{row}]" if single_strip else f"[{row}, {col}]"
        _raise_strip_error(idx, int(code), normals[row, col], float(lo[row, col]),
                           float(hi[row, col]))


def parallel_cut_batch(
    centers: ArrayLike,
    shapes: ArrayLike,
    normals: ArrayLike,
    lo: ArrayLike,
    hi: ArrayLike,
    *,
    cut_tol: float = CUT_TOL,
    thin_switch: float = THIN_STRIP_SWITCH,
    pad_rtol: float = SHAPE_PAD_RTOL,
    parallel: bool = True,
    out: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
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
    cut_tol, thin_switch, pad_rtol : float
        As in :func:`parallel_cut`.
    parallel : bool
        Use numba threads (2-D, B ≥ 2048); the thread count is numba's
        (``numba.set_num_threads``).
    out : tuple of ndarray, optional
        ``(status, centers, shapes)`` to write the result into instead of new arrays (a loop of
        batches of one size then allocates nothing): int8 of shape (B,), float64 of shapes
        (B, n) and (B, n, n), C-contiguous, writeable, sharing no memory with each other or with
        the inputs. The result holds these arrays, still writeable; if an error is raised,
        their contents are unspecified.

    Returns
    -------
    BatchCutResult
        Status codes, centres and shapes; row ``i`` equals ``parallel_cut`` of row ``i``. Its
        arrays are read-only, unless they are ``out``'s.

    Raises
    ------
    ShapeError
        Arrays of inconsistent shapes, or an ``out`` array of the wrong shape.
    ValidationError
        A non-finite, non-symmetric or non-positive-definite prior, a zero or non-finite
        normal, or bad bounds; the message names the array and the row. An ``out`` that is
        not three arrays of the types above, or that overlaps an input or itself.

    Notes
    -----
    Section 4.2, relation (6) with M = 1 (the Appendix corrected and clipped). n = 2 runs a
    numba kernel (:func:`setfusion.fusion.batch.batch2_rows`); other n the compiled n-D
    one (:func:`setfusion.fusion.batch.cut_nd`, serial). Validation (every row) is compiled: in
    2-D it is part of the kernel's own pass over the inputs (one read of the data), and a
    second pass only locates a bad row for the error.
    """
    C = _batch_array(centers, (None, None), "centers")
    B, n = C.shape
    if n == 0:
        raise ShapeError("centers: expected shape (B, n) with n >= 1, found (B, 0)")
    P = _batch_array(shapes, (B, n, n), "shapes")
    A = _batch_array(normals, (B, n), "normals")
    L = _batch_array(lo, (B,), "lo")
    H = _batch_array(hi, (B,), "hi")
    ct, ts, pr = _float_tols(cut_tol, thin_switch, pad_rtol)
    if out is not None:
        status, out_c, out_p = _out_arrays(out, B, n, (C, P, A, L, H))
    if n == 2:
        if out is None:
            status = np.empty(B, dtype=np.int8)
            out_c = np.empty((B, 2))
            out_p = np.empty((B, 2, 2))
        # the kernel validates every row in its one pass over the inputs (a bad row is marked
        # STATUS_INVALID); the locating pass below runs only then, to name it in the error
        run_chunks(_k.batch2_rows, B, C.reshape(-1), P.reshape(-1), A.reshape(-1), L, H,
                   _k.BatchTols(ct, pr, SYMMETRY_RTOL, PD_RTOL), status, out_c.reshape(-1),
                   out_p.reshape(-1), parallel=parallel and B >= _PARALLEL_MIN_ROWS)
        if B and status.max() == _k.STATUS_INVALID:
            _validate_rows(C, P, A[:, None, :], L[:, None], H[:, None], _k.all_active((B, 1)),
                           False, single_strip=True)
            raise AssertionError("unreachable: the locating pass raises")  # pragma: no cover
    else:
        _validate_rows(C, P, A[:, None, :], L[:, None], H[:, None], _k.all_active((B, 1)),
                       parallel, single_strip=True)
        st, cs, ps, _, _, _ = _k.cut_nd(C, P, A, L, H, ct, ts, pr)
        if out is None:
            status, out_c, out_p = st, cs, ps
        else:
            np.copyto(status, st)
            np.copyto(out_c, cs)
            np.copyto(out_p, ps)
    if out is not None:
        return BatchCutResult(status=status, centers=out_c, shapes=out_p)
    return _frozen_result(status, out_c, out_p)


def sequential_cuts_batch(
    centers: ArrayLike,
    shapes: ArrayLike,
    normals: ArrayLike,
    lo: ArrayLike,
    hi: ArrayLike,
    active: ArrayLike | None = None,
    *,
    cut_tol: float = CUT_TOL,
    thin_switch: float = THIN_STRIP_SWITCH,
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
    cut_tol, thin_switch, pad_rtol : float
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
        act = _k.all_active((B, M))
    else:
        act_in = np.asarray(active)
        if act_in.shape != (B, M):
            raise ShapeError(f"active: expected shape ({B}, {M}), found {act_in.shape}")
        if act_in.dtype != np.bool_:
            raise ValidationError(f"active: expected a boolean array, found dtype {act_in.dtype}")
        act = kernel_array(act_in, np.bool_)
    ct, ts, pr = _float_tols(cut_tol, thin_switch, pad_rtol)
    _validate_rows(C, P, A, L, H, act, parallel, single_strip=False)
    status = np.empty(B, dtype=np.int8)
    out_c = np.empty((B, 2))
    out_p = np.empty((B, 2, 2))
    run_chunks(_k.seq2_rows, B, C, P, A, L, H, act, ct, ts, pr, status, out_c, out_p,
               parallel=parallel and B >= _PARALLEL_MIN_ROWS)
    return _frozen_result(status, out_c, out_p)
