"""THE shared prediction path: the constraints and the uncertainty a scan would give at a pose.

The C-estimator's hypothesis matching and the SUF planner both predict scans with
:func:`setfusion.world.cast_scan`; this module turns an ideal (noise-free) predicted scan into
exactly the constraints the estimator would compute from it (:func:`predict_constraints`) and
fuses them with a prior (:func:`predict_uncertainty`), for many poses at once.

What "exactly" means: for a pose ``X``, a prior ``PriorModel(R, w)`` (a disk of radius ``R``
around ``X[:2]`` and the arc ``θ ± w``) and a
:class:`~setfusion.estimator.config.CEstimatorConfig` (the default unless given), the result
equals what
:meth:`setfusion.estimator.cestimator.CEstimator.estimate` with that configuration and
closed-form fusion returns for ``Consensus.around(X, R, w)`` and the ideal scan from ``X``
(tested to 1e-9 with the defaults). Both run the shared core (:mod:`setfusion.estimator.core`):

* the same gate (:func:`~setfusion.estimator.matching.gate_beams`: the workspace prior's exact
  support in the facing test and the directed gate when configured) and the same gating passes
  (one loop, :func:`~setfusion.estimator.core.gating_passes`: pass k > 1 gates with the
  consensus of pass k − 1; a pass that yields no constraint leaves the previous one);
* the same scan-consistency test (``max_unexplained``) on the first pass;
* the same line bounds (trimming included) applied to the ideal points with the sensor's
  declared bounds;
* the same orientation fusion (relation (7), :func:`setfusion.fusion.orientation.intersect_arc`,
  in segment order) and the same distance bounds (each line's orientation bound narrowed by the
  fused orientation);
* the same location fusion: parallel strips intersected first
  (:func:`setfusion.fusion.merge.merge_parallel_strips_batch`, the estimator's
  :func:`~setfusion.fusion.merge.merge_parallel_strips` batched), then sequential closed-form
  cuts in segment order (:func:`setfusion.fusion.closed_form.sequential_cuts_batch`), then the
  workspace's centred slabs (:func:`~setfusion.estimator.core.centred_slabs`).

On ideal data the estimator's hypothesis choice (the consensus centre predicts the scan
exactly) and its q-relaxed consistency tests do nothing, so they are not repeated here. With
``method="sdp"`` or ``"exact"`` the estimator's sets are smaller than predicted here.

θ-invariance (full-circle field of view, laser on the rotation axis). With ``fov = 2π`` and
uniformly spaced beams ``βᵢ = β₀ + iδ`` (``δ = 2π/B``; the symmetric spread ``β₀ = −π`` or
explicit uniform bearings) on a laser mounted at the robot's origin (any mount heading),
poses ``(x, y, θ)`` and ``(x, y, θ + kδ)`` cast the same world-frame rays, so they see the same
world points with the beam indices shifted by ``k``. Every quantity above is invariant under
that rotation: the strips are in world coordinates and their bounds use ``ρᵢ cos(φ − βᵢ)``
(invariant when φ and βᵢ shift together), the gate uses distances only, and the orientation
intervals move with θ (their half-widths, relative to θ, do not change). Therefore the fused
location set and the orientation half-width depend on θ only through its *beam phase*
``(θ − θ₀) mod δ`` (:func:`rotation_step` gives δ). :func:`predict_uncertainty` accepts poses in
any order, groups them by ``(x, y, beam phase)`` (phases equal within :data:`BEAM_PHASE_TOL` of
δ), casts once per group and broadcasts. With any other layout (a partial field of view,
irregular bearings) or a laser off the rotation axis (a turn moves it) every pose is its own
group, cast with the sensor's bearings and mount. :func:`predict_uncertainty_grid` is the grid
form (``xs × ys × thetas``).

Shared rays (beams on a lattice, laser on the rotation axis). With any field of view whose
beams lie on a lattice ``βᵢ = β₀ + iδ``
(:attr:`~setfusion.world.laser.LaserSensor.lattice_step`), poses ``(x, y, θ)`` and
``(x, y, θ + kδ)`` still cast the same world rays, beam i of the second being beam ``i + k`` of
the first, though they see different windows of them. So the rows of a call are grouped by
``(x, y, beam phase)`` (:meth:`~setfusion.world.laser.LaserSensor.shared_rays`), each group's
lattice rays are cast once and every row reads its window. Pass 1's gate is shared too: it
gates each row with its X̃, the disk of radius R around ``(x, y)`` and the arc ``θ ± w``, and
a point's gate code depends on θ only through the point's world ray (its placement
``W = X + ρu(θ + β)``, its radius ``d + ρ·2 sin(w/2)`` and the directed rule's direction),
while the facing test reads the disk alone; each lattice ray is gated once per group
(:func:`~setfusion.estimator.core.gate_rows`). Everything after (the scan-consistency count
over the row's own beams, lines, fusion, later passes gated by each row's consensus) runs per
row. The numbers are each pose's own up to the rounding of the ray directions
(``tests/test_shared_rays.py``: codes equal, strips to 1e-9), and a pose's group, offset and
reference heading do not depend on how the call is chunked, so neither do its numbers.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._numba import kernel_array
from .._typing import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import ConfigError, ValidationError
from ..fusion.closed_form import (
    STATUS_EMPTY,
    STATUS_UNCHANGED,
)
from ..fusion.pencil import intersection_bound_rows
from ..tolerances import BEAM_PHASE_TOL
from ..validation import check_positive, check_shape
from ..world.laser import LaserSensor, RayShare
from ..world.maps import WorldMap
from .config import CEstimatorConfig
from .core import (
    LINE_ACTIVE,
    LINE_NOT_SEEN,
    LINE_ORIENTATION_REJECTED,
    GateBatch,
    alloc_outputs,
    clip_to_slabs,
    fuse_strips,
    gate_rows,
    gating_passes,
    pass_rows,
    workspace_record,
)
from .lines import point_error_bound
from .records import LaserRecord, laser_record, line_params, segment_table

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
    "rotation_step",
]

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
    gate_reach : ndarray, shape (P,)
        ``ϱ``: the largest ``|ĉ − X| + a_max`` over the consensuses that gated a pass after the
        first (centre ĉ, largest semi-axis a_max, X the pose), and at least the prior radius
        R₀ (pass 1 gates with X̃). Every gate of the prediction at X therefore reads only
        segments near the disk of radius ϱ about X; the SUF field's segment cull checks its
        radius against it (:mod:`planning.field`).
    """

    area: FloatArray
    max_semi_axis: FloatArray
    min_semi_axis: FloatArray
    theta_halfwidth: FloatArray
    n_constraints: IntArray
    status: np.ndarray
    gate_reach: FloatArray


