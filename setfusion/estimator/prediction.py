"""THE shared prediction path: the constraints and the uncertainty a scan would give at a pose.

The C-estimator's hypothesis matching and the SUF planner both predict scans with
:func:`setfusion.world.cast_scan`; this module turns an ideal (noise-free) predicted scan into
exactly the constraints the estimator would compute from it (:func:`predict_constraints`) and
fuses them with a prior (:func:`predict_uncertainty`), for many poses at once.

What "exactly" means: for a pose ``X`` and a prior ``PriorModel(R, w)`` (a disk of radius ``R``
around ``X[:2]`` and the arc ``θ ± w``), the result equals what
:meth:`setfusion.estimator.cestimator.CEstimator.estimate` (closed-form fusion) returns for the
consensus ``Consensus.around(X, R, w)`` and the ideal scan from ``X`` (tested to 1e-9):

* the same gate (points that another segment may have produced are dropped, see
  :mod:`setfusion.estimator.matching`) and the same gating passes (pass k > 1 gates with the
  closed-form consensus of pass k − 1; a pass that yields no constraint leaves the previous one);
* the same line-bound function applied to the ideal points with the sensor's declared bounds;
* the same orientation fusion (prior arc ∩ every line's interval, in segment order) and the same
  distance bounds (over each line's orientation bound narrowed by the fused orientation);
* the same location fusion: parallel strips intersected first
  (:func:`setfusion.fusion.merge.merge_parallel_strips_batch`, the estimator's
  :func:`~setfusion.fusion.merge.merge_parallel_strips` batched), then sequential closed-form
  cuts in segment order (:func:`setfusion.fusion.closed_form.sequential_cuts_batch`).

On ideal data the estimator's residual trimming, hypothesis choice (the consensus centre predicts
the scan exactly) and consistency tests do nothing, so they are not repeated here. With
``method="sdp"`` or ``"exact"`` the estimator's sets are smaller than predicted here.

θ-invariance (full-circle field of view). With ``fov = 2π`` and beams ``βᵢ = −π + iδ``
(``δ = 2π/B``), poses ``(x, y, θ)`` and ``(x, y, θ + kδ)`` cast the same world-frame rays, so
they see the same world points with the beam indices shifted by ``k``. Every quantity above is
invariant under that rotation: the strips are in world coordinates and their bounds use
``ρᵢ cos(φ − βᵢ)`` (invariant when φ and βᵢ shift together), the gate uses distances only, and
the orientation intervals move with θ (their half-widths, relative to θ, do not change).
Therefore the fused location set and the orientation half-width depend on θ only through its
*beam phase* ``(θ − θ₀) mod δ``. :func:`predict_uncertainty` accepts poses in any order, groups
them by ``(x, y, beam phase)`` (phases equal within :data:`BEAM_PHASE_TOL` of δ), casts once per
group and broadcasts; with a partial field of view every pose is its own group.
:func:`predict_uncertainty_grid` is the grid form (``xs × ys × thetas``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .._typing import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import ValidationError
from ..fusion.closed_form import STATUS_EMPTY, BatchCutResult, sequential_cuts_batch
from ..fusion.merge import merge_parallel_strips_batch
from ..tolerances import BEAM_PHASE_TOL
from ..validation import check_positive, check_shape
from ..world.laser import LaserSensor
from ..world.maps import WorldMap
from ..world.raycast import cast_scan
from .lines import LineBoundConfig, _narrow, _p_stage, _phi_stage, _wrap, point_error_bound
from .matching import facing_segments, gate_one

__all__ = [
    "LINE_ACTIVE",
    "LINE_NOT_SEEN",
    "LINE_ORIENTATION_REJECTED",
    "PredictedConstraints",
    "PredictedUncertainty",
    "PriorModel",
    "predict_constraints",
    "predict_uncertainty",
    "predict_uncertainty_grid",
]

LINE_ACTIVE: int = 0
"""Per-segment code: the segment gives a constraint. Codes 1-4 are the
:class:`setfusion.estimator.lines.LineStatus` failures (too few points, too short,
inconsistent, near the sensor)."""
LINE_NOT_SEEN: int = 5
"""Per-segment code: no accepted point on the segment."""
LINE_ORIENTATION_REJECTED: int = 6
"""Per-segment code: the line's orientation interval missed the fused orientation."""

