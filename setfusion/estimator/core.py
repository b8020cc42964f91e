"""The estimation cycle's shared core: one implementation for the estimator and the SUF field.

The C-estimator (:class:`setfusion.estimator.cestimator.CEstimator`) and the planner's
prediction of it (:mod:`setfusion.estimator.prediction`) run the same compiled functions:

* the gate — :func:`setfusion.estimator.matching.gate_beams` (workspace prior and directed gate
  included), read from a :class:`~setfusion.estimator.records.GateState`;
* the line bounds — :func:`fit_segment_lines` (per segment: trimming, TLS, the orientation bound
  Φ and the line's interval γ, :func:`line_interval`), then :func:`line_strip` (Φ narrowed by
  the fused orientation, the distance bound and the strip ``rₘ − p₊ ≤ n(αₘ)ᵀt ≤ rₘ − p₋``);
* orientation fusion — :func:`setfusion.fusion.orientation.fuse_arcs` (relation (7));
* the workspace clip of a fused set — :func:`centred_slabs`.

The gating passes themselves are one loop, :func:`gating_passes`, parameterised by a
:class:`PassStep` (gate and fit some rows; fuse their lines): the C-estimator runs it with one row
and its full fusion, the prediction with many rows and :func:`fuse_strips`.
:func:`pass_rows` is one gating pass for many rows (gate → lines → orientation → strips), the
kernel of the batched prediction's step; the C-estimator calls the same pieces for its one scan,
and its q-relaxed subset search (:mod:`setfusion.estimator.subsets`) calls
:func:`~setfusion.fusion.orientation.fuse_arcs` and :func:`line_strip` on each subset it tests.
On data where every
constraint is consistent (e.g. ideal scans) the two therefore compute the same numbers; the test
``test_prediction.py::test_default_prediction_equals_default_estimator`` checks it.

Kernel inputs are the records of :mod:`setfusion.estimator.records`.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np
from numba import njit

from .._numba import kernel_array, run_chunks
from .._typing import FloatArray
from ..fusion.closed_form import STATUS_REDUCED, BatchCutResult, sequential_cuts_batch
from ..fusion.merge import merge_parallel_strips, merge_parallel_strips_batch
from ..fusion.orientation import ARC_EMPTY, fuse_arcs
from ..sets import arc_offset
from ..tolerances import ANGLE_TOL
from ..world.maps import WorldMap
from .constraints import workspace_strips
from .lines import narrow_arc, p_stage, trimmed_phi_stage
from .matching import gate_beams
from .records import (
    GateState,
    LaserRecord,
    LineParams,
    SegmentTable,
    WorkspacePrior,
    gate_state,
    workspace_prior,
)

__all__ = [
    "LINE_ACTIVE",
    "LINE_NOT_SEEN",
    "LINE_ORIENTATION_REJECTED",
    "GateBatch",
    "LineStrip",
    "PassOutputs",
    "PassStep",
    "SegmentLines",
    "alloc_outputs",
    "centred_slabs",
    "clip_to_slabs",
    "fit_segment_lines",
    "fuse_strips",
    "gate_rows",
    "gating_passes",
    "line_interval",
    "line_strip",
    "pass_rows",
    "workspace_record",
]

LINE_ACTIVE: int = 0
"""Per-segment code: the segment gives a constraint. Codes 1-4 are the
:class:`setfusion.estimator.lines.LineStatus` failures (too few points, too short,
inconsistent, near the sensor)."""
LINE_NOT_SEEN: int = 5
"""Per-segment code: no accepted point on the segment."""
LINE_ORIENTATION_REJECTED: int = 6
"""Per-segment code: the line's orientation interval missed the fused orientation."""

_UNEXPLAINED = 6  # PointCode.UNEXPLAINED
_ACCEPTED = 0  # PointCode.ACCEPTED