# ----------------------------------------------------------------------------- helpers
def _check_inputs(world: WorldMap, sensor: LaserSensor) -> None:
    if not isinstance(world, WorldMap):
        raise ValidationError(f"world: expected a WorldMap, found {type(world).__name__}")
    if not isinstance(sensor, LaserSensor):
        raise ValidationError(f"sensor: expected a LaserSensor, found {type(sensor).__name__}")


def _check_config(config: CEstimatorConfig | None) -> CEstimatorConfig:
    if config is None:
        return CEstimatorConfig()
    if not isinstance(config, CEstimatorConfig):
        raise ConfigError(f"config: expected a CEstimatorConfig, found {type(config).__name__}")
    return config


class _Setup:
    """What the passes read, built once per call: segments, workspace, line parameters."""

    def __init__(self, world: WorldMap, sensor: LaserSensor, config: CEstimatorConfig) -> None:
        self.seg = segment_table(world)
        self.ws = workspace_record(world, config.clip_to_workspace, config.robot_radius)
        self.lp = line_params(config.lines, config.trim_threshold, config.max_trim_fraction)
        self.config = config
        self.sensor = sensor
        self.world = world
        self.laser = laser_record(sensor)  # β̃ = β + m_θ and the mount


class _Location(NamedTuple):
    """The location fusion of the adopted constraints with X̃, per row (the passes' own)."""

    centers: FloatArray
    shapes: FloatArray
    status: IntArray
    empty: BoolArray
    reach: FloatArray  # ϱ per row (PredictedUncertainty.gate_reach)
    prior_centers: FloatArray  # X̃ per row: the disk of the prior around the pose
    prior_shapes: FloatArray