_CHUNK = 2048  # poses cast at once (bounds the memory of the (chunk, B) scans)


@dataclass(frozen=True)
class PriorModel:
    """The prior the planner assumes at a pose: a disk and an arc centred on it.

    Parameters
    ----------
    location_radius : float
        Radius ``R`` (in, > 0) of the location disk around the pose.
    theta_halfwidth : float
        Half-width ``w`` (rad, ≥ 0) of the orientation arc around the pose's heading.
    """

    location_radius: float
    theta_halfwidth: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "location_radius",
                           check_positive(self.location_radius, "location_radius"))
        w = check_positive(self.theta_halfwidth, "theta_halfwidth", strict=False)
        object.__setattr__(self, "theta_halfwidth", min(w, math.pi))


@dataclass(frozen=True)
class PredictedConstraints:
    """Constraints predicted at P poses, one column per map segment (K = len(segments)).

    Attributes
    ----------
    normals : ndarray, shape (P, K, 2)
        Strip normals: the segments' outward unit normals ``n(αₘ)``.
    lo, hi : ndarray, shape (P, K)
        Strip bounds ``lo ≤ n(αₘ)ᵀt ≤ hi`` (NaN where inactive).
    theta_lo, theta_hi : ndarray, shape (P, K)
        The line's own orientation interval γ on the real line around the pose's θ
        (``theta_lo ≤ θ ≤ theta_hi``; NaN where no line).
    active : ndarray of bool, shape (P, K)
        Whether the segment gives a constraint.
    segment : ndarray of int, shape (P, K)
        Segment index of each column (``arange(K)`` broadcast).
    code : ndarray of int8, shape (P, K)
        :data:`LINE_ACTIVE`, a :class:`~setfusion.estimator.lines.LineStatus` failure code,
        :data:`LINE_NOT_SEEN` or :data:`LINE_ORIENTATION_REJECTED`.
    n_points : ndarray of int, shape (P, K)
        Accepted points per segment.
    fused_theta_lo, fused_theta_hi : ndarray, shape (P,)
        The fused orientation (prior arc ∩ the lines' intervals), on the real line around θ.
    """

    normals: FloatArray
    lo: FloatArray
    hi: FloatArray
    theta_lo: FloatArray
    theta_hi: FloatArray
    active: BoolArray
    segment: IntArray
    code: np.ndarray
    n_points: IntArray
    fused_theta_lo: FloatArray
    fused_theta_hi: FloatArray


@dataclass(frozen=True)
class PredictedUncertainty:
    """Predicted posterior uncertainty at P poses.

    Attributes
    ----------
    area : ndarray, shape (P,)
        Area of the fused location ellipse (in²); the prior's area when nothing reduces it.
    max_semi_axis, min_semi_axis : ndarray, shape (P,)
        Its largest and smallest semi-axes (in).
    theta_halfwidth : ndarray, shape (P,)
        Half-width of the fused orientation arc (rad).
    n_constraints : ndarray of int, shape (P,)
        Number of strips used.
    status : ndarray of int8, shape (P,)
        Location fusion status (``setfusion.fusion.closed_form`` batch codes: 0 reduced,
        1 unchanged, 2 tangent, 3 empty).
    """

    area: FloatArray
    max_semi_axis: FloatArray
    min_semi_axis: FloatArray
    theta_halfwidth: FloatArray
    n_constraints: IntArray
    status: np.ndarray


