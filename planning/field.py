"""The Sensory Uncertainty Field (Takeda & Latombe [7]) over (x, y, θ): grid, computation, key.

The field
---------
Takeda & Latombe's SUF assigns to every configuration the uncertainty that the localization
would have if the robot sensed there ("the SUF is computed over the robot parameter space, to
predict the uncertainty in all possible configurations that would be computed by matching the
data given by the robot sensors against the model of the environment", paper section 2). They
measure it by the *expected* (statistical) localization error. Our estimator is set-membership
(bounded errors), so we use the *worst case*: the size of the predicted fused location set.

At each grid configuration X = (x, y, θ) the field calls the C-estimator's own prediction,
:func:`setfusion.estimator.prediction.predict_uncertainty` (ideal scan from the sensor model →
the estimator's line bounds → strips and orientation intervals → sequential cuts of a nominal
prior disk of radius R₀ centred on X; :class:`PriorModel`), and keeps three components: the
fused ellipse's area, its largest semi-axis a_max, and the orientation half-width σθ.

The scalar the planner uses (:class:`FieldMeasure`, default ``"max_semi_axis"``):

    f(X) = a_max(X) + w_θ · σθ(X)          (w_θ = 0 by default; inches per radian)

Why the largest semi-axis and not the area: the area of a long thin ellipse is small, yet that
is exactly the failure of the paper's area A (two parallel edges constrain y to a thin strip and
leave x at the prior's size R₀: small area, large x error). The largest semi-axis is the
worst-case position error in inches, comparable with the drift Δε of section 3 and with the
clearance; it is high in area A (≈ R₀) and low where differently oriented edges are seen
(area B). With the paper's full-circle laser σθ is small everywhere an edge is seen, so the
default leaves it out; ``theta_weight`` adds it (a lever arm, in/rad) when wanted.

Cells whose robot disk (radius r, default the map's ``robot_radius``) is not free are NaN.

The waypoint rule (:mod:`planning.waypoints`) reads another component, the smallest
semi-axis a_min (the set reading of section 3's Δε > W), and σθ (the heading uncertainty at
the start of a leg).

Computation, in tiles: the grid is cut into squares of :data:`TILE_SIDE` inches of whole cells;
each tile's free configurations go to the batched prediction, whose compiled kernels (ray
casting, line bounds) run on the numba threads, one cast per (x, y, beam phase): with the
paper's full-circle, 1°-spaced laser and a heading step that is a multiple of 1°, all headings
of a cell share one cast, and the result is exactly the one of each pose on its own (the
estimator's θ-invariance, tested). A tile is predicted with the map segments that can matter
for its poses only (those its beams hit, and those near enough to a return to take part in the
estimator's gate): in a building a tile sees few of the map's segments, so the work per
configuration does not grow with the map, and the subset gives the whole map's numbers
exactly (:class:`_SegmentCull`). The prediction runs in calls whose arrays are bounded, so the
memory is the result arrays plus a bounded work set; a grid whose result arrays alone exceed
:data:`FIELD_ARRAY_LIMIT` is refused before anything is allocated. Tiles can be computed on an
executor (``concurrent.futures``, a Dask client). A tqdm bar shows progress; each tile is cached
on disk on its own (:mod:`planning.cache`), keyed by the map's geometry, the sensor, the prior,
the grid, the radius and the estimator's configuration, and the tile's cells.

The planner that uses the field is :mod:`planning.suf`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import queue
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm.auto import tqdm

import setfusion
from setfusion._typing import ArrayLike, BoolArray, FloatArray, IntArray
from setfusion.errors import ConfigError, ValidationError
from setfusion.estimator.cestimator import CEstimatorConfig
from setfusion.validation import check_positive

from .cache import FieldCache, cache_key
from .graph import CollisionChecker, GridField2D, WorldCollisionChecker

if TYPE_CHECKING:
    from setfusion.estimator.prediction import PriorModel
    from setfusion.world.laser import LaserSensor
    from setfusion.world.maps import WorldMap

FIELD_CACHE_VERSION: str = "suf-field-2"
"""Part of every cache key: bump it when the field's computation changes."""

TILE_SIDE: float = 48.0
"""Side (in) of a field tile: a square of whole cells (at least one cell a side). Small enough
that a tile's poses see few of a building's segments, large enough that the per-tile work
(the cull, one cache file) is small beside the prediction's."""

FIELD_ARRAY_LIMIT: int = 8 * 1024**3
"""Largest result arrays (bytes) a field may have: 45 bytes per configuration (values, area,
a_max, a_min, σθ as float64, n_constraints as int32, status as int8), 190 M configurations."""

_BYTES_PER_CONFIG = 5 * 8 + 4 + 1
_WORK_BYTES = 192 * 2**20  # bound on one prediction call's arrays
_BYTES_PER_ROW_SEGMENT = 256  # its (rows, K) arrays per row and segment, with slack
_BYTES_PER_ROW_BEAM = 32  # its (rows, B) scans per row and beam
_CULL_MIN_SEGMENTS = 128  # maps with fewer segments are predicted whole in every tile
_CULL_RTOL = 1e-6  # relative slack of the cull's distances (only ever keeps more segments)
_CULL_REACH_GUESS = 1.5  # first ϱ / R₀ of a tile's cull (any value gives the same field)
_IN_FLIGHT = 32  # tiles in flight on an executor that reports no thread count (_slots)

MEASURES: tuple[str, ...] = ("max_semi_axis", "area", "equivalent_radius")
"""Base measures: a_max (in), area (in²), √(area/π) (in)."""


