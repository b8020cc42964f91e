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

import math
from typing import TYPE_CHECKING

import numba
import numpy as np
from numba import njit, prange

from .._typing import ArrayLike, FloatArray, IntArray
from ..errors import ShapeError, ValidationError
from ..tolerances import BEAM_UNIFORM_TOL, RAY_ANGLE_PAD, RAY_MIN_RANGE, RAY_PARAM_TOL
from ..validation import check_shape

if TYPE_CHECKING:
    from .maps import WorldMap

__all__ = ["cast_rays", "cast_scan", "uniform_step"]

_TWO_PI = 2.0 * math.pi
_SERIAL_MAX_POSES = 4  # below this many poses the serial kernel avoids the thread launch


# --------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _edge_interval(qx, qy, ex, ey, one_sided, max_range):  # pragma: no cover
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
def _hit(qx, qy, ex, ey, dx, dy, max_range, best):  # pragma: no cover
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
def _scan_uniform(p0, e, ox, oy, a0, cosb, sinb, step, one_sided, max_range, out_r, out_s):  # pragma: no cover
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
def _scan_general(p0, e, ox, oy, angles, one_sided, max_range, out_r, out_s):  # pragma: no cover
    """One pose, arbitrary beam angles (B,); fills out_r, out_s."""
    nb = angles.shape[0]
    ref = angles[0]
    rel = np.empty(nb)
    for i in range(nb):
        out_r[i] = math.inf
        out_s[i] = -1
        rel[i] = (angles[i] - ref) % _TWO_PI
    order = np.argsort(rel)
    srel = rel[order]
    dxs = np.cos(angles)
    dys = np.sin(angles)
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
            m = np.searchsorted(srel, a)
            while m < nb and srel[m] <= b:
                j = order[m]
                r = _hit(qx, qy, ex, ey, dxs[j], dys[j], max_range, out_r[j])
                if r < math.inf:
                    out_r[j] = r
                    out_s[j] = k
                m += 1


@njit(cache=True, parallel=True)
def _batch_uniform_par(p0, e, origins, a0, cosb, sinb, step, one_sided, max_range, out_r, out_s):  # pragma: no cover
    for p in prange(origins.shape[0]):
        _scan_uniform(p0, e, origins[p, 0], origins[p, 1], a0[p], cosb, sinb, step,
                      one_sided, max_range, out_r[p], out_s[p])


@njit(cache=True)
def _batch_uniform_ser(p0, e, origins, a0, cosb, sinb, step, one_sided, max_range, out_r, out_s):  # pragma: no cover
    for p in range(origins.shape[0]):
        _scan_uniform(p0, e, origins[p, 0], origins[p, 1], a0[p], cosb, sinb, step,
                      one_sided, max_range, out_r[p], out_s[p])


@njit(cache=True, parallel=True)
def _batch_general_par(p0, e, origins, angles, one_sided, max_range, out_r, out_s):  # pragma: no cover
    for p in prange(origins.shape[0]):
        _scan_general(p0, e, origins[p, 0], origins[p, 1], angles[p], one_sided, max_range,
                      out_r[p], out_s[p])


@njit(cache=True)
def _batch_general_ser(p0, e, origins, angles, one_sided, max_range, out_r, out_s):  # pragma: no cover
    for p in range(origins.shape[0]):
        _scan_general(p0, e, origins[p, 0], origins[p, 1], angles[p], one_sided, max_range,
                      out_r[p], out_s[p])


# --------------------------------------------------------------------------- helpers
def uniform_step(angles: FloatArray) -> float | None:
    """The spacing δ if ``angles[i] = angles[0] + i·δ`` (δ > 0, span < 2π), else ``None``.

    The fast path of the ray caster needs such beams; tolerance
    :data:`~setfusion.tolerances.BEAM_UNIFORM_TOL`.
    """
    a = np.asarray(angles, dtype=np.float64)
    b = a.shape[-1]
    if b == 1:
        return _TWO_PI
    step = float(a.reshape(-1, b)[0, -1] - a.reshape(-1, b)[0, 0]) / (b - 1)
    if not step > 0.0 or (b - 1) * step >= _TWO_PI:
        return None
    expected = a[..., :1] + step * np.arange(b)
    tol = BEAM_UNIFORM_TOL * max(1.0, float(np.max(np.abs(a[..., 0]))))
    if float(np.max(np.abs(a - expected))) > tol:
        return None
    return step


