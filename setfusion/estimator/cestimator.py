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
import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .._typing import FloatArray, IntArray
from ..errors import ConfigError, SolverError, ValidationError
from ..fusion.api import fuse
from ..fusion.closed_form import sequential_cuts
from ..fusion.merge import merge_parallel_strips
from ..fusion.orientation import (
    ARC_EMPTY,
    OrientationFusionResult,
    fuse_arcs,
    orientation_result,
)
from ..fusion.pencil import PencilStatus, intersection_bound
from ..fusion.result import FusionResult, FusionStatus
from ..sets import AngleInterval, Ellipsoid, Strip
from ..tolerances import ANGLE_TOL, SHALLOW_CUT_MARGIN
from ..world.laser import LaserSensor, Scan
from ..world.maps import WorldMap
from ..world.odometry import MotionCommand, OdometryIncrement
from .config import CEstimatorConfig
from .constraints import LineConstraint, RejectedConstraint, RejectionReason, strip_misses
from .core import (
    LineStrip,
    clip_to_slabs,
    fit_segment_lines,
    gating_passes,
    line_strip,
    workspace_record,
)
from .lines import LineFit, LineStatus, point_error_bound
from .maintenance import Motion, maintain_many
from .matching import (
    MatchResult,
    PointCode,
    gate_points,
    match_scan,
    serial_predictor,
)
from .records import laser_record, line_params, segment_table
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
        The orientation fusion that gave the consensus's arc (relation (7)): its interval is
        ``consensus.orientation``, its ``constraint_status`` what each of ``constraints`` did
        to the arc current at its turn (None when nothing was fused).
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


class _Line(NamedTuple):
    """One segment's line during fusion: its points, its fit and its interval γ (internal)."""

    segment: int
    rho: FloatArray
    beta: FloatArray
    d: FloatArray
    fit: LineFit
    arc: tuple[float, float]  # γ as (centre, half-width), the kernel's numbers (relation (3))
    gamma: AngleInterval  # the same γ as an arc of the circle


class _Gated(NamedTuple):
    """One gating pass: its gate, the codes after fitting, and the lines fitted from it."""

    gate: np.ndarray  # PointCode per beam
    codes: np.ndarray  # the gate with the trimmed points marked
    lines: list[_Line]
    rejected: list[RejectedConstraint]  # segments that gave no line


class _Evaluation(NamedTuple):
    """Orientation fusion, strips and sequential cuts of one subset of the lines."""

    consistent: bool
    message: str  # why not, when inconsistent
    arc: tuple[float, float, float, list[int]] | None  # fuse_arcs: (c₀, lo, hi, codes)
    bounds: tuple[LineStrip, ...]  # per line, over the fused orientation
    strips: tuple[Strip, ...]
    location: FusionResult | None  # the sequential closed-form cuts


class _Outcome(NamedTuple):
    """What one pass's fusion decided: the cycle's result before the clip and the delay."""

    status: EstimationStatus
    consensus: Consensus
    constraints: tuple[LineConstraint, ...]
    rejected: list[RejectedConstraint]
    location: FusionResult | None
    orientation: OrientationFusionResult | None
    message: str

    @classmethod
    def unchanged(cls, status: EstimationStatus, prior: Consensus,
                  rejected: list[RejectedConstraint], message: str,
                  location: FusionResult | None = None) -> _Outcome:
        """Nothing fused: the consensus is the maintained one."""
        return cls(status, prior, (), rejected, location, None, message)


@dataclass
class _Clock:
    """Wall time (s) per stage of a cycle, accumulated over its passes."""

    prediction: float
    assignment: float
    fitting: float = 0.0
    fusion: float = 0.0


class _Scan(NamedTuple):
    """The scan as every pass reads it: ranges (inf: no return), ``dᵢ``, the mapping 𝓕."""

    ranges: FloatArray
    d: FloatArray
    assigned: IntArray