class GateBatch(NamedTuple):
    """Per-row consensus of a batched pass (the fields of :class:`~.records.GateState`, as arrays).

    ``cx, cy, theta, shape, gate_w`` describe the consensus the gate uses (``shape`` holds
    ``(p00, p01, p11)`` per row, ``gate_w`` its arc's half-width); ``prior_c, prior_w`` the
    maintained arc the lines' intervals are intersected with (relation (7); ``prior_w ≥ π``:
    the whole circle). ``codes`` (P, B) int8 holds gate codes computed beforehand
    (:func:`gate_rows`, for rows that share their rays); with no rows, the pass gates each row
    itself.
    """

    cx: FloatArray
    cy: FloatArray
    theta: FloatArray
    shape: FloatArray
    gate_w: FloatArray
    prior_c: FloatArray
    prior_w: FloatArray
    bearing_bound: float
    directed: bool
    use_gate: bool
    codes: np.ndarray


class PassOutputs(NamedTuple):
    """Outputs of a batched pass: (P, K) strips, intervals, codes, counts; (P,) fused arcs."""

    lo: FloatArray
    hi: FloatArray
    theta_lo: FloatArray
    theta_hi: FloatArray
    code: np.ndarray
    n_points: np.ndarray
    fused_lo: FloatArray
    fused_hi: FloatArray


class SegmentLines(NamedTuple):
    """The bounded line of each of K segments from one scan (:func:`fit_segment_lines`).

    ``status`` (K,): 0 ok, 1-4 a :class:`~setfusion.estimator.lines.LineStatus` failure, 5 no
    accepted point; ``phi_hat, p_hat`` the TLS estimate (φ̂, p̂); ``phi_lo, phi_hi`` the
    orientation bound Φ; ``gamma_c, gamma_w`` the interval γ as centre ± half-width
    (:func:`line_interval`); all NaN where not ok. ``n`` (K,) the accepted points per segment,
    ``keep`` (B,) whether an accepted beam survived trimming in an ok line.
    """

    status: np.ndarray
    phi_hat: FloatArray
    p_hat: FloatArray
    phi_lo: FloatArray
    phi_hi: FloatArray
    gamma_c: FloatArray
    gamma_w: FloatArray
    n: np.ndarray
    keep: np.ndarray


class LineStrip(NamedTuple):
    """A line over the fused orientation (:func:`line_strip`); NaN where not computed.

    ``phi_lo, phi_hi`` Φ′ = Φ ∩ (αₘ − Θ̂), ``p_lo, p_hi`` the bound over Φ′ on the line's
    distance from the laser, ``lo, hi`` the strip ``lo ≤ n(αₘ)ᵀt ≤ hi`` on the robot's position;
    ``status`` 0 ok, else a :class:`~setfusion.estimator.lines.LineStatus` failure.
    """

    phi_lo: float
    phi_hi: float
    p_lo: float
    p_hi: float
    lo: float
    hi: float
    status: int


# ----------------------------------------------------------------------------- the passes
class PassStep(Protocol):
    """What one gating pass does to a set of rows; :func:`gating_passes` decides which rows.

    A row is one pose's scan with its maintained consensus X̃. The step holds, per row, the
    *adopted* result (the consensus of the last pass that was fused) and the *pending* lines of
    the pass just gated.
    """

    def lines(self, rows: np.ndarray, k: int) -> np.ndarray:
        """Gate ``rows`` and fit their lines (pending); returns per row whether one line came.

        Pass ``k = 0`` gates with X̃, pass ``k > 0`` with the consensus adopted by pass
        ``k − 1`` of the same row.
        """
        ...

    def fuse(self, rows: np.ndarray) -> np.ndarray:
        """Fuse the pending lines of ``rows`` with X̃ and adopt the result (lines and consensus).

        Returns per row whether the result is a consensus (consistent), which lets the row
        take part in the next pass.
        """
        ...


