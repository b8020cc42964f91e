"""The C-estimator: from a laser scan and the maintained consensus to a new consensus.

One estimation cycle (the paper's sections 3, 4.1 and 4.2):

1. **prediction** — N hypotheses spread over the maintained consensus X̃ and their predicted
   scans (:mod:`setfusion.estimator.matching`, steps 1-2 of section 4.1);
2. **assignment** — the hypothesis whose prediction is nearest the scan (step 3), the mapping 𝓕
   of each beam to the segment it hit in that prediction, and the sound gate (a point is kept
   only if its segment is the only one that can be reached from X̃, see
   :mod:`setfusion.estimator.matching`; with ``clip_to_workspace`` only poses of X̃ inside the
   eroded surface count as facing a segment, with ``directed_gate`` a beam's candidates are the
   segments whose front it can hit). If more than ``max_unexplained`` of the returns can
   come from no segment at all for any pose of X̃, the scan is inconsistent with X̃ (e.g. taken
   elsewhere) and nothing is fused;
3. **fitting** — per segment with at least ``min_points`` points, the TLS line with guaranteed
   bounds on (φ, p) (:mod:`setfusion.estimator.lines`; outliers trimmed first, bounds robust to
   ``robust_points`` remaining outliers per line);
4. **fusion** — each line gives an orientation interval γ and a strip C′
   (:mod:`setfusion.estimator.constraints`); the intervals are intersected with X̃'s arc on the
   circle (relation (7)), the strips (their distance bounds computed over the fused orientation)
   are fused with X̃'s ellipse (:func:`setfusion.fusion.api.fuse`, method ``closed_form``
   (default: sequential parallel cuts in segment order), ``sdp`` or ``exact``). Strips with
   parallel normals (two walls of a corridor) are intersected first
   (:func:`setfusion.fusion.merge.merge_parallel_strips`, exact; the merged strip takes the
   place of its first member); a constraint of a merged group gets the group's fusion status,
   and two disjoint parallel strips are an inconsistency like any other (the message names
   both segments).

Gating passes (``LineBoundConfig.gate_passes``, default 2): steps 2-4 are repeated with the gate
computed from the consensus of the previous pass (smaller, so fewer points near corners are
ambiguous), fusing the new lines with X̃ again. A pass that yields no line leaves the previous
result; a pass that finds the constraints inconsistent makes the cycle INCONSISTENT (evidence of
a problem is never discarded).

Inconsistency is data, never an exception and never an empty set. A constraint whose interval
misses X̃'s arc, or whose strip misses X̃'s ellipse, is rejected with its reason (it cannot hold
if X̃ contains the pose). The remaining constraints are tested jointly (closed-form sequential
cuts; an EMPTY there is certain). If they are jointly inconsistent, the q-relaxed choice is made:
the smallest m such that some subsets without m of them are consistent
(:mod:`setfusion.estimator.subsets`); the constraints common to *all* such subsets are fused,
the others rejected (the result then contains the pose whenever at most m constraints are
wrong, whichever they are). ``max_rejected = q`` caps the total number
of inconsistent constraints (alone or jointly); with more the scan is declared inconsistent and
nothing is fused (``None``: no cap; the subset search is exponential in m, so only sensible for
the few lines of one scan). When nothing is fused the new consensus is X̃ itself and the status
says why.

What cannot be detected: a wrong map segment (or a matching error) whose constraint is
consistent with X̃ and with the other constraints is indistinguishable from a correct one.

Estimation delay τ (section 3): the scan is taken at time t, the estimate ``X̂ᵗ`` is available at
``t + τ``, and the robot has moved meanwhile. Pass the odometry command(s) executed during τ as
``delay``: the result's :attr:`EstimationResult.propagated` is then ``X̃^{t+τ} = X̂ᵗ ⊕ ΔX̃``
computed by :func:`setfusion.estimator.maintenance.maintain` with the configured odometry
bounds, i.e. the motion during τ is maintained *after* the estimate.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._numba import kernel_array
from .._typing import FloatArray, IntArray
from ..errors import ConfigError, SolverError, ValidationError
from ..fusion.api import fuse
from ..fusion.closed_form import sequential_cuts
from ..fusion.merge import merge_parallel_strips
from ..fusion.orientation import OrientationFusionResult, intersect_arc
from ..fusion.result import FusionResult, FusionStatus
from ..sets import AngleInterval, Ellipsoid, Strip
from ..tolerances import ANGLE_TOL, CUT_TOL, SHALLOW_CUT_MARGIN
from ..world.laser import LaserSensor, Scan
from ..world.maps import WorldMap
from ..world.odometry import MotionCommand
from .config import CEstimatorConfig
from .constraints import (
    LineConstraint,
    RejectedConstraint,
    RejectionReason,
    orientation_from_line,
    workspace_strips,
)
from .core import (
    clip_to_slabs,
    fit_segment_lines,
    gating_passes,
    line_arc,
    line_strip,
    workspace_record,
)
from .lines import LineFit, LineStatus, point_error_bound
from .maintenance import maintain_many
from .matching import (
    MatchResult,
    PointCode,
    gate_points,
    match_scan,
    serial_predictor,
)
from .records import segment_table
from .state import Consensus
from .subsets import q_relaxed_choice

__all__ = [
    "CEstimator",
    "CEstimatorConfig",
    "EstimationResult",
    "EstimationStatus",
    "SolverFallback",
    "StageTimings",
]

_LINE_REASON = {
    LineStatus.TOO_FEW: RejectionReason.TOO_FEW_POINTS,
    LineStatus.TOO_SHORT: RejectionReason.LINE_TOO_SHORT,
    LineStatus.INCONSISTENT: RejectionReason.LINE_INCONSISTENT,
    LineStatus.NEAR_SENSOR: RejectionReason.NEAR_SENSOR,
}
_ACCEPTED = int(PointCode.ACCEPTED)  # plain ints: numpy compares them without the enum's cost
_TRIMMED = int(PointCode.TRIMMED)
_INCONSISTENT = (RejectionReason.ORIENTATION_MISSES, RejectionReason.STRIP_MISSES,
                 RejectionReason.JOINTLY_INCONSISTENT)


class EstimationStatus(enum.Enum):
    """Outcome of one estimation cycle.

    Attributes
    ----------
    UPDATED
        Every constraint formed was consistent and fused.
    PARTIAL
        Some constraints were rejected as inconsistent (at most ``max_rejected``); the others
        were fused.
    NO_CONSTRAINTS
        No segment gave a usable line: the consensus is the maintained one.
    INCONSISTENT
        Every constraint was inconsistent, or more than ``max_rejected`` were, or the joint
        fusion was empty: nothing fused, the consensus is the maintained one.
    NO_MATCH
        No hypothesis predicts the scan within ``max_score``: the consensus is the maintained one.
    """

    UPDATED = "updated"
    PARTIAL = "partial"
    NO_CONSTRAINTS = "no constraints"
    INCONSISTENT = "inconsistent"
    NO_MATCH = "no match"

    @property
    def fused(self) -> bool:
        """Whether constraints were fused into the consensus."""
        return self in (EstimationStatus.UPDATED, EstimationStatus.PARTIAL)


@dataclass(frozen=True)
class SolverFallback:
    """A solver fault absorbed by the cycle: the method asked for, the one used, and why.

    Attributes
    ----------
    requested : str
        The configured method (``"sdp"`` or ``"exact"``).
    used : str
        The certified method that produced the fused set (``"exact"`` or ``"closed_form"``).
    reason : str
        The ``SolverError`` message(s) of the methods that failed.
    """

    requested: str
    used: str
    reason: str


@dataclass(frozen=True)
class StageTimings:
    """Wall time (s) of each stage of a cycle."""

    prediction: float
    assignment: float
    fitting: float
    fusion: float
    total: float


@dataclass(frozen=True)
class EstimationResult:
    """Outcome of one estimation cycle.

    Attributes
    ----------
    status : EstimationStatus
        What happened.
    consensus : Consensus
        The new consensus X̂ (the maintained one when nothing was fused).
    prior : Consensus
        The maintained consensus X̃ the cycle started from.
    constraints : tuple of LineConstraint
        Constraints used, in segment order.
    rejected : tuple of RejectedConstraint
        Segments that gave nothing or whose constraint was not used, with reasons.
    hypothesis : ndarray, shape (3,)
        The chosen hypothesis (the predicted configuration of step 3).
    hypothesis_score : float
        Its robust score (in).
    match : MatchResult
        Hypotheses, scores, 𝓕 and the per-beam :class:`PointCode`.
    location_fusion : FusionResult or None
        The final location fusion (None when nothing was fused).
    orientation_fusion : OrientationFusionResult or None
        The final orientation fusion (None when nothing was fused).
    timings : StageTimings
        Per-stage wall times.
    message : str
        Human-readable summary.
    propagated : Consensus or None
        ``X̃^{t+τ}``: the consensus maintained through the delay motion, if one was given.
    solver_fallback : SolverFallback or None
        Set when the configured fusion method raised a ``SolverError`` in this cycle and a
        certified method was used instead (the first such event of the cycle).
    """

    status: EstimationStatus
    consensus: Consensus
    prior: Consensus
    constraints: tuple[LineConstraint, ...]
    rejected: tuple[RejectedConstraint, ...]
    hypothesis: FloatArray
    hypothesis_score: float
    match: MatchResult
    location_fusion: FusionResult | None
    orientation_fusion: OrientationFusionResult | None
    timings: StageTimings
    message: str = ""
    propagated: Consensus | None = None
    solver_fallback: SolverFallback | None = None

    @property
    def n_inconsistent(self) -> int:
        """Number of constraints rejected as inconsistent."""
        return sum(r.reason in _INCONSISTENT for r in self.rejected)

    @property
    def current(self) -> Consensus:
        """``propagated`` if a delay was applied, else ``consensus``."""
        return self.propagated if self.propagated is not None else self.consensus


@dataclass
class _Line:
    """Working record of one segment's line during fusion (internal)."""

    segment: int
    rho: FloatArray
    beta: FloatArray
    d: FloatArray
    fit: LineFit
    gamma: AngleInterval
    strip: Strip | None = None
    p_bounds: tuple[float, float] = (math.nan, math.nan)
    phi_bounds: tuple[float, float] = (math.nan, math.nan)


