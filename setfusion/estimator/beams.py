"""The beam-set estimator: outlier-tolerant set-membership localization on an occupancy grid.

The C-estimator of the paper matches laser lines to map segments; on a real SLAM map a short,
jagged wall gives few lines and most points are ambiguous (``docs/real_data.md``). This
estimator matches nothing. Its measurement is the q-relaxed beam set of the scan
(:func:`setfusion.fusion.qrelaxed.qrelaxed_paving`, ``docs/qrelaxed.md``): every pose at which
all but at most ``q`` beams end within their bound ``δᵢ`` of the map's occupied cells. Between
scans the set is maintained by odometry as the C-estimator's is
(:func:`setfusion.estimator.maintenance.maintain`).

The state is a consensus ``X̂`` (ellipse × arc), or, after a global start, a set of boxes in
``(x, y, θ)`` (several places may fit one scan) with the consensus that bounds them.

The cycle
---------
1. *Predict.* ``X̃ = maintain(X̂, u°)`` with the declared increment bounds. Boxes, when the
   state has them, are moved by the box lemma below and merged into at most
   :attr:`BeamSetConfig.max_boxes` boxes (the hull of a group of boxes holds the group).
2. *Pave.* ``S_q`` is paved inside ``X̃`` (its bounding box, the ellipse as a prior, hull
   refinement: the work grows with the boundary of ``S_q``) or, in box mode, inside the boxes
   (``refine="all"``, components kept apart, leaves scaled to the boxes' extent).
3. *Bound.* ``X̂`` is the paving's bound (the minimum-area ellipse of the kept boxes' corners ×
   the arc of their headings), its arc intersected with ``X̃``'s, and its ellipse the
   least-trace ellipse holding the bound's ∩ ``X̃``'s (both hold the pose;
   :func:`setfusion.fusion.pencil.intersection_bound`). A scan that cuts a set across a
   corridor has a bound up to √2 times longer along it than ``X̃``; without this, a set cut
   scan after scan grows along the corridor by that factor each time.
4. *Empty, or fitting nowhere well.* An empty ``S_q`` inside ``X̃`` means that more than ``q``
   beams are bad or that the pose is not in ``X̃``; the status says so (``EMPTY``) and ``X̃``
   is kept. A scan that no pose of ``X̃`` fits with at most ``m = ⌊fit_fraction · n_valid⌋``
   bad beams (``S_m`` provably empty there; :attr:`BeamSetConfig.fit_fraction`, below ``q``)
   is not fused either (``UNRELIABLE``, ``X̃`` kept). On the shared logs a good scan fits its
   reference pose with 0–2 bad beams of 130–180, and the scans whose sets missed the
   reference fitted best with nearly ``q``: the scan's own bad beams at the pose were more
   than ``q``, and a wrong pose just within ``q`` gave a small, wrong set
   (``docs/real_data.md``, "Scans that fit nowhere well").
5. *Global start.* :meth:`BeamSetEstimator.initial_global` starts from the whole grid with
   unknown heading, in box mode. Boxes become a consensus again when they form one component
   whose bound has a largest semi-axis of at most :attr:`BeamSetConfig.converged_semi_axis`.

The guarantee and its conditions
--------------------------------
If the pose lies in the prior, every increment's error lies within the declared bounds, and
each scan that is fused has at most ``q`` bad beams (a beam is good when its range error is
within ``e_r``, its bearing error within ``e_β``, and it hits a surface within ``ε_map`` of an
occupied cell of the grid), then every ``X̂`` holds the pose: by ``docs/qrelaxed.md`` ("The
guarantee") for a scan, by the maintenance's containment for a prediction, and by the box
lemma for boxes. A global start assumes only the last two conditions: it needs no prior. An
``EMPTY`` status says that the conditions failed for that scan (or before it); ``X̃`` is kept,
and is then guaranteed only if the pose was in it. A scan that is not fused (``EMPTY``,
``UNRELIABLE``) needs no condition: keeping ``X̃`` only loses its information. The fit test
itself guarantees nothing; it makes it less likely that a scan with more than ``q`` bad beams
is fused.

The box lemma
-------------
Let ``X = (p, θ)`` lie in the box of centre ``(c, θ_c)`` and half-widths ``(h_x, h_y, h_θ)``,
and let the true increment be ``u = u° + e`` with ``|e_x| ≤ b_x``, ``|e_y| ≤ b_y``,
``|e_θ| ≤ b_θ`` (:meth:`setfusion.world.odometry.IncrementBounds.limits`). The new pose is
``X ⊕ u = (p + R(θ)(u°_xy + e_xy), θ + u°_θ + e_θ)``. Write ``R(θ)w = R(θ_c)w + (R(θ) −
R(θ_c))w``: the second term has norm at most ``ρ = 2 sin(min(h_θ, π)/2)·|w|`` (a chord), and
``|w| ≤ √((|u°_x| + b_x)² + (|u°_y| + b_y)²)``; ``R(θ_c)e_xy`` has components at most
``|cos θ_c| b_x + |sin θ_c| b_y`` and ``|sin θ_c| b_x + |cos θ_c| b_y``. So ``X ⊕ u`` lies in the
box of centre ``(c + R(θ_c)u°_xy, θ_c + u°_θ)`` and half-widths
``(h_x + |cos θ_c| b_x + |sin θ_c| b_y + ρ, h_y + |sin θ_c| b_x + |cos θ_c| b_y + ρ,
h_θ + b_θ)``. ∎ The float computation is covered by widening each half-width by
``10⁻¹²`` times the magnitudes involved (far more than a few roundings of ``2⁻⁵³``).

Notes
-----
Paper, section 3: X̃ = maintain(X̂, command), X̂ = estimate(X̃, scan). The beam set replaces the
line constraints of section 4.1 with the q-relaxed intersection of ``docs/qrelaxed.md``;
``docs/real_data.md`` says why, and what it gives on the real logs.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass

import numpy as np

from .._typing import FloatArray, Pose
from ..errors import ValidationError
from ..fusion.pencil import intersection_bound
from ..fusion.qrelaxed import (
    PAVING_SLACK_RTOL,
    BeamBounds,
    BeamSet,
    PavingConfig,
    PavingResult,
    PavingStatus,
    bad_beam_bounds,
    cluster_boxes,
    global_box,
    paving_bound,
    q_from_fraction,
    qrelaxed_paving,
    search_box,
)
from ..sets import TWO_PI, AngleInterval, Ellipsoid
from ..validation import check_positive
from ..world.distance import DistanceField
from ..world.odometry import IncrementBounds, OdometryIncrement
from .maintenance import maintain
from .state import Consensus

_BOUND_BOXES = 2048  # boxes bounded by one ellipse at most (merged beyond)

__all__ = [
    "BeamSetConfig",
    "BeamSetEstimator",
    "BeamState",
    "BeamStatus",
    "BeamUpdate",
    "merge_boxes",
    "propagate_boxes",
]


@dataclass(frozen=True)
class BeamSetConfig:
    """Settings of the beam-set estimator (module docstring).

    Attributes
    ----------
    q_fraction : float
        Bad beams tolerated per scan, as a fraction of its valid beams (``[0, 1)``):
        ``q = ⌊q_fraction · n_valid⌋``. A declared bound, like the error bounds.
    min_xy : float
        Smallest paving leaf (in).
    leaf_ratio : float
        In box mode, leaves are ``span / (2 · leaf_ratio)`` (``span`` the boxes' extent),
        clipped to ``[min_xy, global_min_xy]``.
    max_evaluations : int
        Box evaluations per scan; beyond it the paving keeps what is left (sound, coarser).
    global_min_xy : float
        Leaf size of a search of the whole grid (in); its heading leaf is
        ``global_min_xy / median beam length``.
    global_max_evaluations : int
        Box evaluations of a search of the whole grid.
    max_boxes : int
        Boxes carried from one scan to the next in box mode (merged beyond it).
    converged_semi_axis : float
        Boxes forming one component whose bound has a largest semi-axis ≤ this (in) become a
        consensus.
    fit_fraction : float or None
        A scan is fused only when some pose of the search region fits it with at most
        ``⌊fit_fraction · n_valid⌋`` bad beams (``[0, 1)``; from ``q_fraction`` on, the test
        passes every scan that fits within ``q``); otherwise its status is ``UNRELIABLE`` and
        the set is the prediction (module docstring, step 4). ``None``: no test.
        **Calibrated** on the shared logs, not derived (``docs/real_data.md``, "Scans that fit
        nowhere well").
    """

    q_fraction: float = 0.10
    min_xy: float = 1.0
    leaf_ratio: float = 16.0
    max_evaluations: int = 100_000
    global_min_xy: float = 6.0
    global_max_evaluations: int = 1_500_000
    max_boxes: int = 4096
    converged_semi_axis: float = 24.0
    fit_fraction: float | None = 0.05

    def __post_init__(self) -> None:
        if not 0.0 <= float(self.q_fraction) < 1.0:
            raise ValidationError(f"q_fraction: expected a number in [0, 1), found "
                                  f"{self.q_fraction!r}")
        f = self.fit_fraction
        if f is not None and (isinstance(f, bool) or not isinstance(f, int | float)
                              or not 0.0 <= float(f) < 1.0):
            raise ValidationError(f"fit_fraction: expected None or a number in [0, 1), found "
                                  f"{f!r}")
        for name in ("min_xy", "leaf_ratio", "global_min_xy", "converged_semi_axis"):
            check_positive(getattr(self, name), name)
        for name in ("max_evaluations", "global_max_evaluations", "max_boxes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValidationError(f"{name}: expected an integer >= 1, found {v!r}")


class BeamStatus(enum.Enum):
    """What a correction did.

    Attributes
    ----------
    REDUCED
        The scan's beam set bounded the new set.
    UNCHANGED
        The scan has no valid beam: the set is the prediction.
    EMPTY
        Nothing fitted the scan inside the prediction: more than ``q`` beams are bad, or the
        pose is not in the prediction. The set is the prediction.
    UNRELIABLE
        The scan fitted, but no pose of the prediction with at most
        ``⌊fit_fraction · n_valid⌋`` bad beams: it is not fused, and the set is the prediction.
    """

    REDUCED = "reduced"
    UNCHANGED = "unchanged"
    EMPTY = "empty"
    UNRELIABLE = "unreliable"


@dataclass(frozen=True)
class BeamState:
    """The estimator's set: a consensus, and in box mode the boxes it bounds.

    Attributes
    ----------
    consensus : Consensus
        Ellipse × arc holding the pose (in box mode: holding every box).
    boxes : ndarray, shape (K, 6), or None
        Box mode: ``(x_lo, x_hi, y_lo, y_hi, θ_lo, θ_hi)`` boxes holding the pose.
    """

    consensus: Consensus
    boxes: FloatArray | None = None

    @property
    def n_components(self) -> int:
        """Connected components of the boxes (1 for a consensus)."""
        return 1 if self.boxes is None else max(len(cluster_boxes(self.boxes)), 1)


@dataclass(frozen=True)
class BeamUpdate:
    """A correction's result: the new state, its status and the paving's record.

    Attributes
    ----------
    state : BeamState
        ``X̂``.
    status : BeamStatus
        What the correction did.
    q : int
        Bad beams tolerated in this scan.
    n_valid : int
        Valid beams of the scan.
    evaluations : int
        Box evaluations, all pavings of the scan together.
    paving : PavingStatus or None
        The last paving's status (``BUDGET_EXHAUSTED``: sound but coarser).
    seconds : float
        Wall time of the correction.
    """

    state: BeamState
    status: BeamStatus
    q: int
    n_valid: int
    evaluations: int
    paving: PavingStatus | None
    seconds: float


def propagate_boxes(boxes: FloatArray, increment: OdometryIncrement,
                    bounds: IncrementBounds) -> FloatArray:
    """Boxes holding ``X ⊕ u`` for every ``X`` in ``boxes`` and every admissible ``u``.

    The box lemma of the module docstring, row by row.
    """
    b = np.asarray(boxes, dtype=float)
    bx, by, bt = bounds.limits(increment)
    cx, cy, ct = (b[:, 0] + b[:, 1]) / 2, (b[:, 2] + b[:, 3]) / 2, (b[:, 4] + b[:, 5]) / 2
    hx, hy, ht = (b[:, 1] - b[:, 0]) / 2, (b[:, 3] - b[:, 2]) / 2, (b[:, 5] - b[:, 4]) / 2
    c, s = np.abs(np.cos(ct)), np.abs(np.sin(ct))
    ux, uy, ut = increment.dx, increment.dy, increment.dtheta
    w = math.hypot(abs(ux) + bx, abs(uy) + by)  # |w| ≤ √((|u°x| + bx)² + (|u°y| + by)²)
    rho = 2.0 * np.sin(np.minimum(ht, math.pi) / 2.0) * w  # ρ = 2 sin(h_θ/2)|w|
    nx = cx + np.cos(ct) * ux - np.sin(ct) * uy  # c + R(θ_c)u°
    ny = cy + np.sin(ct) * ux + np.cos(ct) * uy
    nt = ct + ut  # θ_c + u°_θ
    hx2 = hx + c * bx + s * by + rho  # h_x + |cos|b_x + |sin|b_y + ρ
    hy2 = hy + s * bx + c * by + rho  # h_y + |sin|b_x + |cos|b_y + ρ
    ht2 = ht + bt  # h_θ + b_θ
    slack = PAVING_SLACK_RTOL * (np.abs(nx) + np.abs(ny) + np.abs(nt) + w + 1.0 + hx2 + hy2)
    hx2, hy2 = hx2 + slack, hy2 + slack
    ht2 = ht2 + PAVING_SLACK_RTOL * (np.abs(nt) + 1.0)
    out = np.stack([nx - hx2, nx + hx2, ny - hy2, ny + hy2, nt - ht2, nt + ht2], axis=1)
    _cap_headings(out)
    return out


def _cap_headings(b: FloatArray) -> None:
    """Rows whose heading interval reaches the circle become the circle: width ``TWO_PI``.

    The toolkit's circle is an interval of float width ``TWO_PI`` (as
    :func:`setfusion.fusion.qrelaxed.global_box`'s ``[−π, π]``); its upper end is stepped down
    until the float width is at most that.
    """
    full = b[:, 5] - b[:, 4] >= TWO_PI
    if not full.any():
        return
    lo = (b[full, 4] + b[full, 5]) / 2 - math.pi
    hi = lo + TWO_PI
    for _ in range(8):
        over = hi - lo > TWO_PI
        if not over.any():
            break
        hi[over] = np.nextafter(hi[over], -np.inf)
    b[full, 4], b[full, 5] = lo, hi


def merge_boxes(boxes: FloatArray, max_boxes: int, theta_scale: float = 100.0) -> FloatArray:
    """At most ``max_boxes`` boxes whose union holds ``boxes``: hulls of groups of them.

    Groups are made by splitting the centres at the median of their widest coordinate
    (headings scaled by ``theta_scale`` inches per radian) until there are ``max_boxes``; the
    hull of a group holds each of its boxes. Headings are kept unwrapped as given.
    """
    b = np.asarray(boxes, dtype=float)
    if b.shape[0] <= max_boxes:
        return b
    centres = np.stack([(b[:, 0] + b[:, 1]) / 2, (b[:, 2] + b[:, 3]) / 2,
                        theta_scale * (b[:, 4] + b[:, 5]) / 2], axis=1)
    groups = [np.arange(b.shape[0])]
    while len(groups) < max_boxes:
        groups.sort(key=len)
        g = groups.pop()
        if g.shape[0] < 2:
            groups.append(g)
            break
        c = centres[g]
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        order = np.argsort(c[:, axis], kind="stable")
        half = g.shape[0] // 2
        groups += [g[order[:half]], g[order[half:]]]
    out = np.array([[b[g, 0].min(), b[g, 1].max(), b[g, 2].min(), b[g, 3].max(),
                     b[g, 4].min(), b[g, 5].max()] for g in groups])
    _cap_headings(out)  # a hull of headings past the circle: all of it
    return out


def _wrap_boxes(boxes: FloatArray) -> FloatArray:
    """Headings of each box moved by a multiple of 2π so that its centre lies in ``[−π, π)``."""
    b = boxes.copy()
    k = np.floor(((b[:, 4] + b[:, 5]) / 2 + math.pi) / (2 * math.pi))
    b[:, 4] -= 2 * math.pi * k
    b[:, 5] -= 2 * math.pi * k
    return b


class BeamSetEstimator:
    """The beam-set estimator on a distance field (module docstring).

    Parameters
    ----------
    distance_field : DistanceField
        The grid's field (inches).
    beam_bounds : BeamBounds
        The declared range, bearing and map errors (``docs/qrelaxed.md``, "Definition").
    odometry : IncrementBounds
        The declared increment bounds.
    config : BeamSetConfig, optional
        Settings.
    """

    def __init__(self, distance_field: DistanceField, beam_bounds: BeamBounds,
                 odometry: IncrementBounds, config: BeamSetConfig | None = None) -> None:
        if not isinstance(distance_field, DistanceField):
            raise ValidationError(f"distance_field: expected a DistanceField, found "
                                  f"{type(distance_field).__name__}")
        self.field = distance_field
        self.beam_bounds = beam_bounds
        self.odometry = odometry
        self.config = config if config is not None else BeamSetConfig()

    # ------------------------------------------------------------------ states
    def initial(self, pose: Pose, radius: float, heading_halfwidth: float) -> BeamState:
        """A disk of ``radius`` × ``± heading_halfwidth`` around ``pose``."""
        return BeamState(Consensus.around(pose, radius, heading_halfwidth))

    def initial_global(self) -> BeamState:
        """The whole grid with unknown heading (box mode)."""
        box = global_box(self.field)
        return BeamState(self._bound_of(box), box)

    def _bound_of(self, boxes: FloatArray) -> Consensus:
        # the bound of merged boxes holds the boxes; merging keeps the hull's cost bounded
        b = paving_bound(merge_boxes(boxes, _BOUND_BOXES))
        return Consensus(b.location, b.orientation)

    # ------------------------------------------------------------------ the cycle
    def predict(self, state: BeamState, increment: OdometryIncrement) -> BeamState:
        """Step 1: ``X̃ = maintain(X̂, u°)``; boxes moved by the box lemma and merged."""
        if state.boxes is None:
            return BeamState(maintain(state.consensus, increment, self.odometry))
        moved = merge_boxes(_wrap_boxes(propagate_boxes(state.boxes, increment,
                                                        self.odometry)),
                            self.config.max_boxes)
        return BeamState(self._bound_of(moved), moved)

    def correct(self, state: BeamState, beams: BeamSet) -> BeamUpdate:
        """Steps 2–4: pave the scan's beam set inside ``state`` and bound it."""
        t0 = time.perf_counter()
        cfg = self.config
        n_valid = beams.n_valid
        q = q_from_fraction(cfg.q_fraction, n_valid) if n_valid else 0
        if n_valid == 0:
            return BeamUpdate(state, BeamStatus.UNCHANGED, 0, 0, 0, None,
                              time.perf_counter() - t0)
        res = self._pave(state, beams, q)
        if res.boxes.shape[0] == 0:  # more than q bad beams, or the pose is not in X̃
            return BeamUpdate(state, BeamStatus.EMPTY, q, n_valid, res.evaluations,
                              res.status, time.perf_counter() - t0)
        if not self._fits_well(state, beams, res):  # step 4: every pose fits it badly
            return BeamUpdate(state, BeamStatus.UNRELIABLE, q, n_valid, res.evaluations,
                              res.status, time.perf_counter() - t0)
        if state.boxes is None:
            new = BeamState(self._tighten(state.consensus, self._bound_of(res.boxes)))
        else:
            new = self._from_boxes(res.boxes)
        return BeamUpdate(new, BeamStatus.REDUCED, q, n_valid, res.evaluations, res.status,
                          time.perf_counter() - t0)

    def _pave(self, state: BeamState, beams: BeamSet, q: int) -> PavingResult:
        cfg = self.config
        cons = state.consensus
        if state.boxes is None:  # a consensus: its box, the ellipse as a prior, hull refinement
            return qrelaxed_paving(
                self.field, beams, self.beam_bounds, q,
                search_box(cons.location, cons.orientation), prior=cons.location,
                config=PavingConfig(min_xy=cfg.min_xy, max_evaluations=cfg.max_evaluations,
                                    refine="hull"))
        boxes = state.boxes
        span = max(float(np.max(boxes[:, 1]) - np.min(boxes[:, 0])),
                   float(np.max(boxes[:, 3]) - np.min(boxes[:, 2])))
        leaf = min(cfg.global_min_xy, max(cfg.min_xy, span / (2.0 * cfg.leaf_ratio)))
        budget = cfg.global_max_evaluations if boxes.shape[0] == 1 else cfg.max_evaluations
        return qrelaxed_paving(self.field, beams, self.beam_bounds, q, boxes,
                               prior=cons.location,
                               config=PavingConfig(min_xy=leaf, max_evaluations=budget,
                                                   refine="all"))

    def _fits_well(self, state: BeamState, beams: BeamSet, res: PavingResult) -> bool:
        """Step 4: whether ``S_m`` (``m = ⌊fit_fraction · n_valid⌋``) is not provably empty.

        Cheapest first: a pose the paving of ``S_q`` certified with at most ``m`` bad beams
        (:attr:`~setfusion.fusion.qrelaxed.PavingResult.fewest_bad`); then the centres of
        ``X̃`` and of the paving's bound, where they lie in a kept box, by their bound on the
        bad beams (:func:`~setfusion.fusion.qrelaxed.bad_beam_bounds`; the paving refines the
        boundary of ``S_q``, where the counts are near ``q``, and may certify no centre near the
        best fit); last, ``S_m`` paved inside the boxes kept for ``S_q``, which hold it
        (``S_m ⊆ S_q``, the same priors).
        """
        cfg = self.config
        if cfg.fit_fraction is None:
            return True
        m = q_from_fraction(float(cfg.fit_fraction), beams.n_valid)
        if m >= res.q or (res.fewest_bad is not None and res.fewest_bad <= m):
            return True
        bound = self._bound_of(res.boxes)
        poses = [p for p in (state.consensus.pose, bound.pose) if res.contains(p)]
        if poses and int(bad_beam_bounds(self.field, beams, self.beam_bounds,
                                         np.array(poses)).min()) <= m:
            return True
        again = qrelaxed_paving(self.field, beams, self.beam_bounds, m, res.boxes,
                                prior=state.consensus.location,
                                config=PavingConfig(min_xy=cfg.min_xy,
                                                    max_evaluations=cfg.max_evaluations,
                                                    refine="hull"))
        return again.boxes.shape[0] > 0

    def _from_boxes(self, boxes: FloatArray) -> BeamState:
        """Box mode, or a consensus once the boxes are one small component (step 5)."""
        bound = self._bound_of(boxes)
        if (bound.max_semi_axis <= self.config.converged_semi_axis
                and len(cluster_boxes(boxes, gap_xy=self.config.global_min_xy)) == 1):
            return BeamState(bound)
        return BeamState(bound, merge_boxes(boxes, self.config.max_boxes))

    @staticmethod
    def _tighten(prior: Consensus, bound: Consensus) -> Consensus:
        """Step 3: the bound's arc ∩ the prior's; one ellipse holding both ellipses' intersection.

        The least-trace member of their pencil (:func:`~setfusion.fusion.pencil.intersection_bound`;
        it is one of the two when neither is bettered). Both hold the pose, so their
        intersection does; a provably empty intersection would contradict that, and the
        smaller of the two is then kept (rounding cannot make either unsound).
        """
        pb = intersection_bound(bound.location, prior.location)
        location: Ellipsoid
        if pb.ellipsoid is not None:
            location = pb.ellipsoid
        else:
            location = (bound.location if bound.location.volume <= prior.location.volume
                        else prior.location)
        arc = bound.orientation.intersect(prior.orientation)
        orientation: AngleInterval = arc if arc is not None else bound.orientation
        return Consensus(location, orientation)