def gating_passes(n_rows: int, n_passes: int, step: PassStep) -> np.ndarray:
    """Run the gating passes (gate → lines → constraints → fusion → re-gate) for ``n_rows``.

    The one loop of the estimation cycle, shared by the C-estimator (one row, its full fusion
    with the consistency tests) and the batched prediction (many rows, the closed-form fusion of
    :func:`fuse_strips`):

    * pass 1 gates each row with its maintained consensus X̃, pass k > 1 with the consensus of
      pass k − 1; every pass fuses its lines with X̃ (not with the previous pass's result);
    * a pass that yields no line leaves the previous result and ends the row's passes;
    * a pass whose constraints are inconsistent is adopted (evidence of a problem is never
      discarded) and ends the row's passes.

    Returns the number of passes adopted per row (0: the first pass gave no line).

    Notes
    -----
    Paper section 4.1 (step 3, the sound gate); ``docs/theory.md``, "One estimation cycle, one
    implementation".
    """
    adopted = np.zeros(n_rows, dtype=np.int64)
    rows = np.arange(n_rows, dtype=np.int64)
    for k in range(n_passes):
        if rows.shape[0] == 0:
            break
        rows = rows[step.lines(rows, k)]  # rows without a line keep their previous result
        if rows.shape[0] == 0:
            break
        ok = step.fuse(rows)
        adopted[rows] = k + 1
        rows = rows[ok]  # an inconsistent pass is kept and ends the passes
    return adopted


# ----------------------------------------------------------------------------- line bounds
@njit(cache=True)
def fit_segment_lines(ranges: FloatArray, bearings: FloatArray, d: FloatArray,
                      assigned: np.ndarray, accepted: np.ndarray, alpha: FloatArray,
                      lp: LineParams) -> SegmentLines:
    """Bounded orientation of each segment's line from the accepted beams of one scan.

    Per segment k (normal angle ``alpha[k]``) with accepted points (in beam order): fewer than
    ``min_points`` gives status 1 (too few); otherwise outliers are trimmed
    (``trimmed_phi_stage``, at most ``⌊max_trim_fraction·n⌋``), the TLS orientation bound
    Φ = ``[phi_lo, phi_hi]`` computed and the line's interval γ (:func:`line_interval`).

    Notes
    -----
    Paper section 4.1 (the LS-lines, relations (2)-(3)); ``docs/theory.md``, "Line bounds".
    """
    B = ranges.shape[0]
    K = alpha.shape[0]
    counts = np.zeros(K, dtype=np.int64)
    for b in range(B):
        if accepted[b]:
            counts[assigned[b]] += 1
    start = np.zeros(K + 1, dtype=np.int64)
    for k in range(K):
        start[k + 1] = start[k] + counts[k]
    fill = start[:K].copy()
    order = np.empty(start[K], dtype=np.int64)
    for b in range(B):
        if accepted[b]:
            m = assigned[b]
            order[fill[m]] = b  # per segment, in beam order
            fill[m] += 1
    status = np.full(K, 5, dtype=np.int64)
    phi_hat = np.full(K, np.nan)
    p_hat = np.full(K, np.nan)
    phi_lo = np.full(K, np.nan)
    phi_hi = np.full(K, np.nan)
    gamma_c = np.full(K, np.nan)
    gamma_w = np.full(K, np.nan)
    keep = np.zeros(B, dtype=np.bool_)
    for k in range(K):
        n = counts[k]
        if n == 0:
            continue
        if n < lp.min_points:
            status[k] = 1
            continue
        x = np.empty(n)
        y = np.empty(n)
        dd = np.empty(n)
        for i in range(n):
            b = order[start[k] + i]
            x[i] = ranges[b] * math.cos(bearings[b])  # ρᵢ u(β̃ᵢ): from the laser, robot axes
            y[i] = ranges[b] * math.sin(bearings[b])
            dd[i] = d[b]
        max_trim = int(math.floor(lp.max_trim_fraction * n))
        ph, pp, f_lo, f_hi, st, kp = trimmed_phi_stage(x, y, dd, lp.min_points, lp.pairs_per_end,
                                                     lp.max_pair_sine, lp.robust,
                                                     lp.trim_threshold, max_trim)
        status[k] = st
        if st != 0:
            continue
        phi_hat[k] = ph
        p_hat[k] = pp
        phi_lo[k] = f_lo
        phi_hi[k] = f_hi
        gamma_c[k], gamma_w[k] = line_interval(alpha[k], f_lo, f_hi)
        for i in range(n):
            if kp[i]:
                keep[order[start[k] + i]] = True
    return SegmentLines(status, phi_hat, p_hat, phi_lo, phi_hi, gamma_c, gamma_w, counts, keep)


