"""The q-relaxed beam set of one scan on an occupancy grid, paved by branch and bound.

A grid-native set inversion in the spirit of Kieffer, Jaulin, Walter and Meizel's interval
localization and Drevelle and Bonnifait's q-relaxed constraint propagation (``docs/qrelaxed.md``,
"References"). Nothing is matched to lines: each beam constrains the pose through the
distance field of the grid (:class:`~setfusion.world.distance.DistanceField`).

Definitions
-----------
A beam ``i`` has range ``rᵢ`` and bearing ``βᵢ`` in the sensor frame; the sensor sits at
``m = (m_x, m_y)`` with heading ``m_θ`` in the robot frame. Its robot-frame vector is
``vᵢ = m + rᵢ·u(βᵢ + m_θ)`` (``u(a) = (cos a, sin a)``) and its nominal endpoint at the pose
``X = (x, y, θ)`` is ``eᵢ(X) = (x, y) + R(θ)·vᵢ``. With the declared bounds — range error
``e_r``, bearing error ``e_β``, map error ``ε_map`` (every surface point a beam can hit lies within
``ε_map`` of an occupied seed of the field: its cell centres, or the sub-cell centres of its
cells; at least :attr:`~setfusion.world.distance.DistanceField.seed_gap` for a surface inside
an occupied cell) — beam ``i`` is *consistent* with ``X`` when

    D(eᵢ(X)) ≤ δᵢ,   δᵢ = e_r + 2·sin(min(e_β, π)/2)·(rᵢ + e_r) + ε_map,

``D`` the distance to the nearest occupied seed. The q-relaxed set of the scan is

    S_q = {X in the search region : #{valid i : beam i inconsistent at X} ≤ q}.

Guarantee. If the true pose ``X*`` lies in the search region and all but at most ``q`` valid
beams have their true range within ``e_r`` of ``rᵢ`` and their true bearing within ``e_β`` of
``βᵢ``, and hit a surface within ``ε_map`` of an occupied seed, then ``X* ∈ S_q``: the
true surface point ``s`` of a good beam lies within ``e_r + 2 sin(e_β/2)(rᵢ + e_r)`` of
``eᵢ(X*)`` (the range error moves it along the beam, the bearing error rotates it about the
sensor by at most ``e_β`` at a radius at most ``rᵢ + e_r``: a chord ``2 sin(e_β/2)·radius``), so
``D(eᵢ(X*)) ≤ D(s) + |s − eᵢ(X*)| ≤ δᵢ`` (``D`` is 1-Lipschitz). The paving below is an outer
approximation of ``S_q``: it therefore holds ``X*``.

The lemma (one box bounds every endpoint)
-----------------------------------------
Let a box have centre ``X_c = (x_c, y_c, θ_c)`` and half-widths ``(h_x, h_y, h_θ)``,
``h_θ ≤ π``. For every ``X`` in the box and every beam,

    |eᵢ(X) − eᵢ(X_c)| ≤ r_box,i = √(h_x² + h_y²) + 2·sin(h_θ/2)·|vᵢ|.

Proof. ``eᵢ(X) − eᵢ(X_c) = (x − x_c, y − y_c) + (R(θ) − R(θ_c))·vᵢ``. The first term has norm
``≤ √(h_x² + h_y²)``. ``R(θ) − R(θ_c) = R(θ_c)(R(θ − θ_c) − I)`` and ``|(R(φ) − I)w| =
2|sin(φ/2)|·|w|`` (the chord of the angle ``φ`` on the circle of radius ``|w|``); with
``|θ − θ_c| ≤ h_θ ≤ π``, ``|sin((θ − θ_c)/2)| ≤ sin(h_θ/2)`` (sine increases on ``[0, π/2]``).
The triangle inequality adds the two. ∎

So with ``D̲(p) = D(ℓ(p)) − |p − ℓ(p)|`` the field's sound lower bound
(:mod:`setfusion.world.distance`), ``D(eᵢ(X)) ≥ D̲(eᵢ(X_c)) − r_box,i`` on the whole box: beam
``i`` is *certainly inconsistent* in the box when ``D̲(eᵢ(X_c)) − r_box,i > δᵢ``, and a box in
which more than ``q`` beams are certainly inconsistent holds no point of ``S_q``: it is
discarded. Symmetrically beam ``i`` is *certainly consistent* when
``D̄(eᵢ(X_c)) + r_box,i ≤ δᵢ``; a box in which at most ``q`` beams are not certainly consistent
lies inside ``S_q`` (an *inner* box, kept whole).

The paving (SIVIA)
------------------
Breadth first, from the search boxes: each box is discarded (more than ``q`` beams certainly
inconsistent, or a prior excludes it), kept whole (inner, and inside the priors), kept as a
*leaf* (no side wider than its minimum: :attr:`PavingConfig.min_xy`,
:attr:`PavingConfig.min_theta`), or bisected at the midpoint of its widest side, the heading
side measured as ``θ``-width × the median ``|vᵢ|`` so that the bisections balance the two terms
of ``r_box``. The children cover the parent exactly (the midpoint is a float between the two
ends) and inherit its certificates: a beam certainly inconsistent (or consistent) in a box is
so in every sub-box, so a child tests only the beams its parent left open (a bit set per box)
and starts from its parent's count. The beams are tested shortest first (the short ones decide
big boxes) and a box is dropped as soon as ``q + 1`` are certainly inconsistent. The number of
box evaluations is bounded (:attr:`PavingConfig.max_evaluations`); when it runs out, the boxes
not yet evaluated are kept as they are (*unresolved*): still an outer approximation, only
coarser, and the status says so.

Keeping any box whole is sound; refining only tightens. With ``refine="hull"`` the kernel also
certifies box *centres* (the same tests with ``r_box = 0``: at most ``q`` beams not certainly
consistent, and inside the priors): they are poses of ``S_q``, so the convex hull ``H`` of their
``xy`` × the interval of their headings lies inside the hull of any outer paving of ``S_q``. A
box inside ``H`` × that interval is kept whole (:attr:`BoxKind.INTERIOR`): the convex hull of
the kept boxes, hence their minimum-area ellipse — which depends on the hull alone — is the one
full refinement would give, and so is the heading interval (while it spans less than π). This
is the mode for a local update (one consensus); ``refine="all"`` keeps the components apart for
a global search.

Priors (both optional, both sound):

* a prior ellipse ``E(c, P)`` on the position: a box whose ``xy`` rectangle misses it is
  discarded; the test is exact — the minimum of ``(p − c)ᵀP⁻¹(p − c)`` over the rectangle, on
  its four edges in closed form — with a relative margin of :data:`ELLIPSE_LEVEL_RTOL`;
* the free space: the robot's centre lies in a free cell, up to the map's error, hence within
  ``ε_map + g`` of a free seed (``g`` the field's
  :attr:`~setfusion.world.distance.DistanceField.seed_gap`, ``res/√2`` for cell centres); a
  box whose whole ``xy`` extent is certainly farther —
  ``D̲_free(x_c, y_c) − √(h_x² + h_y²) > ε_map + g`` — is discarded. A grid without free cells
  then discards everything (``EMPTY``).

Rounding. ``eᵢ(X_c)``, ``r_box,i``, the box's centre and half-widths and the field's lookup
are computed in float64; ``δᵢ`` is widened by ``(PAVING_SLACK_RTOL + FIELD_SLACK_RTOL)`` × the
magnitude of every quantity in those computations (coordinates, ``(1 + |θ|)·max |vᵢ|``, ``δᵢ``,
the field's scale) for the discard test and narrowed by as much for the inner test: far more
than their rounding (``docs/qrelaxed.md``, "Rounding"). The comparisons
``D(ℓ) − |p − ℓ| − r > δ`` are made as ``t = D(ℓ) − r − δ > 0`` and ``t² > |p − ℓ|²`` (no root).

The bound of the paving (:func:`paving_bound`) is the toolkit's consensus type: the
minimum-area ellipse of the kept boxes' ``xy`` corners
(:func:`~setfusion.fusion.mvee.khachiyan_mvee`, certified to contain them) × the smallest arc
containing their heading intervals. :func:`cluster_boxes` splits the kept boxes into connected
components (several candidate places in a global search).
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from .._numba import kernel_array, run_chunks
from .._typing import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import ShapeError, ValidationError
from ..sets import TWO_PI, AngleInterval, Ellipsoid
from ..validation import (
    as_float_array,
    check_finite_scalar,
    check_instance,
    check_positive,
    check_shape,
)
from ..world.distance import FIELD_SLACK_RTOL, DistanceField, FieldTable, lattice_lookup

__all__ = [
    "ELLIPSE_LEVEL_RTOL",
    "PAVING_SLACK_RTOL",
    "BeamBounds",
    "BeamSet",
    "BoxCluster",
    "BoxKind",
    "PavingBound",
    "PavingConfig",
    "PavingResult",
    "PavingStatus",
    "arc_hull",
    "bad_beam_bounds",
    "cluster_boxes",
    "global_box",
    "paving_bound",
    "q_from_fraction",
    "qrelaxed_paving",
    "search_box",
]

PAVING_SLACK_RTOL: float = 1e-12
"""Relative slack of ``δᵢ`` for rounding: ``≥ 300 ×`` 32 units of ``2⁻⁵³``, a generous count of
the float operations between the inputs and one test (box centre and half-widths, the
endpoint's rotation and translation, ``r_box``; the field's lookup has its own slack)."""

ELLIPSE_LEVEL_RTOL: float = 1e-9
"""A rectangle is outside the prior ellipse when its minimum form exceeds ``1 + 1e-9``
(and inside when its maximum form is below ``1 − 1e-9``): the form's rounding, with ``P⁻¹``
computed from ``P``, is ``≲ 10·κ(P)·2⁻⁵³``, below this for ``κ(P) < 10⁶``."""

_PARALLEL_MIN_BOXES = 4096  # generations at least this large are evaluated on every thread
_CORNER_CHECK = 1e-6  # corners with a float form below 1 − this are inside without exact check

# verdicts of the kernel
_DISCARD = 0
_INNER = 1
_LEAF = 2
_SPLIT = 3
_CENTRE_IN = 4  # flag: the box's centre is certainly in S_q and the priors


class BoxKind(enum.IntEnum):
    """Why a kept box was kept (:attr:`PavingResult.kinds`).

    Attributes
    ----------
    LEAF
        At the minimum size, not discarded: it may hold points of ``S_q``.
    INNER
        Every pose in it is in ``S_q`` (at most ``q`` beams not certainly consistent) and it
        lies inside the priors.
    UNRESOLVED
        Not evaluated: the evaluation budget ran out.
    INTERIOR
        (``refine="hull"``) Inside the convex hull of poses certified to be in ``S_q``: refining
        it could not shrink the bound's ellipse (nor its arc, while the kept headings span less
        than π), so it is kept whole. It may hold poses outside ``S_q``.
    """

    LEAF = 0
    INNER = 1
    UNRESOLVED = 2
    INTERIOR = 3


class PavingStatus(enum.Enum):
    """Outcome of a paving.

    Attributes
    ----------
    REDUCED
        Every box was resolved; at least one is kept.
    EMPTY
        Every box was discarded: no pose of the search region is consistent with all but ``q``
        beams (and the priors) — the bounds or the outlier count were exceeded, or the robot is
        outside the region.
    BUDGET_EXHAUSTED
        The evaluation budget ran out; the kept boxes include the unresolved ones (sound,
        coarser).
    """

    REDUCED = "reduced"
    EMPTY = "empty"
    BUDGET_EXHAUSTED = "budget_exhausted"


@dataclass(frozen=True, eq=False)  # arrays: compared by identity
class BeamSet:
    """One scan's beams.

    Parameters
    ----------
    ranges : array_like, shape (B,)
        Ranges (inches); any value (``inf``, NaN) where ``valid`` is false.
    bearings : array_like, shape (B,)
        Bearings in the sensor frame (radians), finite.
    valid : array_like of bool, shape (B,)
        The beams that returned a reading (not: no return, max range, below min range).
    mount : (float, float, float)
        The sensor's pose ``(m_x, m_y, m_θ)`` in the robot frame (inches, radians).

    Raises
    ------
    ShapeError, ValidationError
        Naming the argument: shapes that differ, a non-finite bearing, a valid beam whose
        range is not a finite number ``≥ 0``, a non-boolean mask, a bad mount.
    """

    ranges: FloatArray
    bearings: FloatArray
    valid: BoolArray
    mount: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        r = _as_vector(self.ranges, "ranges")  # NaN and inf allowed where not valid
        b = check_shape(self.bearings, (r.shape[0],), "bearings")
        v = np.asarray(self.valid)
        if v.dtype != np.bool_:
            raise ValidationError(f"valid: expected a boolean array, found dtype {v.dtype}")
        if v.shape != r.shape:
            raise ShapeError(f"valid: expected shape ({r.shape[0]},), found {v.shape}")
        bad = v & ~(np.isfinite(r) & (r >= 0.0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ValidationError(f"ranges: expected a finite range >= 0 for every valid beam, "
                                  f"found {r[k]} at beam {k}")
        m = check_shape(self.mount, (3,), "mount")
        for name, val in (("ranges", r), ("bearings", b), ("valid", v)):
            arr = val.copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "mount", (float(m[0]), float(m[1]), float(m[2])))

    @classmethod
    def from_ranges(cls, ranges: ArrayLike, bearings: ArrayLike, *, min_range: float,
                    max_range: float,
                    mount: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> BeamSet:
        """The beams with their mask from the sensor's limits.

        A beam is valid when its range is finite, ``≥ min_range`` and ``< max_range`` (a
        reading at the maximum is no return).
        """
        r = _as_vector(ranges, "ranges")
        lo = check_positive(min_range, "min_range", strict=False)
        hi = check_positive(max_range, "max_range")
        if hi <= lo:
            raise ValidationError(f"max_range: expected a number > min_range = {lo}, found {hi}")
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(r) & (r >= lo) & (r < hi)
        return cls(r, np.asarray(bearings, dtype=np.float64), valid, mount)

    @property
    def n_valid(self) -> int:
        """Number of valid beams."""
        return int(np.count_nonzero(self.valid))

    def vectors(self) -> FloatArray:
        """``vᵢ = m + rᵢ·u(βᵢ + m_θ)`` of the valid beams (robot frame, inches), shape (n, 2)."""
        mx, my, mt = self.mount
        r = self.ranges[self.valid]
        a = self.bearings[self.valid] + mt
        return np.stack([mx + r * np.cos(a), my + r * np.sin(a)], axis=1)  # m + r·u(β + m_θ)


def _as_vector(value: ArrayLike, name: str) -> FloatArray:
    """A 1-D float array that may hold NaN and inf (invalid beams' ranges)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name}: expected a real numeric array, found {value!r}") from exc
    if arr.ndim != 1:
        raise ShapeError(f"{name}: expected shape (n,), found {arr.shape}")
    return arr


@dataclass(frozen=True)
class BeamBounds:
    """The declared error bounds of a beam.

    Parameters
    ----------
    range_error : float
        ``e_r``: the true range lies within this of the reading (inches, ``≥ 0``).
    bearing_error : float
        ``e_β``: the true bearing lies within this of the nominal bearing (radians,
        ``0 ≤ e_β ≤ π``).
    map_error : float
        ``ε_map``: every surface point a beam can hit lies within this of an occupied cell
        seed (inches, ``≥ 0``; at least the field's ``seed_gap`` for a rasterized map).
    """

    range_error: float
    bearing_error: float
    map_error: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "range_error",
                           check_positive(self.range_error, "range_error", strict=False))
        b = check_positive(self.bearing_error, "bearing_error", strict=False)
        if b > math.pi:
            raise ValidationError(f"bearing_error: expected a number <= pi, found {b}")
        object.__setattr__(self, "bearing_error", b)
        object.__setattr__(self, "map_error",
                           check_positive(self.map_error, "map_error", strict=False))

    def tolerances(self, ranges: ArrayLike) -> FloatArray:
        """``δᵢ = e_r + 2·sin(e_β/2)·(rᵢ + e_r) + ε_map`` for ranges ``rᵢ`` (inches)."""
        r = np.asarray(ranges, dtype=np.float64)
        chord = 2.0 * math.sin(0.5 * self.bearing_error)  # 2 sin(e_β/2)
        return self.range_error + chord * (r + self.range_error) + self.map_error