# ----------------------------------------------------------------------------- kernel
@njit(cache=True)
def _gate_pass(g, beta, ranges, segs, d, p0, p1, bb_lo, bb_hi, use_gate, cx, cy, th_c,
               q00, q01, q11, a_max, gate_chord, keep, counts):  # pragma: no cover - compiled
    """Accepted beams of row g for a consensus (centre (cx, cy), heading th_c, Q = P⁻¹)."""
    B = beta.shape[0]
    counts[:] = 0
    facing = np.ones(p0.shape[0], dtype=np.bool_)
    if use_gate:
        det = q00 * q11 - q01 * q01  # P = Q⁻¹
        facing = facing_segments(cx, cy, q11 / det, -q01 / det, q00 / det, p0, p1)
    for b in range(B):
        keep[b] = False
        m = segs[g, b]
        rho = ranges[g, b]
        if m < 0 or not math.isfinite(rho):
            continue
        if use_gate:
            a = th_c + beta[b]
            wx = cx + rho * math.cos(a)  # Wᵢ = ĉ + R(θ̂)qᵢ
            wy = cy + rho * math.sin(a)
            ri = d[b] + rho * gate_chord  # rᵢ = dᵢ + ρᵢ·2 sin(w/2)
            if gate_one(wx, wy, ri, m, q00, q01, q11, a_max + ri, facing, p0, p1, bb_lo,
                        bb_hi) != 0:
                continue
        keep[b] = True
        counts[m] += 1


@njit(cache=True)
def _lines_pass(g, th, beta, ranges, segs, d, keep, counts, alpha, r_m, min_points,
                pairs_per_end, max_pair_sine, robust, prior_w, out_lo, out_hi, out_tlo, out_thi,
                out_code, out_n):  # pragma: no cover - compiled
    """Lines, orientation fusion and strips of row g from its accepted beams.

    Returns the fused orientation ``(flo, fhi)`` relative to θ.
    """
    B = beta.shape[0]
    K = alpha.shape[0]
    start = np.zeros(K + 1, dtype=np.int64)
    for k in range(K):
        start[k + 1] = start[k] + counts[k]
    fill = start[:K].copy()
    order = np.empty(start[K], dtype=np.int64)
    for b in range(B):
        if keep[b]:
            m = segs[g, b]
            order[fill[m]] = b  # per segment, in beam order
            fill[m] += 1
    f_lo = np.full(K, np.nan)
    f_hi = np.full(K, np.nan)
    flo = -prior_w  # fused orientation, relative to θ
    fhi = prior_w
    for k in range(K):
        n = counts[k]
        out_n[g, k] = n
        out_lo[g, k] = np.nan
        out_hi[g, k] = np.nan
        out_tlo[g, k] = np.nan
        out_thi[g, k] = np.nan
        if n == 0:
            out_code[g, k] = 5
            continue
        if n < min_points:
            out_code[g, k] = 1
            continue
        x = np.empty(n)
        y = np.empty(n)
        dd = np.empty(n)
        for i in range(n):
            b = order[start[k] + i]
            x[i] = ranges[g, b] * math.cos(beta[b])  # qᵢ = ρᵢ u(βᵢ), robot frame
            y[i] = ranges[g, b] * math.sin(beta[b])
            dd[i] = d[b]
        _, _, lo_k, hi_k, st = _phi_stage(x, y, dd, n, pairs_per_end, max_pair_sine, robust)
        out_code[g, k] = st
        if st != 0:
            continue
        f_lo[k] = lo_k
        f_hi[k] = hi_k
        # γ = [αₘ − φ₊, αₘ − φ₋], relative to θ
        c = _wrap(alpha[k] - 0.5 * (lo_k + hi_k) - th)
        h = 0.5 * (hi_k - lo_k)
        out_tlo[g, k] = th + c - h
        out_thi[g, k] = th + c + h
        if c - h > fhi or c + h < flo:
            out_code[g, k] = 6  # misses the orientation fused before it
            continue
        flo = max(flo, c - h)
        fhi = min(fhi, c + h)
    for k in range(K):
        if out_code[g, k] != 0:
            continue
        n = counts[k]
        rr = np.empty(n)
        bt = np.empty(n)
        dd = np.empty(n)
        for i in range(n):
            b = order[start[k] + i]
            rr[i] = ranges[g, b]
            bt[i] = beta[b]
            dd[i] = d[b]
        # Φ′ = Φ ∩ (αₘ − Θ̂), Θ̂ = θ + [flo, fhi]
        p_lo = np.nan
        p_hi = np.nan
        lo_k, hi_k, st = _narrow(f_lo[k], f_hi[k], alpha[k] - th - fhi, alpha[k] - th - flo)
        if st == 0:
            p_lo, p_hi, st = _p_stage(rr, bt, dd, n, lo_k, hi_k, robust)
        out_code[g, k] = st
        if st != 0:
            continue
        out_lo[g, k] = r_m[k] - p_hi  # strip: rₘ − p₊ ≤ n(αₘ)ᵀt ≤ rₘ − p₋
        out_hi[g, k] = r_m[k] - p_lo
    return flo, fhi