def _line_interval(alpha_m: float, phi_lo: float, phi_hi: float) -> AngleInterval:
    """:func:`~.constraints.orientation_from_line` for a kernel's ok line (finite, ordered)."""
    if not (math.isfinite(phi_lo) and math.isfinite(phi_hi) and phi_lo <= phi_hi):
        return orientation_from_line(alpha_m, phi_lo, phi_hi)  # pragma: no cover - reports
    lo, hi = alpha_m - phi_hi, alpha_m - phi_lo  # γ = [αₘ − φ₊, αₘ − φ₋] (relation (3))
    return AngleInterval.from_trusted(0.5 * (lo + hi), 0.5 * (hi - lo))


class _OnlinePass:
    """The C-estimator's :class:`~setfusion.estimator.core.PassStep` for its one scan (row 0).

    Pass 1 uses the gate of the matching (computed with X̃ by :func:`~.matching.match_scan`),
    later passes re-gate with the consensus adopted by the previous pass; the fusion is the
    estimator's own (:meth:`CEstimator._fuse`: consistency tests, the q-relaxed choice, the
    configured method). Timings are accumulated per stage.
    """

    def __init__(self, est: CEstimator, consensus: Consensus, ranges: FloatArray,
                 d_all: FloatArray, assigned: IntArray, codes: np.ndarray,
                 fallbacks: list[SolverFallback]) -> None:
        self.est = est
        self.consensus = consensus
        self.ranges = ranges
        self.d_all = d_all
        self.assigned = assigned
        self.fallbacks = fallbacks
        self.has = np.isfinite(ranges) & (assigned >= 0)
        self.pending_codes = codes
        self.pending: tuple[list[_Line], list[RejectedConstraint]] = ([], [])
        self.codes = codes
        self.gate = codes  # the gate codes the adopted pass's lines were fitted from
        self.pending_gate = codes
        self.same = False  # whether the pending pass gated exactly as the adopted one
        self.rejected: list[RejectedConstraint] = []
        self.out: tuple = ()
        self.t_gate = 0.0
        self.t_fit = 0.0
        self.t_fuse = 0.0

    def lines(self, rows: np.ndarray, k: int) -> np.ndarray:
        est = self.est
        self.same = False
        if k > 0:  # re-gate with the consensus of the previous pass
            t0 = time.perf_counter()
            cfg = est.config
            ws = est._ws if cfg.clip_to_workspace else None
            eb = est.sensor.bearing_bound if cfg.directed_gate else None
            has = self.has
            codes = np.where(np.isfinite(self.ranges), PointCode.UNASSIGNED,
                             PointCode.NO_RETURN).astype(np.int8)
            codes[has], _ = gate_points(self.out[1], self.ranges[has], est._beam_angles[has],
                                        self.assigned[has], est._seg, self.d_all[has], ws, eb)
            self.t_gate += time.perf_counter() - t0
            if np.array_equal(codes, self.gate):
                # the gate of the adopted pass: its lines, hence its fusion, would be computed
                # again exactly (same points, same X̃), so they are reused
                self.same = True
                return np.array([True])  # the adopted pass had lines
            self.pending_codes = codes
        t0 = time.perf_counter()
        self.pending_gate = self.pending_codes.copy()
        self.pending = est._fit_lines(self.ranges, self.d_all, self.assigned, self.pending_codes)
        self.t_fit += time.perf_counter() - t0
        return np.array([bool(self.pending[0])])

    def fuse(self, rows: np.ndarray) -> np.ndarray:
        if not self.same:
            t0 = time.perf_counter()
            lines, rejected = self.pending
            self.out = self.est._fuse(self.consensus, lines, rejected, self.fallbacks)
            self.codes, self.rejected = self.pending_codes, rejected
            self.gate = self.pending_gate
            self.t_fuse += time.perf_counter() - t0
        return np.array([self.out[0].fused])