def _compute(setup: _Setup, poses: FloatArray, prior: PriorModel | None
             ) -> tuple[PredictedConstraints, _Location]:
    """Cast and run the gating passes on each row of ``poses`` (shared rays cast once).

    Returns the adopted constraints and their location fusion with X̃ (meaningful only with
    a ``prior``).
    """
    seg = setup.world.segments
    K = len(seg)
    P = poses.shape[0]
    out = alloc_outputs(P, K)
    R = 1.0 if prior is None else prior.location_radius  # no prior: unused
    loc = _Location(poses[:, :2].copy(),  # a copy: written below, never the caller's poses
                    np.broadcast_to((R * R) * np.eye(2), (P, 2, 2)).copy(),
                    np.full(P, STATUS_UNCHANGED, dtype=np.int64), np.zeros(P, dtype=np.bool_),
                    np.full(P, R), poses[:, :2], np.broadcast_to((R * R) * np.eye(2), (P, 2, 2)))
    prior_w = math.pi if prior is None else prior.theta_halfwidth
    if K == 0:
        out.fused_lo[:] = poses[:, 2] - prior_w
        out.fused_hi[:] = poses[:, 2] + prior_w
    # no prior: no gate, so a second pass would gate the same way
    n_passes = 1 if prior is None else setup.config.lines.gate_passes
    share = None if prior is None or K == 0 else setup.sensor.shared_rays(poses)
    for rows, step in _pass_steps(setup, poses, prior, share, K):
        gating_passes(rows.shape[0], n_passes, step)  # the loop the estimator runs, batched
        for o, r in zip(out, step.out, strict=True):
            o[rows] = r
        for o, r in zip(loc[:5], (step.centers, step.shapes, step.status, step.empty,
                                  step.reach), strict=True):  # the prior is the poses' own
            o[rows] = r
    normals = np.broadcast_to(seg.normal[None, :, :], (P, K, 2))
    pc = PredictedConstraints(
        normals=normals, lo=out.lo, hi=out.hi, theta_lo=out.theta_lo, theta_hi=out.theta_hi,
        active=out.code == LINE_ACTIVE,
        segment=np.broadcast_to(np.arange(K, dtype=np.int64)[None, :], (P, K)),
        code=out.code.astype(np.int8), n_points=out.n_points, fused_theta_lo=out.fused_lo,
        fused_theta_hi=out.fused_hi,
    )
    return pc, loc