@njit(cache=True)
def line_interval(alpha_k: float, phi_lo: float, phi_hi: float) -> tuple[float, float]:
    """The line's orientation interval γ as ``(centre, half-width)`` (the one γ builder).

    ``γ = [αₘ − φ₊, αₘ − φ₋]`` (relation (3), ``θ = αₘ − φ``): centre ``αₘ − (φ₋ + φ₊)/2``
    (not wrapped), half-width ``(φ₊ − φ₋)/2``.
    """
    return alpha_k - 0.5 * (phi_lo + phi_hi), 0.5 * (phi_hi - phi_lo)


@njit(cache=True)
def line_strip(rho: FloatArray, beta: FloatArray, d: FloatArray, phi_lo: float, phi_hi: float,
               alpha_k: float, r_k: float, c0: float, lo: float, hi: float,
               robust: int, mount_x: float, mount_y: float) -> LineStrip:
    """The strip of one line over the fused orientation ``Θ̂ = c₀ + [lo, hi]`` (the one builder).

    ``Φ′ = Φ ∩ (αₘ − Θ̂)``; the bound ``[p₋, p₊]`` over Φ′ on the line's distance from the laser,
    from the line's points ``ρᵢu(βᵢ)`` (``(rho, beta, d)``; ``beta`` the robot-frame directions
    β̃ᵢ of :class:`~setfusion.estimator.records.LaserRecord`), which must stay ``< 0`` (the laser
    on the normal's side: the normal's sign, :func:`~setfusion.estimator.lines.p_stage`); and
    the strip ``rₘ − p̄₊ ≤ n(αₘ)ᵀt ≤ rₘ − p̄₋`` on the robot's position, ``[p̄₋, p̄₊]`` the same
    bound for the robot-frame points ``m + ρᵢu(βᵢ)``, ``m = (mount_x, mount_y)`` the laser's
    position (``p̄ = rₘ − n(αₘ)ᵀt``; ``p̄ = p`` for a laser at the robot's origin).

    Notes
    -----
    Paper section 4.2, relations (2) and (4); ``docs/theory.md``, "Line bounds".
    """
    nan = math.nan
    f_lo, f_hi, st = narrow_arc(phi_lo, phi_hi, alpha_k - c0 - hi, alpha_k - c0 - lo)
    if st != 0:
        return LineStrip(nan, nan, nan, nan, nan, nan, st)
    n = rho.shape[0]
    p_lo, p_hi, st = p_stage(rho, beta, d, n, f_lo, f_hi, robust)
    if st != 0:
        return LineStrip(f_lo, f_hi, nan, nan, nan, nan, st)
    s_lo, s_hi = p_lo, p_hi
    mx, my = mount_x, mount_y
    if mx != 0.0 or my != 0.0:  # the robot-frame points m + ρᵢu(βᵢ), in polar form
        rr = np.empty(n)
        bb = np.empty(n)
        for i in range(n):
            qx = mx + rho[i] * math.cos(beta[i])
            qy = my + rho[i] * math.sin(beta[i])
            rr[i] = math.sqrt(qx * qx + qy * qy)
            bb[i] = math.atan2(qy, qx)
        s_lo, s_hi, st = p_stage(rr, bb, d, n, f_lo, f_hi, robust)
        if st == 3:  # (status 4, the robot's origin near the line, is no failure here)
            return LineStrip(f_lo, f_hi, p_lo, p_hi, nan, nan, st)
    return LineStrip(f_lo, f_hi, p_lo, p_hi, r_k - s_hi, r_k - s_lo, 0)  # rₘ − p̄₊, rₘ − p̄₋


# ----------------------------------------------------------------------------- one pass
@njit(cache=True, inline="always")
def _row_gate_state(gb: GateBatch, g: int) -> GateState:  # pragma: no cover - compiled
    """The :class:`~.records.GateState` of row g of a batch."""
    return gate_state(gb.cx[g], gb.cy[g], gb.theta[g], gb.shape[g, 0], gb.shape[g, 1],
                      gb.shape[g, 2], gb.gate_w[g], gb.bearing_bound if gb.directed else -1.0)