@dataclass(frozen=True)
class PavingConfig:
    """Settings of the branch and bound.

    Parameters
    ----------
    min_xy : float
        A box is a leaf when its x and y sides are at most this (inches, > 0) ...
    min_theta : float or None
        ... and its heading side at most this (radians, > 0); default ``min_xy/theta_scale``,
        the heading width that moves an endpoint at the typical range by ``min_xy``.
    max_evaluations : int
        Budget of box evaluations (≥ 1); the boxes left when it runs out are kept whole.
    free_space : bool
        Discard boxes certainly farther than ``ε_map + seed_gap`` from every free seed.
    theta_scale : float or None
        The length (inches) a heading width is multiplied by to compare it with the x and y
        widths when choosing the side to bisect; default the median ``|vᵢ|``.
    refine : {"all", "hull"}
        ``"all"``: bisect every undecided box down to the leaf size (the paving of SIVIA, for
        clustering several candidate places). ``"hull"``: keep whole the boxes inside the
        convex hull (``xy``) × interval (θ) of the box centres certified to be in ``S_q`` — the
        one consensus of a local update is as tight, at a fraction of the cost.
    """

    min_xy: float = 1.0
    min_theta: float | None = None
    max_evaluations: int = 2_000_000
    free_space: bool = True
    theta_scale: float | None = None
    refine: str = "all"

    def __post_init__(self) -> None:
        if self.refine not in ("all", "hull"):
            raise ValidationError(f"refine: expected 'all' or 'hull', found {self.refine!r}")
        check_positive(self.min_xy, "min_xy")
        if self.min_theta is not None:
            check_positive(self.min_theta, "min_theta")
        n = self.max_evaluations
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValidationError(f"max_evaluations: expected an integer >= 1, found {n!r}")
        if self.theta_scale is not None:
            check_positive(self.theta_scale, "theta_scale")