class _BatchPass:
    """The prediction's :class:`~setfusion.estimator.core.PassStep` for a chunk of poses.

    Gate, lines, orientation fusion and strips of many rows in one kernel call
    (:func:`~setfusion.estimator.core.pass_rows`), the closed-form fusion of
    :func:`~setfusion.estimator.core.fuse_strips`. Where it differs from the estimator's step,
    legitimately on ideal scans: a line whose interval misses the orientation fused before it
    is dropped alone (code :data:`LINE_ORIENTATION_REJECTED`), with no q-relaxed search, and a
    row whose lines all failed counts as giving no line; the estimator rejects such
    constraints through its consistency tests. An ideal scan from a pose inside X̃ yields no
    inconsistent constraint (``docs/theory.md``, "One estimation cycle, one implementation"),
    so the two agree there.
    """

    def __init__(self, setup: _Setup, q: FloatArray, ranges: FloatArray, segs: IntArray,
                 prior: PriorModel | None, *, laser: LaserRecord | None = None,
                 d2: FloatArray | None = None, codes: np.ndarray | None = None) -> None:
        import numba  # local: only to choose the serial kernel for one thread

        sensor = setup.sensor
        n = q.shape[0]
        K = setup.seg.alpha.shape[0]
        self.setup = setup
        self.laser = setup.laser if laser is None else laser  # the bearings of ranges' columns
        self.segs = segs
        if d2 is None:
            self.ranges = np.where(segs >= 0, ranges, math.inf)
            self.d2 = point_error_bound(self.ranges, sensor.range_bound, sensor.bearing_bound)
        else:  # rows gathered from another pass step's rays: its ranges and dᵢ
            self.ranges, self.d2 = ranges, d2
        self.codes0 = np.zeros((0, 0), dtype=np.int8) if codes is None else codes  # pass 1's
        self.parallel = not (numba.get_num_threads() == 1 or n <= 4)
        self.thetas = np.ascontiguousarray(q[:, 2])
        self.eb = float(sensor.bearing_bound)
        self.prior = prior
        # adopted (pass 1 writes every row) and pending (a pass writes each row it runs)
        self.out = alloc_outputs(n, K, fill=False)
        self.tmp = alloc_outputs(n, K, fill=False)
        R = 1.0 if prior is None else prior.location_radius  # no prior: unused
        w = math.pi if prior is None else prior.theta_halfwidth
        self.prior_w = np.full(n, w)
        # X̃ (a disk of radius R, P = R²I) and the adopted consensus (X̃ until a pass is fused)
        self.prior_centers = np.ascontiguousarray(q[:, :2])
        self.prior_shapes = np.broadcast_to((R * R) * np.eye(2), (n, 2, 2))
        self.centers = self.prior_centers.copy()
        self.shapes = self.prior_shapes.copy()
        self.status = np.full(n, STATUS_UNCHANGED, dtype=np.int64)
        self.empty = np.zeros(n, dtype=np.bool_)
        self.reach = np.full(n, R)  # ϱ: X̃ gates pass 1
        self.n_passes = 1 if prior is None else setup.config.lines.gate_passes
        self.k = 0  # the pass being run
        alpha = setup.seg.alpha
        self.normals = np.broadcast_to(np.stack([np.cos(alpha), np.sin(alpha)], 1)[None],
                                       (n, K, 2))

    def _gate(self, k: int) -> GateBatch:
        cfg = self.setup.config
        n = self.thetas.shape[0]
        if self.prior is None:  # no gate: every ideal point keeps its segment
            z = np.zeros(n)
            unit = np.tile([1.0, 0.0, 1.0], (n, 1))  # any valid shape: the gate is off
            return GateBatch(z, z, self.thetas, unit, z, self.thetas, self.prior_w, self.eb,
                             False, False, self.codes0[:0])
        if k == 0:  # pass 1 gates with X̃
            c, S, th, w = self.centers, self.shapes, self.thetas, self.prior_w
        else:  # pass k > 1 with the consensus adopted by pass k − 1
            c, S = self.centers, self.shapes
            th = 0.5 * (self.out.fused_lo + self.out.fused_hi)
            w = np.minimum(0.5 * (self.out.fused_hi - self.out.fused_lo), math.pi)
        shape3 = np.ascontiguousarray(np.stack([S[:, 0, 0], 0.5 * (S[:, 0, 1] + S[:, 1, 0]),
                                                S[:, 1, 1]], 1))
        return GateBatch(np.ascontiguousarray(c[:, 0]), np.ascontiguousarray(c[:, 1]),
                         np.ascontiguousarray(th), shape3, np.ascontiguousarray(w), self.thetas,
                         self.prior_w, self.eb, cfg.directed_gate, True,
                         self.codes0 if k == 0 else self.codes0[:0])

    def gate_codes(self) -> np.ndarray:
        """Pass 1's gate codes (P, B) of every row (each gated with its X̃)."""
        st = self.setup
        return gate_rows(self.laser, self.ranges, self.segs, self.d2, st.seg, st.ws,
                         self._gate(0), self.parallel)

    def lines(self, rows: np.ndarray, k: int) -> np.ndarray:
        cfg = self.setup.config
        # the scan-consistency test only on pass 1 (the gate of the maintained consensus)
        mu = -1.0 if (k > 0 or cfg.max_unexplained is None or self.prior is None) \
            else float(cfg.max_unexplained)
        st = self.setup
        self.k = k
        pass_rows(rows, self.laser, self.ranges, self.segs, self.d2, st.seg, st.ws, st.lp,
                  self._gate(k), mu, self.tmp, self.parallel)
        if k == 0:  # a row without a line reports pass 1's codes and the prior arc
            for o, t in zip(self.out, self.tmp, strict=True):
                o[rows] = t[rows]
        return (self.tmp.code[rows] == LINE_ACTIVE).any(axis=1)

    def fuse(self, rows: np.ndarray) -> np.ndarray:
        for o, t in zip(self.out, self.tmp, strict=True):
            o[rows] = t[rows]  # adopt the pass's constraints
        if self.prior is None:  # constraints only: no location to fuse them with
            return np.ones(rows.shape[0], dtype=np.bool_)
        out = self.out
        # the estimator's location fusion: parallel strips merged, then closed form, in order
        res, empty = fuse_strips(self.prior_centers[rows], self.prior_shapes[rows],
                                 self.normals[rows], out.lo[rows], out.hi[rows],
                                 out.code[rows] == LINE_ACTIVE)
        self.centers[rows] = res.centers
        self.shapes[rows] = res.shapes
        self.status[rows] = res.status
        self.empty[rows] = empty
        ok = ~empty & (res.status <= STATUS_UNCHANGED)  # reduced or unchanged: gates pass k + 1
        if self.k + 1 < self.n_passes and ok.any():
            g = rows[ok]
            S = res.shapes[ok]
            a, b, c = S[:, 0, 0], 0.5 * (S[:, 0, 1] + S[:, 1, 0]), S[:, 1, 1]
            a_max = np.sqrt(0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b))  # √λ_max(P)
            shift = np.hypot(*(res.centers[ok] - self.prior_centers[g]).T)  # |ĉ − X|
            self.reach[g] = np.maximum(self.reach[g], shift + a_max)  # ϱ
        return ok