@njit(cache=True)
def _pass_row(g, thetas, beta, ranges, segs, d2, p0, p1, bb_lo, bb_hi, alpha, r_m, min_points,
              pairs_per_end, max_pair_sine, robust, use_gate, gcx, gcy, gth, gq, ga, gchord,
              prior_w, out_lo, out_hi, out_tlo, out_thi, out_code, out_n, out_flo,
              out_fhi):  # pragma: no cover - compiled
    """One gating pass of row g: gate with the row's consensus, then lines and strips."""
    B = beta.shape[0]
    K = alpha.shape[0]
    keep = np.zeros(B, dtype=np.bool_)
    counts = np.zeros(K, dtype=np.int64)
    d = d2[g]
    _gate_pass(g, beta, ranges, segs, d, p0, p1, bb_lo, bb_hi, use_gate, gcx[g], gcy[g],
               gth[g], gq[g, 0], gq[g, 1], gq[g, 2], ga[g], gchord[g], keep, counts)
    th = thetas[g]
    flo, fhi = _lines_pass(g, th, beta, ranges, segs, d, keep, counts, alpha, r_m, min_points,
                           pairs_per_end, max_pair_sine, robust, prior_w, out_lo, out_hi,
                           out_tlo, out_thi, out_code, out_n)
    out_flo[g] = th + flo
    out_fhi[g] = th + fhi


@njit(cache=True, parallel=True)
def _pass_parallel(rows, thetas, beta, ranges, segs, d2, p0, p1, bb_lo, bb_hi, alpha, r_m,
                   min_points, pairs_per_end, max_pair_sine, robust, use_gate, gcx, gcy, gth,
                   gq, ga, gchord, prior_w, out_lo, out_hi, out_tlo, out_thi, out_code, out_n,
                   out_flo, out_fhi):  # pragma: no cover - compiled
    for i in prange(rows.shape[0]):
        _pass_row(rows[i], thetas, beta, ranges, segs, d2, p0, p1, bb_lo, bb_hi, alpha, r_m,
                  min_points, pairs_per_end, max_pair_sine, robust, use_gate, gcx, gcy, gth,
                  gq, ga, gchord, prior_w, out_lo, out_hi, out_tlo, out_thi, out_code, out_n,
                  out_flo, out_fhi)


@njit(cache=True)
def _pass_serial(rows, thetas, beta, ranges, segs, d2, p0, p1, bb_lo, bb_hi, alpha, r_m,
                 min_points, pairs_per_end, max_pair_sine, robust, use_gate, gcx, gcy, gth,
                 gq, ga, gchord, prior_w, out_lo, out_hi, out_tlo, out_thi, out_code, out_n,
                 out_flo, out_fhi):  # pragma: no cover - compiled
    for i in range(rows.shape[0]):
        _pass_row(rows[i], thetas, beta, ranges, segs, d2, p0, p1, bb_lo, bb_hi, alpha, r_m,
                  min_points, pairs_per_end, max_pair_sine, robust, use_gate, gcx, gcy, gth,
                  gq, ga, gchord, prior_w, out_lo, out_hi, out_tlo, out_thi, out_code, out_n,
                  out_flo, out_fhi)


