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

Computation: the free configurations are sent in chunks of whole cells to the batched
prediction, whose compiled kernels (ray casting, line bounds) run on the numba threads, one
cast per (x, y, beam phase): with the paper's full-circle, 1°-spaced laser and a heading step
that is a multiple of 1°, all headings of a cell share one cast, and the result is exactly the
one of each pose on its own (the estimator's θ-invariance, tested). A tqdm bar shows progress;
results are cached on disk (:mod:`planning.cache`), keyed by the map's geometry, the sensor,
the prior, the grid, the radius and the measure; the memory the arrays need is checked against
a budget before anything is allocated.

The planner that uses the field is :mod:`planning.suf`.
"""

from __future__ import annotations

import dataclasses
import math
import os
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

FIELD_CACHE_VERSION: str = "suf-field-1"
"""Part of every cache key: bump it when the field's computation changes."""

DEFAULT_MEMORY_BUDGET: int = 2 * 1024**3
"""Default memory budget (bytes) of a field computation: 2 GiB."""

# result arrays: values, area, a_max, a_min, σθ (f8), n_constraints (i4), status (i1); plus the
# transient pose list (x, y, θ as f8; i, j, k as i8) of the free configurations
_RESULT_BYTES_PER_CONFIG = 5 * 8 + 4 + 1 + 3 * 8 + 3 * 8
_WORK_BYTES_PER_POSE = 16 * 8  # per pose of a chunk: grouping keys, inverse, broadcast outputs
_WORK_BYTES_PER_GROUP_SEGMENT = 12 * 8  # per cast group and segment: strips, θ bounds, codes, …
_CAST_WORK_BYTES = 64 * 2**20  # the prediction's own (2048, B) scan buffers, with slack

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
    "setfusion.fusion.result",
    "setfusion.fusion.rigorous",
    "setfusion.fusion.sdp",
    "setfusion.world",
    "setfusion.world.collision",
    "setfusion.world.laser",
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


def field_memory_bytes(n_configurations: int, chunk_size: int, n_segments: int,
                       groups_per_chunk: int | None = None) -> int:
    """Bytes a field computation needs: result arrays plus one chunk's prediction work arrays.

    ``groups_per_chunk`` is the number of distinct casts in a chunk (the prediction shares one
    cast among the headings of a cell that have the same beam phase); default ``chunk_size``
    (no sharing, the worst case).
    """
    groups = chunk_size if groups_per_chunk is None else groups_per_chunk
    return (n_configurations * _RESULT_BYTES_PER_CONFIG + chunk_size * _WORK_BYTES_PER_POSE
            + groups * max(1, n_segments) * _WORK_BYTES_PER_GROUP_SEGMENT + _CAST_WORK_BYTES)


def _beam_phases(sensor: LaserSensor, thetas: FloatArray) -> int:
    """Distinct beam phases ``θ mod δ`` among the headings (full circle), else ``len(thetas)``."""
    if sensor.fov < 2.0 * math.pi:
        return int(thetas.shape[0])
    step = sensor.beam_step
    ph = np.mod(thetas, step) / step
    ph = np.where(ph > 1.0 - 1e-9, 0.0, ph)
    return int(np.unique(np.round(ph, 9)).shape[0])


def _predict_chunk(world: WorldMap, sensor: LaserSensor, poses: FloatArray,
                   prior: PriorModel, estimator: CEstimatorConfig
                   ) -> tuple[FloatArray, ...]:
    """Run one chunk through the C-estimator's prediction (its kernels use numba threads)."""
    from setfusion.estimator.prediction import predict_uncertainty

    pu = predict_uncertainty(world, sensor, poses, prior, config=estimator)
    return (np.asarray(pu.area, dtype=np.float64), np.asarray(pu.max_semi_axis, dtype=np.float64),
            np.asarray(pu.min_semi_axis, dtype=np.float64),
            np.asarray(pu.theta_halfwidth, dtype=np.float64),
            np.asarray(pu.n_constraints).astype(np.int32), np.asarray(pu.status).astype(np.int8))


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
    chunk_size: int = 262144,
    progress: bool = True,
    memory_budget: int = DEFAULT_MEMORY_BUDGET,
    checker: CollisionChecker | None = None,
    estimator: CEstimatorConfig | None = None,
) -> SufField:
    """Compute (or load) the SUF over a grid of configurations.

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
    chunk_size : int
        Configurations per prediction call (rounded down to whole cells); large chunks let
        the prediction's numba threads share the work.
    progress : bool
        Show a tqdm progress bar.
    memory_budget : int
        Bytes the computation may use; a larger grid raises before anything is allocated.
    checker : CollisionChecker, optional
        Collision model (default :class:`~planning.graph.WorldCollisionChecker`).
    estimator : CEstimatorConfig, optional
        The configuration of the estimator the field predicts (default: the estimator's
        default); the field at X is what ``CEstimator(world, sensor, estimator).estimate``
        returns for the prior around X and the ideal scan from X.

    Returns
    -------
    SufField

    Raises
    ------
    ValidationError
        Bad arguments, or a grid whose arrays would exceed ``memory_budget`` (the message
        names the grid and the bytes needed).

    Notes
    -----
    Takeda & Latombe [7] (paper sections 1-2): the field over the discretized C-space; the
    prediction is the C-estimator's (section 4) applied to the ideal predicted scan.
    """
    t_start = time.perf_counter()
    grid = GridSpec() if grid is None else grid
    measure = FieldMeasure() if measure is None else measure
    radius = (robot_radius if robot_radius is not None
              else (world.robot_radius if world.robot_radius is not None else 9.0))
    radius = check_positive(radius, "robot_radius")
    chunk_size = int(chunk_size)
    if chunk_size < 1:
        raise ValidationError(f"chunk_size: expected an integer >= 1, found {chunk_size}")
    memory_budget = int(memory_budget)
    xs, ys, thetas = grid.axes(world)
    shape = (xs.shape[0], ys.shape[0], thetas.shape[0])
    n_conf = shape[0] * shape[1] * shape[2]
    chunk = min(max(shape[2], (chunk_size // shape[2]) * shape[2]), n_conf)
    groups = (chunk // shape[2]) * _beam_phases(sensor, thetas)
    need = field_memory_bytes(n_conf, chunk, len(world.segments), groups)
    if need > memory_budget:
        raise ValidationError(
            f"grid: a field of {shape[0]} x {shape[1]} x {shape[2]} = {n_conf} configurations "
            f"(dx={grid.dx}, dy={grid.dy}, dtheta_deg={grid.dtheta_deg}) needs about {need} "
            f"bytes ({need / 2**30:.2f} GiB), more than the memory budget of {memory_budget} "
            f"bytes ({memory_budget / 2**30:.2f} GiB); coarsen the grid or raise memory_budget")
    prior = default_prior() if prior is None else prior
    if estimator is None:
        estimator = CEstimatorConfig()
    elif not isinstance(estimator, CEstimatorConfig):
        raise ConfigError(f"estimator: expected a CEstimatorConfig, found "
                          f"{type(estimator).__name__}")
    key = cache_key(version=FIELD_CACHE_VERSION, toolkit=setfusion.__version__,
                    code=code_fingerprint(),
                    world=world_geometry_key(world), sensor=sensor, prior=prior,
                    xs=xs, ys=ys, thetas=thetas, robot_radius=radius,
                    measure=dataclasses.asdict(measure),
                    estimator=estimator)
    store = FieldCache() if cache is None else cache
    if use_cache:
        t0 = time.perf_counter()
        data = store.load(key)
        if data is not None and _valid_cached(data, shape):
            return _field_from_arrays(data, xs, ys, thetas, measure, radius, key,
                                      {"load": time.perf_counter() - t0,
                                       "total": time.perf_counter() - t_start})

    chk = WorldCollisionChecker(world, radius) if checker is None else checker
    t0 = time.perf_counter()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    cells = np.column_stack([X.ravel(), Y.ravel()])
    free = np.asarray(chk.points_free(cells), dtype=bool).reshape(shape[:2])
    clear = np.asarray(chk.clearance(cells), dtype=np.float64).reshape(shape[:2])
    t_free = time.perf_counter() - t0

    area = np.full(shape, np.nan)
    amax = np.full(shape, np.nan)
    amin = np.full(shape, np.nan)
    sth = np.full(shape, np.nan)
    ncon = np.full(shape, -1, dtype=np.int32)
    stat = np.full(shape, -1, dtype=np.int8)
    fi, fj = np.nonzero(free)
    nt = thetas.shape[0]
    ii = np.repeat(fi, nt)
    jj = np.repeat(fj, nt)
    kk = np.tile(np.arange(nt), fi.shape[0])
    poses = np.column_stack([xs[ii], ys[jj], thetas[kk]])  # (x, y, θ) of every free config
    # whole cells per chunk: the prediction shares one cast among a cell's headings
    bounds = [(a, min(a + chunk, poses.shape[0])) for a in range(0, poses.shape[0], chunk)]
    comps: tuple[np.ndarray, ...] = (area, amax, amin, sth, ncon, stat)

    def scatter(a: int, b: int, out: tuple[np.ndarray, ...]) -> None:
        for dest, src in zip(comps, out, strict=True):
            dest[ii[a:b], jj[a:b], kk[a:b]] = src

    t0 = time.perf_counter()
    with tqdm(total=poses.shape[0], disable=not progress, unit="conf",
              desc="SUF field") as bar:
        for a, b in bounds:
            scatter(a, b, _predict_chunk(world, sensor, poses[a:b], prior, estimator))
            bar.update(b - a)
    t_pred = time.perf_counter() - t0
    values = measure.combine(area, amax, sth)
    values[~free] = np.nan
    arrays = {"values": values, "free": free, "clearance": clear, "area": area,
              "max_semi_axis": amax, "min_semi_axis": amin, "theta_halfwidth": sth,
              "n_constraints": ncon, "status": stat}
    if use_cache:
        store.save(key, arrays)
    return SufField(values=values, xs=xs, ys=ys, thetas=thetas, free=free, clearance=clear,
                    measure=measure.name, area=area, max_semi_axis=amax, min_semi_axis=amin,
                    theta_halfwidth=sth, n_constraints=ncon, status=stat, robot_radius=radius,
                    timings={"free_mask": t_free, "predict": t_pred,
                             "total": time.perf_counter() - t_start},
                    cache_key=key, from_cache=False)


def _valid_cached(data: Mapping[str, np.ndarray], shape: tuple[int, int, int]) -> bool:
    need3 = ("values", "area", "max_semi_axis", "min_semi_axis", "theta_halfwidth",
             "n_constraints", "status")
    return (all(k in data and data[k].shape == shape for k in need3)
            and all(k in data and data[k].shape == shape[:2] for k in ("free", "clearance")))


def _field_from_arrays(data: Mapping[str, np.ndarray], xs: FloatArray, ys: FloatArray,
                       thetas: FloatArray, measure: FieldMeasure, radius: float, key: str,
                       timings: dict[str, float]) -> SufField:
    return SufField(values=data["values"], xs=xs, ys=ys, thetas=thetas,
                    free=data["free"].astype(bool), clearance=data["clearance"],
                    measure=measure.name, area=data["area"], max_semi_axis=data["max_semi_axis"],
                    min_semi_axis=data["min_semi_axis"], theta_halfwidth=data["theta_halfwidth"],
                    n_constraints=data["n_constraints"], status=data["status"],
                    robot_radius=radius, timings=timings, cache_key=key, from_cache=True)