@dataclass(frozen=True)
class PavingBound:
    """The consensus of a paving: a position ellipse × a heading arc.

    Attributes
    ----------
    location : Ellipsoid
        2-D, contains every kept box's ``xy`` rectangle (inches).
    orientation : AngleInterval
        Contains every kept box's heading interval (radians).
    """

    location: Ellipsoid
    orientation: AngleInterval


@dataclass(frozen=True, eq=False)  # arrays: compared by identity
class BoxCluster:
    """One connected component of kept boxes.

    Attributes
    ----------
    indices : ndarray of int64
        Rows of the paving's boxes.
    boxes : ndarray, shape (k, 6)
        Those boxes.
    """

    indices: IntArray
    boxes: FloatArray

    def bound(self) -> PavingBound:
        """The component's ellipse × arc (:func:`paving_bound`)."""
        return paving_bound(self.boxes)


@dataclass(frozen=True, eq=False)  # arrays: compared by identity
class PavingResult:
    """The outer paving of a scan's q-relaxed set; it certifies itself.

    Attributes
    ----------
    status : PavingStatus
        See :class:`PavingStatus`.
    boxes : ndarray, shape (K, 6)
        Kept boxes, rows ``(x_lo, x_hi, y_lo, y_hi, θ_lo, θ_hi)`` (inches, radians; θ unwrapped
        as in the search boxes); their union contains ``S_q``.
    kinds : ndarray of int8, shape (K,)
        :class:`BoxKind` of each.
    evaluations : int
        Boxes evaluated.
    discarded : int
        Boxes discarded.
    q : int
        Beams allowed to be inconsistent.
    n_valid : int
        Valid beams.
    seconds : float
        Wall time.
    fewest_bad : int or None
        The fewest bad beams found at a pose of ``S_q`` and the priors: the least bound over
        the box centres the search certified (module docstring, ``refine="hull"``), so the
        fewest over ``S_q`` is at most this. ``None``: no centre was certified.
    best_pose : ndarray, shape (3,), or None
        That centre ``(x, y, θ)``: a pose in the priors with at most ``fewest_bad`` bad beams.
    """

    status: PavingStatus
    boxes: FloatArray
    kinds: np.ndarray = field(repr=False)
    evaluations: int
    discarded: int
    q: int
    n_valid: int
    seconds: float
    fewest_bad: int | None = None
    best_pose: FloatArray | None = field(default=None, repr=False)

    @property
    def kept(self) -> int:
        """Number of kept boxes."""
        return int(self.boxes.shape[0])

    def contains(self, pose: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether a pose ``(x, y, θ)`` lies in a kept box, θ modulo 2π (``tol``: in, rad)."""
        p = check_shape(pose, (3,), "pose")
        t = check_positive(tol, "tol", strict=False)
        b = self.boxes
        if b.shape[0] == 0:
            return False
        inside_xy = ((b[:, 0] - t <= p[0]) & (p[0] <= b[:, 1] + t) & (b[:, 2] - t <= p[1])
                     & (p[1] <= b[:, 3] + t))
        lift = p[2] + TWO_PI * np.ceil((b[:, 4] - t - p[2]) / TWO_PI)  # smallest ≥ θ_lo − tol
        return bool(np.any(inside_xy & (lift <= b[:, 5] + t)))

    def bound(self) -> PavingBound | None:
        """The kept boxes' ellipse × arc (:func:`paving_bound`); ``None`` when ``EMPTY``."""
        return None if self.boxes.shape[0] == 0 else paving_bound(self.boxes)

    def clusters(self, gap_xy: float | None = None,
                 gap_theta: float | None = None) -> list[BoxCluster]:
        """Connected components of the kept boxes (:func:`cluster_boxes`)."""
        return cluster_boxes(self.boxes, gap_xy=gap_xy, gap_theta=gap_theta)


# --------------------------------------------------------------------------- kernel records
class _BeamTable(NamedTuple):
    """The valid beams, by ascending ``|vᵢ|`` (the short beams decide big boxes first)."""

    vx: FloatArray  # vᵢ, robot frame
    vy: FloatArray
    norm: FloatArray  # |vᵢ|
    delta_out: FloatArray  # δᵢ + slack: the discard test
    delta_in: FloatArray  # δᵢ − slack: the inner test


class _SearchParams(NamedTuple):
    """The kernel's scalars: the outlier count, leaf sizes and the priors."""

    q: int
    min_xy: float
    min_theta: float
    free_out: float  # ε_map + g + slack; inf: no free-space prior
    free_in: float  # ε_map + g − slack
    use_ellipse: bool
    cx: float  # prior ellipse centre
    cy: float
    a11: float  # P⁻¹
    a12: float
    a22: float
    level_out: float  # 1 + ELLIPSE_LEVEL_RTOL
    level_in: float  # 1 − ELLIPSE_LEVEL_RTOL


@njit(cache=True, nogil=True)
def _edge_min_form(fx: float, lo: float, hi: float, a: float, b: float, c: float) -> float:
    """``min over t ∈ [lo, hi] of a·f² + 2b·f·t + c·t²`` (``c > 0``): one edge of a rectangle."""
    t = -b * fx / c  # the unconstrained minimizer
    t = min(hi, max(lo, t))
    return a * fx * fx + 2.0 * b * fx * t + c * t * t


@njit(cache=True, nogil=True)
def _verdict(box: FloatArray, open_bits: np.ndarray, n_out0: int, beams: _BeamTable,
             fld: FieldTable, prm: _SearchParams) -> tuple[int, int, int]:
    """Discard, inner, leaf or split: one box against its open beams (the module's lemma).

    ``open_bits`` marks the beams its parent left undecided (bit ``i % 64`` of word
    ``i // 64``), ``n_out0`` counts those its parent found certainly inconsistent: a certificate
    of the parent holds on the child, a subset. The beams this box decides are cleared from
    ``open_bits``. Returns the verdict, plus :data:`_CENTRE_IN` when the box's centre is itself
    certainly in ``S_q`` and the priors (the same tests with ``r_box = 0``), the updated
    count, and for such a centre the beams not certainly consistent there (a bound on its bad
    beams; −1 otherwise).
    """
    xc = 0.5 * (box[0] + box[1])  # X_c
    yc = 0.5 * (box[2] + box[3])
    tc = 0.5 * (box[4] + box[5])
    hx = 0.5 * (box[1] - box[0])  # half-widths
    hy = 0.5 * (box[3] - box[2])
    ht = 0.5 * (box[5] - box[4])
    rho = math.sqrt(hx * hx + hy * hy)  # √(h_x² + h_y²)
    in_priors = True  # the whole box certainly inside the priors
    centre_in = True  # its centre certainly inside them
    if prm.use_ellipse:
        dxl = box[0] - prm.cx
        dxh = box[1] - prm.cx
        dyl = box[2] - prm.cy
        dyh = box[3] - prm.cy
        if not (dxl <= 0.0 <= dxh and dyl <= 0.0 <= dyh):  # centre outside: min on an edge
            qmin = min(_edge_min_form(dxl, dyl, dyh, prm.a11, prm.a12, prm.a22),
                       _edge_min_form(dxh, dyl, dyh, prm.a11, prm.a12, prm.a22),
                       _edge_min_form(dyl, dxl, dxh, prm.a22, prm.a12, prm.a11),
                       _edge_min_form(dyh, dxl, dxh, prm.a22, prm.a12, prm.a11))
            if qmin > prm.level_out:  # min over the rectangle of (p − c)ᵀP⁻¹(p − c) > 1
                return _DISCARD, n_out0, -1
        for dx in (dxl, dxh):  # max of a convex form: at a corner
            for dy in (dyl, dyh):
                if prm.a11 * dx * dx + 2.0 * prm.a12 * dx * dy + prm.a22 * dy * dy > prm.level_in:
                    in_priors = False
        dx = xc - prm.cx
        dy = yc - prm.cy
        if prm.a11 * dx * dx + 2.0 * prm.a12 * dx * dy + prm.a22 * dy * dy > prm.level_in:
            centre_in = False
    if prm.free_out < math.inf:
        d, off2 = lattice_lookup(fld.to_free, fld, xc, yc)
        t = d - rho - prm.free_out
        if t > 0.0 and t * t > off2:  # D̲_free(x_c, y_c) − ρ > ε_map + g: no free seed near
            return _DISCARD, n_out0, -1
        t = prm.free_in - d - rho
        if not (t >= 0.0 and t * t >= off2):  # not certainly within the margin everywhere
            in_priors = False
        t = prm.free_in - d
        if not (t >= 0.0 and t * t >= off2):
            centre_in = False
    chord = 2.0 * math.sin(0.5 * min(ht, math.pi))  # 2 sin(h_θ/2)
    c = math.cos(tc)
    s = math.sin(tc)
    n_out = n_out0
    n_open = 0
    n_centre = 0  # open beams not certainly consistent at the centre
    for w in range(open_bits.shape[0]):
        word = open_bits[w]
        if word == 0:
            continue
        for b in range(64):
            bit = np.uint64(1) << np.uint64(b)
            if not word & bit:
                continue
            i = 64 * w + b
            ex = xc + c * beams.vx[i] - s * beams.vy[i]  # eᵢ(X_c) = (x_c, y_c) + R(θ_c)vᵢ
            ey = yc + s * beams.vx[i] + c * beams.vy[i]
            d, off2 = lattice_lookup(fld.to_occupied, fld, ex, ey)  # D(ℓ), |eᵢ − ℓ|²
            rb = rho + chord * beams.norm[i]  # r_box,i = √(h_x² + h_y²) + 2 sin(h_θ/2)|vᵢ|
            t = d - rb - beams.delta_out[i]
            if t > 0.0 and t * t > off2:  # D(ℓ) − |eᵢ − ℓ| − r_box,i > δᵢ: certainly out
                word &= ~bit
                n_out += 1
                if n_out > prm.q:
                    return _DISCARD, n_out, -1
                continue
            t = beams.delta_in[i] - d - rb
            if t >= 0.0 and t * t >= off2:  # D(ℓ) + |eᵢ − ℓ| + r_box,i ≤ δᵢ: certainly in
                word &= ~bit
                continue
            n_open += 1
            t = beams.delta_in[i] - d
            if not (t >= 0.0 and t * t >= off2):  # D(ℓ) + |eᵢ − ℓ| > δᵢ at the centre
                n_centre += 1
        open_bits[w] = word
    certified = centre_in and n_out + n_centre <= prm.q
    flag = _CENTRE_IN if certified else 0
    centre_bad = n_out + n_centre if certified else -1
    if in_priors and n_out + n_open <= prm.q:
        return _INNER | flag, n_out, centre_bad
    if (box[1] - box[0] <= prm.min_xy and box[3] - box[2] <= prm.min_xy
            and box[5] - box[4] <= prm.min_theta):
        return _LEAF | flag, n_out, centre_bad
    return _SPLIT | flag, n_out, centre_bad


@njit(cache=True, nogil=True)
def _verdicts(lo: int, hi: int, boxes: FloatArray, open_bits: np.ndarray, n_out: IntArray,
              beams: _BeamTable, fld: FieldTable, prm: _SearchParams, out: np.ndarray,
              centre_bad: IntArray) -> None:
    """``out[k]`` = the verdict of ``boxes[k]`` for ``lo ≤ k < hi``; updates its beam state.

    ``centre_bad[k]``: the bound on the bad beams at its centre when that centre is certified
    (−1 otherwise).
    """
    for k in range(lo, hi):
        code, n, c = _verdict(boxes[k], open_bits[k], n_out[k], beams, fld, prm)
        out[k] = code
        n_out[k] = n
        centre_bad[k] = c


# --------------------------------------------------------------------------- inputs
def q_from_fraction(fraction: float, n_valid: int) -> int:
    """``q = ⌊fraction·n_valid⌋``: at most that fraction of the valid beams may be outliers.

    The floor is exact, not a rounding choice: an integer count ``k ≤ f·n`` satisfies
    ``k ≤ ⌊f·n⌋``.
    """
    f = check_finite_scalar(fraction, "fraction")
    if not 0.0 <= f <= 1.0:
        raise ValidationError(f"fraction: expected a number in [0, 1], found {f}")
    if isinstance(n_valid, bool) or not isinstance(n_valid, int | np.integer) or n_valid < 0:
        raise ValidationError(f"n_valid: expected an integer >= 0, found {n_valid!r}")
    return int(math.floor(f * int(n_valid)))


def _check_boxes(boxes: ArrayLike) -> FloatArray:
    b = check_shape(np.atleast_2d(as_float_array(boxes, "boxes")), (None, 6), "boxes")
    if b.shape[0] == 0:
        raise ShapeError("boxes: expected at least one box (K >= 1), found shape (0, 6)")
    bad = (b[:, 1] < b[:, 0]) | (b[:, 3] < b[:, 2]) | (b[:, 5] < b[:, 4])
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValidationError(f"boxes: expected lo <= hi on every side, found row {k}: "
                              f"{b[k].tolist()}")
    wide = b[:, 5] - b[:, 4] > TWO_PI
    if wide.any():
        k = int(np.flatnonzero(wide)[0])
        raise ValidationError(f"boxes: expected a heading width <= 2*pi, found "
                              f"{b[k, 5] - b[k, 4]} in row {k}")
    return kernel_array(b)


def search_box(location: Ellipsoid, orientation: AngleInterval) -> FloatArray:
    """The box ``(1, 6)`` around an ellipse × arc (a prior consensus), θ unwrapped at its centre.

    ``c ± √diag(P)`` (the ellipse's bounding box, widened by a relative ``1e-12`` for its
    rounding) × ``[θ̂ − w, θ̂ + w]``; pass the same ellipse as ``prior`` to
    :func:`qrelaxed_paving` to cut the box's corners.
    """
    check_instance(location, Ellipsoid, "location", article=False)
    check_instance(orientation, AngleInterval, "orientation", article=False)
    if location.n != 2:
        raise ShapeError(f"location: expected a 2-D ellipse, found dimension {location.n}")
    c = location.center
    half = np.sqrt(np.diag(location.shape))  # max over E of |x_k − c_k| = √P_kk
    half = half * (1.0 + PAVING_SLACK_RTOL) + PAVING_SLACK_RTOL * (np.abs(c) + 1.0)
    w = orientation.halfwidth
    return np.array([[c[0] - half[0], c[0] + half[0], c[1] - half[1], c[1] + half[1],
                      orientation.center - w, orientation.center + w]])


def global_box(distance_field: DistanceField) -> FloatArray:
    """The box ``(1, 6)``: the grid's extent × every heading ``[−π, π]``."""
    check_instance(distance_field, DistanceField, "distance_field", article=False)
    x0, x1, y0, y1 = distance_field.extent()
    return np.array([[x0, x1, y0, y1, -math.pi, math.pi]])


def _beam_table(beams: BeamSet, bounds: BeamBounds, scale: float) -> _BeamTable:
    v = beams.vectors()
    norm = np.hypot(v[:, 0], v[:, 1])  # |vᵢ|
    order = np.argsort(norm, kind="stable")
    delta = bounds.tolerances(beams.ranges[beams.valid])  # δᵢ
    slack = (PAVING_SLACK_RTOL + FIELD_SLACK_RTOL) * (scale + delta)  # rounding, and the field's
    return _BeamTable(kernel_array(v[order, 0]), kernel_array(v[order, 1]),
                      kernel_array(norm[order]), kernel_array((delta + slack)[order]),
                      kernel_array((delta - slack)[order]))


def bad_beam_bounds(distance_field: DistanceField, beams: BeamSet, bounds: BeamBounds,
                    poses: ArrayLike) -> IntArray:
    """Upper bounds on the bad beams of a scan at each of some poses.

    A valid beam counts unless it is certainly consistent at the pose ``X``:
    ``D̄(eᵢ(X)) ≤ δᵢ`` with the field's upper bound ``D̄``
    (:meth:`~setfusion.world.distance.DistanceField.occupied_bounds`) and ``δᵢ`` narrowed by the
    paving's rounding slack (the centre test of :func:`qrelaxed_paving`). So the true number of
    bad beams at ``X`` is at most the bound.

    Parameters
    ----------
    distance_field : DistanceField
        The map's distance field.
    beams : BeamSet
        The scan.
    bounds : BeamBounds
        ``e_r``, ``e_β``, ``ε_map``.
    poses : array_like, shape (P, 3)
        Poses ``(x, y, θ)`` (inches, radians).

    Returns
    -------
    ndarray of int64, shape (P,)

    Notes
    -----
    The definitions and the rounding: the module docstring.
    """
    check_instance(distance_field, DistanceField, "distance_field", article=False)
    check_instance(beams, BeamSet, "beams", article=False)
    check_instance(bounds, BeamBounds, "bounds", article=False)
    X = check_shape(as_float_array(poses, "poses"), (None, 3), "poses")
    if not np.isfinite(X).all():
        raise ValidationError("poses: expected finite values, found a non-finite one")
    v = beams.vectors()
    if v.shape[0] == 0 or X.shape[0] == 0:
        return np.zeros(X.shape[0], dtype=np.int64)
    vmax = float(np.hypot(v[:, 0], v[:, 1]).max())
    scale = (float(np.abs(X[:, :2]).max()) * 2.0 + (1.0 + float(np.abs(X[:, 2]).max())) * vmax
             + distance_field.table.scale)  # as the paving's (its boxes: these points)
    table = _beam_table(beams, bounds, scale)
    c, s = np.cos(X[:, 2:3]), np.sin(X[:, 2:3])
    ex = X[:, :1] + c * table.vx - s * table.vy  # eᵢ(X) = (x, y) + R(θ)vᵢ
    ey = X[:, 1:2] + s * table.vx + c * table.vy
    _, hi = distance_field.occupied_bounds(np.stack([ex.ravel(), ey.ravel()], axis=1))
    return np.asarray((hi.reshape(ex.shape) > table.delta_in).sum(axis=1), dtype=np.int64)


class _CertifiedHull:
    """The convex hull (``xy``) × interval (θ) of poses certified to lie in ``S_q``."""

    def __init__(self) -> None:
        self.points = np.empty((0, 2))
        self.theta = (math.inf, -math.inf)
        self.equations: FloatArray | None = None  # rows (n, b): n·p + b ≤ 0 inside

    def add(self, boxes: FloatArray) -> None:
        """Add the centres of ``boxes`` (certified poses)."""
        if boxes.shape[0] == 0:
            return
        from scipy.spatial import ConvexHull, QhullError

        xy = np.stack([0.5 * (boxes[:, 0] + boxes[:, 1]), 0.5 * (boxes[:, 2] + boxes[:, 3])], 1)
        th = 0.5 * (boxes[:, 4] + boxes[:, 5])
        self.theta = (min(self.theta[0], float(th.min())), max(self.theta[1], float(th.max())))
        if self.equations is not None:  # only the points outside the hull can change it
            xy = xy[(xy @ self.equations[:, :2].T + self.equations[:, 2] > 0.0).any(axis=1)]
            if xy.shape[0] == 0:
                return
        pts = np.concatenate([self.points, xy])
        try:
            h = ConvexHull(pts)
        except QhullError:  # fewer than three points off a line: no area yet
            self.points = np.unique(pts, axis=0)
            return
        self.points = pts[h.vertices]
        self.equations = h.equations

    def holds(self, boxes: FloatArray) -> BoolArray:
        """Whether each box lies inside the hull × interval."""
        if self.equations is None or boxes.shape[0] == 0:
            return np.zeros(boxes.shape[0], dtype=bool)
        n, b = self.equations[:, :2], self.equations[:, 2]
        ok = (boxes[:, 4] >= self.theta[0]) & (boxes[:, 5] <= self.theta[1])
        for ix, iy in ((0, 2), (1, 2), (0, 3), (1, 3)):  # every corner inside every half-plane
            ok &= ((boxes[:, [ix, iy]] @ n.T) + b <= 0.0).all(axis=1)
        return ok


def _bisect(boxes: FloatArray, theta_scale: float, min_xy: float,
            min_theta: float) -> FloatArray:
    """Halve each box along its widest side (heading × ``theta_scale``) not yet at its minimum."""
    w = boxes[:, 1::2] - boxes[:, 0::2]  # widths (x, y, θ)
    score = w * np.array([1.0, 1.0, theta_scale])
    score[w <= np.array([min_xy, min_xy, min_theta])] = -1.0  # sides at their minimum stay
    d = np.argmax(score, axis=1)
    rows = np.arange(boxes.shape[0])
    lo = boxes[rows, 2 * d]
    hi = boxes[rows, 2 * d + 1]
    mid = np.clip(lo + 0.5 * (hi - lo), lo, hi)  # a float in [lo, hi]: the halves cover it
    out = np.concatenate([boxes, boxes])
    n = boxes.shape[0]
    out[rows, 2 * d + 1] = mid  # first halves [lo, mid], then second halves [mid, hi]
    out[n + rows, 2 * d] = mid
    return out


def qrelaxed_paving(distance_field: DistanceField, beams: BeamSet, bounds: BeamBounds, q: int,
                    boxes: ArrayLike, *, prior: Ellipsoid | None = None,
                    config: PavingConfig | None = None) -> PavingResult:
    """Outer paving of the q-relaxed set ``S_q`` of one scan (module docstring).

    Parameters
    ----------
    distance_field : DistanceField
        The map's distance field.
    beams : BeamSet
        The scan.
    bounds : BeamBounds
        ``e_r``, ``e_β``, ``ε_map``.
    q : int
        Valid beams allowed to be inconsistent, ``0 ≤ q ≤ n_valid``
        (:func:`q_from_fraction`).
    boxes : array_like, shape (M, 6) or (6,)
        The search region: boxes ``(x_lo, x_hi, y_lo, y_hi, θ_lo, θ_hi)``, each heading width
        ``≤ 2π`` (:func:`search_box`, :func:`global_box`).
    prior : Ellipsoid, optional
        A 2-D prior on the position: boxes outside it are discarded.
    config : PavingConfig, optional
        Leaf sizes, budget, the free-space prior.

    Returns
    -------
    PavingResult
        ``EMPTY`` when no pose of the region is consistent (a status, never an exception).

    Raises
    ------
    ShapeError, ValidationError
        Naming the argument: bad boxes, ``q`` not an integer in ``[0, n_valid]``, an argument
        of the wrong type.

    Notes
    -----
    The guarantee, the lemma and the rounding slack: the module docstring;
    ``docs/qrelaxed.md``.
    """
    t0 = time.perf_counter()
    check_instance(distance_field, DistanceField, "distance_field", article=False)
    check_instance(beams, BeamSet, "beams", article=False)
    check_instance(bounds, BeamBounds, "bounds", article=False)
    cfg = PavingConfig() if config is None else config
    check_instance(cfg, PavingConfig, "config", article=False)
    n_valid = beams.n_valid
    if isinstance(q, bool) or not isinstance(q, int | np.integer) or not 0 <= q <= n_valid:
        raise ValidationError(f"q: expected an integer in [0, n_valid = {n_valid}], found {q!r}")
    box0 = _check_boxes(boxes)
    fld = distance_field.table
    if prior is not None:
        check_instance(prior, Ellipsoid, "prior", article=False)
        if prior.n != 2:
            raise ShapeError(f"prior: expected a 2-D ellipse, found dimension {prior.n}")
        a = prior.information
        cx, cy = float(prior.center[0]), float(prior.center[1])
        a11, a12, a22 = float(a[0, 0]), float(0.5 * (a[0, 1] + a[1, 0])), float(a[1, 1])
    else:
        cx = cy = a12 = 0.0
        a11 = a22 = 1.0
    v = beams.vectors()
    norms = np.hypot(v[:, 0], v[:, 1])
    vmax = float(norms.max()) if norms.size else 0.0
    scale = (float(np.abs(box0[:, :4]).max()) * 2.0 + (1.0 + float(np.abs(box0[:, 4:]).max()))
             * vmax + fld.scale)  # magnitudes of the tests' operands
    margin = bounds.map_error + distance_field.seed_gap  # ε_map + g
    slack = (PAVING_SLACK_RTOL + FIELD_SLACK_RTOL) * (scale + margin)
    free_out, free_in = (margin + slack, margin - slack) if cfg.free_space else (math.inf,
                                                                                 math.inf)
    theta_scale = (cfg.theta_scale if cfg.theta_scale is not None
                   else float(np.median(norms)) if norms.size else 1.0)
    min_theta = cfg.min_theta if cfg.min_theta is not None else cfg.min_xy / theta_scale
    prm = _SearchParams(int(q), float(cfg.min_xy), float(min_theta), free_out, free_in,
                        prior is not None, cx, cy, a11, a12, a22, 1.0 + ELLIPSE_LEVEL_RTOL,
                        1.0 - ELLIPSE_LEVEL_RTOL)
    table = _beam_table(beams, bounds, scale)

    kept: list[FloatArray] = []
    kinds: list[np.ndarray] = []
    evaluations = discarded = 0
    current = box0
    words = (n_valid + 63) // 64
    bits = np.zeros((box0.shape[0], words), dtype=np.uint64)  # every valid beam open
    for i in range(n_valid):
        bits[:, i // 64] |= np.uint64(1) << np.uint64(i % 64)
    n_out = np.zeros(box0.shape[0], dtype=np.int64)
    unresolved = np.empty((0, 6))
    fewest = n_valid + 1  # the fewest bad beams at a certified centre (n_valid + 1: none yet)
    best: FloatArray | None = None  # that centre
    hull = _CertifiedHull() if cfg.refine == "hull" else None
    while current.shape[0]:
        left = cfg.max_evaluations - evaluations
        if left <= 0:
            unresolved = current
            break
        rest = current[left:]
        current, bits, n_out = current[:left], bits[:left], n_out[:left]
        out = np.empty(current.shape[0], dtype=np.int8)
        centre_bad = np.empty(current.shape[0], dtype=np.int64)
        run_chunks(_verdicts, current.shape[0], current, bits, n_out, table, fld, prm, out,
                   centre_bad, parallel=current.shape[0] >= _PARALLEL_MIN_BOXES)
        evaluations += current.shape[0]
        if (centre_bad >= 0).any():
            j = int(np.argmin(np.where(centre_bad >= 0, centre_bad, n_valid + 1)))
            if centre_bad[j] < fewest:  # the best certified centre so far
                fewest = int(centre_bad[j])
                b = current[j]
                best = np.array([0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5])])
        code = out & 3
        discarded += int(np.count_nonzero(code == _DISCARD))
        for c, kind in ((_INNER, BoxKind.INNER), (_LEAF, BoxKind.LEAF)):
            sel = code == c
            if sel.any():
                kept.append(current[sel])
                kinds.append(np.full(int(sel.sum()), kind, dtype=np.int8))
        split = code == _SPLIT
        if hull is not None:
            hull.add(current[(out & _CENTRE_IN) != 0])
            inside = np.zeros(current.shape[0], dtype=bool)
            inside[split] = hull.holds(current[split])
            if inside.any():  # refining these cannot shrink the bound: kept whole
                kept.append(current[inside])
                kinds.append(np.full(int(inside.sum()), BoxKind.INTERIOR, dtype=np.int8))
                split &= ~inside
        current = _bisect(current[split], theta_scale, cfg.min_xy, min_theta)
        bits = np.concatenate([bits[split], bits[split]])  # both halves inherit the state
        n_out = np.concatenate([n_out[split], n_out[split]])
        if rest.shape[0]:
            unresolved = np.concatenate([current, rest])
            break
    if unresolved.shape[0]:
        kept.append(unresolved)
        kinds.append(np.full(unresolved.shape[0], BoxKind.UNRESOLVED, dtype=np.int8))
    all_boxes = np.concatenate(kept) if kept else np.empty((0, 6))
    all_kinds = np.concatenate(kinds) if kinds else np.empty(0, dtype=np.int8)
    if unresolved.shape[0]:
        status = PavingStatus.BUDGET_EXHAUSTED
    elif all_boxes.shape[0]:
        status = PavingStatus.REDUCED
    else:
        status = PavingStatus.EMPTY
    for arr in (all_boxes, all_kinds):
        arr.setflags(write=False)
    return PavingResult(status, all_boxes, all_kinds, evaluations, discarded, int(q), n_valid,
                        time.perf_counter() - t0, fewest if best is not None else None, best)