# ----------------------------------------------------------------------------- helpers
def _check_inputs(world: WorldMap, sensor: LaserSensor) -> None:
    if not isinstance(world, WorldMap):
        raise ValidationError(f"world: expected a WorldMap, found {type(world).__name__}")
    if not isinstance(sensor, LaserSensor):
        raise ValidationError(f"sensor: expected a LaserSensor, found {type(sensor).__name__}")


def _compute(world: WorldMap, sensor: LaserSensor, poses: FloatArray, config: LineBoundConfig,
             prior: PriorModel | None) -> PredictedConstraints:
    """Cast and compute the constraints of each row of ``poses`` (no grouping)."""
    seg = world.segments
    K = len(seg)
    P = poses.shape[0]
    outs = _alloc(P, K)
    beta = np.ascontiguousarray(sensor.beam_angles, dtype=np.float64)
    p0 = np.ascontiguousarray(seg.p0)
    p1 = np.ascontiguousarray(seg.p1)
    geo = (p0, p1, np.minimum(p0, p1), np.maximum(p0, p1),
           np.ascontiguousarray(seg.normal_angle), np.ascontiguousarray(seg.distance))
    prior_w = math.pi if prior is None else prior.theta_halfwidth
    if K == 0:
        outs[4].fill(LINE_NOT_SEEN)
        outs[5].fill(0)
        outs[6][:] = poses[:, 2] - prior_w
        outs[7][:] = poses[:, 2] + prior_w
    for s in range(0, P if K else 0, _CHUNK):
        e = min(P, s + _CHUNK)
        q = np.ascontiguousarray(poses[s:e])
        ranges, segs = cast_scan(world, q, beta, sensor.max_range)
        _chunk(q, np.ascontiguousarray(ranges), np.ascontiguousarray(segs), beta, geo, sensor,
               config, prior, prior_w, [o[s:e] for o in outs])
    lo, hi, tlo, thi, code, n_pts, flo, fhi = outs
    normals = np.broadcast_to(seg.normal[None, :, :], (P, K, 2))
    return PredictedConstraints(
        normals=normals, lo=lo, hi=hi, theta_lo=tlo, theta_hi=thi,
        active=code == LINE_ACTIVE,
        segment=np.broadcast_to(np.arange(K, dtype=np.int64)[None, :], (P, K)),
        code=code, n_points=n_pts, fused_theta_lo=flo, fused_theta_hi=fhi,
    )


def _alloc(P: int, K: int) -> list[np.ndarray]:
    """Output arrays: lo, hi, theta_lo, theta_hi (P, K), code, n_points (P, K), flo, fhi (P,)."""
    return [np.empty((P, K)), np.empty((P, K)), np.empty((P, K)), np.empty((P, K)),
            np.empty((P, K), dtype=np.int8), np.empty((P, K), dtype=np.int64), np.empty(P),
            np.empty(P)]