# --------------------------------------------------------------------------- grid
@dataclass(frozen=True)
class GridSpec:
    """Resolution and extent of the field's grid.

    Attributes
    ----------
    dx, dy : float
        Cell size (in).
    dtheta_deg : float
        Heading step (degrees); must divide 360.
    bounds : tuple (xmin, xmax, ymin, ymax), optional
        Extent (in); default the map boundary's bounding box.

    Notes
    -----
    Cells are centred: ``xs = xmin + (i + ½)·dx`` for ``i < ⌊(xmax − xmin)/dx⌋`` (a remainder is
    split evenly on both sides); ``thetas = k·dθ``, k < 360/dθ. At 1 in × 1 in × 5° the paper's
    180 × 120 in map gives 180 × 120 × 72 = 1 555 200 configurations.
    """

    dx: float = 1.0
    dy: float = 1.0
    dtheta_deg: float = 5.0
    bounds: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        check_positive(self.dx, "dx")
        check_positive(self.dy, "dy")
        check_positive(self.dtheta_deg, "dtheta_deg")
        n = round(360.0 / self.dtheta_deg)
        if n < 1 or abs(n * self.dtheta_deg - 360.0) > 1e-9:
            raise ValidationError(
                f"dtheta_deg: expected a step that divides 360, found {self.dtheta_deg}")
        if self.bounds is not None:
            b = tuple(float(v) for v in self.bounds)
            if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[1] <= b[0] or b[3] <= b[2]:
                raise ValidationError(
                    f"bounds: expected (xmin, xmax, ymin, ymax) with xmin < xmax, ymin < ymax, "
                    f"found {self.bounds}")
            object.__setattr__(self, "bounds", b)

    def extent(self, world: WorldMap) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)``: :attr:`bounds` or the map's bounding box."""
        if self.bounds is not None:
            return self.bounds
        x0, y0, x1, y1 = world.boundary.bounds
        return (float(x0), float(x1), float(y0), float(y1))

    def axes(self, world: WorldMap) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Cell-centre axes ``xs (nx,)``, ``ys (ny,)`` and headings ``thetas (nθ,)``."""
        x0, x1, y0, y1 = self.extent(world)
        nt = round(360.0 / self.dtheta_deg)
        thetas = np.arange(nt, dtype=np.float64) * math.radians(self.dtheta_deg)  # θ_k = k·dθ
        return (_centres(x0, x1, self.dx, "dx"), _centres(y0, y1, self.dy, "dy"), thetas)

    def shape(self, world: WorldMap) -> tuple[int, int, int]:
        """``(nx, ny, nθ)``."""
        xs, ys, ts = self.axes(world)
        return (xs.shape[0], ys.shape[0], ts.shape[0])


def _centres(lo: float, hi: float, step: float, name: str) -> FloatArray:
    n = int(math.floor((hi - lo) / step + 1e-9))
    if n < 2:
        raise ValidationError(f"{name}: expected at least 2 cells in [{lo}, {hi}], found {n} "
                              f"with {name} = {step}")
    offset = 0.5 * ((hi - lo) - n * step)
    return np.asarray(lo + offset + (np.arange(n) + 0.5) * step, dtype=np.float64)


# --------------------------------------------------------------------------- measure
@dataclass(frozen=True)
class FieldMeasure:
    """The scalar field value ``f = base + theta_weight · σθ``.

    Attributes
    ----------
    base : str
        ``"max_semi_axis"`` (default: a_max, in), ``"area"`` (in²) or ``"equivalent_radius"``
        (√(area/π), in).
    theta_weight : float
        w_θ ≥ 0 (in/rad for the inch-valued bases).
    """

    base: str = "max_semi_axis"
    theta_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.base not in MEASURES:
            raise ValidationError(f"base: expected one of {MEASURES}, found {self.base!r}")
        check_positive(self.theta_weight, "theta_weight", strict=False)

    @property
    def name(self) -> str:
        """E.g. ``"max_semi_axis"`` or ``"max_semi_axis + 2*theta_halfwidth"``."""
        if self.theta_weight == 0.0:
            return self.base
        return f"{self.base} + {self.theta_weight:g}*theta_halfwidth"

    def combine(self, area: FloatArray, max_semi_axis: FloatArray,
                theta_halfwidth: FloatArray) -> FloatArray:
        """``f`` from the components."""
        if self.base == "max_semi_axis":
            b = max_semi_axis
        elif self.base == "area":
            b = area
        else:
            b = np.sqrt(area / math.pi)  # radius of the disk of equal area
        return b + self.theta_weight * theta_halfwidth


def measure_unit(name: str) -> str:
    """The unit of a field measure's values, from its name (:attr:`FieldMeasure.name`).

    ``"in²"`` for an ``area`` base, ``"in"`` for the inch-valued bases; a heading term
    (``theta_weight`` > 0) is in/rad × rad, so it keeps the base's unit only for those.
    """
    base = name.split(" + ", 1)[0].strip()
    if base == "area":
        return "in²" if base == name.strip() else "in² + in·rad"
    return "in"


# --------------------------------------------------------------------------- result
@dataclass(frozen=True)
class SufField:
    """The SUF over the grid.

    Attributes
    ----------
    values : ndarray, shape (nx, ny, nθ)
        f at each configuration; NaN where the robot disk is not free.
    xs, ys, thetas : ndarray
        Grid axes (in, in, rad).
    free : ndarray of bool, shape (nx, ny)
        Cells whose robot disk is free.
    clearance : ndarray, shape (nx, ny)
        Clearance of each cell centre (in).
    measure : str
        The measure's name (:attr:`FieldMeasure.name`).
    area, max_semi_axis, min_semi_axis, theta_halfwidth : ndarray, shape (nx, ny, nθ)
        Components of the predicted fused set: the location ellipse's area (in²) and
        semi-axes (in), the orientation half-width (rad); NaN where not free.
    n_constraints : ndarray of int32, shape (nx, ny, nθ)
        Number of predicted constraints (−1 where not free).
    status : ndarray of int8, shape (nx, ny, nθ)
        The location fusion's status code (0 reduced, 1 unchanged, 2 tangent, 3 empty;
        −1 where not free).
    robot_radius : float
        Radius used for the free mask.
    timings : mapping of str to float
        Seconds: ``free_mask``, ``predict``, ``total`` (and ``load`` when cached).
    cache_key : str
        SHA-256 key of the inputs (map geometry, sensor, prior, grid, radius, measure, and a
        fingerprint of the prediction code, :func:`code_fingerprint`).
    from_cache : bool
        Whether the arrays were loaded from the cache.
    tiles : FieldTiles, optional
        How many tiles the field had, how many came from the cache, the segments they used.
    """

    values: FloatArray
    xs: FloatArray
    ys: FloatArray
    thetas: FloatArray
    free: BoolArray
    clearance: FloatArray
    measure: str
    area: FloatArray
    max_semi_axis: FloatArray
    min_semi_axis: FloatArray
    theta_halfwidth: FloatArray
    n_constraints: np.ndarray
    status: np.ndarray
    robot_radius: float
    timings: Mapping[str, float]
    cache_key: str
    from_cache: bool
    tiles: FieldTiles | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        """Return ``(nx, ny, nθ)``."""
        nx, ny, nt = self.values.shape
        return (int(nx), int(ny), int(nt))

    @property
    def n_configurations(self) -> int:
        """Number of grid configurations (free or not)."""
        return int(self.values.size)

    def min_over_theta(self) -> FloatArray:
        """Return ``min_θ f(x, y, θ)``, shape (nx, ny), NaN where not free.

        θ is free: the synchro-drive robot turns in place.
        """
        out = np.full(self.free.shape, np.nan)
        out[self.free] = np.min(self.values[self.free], axis=-1)
        return out

    def argmin_theta(self) -> IntArray:
        """Index of the minimizing heading per cell (0 where not free)."""
        out = np.zeros(self.free.shape, dtype=np.int64)
        out[self.free] = np.argmin(self.values[self.free], axis=-1)
        return out

    def component_at_min(self, name: str) -> FloatArray:
        """Return a component at the minimizing heading, shape (nx, ny), NaN where not free.

        ``name``: ``"area"``, ``"max_semi_axis"``, ``"min_semi_axis"`` or ``"theta_halfwidth"``.
        """
        comp = {"area": self.area, "max_semi_axis": self.max_semi_axis,
                "min_semi_axis": self.min_semi_axis, "theta_halfwidth": self.theta_halfwidth}
        if name not in comp:
            raise ValidationError(f"name: expected one of {sorted(comp)}, found {name!r}")
        k = self.argmin_theta()
        out = np.take_along_axis(comp[name], k[..., None], axis=-1)[..., 0]
        return np.where(self.free, out, np.nan)

    def field2d(self) -> GridField2D:
        """Return the min-over-θ field as a :class:`~planning.graph.GridField2D`.

        Used by the search, the refinement and the waypoints.
        """
        return GridField2D.from_array(self.xs, self.ys, self.min_over_theta())

    def component2d(self, name: str) -> GridField2D:
        """:meth:`component_at_min` as a :class:`~planning.graph.GridField2D`."""
        return GridField2D.from_array(self.xs, self.ys, self.component_at_min(name))

    def index_of(self, pose: ArrayLike) -> tuple[int, int, int]:
        """Grid index (i, j, k) of the configuration nearest to ``pose`` (x, y, θ)."""
        p = np.asarray(pose, dtype=np.float64).ravel()
        if p.shape != (3,) or not np.isfinite(p).all():
            raise ValidationError(f"pose: expected a finite (x, y, θ), found {p}")
        i = int(np.clip(np.rint((p[0] - self.xs[0]) / (self.xs[1] - self.xs[0])), 0,
                        self.xs.shape[0] - 1))
        j = int(np.clip(np.rint((p[1] - self.ys[0]) / (self.ys[1] - self.ys[0])), 0,
                        self.ys.shape[0] - 1))
        dth = self.thetas[1] - self.thetas[0] if self.thetas.shape[0] > 1 else 2 * math.pi
        k = int(np.rint((p[2] % (2 * math.pi)) / dth)) % self.thetas.shape[0]
        return i, j, k



# --------------------------------------------------------------------------- computation
DEFAULT_PRIOR_RADIUS: float = 3.0
"""R₀ (in) of the field's nominal prior disk: the size of the maintained consensus when the
robot arrives at a waypoint (an estimate of ~1 in grown by a leg's odometric drift, ~2 in)."""

DEFAULT_PRIOR_THETA_HALFWIDTH: float = math.radians(1.0)
"""Half-width (rad) of the field's nominal prior heading arc (1°)."""


def default_prior() -> PriorModel:
    """Return the field's nominal prior: a disk of R₀ = 3 in and a ±1° heading arc.

    Notes
    -----
    The prediction gates out a scan point that lies within ``R + ρ·2 sin(w/2) + d`` of another
    map segment (the estimator's matching gate), so the prior must be of the size the
    estimator actually holds: with R ≳ 6 in or w ≳ 5° almost every point of the paper map is
    gated out and the field is the prior everywhere. Where the scan constrains only one
    direction (area A: y) the fused set's largest semi-axis is that of the prior cut by a
    thin strip (≈ 1.4 R₀).
    """
    from setfusion.estimator.prediction import PriorModel

    return PriorModel(location_radius=DEFAULT_PRIOR_RADIUS,
                      theta_halfwidth=DEFAULT_PRIOR_THETA_HALFWIDTH)


PREDICTION_MODULES: tuple[str, ...] = (
    # the prediction itself and every ``setfusion`` module it imports, transitively (package
    # ``__init__`` files included, since importing a submodule runs them); kept complete by
    # ``tests/test_suf.py::test_prediction_modules_cover_the_import_closure``
    "setfusion",
    "setfusion._numba",
    "setfusion._typing",
    "setfusion.caches",
    "setfusion.errors",
    "setfusion.sets",
    "setfusion.tolerances",
    "setfusion.validation",
    "setfusion.estimator",
    "setfusion.estimator.cestimator",
    "setfusion.estimator.config",
    "setfusion.estimator.constraints",
    "setfusion.estimator.core",
    "setfusion.estimator.ekf",
    "setfusion.estimator.lines",
    "setfusion.estimator.records",
    "setfusion.estimator.maintenance",
    "setfusion.estimator.matching",
    "setfusion.estimator.prediction",
    "setfusion.estimator.state",
    "setfusion.estimator.subsets",
    "setfusion.fusion",
    "setfusion.fusion.api",
    "setfusion.fusion.batch",
    "setfusion.fusion.closed_form",
    "setfusion.fusion.conic",
    "setfusion.fusion.deller",
    "setfusion.fusion.eft",
    "setfusion.fusion.exact",
    "setfusion.fusion.joint",
    "setfusion.fusion.merge",
    "setfusion.fusion.minkowski",
    "setfusion.fusion.mvee",
    "setfusion.fusion.orientation",
    "setfusion.fusion.pencil",
    "setfusion.fusion.result",
    "setfusion.fusion.rigorous",
    "setfusion.fusion.sdp",
    "setfusion.world",
    "setfusion.world.collision",
    "setfusion.world.laser",
    "setfusion.world.linemap",
    "setfusion.world.loader",
    "setfusion.world.maps",
    "setfusion.world.odometry",
    "setfusion.world.raycast",
    "setfusion.world.rosmap",
    "setfusion.yamlio",
    # the field's own computation
    "planning.field",
)
"""Modules whose source is fingerprinted into the cache key: a change to the prediction path
(or to this module) gives new keys, so a cached field is never stale."""


def code_fingerprint(modules: tuple[str, ...] = PREDICTION_MODULES) -> str:
    """Return the SHA-256 of the source files of ``modules`` (those that can be found)."""
    import hashlib
    import importlib.util

    h = hashlib.sha256()
    for name in modules:
        spec = importlib.util.find_spec(name)
        h.update(name.encode())
        if spec is not None and spec.origin and os.path.isfile(spec.origin):
            with open(spec.origin, "rb") as fh:
                h.update(fh.read())
    return h.hexdigest()


def world_geometry_key(world: WorldMap) -> dict[str, Any]:
    """Return the parts of a map the field depends on (its geometry, not its name)."""
    seg = world.segments
    return {"boundary": world.boundary, "obstacles": tuple(world.obstacles),
            "boundary_visible": bool(world.boundary_visible),
            "segments_p0": np.asarray(seg.p0), "segments_p1": np.asarray(seg.p1)}


# --------------------------------------------------------------------------- tiles
@dataclass(frozen=True)
class FieldTiles:
    """How a field was computed: its tiles, and the segments each computed tile used.

    Attributes
    ----------
    count : int
        Tiles holding at least one free cell (:data:`TILE_SIDE`; the others are not computed).
    from_cache : int
        Of those, tiles read from the cache.
    max_segments, mean_segments : float
        Largest and mean number of map segments a computed tile's prediction used (NaN when
        every tile came from the cache); the map has ``len(world.segments)``.
    """

    count: int
    from_cache: int
    max_segments: float
    mean_segments: float


@dataclass(frozen=True)
class _TileTask:
    """One tile's inputs: everything :func:`_compute_tile` reads (picklable, for executors)."""

    world: WorldMap
    sensor: LaserSensor
    prior: PriorModel
    estimator: CEstimatorConfig
    xs: FloatArray  # the tile's cell centres (nxt,), (nyt,) and every heading (nθ,)
    ys: FloatArray
    thetas: FloatArray
    free: BoolArray  # (nxt, nyt)


@dataclass(frozen=True)
class _TileResult:
    """One tile's components, shape (nxt, nyt, nθ) (NaN / −1 where not free)."""

    arrays: Mapping[str, np.ndarray]
    n_segments: int


_TILE_ARRAYS: tuple[tuple[str, Any, float], ...] = (
    ("area", np.float64, np.nan), ("max_semi_axis", np.float64, np.nan),
    ("min_semi_axis", np.float64, np.nan), ("theta_halfwidth", np.float64, np.nan),
    ("n_constraints", np.int32, -1), ("status", np.int8, -1))


def _full_circle(sensor: LaserSensor) -> bool:
    return bool(sensor.fov >= 2.0 * math.pi)


def _phase_classes(sensor: LaserSensor, thetas: FloatArray) -> IntArray:
    """First heading index of each beam-phase class ``θ mod δ`` (full circle), else all.

    With a full-circle laser the prediction depends on θ only through its beam phase (the
    estimator's θ-invariance, :mod:`setfusion.estimator.prediction`), so these headings stand
    for all of a cell's headings.
    """
    if not _full_circle(sensor):
        return np.arange(thetas.shape[0], dtype=np.int64)
    step = sensor.beam_step
    ph = np.mod(thetas, step) / step
    ph = np.where(ph > 1.0 - 1e-9, 0.0, ph)
    _, first = np.unique(np.round(ph, 9), return_index=True)
    return np.sort(first).astype(np.int64)


def _mount_offset(sensor: LaserSensor) -> float:
    """``|m|``: the distance of the laser from the robot's rotation axis (in)."""
    return math.hypot(sensor.mount[0], sensor.mount[1])


def _cells_per_call(n_segments: int, rows_per_cell: int, n_beams: int) -> int:
    """Whole cells per prediction call (at least one) whose arrays fit :data:`_WORK_BYTES`.

    A call's (rows, K) and (rows, B) arrays, with ``rows_per_cell`` rows per cell.
    """
    per_row = max(1, n_segments) * _BYTES_PER_ROW_SEGMENT + n_beams * _BYTES_PER_ROW_BEAM
    return max(1, _WORK_BYTES // (per_row * max(1, rows_per_cell)))


class _SegmentCull:
    """The map segments that can matter for the poses of one tile ``T`` (a box of cells).

    What the prediction at a pose X (in T) reads of the segments, and so what may be left out
    (``docs/theory.md``, "The gate"; :mod:`setfusion.world.raycast`):

    * the ray cast: the first hit of each beam, cast from the laser's placement ``p ⊕ m``,
      which lies within ``|m|`` of T (``m`` the mount). A segment farther than ``R + |m|``
      (R the laser's range) from T, or whose front (free) side misses ``T ⊕ B(|m|)``, is
      never hit (the caster's own culls); among the others, a segment that no beam of the
      tile's poses hits (computed: :meth:`hits`) can be removed without changing any beam's
      first hit. Call the hit segments V.
    * the gate of pass k: a point assigned at ``Wᵢ = ĉ + R(θ̂)qᵢ`` (``qᵢ = m + ρᵢu``,
      ``|qᵢ| ≤ ρᵢ + |m|``) is compared with the segments that the consensus E of pass k − 1
      (X̃ for pass 1) faces and that meet ``E(Wᵢ) ⊕ B(rᵢ)``,
      ``rᵢ = dᵢ + (ρᵢ + |m|)·2 sin(w/2)``. If E lies in the disk of radius ϱ around X
      (ϱ ≥ |ĉ − X| + a_max(E); ϱ = R₀ for X̃), the true point Hᵢ = X + R(θ)qᵢ is within
      ``ϱ + (ρᵢ + |m|)·2 sin(w/2)`` of Wᵢ (the fused arc lies in the prior arc θ ± w), so
      only segments facing ``T ⊕ B(ϱ + |m|)`` (the laser's placements) within
      ``ϱ + dᵢ + 2(ρᵢ + |m|)·2 sin(w/2)`` of a return count: of the part of a hit segment
      between its extreme returns, with the longest range on it (:meth:`hits`, :meth:`keep`).
    * lines, strips and fusion read only segments with accepted points (in V), in segment
      order, which an increasing subset keeps; the workspace prior is the boundary's.

    ϱ of pass k > 1 is not known in advance (the fused set is an outer ellipse and may reach
    past the prior disk), so :func:`_compute_tile` checks it after the fact. It predicts with
    the subset for a guessed ϱ ≥ R₀; the prediction reports, per pose, the largest
    ``|ĉ − X| + a_max`` of a consensus that gated a pass
    (:attr:`~setfusion.estimator.prediction.PredictedUncertainty.gate_reach`). A pose whose
    reported radius is at most ϱ read only segments of the subset; the poses that report more
    are predicted again with the subset for the largest radius they report. By induction on
    the passes, at a pose: pass 1 (gated by X̃, R₀ ≤ ϱ) is exact with any such subset, so is
    its consensus and the radius reported for it, hence so is pass 2 once ϱ covers that
    consensus, and so on. The radius only grows and the subsets are finite, so every pose ends
    with the untiled prediction, exactly, with no assumption on the sets' sizes.
    """

    def __init__(self, task: _TileTask) -> None:
        import shapely

        seg = task.world.segments
        self.world = task.world
        self.lines = shapely.linestrings(np.stack([seg.p0, seg.p1], axis=1))
        self.tree = shapely.STRtree(self.lines)
        x0, x1 = float(task.xs[0]), float(task.xs[-1])
        y0, y1 = float(task.ys[0]), float(task.ys[-1])
        corners = np.array([[x0, y0], [x0, y1], [x1, y0], [x1, y1]])
        # T itself: a box, or a segment or a point for a tile one cell wide
        self.box = shapely.envelope(shapely.multipoints(corners))
        # max over T of n_kᵀt − r_k (> 0: part of T is on segment k's front side)
        self.front = (corners @ seg.normal.T).max(axis=0) - seg.distance
        self.scale = 1.0 + float(np.abs(corners).max())

    def facing(self, radius: float) -> BoolArray:
        """Segments whose front side meets ``T ⊕ B(radius)`` (with rounding slack)."""
        return np.asarray(self.front + radius > -_CULL_RTOL * self.scale)

    def in_range(self, distance: float) -> IntArray:
        """Sorted segments within ``distance`` of T (with rounding slack)."""
        d = distance * (1.0 + _CULL_RTOL) + _CULL_RTOL * self.scale
        return np.sort(self.tree.query(self.box, predicate="dwithin", distance=d))

    def hits(self, sensor: LaserSensor, poses: FloatArray) -> tuple[IntArray, Any, FloatArray]:
        """V, the segments some beam of ``poses`` hits first (sorted), their hit parts and ranges.

        The beams are cast from the laser's placements ``p ⊕ mount``, as the prediction's
        (once per shared world ray, :meth:`~setfusion.world.laser.LaserSensor.shared_rays`: a
        lattice ray that no pose casts only adds hits, so V, the parts and the ranges can only
        grow). Per segment of V: the part of it between its extreme hit points (shapely line
        strings; every return of the tile lies on one) and the longest range of a return on it.
        """
        import shapely

        from setfusion.world.raycast import cast_scan

        seg = self.world.segments
        m = _mount_offset(sensor)  # the laser lies within |m| of the robot's centre
        cand = self.in_range(sensor.max_range + m)
        cand = cand[self.facing(m)[cand]]
        if cand.shape[0] == 0 or poses.shape[0] == 0:
            return cand[:0], self.lines[:0], np.zeros(0)
        beta = sensor.beam_angles
        share = sensor.shared_rays(poses)
        if share is not None:  # a cell's headings cast the same world rays: its lattice's
            poses, beta = share.poses, sensor.lattice_angles(share.n)
        poses = sensor.laser_poses(poses)  # the scans are cast from p ⊕ mount
        sub = self.world.with_visible_segments(cand)
        e = seg.edge_vectors[cand]
        ee = np.einsum("ij,ij->i", e, e)
        t_lo = np.full(cand.shape[0], np.inf)
        t_hi = np.full(cand.shape[0], -np.inf)
        rho_max = np.zeros(cand.shape[0])
        step = max(1, _WORK_BYTES // (beta.shape[0] * 4 * _BYTES_PER_ROW_BEAM))
        for a in range(0, poses.shape[0], step):
            q = poses[a:a + step]
            rng, segs = cast_scan(sub, q, beta, sensor.max_range)
            # along a run of consecutive beams on one segment the hit point moves monotonically
            # and its range is convex: the extremes are at the runs' ends
            ok = segs >= 0
            change = np.ones(segs.shape, dtype=bool)
            change[:, 1:] = segs[:, 1:] != segs[:, :-1]
            ends = np.ones(segs.shape, dtype=bool)
            ends[:, :-1] = change[:, 1:]
            ok &= change | ends
            k = segs[ok]
            ang = (q[:, 2:3] + beta[None, :])[ok]
            rho = rng[ok]
            hx = np.broadcast_to(q[:, :1], ok.shape)[ok] + rho * np.cos(ang)  # Hᵢ = X + ρᵢu
            hy = np.broadcast_to(q[:, 1:2], ok.shape)[ok] + rho * np.sin(ang)
            p0 = seg.p0[cand[k]]
            t = ((hx - p0[:, 0]) * e[k, 0] + (hy - p0[:, 1]) * e[k, 1]) / ee[k]  # along p0 → p1
            t = np.clip(t, 0.0, 1.0)
            np.minimum.at(t_lo, k, t)
            np.maximum.at(t_hi, k, t)
            np.maximum.at(rho_max, k, rho)
        seen = t_hi >= t_lo
        p0, e = seg.p0[cand[seen]], e[seen]
        parts = shapely.linestrings(np.stack([p0 + t_lo[seen, None] * e,
                                              p0 + t_hi[seen, None] * e], axis=1))
        return cand[seen], parts, rho_max[seen]

    def keep(self, hit: IntArray, parts: Any, radius: float, reach: FloatArray) -> IntArray:
        """V and the segments facing ``T ⊕ B(radius)`` within ``reach`` (per part) of V's parts."""
        if hit.shape[0] == 0:
            return hit
        d = reach * (1.0 + _CULL_RTOL) + _CULL_RTOL * self.scale
        near = np.unique(self.tree.query(parts, predicate="dwithin", distance=d)[1])
        near = near[self.facing(radius)[near]]
        return np.union1d(hit, near).astype(np.int64)


def _compute_tile(task: _TileTask) -> _TileResult:
    """Predict the free configurations of one tile with the segments that matter there.

    Maps with few segments (≤ :data:`_CULL_MIN_SEGMENTS`) are predicted whole: the cull would
    cost more than it saves. Otherwise with the subset of :class:`_SegmentCull` for a radius ϱ,
    first :data:`_CULL_REACH_GUESS` × R₀. The prediction reports the radius each pose's gates
    needed (:attr:`~setfusion.estimator.prediction.PredictedUncertainty.gate_reach`); a pose
    within ϱ is exact (its gates read only segments of the subset), and the poses beyond it
    are predicted again with the subset for the largest radius they reported, until none is
    left (the class docstring's induction). Poses are independent rows of the prediction, so
    predicting some of them again changes no other.
    """
    from setfusion.estimator.lines import point_error_bound

    sensor, prior = task.sensor, task.prior
    nt = task.thetas.shape[0]
    fi, fj = np.nonzero(task.free)
    cells = np.column_stack([task.xs[fi], task.ys[fj]])
    poses = np.column_stack([np.repeat(cells, nt, axis=0),
                             np.tile(task.thetas, cells.shape[0])])  # (x, y, θ), cell-major
    shape = (task.xs.shape[0], task.ys.shape[0], nt)
    out = {name: np.full(shape, fill, dtype=dt) for name, dt, fill in _TILE_ARRAYS}
    todo = np.arange(poses.shape[0], dtype=np.int64)
    world = task.world
    if len(world.segments) <= _CULL_MIN_SEGMENTS or not cells.shape[0]:
        _predict_poses(task, world, poses, todo, out)
        return _TileResult(arrays=out, n_segments=len(world.segments))
    cull = _SegmentCull(task)
    chord = 2.0 * math.sin(0.5 * min(prior.theta_halfwidth, math.pi))  # 2 sin(w/2)
    m = _mount_offset(sensor)
    hit, parts, rho = cull.hits(sensor, poses)
    # rᵢ = dᵢ + (ρᵢ + |m|)·2 sin(w/2) and the placement's rotation (ρᵢ + |m|)·2 sin(w/2)
    slack = (point_error_bound(rho, sensor.range_bound, sensor.bearing_bound)
             + 2.0 * (rho + m) * chord)
    radius = _CULL_REACH_GUESS * prior.location_radius  # ϱ, checked per pose below
    n_seg = 0
    while todo.shape[0]:
        keep = cull.keep(hit, parts, radius + m, radius + slack)  # the laser within ϱ + |m|
        n_seg = max(n_seg, int(keep.shape[0]))
        reach = _predict_poses(task, world.with_visible_segments(keep), poses, todo, out)
        beyond = reach > radius  # these poses' gates may have read segments outside the subset
        todo = todo[beyond]
        if todo.shape[0]:
            radius = float(np.max(reach[beyond])) * (1.0 + _CULL_RTOL)
    return _TileResult(arrays=out, n_segments=n_seg)


def _predict_poses(task: _TileTask, world: WorldMap, poses: FloatArray, index: IntArray,
                   out: dict[str, np.ndarray]) -> FloatArray:
    """Predict ``poses[index]`` (cell-major indices) on ``world`` into ``out``; their ϱ.

    In calls of whole cells' worth of rows (:func:`_cells_per_call`).
    """
    from setfusion.estimator.prediction import predict_uncertainty

    nt = task.thetas.shape[0]
    fi, fj = np.nonzero(task.free)
    rows = nt * _cells_per_call(len(world.segments),
                                _phase_classes(task.sensor, task.thetas).shape[0],
                                task.sensor.n_beams)
    reach = np.empty(index.shape[0])
    for a in range(0, index.shape[0], rows):
        idx = index[a:a + rows]
        pu = predict_uncertainty(world, task.sensor, poses[idx], task.prior,
                                 config=task.estimator)
        reach[a:a + rows] = pu.gate_reach
        cell, kk = np.divmod(idx, nt)
        for name, dt, _ in _TILE_ARRAYS:
            out[name][fi[cell], fj[cell], kk] = np.asarray(getattr(pu, name)).astype(dt)
    return reach


def _tile_slices(nx: int, ny: int, grid: GridSpec) -> list[tuple[int, int, int, int]]:
    """``(i0, i1, j0, j1)`` of the tiles: squares of :data:`TILE_SIDE` (at least one cell)."""
    sx = max(1, int(TILE_SIDE // grid.dx))
    sy = max(1, int(TILE_SIDE // grid.dy))
    return [(i, min(i + sx, nx), j, min(j + sy, ny))
            for i in range(0, nx, sx) for j in range(0, ny, sy)]


def _run_tiles(tasks: list[Any], executor: Any, done: Any) -> None:
    """Compute ``tasks`` (pairs ``(tag, _TileTask)``) and call ``done(tag, result)`` for each.

    ``executor`` is anything with ``submit(fn, arg)`` returning an object with ``result()``
    (a ``concurrent.futures`` executor, a ``dask.distributed.Client``). ``None``: in this
    process, one tile per numba thread at a time (:func:`_tile_threads`; the tiles' kernels then
    run serially).

    At most :func:`_slots` tiles are in flight, which bounds the memory that finished but
    uncollected tiles hold. When the futures report their completion (``add_done_callback``:
    ``concurrent.futures`` and Dask both do), the next tile is submitted as soon as any one
    finishes, so a worker that is done never waits behind a slow tile of another. A tile's cost
    varies tenfold with the walls it sees. Other futures are collected in submission order.
    """
    pool = None
    if executor is None:
        pool = _tile_threads(len(tasks))
        if pool is None:
            for tag, task in tasks:
                done(tag, _compute_tile(task))
            return
        executor = pool
    slots = _slots(executor)
    finished: queue.SimpleQueue[int] = queue.SimpleQueue()  # filled by the futures' callbacks
    running: dict[int, tuple[Any, Any]] = {}  # submission number -> (tag, future)
    pending = iter(enumerate(tasks))
    by_completion = True

    def submit() -> bool:
        nonlocal by_completion
        for k, (tag, task) in pending:
            fut = executor.submit(_compute_tile, task)
            running[k] = (tag, fut)
            hook = getattr(fut, "add_done_callback", None)
            if callable(hook):
                hook(lambda _f, k=k: finished.put(k))
            else:
                by_completion = False
            return True
        return False

    try:
        for _ in range(slots):  # fill the slots
            if not submit():
                break
        while running:
            k = finished.get() if by_completion else min(running)
            tag, fut = running.pop(k)
            done(tag, fut.result())
            submit()
    finally:  # a failed (or interrupted) tile: the ones still in flight are not wanted
        for _, fut in running.values():
            fut.cancel()
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)


def _slots(executor: Any) -> int:
    """Tiles in flight on ``executor``: its compute threads plus one, else :data:`_IN_FLIGHT`.

    A Dask client reports its workers' threads (``nthreads()``), a thread or process pool its
    ``_max_workers``; the one extra tile keeps every thread busy while a result travels back.
    """
    nthreads = getattr(executor, "nthreads", None)
    if callable(nthreads):
        try:
            total = sum(int(n) for n in dict(nthreads()).values())
        except (TypeError, ValueError):  # not a Dask client's report
            total = 0
        if total > 0:
            return total + 1
    workers = getattr(executor, "_max_workers", None)
    if isinstance(workers, int) and workers > 0:
        return workers + 1
    return _IN_FLIGHT


def _serial_kernels() -> None:
    import numba

    numba.set_num_threads(1)  # this thread's kernels run serially (numba's count is per thread)


def _tile_threads(n_tiles: int) -> Any:
    """A pool of one Python thread per numba thread for ``n_tiles`` tiles, or None (one thread).

    Tiles are independent, so running several at once parallelizes all of a tile's work (the
    segment cull, the casts, the passes and the array work around them), where the prediction's
    own threads parallelize its kernels only; the compiled kernels release the GIL. Each pool
    thread runs its kernels serially, so the threads are not oversubscribed.
    """
    from concurrent.futures import ThreadPoolExecutor

    import numba

    threads = min(numba.get_num_threads(), n_tiles)
    if threads <= 1:
        return None
    return ThreadPoolExecutor(max_workers=threads, initializer=_serial_kernels,
                              thread_name_prefix="setfusion-tile")


def compute_suf_field(
    world: WorldMap,
    sensor: LaserSensor,
    grid: GridSpec | None = None,
    prior: PriorModel | None = None,
    *,
    robot_radius: float | None = None,
    measure: FieldMeasure | None = None,
    cache: FieldCache | None = None,
    use_cache: bool = True,
    progress: bool = True,
    checker: CollisionChecker | None = None,
    estimator: CEstimatorConfig | None = None,
    executor: Any = None,
) -> SufField:
    """Compute (or load) the SUF over a grid of configurations, tile by tile.

    Parameters
    ----------
    world : WorldMap
        The map.
    sensor : LaserSensor
        The laser model (its declared bounds drive the predicted constraints).
    grid : GridSpec, optional
        Resolution and extent (default 1 in × 1 in × 5°).
    prior : PriorModel, optional
        Nominal prior set fused with the predicted constraints (default :func:`default_prior`).
    robot_radius : float, optional
        Robot disk radius (default the map's ``robot_radius``, else 9 in, the Nomad-200).
    measure : FieldMeasure, optional
        The scalar measure (default the largest semi-axis).
    cache : FieldCache, optional
        Where results are cached (default :class:`FieldCache` at the default directory).
    use_cache : bool
        Read and write the cache.
    progress : bool
        Show a tqdm progress bar.
    checker : CollisionChecker, optional
        Collision model (default :class:`~planning.graph.WorldCollisionChecker`).
    estimator : CEstimatorConfig, optional
        The configuration of the estimator the field predicts (default: the estimator's
        default); the field at X is what ``CEstimator(world, sensor, estimator).estimate``
        returns for the prior around X and the ideal scan from X.
    executor : object, optional
        Where the tiles are computed: anything with ``submit(fn, *args)`` whose futures have
        ``result()``, e.g. a ``concurrent.futures.ProcessPoolExecutor`` or a
        ``dask.distributed.Client`` (planning never imports dask; the caller chooses the
        cluster). ``None``: in this process, one tile per numba thread at a time.

    Returns
    -------
    SufField

    Raises
    ------
    ValidationError
        Bad arguments.
    ConfigError
        A grid whose result arrays alone would exceed :data:`FIELD_ARRAY_LIMIT` (the message
        names the grid and the bytes needed); raised before anything is allocated.

    Notes
    -----
    Takeda & Latombe [7] (paper sections 1-2): the field over the discretized C-space; the
    prediction is the C-estimator's (section 4) applied to the ideal predicted scan.

    Tiles: squares of :data:`TILE_SIDE` inches of whole cells; each is predicted with the map
    segments that can matter for its poses (:class:`_SegmentCull`; the result equals the
    prediction with the whole map), in calls whose work arrays are bounded, so memory is the
    result arrays plus a bounded work set, and time grows with the free cells. Each tile has
    its own cache entry, keyed by the whole field's inputs (but the measure) and the tile's
    cell range; the field's own entry (:attr:`SufField.cache_key`) holds the free mask and the
    clearance. An interrupted computation resumes from the tiles already stored, and a field
    with another measure reuses them.
    """
    t_start = time.perf_counter()
    grid = GridSpec() if grid is None else grid
    measure = FieldMeasure() if measure is None else measure
    radius = (robot_radius if robot_radius is not None
              else (world.robot_radius if world.robot_radius is not None else 9.0))
    radius = check_positive(radius, "robot_radius")
    xs, ys, thetas = grid.axes(world)
    shape = (xs.shape[0], ys.shape[0], thetas.shape[0])
    n_conf = shape[0] * shape[1] * shape[2]
    need = n_conf * _BYTES_PER_CONFIG
    if need > FIELD_ARRAY_LIMIT:
        raise ConfigError(
            f"grid: a field of {shape[0]} x {shape[1]} x {shape[2]} = {n_conf} configurations "
            f"(dx={grid.dx}, dy={grid.dy}, dtheta_deg={grid.dtheta_deg}) needs {need} bytes "
            f"({need / 2**30:.2f} GiB) for its arrays, more than the field's limit of "
            f"{FIELD_ARRAY_LIMIT / 2**30:.0f} GiB; coarsen the grid (dx, dy or dtheta_deg)")
    prior = default_prior() if prior is None else prior
    if estimator is None:
        estimator = CEstimatorConfig()
    elif not isinstance(estimator, CEstimatorConfig):
        raise ConfigError(f"estimator: expected a CEstimatorConfig, found "
                          f"{type(estimator).__name__}")
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValidationError(f"executor: expected an object with submit() (a concurrent."
                              f"futures executor or a dask.distributed Client), found "
                              f"{type(executor).__name__}")
    base = cache_key(version=FIELD_CACHE_VERSION, toolkit=setfusion.__version__,
                     code=code_fingerprint(),
                     world=world_geometry_key(world), sensor=sensor, prior=prior,
                     xs=xs, ys=ys, thetas=thetas, robot_radius=radius, estimator=estimator)
    key = cache_key(field=base, measure=dataclasses.asdict(measure))
    store = FieldCache() if cache is None else cache

    t0 = time.perf_counter()
    index = (store.load(key, {"free": shape[:2], "clearance": shape[:2]}) if use_cache
             else None)
    if index is not None and index["free"].dtype == np.bool_:
        free, clear = index["free"], index["clearance"].astype(np.float64)
    else:
        index = None
        chk = WorldCollisionChecker(world, radius) if checker is None else checker
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        cells = np.column_stack([X.ravel(), Y.ravel()])
        free = np.asarray(chk.points_free(cells), dtype=bool).reshape(shape[:2])
        clear = np.asarray(chk.clearance(cells), dtype=np.float64).reshape(shape[:2])
        if use_cache:
            store.save(key, {"free": free, "clearance": clear})
    t_free = time.perf_counter() - t0

    values = np.full(shape, np.nan)
    comps = {name: np.full(shape, fill, dtype=dt) for name, dt, fill in _TILE_ARRAYS}
    slices = [s for s in _tile_slices(shape[0], shape[1], grid)
              if free[s[0]:s[1], s[2]:s[3]].any()]
    n_cached = 0
    used: list[int] = []
    t0 = time.perf_counter()
    with tqdm(total=int(free.sum()) * shape[2], disable=not progress, unit="conf",
              desc="SUF field") as bar:

        def fill(s: tuple[int, int, int, int], arrays: Mapping[str, np.ndarray]) -> None:
            i0, i1, j0, j1 = s
            for name in comps:
                comps[name][i0:i1, j0:j1] = arrays[name]
            values[i0:i1, j0:j1] = measure.combine(arrays["area"], arrays["max_semi_axis"],
                                                   arrays["theta_halfwidth"])
            bar.update(int(free[i0:i1, j0:j1].sum()) * shape[2])

        def done(s: tuple[int, int, int, int], res: _TileResult) -> None:
            if use_cache:
                store.save(cache_key(field=base, tile=s), dict(res.arrays))
            used.append(res.n_segments)
            fill(s, res.arrays)

        pending = []
        for s in slices:
            i0, i1, j0, j1 = s
            tshape = (i1 - i0, j1 - j0, shape[2])
            data = (store.load(cache_key(field=base, tile=s),
                               {name: tshape for name in comps}) if use_cache else None)
            if data is not None and all(data[n].dtype == dt for n, dt, _ in _TILE_ARRAYS):
                n_cached += 1
                fill(s, data)
                continue
            pending.append((s, _TileTask(world=world, sensor=sensor, prior=prior,
                                         estimator=estimator, xs=xs[i0:i1], ys=ys[j0:j1],
                                         thetas=thetas, free=free[i0:i1, j0:j1])))
        _run_tiles(pending, executor, done)
    t_pred = time.perf_counter() - t0
    tiles = FieldTiles(count=len(slices), from_cache=n_cached,
                       max_segments=float(max(used)) if used else math.nan,
                       mean_segments=float(np.mean(used)) if used else math.nan)
    cached = index is not None and not pending
    timings = ({"load": t_free + t_pred} if cached
               else {"free_mask": t_free, "predict": t_pred})
    timings["total"] = time.perf_counter() - t_start
    return SufField(values=values, xs=xs, ys=ys, thetas=thetas, free=free, clearance=clear,
                    measure=measure.name, area=comps["area"],
                    max_semi_axis=comps["max_semi_axis"], min_semi_axis=comps["min_semi_axis"],
                    theta_halfwidth=comps["theta_halfwidth"],
                    n_constraints=comps["n_constraints"], status=comps["status"],
                    robot_radius=radius, timings=timings, cache_key=key, from_cache=cached,
                    tiles=tiles)