# --------------------------------------------------------------------------- bounding sets
def _enclosing_ellipse(points: FloatArray) -> Ellipsoid:
    """The minimum-area ellipse of ``points`` (Khachiyan on their hull), holding every one."""
    from scipy.spatial import ConvexHull, QhullError

    from .mvee import khachiyan_mvee

    chosen = np.zeros(points.shape[0], dtype=bool)
    try:
        chosen[ConvexHull(points).vertices] = True
    except QhullError:  # no three corners off a line (cannot happen for boxes of positive area)
        return khachiyan_mvee(np.unique(points, axis=0)).ellipsoid
    for _ in range(4):
        certified = points[chosen]
        E = khachiyan_mvee(certified).ellipsoid  # certified (exactly) to hold ``chosen``
        near = np.flatnonzero((E.quad_form(points) > 1.0 - _CORNER_CHECK) & ~chosen)
        if near.size:  # a copy of a certified point is certified with it
            same = (points[near][:, None, :] == certified[None, :, :]).all(axis=2).any(axis=1)
            near = near[~same]
        if not near.size:  # the others lie inside by more than any rounding of their form
            return E
        chosen[near] = True  # near the boundary: certify them too
    return khachiyan_mvee(np.unique(points, axis=0)).ellipsoid


def arc_hull(lo: FloatArray, hi: FloatArray) -> AngleInterval:
    """The smallest arc containing the intervals ``[lo_k, hi_k]`` (radians) on the circle.

    Padded by a relative ``PAVING_SLACK_RTOL``; the whole circle when no gap is wider than the
    padding.
    """
    pad = PAVING_SLACK_RTOL * (1.0 + float(np.abs(lo).max()) + float(np.abs(hi).max()))
    if float((hi - lo).max()) >= TWO_PI:
        return AngleInterval(0.0, math.pi)
    a = np.mod(lo, TWO_PI)  # starts in [0, 2π)
    b = a + (hi - lo)
    start = float(a.min())
    order = np.argsort(a, kind="stable")  # the shifted copies (all < 0 <= a) come first
    la = np.concatenate([a[order] - TWO_PI, a[order]])  # they cover the wrap-around
    lb = np.concatenate([b[order] - TWO_PI, b[order]])
    # sweep [start, start + 2π): before interval k the covered part ends at reach[k]
    reach = np.maximum(np.maximum.accumulate(np.concatenate([[start], lb]))[:-1], start)
    gaps = la - reach  # a gap (reach[k], la[k]) where positive
    k = int(np.argmax(gaps))
    best_len, best_lo, best_hi = float(gaps[k]), float(reach[k]), float(la[k])
    end = start + TWO_PI
    last = max(start, float(lb.max()))
    if end - last > best_len:
        best_len, best_lo, best_hi = end - last, last, end
    if best_len <= 2.0 * pad:
        return AngleInterval(0.0, math.pi)
    return AngleInterval.from_bounds(best_hi - pad, best_lo + TWO_PI + pad)  # the complement