def _chunk(q: FloatArray, ranges: FloatArray, segs: IntArray, beta: FloatArray,
           geo: tuple[FloatArray, ...], sensor: LaserSensor, config: LineBoundConfig,
           prior: PriorModel | None, prior_w: float, outs: list[np.ndarray]) -> None:
    """All gating passes of one chunk of poses (outputs written into ``outs``)."""
    import numba  # local: only to choose the serial kernel for one thread

    n = q.shape[0]
    fin = np.isfinite(ranges) & (segs >= 0)
    d2 = np.zeros(ranges.shape)
    d2[fin] = point_error_bound(ranges[fin], sensor.range_bound, sensor.bearing_bound)  # dᵢ
    p0, p1, bb_lo, bb_hi, alpha, r_m = geo
    cfg = (config.min_points, config.pairs_per_end, config.max_pair_sine, config.robust_points)
    kern = _pass_serial if numba.get_num_threads() == 1 or n <= 4 else _pass_parallel
    thetas = np.ascontiguousarray(q[:, 2])

    def run(rows: IntArray, use_gate: bool, gcx: FloatArray, gcy: FloatArray, gth: FloatArray,
            gq: FloatArray, ga: FloatArray, gchord: FloatArray, dst: list[np.ndarray]) -> None:
        kern(rows, thetas, beta, ranges, segs, d2, p0, p1, bb_lo, bb_hi, alpha, r_m, *cfg,
             use_gate, gcx, gcy, gth, gq, ga, gchord, prior_w, *dst)

    rows = np.arange(n, dtype=np.int64)
    if prior is None:
        z = np.zeros(n)
        run(rows, False, z, z, z, np.zeros((n, 3)), z, z, outs)
        return
    R, w = prior.location_radius, prior.theta_halfwidth
    gq = np.zeros((n, 3))
    gq[:, 0] = gq[:, 2] = 1.0 / (R * R)  # pass 1: Q = P⁻¹ = I/R²
    run(rows, True, np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1]), thetas, gq,
        np.full(n, R), np.full(n, 2.0 * math.sin(0.5 * w)), outs)
    lo, hi, _, _, code, _, flo, fhi = outs
    shapes = np.broadcast_to((R * R) * np.eye(2), (n, 2, 2))
    for _ in range(config.gate_passes - 1):
        act = code == LINE_ACTIVE
        has = act.any(axis=1)
        if not has.any():
            break
        # the consensus of the previous pass (as the estimator fuses it: parallel strips merged,
        # then closed form, in order)
        normals = np.broadcast_to(np.stack([np.cos(alpha), np.sin(alpha)], 1)[None],
                                  (n, alpha.shape[0], 2))
        res, empty = _sequential_merged(np.ascontiguousarray(q[:, :2]), shapes, normals, lo,
                                        hi, act)
        ok = has & ~empty & (res.status <= 1)  # reduced or unchanged
        rows2 = np.flatnonzero(ok).astype(np.int64)
        if rows2.size == 0:
            break
        S = res.shapes
        det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] ** 2
        gq2 = np.stack([S[:, 1, 1] / det, -S[:, 0, 1] / det, S[:, 0, 0] / det], 1)  # P⁻¹
        tr2 = 0.5 * (S[:, 0, 0] + S[:, 1, 1])
        a_max = np.sqrt(tr2 + np.sqrt(0.25 * (S[:, 0, 0] - S[:, 1, 1]) ** 2 + S[:, 0, 1] ** 2))
        hw = np.minimum(0.5 * (fhi - flo), math.pi)
        tmp = _alloc(n, alpha.shape[0])
        tmp[4][:] = LINE_NOT_SEEN
        run(rows2, True, np.ascontiguousarray(res.centers[:, 0]),
            np.ascontiguousarray(res.centers[:, 1]), 0.5 * (flo + fhi), gq2, a_max,
            2.0 * np.sin(0.5 * hw), tmp)
        take = ok & (tmp[4] == LINE_ACTIVE).any(axis=1)  # a pass giving nothing is not used
        for o, t in zip(outs, tmp, strict=True):
            o[take] = t[take]


def _sequential_merged(centers: FloatArray, shapes: FloatArray, normals: FloatArray,
                       lo: FloatArray, hi: FloatArray, active: BoolArray
                       ) -> tuple[BatchCutResult, BoolArray]:
    """The estimator's location fusion, batched: parallel strips merged, then sequential cuts.

    Returns the cuts and the rows where two parallel strips are disjoint (their cut result is
    the prior's, status UNCHANGED: the caller marks them EMPTY).
    """
    A = np.ascontiguousarray(normals)
    act = np.ascontiguousarray(active)
    mg = merge_parallel_strips_batch(centers, shapes, A, np.where(act, lo, 0.0),
                                     np.where(act, hi, 1.0), act)
    res = sequential_cuts_batch(centers, shapes, A, np.where(mg.active, mg.lo, 0.0),
                                np.where(mg.active, mg.hi, 1.0), mg.active)
    return res, mg.empty