@njit(cache=True, nogil=True)
def _gate_chunk(i0: int, i1: int, laser: LaserRecord, ranges: FloatArray, segs: np.ndarray,
                d2: FloatArray, seg: SegmentTable, ws: WorkspacePrior, gb: GateBatch,
                out: np.ndarray) -> None:  # pragma: no cover - compiled
    for g in range(i0, i1):
        out[g] = gate_beams(ranges[g], laser, d2[g], segs[g], _row_gate_state(gb, g), seg, ws)


def gate_rows(laser: LaserRecord, ranges: FloatArray, segs: np.ndarray, d2: FloatArray,
              seg: SegmentTable, ws: WorkspacePrior, gb: GateBatch, parallel: bool
              ) -> np.ndarray:
    """Gate codes (P, B) int8 of every row of ``(P, B)`` scans, each with its row's consensus.

    The gate of :func:`pass_rows` (:func:`~.matching.gate_beams`), on its own: the prediction
    gates once the rays that several of its rows share and hands the codes to the pass
    (:attr:`GateBatch.codes`).
    """
    out = np.empty(ranges.shape, dtype=np.int8)
    run_chunks(_gate_chunk, ranges.shape[0], laser, ranges, segs, d2, seg, ws, gb, out,
               parallel=parallel)
    return out


@njit(cache=True)
def _pass_row(g: int, laser: LaserRecord, ranges: FloatArray, segs: np.ndarray, d2: FloatArray,
              seg: SegmentTable, ws: WorkspacePrior, lp: LineParams, gb: GateBatch,
              max_unexplained: float, out: PassOutputs) -> None:  # pragma: no cover - compiled
    """Gate, lines, orientation fusion and strips of row g (one gating pass)."""
    beta = laser.bearings
    B = beta.shape[0]
    K = seg.alpha.shape[0]
    w = gb.prior_w[g]
    rho = ranges[g]
    d = d2[g]
    if gb.codes.shape[0] > 0:  # gated beforehand (gate_rows)
        codes = gb.codes[g]
    elif gb.use_gate:
        codes = gate_beams(rho, laser, d, segs[g], _row_gate_state(gb, g), seg, ws)
    else:  # no gate: every return keeps the segment it was assigned to
        codes = np.empty(B, dtype=np.int8)
        for b in range(B):
            codes[b] = _ACCEPTED if segs[g, b] >= 0 else 2
            if not math.isfinite(rho[b]):
                codes[b] = 1
    accepted = np.zeros(B, dtype=np.bool_)
    n_ret = 0
    n_unexp = 0
    for b in range(B):
        if math.isfinite(rho[b]):
            n_ret += 1
            if codes[b] == _UNEXPLAINED:
                n_unexp += 1
        accepted[b] = codes[b] == _ACCEPTED
    if max_unexplained >= 0.0 and n_ret > 0 and n_unexp > max_unexplained * n_ret:
        accepted[:] = False  # the scan fits no pose of the consensus: nothing is fused
    sl = fit_segment_lines(rho, beta, d, segs[g], accepted, seg.alpha, lp)
    # orientation fusion (relation (7)), in segment order; a line without γ (NaN) takes no part
    arc_codes = np.zeros(K, dtype=np.int64)
    c0, lo, hi = fuse_arcs(gb.prior_c[g], w, sl.gamma_c, sl.gamma_w, ANGLE_TOL, arc_codes)
    for k in range(K):
        out.n_points[g, k] = sl.n[k]
        out.lo[g, k] = np.nan
        out.hi[g, k] = np.nan
        out.theta_lo[g, k] = np.nan
        out.theta_hi[g, k] = np.nan
        out.code[g, k] = sl.status[k]
        if sl.status[k] != 0:
            continue
        rel = arc_offset(sl.gamma_c[k], c0)  # γ on the real line around c₀
        out.theta_lo[g, k] = c0 + rel - sl.gamma_w[k]
        out.theta_hi[g, k] = c0 + rel + sl.gamma_w[k]
        if arc_codes[k] == ARC_EMPTY:
            out.code[g, k] = LINE_ORIENTATION_REJECTED  # misses the orientation fused before it
    keep = sl.keep
    for k in range(K):
        if out.code[g, k] != 0:
            continue
        n = 0
        for b in range(B):
            if keep[b] and segs[g, b] == k:
                n += 1
        rr = np.empty(n)
        bt = np.empty(n)
        dd = np.empty(n)
        j = 0
        for b in range(B):
            if keep[b] and segs[g, b] == k:
                rr[j] = rho[b]
                bt[j] = beta[b]
                dd[j] = d[b]
                j += 1
        ls = line_strip(rr, bt, dd, sl.phi_lo[k], sl.phi_hi[k], seg.alpha[k], seg.r[k], c0, lo,
                        hi, lp.robust, laser.mount_x, laser.mount_y)
        out.code[g, k] = ls.status
        if ls.status != 0:
            continue
        out.lo[g, k] = ls.lo
        out.hi[g, k] = ls.hi
    out.fused_lo[g] = c0 + lo
    out.fused_hi[g] = c0 + hi