def paving_bound(boxes: ArrayLike) -> PavingBound:
    """Ellipse × arc containing boxes ``(x_lo, x_hi, y_lo, y_hi, θ_lo, θ_hi)``.

    Parameters
    ----------
    boxes : array_like, shape (K, 6)
        At least one box with positive x and y widths.

    Returns
    -------
    PavingBound
        The minimum-area ellipse of the boxes' ``xy`` corners
        (:func:`~setfusion.fusion.mvee.khachiyan_mvee` on their convex hull; every corner
        certified inside it — the hull's vertices in exact arithmetic, any other corner whose
        float form is within ``1e-6`` of the boundary added and certified too) × the smallest
        arc containing every heading interval (padded by a relative ``1e-12``).
    """
    b = _check_boxes(boxes)
    corners = np.concatenate([b[:, [0, 2]], b[:, [1, 2]], b[:, [0, 3]], b[:, [1, 3]]])
    return PavingBound(_enclosing_ellipse(corners), arc_hull(b[:, 4], b[:, 5]))


@njit(cache=True, nogil=True)
def _components(b: FloatArray, order: IntArray, gx: float, gy: float, gt: float) -> IntArray:
    """Union-find of the boxes whose extents, inflated by the gaps, overlap (θ on the circle)."""
    n = b.shape[0]
    parent = np.arange(n)
    for a in range(n):
        i = order[a]
        for c in range(a + 1, n):
            j = order[c]
            if b[j, 0] > b[i, 1] + gx:  # sorted by x_lo: no later box reaches i
                break
            if b[j, 2] > b[i, 3] + gy or b[i, 2] > b[j, 3] + gy:
                continue
            dt = 0.5 * (b[j, 4] + b[j, 5]) - 0.5 * (b[i, 4] + b[i, 5])
            dt = abs((dt + math.pi) % (2.0 * math.pi) - math.pi)  # centres' distance on the circle
            if dt > 0.5 * (b[i, 5] - b[i, 4]) + 0.5 * (b[j, 5] - b[j, 4]) + gt:
                continue
            ri = i
            while parent[ri] != ri:
                ri = parent[ri]
            rj = j
            while parent[rj] != rj:
                rj = parent[rj]
            root = min(ri, rj)
            parent[max(ri, rj)] = root  # union: the smaller index is the root
            while parent[i] != root:  # path compression along both paths
                nxt = parent[i]
                parent[i] = root
                i = nxt
            while parent[j] != root:
                nxt = parent[j]
                parent[j] = root
                j = nxt
            i = order[a]
    for k in range(n):
        r = k
        while parent[r] != r:
            r = parent[r]
        parent[k] = r
    return parent