def _pass_steps(setup: _Setup, poses: FloatArray, prior: PriorModel | None,
                share: RayShare | None, K: int) -> Iterator[tuple[IntArray, _BatchPass]]:
    """The rows of ``poses`` in chunks of about :data:`_CHUNK`, each with its pass step.

    With shared rays (``share``, :meth:`LaserSensor.shared_rays`), chunks of whole groups,
    each group's rays cast and gated once (:func:`_shared_pass_step`); otherwise consecutive
    rows, each cast on its own. No map segment (``K = 0``): nothing to cast.
    """
    P = poses.shape[0] if K else 0
    if share is not None and prior is not None:
        for rows, part in share.chunks(_CHUNK):
            yield rows, _shared_pass_step(setup, np.ascontiguousarray(poses[rows]), prior, part)
        return
    for s in range(0, P, _CHUNK):
        rows = np.arange(s, min(P, s + _CHUNK))
        q = np.ascontiguousarray(poses[rows])
        ranges, segs = setup.sensor.ideal_scans(setup.world, q)  # from p ⊕ mount
        yield rows, _BatchPass(setup, q, np.ascontiguousarray(ranges),
                               np.ascontiguousarray(segs), prior)


def _shared_pass_step(setup: _Setup, q: FloatArray, prior: PriorModel, share: RayShare
                      ) -> _BatchPass:
    """The rows' pass step, their scans and pass-1 gate codes read from the groups' rays.

    Pass 1 gates every row with its X̃, the disk of radius R₀ around ``q[r, :2]`` and the arc
    ``θ_r ± w``: a consensus shared by the rows of a group (:meth:`LaserSensor.shared_rays`)
    but for the arc's centre, which only turns the rays, so each ray's code is its group's
    (module docstring). The groups' rays are cast and gated once, then gathered per row.
    """
    sensor = setup.sensor
    angles = sensor.lattice_angles(share.n)
    ranges, segs = sensor.ideal_scans(setup.world, share.poses, angles=angles)
    lattice = LaserRecord(kernel_array(angles + sensor.mount[2]), 0.0, 0.0)  # β̃ = β + m_θ
    groups = _BatchPass(setup, share.poses, ranges, segs, prior, laser=lattice)
    codes = groups.gate_codes()
    ranges, segs, d2, codes = share.gather(groups.ranges, groups.segs, groups.d2, codes)
    return _BatchPass(setup, q, ranges, segs, prior, d2=d2, codes=codes)


def _as_poses(poses: ArrayLike) -> FloatArray:
    q = np.asarray(poses, dtype=np.float64)
    if q.ndim == 1:
        q = q[None, :]
    return check_shape(q, (None, 3), "poses")


def rotation_step(sensor: LaserSensor) -> float | None:
    """The heading step δ under which the prediction is invariant, or None (module docstring).

    δ is the beam spacing of a full circle of uniformly spaced beams (:attr:`LaserSensor.fov`
    ``= 2π``: the symmetric spread or explicit uniform bearings) on a laser at the robot's
    rotation axis (mount ``x = y = 0``; any mount heading): a turn of the robot by δ then maps
    each beam's world ray onto its neighbour's. Any other layout (a partial field of view,
    irregular bearings) or a laser off the axis (a turn moves it) has no such step: every
    heading is its own prediction. The SUF field counts its distinct casts with it.
    """
    if sensor.fov < 2.0 * math.pi or sensor.mount[0] != 0.0 or sensor.mount[1] != 0.0:
        return None
    return sensor.beam_step