@njit(cache=True, nogil=True)
def _pass_chunk(i0, i1, rows, laser, ranges, segs, d2, seg, ws, lp, gb, max_unexplained,
                out):  # pragma: no cover - compiled
    for i in range(i0, i1):
        _pass_row(rows[i], laser, ranges, segs, d2, seg, ws, lp, gb, max_unexplained, out)


def pass_rows(rows: np.ndarray, laser: LaserRecord, ranges: FloatArray, segs: np.ndarray,
              d2: FloatArray, seg: SegmentTable, ws: WorkspacePrior, lp: LineParams,
              gb: GateBatch, max_unexplained: float, out: PassOutputs,
              parallel: bool) -> None:
    """One gating pass for the given rows of ``(P, B)`` scans; writes ``out`` at those rows.

    ``max_unexplained < 0`` disables the scan-consistency test (use it for passes after the
    first: the estimator tests only the gate of the maintained consensus).
    """
    r = kernel_array(rows, np.int64)
    run_chunks(_pass_chunk, r.shape[0], r, laser, ranges, segs, d2, seg, ws, lp, gb,
               float(max_unexplained), out, parallel=parallel)


def alloc_outputs(P: int, K: int, fill: bool = True) -> PassOutputs:
    """:class:`PassOutputs` for P rows and K segments: empty (codes: not seen), or unset.

    ``fill=False`` leaves the values unset, for outputs that a pass writes in full at every row
    read later (:func:`pass_rows` writes all of a row's fields).
    """
    if not fill:
        return PassOutputs(np.empty((P, K)), np.empty((P, K)), np.empty((P, K)),
                           np.empty((P, K)), np.empty((P, K), dtype=np.int64),
                           np.empty((P, K), dtype=np.int64), np.empty(P), np.empty(P))
    return PassOutputs(np.full((P, K), np.nan), np.full((P, K), np.nan),
                       np.full((P, K), np.nan), np.full((P, K), np.nan),
                       np.full((P, K), LINE_NOT_SEEN, dtype=np.int64),
                       np.zeros((P, K), dtype=np.int64), np.full(P, np.nan), np.full(P, np.nan))


# ----------------------------------------------------------------------------- workspace clip
def workspace_record(world: WorldMap, clip: bool, robot_radius: float | None) -> WorkspacePrior:
    """The workspace prior of ``world`` as the estimator and the prediction use it.

    ``clip`` False gives the empty prior. The half-planes ``C`` are
    :func:`setfusion.estimator.constraints.workspace_strips` of the surface eroded by
    ``robot_radius`` (None: the map's, 0 if it has none); their antiparallel pairs are merged
    into slabs once (:func:`setfusion.fusion.merge.merge_parallel_strips`, exact).
    """
    if not clip:
        return workspace_prior(None, None)
    rr = robot_radius
    if rr is None:
        rr = world.robot_radius if world.robot_radius is not None else 0.0
    half = workspace_strips(world, float(rr))
    A = np.array([h.normal for h in half], dtype=np.float64)
    b = np.array([h.hi for h in half], dtype=np.float64)
    merged = merge_parallel_strips(list(half))
    slabs = tuple((h.normal, h.lo, h.hi) for h in merged.strips
                  if math.isfinite(h.lo) and math.isfinite(h.hi)) if not merged.empty else ()
    return workspace_prior(A, b, slabs)