def cluster_boxes(boxes: ArrayLike, *, gap_xy: float | None = None,
                  gap_theta: float | None = None) -> list[BoxCluster]:
    """Connected components of boxes: two boxes join when their extents, grown by the gaps, meet.

    Parameters
    ----------
    boxes : array_like, shape (K, 6)
        Boxes ``(x_lo, x_hi, y_lo, y_hi, θ_lo, θ_hi)`` (a paving's kept boxes).
    gap_xy, gap_theta : float, optional
        Gaps (inches, radians, ``≥ 0``) below which two boxes count as touching; default
        the default leaf size ``min_xy`` and, for headings, 1°.

    Returns
    -------
    list of BoxCluster
        Largest first (by number of boxes); ``[]`` for no box. Headings are compared on the
        circle (a box near ``π`` meets one near ``−π``).
    """
    arr = as_float_array(boxes, "boxes")
    if arr.shape == (0, 6):
        return []
    b = _check_boxes(arr)
    gx = check_positive(PavingConfig().min_xy if gap_xy is None else gap_xy, "gap_xy",
                        strict=False)
    gt = check_positive(math.radians(1.0) if gap_theta is None else gap_theta, "gap_theta",
                        strict=False)
    order = np.argsort(b[:, 0], kind="stable")
    roots = _components(b, kernel_array(order, np.int64), gx, gx, gt)
    labels, inverse, counts = np.unique(roots, return_inverse=True, return_counts=True)
    out = []
    for k in np.argsort(-counts, kind="stable"):
        idx = np.flatnonzero(inverse == k)
        out.append(BoxCluster(idx, b[idx]))
    return out