def _check_max_range(max_range: float) -> float:
    try:
        r = float(max_range)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"max_range: expected a number > 0, found {max_range!r}") from exc
    if math.isnan(r) or r <= 0.0:
        raise ValidationError(f"max_range: expected a number > 0 (inf allowed), found {r}")
    return r


def _run(p0, e, origins, B, angles, step, a0, max_range, one_sided):
    P = origins.shape[0]
    out_r = np.empty((P, B))
    out_s = np.empty((P, B), dtype=np.int64)
    if P == 0 or B == 0:
        return out_r, out_s
    if p0.shape[0] == 0:
        out_r.fill(math.inf)
        out_s.fill(-1)
        return out_r, out_s
    serial = P <= _SERIAL_MAX_POSES or numba.get_num_threads() == 1
    if step is not None:
        starts, (cosb, sinb) = a0
        kern = _batch_uniform_ser if serial else _batch_uniform_par
        kern(p0, e, origins, starts, cosb, sinb, step, one_sided, max_range, out_r, out_s)
    else:
        kern = _batch_general_ser if serial else _batch_general_par
        kern(p0, e, origins, angles, one_sided, max_range, out_r, out_s)
    return out_r, out_s


def cast_rays(
    p0: ArrayLike,
    p1: ArrayLike,
    origins: ArrayLike,
    angles: ArrayLike,
    max_range: float,
    *,
    one_sided: bool = False,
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

    Returns
    -------
    ranges : ndarray, shape (P, B)
        Range of the first hit, ``inf`` if none within ``max_range``.
    segment : ndarray of int64, shape (P, B)
        Index of the segment hit, ``-1`` if none. At a vertex shared by two segments either
        index may be reported (the range is the same).

    Notes
    -----
    Compiled with numba (``parallel=True`` over poses, ``cache=True``); see the module
    docstring for the angular-sweep algorithm. Paper section 4.1, step 2 (predicting a sensed
    vector from the map).
    """
    a = check_shape(p0, (None, 2), "p0")
    b = check_shape(p1, (a.shape[0], 2), "p1")
    o = check_shape(origins, (None, 2), "origins")
    ang = check_shape(angles, (o.shape[0], None), "angles")
    r = _check_max_range(max_range)
    e = np.ascontiguousarray(b - a)
    if (np.hypot(e[:, 0], e[:, 1]) == 0).any():
        raise ValidationError("p0, p1: expected segments of positive length, found a zero one")
    step = uniform_step(ang) if ang.size else None
    a0 = None
    if step is not None:
        j = np.arange(ang.shape[1]) * step
        a0 = (np.ascontiguousarray(ang[:, 0]), (np.cos(j), np.sin(j)))
    return _run(np.ascontiguousarray(a), e, np.ascontiguousarray(o), ang.shape[1],
                np.ascontiguousarray(ang), step, a0, r, bool(one_sided))


def cast_scan(
    world: WorldMap, poses: ArrayLike, beam_angles: ArrayLike, max_range: float
) -> tuple[FloatArray, IntArray]:
    """Scans of the map's visible segments from poses ``(x, y, θ)``.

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

    Returns
    -------
    ranges : ndarray, shape (P, B) (or (B,) for a single pose)
        ``inf`` where no return.
    segment : ndarray of int64, same shape
        Index into ``world.segments``, ``-1`` where no return.
    """
    q = np.asarray(poses, dtype=np.float64)
    single = q.ndim == 1
    q = check_shape(q[None, :] if single else q, (None, 3), "poses")
    beta = check_shape(beam_angles, (None,), "beam_angles")
    if beta.shape[0] == 0:
        raise ShapeError("beam_angles: expected shape (B,) with B >= 1, found (0,)")
    r = _check_max_range(max_range)
    seg = world.segments
    e = seg.p1 - seg.p0
    origins = np.ascontiguousarray(q[:, :2])
    step = uniform_step(beta)
    if step is not None:
        j = np.arange(beta.shape[0]) * step
        a0 = (np.ascontiguousarray(q[:, 2] + beta[0]), (np.cos(j), np.sin(j)))
        out = _run(seg.p0, e, origins, beta.shape[0], None, step, a0, r, True)
    else:
        ang = np.ascontiguousarray(q[:, 2:3] + beta[None, :])
        out = _run(seg.p0, e, origins, beta.shape[0], ang, None, None, r, True)
    if single:
        return out[0][0], out[1][0]
    return out