def centred_slabs(centers: FloatArray, ws: WorkspacePrior
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The workspace slabs widened to be centred on each centre: ``|aᵀ(t − c)| ≤ w``.

    ``w = max(hi − aᵀc, aᵀc − lo)``, so each centred slab contains its slab, hence ``C``.
    ``centers`` (P, 2); returns ``(normals (P, s, 2), lo (P, s), hi (P, s))``.

    Notes
    -----
    ``docs/theory.md``, "The workspace prior": the cut is sound and keeps the centre.
    """
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    ac = c @ ws.slab_a.T  # aᵀc, (P, s)
    w = np.maximum(ws.slab_hi[None, :] - ac, ac - ws.slab_lo[None, :])
    normals = np.broadcast_to(ws.slab_a[None], (c.shape[0],) + ws.slab_a.shape)
    return np.ascontiguousarray(normals), ac - w, ac + w  # |aᵀ(t − c)| ≤ w


def clip_to_slabs(centers: FloatArray, shapes: FloatArray, ws: WorkspacePrior
                  ) -> tuple[np.ndarray, FloatArray]:
    """Fused sets cut by the workspace's centred slabs (:func:`centred_slabs`), in one call.

    ``centers`` (P, 2), ``shapes`` (P, 2, 2). Returns ``(reduced, shapes)``: per row whether
    the sequential cuts by the centred slabs reduced the set (only then is the cut shape
    used; a cut that leaves nothing or a point is not applied: the scan decides) and the
    resulting shapes (the input's where not reduced). The centres are kept (the slabs are
    centred on them). This is the C-estimator's :meth:`~.cestimator.CEstimator.clip` (one row)
    and the prediction's clip of every fused cell.

    Notes
    -----
    ``docs/theory.md``, "The workspace prior".
    """
    c = kernel_array(np.reshape(centers, (-1, 2)))
    S = kernel_array(np.reshape(shapes, (-1, 2, 2)))
    if ws.slab_a.shape[0] == 0:
        return np.zeros(c.shape[0], dtype=np.bool_), S
    A, s_lo, s_hi = centred_slabs(c, ws)  # |aᵀ(t − c)| ≤ w
    act = np.ones(s_lo.shape, dtype=np.bool_)
    cut = sequential_cuts_batch(c, S, kernel_array(A), kernel_array(s_lo), kernel_array(s_hi),
                                act, parallel=c.shape[0] > 1)
    take = cut.status == STATUS_REDUCED
    return take, np.where(take[:, None, None], cut.shapes, S)


def fuse_strips(centers: FloatArray, shapes: FloatArray, normals: FloatArray, lo: FloatArray,
                hi: FloatArray, active: np.ndarray) -> tuple[BatchCutResult, np.ndarray]:
    """The cycle's location fusion for P rows: parallel strips merged, then sequential cuts.

    Per row, the active strips (in segment order) are intersected in parallel groups first
    (:func:`setfusion.fusion.merge.merge_parallel_strips_batch`, exact) and the merged strips
    cut sequentially (:func:`setfusion.fusion.closed_form.sequential_cuts_batch`). Returns the
    cuts and the rows where two parallel strips are disjoint (their cut result is the prior's,
    status UNCHANGED: the caller treats them as EMPTY). One row is the C-estimator's
    consistency test and closed-form fusion; many rows are the batched prediction's.

    Notes
    -----
    Paper section 4.2, relation (6) with M = 1 applied strip after strip;
    ``docs/theory.md``, "One estimation cycle, one implementation".
    """
    A = kernel_array(normals)  # one compiled signature: writeable C arrays throughout
    act = kernel_array(active, np.bool_)
    centers = kernel_array(centers)
    shapes = kernel_array(shapes)
    par = act.shape[0] > 1
    mg = merge_parallel_strips_batch(centers, shapes, A, np.where(act, lo, 0.0),
                                     np.where(act, hi, 1.0), act)
    res = sequential_cuts_batch(centers, shapes, A, np.where(mg.active, mg.lo, 0.0),
                                np.where(mg.active, mg.hi, 1.0), mg.active, parallel=par)
    return res, mg.empty