def _groups(sensor: LaserSensor, poses: FloatArray) -> tuple[IntArray, IntArray]:
    """Representative row of each group and the group of every pose.

    With a :func:`rotation_step` δ: group by exact ``(x, y)`` and the beam phase of θ (within
    BEAM_PHASE_TOL·δ); without one: one group per distinct pose.
    """
    P = poses.shape[0]
    step = rotation_step(sensor)
    if step is not None:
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
    config: CEstimatorConfig | None = None,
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
    config : CEstimatorConfig, optional
        The estimator's configuration (default: the estimator's default).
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
    return _compute(_Setup(world, sensor, _check_config(config)), q, prior)[0]


def _fuse(pc: PredictedConstraints, loc: _Location, setup: _Setup) -> PredictedUncertainty:
    """The fused set of the last adopted pass, cut by the workspace's centred slabs."""
    res_status = np.where(loc.empty, STATUS_EMPTY, loc.status).astype(np.int8)
    res_shapes = loc.shapes
    n_c = pc.active.sum(axis=1).astype(np.int64)
    if pc.lo.shape[1] and setup.ws.slab_a.shape[0] and setup.config.clip_to_workspace:
        # a fused set is cut by the workspace's centred slabs, kept only if that reduces it
        # (the estimator's CEstimator.clip: the same function)
        fused = (n_c > 0) & (res_status <= STATUS_UNCHANGED)
        take, cut_shapes = clip_to_slabs(loc.centers, res_shapes, setup.ws)
        res_shapes = np.where((fused & take)[:, None, None], cut_shapes, res_shapes)
    if setup.config.keep_prior:  # X̂ ∩ X̃ in one ellipse (CEstimator._keep_prior: the same bound)
        rows = np.flatnonzero((n_c > 0) & (res_status <= STATUS_UNCHANGED))
        if rows.size:
            _, kept, _, empty = intersection_bound_rows(
                loc.centers[rows], res_shapes[rows], loc.prior_centers[rows],
                loc.prior_shapes[rows])
            res_shapes = res_shapes.copy()
            res_shapes[rows[~empty]] = kept[~empty]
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
        gate_reach=loc.reach,
    )


def predict_uncertainty(
    world: WorldMap,
    sensor: LaserSensor,
    poses: ArrayLike,
    prior: PriorModel,
    *,
    config: CEstimatorConfig | None = None,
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
    config : CEstimatorConfig, optional
        The estimator's configuration (default: the estimator's default); the prediction is
        what :meth:`~setfusion.estimator.cestimator.CEstimator.estimate` with this configuration
        returns on the ideal scan.

    Returns
    -------
    PredictedUncertainty
        Per pose, in the input order.

    Notes
    -----
    The fast path: poses are grouped by ``(x, y, beam phase)`` when the sensor has a
    :func:`rotation_step` (see the module docstring), each group is cast and fused once, and
    the results broadcast.
    """
    _check_inputs(world, sensor)
    if not isinstance(prior, PriorModel):
        raise ValidationError(f"prior: expected a PriorModel, found {type(prior).__name__}")
    q = _as_poses(poses)
    setup = _Setup(world, sensor, _check_config(config))
    rep, inv = _groups(sensor, q)
    reps = q[rep]
    pc, loc = _compute(setup, reps, prior)
    pu = _fuse(pc, loc, setup)
    return PredictedUncertainty(
        area=pu.area[inv],
        max_semi_axis=pu.max_semi_axis[inv],
        min_semi_axis=pu.min_semi_axis[inv],
        theta_halfwidth=pu.theta_halfwidth[inv],
        n_constraints=pu.n_constraints[inv],
        status=pu.status[inv],
        gate_reach=pu.gate_reach[inv],
    )


def predict_uncertainty_grid(
    world: WorldMap,
    sensor: LaserSensor,
    xs: ArrayLike,
    ys: ArrayLike,
    thetas: ArrayLike,
    prior: PriorModel,
    *,
    config: CEstimatorConfig | None = None,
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
        gate_reach=pu.gate_reach.reshape(shape),
    )