def _n_inconsistent(rejected: Sequence[RejectedConstraint]) -> int:
    return sum(r.reason in _INCONSISTENT for r in rejected)


class _OnlinePass:
    """The C-estimator's :class:`~setfusion.estimator.core.PassStep` for its one scan (row 0).

    Pass 1 fits the lines of the matching's gate (computed with X̃ by
    :func:`~.matching.match_scan`); a later pass re-gates with the consensus adopted by the
    previous one, and when that gate is the adopted pass's, its lines and fusion would be
    computed again exactly (same points, same X̃), so the adopted pass is kept. The fusion is
    the estimator's own (:meth:`CEstimator._fuse`).
    """

    def __init__(self, est: CEstimator, prior: Consensus, scan: _Scan, gate: np.ndarray,
                 clock: _Clock, fallbacks: list[SolverFallback]) -> None:
        self.est, self.prior, self.scan, self.clock, self.fallbacks = (est, prior, scan, clock,
                                                                       fallbacks)
        self.first_gate = gate
        self.pending: _Gated | None = None  # the pass just gated
        self.adopted: tuple[_Gated, _Outcome] | None = None  # the last pass fused
        self.repeat = False  # whether the pending pass is the adopted one again

    def lines(self, rows: np.ndarray, k: int) -> np.ndarray:
        gate = self.first_gate
        if k > 0 and self.adopted is not None:  # re-gate with the previous pass's consensus
            t0 = time.perf_counter()
            gate = self.est._gate(self.adopted[1].consensus, self.scan)
            self.clock.assignment += time.perf_counter() - t0
            self.repeat = bool(np.array_equal(gate, self.adopted[0].gate))
            if self.repeat:
                return np.array([True])  # the adopted pass had lines
        t0 = time.perf_counter()
        self.pending = self.est._lines(self.scan, gate)
        self.clock.fitting += time.perf_counter() - t0
        return np.array([bool(self.pending.lines)])

    def fuse(self, rows: np.ndarray) -> np.ndarray:
        if not self.repeat and self.pending is not None:
            t0 = time.perf_counter()
            self.adopted = (self.pending, self.est._fuse(self.prior, self.pending,
                                                          self.fallbacks))
            self.clock.fusion += time.perf_counter() - t0
        return np.array([self.adopted is not None and self.adopted[1].status.fused])