def _as_poses(poses: ArrayLike) -> FloatArray:
    q = np.asarray(poses, dtype=np.float64)
    if q.ndim == 1:
        q = q[None, :]
    return check_shape(q, (None, 3), "poses")


def _groups(sensor: LaserSensor, poses: FloatArray) -> tuple[IntArray, IntArray]:
    """Representative row of each group and the group of every pose.

    Full circle: group by exact ``(x, y)`` and the beam phase of θ (within BEAM_PHASE_TOL·δ);
    partial field of view: one group per distinct pose.
    """
    P = poses.shape[0]
    if sensor.fov >= 2.0 * math.pi:
        step = sensor.beam_step
        ph = np.mod(poses[:, 2], step) / step  # beam phase in [0, 1)
        ph_key = np.round(ph / BEAM_PHASE_TOL).astype(np.int64)
        ph_key[ph_key >= round(1.0 / BEAM_PHASE_TOL)] = 0  # a phase of 1 is a phase of 0
        keys = np.empty((P, 3))
        keys[:, :2] = poses[:, :2]
        keys[:, 2] = ph_key
    else:
        keys = poses
    _, rep, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return rep.astype(np.int64), inv.reshape(-1).astype(np.int64)


def predict_constraints(
    world: WorldMap,
    sensor: LaserSensor,
    poses: ArrayLike,
    *,
    min_points: int | None = None,
    config: LineBoundConfig | None = None,
    prior: PriorModel | None = None,
) -> PredictedConstraints:
    """The constraints the estimator would derive from the ideal scan at each pose.

    Parameters
    ----------
    world : WorldMap
        The map (its segments are the constraint columns).
    sensor : LaserSensor
        The sensor (beams, range, declared bounds).
    poses : array_like, shape (P, 3)
        Poses ``(x, y, θ)`` in free space, any order.
    min_points : int, optional
        Overrides ``config.min_points``.
    config : LineBoundConfig, optional
        Line-bound parameters (default: the estimator's default).
    prior : PriorModel, optional
        The prior the estimator would hold: it sets the gate and the prior orientation arc.
        ``None``: no gate (every ideal point keeps its true segment) and no prior arc.

    Returns
    -------
    PredictedConstraints
        Computed per pose (no grouping; see :func:`predict_uncertainty` for the fast path).

    Notes
    -----
    Paper section 4.1 (steps 2 and the LS-lines), applied to predicted data as the SUF planner
    needs it. Equality with the estimator: see the module docstring.
    """
    _check_inputs(world, sensor)
    q = _as_poses(poses)
    cfg = config if config is not None else LineBoundConfig()
    if min_points is not None:
        cfg = dataclasses.replace(cfg, min_points=int(min_points))
    return _compute(world, sensor, q, cfg, prior)


def _fuse(pc: PredictedConstraints, centers: FloatArray, prior: PriorModel) -> PredictedUncertainty:
    P, K = pc.lo.shape
    R = prior.location_radius
    shapes = np.broadcast_to((R * R) * np.eye(2), (P, 2, 2)).copy()
    if K == 0:
        res_status = np.full(P, 1, dtype=np.int8)
        res_shapes = shapes
        n_c = np.zeros(P, dtype=np.int64)
    else:
        res, empty = _sequential_merged(np.ascontiguousarray(centers), shapes, pc.normals,
                                        pc.lo, pc.hi, pc.active)
        res_status = np.where(empty, STATUS_EMPTY, res.status).astype(np.int8)
        res_shapes = np.asarray(res.shapes)
        n_c = pc.active.sum(axis=1).astype(np.int64)
    a = res_shapes[:, 0, 0]
    b = res_shapes[:, 0, 1]
    c = res_shapes[:, 1, 1]
    tr2 = 0.5 * (a + c)
    disc = np.sqrt(np.maximum(0.25 * (a - c) ** 2 + b * b, 0.0))
    lam_max = tr2 + disc  # eigenvalues of the 2 x 2 shape
    lam_min = np.maximum(tr2 - disc, 0.0)
    area = math.pi * np.sqrt(np.maximum(a * c - b * b, 0.0))  # π √det P
    bad = res_status >= 2  # tangent or empty: no ellipse
    area = np.where(bad, 0.0, area)
    return PredictedUncertainty(
        area=area,
        max_semi_axis=np.where(bad, 0.0, np.sqrt(lam_max)),
        min_semi_axis=np.where(bad, 0.0, np.sqrt(lam_min)),
        theta_halfwidth=0.5 * (pc.fused_theta_hi - pc.fused_theta_lo),
        n_constraints=n_c,
        status=res_status,
    )