class CEstimator:
    """The C-estimator of the paper (sections 3-4) on a known map with a bounded-error laser.

    Parameters
    ----------
    world : WorldMap
        The map 𝓜 (its visible segments).
    sensor : LaserSensor
        The laser and its declared error bounds.
    config : CEstimatorConfig, optional
        Parameters (defaults: N = 57 hypotheses, ``min_points = 6``, closed-form fusion).

    Examples
    --------
    >>> est = CEstimator(world, sensor)                                   # doctest: +SKIP
    >>> result = est.estimate(maintained, scan)                           # doctest: +SKIP
    >>> result.consensus.contains(true_pose)                              # doctest: +SKIP
    True
    """

    def __init__(self, world: WorldMap, sensor: LaserSensor,
                 config: CEstimatorConfig | None = None) -> None:
        if not isinstance(world, WorldMap):
            raise ValidationError(f"world: expected a WorldMap, found {type(world).__name__}")
        if not isinstance(sensor, LaserSensor):
            raise ValidationError(f"sensor: expected a LaserSensor, found {type(sensor).__name__}")
        self.world = world
        self.sensor = sensor
        self.config = config if config is not None else CEstimatorConfig()
        cfg = self.config
        self._seg = segment_table(world)
        self._alpha = self._seg.alpha
        self._r = self._seg.r
        normals = np.stack([np.cos(self._alpha), np.sin(self._alpha)], axis=1)  # n(αₘ)
        normals.setflags(write=False)
        self._normals = normals
        self._lp = cfg.line_params()
        self._beam_angles = kernel_array(sensor.beam_angles)  # writeable: one kernel signature
        self._predict = serial_predictor(world, sensor.max_range)
        # the workspace prior, as the shared core builds it for the prediction too
        self._ws = workspace_record(world, cfg.clip_to_workspace, cfg.robot_radius)
        ws = self._ws
        self._slabs = list(zip(ws.slab_a.tolist(), ws.slab_lo.tolist(), ws.slab_hi.tolist(),
                               strict=True))
        self._workspace: tuple[Strip, ...] = ()
        if cfg.clip_to_workspace:
            rr = cfg.robot_radius
            if rr is None:
                rr = world.robot_radius if world.robot_radius is not None else 0.0
            self._workspace = workspace_strips(world, float(rr))

    @property
    def workspace(self) -> tuple[Strip, ...]:
        """The workspace half-planes ``C`` (empty without ``clip_to_workspace``)."""
        return self._workspace

    def clip(self, consensus: Consensus) -> Consensus:
        """X̃ cut, symmetrically about its centre, by the workspace's slabs (X̃ if no change).

        The antiparallel half-planes of ``C`` are merged into slabs ``lo ≤ aᵀt ≤ hi``; each is
        widened to the slab centred on X̃'s centre, ``|aᵀ(t − c)| ≤ w``,
        ``w = max(hi − aᵀc, aᵀc − lo)``, which contains the first, hence ``X̃ ∩ C``: sound
        (the true centre lies in ``C``, see :class:`CEstimatorConfig`). Symmetric cuts keep
        the centre, the configuration the robot navigates from (a cut by ``C`` itself would
        move it to the middle of the surface along an unobserved direction); they bound the
        location set's extent along the slabs' normals by about the surface's size, which
        keeps the shape matrix well conditioned when a direction is never observed (area A:
        x). Half-planes without an antiparallel partner are not used here. If the cut leaves
        nothing or a point, X̃ is returned unchanged (the scan decides).
        """
        if self._ws.slab_a.shape[0] == 0:
            return consensus
        E = consensus.location
        if self._clip_is_shallow(E):
            return consensus
        take, shapes = clip_to_slabs(E.center[None], E.shape[None], self._ws)  # shared core
        if not take[0]:
            return consensus
        return Consensus(Ellipsoid(E.center, shapes[0]), consensus.orientation)

    def _clip_is_shallow(self, E: Ellipsoid) -> bool:
        """Whether every centred slab contains E with :data:`SHALLOW_CUT_MARGIN` to spare.

        Then each cut of :func:`~.core.clip_to_slabs` is UNCHANGED (the slab contains the set it
        cuts, which stays E), so the clip would return X̂ itself: a cheap exact shortcut.
        """
        c0, c1 = float(E.center[0]), float(E.center[1])
        P = E.shape
        p00, p01, p11 = float(P[0, 0]), float(P[0, 1]), float(P[1, 1])
        m2 = (1.0 + SHALLOW_CUT_MARGIN) ** 2
        for (a0, a1), lo, hi in self._slabs:
            ac = a0 * c0 + a1 * c1  # aᵀc
            w = max(hi - ac, ac - lo)  # the centred slab |aᵀ(t − c)| ≤ w
            tau2 = a0 * a0 * p00 + 2.0 * a0 * a1 * p01 + a1 * a1 * p11  # τ² = aᵀPa
            if not w * w >= m2 * tau2:
                return False
        return True

    # ----------------------------------------------------------------- helpers
    def predict(self, poses: FloatArray, beam_angles: FloatArray) -> tuple[FloatArray, IntArray]:
        """Predicted ideal scans ``(ranges, segment)`` at ``poses`` for ``beam_angles``."""
        return self._predict(poses, beam_angles)

    def point_bounds(self, ranges: FloatArray) -> FloatArray:
        """``dᵢ`` of each beam (NaN where no return)."""
        fin = np.isfinite(ranges)
        d = np.full(ranges.shape, np.nan)
        d[fin] = point_error_bound(ranges[fin], self.sensor.range_bound,
                                   self.sensor.bearing_bound)
        return d

    def _check_scan(self, scan: Scan) -> FloatArray:
        if not isinstance(scan, Scan):
            raise ValidationError(f"scan: expected a Scan, found {type(scan).__name__}")
        if scan.ranges.shape != self._beam_angles.shape:
            raise ValidationError(
                f"scan: expected {self._beam_angles.shape[0]} beams, found {scan.ranges.shape}"
            )
        # |Δβ| ≤ 1e-12 per beam (np.allclose with rtol = 0, atol = 1e-12, without its overhead;
        # a NaN fails the test)
        if not float(np.max(np.abs(scan.angles - self._beam_angles))) <= 1e-12:
            raise ValidationError("scan: its beam angles differ from the sensor's beam_angles")
        return np.where(scan.valid, scan.ranges, math.inf)

    # ----------------------------------------------------------------- the cycle
    def estimate(
        self,
        consensus: Consensus,
        scan: Scan,
        *,
        delay: MotionCommand | Sequence[MotionCommand] | None = None,
    ) -> EstimationResult:
        """One estimation cycle: the new consensus X̂ from the maintained X̃ and a scan.

        Parameters
        ----------
        consensus : Consensus
            The maintained consensus X̃ at the time of the scan (assumed to contain the pose).
        scan : Scan
            The measured scan (``scan.true_segment`` is never read).
        delay : MotionCommand or sequence of them, optional
            Motion executed during the estimation delay τ; maintained after the estimate into
            :attr:`EstimationResult.propagated` (needs ``config.odometry``).

        Returns
        -------
        EstimationResult
            New consensus, constraints used and rejected, chosen hypothesis, timings, status.

        Notes
        -----
        Sections 4.1 (steps 1-3, the LS-lines, relations (2)-(3)) and 4.2 (relations (6)-(7));
        the guarantee: if X̃ contains the true pose, the scan's errors are within the declared
        bounds and the map is right, the new consensus contains the true pose.
        """
        if not isinstance(consensus, Consensus):
            raise ValidationError(
                f"consensus: expected a Consensus, found {type(consensus).__name__}"
            )
        cfg = self.config
        t_start = time.perf_counter()
        ranges = self._check_scan(scan)
        d_all = self.point_bounds(ranges)
        ws = self._ws if cfg.clip_to_workspace else None
        eb = self.sensor.bearing_bound if cfg.directed_gate else None
        match = match_scan(consensus, ranges, self._beam_angles, self.predict, self._seg,
                           d_all, cfg.matching, ws, eb)
        t_pred, t_assign = match.timings
        t_assign_total = [t_assign]
        hyp = match.pose.copy()
        score = float(match.scores[match.best])
        codes = match.codes.copy()
        fallbacks: list[SolverFallback] = []

        def finish(status: EstimationStatus, new: Consensus, used: tuple[LineConstraint, ...],
                   rejected: list[RejectedConstraint], loc: FusionResult | None,
                   ori: OrientationFusionResult | None, t_fit: float, t_fuse: float,
                   message: str) -> EstimationResult:
            if status.fused:
                new = self.clip(new)  # X̂ cut by the workspace's slabs, centred (sound)
            total = time.perf_counter() - t_start
            propagated = None
            if delay is not None:
                if cfg.odometry is None:
                    raise ConfigError("odometry: the configuration has no odometry bounds, "
                                      "needed to maintain the estimate through the delay")
                cmds = [delay] if isinstance(delay, MotionCommand) else list(delay)
                propagated = maintain_many(new, cmds, cfg.odometry)
            match_out = MatchResult(match.hypotheses, match.scores, match.best, match.assigned,
                                    codes, match.gates, match.matched, match.timings)
            return EstimationResult(
                status=status, consensus=new, prior=consensus, constraints=used,
                rejected=tuple(sorted(rejected, key=lambda r: r.segment)), hypothesis=hyp,
                hypothesis_score=score, match=match_out, location_fusion=loc,
                orientation_fusion=ori,
                timings=StageTimings(t_pred, t_assign_total[0], t_fit, t_fuse, total),
                message=message,
                propagated=propagated,
                solver_fallback=fallbacks[0] if fallbacks else None)

        if not match.matched:
            return finish(EstimationStatus.NO_MATCH, consensus, (), [], None, None, 0.0, 0.0,
                          f"best hypothesis score {score:.3g} > max_score "
                          f"{cfg.matching.max_score}")

        n_ret = int(np.isfinite(ranges).sum())
        n_unexp = int((codes == PointCode.UNEXPLAINED).sum())
        if (cfg.max_unexplained is not None and n_ret > 0
                and n_unexp > cfg.max_unexplained * n_ret):
            return finish(EstimationStatus.INCONSISTENT, consensus, (), [], None, None, 0.0,
                          0.0, f"{n_unexp} of {n_ret} returns fit no map segment for any pose "
                               f"of the consensus (> {cfg.max_unexplained:.0%})")
        # ------------------------------------------------------------- passes
        step = _OnlinePass(self, consensus, ranges, d_all, match.assigned, codes, fallbacks)
        passes = int(gating_passes(1, cfg.lines.gate_passes, step)[0])  # the shared loop
        t_assign_total[0] += step.t_gate
        if passes == 0:
            return finish(EstimationStatus.NO_CONSTRAINTS, consensus, (), step.pending[1],
                          None, None, step.t_fit, 0.0, "no segment gave a usable line")
        codes = step.codes
        status, new, used, loc, ori, message = step.out
        return finish(status, new, used, step.rejected, loc, ori, step.t_fit, step.t_fuse,
                      f"{message} (gating passes: {passes})")

    def _fit_lines(self, ranges: FloatArray, d_all: FloatArray, seg_of: np.ndarray,
                   codes: np.ndarray) -> tuple[list[_Line], list[RejectedConstraint]]:
        """Bounded orientation of each segment's line (points in beam order); updates codes."""
        acc = codes == _ACCEPTED
        lines: list[_Line] = []
        rejected: list[RejectedConstraint] = []
        K = self._alpha.shape[0]
        seg_of = np.ascontiguousarray(seg_of, dtype=np.int64)
        status, phi_hat, p_hat, phi_lo, phi_hi, counts, keep = fit_segment_lines(
            np.ascontiguousarray(ranges), self._beam_angles, np.ascontiguousarray(d_all),
            np.where(acc, seg_of, 0), acc, K, self._lp)  # the shared core's line bounds
        # trimmed or rejected points, in one assignment: accepted beams not kept
        codes[acc & ~keep] = _TRIMMED
        kept = np.flatnonzero(keep)  # the kept beams of the ok lines, in beam order
        by_seg = kept[np.argsort(seg_of[kept], kind="stable")]  # beam order per segment
        rho_all = ranges[by_seg]
        beta_all = self._beam_angles[by_seg]
        d_sel = d_all[by_seg]
        n_kept = np.bincount(seg_of[kept], minlength=K)
        ends = np.concatenate(([0], np.cumsum(n_kept))).tolist()
        st_l, n_l = status.tolist(), counts.tolist()
        ph_l, pp_l, lo_l, hi_l = phi_hat.tolist(), p_hat.tolist(), phi_lo.tolist(), phi_hi.tolist()
        alpha = self._alpha.tolist()
        ok = LineStatus.OK
        for k in np.flatnonzero(counts > 0).tolist():
            st = LineStatus(st_l[k])
            if st is not ok:
                n = n_l[k]
                msg = (f"{n} points < min_points {self._lp.min_points}"
                       if st is LineStatus.TOO_FEW else f"line status {st.name}")
                rejected.append(RejectedConstraint(k, _LINE_REASON[st], msg, None, n))
                continue
            e0, e1 = ends[k], ends[k + 1]
            fit = LineFit(st, ph_l[k], pp_l[k], lo_l[k], hi_l[k], math.nan, math.nan, e1 - e0)
            gamma = _line_interval(alpha[k], fit.phi_lo, fit.phi_hi)
            # slices of contiguous arrays: contiguous (the kernels' layout)
            lines.append(_Line(k, rho_all[e0:e1], beta_all[e0:e1], d_sel[e0:e1], fit, gamma))
        return lines, rejected

    def _orientation(self, consensus: Consensus, subset: Sequence[_Line]
                     ) -> tuple[float, float, float] | None:
        """X̃'s arc ∩ every γ, in order, as ``(c₀, lo, hi)`` (the arc is ``c₀ + [lo, hi]``).

        None when an interval misses the intersection of the previous ones (relation (7) on
        the circle, evaluated relative to ``c₀``, the prior's centre).
        """
        T = consensus.orientation
        if T.is_full:
            if not subset:
                return T.center, -math.pi, math.pi
            f = subset[0].fit
            c0 = float(self._alpha[subset[0].segment]) - 0.5 * (f.phi_lo + f.phi_hi)
            lo, hi = -math.inf, math.inf
        else:
            c0, lo, hi = T.center, -T.halfwidth, T.halfwidth
        for ln in subset:
            rel, half = line_arc(float(self._alpha[ln.segment]), ln.fit.phi_lo, ln.fit.phi_hi,
                                 c0)
            lo, hi, ok = intersect_arc(lo, hi, rel, half, ANGLE_TOL)  # relation (7)
            if not ok:
                return None
        return c0, lo, hi

    def _orientation_report(self, consensus: Consensus, chosen: Sequence[_Line], c0: float,
                            theta: AngleInterval) -> OrientationFusionResult:
        """The orientation fusion of the chosen lines as an :class:`OrientationFusionResult`.

        The fused arc is ``theta``, the one :meth:`_orientation` computed (relation (7), the
        shared :func:`~setfusion.fusion.orientation.intersect_arc`); each constraint's status is
        what it did to the arc current at its turn (:func:`~.orientation.fuse_orientation`'s
        policy: UNCHANGED within :data:`ANGLE_TOL`, TANGENT at a single angle, else REDUCED;
        the chosen lines are consistent, so none is EMPTY).
        """
        t0 = time.perf_counter()
        T = consensus.orientation
        lo, hi = (-math.inf, math.inf) if T.is_full else (-T.halfwidth, T.halfwidth)
        statuses: list[FusionStatus] = []
        for ln in chosen:
            rel, half = line_arc(float(self._alpha[ln.segment]), ln.fit.phi_lo, ln.fit.phi_hi,
                                 c0)
            lo2, hi2, _ = intersect_arc(lo, hi, rel, half, ANGLE_TOL)  # relation (7)
            before, after = 0.5 * (hi - lo), 0.5 * (hi2 - lo2)
            lo, hi = lo2, hi2
            if after >= before - ANGLE_TOL:
                statuses.append(FusionStatus.UNCHANGED)  # γ contains the current arc
            else:
                statuses.append(FusionStatus.TANGENT if after <= ANGLE_TOL
                                else FusionStatus.REDUCED)
        if theta.halfwidth <= ANGLE_TOL < T.halfwidth:
            status, message = FusionStatus.TANGENT, "the fused interval is a single angle"
        elif any(st is not FusionStatus.UNCHANGED for st in statuses):
            status, message = FusionStatus.REDUCED, ""
        else:
            status, message = FusionStatus.UNCHANGED, "no constraint narrows the interval"
        return OrientationFusionResult(status, theta, tuple(statuses), (),
                                       time.perf_counter() - t0, message)

    def _strip(self, ln: _Line, c0: float, lo: float, hi: float) -> tuple[int, float, float]:
        """Distance bound over Φ ∩ (αₘ − Θ̂), Θ̂ = c₀ + [lo, hi]; sets the line's bounds.

        Returns ``(status, strip lo, strip hi)`` with the strip ``rₘ − p₊ ≤ n(αₘ)ᵀt ≤ rₘ − p₋``.
        """
        k = ln.segment
        f_lo, f_hi, p_lo, p_hi, s_lo, s_hi, st = line_strip(
            ln.rho, ln.beta, ln.d, ln.rho.shape[0], ln.fit.phi_lo, ln.fit.phi_hi,
            float(self._alpha[k]), float(self._r[k]), c0, lo, hi, self._lp.robust)
        if st != 0:
            return int(st), math.nan, math.nan
        ln.phi_bounds = (float(f_lo), float(f_hi))
        ln.p_bounds = (float(p_lo), float(p_hi))
        return 0, float(s_lo), float(s_hi)

    def _evaluate(self, consensus: Consensus, subset: Sequence[_Line]
                  ) -> tuple[bool, tuple[float, float, float] | None, FusionResult | None, str]:
        """Orientation fusion, strips and the sequential closed-form test of a subset.

        Returns ``(consistent, (c₀, lo, hi), sequential cuts result, message)``; inconsistent
        when an interval misses, a distance bound fails over the fused orientation, or the
        sequential cuts (segment order) empty the set (an EMPTY there is certain). Sets each
        line's strip.
        """
        ori = self._orientation(consensus, subset)
        if ori is None:
            return False, None, None, "the orientation intervals do not intersect"
        c0, lo, hi = ori
        for ln in subset:
            st, s_lo, s_hi = self._strip(ln, c0, lo, hi)
            if st != 0:
                return False, ori, None, (f"segment {ln.segment}: distance bound "
                                          f"{LineStatus(st).name}")
            if math.isfinite(s_lo) and math.isfinite(s_hi) and s_lo < s_hi:
                # a kernel strip with valid bounds: no second validation
                ln.strip = Strip.from_trusted(self._normals[ln.segment], s_lo, s_hi)
            else:  # pragma: no cover - the constructor reports the bad bounds
                a = float(self._alpha[ln.segment])
                ln.strip = Strip(np.array([math.cos(a), math.sin(a)]), s_lo, s_hi)
        strips = [ln.strip for ln in subset if ln.strip is not None]
        # parallel strips (e.g. the two walls of a corridor) are intersected first: exact, and
        # one parallel cut of the intersection instead of two lossy sequential ones
        merged = merge_parallel_strips(strips, ellipsoid=consensus.location)
        if merged.empty and merged.disjoint is not None:
            i, j = merged.disjoint
            seq = merged.empty_result("sequential")
            return False, ori, seq, (f"segments {subset[i].segment} and {subset[j].segment}: "
                                     "their parallel strips are disjoint")
        seq = merged.expand(sequential_cuts(consensus.location, list(merged.strips)))
        if seq.status in (FusionStatus.EMPTY, FusionStatus.TANGENT):
            return False, ori, seq, seq.message
        return True, ori, seq, ""

    def _alone(self, consensus: Consensus, ln: _Line) -> tuple[RejectionReason | None, str]:
        """Consistency of one constraint with X̃ (arithmetic, no set objects)."""
        ori = self._orientation(consensus, [ln])
        if ori is None:
            return RejectionReason.ORIENTATION_MISSES, f"γ = {ln.gamma} misses the prior arc"
        st, s_lo, s_hi = self._strip(ln, *ori)
        if st != 0:
            reason = (RejectionReason.NEAR_SENSOR if st == LineStatus.NEAR_SENSOR
                      else RejectionReason.LINE_INCONSISTENT)
            return reason, f"distance bound {LineStatus(st).name}"
        a = float(self._alpha[ln.segment])
        n = np.array([math.cos(a), math.sin(a)])
        E = consensus.location
        tau = math.sqrt(float(n @ E.shape @ n))  # τ = √(aᵀPa)
        ac = float(n @ E.center)
        if (s_lo - ac) / tau > 1.0 + CUT_TOL or (s_hi - ac) / tau < -1.0 - CUT_TOL:
            return RejectionReason.STRIP_MISSES, (f"strip [{s_lo:.4g}, {s_hi:.4g}] misses the "
                                                  f"prior ellipse ([{ac - tau:.4g}, "
                                                  f"{ac + tau:.4g}] along n(αₘ))")
        return None, ""

    def _fuse_with_fallback(self, consensus: Consensus, strips: list[Strip],
                            seq: FusionResult, fallbacks: list[SolverFallback]) -> FusionResult:
        """``fuse`` with the configured method; on a ``SolverError`` a certified fallback.

        The fallback chain is ``sdp → exact → closed form`` and ``exact → closed form`` (the
        sequential closed-form cuts ``seq`` already computed: an outer bound of the
        intersection, sound whatever the solver did). Each fallback is recorded in
        ``fallbacks`` (reported as :attr:`EstimationResult.solver_fallback`); a run is never
        aborted by a solver fault.
        """
        method = self.config.method
        chain = [method] + (["exact"] if method == "sdp" else [])
        reason = ""
        for m in chain:
            try:
                res = fuse(consensus.location, strips, method=m)
            except SolverError as err:
                reason = (reason + "; " if reason else "") + f"{m}: {err}"
                continue
            if m != method:
                fallbacks.append(SolverFallback(method, m, reason))
            return res
        fallbacks.append(SolverFallback(method, "closed_form", reason))
        return seq

    def _fuse(self, consensus: Consensus, lines: list[_Line],
              rejected: list[RejectedConstraint], fallbacks: list[SolverFallback]
              ) -> tuple[EstimationStatus, Consensus, tuple[LineConstraint, ...],
                         FusionResult | None, OrientationFusionResult | None, str]:
        """Consistency tests, the q-relaxed choice of constraints, and the final fusion.

        1. Each constraint alone: its interval must meet X̃'s arc and its strip (distance bound
           over X̃'s arc ∩ γ) must meet X̃'s ellipse, else it is rejected (certainly wrong if X̃
           contains the pose).
        2. The rest, jointly (:meth:`_evaluate`). If inconsistent, the smallest m ≥ 1 for which
           some subsets without m constraints are consistent is found; the constraints common
           to *all* those subsets are fused (they contain the truth whenever at most m
           constraints are wrong, whichever they are) and the others are rejected. The total
           number of rejected inconsistent constraints may not exceed ``max_rejected``.
        """
        cfg = self.config
        q = cfg.max_rejected
        n_inc = 0
        live: list[_Line] = []

        def reject(ln: _Line, reason: RejectionReason, msg: str) -> None:
            nonlocal n_inc
            if reason in _INCONSISTENT:
                n_inc += 1
            rejected.append(RejectedConstraint(ln.segment, reason, msg, self._constraint(ln),
                                               ln.fit.n_points))

        for ln in lines:  # 1. alone
            reason, msg = self._alone(consensus, ln)
            if reason is None:
                live.append(ln)
            else:
                reject(ln, reason, msg)
        if not live:
            return (EstimationStatus.INCONSISTENT, consensus, (), None, None,
                    f"all {len(lines)} constraints rejected")
        M = len(live)
        last: list[tuple[tuple[int, ...], tuple]] = []

        def consistent(S: tuple[int, ...]) -> tuple[bool, str]:
            ev = self._evaluate(consensus, [live[i] for i in S])
            last[:] = [(S, ev)]  # the lines' strips are those of the last subset evaluated
            return ev[0], ev[3]

        choice = q_relaxed_choice(M, consistent,
                                  None if q is None else q - n_inc)  # 2. jointly, q-relaxed
        why = choice.why
        note = ""
        chosen = [live[i] for i in choice.common] if choice.common else None
        if chosen and choice.dropped:
            note = (f"{choice.n_subsets} consistent subsets without {choice.dropped} "
                    f"constraint(s); fused the {len(chosen)} common to all")
        if not chosen:
            for ln in live:
                reason = (RejectionReason.TOO_MANY_REJECTED if q is not None
                          else RejectionReason.JOINTLY_INCONSISTENT)
                reject(ln, reason, "no consistent subset within max_rejected"
                       + (f" (all together: {why})" if why else ""))
            return (EstimationStatus.INCONSISTENT, consensus, (), None, None,
                    f"no consistent subset of the {M} constraints (max_rejected {q})")
        if last and last[0][0] == choice.common:  # no need to test the chosen subset again
            ok, ori, seq, msg = last[0][1]
        else:
            ok, ori, seq, msg = self._evaluate(consensus, chosen)
        if not ok or ori is None or seq is None:  # pragma: no cover - common to consistent sets
            for ln in live:
                reject(ln, RejectionReason.JOINTLY_INCONSISTENT, msg)
            return (EstimationStatus.INCONSISTENT, consensus, (), None, None, msg)
        for ln in live:
            if ln not in chosen:
                reject(ln, RejectionReason.JOINTLY_INCONSISTENT,
                       f"not in every maximal consistent subset ({note}; all together: {why})")
        strips = [ln.strip for ln in chosen if ln.strip is not None]
        if cfg.method in ("closed_form", "sequential"):
            loc = seq  # fuse(..., "closed_form") with several strips is these sequential cuts
        else:
            loc = self._fuse_with_fallback(consensus, strips, seq, fallbacks)
        if loc.ellipsoid is None:
            for ln in chosen:
                reject(ln, RejectionReason.JOINTLY_INCONSISTENT,
                       f"joint {cfg.method} fusion {loc.status.value}: {loc.message}")
            return (EstimationStatus.INCONSISTENT, consensus, (), loc, None,
                    f"joint {cfg.method} fusion is {loc.status.value}")
        c0, lo, hi = ori
        theta = AngleInterval.from_trusted(c0 + 0.5 * (lo + hi), 0.5 * (hi - lo))  # rel. (7)
        ori_res = self._orientation_report(consensus, chosen, c0, theta)
        used = tuple(c for c in (self._constraint(ln) for ln in chosen) if c is not None)
        status = EstimationStatus.PARTIAL if n_inc else EstimationStatus.UPDATED
        new = Consensus(loc.ellipsoid, theta)
        return (status, new, used, loc, ori_res,
                f"{len(used)} constraints fused, {n_inc} inconsistent rejected"
                + (f"; {note}" if note else ""))

    def _constraint(self, ln: _Line) -> LineConstraint | None:
        if ln.strip is None:
            return None
        f = ln.fit
        fit = LineFit(f.status, f.phi, f.p, ln.phi_bounds[0], ln.phi_bounds[1], ln.p_bounds[0],
                      ln.p_bounds[1], f.n_points)
        return LineConstraint(ln.segment, fit, ln.gamma, ln.strip, f.n_points)