class CEstimator:
    """The C-estimator of the paper (sections 3-4) on a known map with a bounded-error laser.

    Parameters
    ----------
    world : WorldMap
        The map 𝓜 (its visible segments).
    sensor : LaserSensor
        The laser and its declared error bounds: any field of view and bearing layout, and its
        mount on the robot (the scans are read with it, the lines fitted about it, the
        consensus is the robot's pose; ``docs/theory.md``, "Line bounds" and "The gate").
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
        self._lp = line_params(cfg.lines, cfg.trim_threshold, cfg.max_trim_fraction)
        self._laser = laser_record(sensor)  # β̃ = β + m_θ and the mount m
        self._beam_angles = self._laser.bearings  # writeable: one kernel signature
        self._mount = (self._laser.mount_x, self._laser.mount_y)
        self._predict = serial_predictor(world, sensor)
        # the workspace prior, as the shared core builds it for the prediction too
        self._ws = workspace_record(world, cfg.clip_to_workspace, cfg.robot_radius)
        ws = self._ws
        self._slabs = list(zip(ws.slab_a.tolist(), ws.slab_lo.tolist(), ws.slab_hi.tolist(),
                               strict=True))
        self._workspace = tuple(Strip.half_space(a, b) for a, b in zip(ws.A, ws.b.tolist(),
                                                                       strict=True))
        # the gate's priors: the workspace (clip) and ε_β (directed gate), or None
        self._gate_priors = (ws if cfg.clip_to_workspace else None,
                             sensor.bearing_bound if cfg.directed_gate else None)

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

    @staticmethod
    def _keep_prior(fused: Consensus, prior: Consensus) -> Consensus:
        """The least-trace ellipse holding ``fused ∩ prior`` (``CEstimatorConfig.keep_prior``).

        The fused arc already lies in the prior's (relation (7)). The pencil of two ellipses
        that share the pose is never empty; if rounding ever said so, the fused set is kept.
        """
        pb = intersection_bound(fused.location, prior.location)
        if pb.status is PencilStatus.FIRST or pb.ellipsoid is None:
            return fused
        return Consensus(pb.ellipsoid, fused.orientation)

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
    def predict(self, poses: FloatArray, beams: IntArray | slice
                ) -> tuple[FloatArray, IntArray]:
        """Predicted ideal scans ``(ranges, segment)`` at robot ``poses`` for the given beams."""
        return self._predict(poses, beams)

    # ----------------------------------------------------------------- the cycle
    def estimate(
        self,
        consensus: Consensus,
        scan: Scan,
        *,
        delay: Motion | Sequence[Motion] | None = None,
    ) -> EstimationResult:
        """One estimation cycle: the new consensus X̂ from the maintained X̃ and a scan.

        Parameters
        ----------
        consensus : Consensus
            The maintained consensus X̃ at the time of the scan (assumed to contain the pose).
        scan : Scan
            The measured scan, of the estimator's sensor (its beams and mount,
            :meth:`~setfusion.world.laser.LaserSensor.scan_ranges`); invalid beams are no
            returns, and ``scan.true_segment`` is never read (a real scan has none).
        delay : MotionCommand, OdometryIncrement or a sequence of them, optional
            Motion executed during the estimation delay τ; maintained after the estimate into
            :attr:`EstimationResult.propagated` with ``config.odometry``
            (:func:`~setfusion.estimator.maintenance.maintain`).

        Returns
        -------
        EstimationResult
            New consensus, constraints used and rejected, chosen hypothesis, timings, status.

        Raises
        ------
        ConfigError
            A ``delay`` is given and the configuration has no odometry bounds.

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
        if delay is not None and cfg.odometry is None:
            raise ConfigError("odometry: the configuration has no odometry bounds, needed to "
                              "maintain the estimate through the delay")
        t_start = time.perf_counter()
        ranges = self.sensor.scan_ranges(scan)
        d = point_error_bound(ranges, self.sensor.range_bound, self.sensor.bearing_bound)
        # 1-2. hypotheses, the nearest prediction's mapping 𝓕 and the gate of X̃
        match = match_scan(consensus, ranges, self._beam_angles, self.predict, self._seg, d,
                           cfg.matching, *self._gate_priors, self._mount)
        clock = _Clock(*match.timings)
        fallbacks: list[SolverFallback] = []
        # 3-5. lines with bounds, constraints, the fused consensus (over the gating passes)
        out, codes = self._update(consensus, _Scan(ranges, d, match.assigned), match, clock,
                                  fallbacks)
        new = self.clip(out.consensus) if out.status.fused else out.consensus  # X̂ ∩ C, centred
        if cfg.keep_prior and out.status.fused:  # X̂ ∩ X̃ in one ellipse (both hold the pose)
            new = self._keep_prior(new, consensus)
        total = time.perf_counter() - t_start
        propagated = None
        if delay is not None and cfg.odometry is not None:  # 6. maintenance through τ
            cmds = ([delay] if isinstance(delay, MotionCommand | OdometryIncrement)
                    else list(delay))
            propagated = maintain_many(new, cmds, cfg.odometry)
        return EstimationResult(
            status=out.status, consensus=new, prior=consensus, constraints=out.constraints,
            rejected=tuple(sorted(out.rejected, key=lambda r: r.segment)),
            hypothesis=match.pose.copy(), hypothesis_score=float(match.scores[match.best]),
            match=replace(match, codes=codes), location_fusion=out.location,
            orientation_fusion=out.orientation,
            timings=StageTimings(clock.prediction, clock.assignment, clock.fitting,
                                 clock.fusion, total),
            message=out.message, propagated=propagated,
            solver_fallback=fallbacks[0] if fallbacks else None)

    def _update(self, prior: Consensus, scan: _Scan, match: MatchResult, clock: _Clock,
                fallbacks: list[SolverFallback]) -> tuple[_Outcome, np.ndarray]:
        """Steps 3-5 after the matching: the scan test, then the gating passes.

        Returns the outcome and the per-beam codes of the pass it comes from.
        """
        cfg = self.config
        codes = match.codes.copy()
        if not match.matched:
            return _Outcome.unchanged(
                EstimationStatus.NO_MATCH, prior, [],
                f"best hypothesis score {float(match.scores[match.best]):.3g} > max_score "
                f"{cfg.matching.max_score}"), codes
        n_ret = int(np.isfinite(scan.ranges).sum())
        n_unexp = int((codes == PointCode.UNEXPLAINED).sum())
        if (cfg.max_unexplained is not None and n_ret > 0
                and n_unexp > cfg.max_unexplained * n_ret):
            return _Outcome.unchanged(
                EstimationStatus.INCONSISTENT, prior, [],
                f"{n_unexp} of {n_ret} returns fit no map segment for any pose of the "
                f"consensus (> {cfg.max_unexplained:.0%})"), codes
        step = _OnlinePass(self, prior, scan, codes, clock, fallbacks)
        passes = int(gating_passes(1, cfg.lines.gate_passes, step)[0])  # the shared loop
        if step.adopted is None:
            assert step.pending is not None  # pass 1 was gated and gave no line
            return _Outcome.unchanged(EstimationStatus.NO_CONSTRAINTS, prior,
                                      step.pending.rejected, "no segment gave a usable line"
                                      ), step.pending.codes
        gated, out = step.adopted
        return out._replace(message=f"{out.message} (gating passes: {passes})"), gated.codes

    def _gate(self, consensus: Consensus, scan: _Scan) -> np.ndarray:
        """The scan's gate codes for ``consensus`` (:func:`~.matching.gate_points`)."""
        has = np.isfinite(scan.ranges) & (scan.assigned >= 0)
        codes = np.where(np.isfinite(scan.ranges), PointCode.UNASSIGNED,
                         PointCode.NO_RETURN).astype(np.int8)
        codes[has], _ = gate_points(consensus, scan.ranges[has], self._beam_angles[has],
                                    scan.assigned[has], self._seg, scan.d[has],
                                    *self._gate_priors, self._mount)
        return codes

    def _lines(self, scan: _Scan, gate: np.ndarray) -> _Gated:
        """Step 3: the bounded line of each segment from the gated points, in beam order."""
        codes = gate.copy()
        acc = codes == _ACCEPTED
        assigned = np.ascontiguousarray(scan.assigned, dtype=np.int64)
        sl = fit_segment_lines(np.ascontiguousarray(scan.ranges), self._beam_angles,
                               np.ascontiguousarray(scan.d), np.where(acc, assigned, 0), acc,
                               self._alpha, self._lp)  # the shared core's line bounds
        codes[acc & ~sl.keep] = _TRIMMED  # accepted beams not kept
        kept = np.flatnonzero(sl.keep)  # the kept beams of the ok lines, in beam order
        by_seg = kept[np.argsort(assigned[kept], kind="stable")]  # beam order per segment
        rho_all = scan.ranges[by_seg]
        beta_all = self._beam_angles[by_seg]
        d_all = scan.d[by_seg]
        ends = np.concatenate(([0], np.cumsum(np.bincount(assigned[kept],
                                                          minlength=self._alpha.shape[0]))))
        ends_l, st_l, n_l = ends.tolist(), sl.status.tolist(), sl.n.tolist()
        fits = zip(sl.phi_hat.tolist(), sl.p_hat.tolist(), sl.phi_lo.tolist(),
                   sl.phi_hi.tolist(), sl.gamma_c.tolist(), sl.gamma_w.tolist(), strict=True)
        lines: list[_Line] = []
        rejected: list[RejectedConstraint] = []
        for k, (ph, pp, f_lo, f_hi, g_c, g_w) in enumerate(fits):
            if n_l[k] == 0:
                continue
            st = LineStatus(st_l[k])
            if st is not LineStatus.OK:
                msg = (f"{n_l[k]} points < min_points {self._lp.min_points}"
                       if st is LineStatus.TOO_FEW else f"line status {st.name}")
                rejected.append(RejectedConstraint(k, _LINE_REASON[st], msg, None, n_l[k]))
                continue
            e0, e1 = ends_l[k], ends_l[k + 1]
            fit = LineFit(st, ph, pp, f_lo, f_hi, math.nan, math.nan, e1 - e0)
            # slices of contiguous arrays: contiguous (the kernels' layout)
            lines.append(_Line(k, rho_all[e0:e1], beta_all[e0:e1], d_all[e0:e1], fit,
                               (g_c, g_w), AngleInterval.from_trusted(g_c, g_w)))
        return _Gated(gate, codes, lines, rejected)

    # ----------------------------------------------------------------- fusion
    def _orientation(self, prior: Consensus, subset: Sequence[_Line]
                     ) -> tuple[float, float, float, list[int]]:
        """X̃'s arc ∩ every γ of ``subset`` in order (relation (7)): ``(c₀, lo, hi, codes)``."""
        T = prior.orientation
        codes = np.empty(len(subset), dtype=np.int64)
        c0, lo, hi = fuse_arcs(T.center, T.halfwidth,
                               np.array([ln.arc[0] for ln in subset], dtype=np.float64),
                               np.array([ln.arc[1] for ln in subset], dtype=np.float64),
                               ANGLE_TOL, codes)
        return c0, lo, hi, codes.tolist()

    def _bounds(self, ln: _Line, c0: float, lo: float, hi: float) -> LineStrip:
        """The line's distance bound over the fused orientation ``c₀ + [lo, hi]``, its strip."""
        k = ln.segment
        return line_strip(ln.rho, ln.beta, ln.d, ln.fit.phi_lo, ln.fit.phi_hi,
                          float(self._alpha[k]), float(self._r[k]), c0, lo, hi, self._lp.robust,
                          *self._mount)

    def _strip(self, ln: _Line, b: LineStrip) -> Strip:
        """The :class:`~setfusion.sets.Strip` ``lo ≤ n(αₘ)ᵀt ≤ hi`` of a bound with status 0."""
        if math.isfinite(b.lo) and math.isfinite(b.hi) and b.lo < b.hi:
            return Strip.from_trusted(self._normals[ln.segment], b.lo, b.hi)  # no re-check
        return Strip(self._normals[ln.segment], b.lo, b.hi)  # pragma: no cover - reports

    def _evaluate(self, prior: Consensus, subset: Sequence[_Line]) -> _Evaluation:
        """Orientation fusion, strips and the sequential closed-form test of a subset.

        Inconsistent when an interval misses, a distance bound fails over the fused
        orientation, two parallel strips are disjoint, or the sequential cuts (segment order)
        empty the set (an EMPTY there is certain).
        """
        arc = self._orientation(prior, subset)
        if ARC_EMPTY in arc[3]:
            return _Evaluation(False, "the orientation intervals do not intersect", None, (), (),
                               None)
        bounds = tuple(self._bounds(ln, *arc[:3]) for ln in subset)
        for ln, b in zip(subset, bounds, strict=True):
            if b.status != 0:
                return _Evaluation(False, f"segment {ln.segment}: distance bound "
                                          f"{LineStatus(b.status).name}", arc, (), (), None)
        strips = tuple(self._strip(ln, b) for ln, b in zip(subset, bounds, strict=True))
        # parallel strips (e.g. the two walls of a corridor) are intersected first: exact, and
        # one parallel cut of the intersection instead of two lossy sequential ones
        merged = merge_parallel_strips(strips, ellipsoid=prior.location)
        if merged.empty and merged.disjoint is not None:
            i, j = merged.disjoint
            return _Evaluation(False, f"segments {subset[i].segment} and {subset[j].segment}: "
                                      "their parallel strips are disjoint", arc, bounds, strips,
                               merged.empty_result("sequential"))
        seq = merged.expand(sequential_cuts(prior.location, list(merged.strips)))
        ok = seq.status not in (FusionStatus.EMPTY, FusionStatus.TANGENT)
        return _Evaluation(ok, "" if ok else seq.message, arc, bounds, strips, seq)

    def _alone(self, prior: Consensus, ln: _Line
               ) -> tuple[RejectionReason | None, str, LineConstraint | None]:
        """Consistency of one constraint with X̃, and the constraint it forms with X̃ alone."""
        c0, lo, hi, codes = self._orientation(prior, [ln])
        if codes[0] == ARC_EMPTY:
            return (RejectionReason.ORIENTATION_MISSES, f"γ = {ln.gamma} misses the prior arc",
                    None)
        b = self._bounds(ln, c0, lo, hi)
        if b.status != 0:
            reason = (RejectionReason.NEAR_SENSOR if b.status == LineStatus.NEAR_SENSOR
                      else RejectionReason.LINE_INCONSISTENT)
            return reason, f"distance bound {LineStatus(b.status).name}", None
        strip = self._strip(ln, b)
        con = self._constraint(ln, b, strip)
        E = prior.location
        if strip_misses(E, strip):
            n = strip.normal
            return RejectionReason.STRIP_MISSES, (
                f"strip [{b.lo:.4g}, {b.hi:.4g}] misses the prior ellipse "
                f"([{-E.support(-n):.4g}, {E.support(n):.4g}] along n(αₘ))"), con
        return None, "", con

    def _fuse_with_fallback(self, consensus: Consensus, strips: Sequence[Strip],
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
                res = fuse(consensus.location, list(strips), method=m, on_solver_error="raise")
            except SolverError as err:
                reason = (reason + "; " if reason else "") + f"{m}: {err}"
                continue
            if m != method:
                fallbacks.append(SolverFallback(method, m, reason))
            return res
        fallbacks.append(SolverFallback(method, "closed_form", reason))
        return seq

    def _fuse(self, prior: Consensus, gated: _Gated,
              fallbacks: list[SolverFallback]) -> _Outcome:
        """Step 4-5: consistency tests, the q-relaxed choice of constraints, the final fusion.

        1. Each constraint alone: its interval must meet X̃'s arc and its strip (distance bound
           over X̃'s arc ∩ γ) must meet X̃'s ellipse, else it is rejected (certainly wrong if X̃
           contains the pose).
        2. The rest, jointly (:meth:`_evaluate`). If inconsistent, the smallest m ≥ 1 for which
           some subsets without m constraints are consistent is found; the constraints common
           to *all* those subsets are fused (they contain the truth whenever at most m
           constraints are wrong, whichever they are) and the others are rejected. The total
           number of rejected inconsistent constraints may not exceed ``max_rejected``.
        3. The chosen constraints' orientation and location fusion (the configured method).
        """
        cfg = self.config
        rejected = list(gated.rejected)
        live: list[_Line] = []
        alone: dict[int, LineConstraint | None] = {}
        for ln in gated.lines:  # 1. alone
            reason, msg, alone[ln.segment] = self._alone(prior, ln)
            if reason is None:
                live.append(ln)
            else:
                rejected.append(RejectedConstraint(ln.segment, reason, msg, alone[ln.segment],
                                                   ln.fit.n_points))
        if not live:
            return _Outcome.unchanged(EstimationStatus.INCONSISTENT, prior, rejected,
                                      f"all {len(gated.lines)} constraints rejected")

        def reject(lines: Sequence[_Line], reason: RejectionReason, msg: str) -> None:
            rejected.extend(RejectedConstraint(ln.segment, reason, msg, alone[ln.segment],
                                               ln.fit.n_points) for ln in lines)

        q = cfg.max_rejected  # 2. jointly, q-relaxed; each subset evaluated once
        evaluate = functools.cache(lambda S: self._evaluate(prior, [live[i] for i in S]))
        choice = q_relaxed_choice(len(live), lambda S: evaluate(S)[:2],
                                  None if q is None else q - _n_inconsistent(rejected))
        why = f" (all together: {choice.why})" if choice.why else ""
        if not choice.common:
            reject(live, RejectionReason.TOO_MANY_REJECTED if q is not None
                   else RejectionReason.JOINTLY_INCONSISTENT,
                   "no consistent subset within max_rejected" + why)
            return _Outcome.unchanged(EstimationStatus.INCONSISTENT, prior, rejected,
                                      f"no consistent subset of the {len(live)} constraints "
                                      f"(max_rejected {q})")
        chosen = [live[i] for i in choice.common]
        ev = evaluate(choice.common)
        note = (f"{choice.n_subsets} consistent subsets without {choice.dropped} "
                f"constraint(s); fused the {len(chosen)} common to all"
                if choice.dropped else "")
        reject([ln for ln in live if ln not in chosen], RejectionReason.JOINTLY_INCONSISTENT,
               f"not in every maximal consistent subset ({note}; all together: {choice.why})")
        if not ev.consistent or ev.arc is None or ev.location is None:  # pragma: no cover
            reject(chosen, RejectionReason.JOINTLY_INCONSISTENT, ev.message)  # (a subset of
            return _Outcome.unchanged(EstimationStatus.INCONSISTENT, prior, rejected,  # a
                                      ev.message)  # consistent subset, so far never met)
        if cfg.method in ("closed_form", "sequential"):  # 3. the chosen constraints
            loc = ev.location  # fuse(..., "closed_form") of several strips: these cuts
        else:
            loc = self._fuse_with_fallback(prior, ev.strips, ev.location, fallbacks)
        if loc.ellipsoid is None:
            reject(chosen, RejectionReason.JOINTLY_INCONSISTENT,
                   f"joint {cfg.method} fusion {loc.status.value}: {loc.message}")
            return _Outcome.unchanged(EstimationStatus.INCONSISTENT, prior, rejected,
                                      f"joint {cfg.method} fusion is {loc.status.value}", loc)
        orientation = orientation_result(prior.orientation, *ev.arc)  # relation (7)
        used = tuple(self._constraint(ln, b, s)
                     for ln, b, s in zip(chosen, ev.bounds, ev.strips, strict=True))
        n_inc = _n_inconsistent(rejected)
        return _Outcome(EstimationStatus.PARTIAL if n_inc else EstimationStatus.UPDATED,
                        Consensus(loc.ellipsoid, orientation.interval), used, rejected, loc,
                        orientation, f"{len(used)} constraints fused, {n_inc} inconsistent "
                        "rejected" + (f"; {note}" if note else ""))

    @staticmethod
    def _constraint(ln: _Line, b: LineStrip, strip: Strip) -> LineConstraint:
        """The line's constraint: γ and the strip, with Φ′ and [p₋, p₊] as its line's bounds."""
        f = ln.fit
        fit = LineFit(f.status, f.phi, f.p, b.phi_lo, b.phi_hi, b.p_lo, b.p_hi, f.n_points)
        return LineConstraint(ln.segment, fit, ln.gamma, strip, f.n_points)