def predict_uncertainty(
    world: WorldMap,
    sensor: LaserSensor,
    poses: ArrayLike,
    prior: PriorModel,
    *,
    config: LineBoundConfig | None = None,
) -> PredictedUncertainty:
    """Predicted fused uncertainty at each pose (the SUF planner's figure of merit).

    Parameters
    ----------
    world : WorldMap
        The map.
    sensor : LaserSensor
        The sensor.
    poses : array_like, shape (P, 3)
        Poses in free space, any order (duplicates and shared ``(x, y)`` are exploited).
    prior : PriorModel
        Disk and arc centred on each pose.
    config : LineBoundConfig, optional
        Line-bound parameters (default: the estimator's default).

    Returns
    -------
    PredictedUncertainty
        Per pose, in the input order.

    Notes
    -----
    The fast path: poses are grouped by ``(x, y, beam phase)`` for a full-circle sensor (see
    the module docstring), each group is cast and fused once, and the results broadcast.
    """
    _check_inputs(world, sensor)
    if not isinstance(prior, PriorModel):
        raise ValidationError(f"prior: expected a PriorModel, found {type(prior).__name__}")
    q = _as_poses(poses)
    cfg = config if config is not None else LineBoundConfig()
    rep, inv = _groups(sensor, q)
    reps = q[rep]
    pc = _compute(world, sensor, reps, cfg, prior)
    pu = _fuse(pc, reps[:, :2], prior)
    return PredictedUncertainty(
        area=pu.area[inv],
        max_semi_axis=pu.max_semi_axis[inv],
        min_semi_axis=pu.min_semi_axis[inv],
        theta_halfwidth=pu.theta_halfwidth[inv],
        n_constraints=pu.n_constraints[inv],
        status=pu.status[inv],
    )


def predict_uncertainty_grid(
    world: WorldMap,
    sensor: LaserSensor,
    xs: ArrayLike,
    ys: ArrayLike,
    thetas: ArrayLike,
    prior: PriorModel,
    *,
    config: LineBoundConfig | None = None,
) -> PredictedUncertainty:
    """:func:`predict_uncertainty` on the grid ``xs × ys × thetas``; arrays of shape (nx, ny, nθ).

    Cells are ordered ``[i, j, k] = (xs[i], ys[j], thetas[k])``. Positions are not checked for
    being in free space; the planner masks occupied cells itself.
    """
    x = check_shape(xs, (None,), "xs")
    y = check_shape(ys, (None,), "ys")
    t = check_shape(thetas, (None,), "thetas")
    X, Y, T = np.meshgrid(x, y, t, indexing="ij")
    poses = np.stack([X.ravel(), Y.ravel(), T.ravel()], axis=1)
    pu = predict_uncertainty(world, sensor, poses, prior, config=config)
    shape = (x.shape[0], y.shape[0], t.shape[0])
    return PredictedUncertainty(
        area=pu.area.reshape(shape),
        max_semi_axis=pu.max_semi_axis.reshape(shape),
        min_semi_axis=pu.min_semi_axis.reshape(shape),
        theta_halfwidth=pu.theta_halfwidth.reshape(shape),
        n_constraints=pu.n_constraints.reshape(shape),
        status=pu.status.reshape(shape),
    )
