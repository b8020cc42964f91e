"""The beam-set estimator: outlier-tolerant set-membership localization on an occupancy grid.

The C-estimator of the paper matches laser lines to map segments; on a real SLAM map a short,
jagged wall gives few lines and most points are ambiguous (``docs/real_data.md``). This
estimator matches nothing. Its measurement is the q-relaxed beam set of the scan
(:func:`setfusion.fusion.qrelaxed.qrelaxed_paving`, ``docs/qrelaxed.md``): every pose at which
all but at most ``q`` beams end within their bound ``δᵢ`` of the map's occupied cells. Between
scans the set is maintained by odometry as the C-estimator's is
(:func:`setfusion.estimator.maintenance.maintain`).

The state is a consensus ``X̂`` (ellipse × arc), or, after a global start, a cell set in
``(x, y, θ)`` (:mod:`setfusion.estimator.cells`: several places may fit one scan) with the
consensus that bounds it.

The cycle
---------
1. *Predict.* ``X̃ = maintain(X̂, u°)`` with the declared increment bounds. Cells, when the
   state has them, are moved by the box lemma below and covered by cells again
   (:mod:`setfusion.estimator.cells`).
2. *Pave.* ``S_q`` is paved inside ``X̃`` (its bounding box, the ellipse as a prior, hull
   refinement: the work grows with the boundary of ``S_q``) or, in cell mode, each live cell is
   tested as one box (:func:`setfusion.estimator.cells.cut`: the work grows with the cells).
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
5. *Global start.* :meth:`BeamSetEstimator.initial_global` starts from every cell of a grid
   (:attr:`BeamSetConfig.cell_xy` × :attr:`BeamSetConfig.cell_theta`) over the field's extent
   grown by ``ε_map + g`` — the free-space prior puts the robot's centre within it — with
   unknown heading. Cells become a consensus again when their bound has a largest semi-axis
   of at most :attr:`BeamSetConfig.converged_semi_axis`.
6. *Relocalization.* A consensus whose largest semi-axis exceeds
   :attr:`BeamSetConfig.relocalize_semi_axis` when a scan comes (a set the scans stopped
   cutting, after a run of uninformative scans) is replaced by the cells covering its box, its
   ellipse as a prior, and searched in cell mode until they converge again: a wider search in
   which the work grows with the cells, not with a paving budget that a wide set exhausts.

The guarantee and its conditions
--------------------------------
If the pose lies in the prior, every increment's error lies within the declared bounds, and
each scan that is fused has at most ``q`` bad beams (a beam is good when its range error is
within ``e_r``, its bearing error within ``e_β``, and it hits a surface within ``ε_map`` of an
occupied cell of the grid), then every ``X̂`` holds the pose: by ``docs/qrelaxed.md`` ("The
guarantee") for a scan, by the maintenance's containment for a prediction, and by the box
lemma and the cell set's operations (:mod:`setfusion.estimator.cells`) for cells. A global start
assumes only the last two conditions and the free-space prior: it needs no other prior. An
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
    paving_bound,
    q_from_fraction,
    qrelaxed_paving,
    search_box,
)
from ..sets import TWO_PI, AngleInterval, Ellipsoid
from ..validation import check_positive
from ..world.distance import DistanceField
from ..world.odometry import IncrementBounds, OdometryIncrement
from .cells import CellGrid, CellSet, Test, cut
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
    max_evaluations : int
        Box evaluations per scan of a consensus; beyond it the paving keeps what is left
        (sound, coarser). A cell set's test evaluates each live cell (or block) once.
    cell_xy : float
        The side of a cell of the global start's grid (in).
    cell_theta : float
        About the heading side of a cell (rad; the grid uses ``2π/round(2π/cell_theta)``).
    converged_semi_axis : float
        A cell set whose bound has a largest semi-axis ≤ this (in) becomes a consensus.
    relocalize_semi_axis : float or None
        A consensus whose largest semi-axis exceeds this (in) when a scan comes is searched as
        cells instead (the relocalization, module docstring step 6), until they converge.
        ``None``: never.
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
    max_evaluations: int = 100_000
    cell_xy: float = 4.0
    cell_theta: float = math.radians(2.0)
    converged_semi_axis: float = 24.0
    relocalize_semi_axis: float | None = 48.0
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
        for name in ("min_xy", "cell_xy", "cell_theta", "converged_semi_axis"):
            check_positive(getattr(self, name), name)
        if self.relocalize_semi_axis is not None:
            check_positive(self.relocalize_semi_axis, "relocalize_semi_axis")
        v = self.max_evaluations
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValidationError(f"max_evaluations: expected an integer >= 1, found {v!r}")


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
    """The estimator's set: a consensus, and in cell mode the cells it bounds.

    Attributes
    ----------
    consensus : Consensus
        Ellipse × arc holding the pose (in cell mode: holding every live cell).
    cells : CellSet or None
        Cell mode: the cells holding the pose (:mod:`setfusion.estimator.cells`).
    """

    consensus: Consensus
    cells: CellSet | None = None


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
        """Every cell of the global grid (:meth:`global_grid`), with unknown heading."""
        cells = CellSet.full(self.global_grid())
        return BeamState(cells.bound(), cells)

    def global_grid(self) -> CellGrid:
        """The cells of a global search: the field's extent grown by ``ε_map + g``.

        The free-space prior puts the robot's centre within ``ε_map + g`` of a free seed, and
        every seed lies in the extent, so the grown extent holds the centre.
        """
        x0, x1, y0, y1 = self.field.extent()
        grow = self.beam_bounds.map_error + self.field.seed_gap  # ε_map + g
        cfg = self.config
        return CellGrid.over([x0 - grow, x1 + grow, y0 - grow, y1 + grow], cfg.cell_xy,
                             cfg.cell_theta)

    # ------------------------------------------------------------------ the cycle
    def predict(self, state: BeamState, increment: OdometryIncrement) -> BeamState:
        """Step 1: ``X̃ = maintain(X̂, u°)``; cells moved by the box lemma and covered.

        Cells moved wholly off the grid hold no pose the conditions allow (the grid holds the
        free space): the set then restarts from every cell, a global search.
        """
        if state.cells is None:
            return BeamState(maintain(state.consensus, increment, self.odometry))
        moved = CellSet.covering(state.cells.grid, (
            propagate_boxes(b, increment, self.odometry) for b in state.cells.chunks()))
        if moved.count == 0:
            moved = CellSet.full(moved.grid)
        return BeamState(moved.bound(), moved)

    def correct(self, state: BeamState, beams: BeamSet) -> BeamUpdate:
        """Steps 2–4: pave the scan's beam set inside ``state`` and bound it."""
        t0 = time.perf_counter()
        cfg = self.config
        n_valid = beams.n_valid
        q = q_from_fraction(cfg.q_fraction, n_valid) if n_valid else 0
        if n_valid == 0:
            return BeamUpdate(state, BeamStatus.UNCHANGED, 0, 0, 0, None,
                              time.perf_counter() - t0)
        if state.cells is not None:
            return self._correct_cells(state, state.cells, beams, q, t0)
        limit = cfg.relocalize_semi_axis
        cons = state.consensus
        if limit is not None and cons.max_semi_axis > limit:  # step 6: search it as cells
            cells = CellSet.covering(self.global_grid(),
                                     [search_box(cons.location, cons.orientation)])
            return self._correct_cells(state, cells, beams, q, t0, prior=cons.location)
        res = self._pave(state, beams, q)
        if res.boxes.shape[0] == 0:  # more than q bad beams, or the pose is not in X̃
            return BeamUpdate(state, BeamStatus.EMPTY, q, n_valid, res.evaluations,
                              res.status, time.perf_counter() - t0)
        if not self._fits_well(state, beams, res):  # step 4: every pose fits it badly
            return BeamUpdate(state, BeamStatus.UNRELIABLE, q, n_valid, res.evaluations,
                              res.status, time.perf_counter() - t0)
        new = BeamState(self._tighten(state.consensus, _bound_of(res.boxes)))
        return BeamUpdate(new, BeamStatus.REDUCED, q, n_valid, res.evaluations, res.status,
                          time.perf_counter() - t0)

    def _pave(self, state: BeamState, beams: BeamSet, q: int) -> PavingResult:
        """``S_q`` inside a consensus: its box, the ellipse as a prior, hull refinement."""
        cfg = self.config
        cons = state.consensus
        return qrelaxed_paving(
            self.field, beams, self.beam_bounds, q,
            search_box(cons.location, cons.orientation), prior=cons.location,
            config=PavingConfig(min_xy=cfg.min_xy, max_evaluations=cfg.max_evaluations,
                                refine="hull"))

    def _cell_test(self, beams: BeamSet, q: int, prior: Ellipsoid | None = None) -> Test:
        """The q-relaxed test of boxes as leaves (:data:`setfusion.estimator.cells.Test`)."""
        def test(boxes: FloatArray, min_xy: float, min_theta: float) -> PavingResult:
            return qrelaxed_paving(self.field, beams, self.beam_bounds, q, boxes, prior=prior,
                                   config=PavingConfig(min_xy=min_xy, min_theta=min_theta,
                                                       max_evaluations=boxes.shape[0],
                                                       refine="all"))
        return test

    def _correct_cells(self, state: BeamState, cells: CellSet, beams: BeamSet, q: int,
                       t0: float, prior: Ellipsoid | None = None) -> BeamUpdate:
        """Steps 2–5 in cell mode: cut the cells by ``S_q``, test the fit, bound the rest.

        ``prior``: the ellipse of the consensus the cells were made from (step 6), a box
        outside it is discarded. An ``EMPTY`` or ``UNRELIABLE`` scan keeps ``state``.
        """
        n_valid = beams.n_valid
        res = cut(cells, self._cell_test(beams, q, prior))
        evaluations = res.evaluations
        kept = res.cells
        if kept.count == 0:  # more than q bad beams, or the pose is not in the cells
            return BeamUpdate(state, BeamStatus.EMPTY, q, n_valid, evaluations,
                              PavingStatus.EMPTY, time.perf_counter() - t0)
        f = self.config.fit_fraction
        m = q_from_fraction(float(f), n_valid) if f is not None else q
        if m < q and (res.fewest_bad is None or res.fewest_bad > m):  # step 4: S_m inside
            again = cut(kept, self._cell_test(beams, m, prior))
            evaluations += again.evaluations
            if again.cells.count == 0:  # no pose of the cells fits with at most m bad beams
                return BeamUpdate(state, BeamStatus.UNRELIABLE, q, n_valid, evaluations,
                                  PavingStatus.REDUCED, time.perf_counter() - t0)
        bound = kept.bound()
        new = (BeamState(bound) if bound.max_semi_axis <= self.config.converged_semi_axis
               else BeamState(bound, kept))  # step 5: converged to a consensus
        return BeamUpdate(new, BeamStatus.REDUCED, q, n_valid, evaluations,
                          PavingStatus.REDUCED, time.perf_counter() - t0)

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
        bound = _bound_of(res.boxes)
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


def _bound_of(boxes: FloatArray) -> Consensus:
    """The paving's bound of ``boxes`` (merged first: the hull's cost stays bounded)."""
    b = paving_bound(merge_boxes(boxes, _BOUND_BOXES))
    return Consensus(b.location, b.orientation)
