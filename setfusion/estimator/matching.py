"""Matching a scan to the map: hypotheses, scan prediction, the mapping 𝓕, and gating.

The paper's section 4.1, steps 1-3: distribute N configurations over the maintained uncertainty
set ``X̃``, predict the scan at each from the map and the sensor model, keep the one whose
prediction is nearest the measured scan; each measured point is then assigned to the map
segment that the chosen prediction hit with the same beam (the mapping 𝓕).

Hypotheses (deterministic): a unit-disk pattern (the centre and concentric rings, the outer ring
on the unit circle, consecutive rings rotated by half a step) is mapped onto the ellipse by its
Cholesky factor, so the outer ring lies on the ellipse's boundary; each position is combined
with ``n_orientations`` headings spread evenly over the orientation arc, ends included.

Score (robust ``|s_j − s|``): over the scoring beams (every ``score_stride``-th beam), a beam with
a return in both scans contributes ``min(|ρ̂ⱼ − ρ|, score_clip)``, a beam with a return in only
one of them contributes ``score_clip``, a beam with a return in neither contributes nothing; the
score is the mean over the beams that contribute.

Gating (sound, given that the true pose lies in the consensus and the errors in their bounds):
a reported point, ``qᵢ = m + ρᵢu(β̃ᵢ)`` in the robot frame (the laser at ``m``, the beam's
direction ``β̃ᵢ = βᵢ + m_θ``; ``qᵢ = ρᵢu(βᵢ)`` for a laser at the robot's origin), placed with the
consensus centre ``(ĉ, θ̂)`` is ``Wᵢ = ĉ + R(θ̂)qᵢ``; its true world point ``Wᵢ*`` (on the edge it
hit) satisfies

    Wᵢ* − Wᵢ = (t* − ĉ) + (R(θ*)qᵢ* − R(θ̂)qᵢ),
    |R(θ*)qᵢ* − R(θ̂)qᵢ| ≤ |qᵢ* − qᵢ| + |qᵢ|·2 sin(w/2) ≤ dᵢ + (ρᵢ + |m|)·2 sin(w/2) =: rᵢ,

so ``Wᵢ* ∈ E(Wᵢ, P) ⊕ B(rᵢ)`` (the location ellipse moved to ``Wᵢ``, inflated by ``rᵢ``), ``w`` the
orientation half-width and ``dᵢ`` the point's error bound
(:func:`setfusion.estimator.lines.point_error_bound`, about the laser: the mount is rigid, so
``|qᵢ* − qᵢ|`` is the error of the point seen from the laser). A segment is *out of reach* when a
separating direction certifies that it misses that set (:func:`_reachable`; exact for a disk).
Only segments that some laser position of the consensus faces (is on the free side of) count
(:func:`facing_segments`): the laser cannot see the back of an edge. With the workspace prior
(half-planes ``C`` that the robot's centre cannot leave without a collision,
:func:`setfusion.estimator.constraints.workspace_strips`) the poses are those of ``E ∩ C``
(:func:`facing_segments`, exact support of ``E ∩ C``): a location set that extends far
beyond the surface along an unobserved direction does not make the back of an edge visible.
Per point (``bearing_bound`` given), a candidate segment must also be one whose front the beam
can hit: the true beam direction ``θ* + β̃ᵢ*`` lies in ``θ̂ + β̃ᵢ ± (w + ε_β)``, and a ray from the
front side reaches segment k only travelling against its normal (``n_kᵀu < 0``,
:func:`front_hittable`); a beam going up cannot hit an end face whose front looks up.
A point is kept for its assigned segment only if that segment is within reach (else: it does not
fit the segment, e.g. an outlier or a point beyond the segment's ends) and no other segment is
(else: ambiguous, e.g. near a corner). A kept point therefore lies on its assigned segment, which
is what the line bounds need.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._numba import kernel_array
from .._typing import BoolArray, FloatArray, IntArray
from ..errors import ValidationError
from ..tolerances import ANGLE_TOL, SUPPORT_ATOL, WORKSPACE_INSIDE_TOL
from ..validation import check_finite_scalar
from ..world.laser import LaserSensor
from ..world.maps import WorldMap
from .records import (
    GateState,
    LaserRecord,
    SegmentTable,
    WorkspacePrior,
    gate_state,
    workspace_prior,
)
from .state import Consensus

__all__ = [
    "MatchingConfig",
    "MatchResult",
    "PointCode",
    "Predictor",
    "clipped_support",
    "front_hittable",
    "gate_beams",
    "gate_points",
    "hypothesis_poses",
    "match_scan",
    "score_predictions",
    "serial_predictor",
]

Predictor = Callable[[FloatArray, "IntArray | slice"], tuple[FloatArray, IntArray]]
"""``predict(poses (N, 3), beams) -> (ranges (N, B), segment (N, B))``: the scan each robot
pose would see with the beams ``beams`` (indices into the sensor's beams, or a slice; inf/−1
where a beam has no return)."""


class PointCode(enum.IntEnum):
    """Fate of each beam of the measured scan in matching and fitting.

    Attributes
    ----------
    ACCEPTED
        Kept for its assigned segment.
    NO_RETURN
        The measured beam has no return.
    UNASSIGNED
        The chosen prediction has no return on this beam.
    OFF_SEGMENT
        The assigned segment is farther than the gate: the point does not fit it.
    AMBIGUOUS
        Another segment is within the gate too.
    TRIMMED
        Removed as an outlier of its line (residual test), or its segment had too few points.
    UNEXPLAINED
        No segment at all is within reach: for no pose of the consensus can the point come
        from the map (an outlier, a scan from elsewhere, or a wrong map).
    """

    ACCEPTED = 0
    NO_RETURN = 1
    UNASSIGNED = 2
    OFF_SEGMENT = 3
    AMBIGUOUS = 4
    TRIMMED = 5
    UNEXPLAINED = 6


@dataclass(frozen=True)
class MatchingConfig:
    """Parameters of the hypothesis matching.

    Parameters
    ----------
    rings : tuple of int
        Number of hypotheses on each ring of the unit-disk pattern, inner to outer (the outer
        ring maps to the ellipse's boundary). ``()`` leaves only the centre.
    n_orientations : int
        Headings per position, evenly over the orientation arc (ends included; 1: the centre).
    score_stride : int
        Every ``score_stride``-th beam is used to score the hypotheses.
    score_clip : float
        Clip (in) of a beam's absolute range difference in the score.
    max_score : float or None
        If the best score exceeds this, the scan is declared unmatched (None: never).
    """

    rings: tuple[int, ...] = (6, 12)
    n_orientations: int = 3
    score_stride: int = 4
    score_clip: float = 10.0
    max_score: float | None = None

    def __post_init__(self) -> None:
        rings = tuple(int(r) for r in self.rings)
        if any(r < 1 for r in rings) or any(
            int(r) != r for r in self.rings
        ):
            raise ValidationError(f"rings: expected positive integers, found {self.rings!r}")
        object.__setattr__(self, "rings", rings)
        for name in ("n_orientations", "score_stride"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValidationError(f"{name}: expected an integer >= 1, found {v!r}")
            object.__setattr__(self, name, int(v))
        c = check_finite_scalar(self.score_clip, "score_clip")
        if c <= 0:
            raise ValidationError(f"score_clip: expected a number > 0, found {c}")
        if self.max_score is not None:
            m = check_finite_scalar(self.max_score, "max_score")
            if m <= 0:
                raise ValidationError(f"max_score: expected a number > 0 or None, found {m}")

    @property
    def n_hypotheses(self) -> int:
        """N, the number of hypotheses."""
        return (1 + sum(self.rings)) * self.n_orientations


@dataclass(frozen=True)
class MatchResult:
    """Outcome of matching a scan to the map.

    Attributes
    ----------
    hypotheses : ndarray, shape (N, 3)
        The configurations tried.
    scores : ndarray, shape (N,)
        Their robust scores (in).
    best : int
        Index of the chosen hypothesis.
    assigned : ndarray of int, shape (B,)
        The segment each measured beam is assigned to by the chosen prediction (−1: none).
    codes : ndarray of int8, shape (B,)
        :class:`PointCode` of each beam after gating.
    gates : ndarray, shape (B,)
        The gate radius ``gᵢ`` of each beam (in; NaN without a return).
    matched : bool
        False when the best score exceeds ``max_score``.
    timings : tuple of float
        Wall times (s) of the prediction (hypotheses cast and scored) and of the assignment
        (the chosen hypothesis cast with every beam, and the gate).
    """

    hypotheses: FloatArray
    scores: FloatArray
    best: int
    assigned: IntArray
    codes: np.ndarray
    gates: FloatArray
    matched: bool
    timings: tuple[float, float] = (0.0, 0.0)

    @property
    def pose(self) -> FloatArray:
        """The predicted robot configuration (the chosen hypothesis)."""
        return self.hypotheses[self.best]

    @property
    def accepted(self) -> BoolArray:
        """Mask of the accepted beams."""
        return self.codes == PointCode.ACCEPTED


def serial_predictor(world: WorldMap, sensor: LaserSensor) -> Predictor:
    """A :data:`Predictor` on ``world`` for ``sensor`` that casts on the calling thread only.

    The scans are the sensor's ideal ones (:meth:`~setfusion.world.laser.LaserSensor.ideal_scans`:
    cast from the laser's pose ``p ⊕ mount``, no return below ``min_range``). One cycle casts a
    few dozen poses: a parallel region costs more than it saves (and on a busy machine a
    parallel launch can wait milliseconds for a core), so the ray caster's serial kernel is
    requested (``parallel=False``); no global numba setting is changed.
    """

    def predict(poses: FloatArray, beams: IntArray | slice) -> tuple[FloatArray, IntArray]:
        return sensor.ideal_scans(world, poses, beams=beams, parallel=False)

    return predict


def hypothesis_poses(consensus: Consensus, config: MatchingConfig) -> FloatArray:
    """The N configurations spread deterministically over the consensus, shape (N, 3).

    Notes
    -----
    Paper section 4.1, step 1 ("distribute a set 𝓧 of configurations over the uncertainty set
    of X̃; N is the resolution of this discretization"). Index order: orientation-major, the
    centre position first, so hypothesis 0 is the consensus configuration itself when
    ``n_orientations`` is odd.
    """
    unit = [np.zeros((1, 2))]
    n_r = len(config.rings)
    for j, m in enumerate(config.rings):
        radius = (j + 1) / n_r  # ring radius in the unit disk, outer ring = 1
        a = (np.arange(m) + 0.5 * (j % 2)) * (2.0 * math.pi / m)
        unit.append(radius * np.stack([np.cos(a), np.sin(a)], axis=1))
    U = np.concatenate(unit)  # (n_pos, 2)
    L = np.linalg.cholesky(consensus.location.shape)
    xy = consensus.location.center + U @ L.T  # c + L·u maps the unit disk onto the ellipse
    w = consensus.orientation.halfwidth
    k = config.n_orientations
    if k == 1:
        offsets = np.zeros(1)
    else:
        offsets = np.linspace(-w, w, k)
        offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]  # centre first
    th = consensus.orientation.center + offsets
    poses = np.empty((k * xy.shape[0], 3))
    for i, t in enumerate(th):
        poses[i * xy.shape[0]:(i + 1) * xy.shape[0], :2] = xy
        poses[i * xy.shape[0]:(i + 1) * xy.shape[0], 2] = t
    return poses


@njit(cache=True)
def _score_kernel(pred: FloatArray, meas: FloatArray, clip: float) -> FloatArray:
    n, b = pred.shape
    out = np.empty(n)
    for j in range(n):
        acc = 0.0
        cnt = 0
        for i in range(b):
            fp = math.isfinite(pred[j, i])
            fm = math.isfinite(meas[i])
            if fp and fm:
                acc += min(abs(pred[j, i] - meas[i]), clip)  # min(|ρ̂ⱼ − ρ|, clip)
                cnt += 1
            elif fp or fm:
                acc += clip  # a return in only one scan
                cnt += 1
        out[j] = acc / cnt if cnt > 0 else math.inf
    return out


def score_predictions(predicted: FloatArray, measured: FloatArray, clip: float) -> FloatArray:
    """Robust distances ``|s_j − s|`` between predicted scans (N, B) and the measured one (B,).

    Ranges are ``inf`` where a beam has no return; see the module docstring for the rule.
    """
    pred = np.ascontiguousarray(predicted, dtype=np.float64)
    meas = np.ascontiguousarray(measured, dtype=np.float64)
    if pred.ndim != 2 or meas.shape != (pred.shape[1],):
        raise ValidationError(
            f"predicted, measured: expected shapes (N, B) and (B,), found {pred.shape} and "
            f"{meas.shape}"
        )
    return _score_kernel(pred, meas, float(clip))


@njit(cache=True)
def _reachable(wx: float, wy: float, r: float, q00: float, q01: float, q11: float,
               ax: float, ay: float, bx: float, by: float) -> bool:
    """Whether the segment [a, b] meets ``E(W, Q⁻¹) ⊕ B(r)`` (False only when certain).

    With ``x* = argmin_{x ∈ segment} (x − W)ᵀQ(x − W)`` (closed form) and ``f = x*ᵀQx*``
    (relative to W), ``u = Qx*`` separates: the segment lies in ``uᵀx ≥ uᵀx* = f`` (optimality
    of x*) and ``max uᵀy`` over the inflated ellipse is ``√(uᵀQ⁻¹u) + r|u| = √f + r|u|``. So the
    segment is out of reach when ``√f(√f − 1) > r·|Qx*|`` (for a disk, exactly ``|x*| > R + r``).
    """
    pax = ax - wx
    pay = ay - wy
    ex = bx - ax
    ey = by - ay
    qex = q00 * ex + q01 * ey  # Qe
    qey = q01 * ex + q11 * ey
    eqe = ex * qex + ey * qey
    s = -(pax * qex + pay * qey) / eqe if eqe > 0.0 else 0.0  # s* = −eᵀQa/eᵀQe
    s = min(1.0, max(0.0, s))
    x = pax + s * ex
    y = pay + s * ey
    ux = q00 * x + q01 * y  # u = Qx*
    uy = q01 * x + q11 * y
    f = x * ux + y * uy  # f = x*ᵀQx*
    if f <= 1.0:
        return True
    sf = math.sqrt(f)
    return not sf * (sf - 1.0) > r * math.sqrt(ux * ux + uy * uy)


@njit(cache=True)
def _segment_line(k: int, p0: FloatArray, p1: FloatArray) -> tuple[float, float, float]:
    """Outward unit normal ``n_k`` and offset ``r_k = n_kᵀp0`` of segment ``k``'s line.

    Free space is on the right of ``p0 → p1`` (:class:`setfusion.world.SegmentSet`):
    ``n = (e_y, −e_x)/|e|``.
    """
    ex = p1[k, 0] - p0[k, 0]
    ey = p1[k, 1] - p0[k, 1]
    L = math.sqrt(ex * ex + ey * ey)
    nx = ey / L  # outward normal
    ny = -ex / L
    return nx, ny, nx * p0[k, 0] + ny * p0[k, 1]  # r_k = n_kᵀp0


@njit(cache=True)
def clipped_support(cx: float, cy: float, p00: float, p01: float, p11: float, nx: float,
                    ny: float, A: FloatArray, b: FloatArray) -> float:
    """``max nᵀx`` over ``E(c, P) ∩ {x : Ax ≤ b}`` (exact; rounded up by ``SUPPORT_ATOL``).

    The maximum over the convex set ``E ∩ C`` of a linear function is attained at E's own
    argmax ``x* = c + Pn/√(nᵀPn)`` if ``x* ∈ C``; otherwise on the boundary of C inside E (a
    maximizer on ∂E in the interior of C would be a local, hence the global, maximizer over E),
    i.e. at an end point of a chord ``{aᵢᵀx = bᵢ} ∩ E ∩ C`` (linear on a segment). Each chord
    is ``x₀ + t·d`` (``x₀ = bᵢaᵢ/|aᵢ|²``, ``d ⊥ aᵢ``) with t between the roots of
    ``(x₀ + td − c)ᵀP⁻¹(x₀ + td − c) = 1``, clipped by the other half-planes. If ``E ∩ C`` is
    empty (no chord, ``x* ∉ C``), E's support ``nᵀc + √(nᵀPn)`` is returned (conservative).
    ``A`` (m, 2), ``b`` (m,); ``m = 0`` gives E's support.
    """
    h = math.sqrt(max(nx * (p00 * nx + p01 * ny) + ny * (p01 * nx + p11 * ny), 0.0))
    full = nx * cx + ny * cy + h  # max over E of nᵀx = nᵀc + √(nᵀPn)
    m = A.shape[0]
    if m == 0 or h == 0.0:
        return full
    xs = cx + (p00 * nx + p01 * ny) / h  # x* = c + Pn/√(nᵀPn)
    ys = cy + (p01 * nx + p11 * ny) / h
    inside = True
    for i in range(m):
        if A[i, 0] * xs + A[i, 1] * ys > b[i] + WORKSPACE_INSIDE_TOL:
            inside = False
            break
    if inside:
        return full
    det = p00 * p11 - p01 * p01
    if det <= 0.0:
        return full
    q00 = p11 / det  # Q = P⁻¹
    q01 = -p01 / det
    q11 = p00 / det
    best = -math.inf
    for i in range(m):
        ax = A[i, 0]
        ay = A[i, 1]
        aa = ax * ax + ay * ay
        if aa == 0.0:
            continue
        x0 = b[i] * ax / aa - cx  # x₀ − c, x₀ on the line aᵢᵀx = bᵢ
        y0 = b[i] * ay / aa - cy
        dx = -ay  # d ⊥ aᵢ
        dy = ax
        qa = dx * (q00 * dx + q01 * dy) + dy * (q01 * dx + q11 * dy)  # dᵀQd
        qb = dx * (q00 * x0 + q01 * y0) + dy * (q01 * x0 + q11 * y0)  # dᵀQ(x₀ − c)
        qc = x0 * (q00 * x0 + q01 * y0) + y0 * (q01 * x0 + q11 * y0) - 1.0
        disc = qb * qb - qa * qc  # roots t = (−qb ± √disc)/qa
        if qa <= 0.0 or disc < 0.0:
            continue
        sd = math.sqrt(disc)
        t_lo = (-qb - sd) / qa
        t_hi = (-qb + sd) / qa
        for j in range(m):  # clip by the other half-planes: aⱼᵀ(x₀ + td) ≤ bⱼ
            if j == i:
                continue
            g = A[j, 0] * dx + A[j, 1] * dy
            f = b[j] + WORKSPACE_INSIDE_TOL - (A[j, 0] * (x0 + cx) + A[j, 1] * (y0 + cy))
            if g > 0.0:
                t_hi = min(t_hi, f / g)
            elif g < 0.0:
                t_lo = max(t_lo, f / g)
            elif f < 0.0:
                t_hi = -math.inf
        if t_lo > t_hi:
            continue
        base = nx * (x0 + cx) + ny * (y0 + cy)
        nd = nx * dx + ny * dy
        best = max(best, base + nd * t_lo, base + nd * t_hi)  # nᵀ(x₀ + td) at the chord's ends
    if best == -math.inf:
        return full  # E ∩ C empty (or numerically so): E's support, conservative
    return min(full, best + SUPPORT_ATOL)


@njit(cache=True)
def facing_segments(cx: float, cy: float, p00: float, p01: float, p11: float, p0: FloatArray,
                    p1: FloatArray, A: FloatArray, b: FloatArray, ox: float = 0.0,
                    oy: float = 0.0, inflate: float = 0.0) -> np.ndarray:
    """Segments whose front (free) side some laser position of the consensus is on.

    A return on segment k needs the laser on its outward side, ``n_kᵀs > r_k``. The robot's
    location lies in ``E(c, P)`` and in the workspace prior ``C = {Ax ≤ b}``; the laser is at
    ``s = t + R(θ)m``, within ``inflate = |m|·2 sin(w/2)`` of ``t + o``, ``o = R(θ̂)m = (ox, oy)``
    (a rotation by at most ``w`` moves ``m`` by at most the chord). So no pose faces segment k if
    ``max_{E ∩ C} n_kᵀt + n_kᵀo + inflate ≤ r_k`` (exact support, :func:`clipped_support`; ``A``
    with no rows: ``E`` alone, ``n_kᵀc + √(n_kᵀPn_k)``; a laser at the robot's origin: ``o = 0``,
    ``inflate = 0``). Outward normals follow :class:`setfusion.world.SegmentSet` (free space on
    the right of ``p0 → p1``: ``n = (e_y, −e_x)/|e|``).
    """
    K = p0.shape[0]
    out = np.zeros(K, dtype=np.bool_)
    for k in range(K):
        nx, ny, r = _segment_line(k, p0, p1)
        # max nᵀs ≤ max_{E ∩ C} nᵀt + nᵀo + |m|·2 sin(w/2)
        out[k] = clipped_support(cx, cy, p00, p01, p11, nx, ny, A, b) + nx * ox + ny * oy \
            + inflate > r
    return out


@njit(cache=True)
def _other_reachable(wx: float, wy: float, r: float, m: int, q00: float, q01: float,
                     q11: float, reach: float, facing: np.ndarray, p0: FloatArray,
                     p1: FloatArray, lo: FloatArray, hi: FloatArray) -> bool:
    """Whether a facing segment other than ``m`` may be reached (bounding boxes culled)."""
    for k in range(p0.shape[0]):
        if k == m or not facing[k]:
            continue
        if (wx < lo[k, 0] - reach or wx > hi[k, 0] + reach or wy < lo[k, 1] - reach
                or wy > hi[k, 1] + reach):
            continue
        if _reachable(wx, wy, r, q00, q01, q11, p0[k, 0], p0[k, 1], p1[k, 0], p1[k, 1]):
            return True
    return False


@njit(cache=True)
def gate_one(wx: float, wy: float, r: float, m: int, q00: float, q01: float, q11: float,
             reach: float, facing: np.ndarray, p0: FloatArray, p1: FloatArray, lo: FloatArray,
             hi: FloatArray) -> int:
    """Gate code of one point assigned to segment ``m`` (see :class:`PointCode`).

    The point's true world position lies in ``E(W, Q⁻¹) ⊕ B(r)`` (``Q = P⁻¹`` of the location
    ellipse moved to the point's placement ``W``), on a segment the consensus can face
    (``facing``, :func:`facing_segments`). 0: segment ``m`` may be reached and no other can;
    2: ``m < 0`` (some segment is reachable); 3: ``m`` cannot be reached (the point does not
    fit it, some other segment is reachable); 4: another segment can be reached too
    (ambiguous); 6: no segment can be reached. ``lo, hi`` (K, 2) are the segments' bounding
    boxes, culled at ``reach`` (≥ the largest semi-axis plus ``r``).
    """
    other = _other_reachable(wx, wy, r, m, q00, q01, q11, reach, facing, p0, p1, lo, hi)
    if m < 0 or not facing[m] or not _reachable(wx, wy, r, q00, q01, q11, p0[m, 0], p0[m, 1],
                                                p1[m, 0], p1[m, 1]):
        if other:
            return 2 if m < 0 else 3  # unassigned / does not fit its segment
        return 6  # no segment is within reach
    return 4 if other else 0  # ambiguous / accepted


_COS_SLACK = 1e-15
"""Slack of the cosine test of :func:`front_hittable` (≥ the rounding of ``cos φ·cos α_k +
sin φ·sin α_k`` and of ``sin(h + ANGLE_TOL)``, a few units of 2⁻⁵³): a beam is only ever
admitted more, never less, than the exact rule admits."""


@njit(cache=True, inline="always")
def front_threshold(h: float) -> float:
    """``cos(π/2 − ANGLE_TOL − h)`` plus slack for :func:`front_hittable`; ``inf``: every one."""
    beta = 0.5 * math.pi - ANGLE_TOL - h
    return math.sin(h + ANGLE_TOL) + _COS_SLACK if beta > 0.0 else math.inf


@njit(cache=True, inline="always")
def front_hittable(cphi: float, sphi: float, thr: float, ca: FloatArray, sa: FloatArray,
                   facing: np.ndarray, out: np.ndarray) -> None:
    """Segments whose front a beam with direction in ``[φ − h, φ + h]`` can hit, into ``out``.

    ``cphi, sphi`` are ``cos φ, sin φ``, ``thr = front_threshold(h)``, ``ca, sa`` the
    segments' ``cos α_k, sin α_k``; only ``facing`` segments are admitted. A ray from the
    sensor ``t*`` (on the front side, ``n_kᵀt* > r_k``) with direction
    ``u = (cos φ*, sin φ*)`` reaches the segment's line at ``n_kᵀ(t* + ρu) = r_k``, so
    ``n_kᵀu < 0``: ``cos(φ* − α_k) < 0``. Over the interval that needs
    ``|φ − α_k|_{mod 2π} + h > π/2`` (min of the cosine), tested with ``ANGLE_TOL`` slack:
    ``|φ − α_k| > β = π/2 − ANGLE_TOL − h``, which for ``β > 0`` (cosine decreasing on
    ``[0, π]``) is ``cos(φ − α_k) < cos β = sin(h + ANGLE_TOL)``, evaluated as
    ``cos φ·cos α_k + sin φ·sin α_k`` with :data:`_COS_SLACK` (no arc tangent per segment);
    ``β ≤ 0`` admits every direction.
    """
    for k in range(ca.shape[0]):
        out[k] = facing[k] and cphi * ca[k] + sphi * sa[k] < thr  # cos(φ − α_k) < cos β


@njit(cache=True)
def gate_beams(ranges: FloatArray, laser: LaserRecord, point_bounds: FloatArray,
               assigned: IntArray, gs: GateState, seg: SegmentTable,
               ws: WorkspacePrior) -> np.ndarray:
    """Gate codes (``PointCode`` values, int8) of the beams of one scan for one consensus.

    The one gate of the estimation cycle (the C-estimator's and the SUF prediction's). The
    consensus ``gs`` faces segment k if some laser position (the robot's location in ``E ∩ C``,
    ``C`` the workspace prior ``ws``, none when empty, plus the rotated mount) is on its front
    side (:func:`facing_segments`); with a beam-direction half-width
    ``gs.direction_halfwidth ≥ 0`` a point's candidates are further restricted to the segments
    whose front its beam can hit (:func:`front_hittable`). Each point is then gated by
    :func:`gate_one` at its placement ``Wᵢ = ĉ + R(θ̂)qᵢ``, ``qᵢ = m + ρᵢu(β̃ᵢ)`` its robot-frame
    position (``laser.bearings`` are the β̃ᵢ of ``ranges``), with radius
    ``rᵢ = dᵢ + (ρᵢ + |m|)·2 sin(w/2)`` (``|qᵢ| ≤ ρᵢ + |m|``). Beams without a finite range get
    ``NO_RETURN``.

    Notes
    -----
    Paper section 4.1, step 3; the soundness argument is in ``docs/theory.md``, "The gate".
    """
    B = ranges.shape[0]
    bearings = laser.bearings
    out = np.empty(B, dtype=np.int8)
    ct = math.cos(gs.theta)
    st = math.sin(gs.theta)
    ox = ct * laser.mount_x - st * laser.mount_y  # o = R(θ̂)m
    oy = st * laser.mount_x + ct * laser.mount_y
    m_norm = math.sqrt(laser.mount_x * laser.mount_x + laser.mount_y * laser.mount_y)  # |m|
    facing = facing_segments(gs.cx, gs.cy, gs.p00, gs.p01, gs.p11, seg.p0, seg.p1, ws.A, ws.b,
                             ox, oy, m_norm * gs.chord)
    sx = gs.cx + ox  # the laser's placement ĉ + R(θ̂)m
    sy = gs.cy + oy
    directed = gs.direction_halfwidth >= 0.0
    thr = front_threshold(gs.direction_halfwidth)
    ca = np.cos(seg.alpha)  # once per scan, not per beam and segment
    sa = np.sin(seg.alpha)
    f_buf = np.empty(seg.alpha.shape[0], dtype=np.bool_)
    for i in range(B):
        rho = ranges[i]
        if not math.isfinite(rho):
            out[i] = 1  # PointCode.NO_RETURN
            continue
        ang = gs.theta + bearings[i]
        cang = math.cos(ang)
        sang = math.sin(ang)
        wx = sx + rho * cang  # Wᵢ = ĉ + R(θ̂)(m + ρᵢu(β̃ᵢ))
        wy = sy + rho * sang
        ri = point_bounds[i] + (rho + m_norm) * gs.chord  # rᵢ = dᵢ + (ρᵢ + |m|)·2 sin(w/2)
        f_i = facing
        if directed:  # the front_hittable rule, into one buffer
            front_hittable(cang, sang, thr, ca, sa, facing, f_buf)
            f_i = f_buf
        out[i] = gate_one(wx, wy, ri, assigned[i], gs.q00, gs.q01, gs.q11, gs.a_max + ri, f_i,
                          seg.p0, seg.p1, seg.bb_lo, seg.bb_hi)
    return out


def gate_points(
    consensus: Consensus,
    ranges: FloatArray,
    bearings: FloatArray,
    assigned: IntArray,
    segments: SegmentTable,
    point_bounds: FloatArray,
    workspace: WorkspacePrior | None = None,
    bearing_bound: float | None = None,
    mount: tuple[float, float] = (0.0, 0.0),
) -> tuple[np.ndarray, FloatArray]:
    """Gate codes (``PointCode`` values) and gate radii of the beams of a scan.

    Parameters
    ----------
    consensus : Consensus
        The maintained consensus X̃ (the true pose is assumed inside).
    ranges, bearings : ndarray, shape (n,)
        Reported ranges (non-finite: no return) and the beams' nominal directions in the robot
        frame (``β + m_θ``, :class:`~setfusion.estimator.records.LaserRecord`).
    assigned : ndarray of int, shape (n,)
        Segment of each point under 𝓕 (−1: none).
    segments : SegmentTable
        The map's segments (:func:`setfusion.estimator.records.segment_table`).
    point_bounds : ndarray, shape (n,)
        ``dᵢ`` of each point.
    workspace : WorkspacePrior or None
        Half-planes ``Ax ≤ b`` the robot's centre is known to satisfy
        (:func:`setfusion.estimator.constraints.workspace_strips`); the facing test then uses
        ``E ∩ C`` (:func:`facing_segments`). None: the ellipse alone.
    bearing_bound : float or None
        ε_β of the sensor. If given, a point's candidate segments are also restricted to
        those whose front its beam can hit: the true beam direction ``θ* + βᵢ*`` lies in
        ``θ̂ + βᵢ ± (w + ε_β)`` (:func:`front_hittable`). None: no such restriction.
    mount : (float, float)
        The laser's position ``m`` in the robot frame (in); default the robot's origin.

    Returns
    -------
    codes : ndarray of int8, shape (n,)
    gates : ndarray, shape (n,)
        ``gᵢ = a_max + rᵢ``, ``rᵢ = dᵢ + (ρᵢ + |m|)·2 sin(w/2)``: no point of the uncertainty
        set of the point is farther than this from its placement (``inf`` for a beam without a
        return).
    """
    E = consensus.location
    P = E.shape
    arc = consensus.orientation
    gs = gate_state(float(E.center[0]), float(E.center[1]), arc.center, float(P[0, 0]),
                    float(0.5 * (P[0, 1] + P[1, 0])), float(P[1, 1]), arc.halfwidth,
                    -1.0 if bearing_bound is None else float(bearing_bound))
    ws = workspace if workspace is not None else workspace_prior(None, None)
    rho = kernel_array(ranges)  # writeable C arrays: gate_beams is compiled once
    mx, my = float(mount[0]), float(mount[1])
    codes = gate_beams(rho, LaserRecord(kernel_array(bearings), mx, my),
                       kernel_array(point_bounds), kernel_array(assigned, np.int64), gs,
                       segments, ws)
    fin = np.isfinite(rho)  # no return: no gate (infinite), also for a zero-width arc
    g = np.full(rho.shape, math.inf)
    g[fin] = gs.a_max + point_bounds[fin] + (rho[fin] + math.hypot(mx, my)) * gs.chord
    return codes, g


def match_scan(
    consensus: Consensus,
    ranges: FloatArray,
    bearings: FloatArray,
    predict: Predictor,
    segments: SegmentTable,
    point_bounds: FloatArray,
    config: MatchingConfig,
    workspace: WorkspacePrior | None = None,
    bearing_bound: float | None = None,
    mount: tuple[float, float] = (0.0, 0.0),
) -> MatchResult:
    """Steps 1-3 of section 4.1, the mapping 𝓕 and the gate.

    Parameters
    ----------
    consensus : Consensus
        The maintained consensus X̃.
    ranges : ndarray, shape (B,)
        Measured ranges (inf where no return).
    bearings : ndarray, shape (B,)
        The beams' nominal directions in the robot frame (``β + m_θ``).
    predict : Predictor
        The scan predictor (the map and the sensor model; beam ``i`` of its scans is beam ``i``
        of ``ranges``).
    segments : SegmentTable
        The map's segments (for the gate).
    point_bounds : ndarray, shape (B,)
        ``dᵢ`` of each beam (NaN/ignored without a return).
    config : MatchingConfig
        Matching parameters.
    workspace : WorkspacePrior or None
        The workspace prior for the gate (see :func:`gate_points`).
    bearing_bound : float or None
        ε_β for the gate's beam-direction test (see :func:`gate_points`).
    mount : (float, float)
        The laser's position in the robot frame, for the gate (see :func:`gate_points`).

    Returns
    -------
    MatchResult
    """
    t0 = time.perf_counter()
    hyp = hypothesis_poses(consensus, config)
    idx = np.arange(0, ranges.shape[0], config.score_stride)
    pred_r, _ = predict(hyp, idx)  # s_j for the scoring beams
    scores = score_predictions(pred_r, ranges[idx], config.score_clip)
    best = int(np.argmin(scores))  # argmin_j |s_j − s|
    matched = config.max_score is None or bool(scores[best] <= config.max_score)
    t1 = time.perf_counter()
    _, seg_best = predict(hyp[best:best + 1], slice(None))  # 𝓕 from the chosen prediction
    assigned = np.asarray(seg_best[0], dtype=np.int64)
    B = ranges.shape[0]
    codes = np.full(B, PointCode.NO_RETURN, dtype=np.int8)
    gates = np.full(B, np.nan)
    has = np.isfinite(ranges)
    if has.any():
        c_has, g_has = gate_points(consensus, ranges[has], bearings[has], assigned[has],
                                   segments, point_bounds[has], workspace, bearing_bound, mount)
        codes[has] = c_has
        gates[has] = g_has
    t2 = time.perf_counter()
    return MatchResult(hyp, scores, best, assigned, codes, gates, matched, (t1 - t0, t2 - t1))
