"""Compiled 2-D ray casting against map segments (numba).

For each pose the caster works edge by edge, not beam by beam (an angular sweep): an edge
``p0 → p1`` seen from the origin ``o`` spans the angular interval between ``∠(p0 − o)`` and
``∠(p1 − o)`` (less than π wide); only the beams inside that interval can hit it. For uniformly
spaced beams (every full or partial scan) those beams are found by index arithmetic; for
arbitrary beam angles (e.g. a noisy scan's perturbed bearings) by a sort and a binary search.
Edges beyond ``max_range`` are culled by their distance, and, for map segments (oriented with
free space on the right), back-facing edges are culled too: from a point in free space the
first hit of a ray is always on an edge facing it. Each candidate (beam, edge) pair is then
solved exactly:

    o + r·d = p0 + t·e,   r = (q × e)/(d × e),   t = (q × d)/(d × e),   q = p0 − o,

and accepted when ``0 ≤ t ≤ 1`` (± :data:`~setfusion.tolerances.RAY_PARAM_TOL`) and
``0 < r ≤ max_range``. The cost per pose is O(K + Σ beams covered by the culled edges)
instead of O(K·B).
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numba
import numpy as np
from numba import njit

from .._numba import argsort_stable, kernel_array, run_chunks, search_left
from .._typing import ArrayLike, FloatArray, IntArray
from ..errors import ShapeError, ValidationError
from ..tolerances import BEAM_UNIFORM_TOL, RAY_ANGLE_PAD, RAY_MIN_RANGE, RAY_PARAM_TOL
from ..validation import check_shape

if TYPE_CHECKING:
    from .maps import WorldMap

__all__ = ["beam_table", "cast_rays", "cast_scan", "scan_one", "uniform_step"]

_TWO_PI = 2.0 * math.pi
_SERIAL_MAX_POSES = 4  # below this many poses the serial kernel avoids the thread launch


# --------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _edge_interval(qx, qy, ex, ey, one_sided, max_range):
    """Angular interval [lo, lo + w] of edge q → q + e seen from the origin, or w < 0 to skip."""
    cr = ex * qy - ey * qx  # e × q: > 0 when the origin is on the edge's right (free) side
    if cr == 0.0 or (one_sided and cr < 0.0):
        return 0.0, -1.0
    if max_range < math.inf:
        ee = ex * ex + ey * ey
        t = -(qx * ex + qy * ey) / ee  # closest point of the edge's line to the origin
        t = min(1.0, max(0.0, t))
        cx = qx + t * ex
        cy = qy + t * ey
        if cx * cx + cy * cy > max_range * max_range:
            return 0.0, -1.0
    a0 = math.atan2(qy, qx)  # ∠(p0 − o)
    a1 = math.atan2(qy + ey, qx + ex)  # ∠(p1 − o)
    if cr > 0.0:
        lo, hi = a1, a0  # origin on the right: p1 → p0 is counter-clockwise
    else:
        lo, hi = a0, a1
    w = hi - lo
    if w < 0.0:
        w += 2.0 * math.pi
    return lo, w


@njit(cache=True, inline="always")
def _hit(qx, qy, ex, ey, dx, dy, max_range, best):
    """Range r of the ray o + r·d on the edge p0 + t·e (q = p0 − o), or inf."""
    den = dx * ey - dy * ex  # d × e
    if den == 0.0:
        return math.inf
    r = (qx * ey - qy * ex) / den  # r = (q × e)/(d × e)
    if r <= RAY_MIN_RANGE or r > max_range or r >= best:
        return math.inf
    t = (qx * dy - qy * dx) / den  # t = (q × d)/(d × e)
    if t < -RAY_PARAM_TOL or t > 1.0 + RAY_PARAM_TOL:
        return math.inf
    return r


@njit(cache=True)
def _scan_uniform(p0, e, ox, oy, a0, cosb, sinb, step, one_sided, max_range, out_r, out_s):
    """One pose, beams at a0 + i·step (i < B), (B−1)·step < 2π; fills out_r, out_s."""
    nb = cosb.shape[0]
    for i in range(nb):
        out_r[i] = math.inf
        out_s[i] = -1
    c0 = math.cos(a0)
    s0 = math.sin(a0)
    inv = 1.0 / step
    for k in range(p0.shape[0]):
        qx = p0[k, 0] - ox
        qy = p0[k, 1] - oy
        ex = e[k, 0]
        ey = e[k, 1]
        lo, w = _edge_interval(qx, qy, ex, ey, one_sided, max_range)
        if w < 0.0:
            continue
        u = (lo - a0 - RAY_ANGLE_PAD) % _TWO_PI  # start, relative to beam 0, in [0, 2π)
        v = u + w + 2.0 * RAY_ANGLE_PAD
        for part in range(2):
            if part == 0:
                j0 = math.ceil(u * inv)
                j1 = math.floor(v * inv)
            else:
                if v < _TWO_PI:
                    break
                j0 = 0
                j1 = math.floor((v - _TWO_PI) * inv)
            if j1 > nb - 1:
                j1 = nb - 1
            for j in range(j0, j1 + 1):
                dx = c0 * cosb[j] - s0 * sinb[j]  # cos(a0 + j·step)
                dy = s0 * cosb[j] + c0 * sinb[j]  # sin(a0 + j·step)
                r = _hit(qx, qy, ex, ey, dx, dy, max_range, out_r[j])
                if r < math.inf:
                    out_r[j] = r
                    out_s[j] = k


@njit(cache=True)
def _scan_general(p0, e, ox, oy, angles, one_sided, max_range, out_r, out_s):
    """One pose, arbitrary beam angles (B,); fills out_r, out_s.

    The edge loop's head repeats :func:`_scan_uniform`'s on purpose: the per-edge geometry is
    already one function (:func:`_edge_interval`, :func:`_hit`); what differs is how the beams
    inside the edge's angular interval are found (an index range for uniform beams, a search
    in the sorted angles here), and keeping each loop whole lets numba compile it tight.
    """
    nb = angles.shape[0]
    ref = angles[0]
    rel = np.empty(nb)
    dxs = np.empty(nb)
    dys = np.empty(nb)
    for i in range(nb):
        out_r[i] = math.inf
        out_s[i] = -1
        rel[i] = (angles[i] - ref) % _TWO_PI
        dxs[i] = math.cos(angles[i])
        dys[i] = math.sin(angles[i])
    order = argsort_stable(rel)  # any sorting order: each beam's result is its own
    srel = np.empty(nb)
    for i in range(nb):
        srel[i] = rel[order[i]]
    for k in range(p0.shape[0]):
        qx = p0[k, 0] - ox
        qy = p0[k, 1] - oy
        ex = e[k, 0]
        ey = e[k, 1]
        lo, w = _edge_interval(qx, qy, ex, ey, one_sided, max_range)
        if w < 0.0:
            continue
        u = (lo - ref - RAY_ANGLE_PAD) % _TWO_PI
        v = u + w + 2.0 * RAY_ANGLE_PAD
        for part in range(2):
            if part == 0:
                a, b = u, v
            else:
                if v < _TWO_PI:
                    break
                a, b = -1.0, v - _TWO_PI
            m = search_left(srel, a)  # first beam with srel ≥ a
            while m < nb and srel[m] <= b:
                j = order[m]
                r = _hit(qx, qy, ex, ey, dxs[j], dys[j], max_range, out_r[j])
                if r < math.inf:
                    out_r[j] = r
                    out_s[j] = k
                m += 1


@njit(cache=True, nogil=True)
def _batch_uniform(i0, i1, p0, e, origins, a0, cosb, sinb, step, one_sided, max_range, out_r,
                   out_s):
    """Poses i0 ≤ p < i1 (uniform beams); :func:`setfusion._numba.run_chunks` splits them."""
    for p in range(i0, i1):
        _scan_uniform(p0, e, origins[p, 0], origins[p, 1], a0[p], cosb, sinb, step,
                      one_sided, max_range, out_r[p], out_s[p])


@njit(cache=True, nogil=True)
def _batch_general(i0, i1, p0, e, origins, angles, one_sided, max_range, out_r, out_s):
    """Poses i0 ≤ p < i1 (arbitrary beams); :func:`setfusion._numba.run_chunks` splits them."""
    for p in range(i0, i1):
        _scan_general(p0, e, origins[p, 0], origins[p, 1], angles[p], one_sided, max_range,
                      out_r[p], out_s[p])


# --------------------------------------------------------------------------- helpers
def uniform_step(angles: ArrayLike) -> float | None:
    """Return δ if ``angles[..., i] = angles[..., 0] + i·δ`` (δ > 0, span < 2π), else None.

    The same δ must hold for every row of a 2-D array. The fast path of the ray caster needs
    such beams; tolerance :data:`~setfusion.tolerances.BEAM_UNIFORM_TOL`.
    """
    a = np.asarray(angles, dtype=np.float64)
    b = a.shape[-1]
    if a.size == 0:
        return None
    if b == 1:
        return _TWO_PI
    a2 = a.reshape(-1, b)
    step = float(a2[0, -1] - a2[0, 0]) / (b - 1)
    if not step > 0.0 or (b - 1) * step >= _TWO_PI:
        return None
    expected = a2[:, :1] + step * np.arange(b)
    tol = BEAM_UNIFORM_TOL * max(1.0, float(np.max(np.abs(a2[:, 0]))))
    if float(np.max(np.abs(a2 - expected))) > tol:
        return None
    return step


@functools.lru_cache(maxsize=64)
def _beam_table(key: bytes) -> tuple[float | None, FloatArray, FloatArray, FloatArray]:
    """(δ or None, β, cos(jδ), sin(jδ)) for the relative beam angles β given as raw bytes."""
    beta = np.frombuffer(key, dtype=np.float64)
    step = uniform_step(beta)
    j = np.arange(beta.shape[0]) * (step if step is not None else 0.0)
    cosb, sinb = np.cos(j), np.sin(j)
    for arr in (cosb, sinb):
        arr.setflags(write=False)
    return step, beta, cosb, sinb


def _check_parallel(parallel: bool | None) -> bool | None:
    if parallel is None or isinstance(parallel, (bool, np.bool_)):
        return None if parallel is None else bool(parallel)
    raise ValidationError(f"parallel: expected True, False or None, found {parallel!r}")


def _check_max_range(max_range: float) -> float:
    try:
        r = float(max_range)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"max_range: expected a number > 0, found {max_range!r}") from exc
    if math.isnan(r) or r <= 0.0:
        raise ValidationError(f"max_range: expected a number > 0 (inf allowed), found {r}")
    return r


def _outputs(P, B, out):
    if out is None:
        return np.empty((P, B)), np.empty((P, B), dtype=np.int64)
    try:
        out_r, out_s = out
    except (TypeError, ValueError) as exc:
        raise ValidationError("out: expected a pair (ranges, segment) of arrays") from exc
    for name, arr, dt in (("out[0]", out_r, np.float64), ("out[1]", out_s, np.int64)):
        if (
            not isinstance(arr, np.ndarray) or arr.shape != (P, B) or arr.dtype != dt
            or not arr.flags.c_contiguous or not arr.flags.writeable
        ):
            found = (arr.shape, arr.dtype) if isinstance(arr, np.ndarray) else type(arr)
            raise ValidationError(
                f"{name}: expected a writeable C-contiguous {np.dtype(dt).name} array of "
                f"shape ({P}, {B}), found {found}"
            )
    return out_r, out_s


def _serial(P: int, parallel: bool | None) -> bool:
    """Whether to run the serial kernel: forced by ``parallel``, else automatic."""
    if parallel is None:
        return P <= _SERIAL_MAX_POSES or numba.get_num_threads() == 1
    return not parallel


def _run_uniform(p0, e, origins, a0, step, cosb, sinb, max_range, one_sided, out=None,
                 parallel=None):
    P, B = origins.shape[0], cosb.shape[0]
    out_r, out_s = _outputs(P, B, out)
    if P == 0:
        return out_r, out_s
    if p0.shape[0] == 0:
        out_r.fill(math.inf)
        out_s.fill(-1)
        return out_r, out_s
    run_chunks(_batch_uniform, P, p0, e, origins, kernel_array(a0), cosb, sinb, step, one_sided,
               max_range, out_r, out_s, parallel=not _serial(P, parallel))
    return out_r, out_s


def _run_general(p0, e, origins, angles, max_range, one_sided, out=None, parallel=None):
    P, B = angles.shape
    out_r, out_s = _outputs(P, B, out)
    if P == 0 or B == 0:
        return out_r, out_s
    if p0.shape[0] == 0:
        out_r.fill(math.inf)
        out_s.fill(-1)
        return out_r, out_s
    run_chunks(_batch_general, P, p0, e, origins, angles, one_sided, max_range, out_r, out_s,
               parallel=not _serial(P, parallel))
    return out_r, out_s


def cast_rays(
    p0: ArrayLike,
    p1: ArrayLike,
    origins: ArrayLike,
    angles: ArrayLike,
    max_range: float,
    *,
    one_sided: bool = False,
    parallel: bool | None = None,
) -> tuple[FloatArray, IntArray]:
    """Range to the first segment hit by each beam.

    Parameters
    ----------
    p0, p1 : array_like, shape (K, 2)
        Segment end points.
    origins : array_like, shape (P, 2)
        Beam origins (one per pose).
    angles : array_like, shape (P, B)
        World-frame beam angles (radians).
    max_range : float
        Beams hit nothing farther than this (> 0; ``inf`` allowed).
    one_sided : bool
        Segments are oriented with free space on their right (as :class:`SegmentSet`) and
        the origins are in free space: edges facing away from an origin are skipped (they
        can never be the first hit). Default ``False``: every segment counts from both sides.
    parallel : bool or None
        ``None`` (default): the automatic choice (the serial kernel for few poses or one numba
        thread, else the parallel one); ``False``: force the serial kernel (on the calling
        thread only, e.g. for the estimator's small hypothesis batches); ``True``: force the
        parallel kernel. The results are identical either way.

    Returns
    -------
    ranges : ndarray, shape (P, B)
        Range of the first hit, ``inf`` if none within ``max_range``.
    segment : ndarray of int64, shape (P, B)
        Index of the segment hit, ``-1`` if none. At a vertex shared by two segments either
        index may be reported (the range is the same).

    Notes
    -----
    A segment whose supporting line passes through the origin is skipped (a beam can only
    graze it, and the segments sharing its end points report that vertex). Compiled with
    numba (``cache=True``; poses split over numba's thread count by
    :func:`setfusion._numba.run_chunks`); see the module docstring for the
    angular-sweep algorithm. Paper section 4.1, step 2 (predicting a sensed vector from the
    map).
    """
    a = check_shape(p0, (None, 2), "p0")
    b = check_shape(p1, (a.shape[0], 2), "p1")
    o = np.ascontiguousarray(check_shape(origins, (None, 2), "origins"))
    ang = np.ascontiguousarray(check_shape(angles, (o.shape[0], None), "angles"))
    r = _check_max_range(max_range)
    par = _check_parallel(parallel)
    e = np.ascontiguousarray(b - a)
    if (np.hypot(e[:, 0], e[:, 1]) == 0).any():
        raise ValidationError("p0, p1: expected segments of positive length, found a zero one")
    a = np.ascontiguousarray(a)
    step = uniform_step(ang)
    if step is not None:
        j = np.arange(ang.shape[1]) * step
        starts = np.ascontiguousarray(ang[:, 0])
        return _run_uniform(a, e, o, starts, step, np.cos(j), np.sin(j), r, bool(one_sided),
                            parallel=par)
    return _run_general(a, e, o, ang, r, bool(one_sided), parallel=par)


def cast_scan(
    world: WorldMap,
    poses: ArrayLike,
    beam_angles: ArrayLike,
    max_range: float,
    *,
    out: tuple[FloatArray, IntArray] | None = None,
    parallel: bool | None = None,
) -> tuple[FloatArray, IntArray]:
    """Scan the map's visible segments from poses ``(x, y, θ)``.

    Parameters
    ----------
    world : WorldMap
        The map (its :attr:`~WorldMap.segments`, one-sided: poses must be in free space).
    poses : array_like, shape (P, 3) or (3,)
        Sensor poses.
    beam_angles : array_like, shape (B,)
        Beam angles relative to the heading θ.
    max_range : float
        Maximum range (> 0).
    out : (ndarray, ndarray), optional
        Preallocated ``(ranges (P, B) float64, segment (P, B) int64)`` to fill (batches only;
        reusing buffers spares the page faults of fresh large allocations).
    parallel : bool or None
        Kernel choice, as in :func:`cast_rays` (``None``: automatic; ``False``: serial;
        ``True``: parallel). A single pose ``(3,)`` is always cast on the calling thread.

    Returns
    -------
    ranges : ndarray, shape (P, B) (or (B,) for a single pose)
        ``inf`` where no return.
    segment : ndarray of int64, same shape
        Index into ``world.segments``, ``-1`` where no return.
    """
    q = np.asarray(poses, dtype=np.float64)
    beta = np.ascontiguousarray(beam_angles, dtype=np.float64)
    if beta.ndim != 1 or beta.shape[0] == 0:
        raise ShapeError(f"beam_angles: expected shape (B,) with B >= 1, found {beta.shape}")
    r = _check_max_range(max_range)
    par = _check_parallel(parallel)
    if q.shape == (3,) and out is None:
        if not (math.isfinite(q[0]) and math.isfinite(q[1]) and math.isfinite(q[2])):
            raise ValidationError(f"poses: expected finite values, found {q.tolist()}")
        return scan_one(world, q, beta, _beam_table(beta.tobytes()), r)
    if q.ndim != 2 or q.shape[1] != 3:
        raise ShapeError(f"poses: expected shape (3,) or (P, 3), found {np.shape(poses)}")
    if not np.isfinite(q).all():
        raise ValidationError(f"poses: expected finite values, found {q[~np.isfinite(q)]}")
    seg = world.segments
    e = seg.edge_vectors
    origins = np.ascontiguousarray(q[:, :2])
    step, _, cosb, sinb = _beam_table(beta.tobytes())
    if step is not None:
        a0 = q[:, 2] + beta[0]
        return _run_uniform(seg.p0, e, origins, a0, step, cosb, sinb, r, True, out,
                            parallel=par)
    if not np.isfinite(beta).all():
        raise ValidationError("beam_angles: expected finite values, found NaN or inf")
    ang = np.ascontiguousarray(q[:, 2:3] + beta[None, :])
    return _run_general(seg.p0, e, origins, ang, r, True, out, parallel=par)


def beam_table(beam_angles: ArrayLike) -> tuple[float | None, FloatArray, FloatArray, FloatArray]:
    """Precompute what the caster needs about relative beam angles β (B,).

    Returns ``(δ or None, β, cos(jδ), sin(jδ))``; δ is the uniform spacing (see
    :func:`uniform_step`). Pass it to :func:`scan_one` to skip the look-up on a hot path.
    """
    beta = np.ascontiguousarray(beam_angles, dtype=np.float64)
    if beta.ndim != 1 or beta.shape[0] == 0:
        raise ShapeError(f"beam_angles: expected shape (B,) with B >= 1, found {beta.shape}")
    return _beam_table(beta.tobytes())


def scan_one(
    world: WorldMap,
    pose: FloatArray,
    beta: FloatArray,
    table: tuple[float | None, FloatArray, FloatArray, FloatArray],
    max_range: float,
) -> tuple[FloatArray, IntArray]:
    """One scan from a validated finite pose (3,): the lean path of :func:`cast_scan`.

    ``table`` is :func:`beam_table` of ``beta``; ``max_range`` must be > 0. No validation.
    """
    seg = world.segments
    nb = beta.shape[0]
    out_r = np.empty(nb)
    out_s = np.empty(nb, dtype=np.int64)
    if len(seg) == 0:
        out_r.fill(math.inf)
        out_s.fill(-1)
        return out_r, out_s
    step, _, cosb, sinb = table
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    if step is not None:
        _scan_uniform(seg.p0, seg.edge_vectors, x, y, th + float(beta[0]), cosb, sinb, step,
                      True, max_range, out_r, out_s)
    else:
        if not np.isfinite(beta).all():
            raise ValidationError("beam_angles: expected finite values, found NaN or inf")
        _scan_general(seg.p0, seg.edge_vectors, x, y, th + beta, True, max_range, out_r, out_s)
    return out_r, out_s
